"""S-curve of the body trajectory (Fig. 12) and the swing timing laws."""

import numpy as np
import pytest

from hexapod_env.planner import SCurve, SwingTiming, check_fractions, cycloid, quintic
from hexapod_env.planner.scurve import scurve_duration

FRACTIONS = [(0.1, 0.1), (0.25, 0.0), (0.05, 0.3), (0.2, 0.1), (0.01, 0.0)]
EPS = 1e-9


def knots(curve):
    t_s, t_a, t = curve.t_s, curve.t_a, curve.duration
    first = [t_s, t_s + t_a, 2 * t_s + t_a]
    return first + [t - k for k in reversed(first)]


@pytest.mark.parametrize("js, ac", FRACTIONS)
def test_end_conditions(js, ac):
    curve = SCurve(1.7, js, ac)
    assert curve.evaluate(0.0) == (0.0, 0.0, 0.0)
    assert curve.evaluate(curve.duration) == (1.0, 0.0, 0.0)
    for t in (1e-7, curve.duration - 1e-7):
        _, v, a = curve.evaluate(t)
        assert abs(v) < 1e-6 * curve.v_max and abs(a) < 1e-4 * curve.a_max


@pytest.mark.parametrize("js, ac", FRACTIONS)
def test_continuity_at_segment_boundaries(js, ac):
    curve = SCurve(0.8, js, ac)
    scale = np.array([1.0, curve.v_max, curve.a_max])
    for t in knots(curve) + [0.5 * curve.duration]:
        before = np.array(curve.evaluate(t - EPS))
        after = np.array(curve.evaluate(t + EPS))
        assert np.all(np.abs(after - before) <= 1e-6 * scale), t


@pytest.mark.parametrize("js, ac", FRACTIONS)
def test_derivatives_match_finite_differences(js, ac):
    curve = SCurve(1.3, js, ac)
    h = 1e-6
    for t in np.linspace(0.01, 1.29, 97):
        s_lo, v_lo, _ = curve.evaluate(t - h)
        s_hi, v_hi, _ = curve.evaluate(t + h)
        _, v, a = curve.evaluate(t)
        assert v == pytest.approx((s_hi - s_lo) / (2 * h), abs=1e-6)
        assert a == pytest.approx((v_hi - v_lo) / (2 * h), abs=1e-4 * curve.a_max)


@pytest.mark.parametrize("js, ac", FRACTIONS)
def test_fig12_relations(js, ac):
    duration = 2.0
    curve = SCurve(duration, js, ac)
    assert curve.t_m * curve.v_max == pytest.approx(1.0)  # S = v_max T_M
    assert curve.t_m + 2 * curve.t_s + curve.t_a == pytest.approx(duration)
    assert scurve_duration(1.0, curve.v_max, curve.t_s, curve.t_a) == pytest.approx(duration)
    grid = np.linspace(0.0, duration, 2001)
    s, v, a = curve.evaluate_array(grid)
    assert np.all(np.diff(s) >= 0.0)
    assert v.max() == pytest.approx(curve.v_max)
    assert np.abs(a).max() == pytest.approx(curve.a_max, rel=1e-2)
    assert curve.jerk * curve.t_s == pytest.approx(curve.a_max)
    # The velocity stays at v_max between the end of acceleration and the start of braking.
    t_acc = 2 * curve.t_s + curve.t_a
    cruise = (grid > t_acc) & (grid < duration - t_acc)
    assert np.allclose(v[cruise], curve.v_max)


def test_evaluate_clamps_outside_duration():
    curve = SCurve(1.0)
    assert curve.evaluate(-1.0) == (0.0, 0.0, 0.0)
    assert curve.evaluate(5.0) == (1.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "js, ac, name",
    [
        (0.0, 0.1, "jerk_fraction"),
        (0.3, 0.0, "jerk_fraction"),
        (float("nan"), 0.1, "jerk_fraction"),
        (0.1, -0.1, "accel_fraction"),
        (0.1, 0.5, "accel_fraction"),
        (0.2, 0.2, "4\\*jerk_fraction"),
    ],
)
def test_fraction_validation(js, ac, name):
    with pytest.raises(ValueError, match=name):
        check_fractions(js, ac)
    with pytest.raises(ValueError, match=name):
        SCurve(1.0, js, ac)


@pytest.mark.parametrize("duration", [0.0, -1.0, float("inf")])
def test_duration_validation(duration):
    with pytest.raises(ValueError, match="duration"):
        SCurve(duration)


@pytest.mark.parametrize("law", [quintic, cycloid])
def test_timing_laws_rest_at_both_ends(law):
    assert law(0.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert law(1.0) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    h = 1e-6
    for u in np.linspace(0.05, 0.95, 19):
        assert law(u)[1] == pytest.approx((law(u + h)[0] - law(u - h)[0]) / (2 * h), abs=1e-6)
        assert law(u)[2] == pytest.approx((law(u + h)[1] - law(u - h)[1]) / (2 * h), abs=1e-5)


@pytest.mark.parametrize("profile", ["polynomial", "cycloid"])
def test_swing_timing_segments_are_continuous(profile):
    timing = SwingTiming(0.8, 0.25, profile)
    lift0, prog0 = timing.evaluate(0.0)
    lift1, prog1 = timing.evaluate(0.8)
    assert lift0 == (0.0, 0.0, 0.0) and prog0 == (0.0, 0.0, 0.0)
    assert lift1 == (0.0, 0.0, 0.0) and prog1 == (1.0, 0.0, 0.0)
    for t in (0.2, 0.6):
        before = np.array(timing.evaluate(t - EPS))
        after = np.array(timing.evaluate(t + EPS))
        assert np.allclose(before, after, atol=1e-4)
    # The foot only moves horizontally at full height.
    lift, prog = timing.evaluate(0.4)
    assert lift == (1.0, 0.0, 0.0) and 0.0 < prog[0] < 1.0


def test_swing_timing_validation():
    with pytest.raises(ValueError, match="profile"):
        SwingTiming(1.0, 0.25, "spline")
    with pytest.raises(ValueError, match="transition_fraction"):
        SwingTiming(1.0, 0.5)
    with pytest.raises(ValueError, match="duration"):
        SwingTiming(0.0, 0.25)
