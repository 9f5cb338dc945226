"""The stride wire format, version 1 (docs/wire.md).

Mirror of ``core/src/transport/wire.rs``: same layout, same validation order,
same error codes (``WireError.code``), checked by the golden files in
``tests/wire/``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

MAGIC = b"STRD"
VERSION = 1
HEADER_LEN = 40

KIND_STATE = 1
KIND_COMMAND = 2
KIND_CMD_VEL = 3
KIND_TELEMETRY = 4
KIND_NAMES = {KIND_STATE: "State", KIND_COMMAND: "Command", KIND_CMD_VEL: "VelocityCommand", KIND_TELEMETRY: "Telemetry"}

MODE_TORQUE = 0
MODE_DAMPING = 1

_HEADER = struct.Struct("<4sHHQdQII")
_FNV_OFFSET = 0xCBF29CE484222325
_FNV_PRIME = 0x100000001B3
_MASK = 0xFFFFFFFFFFFFFFFF
_F8 = np.dtype("<f8")


class WireError(ValueError):
    """A payload was rejected. ``code`` matches ``WireError::code()`` in Rust."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code


def fnv1a64(data: bytes) -> int:
    h = _FNV_OFFSET
    for b in data:
        h = ((h ^ b) * _FNV_PRIME) & _MASK
    return h


def schema_hash(names: Sequence[str]) -> int:
    """FNV-1a 64 of the names joined with '\\n'."""
    return fnv1a64("\n".join(names).encode("utf-8"))


@dataclass
class Header:
    kind: int
    seq: int
    stamp: float
    schema: int


def _header(kind: int, seq: int, stamp: float, schema: int, payload_len: int) -> bytes:
    return _HEADER.pack(MAGIC, VERSION, kind, seq, stamp, schema, payload_len, 0)


def decode_header(data: bytes) -> tuple[Header, memoryview]:
    mv = memoryview(data)
    if len(mv) < HEADER_LEN:
        raise WireError("truncated_header", f"{len(mv)} bytes, need {HEADER_LEN}")
    magic, version, kind, seq, stamp, schema, payload_len, reserved = _HEADER.unpack_from(mv, 0)
    if magic != MAGIC:
        raise WireError("bad_magic", repr(bytes(magic)))
    if version != VERSION:
        raise WireError("unsupported_version", f"version {version}, this side reads {VERSION}")
    if kind not in KIND_NAMES:
        raise WireError("unknown_kind", f"kind {kind}")
    if reserved != 0:
        raise WireError("reserved_nonzero", f"reserved = {reserved:#x}")
    payload = mv[HEADER_LEN:]
    if len(payload) != payload_len:
        raise WireError("payload_length", f"header declares {payload_len} bytes, {len(payload)} follow")
    if not np.isfinite(stamp):
        raise WireError("non_finite", "stamp")
    return Header(kind, seq, stamp, schema), payload


def _expect(data: bytes, kind: int) -> tuple[Header, memoryview]:
    h, p = decode_header(data)
    if h.kind != kind:
        raise WireError("wrong_kind", f"expected {KIND_NAMES[kind]}, got {KIND_NAMES[h.kind]}")
    return h, p


def _check_len(expected: int, actual: int) -> None:
    if expected != actual:
        raise WireError("length_mismatch", f"counts imply {expected} payload bytes, payload has {actual}")


def _finite(a: np.ndarray, what: str) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise WireError("non_finite", f"{what}[{i}]")
    return a


def _f64(a) -> bytes:
    return np.ascontiguousarray(a, dtype=_F8).tobytes()


_STATE_FIXED = 8 + 8 + 10 * 8
_CONTACT = np.dtype([("flag", "u1"), ("force", "<f8")])
_STATE_STRUCTS: dict[tuple[int, int, int, int], struct.Struct] = {}


def _state_struct(nq: int, nv: int, nj: int, nc: int) -> struct.Struct:
    key = (nq, nv, nj, nc)
    st = _STATE_STRUCTS.get(key)
    if st is None:
        st = struct.Struct("<4sHHQdQII" + "HHHHQ" + f"{nq + nv + nj + 10}d" + "Bd" * nc)
        _STATE_STRUCTS[key] = st
    return st


@dataclass
class State:
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    imu_quat: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))  # x y z w
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contact_active: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    contact_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tick: int = 0
    seq: int = 0
    stamp: float = 0.0
    schema: int = 0

    def encode(self) -> bytes:
        nq, nv, nj, nc = len(self.q), len(self.v), len(self.tau), len(self.contact_force)
        st = _state_struct(nq, nv, nj, nc)
        plen = st.size - HEADER_LEN
        contacts = []
        for a, f in zip(np.asarray(self.contact_active, dtype=bool).tolist(), np.asarray(self.contact_force).tolist()):
            contacts += (int(a), f)
        return st.pack(
            MAGIC, VERSION, KIND_STATE, self.seq, self.stamp, self.schema, plen, 0, nq, nv, nj, nc, self.tick,
            *np.concatenate((self.q, self.v, self.tau, self.imu_quat, self.gyro, self.accel)).tolist(), *contacts,
        )

    @classmethod
    def decode(cls, data: bytes) -> "State":
        h, p = _expect(data, KIND_STATE)
        if len(p) < 8:
            _check_len(8, len(p))
        nq, nv, nj, nc = struct.unpack_from("<HHHH", p, 0)
        _check_len(_STATE_FIXED + 8 * (nq + nv + nj) + 9 * nc, len(p))
        if not ((nq == nj and nv == nj) or (nq == nj + 7 and nv == nj + 6)):
            raise WireError("invalid_shape", f"nq={nq} nv={nv} nj={nj}")
        (tick,) = struct.unpack_from("<Q", p, 8)
        n = nq + nv + nj + 10
        f = _finite(np.frombuffer(p, dtype=_F8, count=n, offset=16).copy(), "state")
        c = np.frombuffer(p, dtype=_CONTACT, count=nc, offset=16 + 8 * n)
        for i in range(nc):
            if c["flag"][i] > 1:
                raise WireError("invalid_flag", f"contact flag {c['flag'][i]}")
            if not np.isfinite(c["force"][i]):
                raise WireError("non_finite", f"contact_force[{i}]")
        o = np.cumsum([0, nq, nv, nj, 4, 3, 3])
        return cls(
            q=f[o[0] : o[1]], v=f[o[1] : o[2]], tau=f[o[2] : o[3]], imu_quat=f[o[3] : o[4]],
            gyro=f[o[4] : o[5]], accel=f[o[5] : o[6]],
            contact_active=c["flag"].astype(bool), contact_force=c["force"].astype(np.float64),
            tick=tick, seq=h.seq, stamp=h.stamp, schema=h.schema,
        )


@dataclass
class Command:
    tau_ff: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    mode: int = MODE_TORQUE
    answers_tick: int = 0
    seq: int = 0
    stamp: float = 0.0
    schema: int = 0

    @classmethod
    def zeros(cls, nj: int, **kw) -> "Command":
        z = lambda: np.zeros(nj)  # noqa: E731
        return cls(z(), z(), z(), z(), z(), **kw)

    def encode(self) -> bytes:
        nj = len(self.tau_ff)
        arrs = (self.tau_ff, self.q_des, self.qd_des, self.kp, self.kd)
        if any(len(a) != nj for a in arrs):
            raise ValueError("Command arrays must all have length nj")
        return b"".join(
            (
                _header(KIND_COMMAND, self.seq, self.stamp, self.schema, 16 + 40 * nj),
                struct.pack("<HHIQ", self.mode, nj, 0, self.answers_tick),
                _f64(np.concatenate(arrs)),
            )
        )

    @classmethod
    def decode(cls, data: bytes) -> "Command":
        h, p = _expect(data, KIND_COMMAND)
        if len(p) < 16:
            _check_len(16, len(p))
        mode, nj, reserved, answers = struct.unpack_from("<HHIQ", p, 0)
        _check_len(16 + 40 * nj, len(p))
        if mode not in (MODE_TORQUE, MODE_DAMPING):
            raise WireError("invalid_mode", f"mode {mode}")
        if reserved != 0:
            raise WireError("reserved_nonzero", f"command reserved = {reserved:#x}")
        f = _finite(np.frombuffer(p, dtype=_F8, count=5 * nj, offset=16).copy(), "command").reshape(5, nj)
        return cls(f[0], f[1], f[2], f[3], f[4], mode=mode, answers_tick=answers, seq=h.seq, stamp=h.stamp, schema=h.schema)


@dataclass
class VelocityCommand:
    vx: float
    vy: float
    yaw_rate: float
    seq: int = 0
    stamp: float = 0.0

    def encode(self) -> bytes:
        return _header(KIND_CMD_VEL, self.seq, self.stamp, 0, 24) + struct.pack("<3d", self.vx, self.vy, self.yaw_rate)

    @classmethod
    def decode(cls, data: bytes) -> "VelocityCommand":
        h, p = _expect(data, KIND_CMD_VEL)
        _check_len(24, len(p))
        v = _finite(np.frombuffer(p, dtype=_F8, count=3), "cmd_vel")
        return cls(float(v[0]), float(v[1]), float(v[2]), seq=h.seq, stamp=h.stamp)


@dataclass
class Telemetry:
    names: list[str]
    values: np.ndarray
    tick: int = 0
    seq: int = 0
    stamp: float = 0.0

    def encode(self) -> bytes:
        joined = "\n".join(self.names).encode("utf-8")
        if len(self.names) != len(self.values):
            raise ValueError("one telemetry value per name")
        n = len(self.values)
        return b"".join(
            (
                _header(KIND_TELEMETRY, self.seq, self.stamp, fnv1a64(joined), 16 + len(joined) + 8 * n),
                struct.pack("<QII", self.tick, len(joined), n),
                joined,
                _f64(self.values),
            )
        )

    @classmethod
    def decode(cls, data: bytes) -> "Telemetry":
        h, p = _expect(data, KIND_TELEMETRY)
        if len(p) < 16:
            _check_len(16, len(p))
        tick, names_len, n = struct.unpack_from("<QII", p, 0)
        _check_len(16 + names_len + 8 * n, len(p))
        raw = bytes(p[16 : 16 + names_len])
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise WireError("invalid_names", "not UTF-8") from None
        names = text.split("\n") if text else []
        if len(names) != n:
            raise WireError("invalid_names", "name count differs from value count")
        if h.schema != fnv1a64(raw):
            raise WireError("schema_mismatch", f"expected {fnv1a64(raw):016x}, got {h.schema:016x}")
        values = np.frombuffer(p, dtype=_F8, count=n, offset=16 + names_len).copy()
        return cls(names, values, tick=tick, seq=h.seq, stamp=h.stamp)


DECODERS = {"state": State.decode, "command": Command.decode, "cmd_vel": VelocityCommand.decode, "telemetry": Telemetry.decode}
