"""The planner over a terrain course: footholds on the ground, swing clearance, trunk pose."""

import math

import numpy as np
import pytest

from hexapod_env.model import robot
from hexapod_env.model.terrain import Course, RoughGround
from hexapod_env.planner import Planner, PlannerConfig
from hexapod_env.planner.phases import COURSE_WINDOW
from hexapod_env.planner.validation import validation_times

COURSE = Course.from_list([(3.0, 15.0), (3.0, -15.0), (2.0, 0.0)], start=1.5)
R = robot.GEOMETRY.foot_radius


def _on_ground(course, feet):
    """Height of foot centres above the ground offset by a foot radius along its normal [m]."""
    x = feet[:, 0]
    return feet[:, 2] - (course.height(x) + R / np.cos(np.radians(course.slope_at(x))))


@pytest.fixture(scope="module")
def course_planner():
    planner = Planner(PlannerConfig(speed=0.1, terrain=COURSE))
    planner.ensure_phase(100)  # x = 10 m: over both kinks, checked for reach
    return planner


def test_every_foothold_lies_on_the_ground_under_it(course_planner):
    for k in range(101):
        phase = course_planner.phase(k)
        np.testing.assert_allclose(_on_ground(COURSE, phase.feet_start), 0.0, atol=1e-12)
        np.testing.assert_allclose(_on_ground(COURSE, phase.feet_end), 0.0, atol=1e-12)


def test_swing_feet_clear_the_ground_by_the_step_height(course_planner):
    """Between lift-off and landing (the full swing at full lift) every swing foot is at
    least the step height above the ground under it, crests included; stance feet stay put
    on the ground."""
    step = course_planner.config.step_height
    for k in range(101):
        kernel = course_planner._kernel(k)
        phase = kernel.phase
        frac = phase.config.transition_fraction
        taus = validation_times(kernel)
        full = taus[
            (taus >= frac * kernel.swing_duration) & (taus <= (1 - frac) * kernel.swing_duration)
        ]
        for tau in full:
            feet = course_planner.sample(phase.start_time + tau).foot_positions
            clearance = _on_ground(COURSE, feet)
            assert np.all(clearance[phase.swing] >= step - 1e-9)
            np.testing.assert_allclose(clearance[~phase.swing], 0.0, atol=1e-12)
    # Over the crest (15° up to 15° down) some swing needed more lift than the step height.
    lifts = np.concatenate([course_planner.phase(k).lift for k in range(101)])
    assert lifts.max() > step + 0.005


def test_the_trunk_follows_the_ground(course_planner):
    """On a uniform segment, far from a kink, the trunk stands body_height above the slope
    along its normal and is pitched with it (nose up uphill, down downhill); over the flat
    lead-in it is the plane's pose."""
    cfg = course_planner.config
    for x, slope in ((0.0, 0.0), (3.0, 15.0), (6.0, -15.0), (9.5, 0.0)):
        k = int(round(x / cfg.step_length))
        sample = course_planner.sample(course_planner.phase_start_time(k))
        body = sample.body_position
        a = math.radians(slope)
        assert body[0] == pytest.approx(x, abs=1e-9)
        assert (body[2] - COURSE.height(x)) * math.cos(a) == pytest.approx(cfg.body_height)
        z_axis = sample.body_rotation[:, 2]
        np.testing.assert_allclose(z_axis, COURSE.normal(x), atol=1e-9)
    assert 2 * COURSE_WINDOW < 3.0  # the segments are long enough to hold that pose


def test_the_fast_and_python_samples_agree_over_a_course(course_planner):
    """Every phase over the course, tilting or not, samples the same through the compiled
    path the walker's fast step takes (plain phases) and the general one."""
    for k in (0, 14, 16, 30, 45, 60):
        kernel = course_planner._kernel(k)
        start = kernel.phase.start_time
        for t in start + np.linspace(0.0, kernel.duration, 7)[:-1]:
            sample, tau = course_planner.sample(t), t - start
            if kernel.plain:
                joints, vectors = kernel.plain_sample(tau)
            else:
                _, _, joints, vectors, _ = kernel.modulated_sample(
                    tau, np.array([1.0] + [0.0] * 10)
                )
            assert np.array_equal(joints[0], sample.q) and np.array_equal(
                vectors[0], sample.body_position
            )
    assert any(not course_planner._kernel(k).plain for k in range(101))  # tilting phases met


def test_no_course_and_the_flat_course_plan_the_plane():
    plane = Planner(PlannerConfig(speed=0.1))
    flat = Planner(PlannerConfig(speed=0.1, terrain=Course()))
    assert flat.config.terrain is None
    for t in np.linspace(0.0, 4.0, 37):
        a, b = plane.sample(t), flat.sample(t)
        assert np.array_equal(a.q, b.q) and np.array_equal(a.foot_positions, b.foot_positions)


def test_bad_terrain_arguments():
    with pytest.raises(TypeError, match="terrain must be a Course, a RoughGround or None"):
        PlannerConfig(terrain=[(2.0, 5.0)])
    with pytest.raises(ValueError, match="slope_deg must be 0 with a terrain course"):
        PlannerConfig(slope_deg=10.0, terrain=COURSE)
    planner = Planner(PlannerConfig(terrain=COURSE))
    with pytest.raises(ValueError, match="terrain cannot change during a plan"):
        planner.set_config(PlannerConfig(terrain=Course.from_list([(2.0, 5.0)])))


def test_a_course_the_legs_cannot_walk_is_refused_naming_the_leg():
    """A tall stance (0.8 m) that plans on the plane cannot follow a 20° crest into a 20°
    descent: the front feet fall beyond reach below the trunk; planning refuses it when it
    meets the phase, naming leg and time."""
    Planner(PlannerConfig(body_height=0.8)).ensure_phase(60)
    crest = Course.from_list([(2.0, 20.0), (2.0, -20.0)], start=1.0)
    planner = Planner(PlannerConfig(terrain=crest, body_height=0.8))
    with pytest.raises(
        ValueError, match=r"planner target unreachable: leg \w\w at t = .* out of reach"
    ):
        planner.ensure_phase(60)


def test_on_rough_ground_footholds_lie_on_it_swings_clear_it_and_the_trunk_keeps_level():
    ground = RoughGround(amplitude=0.03, wavelength=0.6, seed=2, start=0.0)
    planner = Planner(PlannerConfig(speed=0.1, terrain=ground))
    cfg = planner.config
    for k in range(40):
        kernel = planner._kernel(k)
        phase = kernel.phase
        for feet in (phase.feet_start, phase.feet_end):
            on = feet[:, 2] - ground.foot_height(feet[:, 0], feet[:, 1], R)
            np.testing.assert_allclose(on, 0.0, atol=1e-12)
        frac = phase.config.transition_fraction
        taus = validation_times(kernel)
        swing = kernel.swing_duration
        for tau in taus[(taus >= frac * swing) & (taus <= (1 - frac) * swing)]:
            feet = planner.sample(phase.start_time + tau).foot_positions
            above = feet[:, 2] - ground.foot_height(feet[:, 0], feet[:, 1], R)
            # The lift clears the ground sampled every 5 mm along the swing: 10 µm between.
            assert np.all(above[phase.swing] >= cfg.step_height - 1e-5)
        assert phase.end.height == cfg.body_height and phase.end.pitch == 0.0
    assert abs(planner.phase(20).feet_start[:, 2] - R).max() > 0.02  # it is rough
