"""Body-trajectory environment: actions at 10 Hz shape the trunk path over the energy QP."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from gymnasium import spaces

from hexapod_env.envs import phasing, task
from hexapod_env.envs.base import ElSpiderBase
from hexapod_env.envs.gait import gait_ranges
from hexapod_env.envs.ranges import ActionRange, map_action
from hexapod_env.planner import PlannerConfig
from hexapod_env.planner.offsets import (
    MODULATION_SIZE,
    blended_modulation,
    from_modulation,
    modulation_at,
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


class TrajectoryModulator:
    """Blends trunk offsets and the planner's clock rate between action targets.

    Over one action period every quantity moves from its previous target to the new one
    along a quintic (zero rate and acceleration at both ends), so the trunk trajectory stays
    C² however the policy acts. Planner time advances at rate σ(t): τ = ∫ σ dt, and every
    target's σ is > 0, so τ never decreases (:attr:`clock_runs_forward`).
    """

    clock_runs_forward = True
    """Planner time never decreases with real time (the walker counts held steps by it)."""

    def __init__(self):
        self._values = np.empty((3, 4))  # (value, rate, acceleration) of the four quantities
        self._blended = np.empty(MODULATION_SIZE)  # the same as a modulation
        self._scratch = np.empty(MODULATION_SIZE)
        self._kernel_values = np.empty((3, 4))  # compiled_modulation's blend, apart
        self.reset()

    def reset(self) -> None:
        # Blend start and change of (speed scale, height, pitch, roll); the blend's (t0, τ0).
        self._start = np.array([1.0, 0.0, 0.0, 0.0])
        self._delta = np.zeros(4)
        self._clock = np.zeros(2)
        self._time, self._tau = math.nan, math.nan  # the time last blended, its τ

    def __copy__(self):
        """A copy with blend buffers of its own (the blend kept per time is in them)."""
        copy = object.__new__(type(self))
        copy.__dict__.update(self.__dict__)
        copy._values, copy._blended = self._values.copy(), self._blended.copy()
        copy._scratch = self._scratch.copy()
        copy._kernel_values = self._kernel_values.copy()
        return copy

    def _blend(self, t: float) -> float:
        """The blend at time ``t`` [s] in ``_values`` and ``_blended``; returns τ(t) [s]
        (:func:`~hexapod_env.planner.offsets.blended_modulation`, once per time: a solve
        step asks for the stance, the modulation and the held steps at one time)."""
        if t != self._time:
            start, delta, values = self._start, self._delta, self._values
            out = self._blended
            self._tau = blended_modulation(t, ACTION_PERIOD, self._clock, start, delta, values, out)
            self._time = t
        return self._tau

    def set_target(self, t: float, values: np.ndarray) -> None:
        """From time ``t`` [s], blend towards ``values`` (speed scale [-], height offset
        [m], pitch and roll offsets [rad]) over :data:`ACTION_PERIOD`.

        Raises:
            ValueError: if the speed scale is not > 0 (planner time must run forward).
        """
        if not values[0] > 0.0:
            raise ValueError(f"speed scale must be > 0, got {values[0]!r}")
        tau = self._blend(t)
        self._start = self._values[0].copy()
        self._delta = np.asarray(values, dtype=float) - self._start
        self._clock = np.array([t, tau])
        self._time = math.nan  # the blend has changed

    def values(self, t: float) -> tuple[tuple[float, ...], ...]:
        """Blended (value, rate, acceleration) of the four quantities at time ``t``, as float
        4-tuples (speed scale, height, pitch, roll) (:meth:`_blend`, compiled)."""
        self._blend(t)
        return tuple(tuple(row) for row in self._values.tolist())

    def planner_time(self, t: float) -> float:
        """Planner time τ(t) = τ0 + ∫ σ dt [s]."""
        return self._blend(t)

    def stance_mask(self, planner, t: float) -> np.ndarray:
        """Stance mask of the plan at real time ``t`` (:meth:`Planner.stance_mask`)."""
        return planner.stance_mask(self._blend(t))

    def modulation(self, t: float, out: np.ndarray) -> float:
        """The blended offsets and clock rate at real time ``t`` [s] written into ``out``
        (11,) as :func:`~hexapod_env.planner.offsets.modulation` lays them out; returns the
        planner time τ(t) [s]."""
        tau = self._blend(t)
        out[:] = self._blended
        return tau

    def compiled_modulation(self) -> tuple | None:
        """:meth:`modulation` as a compiled call, for callers that step without Python
        between the targets (the walker's compiled loop): ``(kernel, args)`` with
        ``kernel(t, args, out)`` writing into ``out`` (11,) what :meth:`modulation` writes
        at time ``t`` [s] and returning τ(t) [s]
        (:func:`~hexapod_env.planner.offsets.modulation_at`). Valid until the next
        :meth:`set_target` or :meth:`reset`; it leaves this modulator's own blend alone.
        None where a subclass or the instance replaces :meth:`modulation`,
        :meth:`planner_time`, :meth:`stance_mask` or the blend behind them (the kernel would
        not follow it)."""
        for name in _COMPILED_METHODS:
            if name in self.__dict__ or getattr(type(self), name) is not _COMPILED_METHODS[name]:
                return None
        args = (ACTION_PERIOD, self._clock, self._start, self._delta, self._kernel_values)
        return modulation_at, args

    def in_reach(self, planner, t: float) -> bool:
        """Whether :meth:`sample` at real time ``t`` [s] succeeds, its targets in reach and
        within the joint limits (:meth:`~hexapod_env.planner.Planner.in_reach`)."""
        tau = self.modulation(t, self._scratch)
        return planner.in_reach(tau, self._scratch)

    def sample(self, planner, t: float):
        """Plan sample at real time ``t`` with the blended offsets and clock rate (those of
        :meth:`modulation`)."""
        tau = self.modulation(t, self._scratch)
        return planner.sample(tau, *from_modulation(self._scratch))


_COMPILED_METHODS = {
    name: getattr(TrajectoryModulator, name)
    for name in ("modulation", "planner_time", "stance_mask", "_blend")
}
"""The methods :meth:`TrajectoryModulator.compiled_modulation` compiles, as defined here."""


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


BODY_V1_ACTIONS = (
    ActionRange("speed_scale", 0.6, 1.0, 1.4, "-"),
    ActionRange("height_offset", -0.08, 0.0, 0.05, "m"),
    ActionRange("pitch_offset", -0.1, 0.0, 0.1, "rad"),
    ActionRange("roll_offset", -0.1, 0.0, 0.1, "rad"),
    ActionRange("step_length", 0.06, 0.1, 0.25, "m"),
    ActionRange("step_height", 0.03, 0.08, 0.12, "m"),
    ActionRange("body_height", 0.42, 0.525, 0.75, "m"),
    ActionRange("stance_width", -0.25, 0.0, 0.12, "m"),
)
"""Action dimensions of v1: v0's four trunk targets, then the upcoming steps' plan (as
``ElSpiderGait-v1``'s rows): name, physical value at −1, 0 (nominal) and +1, unit."""

_STEP_ROWS = ("step_length", "step_height", "body_height", "stance_width")
"""The rows of :data:`BODY_V1_ACTIONS` that set the upcoming phases' planner configuration."""

_TRUNK_ROWS = ("speed_scale", "height_offset", "pitch_offset", "roll_offset")
"""The rows of :data:`BODY_V1_ACTIONS` the trajectory modulator blends, in its order."""

MAX_TRUNK_CHANGE = np.array([0.05, 0.005, 0.01, 0.01])
"""Largest change of the trunk targets per action period (clock rate [-], height [m], pitch
and roll [rad]): rates of 0.5 /s, 0.05 m/s and 0.1 rad/s. Each period blends rest to rest, so
a height step of 5 mm peaks at 2.9 m/s² (5.77 Δh / 0.1²): the trunk path stays within what the
legs can push, however the policy acts."""

NOMINAL_TRUNK = (1.0, 0.0, 0.0, 0.0)
"""The nominal trunk target: clock rate 1, no height, pitch or roll offset."""

OFFSET_CHECKS = (0.25, 0.5, 0.75, 1.0)
"""Fractions of the action period at which a new trunk target is checked for reach [-]."""


class ElSpiderBodyV1Env(ElSpiderBodyEnv):
    """ElSpider hexapod: shape the trunk path and the footholds at 10 Hz (``ElSpiderBody-v1``).

    ## Description
    :class:`ElSpiderBodyEnv`'s trunk targets (clock rate, height, pitch and roll offsets,
    each blended along a quintic over the 0.1 s), rate-limited: each moves at most
    :data:`MAX_TRUNK_CHANGE` per period towards the action's value (0.5 /s, 0.05 m/s,
    0.1 rad/s; in v0 a target jumps anywhere in its range within 0.1 s, at tens of m/s² that
    the contacts cannot hold). Then the plan of the upcoming steps: step
    length, step height, body height and stance width. A phase's plan is fixed when it
    starts, by the action in force then; the running phase is never re-planned, so the plan
    stays continuous (the planner moves the trunk to a new body height from rest to rest
    within the phase). Every phase that starts within an action's period (in planner
    time, at the clock rate the action sets) is planned when the action arrives and checked
    for reach and joint limits; an unreachable one is replaced by the nominal phase or a
    recovery step, as in :class:`~hexapod_env.envs.gait.ElSpiderGaitEnv`
    (:mod:`hexapod_env.envs.phasing`). The new trunk target is then checked at
    :data:`OFFSET_CHECKS` of the period. Where the trunk would leave the legs' reach, it
    holds its current offsets and clock rate for the period instead, or failing that
    blends back to the nominal trunk; where none of them stays in reach, the episode ends
    (``"plan_unreachable"``). The zero action is the paper's nominal plan, step for step
    the same walk as ``ElSpiderBody-v0``'s zero action ("pure QP" baseline).

    ## Action Space
    ``Box(-1, 1, (8,), float32)``, piecewise-linear with 0 nominal:

    | # | action | −1 | 0 | +1 | unit |
    |---|--------|----|---|----|------|
    | 0 | speed scaling (planner clock rate) | 0.6 | 1.0 | 1.4 | - |
    | 1 | trunk height offset along the terrain normal | −0.08 | 0 | 0.05 | m |
    | 2 | trunk pitch offset (positive: nose down) | −0.1 | 0 | 0.1 | rad |
    | 3 | trunk roll offset | −0.1 | 0 | 0.1 | rad |
    | 4 | step length of the upcoming steps (× 0.8 for wave) | 0.06 | 0.10 | 0.25 | m |
    | 5 | step height of the upcoming steps | 0.03 | 0.08 | 0.12 | m |
    | 6 | body height of the upcoming steps above the terrain | 0.42 | 0.525 | 0.75 | m |
    | 7 | stance width of the upcoming footholds (< 0: nearer the trunk) | −0.25 | 0 | 0.12 | m |

    A phase lasts its step length over the commanded speed in planner time, so at clock
    rate 1 longer steps keep the commanded speed. Values outside [−1, 1] are clipped; NaN or
    inf raise ``ValueError``; entries that are not real numbers raise ``TypeError``. A valid
    action never raises. ``info`` gives ``phase_sources`` (the source of each phase planned
    in the step: "action", "nominal" or "recovery"), ``trunk_source`` ("action", "hold" or
    "nominal") and ``unreachable_action`` (True if either fell back).

    ## Observation Space
    :class:`ElSpiderBodyEnv`'s, then ``episode_speed``: the trunk's average speed along the
    slope since reset [m/s] (0 at reset); ``Box(-inf, inf, (57,), float32)``. With a
    ``speed_schedule``, 60 entries: the two preview entries, ``episode_speed``, then
    ``episode_command``, the time-weighted mean commanded speed since reset [m/s]. With
    ``observe_terrain``, the terrain entries come before ``episode_speed``.

    ## Rewards
    :class:`ElSpiderBodyEnv`'s terms, except that ``reward_speed`` charges the error of the
    average speed since reset against the mean command since reset (the command itself
    without a schedule), not of the step's own 0.1 s average. Under a
    stop-and-go plan the trunk's speed swings within every phase, and the mean of a
    quadratic charged on 0.1 s windows is smallest for a walk slower than commanded (for
    windows of relative speed s·x with mean s and variance s²σ², E[(s x − 1)²] is least at
    s = 1/(1 + σ²) < 1); the average since reset has no such bias, and it is what the
    speed target is judged on.

    ## Starting State, Episode End, Arguments
    As :class:`ElSpiderBodyEnv`, with ``max_episode_steps=300`` (30 s) when made with
    gym.make: long enough that the start from rest and the change to the policy's stance
    weigh little in an episode's CoT. The episode also ends with ``"plan_unreachable"``
    where no phase or no trunk target is reachable (``trunk_source`` is then "").

    ## Version History
    - v1: the upcoming steps' plan (footholds and body height) in the action; rate-limited
      trunk targets; the speed term on the average speed since reset against the command's,
      which the observation gains; 30 s episodes.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.action_ranges = gait_ranges(BODY_V1_ACTIONS, self.gait)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.action_ranges),), np.float32)
        extra = {"episode_speed": 1}
        if self.speed_schedule is not None:
            extra["episode_command"] = 1
        self.observation_structure = {**self.observation_structure, **extra}
        size = sum(self.observation_structure.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)

    def on_reset(self) -> None:
        super().on_reset()
        self._next_phase = 1  # phase 0, the nominal start-up, was handed out by reset
        self._episode_start = (self.walker.trunk_advance(), self.walker.time)

    def episode_speed(self) -> float:
        """The trunk's average speed along the slope since reset [m/s] (0 at reset)."""
        x0, t0 = self._episode_start
        elapsed = self.walker.time - t0
        return (self.walker.trunk_advance() - x0) / elapsed if elapsed > 0.0 else 0.0

    def episode_command(self) -> float:
        """The time-weighted mean commanded speed since reset [m/s] (the command at reset)."""
        return self.command.mean(self._episode_start[1], self.walker.time)

    def follow_command(self) -> None:
        """Nothing: each phase is planned at the command in force when its action arrives
        (:meth:`foothold_config` and the fallbacks)."""

    def reward_terms(
        self, cot: float, speed: float, ended: bool, commanded: float | None = None
    ) -> dict:
        """The body env's terms, with the speed term charged on :meth:`episode_speed`
        against :meth:`episode_command`."""
        terms = super().reward_terms(cot, speed, ended, commanded)
        goal = self.episode_command()
        v = task.bounded_speed(self.episode_speed(), goal)
        terms["reward_speed"] = self.weights.speed_term(v, goal)
        return terms

    def observation_extra(self) -> tuple[float, ...]:
        """:meth:`episode_speed`, then with a speed schedule :meth:`episode_command`."""
        if self.speed_schedule is None:
            return (self.episode_speed(),)
        return self.episode_speed(), self.episode_command()

    def foothold_config(self, values: dict) -> PlannerConfig:
        """The planner configuration of the upcoming phases for an action's values.

        Raises:
            ValueError: where a value lies outside the planner's ranges.
        """
        steps = {name: values[name] for name in _STEP_ROWS}
        return dataclasses.replace(self.nominal_config(self.commanded_speed), **steps)

    def step(self, action):
        a = self.check_action(action)
        values = map_action(self.action_ranges, a)
        t = self.walker.time
        self.modulator.set_target(t, self.trunk_goal(t, values))
        sources = self._plan_footholds(t, values)
        trunk = self._choose_trunk(t)
        extra = {
            "speed_scale": self.modulator.values(t + ACTION_PERIOD)[0][0],
            "phase_sources": sources,
            "trunk_source": trunk,
            "unreachable_action": trunk != "action" or any(s != "action" for s in sources),
        }
        self._step_index += 1
        if "" in sources or not trunk:  # nothing reachable from here: walk no further
            self.walker.stop("plan_unreachable")
            seg = {"energy": 0.0, "distance": 0.0, "duration": 0.0, "solver_failures": 0}
        else:
            seg = self.run_walker(self._step_index * ACTION_PERIOD)
        return self.finish_step(seg, extra)

    def trunk_goal(self, t: float, values: dict) -> np.ndarray:
        """The trunk target of this period: the action's, moved at most
        :data:`MAX_TRUNK_CHANGE` from where the trunk is at ``t`` [s]."""
        now = np.array(self.modulator.values(t)[0])
        wanted = np.array([values[name] for name in _TRUNK_ROWS])
        return now + np.clip(wanted - now, -MAX_TRUNK_CHANGE, MAX_TRUNK_CHANGE)

    def _plan_footholds(self, t: float, values: dict) -> tuple[str, ...]:
        """Plan every phase that starts by the end of this action's period; their sources."""
        planner = self.walker.planner
        tau_end = self.modulator.planner_time(t + ACTION_PERIOD)
        try:
            config = (("action", self.foothold_config(values)),)
        except ValueError:  # outside the planner's ranges
            config = ()
        shortest = phasing.shortest_step(self.action_ranges)
        nominal = self.nominal_config(self.commanded_speed)
        sources = []
        k = self._next_phase
        while planner.phase_start_time(k) <= tau_end and (
            planner.n_phases is None or k < planner.n_phases
        ):
            fallbacks = phasing.recovery_configs(planner, k, nominal, shortest)
            source = phasing.plan_phase(planner, k, config + fallbacks)
            sources.append(source)
            if not source:
                break
            k += 1
        self._next_phase = k
        return tuple(sources)

    def _choose_trunk(self, t: float) -> str:
        """Keep the action's trunk target if the plan stays in reach over the period with
        it, else the first of: hold the trunk's current offsets and clock rate ("hold"),
        or blend to the nominal trunk ("nominal"); returns which. Where none stays in
        reach, returns ``""`` (with the nominal target set)."""
        action = self.modulator.values(t + ACTION_PERIOD)[0]  # the goal of the new target
        held = self.modulator.values(t)[0]
        for source, goal in (("action", action), ("hold", held), ("nominal", NOMINAL_TRUNK)):
            self.modulator.set_target(t, np.array(goal))
            if self._trunk_reachable(t):
                return source
        return ""

    def _trunk_reachable(self, t: float) -> bool:
        """Whether the plan with the modulator's target stays in reach over the period."""
        planner, modulator = self.walker.planner, self.modulator
        return all(modulator.in_reach(planner, t + u * ACTION_PERIOD) for u in OFFSET_CHECKS)
