"""The one place where MuJoCo's conventions become pinocchio's and back.

pinocchio free flyer:  q = [x y z, qx qy qz qw, joints...]
                       v = [v_lin (base frame), w (base frame), joint vels...]
MuJoCo free joint:     qpos = [x y z, qw qx qy qz], qvel = [v_lin (world frame), w (body frame)]

Joint order: the schema's (URDF tree order), mapped by name to MuJoCo's
qpos/qvel addresses, never assumed equal to MuJoCo's own order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.array([q[1], q[2], q[3], q[0]], dtype=np.float64)


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return np.array([q[3], q[0], q[1], q[2]], dtype=np.float64)


def quat_xyzw_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body → world) of a unit quaternion x y z w."""
    x, y, z, w = q
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def _rotate(qx: float, qy: float, qz: float, qw: float, v) -> list[float]:
    """Rotate vector v by the unit quaternion (x y z w) (t = 2 u×v; v' = v + w t + u×t)."""
    vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
    tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
    return [vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz), vz + qw * tz + (qx * ty - qy * tx)]


def free_mj_to_pin(qpos7: np.ndarray, qvel6: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo free joint (qpos 7, qvel 6) → pinocchio free flyer (q 7, v 6).

    v_lin(base) = Rᵀ v_lin(world): rotation by the conjugate quaternion."""
    w, x, y, z = (float(a) for a in qpos7[3:7])
    n2 = w * w + x * x + y * y + z * z
    if n2 > 0.0 and abs(n2 - 1.0) > 1e-12:  # MuJoCo normalises when integrating; be exact anyway
        n = n2 ** 0.5
        w, x, y, z = w / n, x / n, y / n, z / n
    q = np.array([qpos7[0], qpos7[1], qpos7[2], qpos7[4], qpos7[5], qpos7[6], qpos7[3]], dtype=np.float64)
    v = np.array(_rotate(-x, -y, -z, w, qvel6[0:3]) + [qvel6[3], qvel6[4], qvel6[5]], dtype=np.float64)
    return q, v


def free_pin_to_mj(q7: np.ndarray, v6: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """pinocchio free flyer (q 7, v 6) → MuJoCo free joint (qpos 7, qvel 6)."""
    r = quat_xyzw_to_rot(q7[3:7])
    qpos = np.concatenate((q7[0:3], xyzw_to_wxyz(q7[3:7])))
    qvel = np.concatenate((r @ v6[0:3], v6[3:6]))
    return qpos, qvel


@dataclass
class ConventionMap:
    """Maps a MuJoCo model's qpos/qvel to pinocchio's q/v for named joints.

    ``free_qadr``/``free_dadr`` are the free joint's addresses (None for a
    model without one); ``joint_qadr``/``joint_dadr`` the addresses of the
    1-DoF joints, in schema order.
    """

    joint_names: list[str]
    joint_qadr: np.ndarray
    joint_dadr: np.ndarray
    free_qadr: int | None
    free_dadr: int | None

    @property
    def nj(self) -> int:
        return len(self.joint_names)

    @property
    def nq(self) -> int:
        return self.nj + (7 if self.free_qadr is not None else 0)

    @property
    def nv(self) -> int:
        return self.nj + (6 if self.free_qadr is not None else 0)

    @classmethod
    def from_model(cls, model, joint_names: Sequence[str], free_joint: str | None = None) -> "ConventionMap":
        """Build from an ``mujoco.MjModel``. 1-DoF (hinge/slide) joints only,
        plus at most one free joint (the first one, or ``free_joint`` by name)."""
        import mujoco

        qadr, dadr = [], []
        for name in joint_names:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise KeyError(f"joint {name!r} not in the MuJoCo model")
            if int(model.jnt_type[jid]) not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                raise ValueError(f"joint {name!r} is not a 1-DoF joint")
            qadr.append(int(model.jnt_qposadr[jid]))
            dadr.append(int(model.jnt_dofadr[jid]))
        free = [j for j in range(model.njnt) if int(model.jnt_type[j]) == mujoco.mjtJoint.mjJNT_FREE]
        if free_joint is not None:
            free = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, free_joint)]
        fq = int(model.jnt_qposadr[free[0]]) if free else None
        fd = int(model.jnt_dofadr[free[0]]) if free else None
        return cls(list(joint_names), np.array(qadr, dtype=int), np.array(dadr, dtype=int), fq, fd)

    def to_pin(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qj, vj = qpos[self.joint_qadr], qvel[self.joint_dadr]
        if self.free_qadr is None:
            return qj.astype(np.float64), vj.astype(np.float64)
        qb, vb = free_mj_to_pin(qpos[self.free_qadr : self.free_qadr + 7], qvel[self.free_dadr : self.free_dadr + 6])
        return np.concatenate((qb, qj)), np.concatenate((vb, vj))

    def to_mj(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Write pinocchio q, v into MuJoCo qpos, qvel (in place; other entries untouched)."""
        q, v = np.asarray(q, dtype=np.float64), np.asarray(v, dtype=np.float64)
        if len(q) != self.nq or len(v) != self.nv:
            raise ValueError(f"need len(q) = {self.nq}, len(v) = {self.nv}, got {len(q)}, {len(v)}")
        bq = bv = 0
        if self.free_qadr is not None:
            qb, vb = free_pin_to_mj(q[:7], v[:6])
            qpos[self.free_qadr : self.free_qadr + 7] = qb
            qvel[self.free_dadr : self.free_dadr + 6] = vb
            bq, bv = 7, 6
        qpos[self.joint_qadr] = q[bq:]
        qvel[self.joint_dadr] = v[bv:]
