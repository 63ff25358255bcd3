"""The commanded speed over an episode: held, stepped at random times, or a given profile.

An env's ``speed_schedule`` argument picks one (:func:`schedule_from_arg`); at each reset the
env makes the episode's :class:`SpeedCommand`, a step function of the time since reset, from
the episode's initial command (drawn from ``speed`` as before) and that schedule.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hexapod_env.checks import check_real, is_real
from hexapod_env.envs.ranges import real_range

MIN_SPEED, MAX_SPEED = 0.05, 0.5
"""Range of every commanded speed [m/s] (the ``speed`` argument's)."""
PREVIEW_HORIZON = 10.0
"""Longest time to the next command change the observation reports [s]: a change further
ahead (or none at all) reads as this horizon."""
MAX_HOLD = 60.0
"""Longest mean hold time of :class:`RandomSpeedSteps` [s]."""


@dataclass(frozen=True)
class RandomSpeedSteps:
    """The commanded speed steps to new values at random times within an episode.

    Each command is held for ``min_hold + X`` seconds, X exponential with mean
    ``mean_hold − min_hold`` (so the mean hold is ``mean_hold``); the next command is drawn
    uniformly from ``speeds``, or, where that is None, from the env's ``speed`` range, which
    must then be a (low, high) range with low < high. The hold times and speeds come from the
    env's ``np_random`` (drawn as the episode reaches them, one change ahead of the present,
    which the observation reports).

    Attributes:
        mean_hold: Mean time a command is held [s], within [``min_hold``, 60].
        min_hold: Shortest time a command is held [s], within (0, 60].
        speeds: (low, high) range the new commands are drawn from [m/s], within [0.05, 0.5]
            with low < high; None (the default): the env's ``speed`` range. With it, the
            env's ``speed`` sets only the initial command, so an evaluation can start every
            episode at one command and still step it over the whole range.
    """

    mean_hold: float = 4.0
    min_hold: float = 1.0
    speeds: tuple[float, float] | None = None

    def __post_init__(self):
        check_real(
            "RandomSpeedSteps.min_hold", self.min_hold, 0.0, MAX_HOLD, low_open=True, unit="s"
        )
        check_real("RandomSpeedSteps.mean_hold", self.mean_hold, self.min_hold, MAX_HOLD, unit="s")
        if self.speeds is not None:
            where = (
                f"RandomSpeedSteps.speeds must be a (low, high) range with low < high within "
                f"[{MIN_SPEED:g}, {MAX_SPEED:g}] m/s, got {self.speeds!r}"
            )
            try:  # a number reads as (v, v), refused below as no range
                lo, hi = real_range(
                    "RandomSpeedSteps.speeds", self.speeds, MIN_SPEED, MAX_SPEED, "m/s"
                )
            except TypeError:
                raise TypeError(where) from None
            if not hi > lo:
                raise ValueError(where)
            object.__setattr__(self, "speeds", (lo, hi))


@dataclass(frozen=True)
class SpeedProfile:
    """Given steps of the commanded speed: from the episode's initial command (the ``speed``
    argument's) to ``changes[i][1]`` at time ``changes[i][0]`` after reset.

    Attributes:
        changes: ((time [s], speed [m/s]), ...): times finite, > 0 and strictly increasing;
            speeds within [0.05, 0.5] m/s. At least one change.
    """

    changes: tuple[tuple[float, float], ...]

    def __post_init__(self):
        raw = self.changes
        if isinstance(raw, str | bytes) or not isinstance(raw, Sequence):
            raise TypeError(
                f"speed profile must be a sequence of (time [s], speed [m/s]) pairs, got {raw!r}"
            )
        if len(raw) == 0:
            raise ValueError("speed profile must hold at least one (time [s], speed [m/s]) pair")
        pairs = []
        for i, pair in enumerate(raw):
            if isinstance(pair, str | bytes) or np.ndim(pair) != 1 or len(pair) != 2:
                raise TypeError(
                    f"speed profile entry {i} must be a (time [s], speed [m/s]) pair, got {pair!r}"
                )
            t = check_real(
                f"speed profile time {i}", pair[0], 0.0, math.inf, low_open=True, unit="s"
            )
            v = check_real(f"speed profile speed {i}", pair[1], MIN_SPEED, MAX_SPEED, unit="m/s")
            if pairs and not t > pairs[-1][0]:
                raise ValueError(
                    f"speed profile times must increase strictly, got {pairs[-1][0]!r} then {t!r} "
                    f"(entry {i})"
                )
            pairs.append((t, v))
        object.__setattr__(self, "changes", tuple(pairs))


def schedule_from_arg(value) -> RandomSpeedSteps | SpeedProfile | None:
    """The schedule an env's ``speed_schedule`` argument gives.

    None or False: none (the command is held all episode, as before); True: a
    :class:`RandomSpeedSteps` with its defaults; a :class:`RandomSpeedSteps` or a
    :class:`SpeedProfile` as it is; a sequence of (time [s], speed [m/s]) pairs: that
    :class:`SpeedProfile`.

    Raises:
        TypeError: any other type (a number, a string, a dict).
        ValueError: from :class:`SpeedProfile` (empty, unsorted, out of range, NaN).
    """
    if value is None or value is False:
        return None
    if value is True:
        return RandomSpeedSteps()
    if isinstance(value, RandomSpeedSteps | SpeedProfile):
        return value
    if isinstance(value, str | bytes | dict) or is_real(value) or not isinstance(value, Sequence):
        raise TypeError(
            "speed_schedule must be None, True (random steps), a RandomSpeedSteps, a "
            f"SpeedProfile or a sequence of (time [s], speed [m/s]) pairs, got {value!r}"
        )
    return SpeedProfile(tuple(value))


class SpeedCommand:
    """The commanded speed of one episode: a step function of the time since reset.

    Args:
        initial: The command from reset on [m/s].
        changes: (time [s], speed [m/s]) pairs, times increasing: the command steps to
            ``speed`` at ``time`` (and holds it from then on).
        draw: Where more changes come from (random steps): called with the last change's
            time [s], it returns the next change; None: no changes after ``changes``.
    """

    def __init__(
        self,
        initial: float,
        changes: Sequence[tuple[float, float]] = (),
        draw: Callable[[float], tuple[float, float]] | None = None,
    ):
        self._times = [0.0] + [float(t) for t, _ in changes]
        self._speeds = [float(initial)] + [float(v) for _, v in changes]
        self._draw = draw

    def _reach(self, t: float) -> None:
        """Draw changes until one lies after ``t`` [s] (random steps only)."""
        if not math.isfinite(t):
            return
        while self._draw is not None and self._times[-1] <= t:
            time, speed = self._draw(self._times[-1])
            self._times.append(time)
            self._speeds.append(speed)

    def _index(self, t: float) -> int:
        """Index of the command in force at time ``t`` [s]."""
        self._reach(t)
        return max(bisect.bisect_right(self._times, t) - 1, 0)

    def at(self, t: float) -> float:
        """The command in force at time ``t`` [s] since reset [m/s]."""
        return self._speeds[self._index(t)]

    def mean(self, t0: float, t1: float) -> float:
        """The time-weighted mean command over [t0, t1] [m/s]; the command at ``t1`` where
        none changes within (t0, t1] (a held command exactly, so a step without a change
        charges the very same number)."""
        i0, i1 = self._index(t0), self._index(t1)
        if i0 == i1 or not t1 > t0:
            return self._speeds[i1]
        total, start = 0.0, t0
        for i in range(i0, i1 + 1):
            end = self._times[i + 1] if i < i1 else t1
            total += self._speeds[i] * (end - start)
            start = end
        return total / (t1 - t0)

    def next_change(self, t: float) -> tuple[float, float] | None:
        """The first change after time ``t`` [s]: (its time [s], its speed [m/s]), or None."""
        i = self._index(t)
        if i + 1 < len(self._times):
            return self._times[i + 1], self._speeds[i + 1]
        return None

    def preview(self, t: float) -> tuple[float, float]:
        """(next command [m/s], time until it [s]) at time ``t`` [s], the time clipped to
        :data:`PREVIEW_HORIZON`; with no change ahead, the current command and the horizon."""
        change = self.next_change(t)
        if change is None:
            return self.at(t), PREVIEW_HORIZON
        return change[1], min(change[0] - t, PREVIEW_HORIZON)


def episode_command(
    schedule: RandomSpeedSteps | SpeedProfile | None,
    initial: float,
    speed_range: tuple[float, float],
    rng: np.random.Generator,
) -> SpeedCommand:
    """The :class:`SpeedCommand` of an episode starting at ``initial`` [m/s] under
    ``schedule``; random steps draw from ``rng`` within the schedule's own ``speeds`` or,
    where it has none, ``speed_range`` [m/s]."""
    if schedule is None:
        return SpeedCommand(initial)
    if isinstance(schedule, SpeedProfile):
        return SpeedCommand(initial, schedule.changes)
    draws = schedule.speeds or speed_range
    return SpeedCommand(initial, (), RandomChanges(schedule, draws, rng))


class RandomChanges:
    """The next change of :class:`RandomSpeedSteps` after a given time, drawn from ``rng``
    (a plain object, so that an env holding it pickles and copies).

    Args:
        steps: The hold-time distribution. speed_range: (low, high) of the new speeds [m/s].
        rng: Where the draws come from (the env's ``np_random``).
    """

    def __init__(
        self, steps: RandomSpeedSteps, speed_range: tuple[float, float], rng: np.random.Generator
    ):
        self.steps, self.speed_range, self.rng = steps, speed_range, rng

    def __call__(self, time: float) -> tuple[float, float]:
        """(time [s], speed [m/s]) of the change after one at ``time`` [s]."""
        steps, rng = self.steps, self.rng
        extra = steps.mean_hold - steps.min_hold
        hold = steps.min_hold + (float(rng.exponential(extra)) if extra > 0 else 0.0)
        return time + hold, float(rng.uniform(*self.speed_range))
