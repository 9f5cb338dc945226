"""The tolerant XML comparison the scene check uses (xml_compare.py)."""
from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from xml_compare import differences  # noqa: E402

DOC = '<mujoco><body name="b" pos="0 0 0.8199999999999"><geom type="sphere" size="0.032" diaginertia="0.0004762896357713423"/></body></mujoco>'


def test_equal_documents_have_no_differences():
    assert differences(DOC, DOC) == []


def test_last_digit_rounding_is_tolerated():
    # the case issue 13 met: one diagonal inertia, as two OpenBLAS kernels round it
    assert differences(DOC, DOC.replace("0.0004762896357713423", "0.00047628963577134266")) == []


def test_a_physical_change_is_reported():
    d = differences(DOC, DOC.replace("0.032", "0.033"))
    assert len(d) == 1 and "size" in d[0] and "(b)" in d[0]


def test_structure_must_match_exactly():
    assert differences(DOC, DOC.replace('type="sphere"', 'type="capsule"'))
    assert differences(DOC, DOC.replace("<geom", '<site name="imu"/><geom'))
    assert differences(DOC, DOC.replace("diaginertia=", "fullinertia="))
    assert differences(DOC, DOC.replace('pos="0 0 0.8199999999999"', 'pos="0 0.8199999999999"'))


def test_zero_against_a_tiny_number_is_tolerated_but_not_against_a_small_one():
    a = '<a v="0"/>'
    assert differences(a, '<a v="1e-18"/>') == []
    assert differences(a, '<a v="1e-9"/>')
