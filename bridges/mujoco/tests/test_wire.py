import json
import math

import numpy as np
import pytest

from conftest import REPO
from stride_mujoco import wire

GOLDEN = REPO / "tests" / "wire"
MANIFEST = json.loads((GOLDEN / "manifest.json").read_text())
OK = [c for c in MANIFEST["cases"] if c["expect"] == "ok"]
BAD = [c for c in MANIFEST["cases"] if c["expect"] != "ok"]


def test_fnv_vectors():
    assert wire.fnv1a64(b"") == 0xCBF29CE484222325
    assert wire.fnv1a64(b"a") == 0xAF63DC4C8601EC8C
    assert wire.fnv1a64(b"foobar") == 0x85944171F73967E8
    assert f"{wire.schema_hash(MANIFEST['joint_names']):016x}" == MANIFEST["schema"]


def same(a, b):
    if b is None:  # JSON has no NaN
        return math.isnan(a)
    return a == b and math.copysign(1, a) == math.copysign(1, b)


def check_value(msg, expect):
    for k, want in expect.items():
        got = getattr(msg, k, None)
        if k == "schema":
            assert f"{msg.schema:016x}" == want
        elif k == "mode":
            assert msg.mode == {"torque": wire.MODE_TORQUE, "damping": wire.MODE_DAMPING}[want]
        elif k == "contacts":
            assert [bool(x) for x in msg.contact_active] == [c["active"] for c in want]
            assert list(msg.contact_force) == [c["normal_force"] for c in want]
        elif k == "names":
            assert got == want
        elif isinstance(want, list):
            assert len(got) == len(want), k
            assert all(same(float(g), w) for g, w in zip(got, want)), k
        else:
            assert same(got, want) if isinstance(want, float) else got == want, k


@pytest.mark.parametrize("case", OK, ids=[c["file"] for c in OK])
def test_golden_decode_and_reencode(case):
    raw = (GOLDEN / case["file"]).read_bytes()
    msg = wire.DECODERS[case["kind"]](raw)
    check_value(msg, case["value"])
    assert msg.encode() == raw


@pytest.mark.parametrize("case", BAD, ids=[c["file"] for c in BAD])
def test_golden_malformed(case):
    raw = (GOLDEN / case["file"]).read_bytes()
    with pytest.raises(wire.WireError) as e:
        wire.DECODERS[case["kind"]](raw)
    assert e.value.code == case["expect"]


def test_every_truncation_and_bitflip_is_rejected_or_decodes():
    raw = (GOLDEN / "state_floating.bin").read_bytes()
    for n in range(len(raw)):
        with pytest.raises(wire.WireError):
            wire.State.decode(raw[:n])
    rng = np.random.default_rng(1)
    for _ in range(2000):
        b = bytearray(raw)
        i = rng.integers(len(b))
        b[i] ^= 1 << rng.integers(8)
        try:
            wire.State.decode(bytes(b))
        except wire.WireError:
            pass  # anything else (IndexError, struct.error...) fails the test


def test_nan_anywhere_in_command():
    c = wire.Command.zeros(3, answers_tick=5)
    raw = bytearray(c.encode())
    for i in range(15):
        b = bytearray(raw)
        off = wire.HEADER_LEN + 16 + 8 * i
        b[off : off + 8] = np.float64(np.inf if i % 2 else np.nan).tobytes()
        with pytest.raises(wire.WireError) as e:
            wire.Command.decode(bytes(b))
        assert e.value.code == "non_finite"


def test_random_round_trip():
    rng = np.random.default_rng(3)
    for nj in (0, 1, 12):
        s = wire.State(q=rng.normal(size=nj + 7), v=rng.normal(size=nj + 6), tau=rng.normal(size=nj),
                       contact_active=np.array([True, False]), contact_force=np.array([3.0, 0.0]), tick=9, seq=2,
                       stamp=0.5, schema=123)
        d = wire.State.decode(s.encode())
        np.testing.assert_array_equal(d.q, s.q)
        np.testing.assert_array_equal(d.contact_active, s.contact_active)
        assert d.encode() == s.encode()
