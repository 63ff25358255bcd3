"""Eq. (41) in MuJoCo's actuators: the applied torque equals the controller's, clamped."""

import mujoco
import numpy as np
import pytest

from hexapod_env.control import PDGains
from hexapod_env.control.base import eq41_torque
from hexapod_env.model import robot
from hexapod_env.model.motors import DEFAULT_MOTORS
from hexapod_env.walker.actuation import reference_controls, torque_control, use_pd_actuators

GAINS = PDGains()
LIMIT = DEFAULT_MOTORS.torque_limit


@pytest.fixture
def pd_model():
    model = robot.load_model(0.0)
    use_pd_actuators(model, GAINS.kp, GAINS.kd, LIMIT)
    return model


def applied_force(model, qpos, qvel, control):
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, control
    mujoco.mj_forward(model, data)
    return data.actuator_force.copy()


@pytest.mark.parametrize("seed", range(5))
def test_actuators_apply_eq41_clipped(pd_model, seed):
    rng = np.random.default_rng(seed)
    qpos = robot.home_qpos(pd_model)
    qpos[7:] += rng.uniform(-0.2, 0.2, robot.N_JOINTS)
    qvel = rng.normal(size=pd_model.nv)
    tau_opt = rng.normal(size=robot.N_JOINTS) * 300.0
    q_d = qpos[7:] + rng.normal(size=robot.N_JOINTS) * 0.02
    qd_d = rng.normal(size=robot.N_JOINTS)
    controls, q_ref = np.empty((1, 18)), np.empty((1, 18))
    assert reference_controls(
        tau_opt, GAINS.kp, GAINS.kd, q_d, qd_d, qd_d * 0, 1e-3, controls, q_ref
    )
    expected = np.empty(18)
    eq41_torque(tau_opt, GAINS.kp, GAINS.kd, q_d, qpos[7:], qd_d, qvel[6:], LIMIT, expected)
    force = applied_force(pd_model, qpos, qvel, controls[0])
    assert np.allclose(force, expected, rtol=0, atol=1e-7)
    assert np.all(np.abs(force) <= LIMIT)
    assert np.array_equal(q_ref[0], q_d)


def test_forces_are_clamped_to_the_torque_limits(pd_model):
    qpos = robot.home_qpos(pd_model)
    force = applied_force(pd_model, qpos, np.zeros(pd_model.nv), np.full(18, 1e7) + 0.0)
    assert np.allclose(force, LIMIT)


def test_torque_control_applies_the_given_torque(pd_model):
    rng = np.random.default_rng(3)
    qpos = robot.home_qpos(pd_model)
    qvel = rng.normal(size=pd_model.nv)
    tau = rng.uniform(-0.9, 0.9, 18) * LIMIT
    control = np.empty(18)
    assert torque_control(tau, GAINS.kp, GAINS.kd, qpos[7:], qvel[6:], control)
    assert np.allclose(applied_force(pd_model, qpos, qvel, control), tau, rtol=0, atol=1e-7)
    qvel[7] = np.nan
    assert not torque_control(tau, GAINS.kp, GAINS.kd, qpos[7:], qvel[6:], control)


def test_reference_rows_follow_the_second_order_expansion():
    rng = np.random.default_rng(4)
    q, qd, qdd = (rng.normal(size=18) for _ in range(3))
    tau_opt = rng.normal(size=18)
    controls, q_ref = np.empty((4, 18)), np.empty((4, 18))
    assert reference_controls(tau_opt, GAINS.kp, GAINS.kd, q, qd, qdd, 1e-3, controls, q_ref)
    for i in range(4):
        s = i * 1e-3
        q_s, qd_s = q + s * qd + 0.5 * s * s * qdd, qd + s * qdd
        assert np.allclose(q_ref[i], q_s, rtol=0, atol=1e-15)
        assert np.allclose(controls[i], tau_opt + GAINS.kp * q_s + GAINS.kd * qd_s, rtol=1e-14)
    qdd[0] = np.inf
    assert not reference_controls(tau_opt, GAINS.kp, GAINS.kd, q, qd, qdd, 1e-3, controls, q_ref)


def test_gear_other_than_one_is_refused():
    model = robot.load_model(0.0)
    model.actuator_gear[0, 0] = 2.0
    with pytest.raises(ValueError, match="gear"):
        use_pd_actuators(model, GAINS.kp, GAINS.kd, LIMIT)
