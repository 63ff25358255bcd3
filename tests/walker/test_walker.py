"""Closed-loop walking (planner → controller → MuJoCo), per controller and gait."""

import dataclasses

import numpy as np
import pytest

from hexapod_env.control import PDGains
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

CONTROLLERS = ("energy", "torque", "pinv", "pd")
SLIP_LIMIT = 0.02  # [m] per stance phase


def walk(controller, n_phases=10, record=False, **planner):
    walker = Walker(PlannerConfig(**planner), WalkerConfig(controller=controller, record=record))
    return walker, walker.run_phases(n_phases)


def assert_good_walk(result, speed):
    assert result.stop_reason == "", result.stop_reason
    assert result.warnings == {}
    assert result.average_speed == pytest.approx(speed, rel=0.05)
    assert result.max_slip < SLIP_LIMIT
    assert np.isfinite(result.energy) and result.energy > 0


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_tripod_flat_slow(controller):
    _, res = walk(controller, speed=0.1)
    assert_good_walk(res, 0.1)
    if controller in ("energy", "torque"):
        assert res.solver_failures == 0


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_tripod_slope_20deg(controller):
    _, res = walk(controller, speed=0.1, slope_deg=20.0)
    assert_good_walk(res, 0.1)


@pytest.mark.parametrize("gait, step", [("quadruped", 0.1), ("wave", 0.05)])
def test_other_gaits_two_periods(gait, step):
    walker = Walker(
        PlannerConfig(gait=gait, step_length=step, speed=0.1), WalkerConfig(record=False)
    )
    res = walker.run_phases(2 * walker.planner.period_phases)
    assert_good_walk(res, 0.1)


def test_same_seed_is_bit_identical():
    a, ra = walk("energy", n_phases=2, record=True, speed=0.1)
    b, rb = walk("energy", n_phases=2, record=True, speed=0.1)
    ta, tb = ra.traces.arrays(), rb.traces.arrays()
    for name in ("power", "tau", "contact_forces", "trunk"):
        np.testing.assert_array_equal(ta[name], tb[name])
    assert ra.energy == rb.energy
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)


def test_backends_walk_the_same():
    runs = {}
    for backend in ("mujoco", "pinocchio"):
        walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(dynamics=backend, record=False))
        runs[backend] = walker.run_phases(2)
    a, b = runs["mujoco"], runs["pinocchio"]
    assert b.stop_reason == ""
    assert b.energy == pytest.approx(a.energy, rel=1e-6)
    assert b.distance == pytest.approx(a.distance, abs=1e-6)


def test_qp_every_fourth_step_walks():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    res = walker.run_phases(4)
    assert_good_walk(res, 0.1)
    assert res.solver_status.get("held", 0) > res.solver_status.get("solved", 0)


def test_traces_are_recorded_and_consistent():
    walker, res = walk("energy", n_phases=2, record=True, speed=0.1)
    tr = res.traces.arrays()
    n = len(res.traces)
    assert n == 2000 and tr["tau"].shape == (n, 18) and tr["contact_forces"].shape == (n, 6, 3)
    assert tr["energy"][-1] == pytest.approx(res.energy)
    np.testing.assert_allclose(np.cumsum(tr["power"]) * walker.dt, tr["energy"], rtol=1e-9)
    ratio = res.traces.friction_ratio(walker.normal)
    assert np.nanmax(ratio) < 1.0
    # Measured normal forces carry the robot's weight on average.
    weight = walker.mass * 9.81
    assert tr["contact_forces"][:, :, 2].sum(axis=1).mean() == pytest.approx(weight, rel=0.02)


def test_fall_is_detected_and_stops_the_run():
    no_gains = PDGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # a robot with no position gains collapses
    walker = Walker(
        PlannerConfig(speed=0.1), WalkerConfig(controller="pd", gains=no_gains, record=False)
    )
    res = walker.run(3.0)
    assert res.stop_reason == "fall" and res.duration < 3.0
    assert not walker.step()


def test_non_finite_state_stops_the_run_on_mujocos_warning():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    walker.run(0.05)
    walker.data.qvel[8] = np.inf  # what a diverging integration leaves behind
    assert not walker.step()  # MuJoCo resets the state and warns; the walk never goes on
    assert walker.result().stop_reason == "mujoco_warning:mjWARN_BADQVEL"
    assert not walker.step()


def test_state_check_codes():
    from hexapod_env.walker.config import DIVERGED, FELL, WARNED, state_check

    qpos, qvel = np.zeros(25), np.zeros(24)
    qpos[2], qpos[3] = 0.5, 1.0
    up, normal, warnings = np.eye(3).ravel(), np.array([0.0, 0.0, 1.0]), np.zeros(8, np.int32)
    plane = np.zeros((0, 2))
    assert state_check(qpos, qvel, up, normal, 0.3, 0.9, warnings, plane) == 0
    assert state_check(qpos, qvel, up, normal, 0.6, 0.9, warnings, plane) == FELL  # too low
    # Over a course's ground the height counts from the ground under the trunk.
    downhill = np.array([[-1.0, -0.3], [1.0, -0.7]])  # z = -0.5 under the trunk at x = 0
    assert state_check(qpos, qvel, up, normal, 0.6, 0.9, warnings, downhill) == 0
    uphill = np.array([[-1.0, 0.2], [1.0, 0.4]])  # z = 0.3 under it: only 0.2 m above
    assert state_check(qpos, qvel, up, normal, 0.3, 0.9, warnings, uphill) == FELL
    # ... and the tilt from that ground's normal: upright over a 31° slope is tilted 31° ...
    steep = np.array([[-1.0, -0.6], [1.0, 0.6]])  # rise 0.6: 31°, z = 0 under the trunk
    assert state_check(qpos, qvel, up, normal, 0.3, 0.9, warnings, steep) == FELL
    # ... while a trunk pitched nose-up with it (about y by 31°) stands.
    a = np.arctan(0.6)
    pitched = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
    assert state_check(qpos, qvel, pitched.ravel(), normal, 0.3, 0.9, warnings, steep) == 0
    tilted = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float).ravel()  # rolled 90°
    assert state_check(qpos, qvel, tilted, normal, 0.3, 0.9, warnings, plane) == FELL
    qvel[10] = np.nan
    assert state_check(qpos, qvel, up, normal, 0.3, 0.9, warnings, plane) == DIVERGED
    warnings[5] = 2  # mjWARN_BADQACC comes first
    assert state_check(qpos, qvel, up, normal, 0.3, 0.9, warnings, plane) == WARNED


def test_mujoco_bad_state_warning_stops_the_run():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    walker.run(0.05)
    walker.data.warning[4].number = 1  # mjWARN_BADQVEL: MuJoCo reset the state
    assert not walker.step()
    assert walker.result().stop_reason == "mujoco_warning:mjWARN_BADQVEL"


def test_slip_sample_anchors_at_touchdown_and_ignores_the_normal():
    from hexapod_env.walker.config import slip_sample

    normal = np.array([0.0, 0.0, 1.0])
    sites = np.arange(6)
    xpos = np.zeros((6, 3))
    anchor = np.zeros((6, 3))
    none, all_legs = np.zeros(6, dtype=bool), np.ones(6, dtype=bool)
    assert slip_sample(xpos, sites, none, none, anchor, normal) == -1.0  # no stance foot
    xpos[:, 0] = np.arange(6)  # touchdown: anchors where the feet are, no drift yet
    assert slip_sample(xpos, sites, all_legs, none, anchor, normal) == 0.0
    assert np.array_equal(anchor, xpos)
    xpos[2] += (0.03, 0.04, 0.5)  # 5 cm in the plane, 0.5 m along the normal
    assert slip_sample(xpos, sites, all_legs, all_legs, anchor, normal) == pytest.approx(0.05)
    swing = all_legs.copy()
    swing[2] = False  # a foot in the air does not count
    assert slip_sample(xpos, sites, swing, all_legs, anchor, normal) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"qp_every": 0}, "qp_every"),
        ({"fall_height": 2.0}, "fall_height"),
        ({"controller": "mpc"}, "controller"),
        ({"dynamics": "bullet"}, "backend"),
        ({"friction": -1.0}, "friction"),
    ],
)
def test_bad_config(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Walker(PlannerConfig(), WalkerConfig(**kwargs))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"motors": 3}, "motors must be a hexapod_env.model.motors.RobotMotors"),
        ({"motors": "default"}, "motors must be a hexapod_env.model.motors.RobotMotors"),
        ({"dynamics": 1}, r"dynamics must be a str, one of \('mujoco', 'pinocchio'\), got 1"),
    ],
)
def test_a_wrong_type_of_config_is_a_type_error(kwargs, match):
    with pytest.raises(TypeError, match=match):
        WalkerConfig(**kwargs)


FAST = {"body_motion": "continuous", "swing_fraction": 1.0, "step_height": 0.05}
"""Settings for fast walking: the trunk keeps moving between phases (the paper's rest-to-rest
S-curve needs 6.4 m/s² at 0.3 m/s, beyond friction), the swing uses the whole phase and
lifts 5 cm. At 0.5 m/s the steps are 0.3 m long and the lift and lower transitions take 15 %
of the swing each (not 25 %): with 0.1–0.2 m steps the phases are too short and the swing
legs' coxa drives saturate (400 N·m), so the QP falls back on up to a quarter of the steps."""


def walk_after_ramp(controller, speed, step_length, n_phases=10, **planner):
    """Phase 0 at half speed, then ``n_phases`` at ``speed``; returns (speed, result) of those."""
    final = PlannerConfig(speed=speed, step_length=step_length, **{**FAST, **planner})
    walker = Walker(
        dataclasses.replace(final, speed=speed / 2),
        WalkerConfig(controller=controller, record=False),
    )
    planner = walker.planner
    planner.set_config(final)
    walker.run(planner.phase_end_time(0))
    t0, x0 = walker.time, walker.trunk_advance()
    res = walker.run(planner.phase_end_time(n_phases) - walker.time)
    return (walker.trunk_advance() - x0) / (walker.time - t0), res


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_tripod_flat_0p3(controller):
    # 0.18 m steps: with 0.15 m ones, walk_after_ramp("energy", 0.3, 0.15) has 10 of 6000
    # solves whose swing coxa needs more than its 400 N·m ("fallback_swing_limit"), which
    # were reported "solved" before issue 20 bounded the swing joints.
    speed, res = walk_after_ramp(controller, 0.3, 0.18)
    assert res.stop_reason == "" and res.warnings == {}
    assert speed == pytest.approx(0.3, rel=0.05)
    assert res.max_slip < SLIP_LIMIT
    assert res.solver_failures == 0


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_tripod_flat_0p5(controller):
    speed, res = walk_after_ramp(controller, 0.5, 0.3, transition_fraction=0.15)
    assert res.stop_reason == "" and res.warnings == {}
    assert speed == pytest.approx(0.5, rel=0.05)
    assert res.max_slip < SLIP_LIMIT
    assert res.solver_failures == 0


def test_qp_every_fourth_step_matches_every_step():
    """Holding the optimiser term over 4 ms (references expanded to second order) changes
    the walk by far less than the differences between controllers."""
    runs = {}
    for qp_every in (1, 4):
        walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=qp_every, record=True))
        runs[qp_every] = walker.run_phases(2)
    r1, r4 = runs[1], runs[4]
    assert r4.energy == pytest.approx(r1.energy, rel=5e-3)
    assert r4.distance == pytest.approx(r1.distance, abs=1e-3)
    steps = len(r4.traces)
    solves = steps - r4.solver_status["held"]
    stance_changes = int(np.any(np.diff(r4.traces.arrays()["stance"], axis=0), axis=1).sum())
    assert steps / 4 <= solves <= steps / 4 + stance_changes + 1
    assert r4.max_tracking_error == pytest.approx(r1.max_tracking_error, rel=0.05)


def test_metered_power_is_that_of_the_applied_torque():
    walker, res = walk("energy", n_phases=1, record=True, speed=0.1)
    tr = res.traces.arrays()
    limit = walker.controller.tau_limit
    assert np.all(np.abs(tr["tau"]) <= limit + 1e-9)
    # Step i is metered with the torque MuJoCo applied and the velocity before integration.
    walker2 = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    for i in range(300):
        qvel = walker2.data.qvel[6:].copy()
        walker2.step()
        expected = walker2.controller.power_model.power(qvel, walker2.data.actuator_force)
        assert walker2.meter.last_power == pytest.approx(expected, rel=1e-12)
        assert tr["power"][i] == pytest.approx(expected, rel=1e-12)


def test_replan_forces_a_solve_on_the_next_step():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    walker.step()  # solves, then holds for 3 steps
    walker.step()
    assert walker.status_counts == {"solved": 1, "held": 1}
    walker.replan()
    walker.step()
    assert walker.status_counts == {"solved": 2, "held": 1}


def test_singular_plan_sample_stops_the_walk_without_actuating_nan():
    """Through the reference's plan samples (the fast step samples in its kernel, below)."""
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False, fast=False))
    walker.reset()
    sample = walker.planner.sample
    calls = []

    def singular(t):  # a knee at full extension: finite angles, NaN rates
        plan = sample(t)
        calls.append(t)
        if len(calls) > 50:
            plan.qd[4] = np.nan
        return plan

    walker.planner.sample = singular
    res = walker.run(0.5)
    assert res.stop_reason == "plan_singular"
    assert np.isfinite(walker.data.ctrl).all() and np.isfinite(walker.data.qpos).all()
    assert 0.04 < walker.data.time < 0.5  # stopped at the 51st solve (1 ms steps)


@pytest.mark.parametrize("qp_every", [1, 4])
def test_a_non_finite_plan_in_the_fast_step_stops_the_walk_without_actuating_nan(qp_every):
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=qp_every, record=False))
    assert walker._fast is not None
    walker.advance(60)
    k = walker.planner._phase_index(walker.time)
    coef = walker.planner._kernel(k).sample_args[1]  # the affine terms the kernel samples
    coef[0, 0, 0] = np.nan  # leg 0's target: NaN angles and rates from here on
    res = walker.run(0.2)
    assert res.stop_reason == "plan_singular"
    assert np.isfinite(walker.data.ctrl).all() and np.isfinite(walker.data.qpos).all()
    assert 0.06 < walker.data.time < 0.066  # stopped at the next solve step


def test_steps_until_counts_the_clock_of_mujoco():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    n = walker.steps_until(0.25)
    walker.advance(n)
    assert n == 250 and walker.time < 0.25 + 0.5 * walker.dt
    assert walker.steps_until(0.25) == 0
    with pytest.raises(ValueError, match="end_time"):
        walker.steps_until(np.inf)


@pytest.mark.parametrize("speed, slope", [(0.05, 0.0), (0.05, 10.0), (0.3, 0.0), (0.3, 10.0)])
def test_wave_gait_walks_at_its_defaults(speed, slope):
    """Issue 20: the walker could not even be built with ``gait="wave"`` (unreachable plan).

    At 0.05 m/s it is a clean walk. At 0.3 m/s the one swing leg covers six steps per phase
    and its coxa would need several times its torque limit: the walk goes on without falling
    or diverging, and the controller counts those steps as failures instead of "solved".
    """
    _, res = walk("energy", n_phases=3, gait="wave", speed=speed, slope_deg=slope)
    assert res.stop_reason == "", res.stop_reason
    assert res.warnings == {}
    if speed <= 0.1:
        assert res.max_slip < SLIP_LIMIT
        assert res.distance == pytest.approx(3 * PlannerConfig(gait="wave").step_length, rel=0.1)
    else:
        assert res.solver_failures > 0
