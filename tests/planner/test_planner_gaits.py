"""Gait tables of the planner (Fig. 11)."""

import numpy as np
import pytest

from hexapod_env.model import robot
from hexapod_env.planner import GAITS, Gait, get_gait, neutral_feet, support_margin, swing_legs


@pytest.mark.parametrize("name", sorted(GAITS))
def test_every_leg_swings_once_per_period(name):
    gait = get_gait(name)
    counts = dict.fromkeys(robot.LEG_NAMES, 0)
    for k in range(gait.n_phases):
        for leg in gait.swing_legs(k):
            counts[leg] += 1
        assert gait.swing_mask(k).sum() == len(gait.swing_legs(k))
        assert set(gait.support_legs(k)) | set(gait.swing_legs(k)) == set(robot.LEG_NAMES)
    assert set(counts.values()) == {1}


def test_gait_shapes():
    assert swing_legs("tripod", 0) == ("LF", "LH", "RM")
    assert swing_legs("tripod", 1) == ("RF", "RH", "LM")
    assert swing_legs("tripod", 2) == swing_legs("tripod", 0)
    quad = get_gait("quadruped")
    assert quad.n_phases == 3 and all(len(quad.swing_legs(k)) == 2 for k in range(3))
    wave = get_gait("wave")
    assert wave.n_phases == 6 and all(len(wave.swing_legs(k)) == 1 for k in range(6))


def test_wave_runs_back_to_front_on_each_side():
    order = [get_gait("wave").swing_legs(k)[0] for k in range(6)]
    for side in "LR":
        legs = [leg for leg in order if leg[0] == side]
        assert legs == [f"{side}H", f"{side}M", f"{side}F"]


@pytest.mark.parametrize("name, min_margin", [("tripod", 0.5), ("quadruped", 0.5), ("wave", 0.5)])
def test_support_polygon_contains_trunk_centre(name, min_margin):
    feet = neutral_feet(0.0, 0.0)[:, :2]
    gait = get_gait(name)
    for k in range(gait.n_phases):
        support = ~gait.swing_mask(k)
        assert support_margin(feet[support], np.zeros(2)) > min_margin


def test_support_margin_sign():
    square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    assert support_margin(square, np.zeros(2)) == pytest.approx(1.0)
    assert support_margin(square, np.array([1.5, 0.0])) == pytest.approx(-0.5)


def test_adjacent_pair_would_leave_centre_on_the_edge():
    """Why the quadruped pairs are non-adjacent: LF+LM swinging leaves no margin."""
    feet = neutral_feet(0.0, 0.0)[:, :2]
    support = np.ones(6, bool)
    support[robot.leg_indices(("LF", "LM"))] = False
    assert support_margin(feet[support], np.zeros(2)) < 0.01


def test_invalid_gaits_rejected():
    with pytest.raises(ValueError, match="gait must be one of"):
        get_gait("gallop")
    with pytest.raises(ValueError, match="exactly once"):
        Gait("bad", (("LF", "LM", "LH"), ("RF", "RM", "LF")))
    with pytest.raises(ValueError, match="leg must be one of"):
        Gait("bad", (("XX",),))


@pytest.mark.parametrize("body_motion", ["stop_and_go", "continuous"])
@pytest.mark.parametrize("slope", [0.0, 10.0])
@pytest.mark.parametrize("speed", [0.05, 0.1, 0.3])
def test_default_wave_plan_stays_inside_the_coxa_range(speed, slope, body_motion):
    """Issue 20: ``gait="wave"`` at its defaults raised "planner target unreachable" (the
    paper's 0.1 m step makes the five-phase stance stroke need 45.01° of coxa)."""
    from hexapod_env.planner import Planner, PlannerConfig

    cfg = PlannerConfig(gait="wave", speed=speed, slope_deg=slope, body_motion=body_motion)
    assert cfg.step_length == get_gait("wave").step_length
    planner = Planner(cfg)
    times = np.linspace(0.0, 14 * planner.phase_duration, 700)
    coxa = np.array([planner.sample(t).q[0::3] for t in times])
    assert np.degrees(np.abs(coxa).max()) < 35.0


def test_explicit_step_length_is_kept_and_others_default_to_the_papers():
    from hexapod_env.planner import PlannerConfig

    assert PlannerConfig().step_length == 0.1
    assert PlannerConfig(gait="quadruped").step_length == 0.1
    assert PlannerConfig(gait="wave", step_length=0.05).step_length == 0.05
