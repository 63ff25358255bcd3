import math

import mujoco
import numpy as np
import pytest

from hexapod_env.model import robot, terrain, variants
from hexapod_env.model.terrain import Course, CourseRanges, RoughGround, Segment, random_course

UP_DOWN = ((2.0, 10.0), (3.0, -15.0), (2.0, 5.0))


def test_course_height_is_continuous_and_follows_each_segment():
    course = Course.from_list(UP_DOWN, start=1.5)
    np.testing.assert_allclose(course.breaks, [1.5, 3.5, 6.5, 8.5])
    t10, t15, t5 = (math.tan(math.radians(a)) for a in (10, 15, 5))
    heights = [0.0, 2 * t10, 2 * t10 - 3 * t15, 2 * t10 - 3 * t15 + 2 * t5]
    np.testing.assert_allclose(course.heights, heights)
    assert course.height(-3.0) == 0.0 and course.height(1.5) == 0.0
    assert course.height(2.5) == pytest.approx(t10)
    assert course.height(100.0) == pytest.approx(heights[-1])
    # No jump at a kink: both sides meet.
    for b in course.breaks:
        assert course.height(b - 1e-9) == pytest.approx(course.height(b + 1e-9), abs=1e-8)
    assert course.slope_at(0.0) == 0.0 and course.slope_at(2.0) == 10.0
    assert course.slope_at(3.5) == -15.0  # at a break: the segment that begins there
    np.testing.assert_allclose(course.slope_at([5.0, 7.0, 50.0]), [-15.0, 5.0, 0.0])
    a = math.radians(-15.0)
    np.testing.assert_allclose(course.normal(5.0), [-math.sin(a), 0.0, math.cos(a)])
    assert course.normal([1.0, 2.0]).shape == (2, 3)


def test_mean_height_and_slope_match_a_numerical_average():
    course = Course.from_list(UP_DOWN, start=1.5)
    xs = np.linspace(-5.0, 15.0, 200001)
    z = course.height(xs)
    for x in (0.2, 2.0, 3.4, 6.7, 9.0):
        inside = (xs >= x - 1.0) & (xs <= x + 1.0)
        assert course.mean_height(x, 1.0) == pytest.approx(z[inside].mean(), abs=1e-4)
        rise = course.height(x + 1.0) - course.height(x - 1.0)
        assert course.mean_slope(x, 1.0) == pytest.approx(math.atan(rise / 2.0))


def test_the_default_course_is_the_plane():
    plane = Course()
    assert plane.is_plane and plane.height(3.0) == 0.0 and plane.slope_at(3.0) == 0.0
    assert Course(((2.0, 0.0),)).is_plane
    assert robot.scene_xml(0.0, 0.8, plane) == robot.scene_xml(0.0, 0.8)
    flat = robot.load_model(0.0, 0.8, plane)
    assert flat.ngeom == robot.load_model().ngeom


@pytest.mark.parametrize(
    "segments, match",
    [
        (((float("nan"), 5.0),), "segment length"),
        (((2.0, 21.0),), r"segment slope_deg must be within \[-20, 20\] deg"),
        (((2.0, -25.0),), "segment slope_deg"),
        (((0.1, 5.0),), r"segment length must be within \[0.5, 20\] m"),
        (((2.0, float("inf")),), "segment slope_deg"),
        (((2.0, 5.0), (3.0, 30.0)), r"segments\[1\]"),
    ],
)
def test_bad_segments_are_refused_naming_the_parameter(segments, match):
    with pytest.raises(ValueError, match=match):
        Course.from_list(segments)


@pytest.mark.parametrize(
    "segments", ["2 m up", [(2.0,)], [("2", 5.0)], [(2.0, None)], 3.0, [(True, 5.0)]]
)
def test_wrong_types_are_refused(segments):
    with pytest.raises(TypeError):
        Course(segments)


def test_bad_start_and_too_many_segments():
    with pytest.raises(ValueError, match="start"):
        Course(((2.0, 5.0),), start=-1.0)
    with pytest.raises(ValueError, match="at most 50"):
        Course(((1.0, 0.0),) * 51)


def test_random_course_is_seeded_and_within_its_ranges():
    ranges = CourseRanges(n_segments=(3, 5), length=(2.0, 4.0), slope_deg=15.0, max_kink_deg=10.0)
    a = random_course(np.random.default_rng(7), ranges)
    assert a == random_course(np.random.default_rng(7), ranges)
    assert a != random_course(np.random.default_rng(8), ranges)
    for seed in range(30):
        course = random_course(np.random.default_rng(seed), ranges)
        assert 3 <= len(course.segments) <= 5 and course.start == ranges.start
        slopes = [0.0] + [s.slope_deg for s in course.segments]
        assert all(abs(s) <= 15.0 for s in slopes)
        assert all(abs(d) <= 10.0 + 1e-12 for d in np.diff(slopes))
        assert all(2.0 <= s.length <= 4.0 for s in course.segments)
    with pytest.raises(TypeError, match="Generator"):
        random_course(np.random.RandomState(0))
    with pytest.raises(ValueError, match="slope_deg"):
        CourseRanges(slope_deg=25.0)
    with pytest.raises(ValueError, match="length"):
        CourseRanges(length=(3.0, 2.0))


def test_course_scene_ground_is_the_course_height():
    course = Course.from_list(UP_DOWN, start=1.5)
    model = robot.load_model(0.0, 0.6, course)
    ground = robot.ground_geoms(model)
    assert len(ground) == len(course.segments) + 2
    np.testing.assert_allclose(model.geom_friction[ground, 0], 0.6)
    variants.set_ground_friction(model, 0.4)
    np.testing.assert_allclose(model.geom_friction[ground, 0], 0.4)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for x in (-10.0, 0.0, 2.0, 3.5, 5.0, 7.0, 8.4, 30.0):
        geom = np.array([-1], dtype=np.int32)
        top = np.array([x, 4.0, 5.0])  # beside the robot
        dist = mujoco.mj_ray(model, data, top, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        assert geom[0] in ground
        assert 5.0 - dist == pytest.approx(course.height(x), abs=1e-9)
    with pytest.raises(ValueError, match="slope_deg must be 0 with a terrain course"):
        robot.scene_xml(5.0, 0.8, course)
    with pytest.raises(TypeError, match="course"):
        robot.load_model(0.0, 0.8, [(2.0, 5.0)])


def test_segment_is_frozen():
    seg = Segment(2.0, 5.0)
    with pytest.raises(AttributeError):
        seg.length = 3.0
    assert terrain.as_course([(2.0, 5.0)]) == Course((seg,))


def test_rough_ground_height_normal_and_statistics():
    ground = RoughGround(amplitude=0.02, wavelength=0.6, seed=3)
    x, y = np.meshgrid(np.linspace(3.0, 20.0, 400), np.linspace(-2.5, 2.5, 120))
    z = ground.height_at(x, y)
    assert np.sqrt(np.mean(z**2)) == pytest.approx(0.02, rel=0.2)  # RMS height
    assert abs(z.mean()) < 0.004
    assert np.all(ground.height_at(np.array([-3.0, 0.0, 1.5]), 0.7) == 0.0)  # flat start
    e = 1e-6
    for px, py in ((4.3, 0.7), (1.8, -1.2), (12.0, 2.0)):  # in the fade-in too
        zx = (ground.height_at(px + e, py) - ground.height_at(px - e, py)) / (2 * e)
        zy = (ground.height_at(px, py + e) - ground.height_at(px, py - e)) / (2 * e)
        n = np.array([-zx, -zy, 1.0]) / np.sqrt(1 + zx * zx + zy * zy)
        np.testing.assert_allclose(ground.normal_at(px, py), n, atol=1e-7)
    assert ground == RoughGround(amplitude=0.02, wavelength=0.6, seed=3)
    assert not np.array_equal(z, RoughGround(seed=4).height_at(x, y))
    assert RoughGround(amplitude=0.0).is_plane


def test_the_rough_scene_heightfield_is_the_ground_to_2_mm():
    ground = RoughGround(amplitude=0.02, wavelength=0.6, seed=3)
    model = robot.load_model(0.0, 0.8, ground)
    assert model.nhfield == 1 and list(robot.ground_geoms(model)) == [0]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(200):
        x, y = rng.uniform(2.0, 24.0), rng.uniform(-2.9, 2.9)
        geom = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(
            model, data, np.array([x, y, 3.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom
        )
        assert geom[0] == 0
        errors.append(3.0 - dist - ground.height_at(x, y))
    assert np.abs(errors).max() < 0.002 and np.abs(errors).mean() < 0.0005
    plane = robot.load_model(0.0, 0.8, RoughGround(amplitude=0.0))
    assert plane.nhfield == 0 and plane.ngeom == robot.load_model().ngeom


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"amplitude": 0.1}, ValueError, r"amplitude must be within \[0, 0.05\] m"),
        ({"amplitude": float("nan")}, ValueError, "amplitude"),
        ({"wavelength": 0.1}, ValueError, r"wavelength must be within \[0.3, 3\] m"),
        ({"seed": -1}, ValueError, "seed"),
        ({"seed": True}, TypeError, "seed"),
        ({"seed": 1.5}, TypeError, "seed"),
        ({"n_waves": 0}, ValueError, "n_waves"),
        ({"resolution": 0.5}, ValueError, "resolution"),
        ({"wavelength": "long"}, TypeError, "wavelength"),
    ],
)
def test_bad_rough_ground_is_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        RoughGround(**kwargs)
