"""Online trunk offsets and time scaling: Planner.sample(t, offset, rate)."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import assert_trunk_and_feet_rates

from hexapod_env.model import robot
from hexapod_env.planner import (
    BodyOffset,
    Planner,
    PlannerConfig,
    attitude_matrix,
    feet_in_trunk,
    offsets,
)

H = 1e-5
"""Finite-difference step in time [s]."""
ZERO = (0.0, 0.0, 0.0)


def wave(amplitude, omega, phase, t):
    """``a sin(w t + phase)`` with its first two derivatives."""
    arg = omega * t + phase
    return (
        amplitude * math.sin(arg),
        amplitude * omega * math.cos(arg),
        -amplitude * omega**2 * math.sin(arg),
    )


OFFSETS = {
    "height": lambda t: BodyOffset(wave(0.02, 3.0, 0.3, t), ZERO, ZERO),
    "full": lambda t: BodyOffset(
        wave(0.02, 3.0, 0.3, t), wave(0.04, 2.0, 1.0, t), wave(0.03, 2.5, -0.5, t)
    ),
}


def clock(t):
    """Planner time ``t + 0.1 sin 2t`` of real time ``t``, with sigma and sigma'."""
    return t + 0.1 * math.sin(2.0 * t), 1.0 + 0.2 * math.cos(2.0 * t), -0.4 * math.sin(2.0 * t)


def make_planner(name: str) -> Planner:
    """A fresh planner of one of the :func:`planners` kinds."""
    if name == "tripod":
        return Planner(PlannerConfig(), n_phases=None)
    if name == "tilted":
        tilted = PlannerConfig(
            slope_deg=20.0, body_roll=0.05, body_pitch=-0.08, body_height=0.5, speed=0.3
        )
        return Planner(tilted, n_phases=6)
    cont = PlannerConfig(body_motion="continuous", speed=0.3)
    rising = Planner(cont, n_phases=None)  # a height change in phase 1: s_h != s_x there
    rising.sample(0.5 * rising.phase_duration)
    rising.set_config(dataclasses.replace(cont, body_height=0.5))
    return rising


@pytest.fixture(scope="module")
def planners():
    return {name: make_planner(name) for name in ("tripod", "tilted", "continuous")}


def world_feet_from_joints(sample):
    return sample.body_position + feet_in_trunk(sample.q) @ sample.body_rotation.T


def assert_same_samples(a, b):
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("name", ["tripod", "tilted", "continuous"])
def test_zero_offset_and_unit_rate_reproduce_the_plain_sample(planners, name):
    planner = planners[name]
    times = list(np.linspace(0.0, 4.2 * planner.phase_duration, 23)) + [7.0 * 0.1 / 0.3]
    for t in times:
        plain = planner.sample(t)
        assert_same_samples(plain, planner.sample(t, offset=BodyOffset()))
        assert_same_samples(plain, planner.sample(t, rate=(1.0, 0.0)))
        assert_same_samples(plain, planner.sample(t, (ZERO, ZERO, ZERO), (1, 0)))


@pytest.mark.parametrize("kind", list(OFFSETS))
@pytest.mark.parametrize("name", ["tripod", "tilted", "continuous"])
def test_shaped_samples_match_finite_differences(planners, name, kind):
    planner, offset = planners[name], OFFSETS[kind]

    def shaped(t):
        tp, sigma, sigma_dot = clock(t)
        return planner.sample(tp, offset(t), (sigma, sigma_dot))

    rng = np.random.default_rng(11)
    for t in rng.uniform(H, 3.8 * planner.phase_duration, 40):
        lo, mid, hi = shaped(t - H), shaped(t), shaped(t + H)
        assert np.allclose(mid.qd, (hi.q - lo.q) / (2 * H), atol=1e-5)
        assert np.allclose(mid.qdd, (hi.qd - lo.qd) / (2 * H), atol=2e-3)
        assert_trunk_and_feet_rates(lo, mid, hi, H)
        assert np.allclose(world_feet_from_joints(mid), mid.foot_positions, atol=1e-9)


@pytest.mark.parametrize("name", ["tripod", "tilted"])
def test_offset_moves_the_trunk_and_keeps_the_feet_in_the_world(planners, name):
    planner = planners[name]
    cfg = planner.config
    offset = BodyOffset((0.03, 0.0, 0.0), (0.05, 0.0, 0.0), (-0.04, 0.0, 0.0))
    rt = planner.terrain_rotation
    for t in np.linspace(1.0, 3.0, 9) * planner.phase_duration:  # after the first tilt
        plain, shifted = planner.sample(t), planner.sample(t, offset)
        assert np.allclose(shifted.body_position, plain.body_position + 0.03 * rt[:, 2])
        tilt = rt @ attitude_matrix(cfg.body_roll + 0.05, cfg.body_pitch - 0.04)
        assert np.allclose(shifted.body_rotation, tilt)
        assert np.array_equal(shifted.foot_positions, plain.foot_positions)
        assert np.allclose(world_feet_from_joints(shifted), plain.foot_positions, atol=1e-9)
        assert np.abs(shifted.q - plain.q).max() > 0.01
        assert np.array_equal(shifted.stance, plain.stance)


def test_rate_scales_the_planned_derivatives(planners):
    planner = planners["tilted"]
    sigma, sigma_dot = 1.3, -0.7
    for t in np.linspace(0.05, 2.9, 12) * planner.phase_duration:
        plain, fast = planner.sample(t), planner.sample(t, rate=(sigma, sigma_dot))
        assert np.array_equal(fast.q, plain.q)
        assert np.allclose(fast.qd, sigma * plain.qd, rtol=1e-12, atol=1e-12)
        assert np.allclose(fast.qdd, sigma**2 * plain.qdd + sigma_dot * plain.qd, atol=1e-9)
        assert np.allclose(fast.body_velocity, sigma * plain.body_velocity, atol=1e-12)
        acc = sigma**2 * plain.body_acceleration + sigma_dot * plain.body_velocity
        assert np.allclose(fast.body_acceleration, acc, atol=1e-12)
        alpha = sigma**2 * plain.body_angular_acceleration + sigma_dot * plain.body_angular_velocity
        assert np.allclose(fast.body_angular_acceleration, alpha, atol=1e-12)
        assert np.allclose(fast.foot_velocities, sigma * plain.foot_velocities, atol=1e-12)


def test_offset_applies_to_the_held_end_pose(planners):
    planner = planners["tilted"]
    held = planner.sample(planner.duration + 0.5)
    raised = planner.sample(planner.duration + 0.5, BodyOffset((0.02, 0.0, 0.0)), (2.0, 0.0))
    normal = planner.terrain_rotation[:, 2]
    assert np.allclose(raised.body_position, held.body_position + 0.02 * normal)
    assert raised.phase_index == planner.n_phases and np.allclose(raised.qd, 0.0)


@pytest.mark.parametrize(
    "offset", [BodyOffset((0.4, 0, 0)), BodyOffset((-0.6, 0, 0)), BodyOffset(ZERO, (0.7, 0, 0))]
)
def test_out_of_workspace_offsets_raise_naming_the_leg(planners, offset):
    planner = planners["tripod"]
    with pytest.raises(ValueError, match=r"with the trunk offset: leg (LF|LM|LH|RF|RM|RH) at"):
        for t in np.linspace(0.0, 2 * planner.phase_duration, 41):
            planner.sample(t, offset)
    planner.sample(0.3)  # the plan itself is untouched


@pytest.mark.parametrize(
    "offset, rate, match",
    [
        (((math.nan, 0, 0), ZERO, ZERO), None, "offset height"),
        ((ZERO, (0, math.inf, 0), ZERO), None, "offset roll"),
        ((ZERO, ZERO, (1, 2)), None, "offset pitch"),
        ((ZERO, ZERO), None, "offset must be"),
        (None, (math.nan, 0.0), "rate"),
        (None, (1.0,), "rate"),
    ],
)
def test_malformed_offsets_and_rates_raise(planners, offset, rate, match):
    with pytest.raises(ValueError, match=match):
        planners["tripod"].sample(0.2, offset, rate)


def test_reachable_offsets_cover_a_useful_box(planners):
    """Constant offsets of +-0.1 m and +-0.2 rad (all corners) keep the tripod reachable."""
    planner = planners["tripod"]
    times = np.linspace(0.0, 4 * planner.phase_duration, 161)
    lo, hi = robot.joint_limits()
    for h in (-0.1, 0.1):
        for roll in (-0.2, 0.2):
            for pitch in (-0.2, 0.2):
                offset = BodyOffset((h, 0.0, 0.0), (roll, 0.0, 0.0), (pitch, 0.0, 0.0))
                for t in times:
                    sample = planner.sample(t, offset)
                    assert np.all((sample.q >= lo - 1e-9) & (sample.q <= hi + 1e-9))


def test_a_blended_modulation_moves_smoothly_and_integrates_its_clock_rate():
    """:func:`offsets.blend` (the body env's action blend): start and target values at the
    ends of the period with zero rate and acceleration there, rows that are the value's
    derivatives, a clock τ whose rate is the blended σ; :func:`offsets.blended_modulation`
    lays out (σ, height, pitch, roll) as :func:`offsets.modulation` does."""
    start, target = np.array([0.8, 0.01, -0.02, 0.03]), np.array([1.3, -0.05, 0.07, -0.1])
    clock, period = np.array([2.0, 1.7]), 0.1  # the blend starts at t0 = 2 s, τ0 = 1.7 s
    delta, values = target - start, np.empty((3, 4))

    def at(t):
        tau = offsets.blend(t, period, clock, start, delta, values)
        return tau, values.copy()

    for t, expected in ((1.9, start), (2.0, start), (2.1, target), (2.5, target)):
        tau, v = at(t)
        np.testing.assert_allclose(v[0], expected, rtol=0, atol=1e-15)
        assert not v[1:].any()  # at rest at both ends and outside the period
    for t in np.linspace(2.01, 2.09, 7):
        (_, lo), (_, mid), (_, hi) = at(t - H), at(t), at(t + H)
        np.testing.assert_allclose(mid[1], (hi[0] - lo[0]) / (2 * H), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(mid[2], (hi[1] - lo[1]) / (2 * H), rtol=1e-5, atol=1e-5)
    times = np.linspace(2.0, 2.3, 30001)
    sigma = np.array([at(t)[1][0, 0] for t in times])
    integral = clock[1] + np.sum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(times))
    assert at(2.3)[0] == pytest.approx(integral, abs=1e-9)
    assert at(1.9)[0] == pytest.approx(clock[1] - 0.1 * start[0], abs=1e-15)
    out = np.empty(offsets.MODULATION_SIZE)
    tau = offsets.blended_modulation(2.04, period, clock, start, delta, values, out)
    v = at(2.04)[1]
    rate = (v[0, 0], v[1, 0])
    offset = BodyOffset(tuple(v[:, 1]), tuple(v[:, 3]), tuple(v[:, 2]))
    np.testing.assert_array_equal(out, offsets.modulation(offset, rate))
    assert tau == at(2.04)[0]
    assert offsets.from_modulation(out) == (offset, rate)


def _samples(planner, t, values) -> bool:
    """Whether :meth:`Planner.sample` at ``t`` with the modulation ``values`` succeeds."""
    try:
        planner.sample(t, *offsets.from_modulation(values))
    except ValueError:
        return False
    return True


@pytest.mark.parametrize("name", ["tripod", "tilted", "continuous"])
def test_in_reach_answers_as_sample_raises(name):
    """:meth:`Planner.in_reach` is True exactly where :meth:`Planner.sample` with the same
    modulation returns, on twin planners asked in the same order (each builds its new
    phases itself): offsets inside and beyond the legs' reach, clock rates, times in every
    phase and after a finite plan's end, NaN, inf and overflowing offsets, negative times."""
    asked, sampled = make_planner(name), make_planner(name)
    rng = np.random.default_rng(3)
    end = 8 * asked.phase_duration
    answers = []
    for _ in range(300):
        t = float(rng.uniform(0.0, end))
        height, roll, pitch = rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)
        rate = (float(rng.uniform(0.5, 1.5)), float(rng.uniform(-2.0, 2.0)))
        offset = BodyOffset((height, 0.1, 0.5), (roll, -0.2, 0.0), (pitch, 0.0, 1.0))
        values = offsets.modulation(offset, rate)
        answer = asked.in_reach(t, values)
        assert answer == _samples(sampled, t, values), (t, values)
        answers.append(answer)
    assert 0.1 < np.mean(answers) < 0.9  # both answers were tested
    values = offsets.modulation()
    assert asked.in_reach(0.2, values)
    for t in (-0.1, math.nan, math.inf):
        assert not asked.in_reach(t, values) and not _samples(sampled, t, values)
    for entries in ({3: math.nan}, {1: math.inf}, {3: 1e308, 4: 1e308}):  # the last: h' + h''
        values = offsets.modulation()  # overflows, finite each
        for i, bad in entries.items():
            values[i] = bad
        assert not asked.in_reach(0.2, values) and not _samples(sampled, 0.2, values)


def test_in_reach_is_false_where_the_next_phase_cannot_be_built():
    """A configuration whose phases leave the legs' workspace: the sample of a new phase
    raises, and in_reach says False there (the phase is not handed out)."""
    config = PlannerConfig()
    asked, sampled = Planner(config, n_phases=None), Planner(config, n_phases=None)
    for planner in (asked, sampled):
        planner.sample(0.1)
        planner.set_config(dataclasses.replace(config, body_height=0.95 * 0.75, step_length=0.4))
    t = 1.5 * asked.phase_duration  # in phase 1, not built yet
    assert not _samples(sampled, t, offsets.modulation())
    assert not asked.in_reach(t, offsets.modulation())
