"""The simulated robot without transport: torques, clamping, pushes, fixed base."""

import numpy as np
import pytest

from conftest import MINI
from stride_mujoco import wire
from stride_mujoco.sim import Push, Sim


def test_torque_clamped_to_actuator_limits_and_gear():
    s = Sim(MINI, fixed_base=True)
    c = wire.Command.zeros(2)
    c.tau_ff[:] = [1000.0, -1000.0]
    np.testing.assert_array_equal(s.torques(c), [20.0, -20.0])  # right: ctrl ±10 × gear 2; left: ±20 × 1
    s.step(c)
    st = s.state()
    np.testing.assert_allclose(st.tau, [20.0, -20.0])  # measured = applied joint torque


def test_pd_and_damping_modes():
    s = Sim(MINI, fixed_base=True, initial_q=[0, 0, 1, 0, 0, 0, 1, 0.1, -0.2])
    s.data.qvel[:] = [0.5, -1.0]  # MuJoCo order: left, right
    c = wire.Command.zeros(2)
    c.q_des[:] = [0.3, 0.3]
    c.kp[:] = 10.0
    c.kd[:] = 2.0
    # initial q is in schema order: right_hip = 0.1, left_hip = -0.2
    q = s.data.qpos[s.conv.joint_qadr]
    qd = s.data.qvel[s.conv.joint_dadr]
    np.testing.assert_allclose(q, [0.1, -0.2])
    np.testing.assert_allclose(s.torques(c), 10.0 * (0.3 - q) - 2.0 * qd)
    c.mode = wire.MODE_DAMPING
    np.testing.assert_allclose(s.torques(c), -2.0 * qd)
    np.testing.assert_allclose(s.torques(None), -s.damping_kd * qd)


def test_push_moves_the_base_in_world_x():
    push = Push(at_s=0.0, force_n=(200.0, 0.0, 0.0), duration_s=0.05, body="base")
    s = Sim(MINI, pushes=[push], initial_q=[0, 0, 1.5, 0, 0, 0, 1, 0, 0])  # in the air
    for _ in range(100):
        s.step(None)
    import mujoco

    mujoco.mj_subtreeVel(s.model, s.data)
    com_v = s.data.subtree_linvel[s.base_body]
    # impulse 200 N × 0.05 s on the 6 kg robot: its CoM gains 1.667 m/s along world x (in the air)
    np.testing.assert_allclose(com_v[0], 200.0 * 0.05 / 6.0, rtol=1e-3)
    assert abs(com_v[1]) < 1e-9
    with pytest.raises(ValueError):
        Sim(MINI, pushes=[Push(0.0, (1, 0, 0), 0.1, "nobody")])


def test_push_list_parsing():
    ps = Push.parse_list('[{"at_s": 1, "force_n": [1, 2, 3], "duration_s": 0.5, "body": "base"}]')
    assert ps[0].force_n == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError):
        Push.parse_list('[{"at_s": 1, "force": [1, 2, 3], "duration_s": 0.5, "body": "base"}]')


def test_fixed_base_keeps_free_flyer_shape():
    s = Sim(MINI, fixed_base=True, initial_q=[0.1, 0.2, 1.0, 0, 0, 0.7071067811865476, 0.7071067811865476, 0, 0])
    assert s.model.nq == 2
    for _ in range(50):
        s.step(None)
    st = s.state()
    assert (len(st.q), len(st.v)) == (9, 8)
    np.testing.assert_allclose(st.q[:7], [0.1, 0.2, 1.0, 0, 0, 0.7071067811865476, 0.7071067811865476])
    np.testing.assert_allclose(st.imu_quat, st.q[3:7], atol=1e-9)
