"""Per-phase configuration changes: Planner.set_config and ensure_phase."""

import dataclasses

import numpy as np
import pytest

from hexapod_env.planner import Planner, PlannerConfig, neutral_feet

BASE = PlannerConfig(speed=0.3)
MOTIONS = ["stop_and_go", "continuous"]
CHANGES = {
    "step_length": {"step_length": 0.13},
    "speed": {"speed": 0.45},
    "slower": {"speed": 0.15},
    "body_height": {"body_height": BASE.body_height - 0.04},
    "stance_width": {"stance_width": 0.04},
}


def changed(motion, k0, **change):
    """A planner sampled into phase ``k0`` whose later phases use ``change``."""
    base = dataclasses.replace(BASE, body_motion=motion)
    planner = Planner(base, n_phases=None)
    planner.sample(planner.phase_start_time(k0) + 0.5 * planner.phase_duration)
    planner.set_config(dataclasses.replace(base, **change))
    return planner


def assert_same_samples(a, b):
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_an_unchanged_config_reproduces_the_plan_exactly():
    fresh, updated = Planner(BASE, n_phases=None), Planner(BASE, n_phases=None)
    times = np.linspace(0.0, 8 * BASE.phase_duration, 97)
    for t in times:
        updated.set_config(dataclasses.replace(BASE))  # equal, not identical
        assert_same_samples(fresh.sample(t), updated.sample(t))


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("name", list(CHANGES))
def test_changes_take_effect_next_phase_with_c1_joints(motion, name):
    k0 = 1
    planner = changed(motion, k0, **CHANGES[name])
    new = planner.config
    old_phase, new_phase = planner.phase(k0), planner.phase(k0 + 1)
    assert old_phase.config == dataclasses.replace(
        new, **{f: getattr(BASE, f) for f in CHANGES[name]}
    )
    assert new_phase.config is new
    assert new_phase.end.x - new_phase.start.x == pytest.approx(new.step_length)
    assert planner.phase_duration_of(k0 + 1) == pytest.approx(new.step_length / new.speed)
    assert planner.phase_duration == BASE.phase_duration  # the initial configuration's
    for boundary in (k0 + 1, k0 + 2):
        tb = planner.phase_start_time(boundary)
        before, after = planner.sample(tb - 1e-8), planner.sample(tb)
        assert after.phase_index == boundary and before.phase_index == boundary - 1
        assert np.allclose(before.q, after.q, atol=1e-6)
        assert np.allclose(before.qd, after.qd, atol=1e-5)
        assert np.allclose(before.body_velocity, after.body_velocity, atol=1e-6)
    end = planner.sample(planner.phase_end_time(k0 + 1))
    assert end.body_position @ planner.terrain_rotation[:, 2] == pytest.approx(new.body_height)


@pytest.mark.parametrize("motion", MOTIONS)
def test_a_height_change_keeps_the_trunk_c2(motion):
    planner = changed(motion, 1, body_height=BASE.body_height - 0.05)
    normal = planner.terrain_rotation[:, 2]
    for boundary in (2, 3):
        tb = planner.phase_start_time(boundary)
        before, after = planner.sample(tb - 1e-9), planner.sample(tb)
        for field in ("body_position", "body_velocity", "body_acceleration"):
            assert getattr(after, field) @ normal == pytest.approx(
                getattr(before, field) @ normal, abs=1e-6
            )
        assert after.body_velocity @ normal == pytest.approx(0.0, abs=1e-9)
    t_mid = planner.phase_start_time(2) + 0.5 * planner.phase_duration_of(2)
    assert planner.sample(t_mid).body_velocity @ normal < -0.05


def test_stance_width_moves_the_new_landing_targets_only():
    planner = changed("stop_and_go", 0, stance_width=0.05)
    prev, phase = planner.phase(0), planner.phase(1)
    swing, n = phase.swing, planner.period_phases
    assert np.array_equal(phase.feet_start, prev.feet_end)  # support feet stay put
    assert np.array_equal(phase.feet_delta[~swing], np.zeros((3, 3)))
    target = neutral_feet(phase.end.x, 0.05)
    target[:, 0] += 0.5 * (n - 1) * BASE.step_length
    assert np.allclose(phase.feet_end[swing], target[swing])
    assert not np.allclose(prev.feet_end[prev.swing], neutral_feet(prev.end.x, 0.05)[prev.swing])


def test_variable_durations_are_located_by_bisection():
    planner = Planner(BASE, n_phases=None)
    speeds = [0.3, 0.2, 0.5, 0.35, 0.1, 0.4]
    for k, speed in enumerate(speeds):
        planner.set_config(dataclasses.replace(BASE, speed=speed))
        planner.ensure_phase(k)
    starts = [planner.phase_start_time(k) for k in range(len(speeds) + 1)]
    assert np.allclose(np.diff(starts), [0.1 / v for v in speeds])
    for t in np.random.default_rng(5).uniform(0.0, starts[-1], 60):
        s = planner.sample(t)
        k = int(np.searchsorted(starts, t, side="right")) - 1
        assert s.phase_index == k
        assert s.phase_fraction == pytest.approx((t - starts[k]) / (0.1 / speeds[k]))
        assert planner.phase_end_time(k) == starts[k + 1]


def test_swing_timing_changes_apply_per_phase():
    planner = changed("stop_and_go", 0, swing_fraction=0.5, swing_profile="cycloid")
    t1 = planner.phase_start_time(1)
    assert planner.phase(1).swing_duration == pytest.approx(0.5 * planner.phase_duration_of(1))
    assert np.all(planner.sample(t1 + 0.55 * planner.phase_duration_of(1)).stance)
    assert not np.all(planner.sample(0.55 * planner.phase_duration).stance)  # phase 0: 0.8


def test_unreachable_config_raises_and_leaves_the_planner_unchanged():
    planner = Planner(BASE, n_phases=None)
    t = 1.5 * planner.phase_duration
    reference = planner.sample(t)
    planner.set_config(dataclasses.replace(BASE, body_height=1.2))
    with pytest.raises(ValueError, match=r"leg (LF|LM|LH|RF|RM|RH) at t = .*phase 2"):
        planner.ensure_phase(2)
    assert len(planner._phases) == 2 and planner.phase_end_time(1) == 2 * BASE.phase_duration
    assert_same_samples(planner.sample(t), reference)  # the old plan still samples
    with pytest.raises(ValueError, match="unreachable"):
        planner.sample(planner.phase_end_time(1) + 0.01)
    planner.set_config(BASE)  # back to the old configuration: the same plan again
    fresh = Planner(BASE, n_phases=None)
    assert_same_samples(
        planner.sample(3.3 * BASE.phase_duration), fresh.sample(3.3 * BASE.phase_duration)
    )


@pytest.mark.parametrize(
    "field, value", [("gait", "quadruped"), ("slope_deg", 5.0), ("body_motion", "continuous")]
)
def test_fixed_fields_cannot_change(field, value):
    planner = Planner(BASE, n_phases=None)
    with pytest.raises(ValueError, match=field):
        planner.set_config(dataclasses.replace(BASE, **{field: value}))
    assert planner.config is BASE
    with pytest.raises(TypeError):
        planner.set_config({"speed": 0.2})


def test_ensure_phase_range_checks():
    planner = Planner(BASE, n_phases=3)
    assert planner.ensure_phase(2) is planner.phase(2)
    for bad in (-1, 3, 1.0, True):
        with pytest.raises(ValueError, match="phase index"):
            planner.ensure_phase(bad)
