"""Planner trajectories: body S-curve, support and swing feet, joint targets (Sec. IV-A)."""

import math

import numpy as np
import pytest
from conftest import assert_trunk_and_feet_rates

from hexapod_env.model import robot
from hexapod_env.planner import Planner, PlannerConfig, feet_in_trunk, neutral_feet

FOOT_R = robot.GEOMETRY.foot_radius
H = 1e-5
"""Finite-difference step in time [s]."""


@pytest.fixture(scope="module")
def tripod():
    return Planner(PlannerConfig(), n_phases=6)


@pytest.fixture(scope="module")
def tilted():
    """A demanding plan: slope, attitude offsets, lower trunk, faster."""
    cfg = PlannerConfig(
        slope_deg=20.0, body_roll=0.05, body_pitch=-0.08, body_height=0.5, speed=0.3
    )
    return Planner(cfg, n_phases=6)


def world_feet_from_joints(sample):
    """Foot centres [m] from the joint targets, placed with the planned body pose."""
    return sample.body_position + feet_in_trunk(sample.q) @ sample.body_rotation.T


def terrain(planner, vectors):
    """World vectors (..., 3) expressed in the terrain frame."""
    return vectors @ planner.terrain_rotation


def times_of(planner, n=200, seed=7):
    rng = np.random.default_rng(seed)
    return np.sort(rng.uniform(H, planner.duration - H, n))


def test_starts_in_home_stance(tripod):
    s = tripod.sample(0.0)
    assert np.allclose(s.q, 0.0, atol=1e-12)
    assert np.allclose(s.body_position, [0.0, 0.0, robot.GEOMETRY.home_height])
    assert np.allclose(s.body_rotation, np.eye(3))
    assert np.allclose(s.foot_positions, neutral_feet(0.0, 0.0))
    assert s.stance.dtype == bool and s.stance.shape == (6,)
    assert s.phase_index == 0 and s.phase_fraction == 0.0


def test_timing_properties(tripod):
    assert tripod.phase_duration == pytest.approx(0.1 / 0.1)
    assert tripod.period_phases == 2
    assert tripod.phase_start_time(3) == pytest.approx(3.0)
    assert tripod.duration == pytest.approx(6.0)
    s = tripod.sample(2.25)
    assert s.phase_index == 2 and s.phase_fraction == pytest.approx(0.25)


@pytest.mark.parametrize("fixture", ["tripod", "tilted"])
def test_joint_targets_reproduce_planned_feet(fixture, request):
    """Eq. 40 end to end: FK of the joint targets lands on the planned world feet."""
    planner = request.getfixturevalue(fixture)
    for t in times_of(planner, 100):
        s = planner.sample(t)
        assert np.allclose(world_feet_from_joints(s), s.foot_positions, atol=1e-9)


@pytest.mark.parametrize("fixture", ["tripod", "tilted"])
def test_joint_rates_match_finite_differences(fixture, request):
    planner = request.getfixturevalue(fixture)
    for t in times_of(planner):
        lo, mid, hi = planner.sample(t - H), planner.sample(t), planner.sample(t + H)
        assert np.allclose(mid.qd, (hi.q - lo.q) / (2 * H), atol=1e-5)
        assert np.allclose(mid.qdd, (hi.qd - lo.qd) / (2 * H), atol=1e-3)


@pytest.mark.parametrize("fixture", ["tripod", "tilted"])
def test_body_and_feet_rates_match_finite_differences(fixture, request):
    planner = request.getfixturevalue(fixture)
    for t in times_of(planner, 60):
        lo, mid, hi = planner.sample(t - H), planner.sample(t), planner.sample(t + H)
        assert_trunk_and_feet_rates(lo, mid, hi, H)


def test_attitude_reaches_its_offsets_in_the_first_phase(tilted):
    rot = robot.terrain_rotation(20.0).T @ tilted.sample(tilted.phase_start_time(1)).body_rotation
    roll, pitch = math.atan2(rot[2, 1], rot[2, 2]), -math.asin(rot[2, 0])
    assert roll == pytest.approx(0.05) and pitch == pytest.approx(-0.08)
    assert np.any(tilted.sample(0.5 * tilted.phase_duration).body_angular_velocity != 0.0)


@pytest.mark.parametrize("fixture", ["tripod", "tilted"])
def test_body_stops_between_phases(fixture, request):
    planner = request.getfixturevalue(fixture)
    for k in range(1, planner.n_phases):
        s = planner.sample(planner.phase_start_time(k))
        assert np.allclose(s.body_velocity, 0.0, atol=1e-9)
        assert np.allclose(s.body_acceleration, 0.0, atol=1e-9)
        assert np.allclose(s.qd, 0.0, atol=1e-9) and np.allclose(s.qdd, 0.0, atol=1e-9)
        assert np.array_equal(s.stance, ~planner.phase(k).swing)  # swing starts right now
        before = planner.sample(planner.phase_start_time(k) - 1e-7)
        assert np.allclose(before.q, s.q, atol=1e-9)


@pytest.mark.parametrize("speed", [0.1, 0.25, 0.5])
def test_average_speed_over_whole_phases(speed):
    planner = Planner(PlannerConfig(speed=speed), n_phases=4)
    n = planner.n_phases
    start, end = planner.sample(0.0), planner.sample(planner.phase_start_time(n) - 1e-12)
    assert np.linalg.norm(end.body_position - start.body_position) / planner.duration == (
        pytest.approx(speed)
    )
    # The mean of the planned velocity over one phase is the commanded speed, too.
    grid = np.linspace(planner.phase_start_time(1), planner.phase_start_time(2), 4001)
    vx = np.array([planner.sample(t).body_velocity[0] for t in grid])
    assert np.trapezoid(vx, grid) / planner.phase_duration == pytest.approx(speed, rel=1e-6)
    assert vx.max() > speed  # it accelerates above and stops: the S-curve, not a constant


@pytest.mark.parametrize("profile", ["polynomial", "cycloid"])
def test_swing_feet_leave_and_land_on_the_ground_at_rest(profile):
    cfg = PlannerConfig(slope_deg=10.0, swing_profile=profile, step_height=0.1)
    planner = Planner(cfg, n_phases=4)
    for k in range(planner.n_phases):
        t0 = planner.phase_start_time(k)
        swing = ~planner.sample(t0 + 1e-9).stance
        assert swing.sum() == 3
        for t in (t0, t0 + planner.swing_duration):
            s = planner.sample(t)
            feet = terrain(planner, s.foot_positions)
            assert np.allclose(feet[:, 2], FOOT_R, atol=1e-12)
            assert np.allclose(s.foot_velocities[swing], 0.0, atol=1e-12)
        top = planner.sample(t0 + 0.5 * planner.swing_duration)
        assert np.allclose(terrain(planner, top.foot_positions)[swing, 2], FOOT_R + 0.1)
        assert np.all(top.stance == ~swing)
        assert np.all(planner.sample(t0 + planner.swing_duration + 1e-6).stance)


def test_support_feet_fixed_in_world_during_a_phase(tilted):
    for k in range(tilted.n_phases):
        t0 = tilted.phase_start_time(k)
        times = t0 + np.linspace(0.0, tilted.phase_duration - 1e-9, 40)
        samples = [tilted.sample(t) for t in times]
        support = samples[1].stance
        ref = samples[0].foot_positions[support]
        for s in samples:
            assert np.allclose(world_feet_from_joints(s)[support], ref, atol=1e-9)


def test_support_feet_lie_on_the_tilted_plane(tilted):
    normal = robot.terrain_normal(20.0)
    for t in times_of(tilted, 50):
        s = tilted.sample(t)
        heights = world_feet_from_joints(s)[s.stance] @ normal
        assert np.allclose(heights, FOOT_R, atol=1e-9)
        assert s.body_position @ normal == pytest.approx(0.5)
    # The trunk climbs the slope: its motion is along the terrain x axis.
    end = tilted.sample(tilted.duration)
    uphill = robot.terrain_rotation(20.0)[:, 0]
    assert np.allclose(end.body_position - 0.5 * normal, 0.6 * uphill)


def test_landing_targets_symmetric_about_neutral():
    planner = Planner(PlannerConfig(gait="quadruped", step_length=0.08), n_phases=None)
    n, step = planner.period_phases, 0.08
    for k in range(n, 3 * n):
        phase = planner.phase(k)
        rel_end = phase.feet_end - neutral_feet(phase.end.x, 0.0)
        rel_start = phase.feet_start - neutral_feet(phase.start.x, 0.0)
        swing = phase.swing
        assert np.allclose(rel_end[swing, 0], 0.5 * (n - 1) * step)
        assert np.allclose(rel_start[swing, 0], -0.5 * (n - 1) * step)
        assert np.allclose(rel_end[swing, 1:], 0.0) and np.allclose(rel_start[swing, 1:], 0.0)


@pytest.mark.parametrize("gait, step", [("tripod", 0.1), ("quadruped", 0.1), ("wave", 0.05)])
def test_each_leg_changes_state_once_per_period(gait, step):
    planner = Planner(PlannerConfig(gait=gait, step_length=step, speed=0.2), n_phases=None)
    n, dt = planner.period_phases, planner.phase_duration / 50
    for period in range(3):
        t0 = planner.phase_start_time(period * n)
        stance = np.array([planner.sample(t0 + dt * (i + 0.5)).stance for i in range(50 * n)])
        lifts = np.sum(stance[:-1] & ~stance[1:], axis=0) + ~stance[0]
        assert np.all(lifts == 1), lifts


def test_steady_state_repeats_every_period():
    planner = Planner(PlannerConfig(gait="quadruped"), n_phases=None)
    period = planner.period_phases * planner.phase_duration
    for t in (3.3 * planner.phase_duration, 7.81 * planner.phase_duration):
        a, b = planner.sample(t), planner.sample(t + 40 * period)
        assert np.allclose(a.q, b.q, atol=1e-9) and np.allclose(a.qd, b.qd, atol=1e-9)
        assert np.allclose(b.body_position - a.body_position, [40 * period * 0.1, 0.0, 0.0])


def test_quadruped_keeps_trunk_well_inside_support_polygon():
    from hexapod_env.planner import support_margin

    planner = Planner(PlannerConfig(gait="quadruped"), n_phases=6)
    for t in np.linspace(0.0, planner.duration, 181):
        s = planner.sample(t)
        margin = support_margin(s.foot_positions[s.stance, :2], s.body_position[:2])
        assert margin > 0.35


def test_finite_plan_holds_its_last_pose(tripod):
    end = tripod.sample(tripod.duration + 3.0)
    last = tripod.sample(tripod.duration - 1e-9)
    assert end.phase_index == tripod.n_phases and np.all(end.stance)
    assert np.allclose(end.q, last.q, atol=1e-8)
    assert np.allclose(end.qd, 0.0) and np.allclose(end.body_velocity, 0.0)
    assert end.time == pytest.approx(tripod.duration + 3.0)


@pytest.mark.parametrize("t", [-0.1, float("nan"), float("inf")])
def test_sample_rejects_bad_times(tripod, t):
    with pytest.raises(ValueError, match="t must be"):
        tripod.sample(t)


@pytest.mark.parametrize(
    "kwargs, leg_or_field",
    [
        ({"step_length": 1.0}, r"leg (LF|LM|LH|RF|RM|RH) at t = "),
        ({"body_height": 1.2}, r"leg (LF|LM|LH|RF|RM|RH) at t = 0\.000 s"),
        ({"stance_width": 0.3, "step_length": 0.3}, r"leg (LF|LM|LH|RF|RM|RH) at t = "),
        # The wave gait starts from the home stance: the last leg to swing first drifts back
        # five steps, which the front coxa cannot follow at 0.1 m per phase.
        ({"gait": "wave", "step_length": 0.1}, r"leg RF at t = .*coxa angle"),
    ],
)
def test_unreachable_plans_raise_before_running(kwargs, leg_or_field):
    with pytest.raises(ValueError, match=leg_or_field):
        Planner(PlannerConfig(**kwargs), n_phases=None)


@pytest.mark.parametrize(
    "field, value",
    [
        ("gait", "gallop"),
        ("step_length", 0.0),
        ("step_length", 1.5),
        ("step_height", -0.01),
        ("speed", 0.0),
        ("speed", 0.7),
        ("body_height", -0.5),
        ("stance_width", 0.5),
        ("body_roll", 0.5),
        ("body_pitch", -0.5),
        ("swing_fraction", 0.0),
        ("swing_fraction", 1.2),
        ("transition_fraction", 0.5),
        ("jerk_fraction", 0.3),
        ("accel_fraction", 0.6),
        ("swing_profile", "bezier"),
        ("slope_deg", 31.0),
        ("slope_deg", float("nan")),
    ],
)
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PlannerConfig(**{field: value})


def test_n_phases_validation():
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="n_phases"):
            Planner(PlannerConfig(), n_phases=bad)


def test_stance_width_moves_neutral_feet_radially():
    narrow = Planner(PlannerConfig(stance_width=-0.1), n_phases=1).sample(0.0)
    radial = np.linalg.norm(narrow.foot_positions[:, :2], axis=1)
    reach = robot.GEOMETRY.trunk_radius + robot.GEOMETRY.coxa_length + robot.GEOMETRY.thigh_length
    assert np.allclose(radial, reach - 0.1)
    assert np.all(narrow.q.reshape(6, 3)[:, 2] > 0.0)  # the shank folds the foot inwards


def test_outputs_are_independent_between_calls(tripod):
    a = tripod.sample(1.3)
    q = a.q.copy()
    tripod.sample(2.7).q[:] = 0.0
    assert np.array_equal(tripod.sample(1.3).q, q)
    with pytest.raises(ValueError):
        a.stance[0] = not a.stance[0]  # shared read-only masks cannot be corrupted


@pytest.mark.parametrize("gait", ["tripod", "quadruped", "wave"])
def test_stance_mask_is_the_sample_stance(gait):
    step = 0.05 if gait == "wave" else 0.1
    planner = Planner(PlannerConfig(gait=gait, step_length=step, speed=0.1), n_phases=3)
    end = planner.phase_end_time(2)
    for t in np.linspace(0.0, end + 0.5, 997):
        mask = planner.stance_mask(float(t))
        assert mask is planner.sample(float(t)).stance
    with pytest.raises(ValueError, match="t must be"):
        planner.stance_mask(-1.0)


def test_stance_mask_in_any_order_at_the_edges_and_after_a_new_config():
    """stance_mask answers within the last query's phase from that phase's span: the very
    mask a sample gives, whatever the order of the queries, at the exact phase and swing
    edges and after set_config re-plans the coming phases (as the gait env does)."""
    config = PlannerConfig(speed=0.1)
    planner = Planner(config)
    edges = []
    for k in range(4):
        start = planner.phase_start_time(k)
        planner.ensure_phase(k)
        swing_end = start + planner._kernel(k).swing_duration
        for t in (start, swing_end):
            edges += [t, math.nextafter(t, 0.0), math.nextafter(t, math.inf)]
        t = math.nextafter(swing_end, 0.0)
        for _ in range(8):  # the times whose local time is the swing duration itself
            t = math.nextafter(t, math.inf)
            if t - start == planner._kernel(k).swing_duration:
                edges.append(t)
    rng = np.random.default_rng(0)
    times = edges + list(rng.uniform(0.0, planner.phase_end_time(3), 200))
    for t in rng.permutation(times):
        assert planner.stance_mask(float(t)) is planner.sample(float(t)).stance
    boundary = planner.phase_start_time(4)
    planner.stance_mask(math.nextafter(boundary, 0.0))  # phase 3's span, then a new config
    planner.set_config(PlannerConfig(speed=0.2))
    for t in np.linspace(boundary - 0.2, planner.phase_end_time(6), 301):
        assert planner.stance_mask(float(t)) is planner.sample(float(t)).stance


@pytest.mark.parametrize("body_motion", ["stop_and_go", "continuous"])
def test_compiled_plain_path_equals_the_general_one(body_motion):
    from hexapod_env.planner.trajectory import _JOINT_ROWS

    planner = Planner(PlannerConfig(speed=0.2, body_motion=body_motion, body_height=0.5))
    plain = 0
    for t in np.linspace(0.0, 3 * planner.phase_duration, 97):
        k = planner._phase_index(t)
        planner.ensure_phase(k)
        kernel = planner._kernel(k)
        timing = kernel.timing(t - planner._phases.starts[k])
        general = kernel.joints(kernel.targets(timing))[_JOINT_ROWS]
        if kernel.plain:
            plain += 1
            assert np.array_equal(kernel.plain_joints(timing), general)  # bit for bit
        assert np.array_equal(planner.sample(t).q, general[0])
    assert plain > 0


def test_stance_shift_moves_every_foothold_along_terrain_x():
    """Issue 20: ``stance_shift`` moves the neutral stance along the slope relative to the trunk
    (footholds centred under the centre of mass along gravity, or uphill); 0 is today's plan."""
    base = PlannerConfig(speed=0.2, slope_deg=20.0)
    default = Planner(base, n_phases=3)
    shifted = Planner(PlannerConfig(speed=0.2, slope_deg=20.0, stance_shift=-0.05), n_phases=3)
    axis = robot.terrain_rotation(20.0)[:, 0]
    for t in (0.0, 0.7, 1.2):
        a, c = default.sample(t), shifted.sample(t)
        assert np.allclose(c.body_position, a.body_position)
        assert np.allclose(c.foot_positions - a.foot_positions, -0.05 * axis)
    for bad in (0.31, -0.5, float("nan")):
        with pytest.raises(ValueError, match="stance_shift"):
            PlannerConfig(stance_shift=bad)


@pytest.mark.parametrize("gait", ["tripod", "wave"])
def test_keeps_stance_answers_as_stance_mask_within_the_last_queried_phase(gait):
    """After a query in phase k, keeps_stance(t, mask) is whether stance_mask(t) would be
    that very mask, for every t of phase k (the swing edge included) and False outside it,
    where only a new query may tell (the compiled loop's lookahead builds no phase)."""
    step = 0.05 if gait == "wave" else 0.1
    for k in range(3):
        planner = Planner(PlannerConfig(gait=gait, step_length=step, speed=0.1))
        start, end = planner.phase_start_time(k), planner.phase_start_time(k + 1)
        swing_end = start + planner._kernel(k).swing_duration
        edges = [swing_end, math.nextafter(swing_end, 0.0), math.nextafter(swing_end, math.inf)]
        edges += [start, math.nextafter(end, 0.0), end, math.nextafter(start, 0.0)]
        times = sorted(edges + list(np.linspace(start - 0.5, end + 0.5, 301)))
        for probe in (0.5 * (start + swing_end), 0.5 * (swing_end + end)):
            mask = planner.stance_mask(probe)
            keeps = [planner.keeps_stance(float(t), mask) for t in times]
            assert planner.stance_mask(probe) is mask  # the lookahead moved nothing
            for t, kept in zip(times, keeps, strict=True):
                inside = start <= t < end
                assert kept == (inside and planner.stance_mask(float(t)) is mask), t
                planner.stance_mask(probe)  # back to phase k's span
            assert any(keeps) and not all(keeps)
