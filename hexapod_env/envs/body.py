"""Body-trajectory environment: actions at 10 Hz shape the trunk path over the energy QP."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from hexapod_env.envs.base import ElSpiderBase
from hexapod_env.envs.ranges import ActionRange, map_action
from hexapod_env.planner import quintic
from hexapod_env.planner.offsets import (
    MODULATION_SIZE,
    blend,
    blended_modulation,
    from_modulation,
)

BODY_ACTIONS = (
    ActionRange("speed_scale", 0.6, 1.0, 1.4, "-"),
    ActionRange("height_offset", -0.08, 0.0, 0.05, "m"),
    ActionRange("pitch_offset", -0.1, 0.0, 0.1, "rad"),
    ActionRange("roll_offset", -0.1, 0.0, 0.1, "rad"),
)
"""Action dimensions: name, physical value at −1, 0 (nominal) and +1, unit."""

ACTION_PERIOD = 0.1
"""Duration of one env step [s] (10 Hz)."""


def quintic_blend(u: float) -> tuple[float, float, float, float]:
    """The planner's smoothstep quintic (value, two derivatives) and its integral, u ∈ [0, 1]."""
    u2 = u * u
    return (*quintic(u), u2 * u2 * (2.5 - 3.0 * u + u2))


class TrajectoryModulator:
    """Blends trunk offsets and the planner's clock rate between action targets.

    Over one action period every quantity moves from its previous target to the new one
    along a quintic (zero rate and acceleration at both ends), so the trunk trajectory stays
    C² however the policy acts. Planner time advances at rate σ(t): τ = ∫ σ dt.
    """

    def __init__(self):
        self._values = np.empty((3, 4))  # (value, rate, acceleration) of the four quantities
        self._scratch = np.empty(MODULATION_SIZE)
        self.reset()

    def reset(self) -> None:
        # Blend start and change of (speed scale, height, pitch, roll); the blend's (t0, τ0).
        self._start = np.array([1.0, 0.0, 0.0, 0.0])
        self._delta = np.zeros(4)
        self._clock = np.zeros(2)

    def set_target(self, t: float, values: np.ndarray) -> None:
        """From time ``t`` [s], blend towards ``values`` over :data:`ACTION_PERIOD`."""
        tau = blend(t, ACTION_PERIOD, self._clock, self._start, self._delta, self._values)
        self._start = self._values[0].copy()
        self._delta = np.asarray(values, dtype=float) - self._start
        self._clock = np.array([t, tau])

    def values(self, t: float) -> tuple[tuple[float, ...], ...]:
        """Blended (value, rate, acceleration) of the four quantities at time ``t``, as float
        4-tuples (speed scale, height, pitch, roll) (:func:`~hexapod_env.planner.offsets.blend`,
        compiled: this runs every physics step)."""
        blend(t, ACTION_PERIOD, self._clock, self._start, self._delta, self._values)
        return tuple(tuple(row) for row in self._values.tolist())

    def planner_time(self, t: float) -> float:
        """Planner time τ(t) = τ0 + ∫ σ dt [s]."""
        return blend(t, ACTION_PERIOD, self._clock, self._start, self._delta, self._values)

    def stance_mask(self, planner, t: float) -> np.ndarray:
        """Stance mask of the plan at real time ``t`` (:meth:`Planner.stance_mask`)."""
        return planner.stance_mask(self.planner_time(t))

    def modulation(self, t: float, out: np.ndarray) -> float:
        """The blended offsets and clock rate at real time ``t`` [s] written into ``out``
        (11,) as :func:`~hexapod_env.planner.offsets.modulation` lays them out; returns the
        planner time τ(t) [s]."""
        start, delta, values = self._start, self._delta, self._values
        return blended_modulation(t, ACTION_PERIOD, self._clock, start, delta, values, out)

    def sample(self, planner, t: float):
        """Plan sample at real time ``t`` with the blended offsets and clock rate (those of
        :meth:`modulation`)."""
        tau = self.modulation(t, self._scratch)
        return planner.sample(tau, *from_modulation(self._scratch))


class ElSpiderBodyEnv(ElSpiderBase):
    """ElSpider hexapod: shape the trunk trajectory at 10 Hz (``ElSpiderBody-v0``).

    ## Description
    The walker, planner and energy QP of :class:`~hexapod_env.envs.gait.ElSpiderGaitEnv`,
    with the gait timing fixed at the paper's nominal values. Every 0.1 s the action sets
    targets for the planner's clock rate (speed scaling) and trunk height, pitch and roll
    offsets; each quantity blends to its target along a quintic over the 0.1 s, so the trunk
    path stays smooth. The zero action is the paper's nominal plan ("pure QP" baseline).

    ## Action Space
    ``Box(-1, 1, (4,), float32)``, piecewise-linear with 0 nominal:

    | # | action | −1 | 0 | +1 | unit |
    |---|--------|----|---|----|------|
    | 0 | speed scaling (planner clock rate) | 0.6 | 1.0 | 1.4 | - |
    | 1 | trunk height offset along the terrain normal | −0.08 | 0 | 0.05 | m |
    | 2 | trunk pitch offset (positive: nose down) | −0.1 | 0 | 0.1 | rad |
    | 3 | trunk roll offset | −0.1 | 0 | 0.1 | rad |

    Values outside [−1, 1] are clipped; NaN or inf raise ``ValueError``; entries that are not
    real numbers (strings, booleans, complex) raise ``TypeError``.

    ## Observation Space, Rewards, Starting State, Episode End, Arguments
    As :class:`~hexapod_env.envs.gait.ElSpiderGaitEnv`, with Δt = 0.1 s per step and
    ``max_episode_steps=100`` (10 s) when made with gym.make.

    ## Version History
    - v0: initial release.
    """

    def __init__(self, **kwargs):
        self.modulator = TrajectoryModulator()
        super().__init__(**kwargs)
        self.action_space = spaces.Box(-1.0, 1.0, (len(BODY_ACTIONS),), np.float32)
        self.action_ranges = BODY_ACTIONS

    def on_new_walker(self) -> None:
        self.walker.modulator = self.modulator

    def on_reset(self) -> None:
        self.modulator.reset()
        self._step_index = 0

    def step(self, action):
        a = self.check_action(action)
        values = map_action(BODY_ACTIONS, a)
        t = self.walker.time
        self.modulator.set_target(
            t,
            np.array(
                [
                    values["speed_scale"],
                    values["height_offset"],
                    values["pitch_offset"],
                    values["roll_offset"],
                ]
            ),
        )
        self._step_index += 1
        seg = self.run_walker(self._step_index * ACTION_PERIOD)
        return self.finish_step(seg, {"speed_scale": values["speed_scale"]})

    def gait_position(self) -> float:
        return super().gait_position() if math.isfinite(self.walker.time) else 0.0
