import mujoco
import numpy as np
import pytest

from conftest import MINI
from stride_mujoco.convention import (
    ConventionMap, free_mj_to_pin, free_pin_to_mj, quat_xyzw_to_rot, wxyz_to_xyzw, xyzw_to_wxyz,
)
from stride_mujoco.robot import load_robot_spec

rng = np.random.default_rng(7)


def random_quat_xyzw():
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quat_order_round_trip():
    for _ in range(100):
        q = random_quat_xyzw()
        np.testing.assert_array_equal(wxyz_to_xyzw(xyzw_to_wxyz(q)), q)


def test_rotation_matches_mujoco():
    for _ in range(100):
        q = random_quat_xyzw()
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, xyzw_to_wxyz(q))
        np.testing.assert_allclose(quat_xyzw_to_rot(q), m.reshape(3, 3), atol=1e-14)


def test_free_round_trip():
    for _ in range(200):
        q7 = np.concatenate((rng.normal(size=3), random_quat_xyzw()))
        v6 = rng.normal(size=6)
        qpos, qvel = free_pin_to_mj(q7, v6)
        q2, v2 = free_mj_to_pin(qpos, qvel)
        np.testing.assert_allclose(q2, q7, atol=1e-14)
        np.testing.assert_allclose(v2, v6, atol=1e-12)


def test_velocity_frames_against_mujoco():
    """pinocchio v[0:6] must equal MuJoCo's own body-frame velocity of the base."""
    model = mujoco.MjModel.from_xml_path(str(MINI / "scene.xml"))
    data = mujoco.MjData(model)
    spec = load_robot_spec(MINI)
    conv = ConventionMap.from_model(model, spec.joint_names)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    for _ in range(20):
        data.qpos[:] = rng.normal(size=model.nq)
        data.qpos[3:7] = xyzw_to_wxyz(random_quat_xyzw())
        data.qvel[:] = rng.normal(size=model.nv)
        mujoco.mj_forward(model, data)
        q, v = conv.to_pin(data.qpos, data.qvel)
        res = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, base, res, 1)  # [ang, lin], local
        np.testing.assert_allclose(v[0:3], res[3:6], atol=1e-12)
        np.testing.assert_allclose(v[3:6], res[0:3], atol=1e-12)
        np.testing.assert_allclose(q[3:7], wxyz_to_xyzw(data.xquat[base]), atol=1e-12)


def test_joint_order_is_by_name_not_mujoco_order():
    model = mujoco.MjModel.from_xml_path(str(MINI / "scene.xml"))
    spec = load_robot_spec(MINI)
    assert spec.joint_names == ["right_hip", "left_hip"]  # URDF tree order, not MJCF order
    conv = ConventionMap.from_model(model, spec.joint_names)
    data = mujoco.MjData(model)
    data.qpos[7], data.qpos[8] = 0.1, 0.2  # MJCF: left_hip, right_hip
    q, _ = conv.to_pin(data.qpos, data.qvel)
    assert q[7] == 0.2 and q[8] == 0.1
    qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
    q = np.concatenate(([1, 2, 3], random_quat_xyzw(), [0.5, -0.5]))
    v = rng.normal(size=8)
    conv.to_mj(q, v, qpos, qvel)
    q2, v2 = conv.to_pin(qpos, qvel)
    np.testing.assert_allclose(q2, q, atol=1e-14)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    with pytest.raises(ValueError):
        conv.to_mj(q[:-1], v, qpos, qvel)
