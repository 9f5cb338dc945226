"""The one place where stride's (= pinocchio's free-flyer) state convention meets MuJoCo's.

stride / pinocchio:
    q = [x y z, qx qy qz qw, joints...]      a continuous joint takes 2 slots (cos θ, sin θ)
    v = [base linear vel (base frame), base angular vel (base frame), joint vels...]
    joints in the URDF tree order (pinocchio's model order)
MuJoCo (free joint named `root`):
    qpos = [x y z, qw qx qy qz, hinge angles in the scene's body order]
    qvel = [base linear vel (WORLD frame), base angular vel (base frame), hinge vels]

So qvel = T(q) v with T = blockdiag(R_base, I3, P), P the permutation that puts
each joint at its MuJoCo dof address (by name). Everything that crosses the
boundary goes through this module: positions, velocities, generalized forces and
the mass matrix (M_stride = Tᵀ M_mj T) and bias forces.

Only numpy and mujoco are needed (the MuJoCo bridge imports this without pinocchio).
"""
from __future__ import annotations

import numpy as np


def quat_xyzw_to_matrix(qxyzw) -> np.ndarray:
    x, y, z, w = qxyzw
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n
    return np.array([
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ])


def xyzw_to_wxyz(q):
    return np.array([q[3], q[0], q[1], q[2]], dtype=float)


def wxyz_to_xyzw(q):
    return np.array([q[1], q[2], q[3], q[0]], dtype=float)


class Convention:
    """Maps a stride/pinocchio state to a MuJoCo model's qpos/qvel and back.

    joint_names: the actuated joints in stride's order.
    joint_nq: positions per joint (1 revolute, 2 continuous as (cos, sin)). Default:
        2 for MuJoCo hinges without limits (URDF `continuous`), 1 otherwise.
    """

    def __init__(self, mj_model, joint_names, joint_nq=None, root="root"):
        import mujoco

        m = mj_model
        self.joint_names = list(joint_names)
        rj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, root)
        if rj < 0 or m.jnt_type[rj] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"no free joint named {root!r} in the MuJoCo model")
        self.root_qadr = int(m.jnt_qposadr[rj])
        self.root_dadr = int(m.jnt_dofadr[rj])
        self.qadr, self.dadr, self.nqs = [], [], []
        for i, name in enumerate(self.joint_names):
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValueError(f"joint {name!r} not in the MuJoCo model")
            if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"joint {name!r} is not a hinge in the MuJoCo model")
            self.qadr.append(int(m.jnt_qposadr[j]))
            self.dadr.append(int(m.jnt_dofadr[j]))
            self.nqs.append(int(joint_nq[i]) if joint_nq is not None else (1 if m.jnt_limited[j] else 2))
        if m.nv != 6 + len(self.joint_names):
            raise ValueError(f"MuJoCo model has nv={m.nv}, expected 6 + {len(self.joint_names)} joints")
        self.mj_nq, self.mj_nv = int(m.nq), int(m.nv)
        self.nq = 7 + sum(self.nqs)
        self.nv = 6 + len(self.joint_names)
        self.idx_q = list(np.cumsum([7] + self.nqs[:-1]))  # joint i's first slot in stride's q
        self.dadr = np.array(self.dadr, dtype=int)
        # actuator -> joint index in stride order (for ctrl vectors)
        self.ctrl_to_joint = []
        for a in range(m.nu):
            jid = int(m.actuator_trnid[a, 0])
            self.ctrl_to_joint.append(self.joint_names.index(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, jid)))

    # -- positions ---------------------------------------------------------
    def q_to_mj(self, q) -> np.ndarray:
        q = np.asarray(q, float)
        qpos = np.zeros(self.mj_nq)
        r = self.root_qadr
        qpos[r:r + 3] = q[0:3]
        qpos[r + 3:r + 7] = xyzw_to_wxyz(q[3:7])
        for k, (iq, n) in enumerate(zip(self.idx_q, self.nqs)):
            qpos[self.qadr[k]] = q[iq] if n == 1 else np.arctan2(q[iq + 1], q[iq])
        return qpos

    def q_from_mj(self, qpos) -> np.ndarray:
        qpos = np.asarray(qpos, float)
        q = np.zeros(self.nq)
        r = self.root_qadr
        q[0:3] = qpos[r:r + 3]
        q[3:7] = wxyz_to_xyzw(qpos[r + 3:r + 7])
        for k, (iq, n) in enumerate(zip(self.idx_q, self.nqs)):
            th = qpos[self.qadr[k]]
            if n == 1:
                q[iq] = th
            else:
                q[iq:iq + 2] = [np.cos(th), np.sin(th)]
        return q

    def joint_angles(self, q) -> np.ndarray:
        """Joint angles (one per joint, stride order) from a stride q."""
        q = np.asarray(q, float)
        return np.array([q[iq] if n == 1 else np.arctan2(q[iq + 1], q[iq]) for iq, n in zip(self.idx_q, self.nqs)])

    # -- velocities, forces, matrices ----------------------------------------
    def velocity_map(self, q) -> np.ndarray:
        """T(q) with qvel = T v (nv x nv, MuJoCo rows, stride columns)."""
        T = np.zeros((self.mj_nv, self.nv))
        r = self.root_dadr
        T[r:r + 3, 0:3] = quat_xyzw_to_matrix(np.asarray(q, float)[3:7])
        T[r + 3:r + 6, 3:6] = np.eye(3)
        T[self.dadr, np.arange(6, self.nv)] = 1.0
        return T

    def v_to_mj(self, q, v) -> np.ndarray:
        return self.velocity_map(q) @ np.asarray(v, float)

    def v_from_mj(self, q, qvel) -> np.ndarray:
        # T is orthogonal (rotation block + identity + permutation): T⁻¹ = Tᵀ
        return self.velocity_map(q).T @ np.asarray(qvel, float)

    def force_from_mj(self, q, f_mj) -> np.ndarray:
        """Generalized force (qfrc_*) -> stride's: same power fᵀ qvel = f_strideᵀ v."""
        return self.velocity_map(q).T @ np.asarray(f_mj, float)

    def force_to_mj(self, q, f) -> np.ndarray:
        return self.velocity_map(q) @ np.asarray(f, float)

    def mass_matrix_from_mj(self, q, M_mj) -> np.ndarray:
        """M_stride = Tᵀ M_mj T (pass M_mj without armature)."""
        T = self.velocity_map(q)
        return T.T @ np.asarray(M_mj, float) @ T

    def bias_from_mj(self, q, v, qfrc_bias, M_mj) -> np.ndarray:
        """nonLinearEffects in stride's coordinates from MuJoCo's qfrc_bias.

        With qvel = T v, q̈_mj = T v̇ + Ṫ v, and Ṫ v = [R (ω × v_lin); 0; 0], so
        h = Tᵀ (qfrc_bias + M_mj Ṫ v).
        """
        q, v = np.asarray(q, float), np.asarray(v, float)
        T = self.velocity_map(q)
        Tdot_v = np.zeros(self.mj_nv)
        r = self.root_dadr
        Tdot_v[r:r + 3] = T[r:r + 3, 0:3] @ np.cross(v[3:6], v[0:3])
        return T.T @ (np.asarray(qfrc_bias, float) + np.asarray(M_mj, float) @ Tdot_v)

    def joint_torques_to_ctrl(self, tau_joints) -> np.ndarray:
        """Joint torques in stride order -> MuJoCo ctrl vector (actuators by their joint's name)."""
        tau_joints = np.asarray(tau_joints, float)
        return np.array([tau_joints[j] for j in self.ctrl_to_joint])


def full_mass_matrix(m, d, subtract_armature=True) -> np.ndarray:
    """Dense MuJoCo mass matrix at d's current configuration (call mj_forward or mj_crb first)."""
    import mujoco

    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    if subtract_armature:
        M -= np.diag(m.dof_armature)
    return M
