"""Walks over a terrain course: the fast step and the reference agree, each stance foot gets
its own ground normal, the robot covers the course."""

import numpy as np
import pytest

from hexapod_env.control.problem import contact_frame
from hexapod_env.model.terrain import Course, CourseRanges, RoughGround, random_course
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

HILL = Course.from_list([(1.0, 12.0), (1.0, -12.0)], start=0.8)


def _walker(fast=True, course=HILL, record=False):
    return Walker(PlannerConfig(speed=0.1, terrain=course), WalkerConfig(record=record, fast=fast))


def test_the_fast_step_and_the_reference_walk_a_course_bit_for_bit():
    """Over the first kink (the trunk tilts, the feet change normals) both paths give the
    same state and energy; the fast step solved it (tilting phases included)."""
    fast, reference = _walker(True), _walker(False)
    fast.run(8.0), reference.run(8.0)
    assert np.array_equal(fast.data.qpos, reference.data.qpos)
    assert fast.meter.energy == reference.meter.energy
    assert fast.status_counts == reference.status_counts == {"solved": 8000}
    assert any(not fast.planner._kernel(k).plain for k in range(8))
    assert fast._fast.last is not None  # the fast step answered


def test_each_stance_foot_gets_the_normal_of_the_ground_under_it():
    walker = _walker(record=True)
    walker.run(12.0)  # front feet on the downhill, hind feet on the uphill
    x = walker.foot_positions()[:, 0]
    np.testing.assert_allclose(walker.foot_normals, HILL.normal(x))
    assert len({tuple(n) for n in np.round(walker.foot_normals, 9)}) >= 2
    target = walker.target(walker.last_plan)
    assert target.normal is walker.foot_normals
    out, mu = walker.last_output, walker.controller.limits.friction
    for leg in target.stance:
        local = out.forces[leg] @ contact_frame(walker.foot_normals[leg])
        assert abs(local[0]) + abs(local[1]) <= mu * local[2] * (1 + 1e-6)


def test_the_tripod_covers_a_seeded_course_up_and_down_without_falling():
    """A seeded course of three short segments (9.2° up, 4.9° up, 8.8° down: two kinks up,
    one crest), walked at 0.1 m/s onto the flat beyond it (the full-length figures of a
    default-range course: benchmarks/course_walk.py)."""
    ranges = CourseRanges(n_segments=(3, 3), length=(1.0, 1.2), start=0.8)
    course = random_course(np.random.default_rng(5), ranges)
    slopes = [s.slope_deg for s in course.segments]
    assert max(slopes) > 5.0 and min(slopes) < -5.0
    walker = _walker(course=course)
    result = walker.run(course.end / 0.1 + 4.0)
    assert result.stop_reason == ""
    assert walker.data.qpos[0] > course.end + 0.2  # on the flat beyond the course
    assert result.average_speed == pytest.approx(0.1, rel=0.05)
    assert walker.trunk_height() == pytest.approx(0.525, abs=0.03)
    assert result.max_slip < 0.03
    assert set(result.solver_status) == {"solved"}  # no fallback anywhere on the course


def test_the_flat_course_walks_the_plane_bit_for_bit():
    plane, flat = _walker(course=None), _walker(course=Course())
    plane.run(2.0), flat.run(2.0)
    assert np.array_equal(plane.data.qpos, flat.data.qpos)
    assert flat.course is None and flat.ground.shape == (0, 2)


def test_a_new_course_needs_a_new_walker():
    walker = _walker()
    walker.planner_config = PlannerConfig(speed=0.1, terrain=Course.from_list([(2.0, 5.0)]))
    with pytest.raises(ValueError, match="make a new Walker for a new course"):
        walker.reset()


def test_rough_ground_fast_and_reference_agree_and_feet_get_their_normals():
    """On rough ground (3 cm RMS from the start) the fast step and the reference walk bit
    for bit; every solve hands each foot the normal under it; no fall, no fallback."""
    ground = RoughGround(amplitude=0.03, wavelength=0.6, seed=1, start=0.0)
    fast, reference = _walker(True, ground), _walker(False, ground)
    fast.run(6.0), reference.run(6.0)
    assert np.array_equal(fast.data.qpos, reference.data.qpos)
    assert fast.meter.energy == reference.meter.energy
    assert fast.status_counts == reference.status_counts == {"solved": 6000}
    assert fast.ground.shape == (0, 2)  # falls measured from the mean plane z = 0
    feet = fast.foot_positions()
    fast._update_foot_normals()
    np.testing.assert_allclose(fast.foot_normals, ground.normal_at(feet[:, 0], feet[:, 1]))
    assert np.abs(fast.foot_normals[:, :2]).max() > 0.02  # tilted normals
