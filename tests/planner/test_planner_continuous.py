"""Continuous body motion: the trunk keeps moving between phases (PlannerConfig.body_motion)."""

import dataclasses

import numpy as np
import pytest

from hexapod_env.planner import Planner, PlannerConfig, RateBlend

H = 1e-5
"""Finite-difference step in time [s]."""
SPEED = 0.3
CONT = PlannerConfig(body_motion="continuous", speed=SPEED)


@pytest.fixture(scope="module")
def walking():
    return Planner(CONT, n_phases=None)


def x_motion(planner, t):
    """Trunk position, velocity and acceleration along the terrain x axis."""
    s = planner.sample(t)
    ex = planner.terrain_rotation[:, 0]
    return np.array([s.body_position @ ex, s.body_velocity @ ex, s.body_acceleration @ ex])


def test_body_motion_is_validated():
    with pytest.raises(ValueError, match="body_motion"):
        PlannerConfig(body_motion="hover")
    assert PlannerConfig().body_motion == "stop_and_go"


@pytest.mark.parametrize("r0, r1", [(0.0, 1.0), (1.0, 0.0), (0.0, 0.0), (0.5, 2.0), (1.0, 1.0)])
def test_rate_blend_end_conditions_and_derivatives(r0, r1):
    law = RateBlend(0.4, r0, r1)
    assert law.evaluate(0.0) == pytest.approx((0.0, r0 / 0.4, 0.0), abs=1e-12)
    assert law.evaluate(0.4) == pytest.approx((1.0, r1 / 0.4, 0.0), abs=1e-12)
    for t in np.linspace(0.01, 0.39, 13):
        lo, mid, hi = law.evaluate(t - H), law.evaluate(t), law.evaluate(t + H)
        assert mid[1] == pytest.approx((hi[0] - lo[0]) / (2 * H), rel=1e-6, abs=1e-6)
        assert mid[2] == pytest.approx((hi[1] - lo[1]) / (2 * H), rel=1e-5, abs=1e-4)
    # Whole phases average the mean rate: the integral of the rate is s(T) - s(0) = 1.
    grid = np.linspace(0.0, 0.4, 2001)
    assert np.trapezoid([law.evaluate(t)[1] for t in grid], grid) == pytest.approx(1.0)


def test_rate_blend_start_from_rest_and_constant_speed():
    start = RateBlend(2.0, 0.0, 1.0)
    for u in (0.1, 0.37, 0.8):
        assert start.evaluate(2.0 * u)[0] == pytest.approx(6 * u**3 - 8 * u**4 + 3 * u**5)
    cruise = RateBlend(2.0)
    assert cruise.constant and cruise.evaluate(0.5) == (0.25, 0.5, 0.0)
    with pytest.raises(ValueError, match="rate_start"):
        RateBlend(1.0, -0.5, 1.0)


def test_trunk_never_stops_after_phase_0(walking):
    n = 8
    t_end = walking.phase_end_time(n - 1)
    times = np.linspace(0.0, t_end, 40 * n + 1)[1:]
    vx = np.array([x_motion(walking, t)[1] for t in times])
    assert np.all(vx > 0.0) and np.all(vx[times >= walking.phase_end_time(0)] > 0.9 * SPEED)
    assert np.allclose(x_motion(walking, 0.0), [0.0, 0.0, 0.0])
    # From phase 1 on the trunk moves at the commanded speed without accelerating.
    for t in times[times > walking.phase_end_time(0)]:
        assert x_motion(walking, t)[1:] == pytest.approx([SPEED, 0.0], abs=1e-12)


def test_average_speed_per_phase_is_the_command(walking):
    for k in range(4):
        t0, t1 = walking.phase_start_time(k), walking.phase_end_time(k)
        assert t1 - t0 == pytest.approx(0.1 / SPEED)
        grid = np.linspace(t0, t1 - 1e-12, 2001)
        vx = [x_motion(walking, t)[1] for t in grid]
        assert np.trapezoid(vx, grid) / (t1 - t0) == pytest.approx(SPEED, rel=1e-6)
        dx = x_motion(walking, t1 - 1e-12)[0] - x_motion(walking, t0)[0]
        assert dx == pytest.approx(0.1, abs=1e-9)


def test_trunk_law_is_c2_across_phase_boundaries(walking):
    jerk = 36.0 * 0.1 / walking.phase_duration**3  # bound on the phase-0 jerk [m/s^3]
    for k in range(1, 5):
        tb = walking.phase_start_time(k)
        before, after = x_motion(walking, tb - 1e-9), x_motion(walking, tb)
        assert np.allclose(after - before, 0.0, atol=jerk * 1e-9 + 1e-12)
    # Phase 0 starts from rest: velocity and acceleration both vanish at t = 0 (and the
    # acceleration grows linearly, x'' = 36 (t / T) L / T^2).
    assert np.array_equal(x_motion(walking, 0.0), [0.0, 0.0, 0.0])
    acc = x_motion(walking, 1e-6)[2]
    assert acc == pytest.approx(36 * 1e-6 * 0.1 / walking.phase_duration**3, rel=1e-4)


def test_joint_rates_match_finite_differences(walking):
    rng = np.random.default_rng(3)
    for t in np.sort(rng.uniform(H, walking.phase_end_time(4) - H, 80)):
        lo, mid, hi = walking.sample(t - H), walking.sample(t), walking.sample(t + H)
        assert np.allclose(mid.qd, (hi.q - lo.q) / (2 * H), atol=1e-5)
        assert np.allclose(mid.qdd, (hi.qd - lo.qd) / (2 * H), atol=2e-3)
        assert np.allclose(mid.body_velocity, (hi.body_position - lo.body_position) / (2 * H))


def test_height_and_attitude_changes_go_rest_to_rest():
    planner = Planner(CONT, n_phases=None)
    planner.sample(0.5 * planner.phase_duration)
    planner.set_config(dataclasses.replace(CONT, body_height=0.49, body_pitch=0.05))
    normal = planner.terrain_rotation[:, 2]
    for tb in (planner.phase_start_time(1), planner.phase_end_time(1)):
        for t in (tb - 1e-9, tb):
            s = planner.sample(t)
            assert s.body_velocity @ normal == pytest.approx(0.0, abs=1e-9)
            assert s.body_acceleration @ normal == pytest.approx(0.0, abs=1e-6)
            assert np.allclose(s.body_angular_velocity, 0.0, atol=1e-9)
            assert np.allclose(s.body_angular_acceleration, 0.0, atol=1e-6)
            assert s.body_velocity[0] == pytest.approx(SPEED)  # x keeps moving meanwhile
    mid = planner.sample(planner.phase_start_time(1) + 0.5 * planner.phase_duration_of(1))
    assert mid.body_velocity @ normal < -0.05 and abs(mid.body_angular_velocity[1]) > 0.1
    assert planner.sample(planner.phase_end_time(1)).body_position @ normal == pytest.approx(0.49)


def test_finite_plan_slows_down_to_rest_in_its_last_phase():
    planner = Planner(CONT, n_phases=4)
    last = planner.phase_start_time(3)
    assert planner.phase(3).x_rates == (1.0, 0.0)
    assert x_motion(planner, last)[1] == pytest.approx(SPEED)
    end = x_motion(planner, planner.duration - 1e-9)
    assert end[1:] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert end[0] == pytest.approx(0.4)
    held = planner.sample(planner.duration + 1.0)
    assert np.allclose(held.qd, 0.0) and np.allclose(held.body_velocity, 0.0)


def test_steady_walking_needs_far_less_trunk_acceleration():
    grid = np.linspace(0.0, 4 * 0.1 / SPEED, 801)
    peaks = {}
    for motion in ("stop_and_go", "continuous"):
        planner = Planner(PlannerConfig(body_motion=motion, speed=SPEED), n_phases=None)
        after_start = grid[grid > planner.phase_end_time(0)]
        peaks[motion] = max(abs(planner.sample(t).body_acceleration[0]) for t in after_start)
    assert peaks["stop_and_go"] > 6.0 and peaks["continuous"] < 1e-9
