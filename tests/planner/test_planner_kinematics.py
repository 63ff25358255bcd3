"""Leg kinematics of the planner: FK against the MJCF, IK round trips, Jacobians."""

import mujoco
import numpy as np
import pytest

from hexapod_env.model import robot
from hexapod_env.planner import kinematics as kin

RNG_SEED = 20190417
N_POINTS = 300


def random_joint_angles(rng, n, margin=0.02):
    """Joint angles within the limits (shrunk by ``margin`` rad) with the foot off the axis."""
    lo, hi = (lim[:3] for lim in robot.joint_limits())
    q = rng.uniform(lo + margin, hi - margin, size=(4 * n, 3))
    feet = kin.leg_fk(q)
    rho = feet[:, 0] * np.cos(q[:, 0]) + feet[:, 1] * np.sin(q[:, 0])  # signed radial distance
    return q[rho > 0.05][:n]


def test_home_pose_is_zero_angles():
    home = np.array([robot.GEOMETRY.coxa_length + robot.GEOMETRY.thigh_length, 0.0, -0.5])
    assert np.allclose(kin.leg_fk(np.zeros(3)), home, atol=1e-15)
    for leg in robot.LEG_NAMES:
        assert np.allclose(kin.leg_ik(leg, home), 0.0, atol=1e-12)


def test_fk_matches_mujoco_model():
    flat_model = robot.load_model(0.0)
    rng = np.random.default_rng(RNG_SEED)
    data = mujoco.MjData(flat_model)
    sites = robot.RobotIndex(flat_model).foot_site
    for _ in range(5):
        q18 = np.concatenate(random_joint_angles(rng, robot.N_LEGS))
        data.qpos[:] = robot.home_qpos(flat_model)
        data.qpos[7:] = q18
        mujoco.mj_kinematics(flat_model, data)
        from_model = data.site_xpos[sites] - data.qpos[:3]
        assert np.allclose(kin.feet_in_trunk(q18), from_model, atol=1e-9)


def test_positive_thigh_lowers_knee_and_positive_shank_pulls_foot_in():
    assert kin.leg_fk(np.array([0.0, 0.3, 0.0]))[2] < -0.5
    assert kin.leg_fk(np.array([0.0, 0.0, 0.3]))[0] < 0.68


def test_ik_round_trip_on_random_reachable_points():
    rng = np.random.default_rng(RNG_SEED)
    q = random_joint_angles(rng, N_POINTS)
    assert len(q) >= 200
    points = kin.leg_fk(q)
    for i, p in enumerate(points):
        leg = robot.LEG_NAMES[i % robot.N_LEGS]
        q_ik = kin.leg_ik(leg, p)
        assert np.allclose(kin.leg_fk(q_ik), p, atol=1e-9, rtol=0)
        assert np.allclose(q_ik, q[i], atol=1e-7)


@pytest.mark.parametrize(
    "target, reason",
    [
        ((2.0, 0.0, -0.5), "out of reach"),
        ((0.0, 0.0, -0.5), "out of reach"),
        ((0.4, 0.6, -0.5), "coxa"),
        ((0.68, 0.0, 0.3), "thigh"),
    ],
)
def test_ik_rejects_bad_targets_naming_leg_and_target(target, reason):
    with pytest.raises(ValueError, match=reason) as err:
        kin.leg_ik("RM", np.array(target))
    assert "leg RM" in str(err.value)
    assert str(target[0]) in str(err.value)


def test_jacobian_against_finite_differences():
    rng = np.random.default_rng(RNG_SEED + 1)
    h = 1e-6
    for q in random_joint_angles(rng, 40):
        jac = kin.leg_jacobian(q)
        fd = np.stack(
            [(kin.leg_fk(q + h * e) - kin.leg_fk(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1
        )
        assert np.allclose(jac, fd, atol=1e-8)


def test_jacobian_derivative_against_finite_differences():
    rng = np.random.default_rng(RNG_SEED + 2)
    h = 1e-6
    for q in random_joint_angles(rng, 40):
        qd = rng.normal(size=3)
        fd = (kin.leg_jacobian(q + h * qd) - kin.leg_jacobian(q - h * qd)) / (2 * h)
        assert np.allclose(kin.leg_jacobian_dot(q, qd), fd, atol=1e-7)


def test_joint_motion_inverts_foot_velocity_and_acceleration():
    rng = np.random.default_rng(RNG_SEED + 3)
    for q in random_joint_angles(rng, 60):
        p = kin.leg_fk(q)
        v, a = rng.normal(size=3), rng.normal(size=3) * 5.0
        q_ik, qd, qdd = kin.leg_joint_motion("LF", p, v, a)
        jac = kin.leg_jacobian(q_ik)
        assert np.allclose(jac @ qd, v, atol=1e-9)
        assert np.allclose(jac @ qdd + kin.leg_jacobian_dot(q_ik, qd) @ qd, a, atol=1e-8)


def test_joint_motion_matches_time_differentiated_ik():
    """q̇ and q̈ from the closed form equal finite differences of IK along a foot path."""
    p0, v, a = np.array([0.7, 0.1, -0.45]), np.array([0.3, -0.2, 0.1]), np.array([1.0, 2.0, -1.0])
    h = 1e-4

    def path(t):
        return kin.leg_ik("LH", p0 + v * t + 0.5 * a * t * t)

    _, qd, qdd = kin.leg_joint_motion("LH", p0, v, a)
    assert np.allclose(qd, (path(h) - path(-h)) / (2 * h), atol=1e-7)
    assert np.allclose(qdd, (path(h) - 2 * path(0.0) + path(-h)) / h**2, atol=1e-5)


def test_trunk_to_leg_inverts_mounting():
    q18 = np.linspace(-0.3, 0.3, robot.N_JOINTS)
    feet = kin.feet_in_trunk(q18)
    for i, leg in enumerate(robot.LEG_NAMES):
        assert np.allclose(kin.trunk_to_leg(leg, feet[i]), kin.leg_fk(q18[3 * i : 3 * i + 3]))


def test_plan_validation_keeps_the_knee_off_the_singular_pose():
    # Knee 5° from straight: the IK accepts it, a planned phase may not (rates blow up there).
    q = np.array([[0.0, 0.3, np.pi / 2 - np.radians(5.0)]])
    p = kin.leg_fk(q)
    qi, _, _, reach = kin.ik_points(p, np.zeros((1, 3)), np.zeros((1, 3)))
    assert 0.99 < abs(reach[0]) < 1.0
    assert kin.first_bad_target("RM", p, qi, reach) is None
    bad = kin.first_bad_target("RM", p, qi, reach, kin.PLAN_MAX_REACH)
    assert bad is not None and "out of reach" in bad[1]
