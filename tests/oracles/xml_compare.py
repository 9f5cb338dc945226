"""Compare two generated XML documents as what they mean, not as text.

The structure must match exactly: the same elements in the same order, the
same attribute names, the same non-numeric attribute values and text. Numbers
(each whitespace-separated token of an attribute that parses as a float) agree
to a relative tolerance.

Why a tolerance at all: the generators compute inertias and poses with numpy,
whose matrix products go through OpenBLAS, and OpenBLAS picks its kernels by
CPU. Two kernels may round a three-term dot product differently in the last
bit, and `repr` prints all 17 digits, so the same generator writes
`...963577134266` on one machine and `...96357713423` on another (issue 13).

Why 1e-12: that rounding is a few ulps, about 1e-16 relative; 1e-12 leaves four
orders of margin above it and is still nine orders below anything physical here
(a micrometre on a metre, a milligram on a kilogram). The absolute floor 1e-15
covers quantities that are zero on one machine and 1e-18 on the other.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

RTOL = 1e-12
ATOL = 1e-15


def _number(token: str):
    try:
        x = float(token)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def _same_value(a: str, b: str, rtol: float, atol: float) -> bool:
    ta, tb = a.split(), b.split()
    if len(ta) != len(tb):
        return False
    for x, y in zip(ta, tb):
        nx, ny = _number(x), _number(y)
        if nx is None or ny is None:
            if x != y:
                return False
        elif abs(nx - ny) > atol + rtol * max(abs(nx), abs(ny)):
            return False
    return True


def differences(a: str, b: str, rtol: float = RTOL, atol: float = ATOL) -> list[str]:
    """Where XML text `a` and `b` differ beyond the tolerance, as readable paths (empty if equivalent)."""
    out: list[str] = []

    def walk(x: ET.Element, y: ET.Element, path: str) -> None:
        if x.tag != y.tag:
            out.append(f"{path}: element <{x.tag}> vs <{y.tag}>")
            return
        if list(x.attrib) != list(y.attrib):
            out.append(f"{path}: attributes {list(x.attrib)} vs {list(y.attrib)}")
        for k in x.attrib:
            if k in y.attrib and not _same_value(x.attrib[k], y.attrib[k], rtol, atol):
                out.append(f"{path}@{k}: {x.attrib[k]!r} vs {y.attrib[k]!r}")
        if not _same_value(x.text or "", y.text or "", rtol, atol):
            out.append(f"{path}: text {x.text!r} vs {y.text!r}")
        cx, cy = list(x), list(y)
        if len(cx) != len(cy):
            out.append(f"{path}: {len(cx)} children vs {len(cy)}")
        for i, (u, v) in enumerate(zip(cx, cy)):
            name = u.get("name")
            walk(u, v, f"{path}/{u.tag}[{i}]" + (f"({name})" if name else ""))

    walk(ET.fromstring(a), ET.fromstring(b), "")
    return out
