"""One control loop, planner → controller → MuJoCo physics, metering energy (paper Sec. IV).

Usable without Gymnasium::

    walker = Walker(PlannerConfig(speed=0.3), WalkerConfig(controller="energy"))
    result = walker.run_phases(10)
    print(result.average_power, result.cot)

Physics runs at the model's 1 kHz. The planner is sampled and the optimiser term of eq. (41)
recomputed every ``qp_every`` physics steps, and whenever the plan's stance set changes; the
PD term of eq. (41) runs at the physics rate inside MuJoCo's actuators, on references expanded
to second order between samples (:mod:`hexapod_env.walker.actuation`; exact with ``qp_every=1``, the
default). Energy is metered every physics step from the torque the actuators applied and the
joint velocity measured before the step (eq. 12). Falls, MuJoCo warnings and divergence stop
the run with a reason; MuJoCo's silent reset after a bad acceleration is never continued from.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hexapod_env.control import ForceLimits, make_controller
from hexapod_env.control.base import ControlTarget
from hexapod_env.dynamics import make_dynamics
from hexapod_env.energy import EnergyMeter, cost_of_transport
from hexapod_env.model import robot
from hexapod_env.planner import Planner, PlannerConfig
from hexapod_env.planner.offsets import from_modulation
from hexapod_env.walker.actuation import reference_controls, torque_control, use_pd_actuators
from hexapod_env.walker.config import (
    DIVERGED,
    SLIP_EVERY,
    WARNED,
    WalkerConfig,
    WalkResult,
    meter_and_check,
    slip_sample,
    tracking_error,
)
from hexapod_env.walker.fast import FastSolve
from hexapod_env.walker.native import (
    EVENT,
    HAND_BACK,
    HELD,
    SOLVED,
    SOLVED_IN_PYTHON,
    MujocoFatalError,
    NativeLoop,
)
from hexapod_env.walker.plan_state import plan_target, set_plan_state
from hexapod_env.walker.traces import Traces

__all__ = ["SLIP_EVERY", "WalkResult", "Walker", "WalkerConfig"]

PROGRESS_EVERY = 1000
"""Physics steps between two progress calls of :meth:`Walker.run`."""
NATIVE_MIN_STEPS = 8
"""Fewest steps left of an :meth:`Walker.advance` that the compiled loop runs [-]: each run
costs about one physics step more (the walker's MjData replays its last step), so shorter
ones stay in the Python loop."""
NATIVE_MAX_REFERENCE_SHARE = 0.2
"""Largest share of an advance's solve steps taken by the reference path [-] after which
the next advance runs in the Python loop: the compiled loop brings the walker's MjData to
each such step first, which costs more than the loop saves where a fifth of the solves
need it (Body-v0's random actions); the Python loop measures the share as well and hands
the walk back once it falls below. The share is taken over windows of at least
:data:`NATIVE_SHARE_WINDOW` solve steps (a walk's first solves all take the reference path)."""
NATIVE_SHARE_WINDOW = 50
"""Fewest solve steps over which :data:`NATIVE_MAX_REFERENCE_SHARE` is measured [-]."""
NATIVE_MAX_RUN = 2**30
"""Most steps one compiled run takes (its count is a C int) [-]; longer advances run more."""
_NO_FORCES = np.zeros((robot.N_LEGS, 3))
"""Planned forces recorded on held steps (no new distribution was computed)."""
WARNING_NAMES = tuple(mujoco.mjtWarning(i).name for i in range(mujoco.mjtWarning.mjNWARNING.value))


class Walker:
    """Planner, controller and MuJoCo physics in one loop.

    Args:
        planner_config: Gait, speed, posture and slope (``slope_deg`` sets the terrain).
        config: Controller, dynamics backend, QP rate and safety thresholds.
    """

    def __init__(
        self, planner_config: PlannerConfig | None = None, config: WalkerConfig | None = None
    ):
        self.planner_config = planner_config or PlannerConfig()
        self.config = config or WalkerConfig()
        cfg = self.config
        slope = self.planner_config.slope_deg
        self.course = self.planner_config.terrain
        """The terrain course (None: the plane of the slope)."""
        self.model = robot.load_model(slope, cfg.friction, self.course)
        self.data = mujoco.MjData(self.model)
        self.index = robot.RobotIndex(self.model)
        self.dt = float(self.model.opt.timestep)
        self.mass = float(self.model.body_mass.sum())
        self.normal = robot.terrain_normal(slope)
        self.foot_normals = np.tile(self.normal, (robot.N_LEGS, 1))
        """The ground normal under each foot (6, 3), one row per leg, as the controller gets
        it: on a course, the normal under each foot's centre when the stance set last
        changed (feet had just landed); on a plane,
        the plane's (the reference solve then passes :attr:`normal` itself, for all feet)."""
        self.ground = np.zeros((0, 2))
        """The ground profile the fall check measures the trunk height from: breaks (x [m],
        z [m]) of a course (flat beyond them), none on a plane (height along the normal)."""
        if self.course is not None:
            self.ground = self.course.profile()
        self.terrain_rotation = robot.terrain_rotation(slope)
        self.dynamics = make_dynamics(cfg.dynamics, self.model)
        kwargs = {"motors": cfg.motors, "kappa": cfg.kappa}
        if cfg.gains is not None:
            kwargs["gains"] = cfg.gains
        if cfg.controller != "pd":
            kwargs["limits"] = ForceLimits(cfg.controller_friction, cfg.normal_min)
        if cfg.controller in ("energy", "torque"):
            kwargs["solver"] = cfg.solver
        if cfg.controller == "pinv":
            kwargs["variant"] = cfg.pinv_variant
        self.controller = make_controller(cfg.controller, **kwargs)
        ctrl = self.controller
        self._kp, self._kd = ctrl.gains.kp, ctrl.gains.kd  # eq. (41)'s gains, also in MuJoCo
        use_pd_actuators(self.model, self._kp, self._kd, ctrl.tau_limit)
        self.meter = EnergyMeter(self.controller.power_model)
        self._cos_tilt = float(np.cos(np.deg2rad(cfg.fall_tilt_deg)))
        self.modulator = None
        """Optional object with ``sample(planner, t)`` and ``stance_mask(planner, t)``
        replacing the planner's own (:class:`~hexapod_env.envs.body.TrajectoryModulator`).
        One that also has ``modulation(t, out)`` (writing the offset and time scaling at
        ``t`` as :func:`~hexapod_env.planner.offsets.modulation` lays them out, returning the
        planner time, with ``sample`` the planner's sample of exactly those) has its samples
        taken inside the fast solve step. One whose ``clock_runs_forward`` is True promises
        that its planner time never decreases with real time (the count of a block's held
        steps then asks for the stance at the block's last step first). One that also has
        ``compiled_modulation()`` returning ``(kernel, args)``, with ``kernel(t, args, out)``
        a compiled call that writes and returns what ``modulation(t, out)`` does (or None
        where it cannot promise that), lets the compiled loop sample whole phases without
        asking it (:meth:`_open_window`)."""
        self.reset()

    # ----------------------------------------------------------------- state getters
    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self.data.time

    def trunk_height(self) -> float:
        """Trunk-centre height above the terrain plane along its normal [m]; on a course,
        above the ground under it (vertically)."""
        height = float(self.data.qpos[:3] @ self.normal)
        if self.course is not None:
            height -= float(self.course.height_at(self.data.qpos[0], self.data.qpos[1]))
        return height

    def trunk_advance(self) -> float:
        """Trunk-centre position along the terrain's uphill x axis [m]."""
        return float(self.data.qpos[:3] @ self.terrain_rotation[:, 0])

    def foot_positions(self) -> np.ndarray:
        """Foot-sphere centres in the world, (6, 3) [m]."""
        return self.data.site_xpos[self.index.foot_site]

    # ----------------------------------------------------------------------- control
    def reset(self, rng: np.random.Generator | None = None, joint_noise: float = 0.0) -> None:
        """Put the robot in the plan's initial pose (optionally with joint noise [rad]).

        Raises:
            ValueError: if :attr:`planner_config` now names another terrain course than the
                one the model was built for (a new course needs a new walker).
        """
        if self.planner_config.terrain != self.course:
            raise ValueError(
                "planner_config.terrain differs from the course this walker's model was built "
                "for: make a new Walker for a new course"
            )
        self.planner = Planner(self.planner_config)
        mujoco.mj_resetData(self.model, self.data)
        set_plan_state(self.model, self.data, self.planner.sample(0.0))
        if joint_noise > 0.0:
            rng = rng if rng is not None else np.random.default_rng()
            self.data.qpos[7:] += rng.uniform(-joint_noise, joint_noise, robot.N_JOINTS)
        mujoco.mj_forward(self.model, self.data)
        self.controller.reset()
        self.meter.reset()
        self._start_advance = self.trunk_advance()
        self._steps = 0
        self.status_counts: dict[str, int] = {}
        self.stop_reason = ""
        self._anchor = self.foot_positions().copy()
        self._normals_stance = None  # the stance set the foot normals were taken for
        self._was_stance = np.ones(robot.N_LEGS, dtype=bool)
        self.max_slip = 0.0
        self.max_tracking_error = 0.0
        self._reference_solves = 0  # reference-path solve steps since reset
        self._prefer_python = False  # the last window solved too often by the reference
        self._share_window = [0, 0]  # solve steps, reference solves since the window began
        self.traces = Traces() if self.config.record else None
        self._last_output = self._last_plan = None
        self._block_stance: np.ndarray | None = None
        self._block_row = self._block_left = 0
        self._bind()

    def _bind(self) -> None:
        """Views into MjData and the fast solve step's arenas, made once per reset (MjData's
        buffers stay put across resets); a copied or unpickled walker makes its own."""
        d = self.data
        self._warnings = d.warning.number
        self._trunk_xmat = d.xmat[self.index.trunk_body]
        self._joint_qvel = d.qvel[6:]
        self._ctrl = d.ctrl
        self._applied = d.actuator_force
        self._qvel_before = np.zeros(robot.N_JOINTS)
        self._checks = (
            d.qpos,
            d.qvel,
            self._trunk_xmat,
            self.normal,
            self.config.fall_height,
            self._cos_tilt,
            self._warnings,
            self.ground,
        )
        power = self.meter.model
        self._meter = (self.meter.accumulator, power.c, power.r, power.regen)
        # The block of steps between two solves: its controls and position references.
        self._fast = FastSolve(self) if self.config.fast and FastSolve.available(self) else None
        if self._fast is not None:
            self._controls, self._q_refs = self._fast.controls, self._fast.q_refs
        else:
            n = self.config.qp_every
            self._controls = np.zeros((n, robot.N_JOINTS))
            self._q_refs = np.zeros((n, robot.N_JOINTS))
        self._q_ref = self._q_refs[max(self._block_row - 1, 0)]
        # The compiled loop: with the fast solve step, its copy of the model made now.
        self._native = None
        self._window_stance = None  # the stance mask of the compiled loop's open window
        self._pending_status = None  # (status, step) of a step solved here for that loop
        if self._fast is not None and self.traces is None and self.config.native:
            self._native = NativeLoop(self)

    def __getstate__(self) -> dict:
        # The fast step reads and writes this walker's MjData (its state arena's sources, ctrl),
        # the compiled loop holds its own copy of the model: a copy makes its own.
        self.last_output  # noqa: B018 - made now, while the fast step's buffers hold it
        state = self.__dict__.copy()
        for name in ("_fast", "_native"):
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        controls, q_refs = self._controls, self._q_refs
        self._bind()
        self._controls[:], self._q_refs[:] = controls, q_refs

    @property
    def last_output(self):
        """The controller output of the last solve step (None before the first)."""
        if self._last_output is None and self._last_plan is not None:
            self._last_output = self._fast.output()
        return self._last_output

    @property
    def last_plan(self):
        """The plan sample of the last solve step (None before the first)."""
        plan = self._last_plan
        if type(plan) is float:  # the fast step sampled a plain phase at this time
            plan = self._last_plan = self._plan(plan)
        elif type(plan) is tuple:  # it sampled at this planner time under this modulation
            plan = self._last_plan = self.planner.sample(plan[0], *from_modulation(plan[1]))
        return plan

    def target(self, plan) -> ControlTarget:
        """Controller target from a plan sample at the current trunk attitude."""
        normal = self.normal if self.course is None else self.foot_normals
        return plan_target(plan, self._trunk_xmat, normal)

    def stance_mask(self, t: float) -> np.ndarray:
        """The plan's stance mask at time ``t`` (the modulator's, if one is set)."""
        if self.modulator is None:
            return self.planner.stance_mask(t)
        return self.modulator.stance_mask(self.planner, t)

    def stop(self, reason: str) -> None:
        """End the walk with ``reason`` (a task's own termination, e.g. an environment's
        ``lost_ground:…``): later steps do nothing, as after a fall. A walk already stopped
        keeps its first reason."""
        if not reason:
            raise ValueError("a stop reason must be a non-empty string")
        self.stop_reason = self.stop_reason or reason

    def replan(self) -> None:
        """Make the next step sample the plan and solve anew (e.g. after a new action)."""
        self._block_left = 0
        if self._fast is not None:
            self._fast.replan()

    def step(self) -> bool:
        """Advance one physics step; returns False once the walk has stopped.

        A new optimiser solve (and plan sample) starts a block of at most ``qp_every`` steps,
        cut short when the plan's stance set changes; within it the actuators follow the
        controls computed at its start (:mod:`hexapod_env.walker.actuation`). A fatal MuJoCo
        error stops the walk with ``stop_reason`` "mujoco_error:<MuJoCo's message>".
        """
        return self.advance(1)

    def _step(self) -> None:
        """One physics step of the walk: the only place the walk steps MuJoCo."""
        m, d = self.model, self.data
        t_before = d.time
        stance = self.stance_mask(t_before)
        self._qvel_before[:] = self._joint_qvel
        if self._block_left == 0 or stance is not self._block_stance:
            mujoco.mj_step1(m, d)
            status = self._solve(t_before, stance)
            mujoco.mj_step2(m, d)
        else:
            row = self._block_row
            self._ctrl[:] = self._controls[row]
            self._q_ref = self._q_refs[row]
            self._block_row = row + 1
            self._block_left -= 1
            status = "held"
            mujoco.mj_step(m, d)
        self.status_counts[status] = self.status_counts.get(status, 0) + 1
        code = meter_and_check(self._meter, self._qvel_before, self._applied, self.dt, self._checks)
        self._steps += 1
        if (
            code
            or d.time <= t_before  # MuJoCo's silent reset leaves the clock at zero
            or self._steps % SLIP_EVERY == 0
            or stance is not self._was_stance
            or self.traces is not None
        ):
            self._check(t_before, stance, status, code)

    def advance(self, n_steps: int) -> bool:
        """Advance ``n_steps`` physics steps (fewer if the walk stops), as that many calls of
        :meth:`step`; returns False once the walk has stopped.

        With the fast solve step (and no traces recorded) the steps run in the compiled loop
        (:mod:`hexapod_env.walker.native`), which steps as :meth:`_step` does, asks
        :meth:`_native_solve` at each solve step its window does not answer
        (:meth:`_open_window`) and hands back the steps of a new stance set: those run here,
        as do advances of fewer than :data:`NATIVE_MIN_STEPS` steps and the advance after
        one whose solves took the reference path too often
        (:data:`NATIVE_MAX_REFERENCE_SHARE`). Either loop gives the same walk, bit for bit.
        """
        counts = self.status_counts
        start = (self._steps, counts.get("held", 0), self._reference_solves)
        try:
            left = int(n_steps)
            native = self._native_ready() and not self._prefer_python
            while left > 0 and not self.stop_reason:
                if native and left >= NATIVE_MIN_STEPS:
                    left -= self._native_run(left)
                    if left <= 0 or self.stop_reason:
                        break
                self._step()
                left -= 1
        except (mujoco.FatalError, MujocoFatalError) as error:
            self._ctrl[:] = 0.0
            self.stop_reason = self.stop_reason or f"mujoco_error:{error}"
        window = self._share_window
        window[0] += self._steps - start[0] - (counts.get("held", 0) - start[1])
        window[1] += self._reference_solves - start[2]
        if window[0] >= NATIVE_SHARE_WINDOW:
            self._prefer_python = window[1] > NATIVE_MAX_REFERENCE_SHARE * window[0]
            window[:] = 0, 0
        return not self.stop_reason

    def _native_ready(self) -> bool:
        """Whether the compiled loop can run this walk's steps: it exists, and the plan is
        the planner's own or a modulator's whose samples the fast step takes itself and whose
        stance mask is the planner's at its ``planner_time``."""
        modulator = self.modulator
        return self._native is not None and (
            modulator is None
            or (hasattr(modulator, "modulation") and hasattr(modulator, "planner_time"))
        )

    def _native_run(self, n: int) -> int:
        """Up to ``n`` steps in the compiled loop; returns how many ran. The walker's
        MjData then holds the state after them, with MuJoCo's derived quantities of the last
        one (replayed here), or the state before a step the loop handed back (run next)."""
        native, m, d = self._native, self.model, self.data
        native.take(m, d)
        block = native.block
        block[0], block[1] = self._block_row, self._block_left
        block[2] = self._held_from_now()
        if self._block_stance is not None:
            native.stance[:] = self._block_stance
        native.steps[0] = self._steps
        native.samples[:] = (self.max_slip, self.max_tracking_error)
        self._fast.use(native.ctrl)
        native.outcome[0] = -1  # until the run returns
        try:
            native.run(
                min(n, NATIVE_MAX_RUN),
                self.meter.accumulator,
                self._anchor,
                self.dt,
                SLIP_EVERY,
                self._native_solve,
            )
        finally:  # however the run ended (Ctrl-C as it returned too), the walker takes it
            try:
                self._fast.use()
                self._count_pending()
                self._take_window()
            finally:
                self._take_native_position()
                self.max_slip = float(native.samples[0])
                self.max_tracking_error = float(native.samples[1])
                native.give(m, d)
                done, ending, code, reset = (int(v) for v in native.outcome)
                if done > 0 and ending != HAND_BACK:
                    mujoco.mj_step(m, d)  # the last step again, from its state and controls
                if done >= 0 and ending == EVENT and not self.stop_reason:
                    self._stop_on(code, bool(reset))  # else the solve stopped the walk
        return done

    def _native_solve(self, t: float, left: int, refused: bool) -> int:
        """The compiled loop's question at a step whose stance it does not know, after
        ``mj_step1`` at time ``t`` [s] with ``left`` steps left in the block: a held step
        (:data:`HELD`), a fast solve step (:data:`SOLVED`, its controls written), a step
        solved here through the reference path on the walker's own MjData
        (:data:`SOLVED_IN_PYTHON`, its status counted once it ends), each with the reply the
        loop reads, or :data:`HAND_BACK` at a new stance set (Python runs that step).
        ``refused``: the loop's window (:meth:`_open_window`) ran the fast step on this step,
        and it refused."""
        self._count_pending()
        self._take_window()
        stance, native = self.stance_mask(t), self._native
        reply = native.reply
        if left > 0 and stance is self._block_stance:
            reply[2] = self._held_steps(t, left - 1, stance)
            return HELD
        if stance is not self._was_stance or (
            self.course is not None and stance is not self._normals_stance
        ):
            return HAND_BACK
        same = stance is self._block_stance  # native.stance holds the block's mask
        if not refused and self._fast_solve(t, stance):
            if not same:
                native.stance[:] = stance
            n = self.config.qp_every
            reply[0], reply[1], reply[3] = 1, n - 1, 0
            reply[2] = self._held_steps(t, n - 1, stance)
            self._open_window(stance)
            return SOLVED
        # The reference solve, on the walker's MjData brought to this step's mj_step1, and
        # the walker brought to the loop's step and block position.
        self._take_native_position()
        m, d = self.model, self.data
        native.loop.before(native.state, native.warnings)
        native.give(m, d)
        mujoco.mj_step1(m, d)
        status = self._reference_solve(t, stance)
        self._pending_status = (status, int(native.steps[0]))  # counted once the step ends
        native.ctrl[:] = self._ctrl
        native.stance[:] = stance
        row, left, stop = self._block_row, self._block_left, bool(self.stop_reason)
        reply[:] = row, left, 0 if stop else self._held_steps(t, left, stance), stop
        return SOLVED_IN_PYTHON

    def _count_pending(self) -> None:
        """Count the status of the step last solved here for the compiled loop once that
        step has ended (its ``mj_step2`` may fail, as the Python loop counts only after it),
        before any later step's."""
        pending = self._pending_status
        if pending is not None:
            self._pending_status = None
            if int(self._native.steps[0]) > pending[1]:
                status = pending[0]
                self.status_counts[status] = self.status_counts.get(status, 0) + 1

    def _open_window(self, stance: np.ndarray) -> None:
        """Let the compiled loop answer the next solve steps itself while the plan's stance
        mask stays ``stance`` and its phase the one just sampled (after an accepted fast
        step; ``_native.cpp``'s ``arm``): the same kernel on the same arrays, the walker's
        bookkeeping of its accepted steps taken afterwards (:meth:`_take_window`). Under a
        modulator, only one whose clock runs forward and that has a compiled modulation
        (:meth:`~hexapod_env.envs.body.TrajectoryModulator.compiled_modulation`)."""
        modulator, fast = self.modulator, self._fast
        clock = {}
        if modulator is not None:
            if not (self._clock_runs_forward() and hasattr(modulator, "compiled_modulation")):
                return
            compiled = modulator.compiled_modulation()
            if compiled is None:
                return
            kernel, args = compiled
            clock = {"clock": kernel, "clock_args": args, "modulation": fast.modulation}
            clock |= {"modulation_kept": fast.modulation_kept, "scratch": fast.scratch}
        span, window = self.planner.stance_window(stance), fast.window()
        if span is None or window is None:
            return
        kernel, args, warm, side, tau, phase_span = window
        start, end, swing, early, late = span
        self._native.loop.arm(
            kernel,
            args,
            warm,
            side,
            tau,
            fast.tau_kept,
            phase_span,
            np.array((start, end, swing), dtype=float),
            early,
            late,
            **clock,
        )
        self._window_stance = stance

    def _take_window(self) -> None:
        """Take what the compiled loop's window kept of the solves it accepted since last
        asked, as :meth:`_fast_solve` would have kept it after each: the controller's warm
        start and held torque, the last output's arrays and the block's plan sample."""
        if self._window_stance is None:
            return
        steps, side, t, tau, predicted, seconds = self._native.loop.window()
        if steps:
            fast = self._fast
            fast.take_window(side, steps, predicted, seconds)
            sample = t if self.modulator is None else (tau, fast.modulation_kept.copy())
            self._start_block(self._window_stance, self.config.qp_every, None, sample)
        self._window_stance = None

    def _take_native_position(self) -> None:
        """Bring the walker to the compiled loop's step count and block position, and take
        the statuses it counted."""
        native = self._native
        native.flush_counts(self.status_counts)
        self._block_row, self._block_left = int(native.block[0]), int(native.block[1])
        self._q_ref = self._q_refs[max(self._block_row - 1, 0)]
        self._steps = int(native.steps[0])

    def _keeps_stance(self, t: float, stance: np.ndarray) -> bool:
        """Whether the plan's stance mask at time ``t`` [s] is ``stance``, told from the
        phase of the last stance query (:meth:`Planner.keeps_stance`)."""
        modulator = self.modulator
        return self.planner.keeps_stance(
            t if modulator is None else modulator.planner_time(t), stance
        )

    def _held_steps(self, t: float, limit: int, stance: np.ndarray) -> int:
        """How many of the (at most ``limit``) steps after the one at ``t`` [s] have the
        stance mask ``stance`` (told without building a phase: the count stops where the
        phase of the last stance query ends).

        The steps that keep a mask span one interval of planner time, so where planner time
        runs forward with the clock (the planner's own, or a modulator's whose
        ``clock_runs_forward`` is True) and the last of them keeps it, all do: one query
        instead of ``limit``. Else they are asked one by one."""
        if limit <= 0:
            return limit
        dt = self.dt
        times = [t]
        for _ in range(limit):
            times.append(times[-1] + dt)  # as MuJoCo's clock advances
        if self._clock_runs_forward() and self._keeps_stance(times[-1], stance):
            return limit
        for i in range(limit):
            if not self._keeps_stance(times[i + 1], stance):
                return i
        return limit

    def _clock_runs_forward(self) -> bool:
        """Whether planner time never decreases with real time: the planner's own clock, or
        a modulator's whose ``clock_runs_forward`` is True."""
        modulator = self.modulator
        return modulator is None or getattr(modulator, "clock_runs_forward", False) is True

    def _held_from_now(self) -> int:
        """How many steps from this one the current block holds: its steps left that keep
        its stance mask."""
        stance, left, t = self._block_stance, self._block_left, self.data.time
        if left <= 0 or stance is None or not self._keeps_stance(t, stance):
            return 0
        return 1 + self._held_steps(t, left - 1, stance)

    def steps_until(self, end_time: float) -> int:
        """Physics steps until the clock reaches ``end_time`` [s] (to within half a step)."""
        if not np.isfinite(end_time):
            raise ValueError(f"end_time must be a finite time in s, got {end_time!r}")
        t, n, dt, stop = self.data.time, 0, self.dt, end_time - 0.5 * self.dt
        while t < stop:  # MuJoCo's clock adds dt each step; so does this count
            t += dt
            n += 1
        return n

    def _stop_on(self, code: int, clock_reset: bool) -> bool:
        """Set :attr:`stop_reason` for a :func:`state_check` code, or for MuJoCo's silent
        reset of the clock; returns whether the walk stopped."""
        if code == WARNED or clock_reset:
            self.stop_reason = "mujoco_warning:" + (",".join(self.warnings()) or "reset")
        elif code:
            self.stop_reason = "divergence" if code == DIVERGED else "fall"
        return bool(self.stop_reason)

    def _plan(self, t: float):
        """The plan sample at time ``t`` [s] (the modulator's, if one is set)."""
        if self.modulator is None:
            return self.planner.sample(t)
        return self.modulator.sample(self.planner, t)

    def _solve(self, t: float, stance: np.ndarray) -> str:
        """Plan sample, optimiser solve and the controls of a new block, after ``mj_step1``;
        returns the status. The fast solve step (:mod:`hexapod_env.walker.fast`) answers
        where it can, else the readable reference path below."""
        fast, modulator = self._fast, self.modulator
        if self.course is not None and stance is not self._normals_stance:
            self._update_foot_normals()
            self._normals_stance = stance
        if fast is not None and (modulator is None or hasattr(modulator, "modulation")):
            return "solved" if self._fast_solve(t, stance) else self._reference_solve(t, stance)
        plan = None
        if modulator is not None:
            plan = self._modulated_plan(t)
            if plan is None:
                return self.stop_reason
        if fast is not None and fast.solve(t, stance, plan):
            self._start_block(stance, self.config.qp_every, None, plan)
            return "solved"
        return self._reference_solve(t, stance, plan)

    def _fast_solve(self, t: float, stance: np.ndarray) -> bool:
        """The fast solve step at time ``t`` [s] of the planner's own plan or of a modulator
        whose samples it takes itself, and at acceptance the new block; whether accepted."""
        fast, modulator = self._fast, self.modulator
        if modulator is None:
            if not fast.solve(t, stance, None):
                return False
            sample = t
        else:
            tau = modulator.modulation(t, fast.modulation)  # sampled in the kernel
            if not fast.solve_modulated(tau, stance):
                return False
            sample = (tau, fast.modulation.copy())
        self._start_block(stance, self.config.qp_every, None, sample)
        return True

    def _update_foot_normals(self) -> None:
        """:attr:`foot_normals` (and the fast step's contact frames) for where the feet are
        now on the ground. The solve steps take them at every change of the stance set, when
        feet have just landed: a planted foot keeps its normal."""
        feet = self.foot_positions()
        self.foot_normals[:] = self.course.normal_at(feet[:, 0], feet[:, 1])
        if self._fast is not None:
            self._fast.set_normals(self.foot_normals)

    def _modulated_plan(self, t: float):
        """The modulator's plan sample at time ``t`` [s], or None after stopping the walk as
        "plan_unreachable" where the modulated trunk leaves the legs' reach (never actuated)."""
        try:
            return self.modulator.sample(self.planner, t)
        except ValueError:
            self._halt("plan_unreachable")
            return None

    def _halt(self, reason: str) -> str:
        """Stop the walk for ``reason`` in a solve step, with the actuators off; returns
        ``reason`` as the step's status."""
        self.stop_reason = reason
        self._ctrl[:] = 0.0
        return reason

    def _reference_solve(self, t: float, stance: np.ndarray, plan=None) -> str:
        """:meth:`_solve` through the layers' Python APIs (``plan``: the sample at ``t``,
        if taken)."""
        self._reference_solves += 1
        ctrl, d = self.controller, self.data
        if plan is None:
            plan = self.planner.sample(t) if self.modulator is None else self._modulated_plan(t)
            if plan is None:
                return self.stop_reason
        target = self.target(plan)
        dyn = (
            self.dynamics.compute(d, target.stance, with_jdot=False)
            if ctrl.needs_dynamics
            else None
        )
        try:
            out = ctrl.compute(dyn, d.qpos, d.qvel, target)
        except ValueError:
            if all(np.isfinite(v).all() for v in (plan.q, plan.qd, plan.qdd)):
                raise
            # A plan sample at a singular leg pose (NaN rates): stop, never actuate NaN.
            return self._halt("plan_singular")
        n = self.config.qp_every
        controls, q_refs = self._controls, self._q_refs
        if out.info.status == "fallback_hold":  # apply the held torque itself, for one step
            ok = torque_control(out.tau, self._kp, self._kd, d.qpos[7:], d.qvel[6:], controls[0])
            q_refs[0] = plan.q
            n = 1
        else:
            ok = reference_controls(
                out.tau_opt,
                self._kp,
                self._kd,
                plan.q,
                plan.qd,
                plan.qdd,
                self.dt,
                controls,
                q_refs,
            )
        if not ok:  # never hand a non-finite control to the actuators
            self.stop_reason = "divergence"
            controls[0] = 0.0
        self._ctrl[:] = controls[0]
        self._start_block(stance, n, out, plan)
        return out.info.status

    def _start_block(self, stance: np.ndarray, n: int, out, plan) -> None:
        """A new block of ``n`` steps from the solve step's output ``out`` and plan sample
        ``plan`` (or the time [s] of a plain plan's sample, or the planner time [s] and
        modulation of a modulated one, taken again if asked for);
        ``out`` None: the fast step's, made if asked for (:attr:`last_output`)."""
        self._q_ref = self._q_refs[0]
        self._block_stance, self._block_row, self._block_left = stance, 1, n - 1
        self._last_output, self._last_plan = out, plan

    def _check(self, t_before: float, stance: np.ndarray, status: str, code: int) -> None:
        """After a step: stop on a bad state (``code`` of :func:`state_check`), record traces,
        sample slip."""
        d = self.data
        if self.stop_reason:
            return
        if self._stop_on(code, d.time <= t_before):  # MuJoCo's reset leaves the clock at zero
            return
        if self.traces is not None:
            err = tracking_error(self._q_ref, d.qpos)
            self.max_tracking_error = max(self.max_tracking_error, err)
            forces = _NO_FORCES if status == "held" else self.last_output.forces
            self.traces.record(self, stance, forces, status, err)
        if self._steps % SLIP_EVERY == 0 or stance is not self._was_stance:
            self._check_slip(stance)

    def _check_slip(self, stance: np.ndarray) -> None:
        """Track each stance foot's in-plane drift from where it touched down (sampled)."""
        d = self.data
        drift = slip_sample(
            d.site_xpos, self.index.foot_site, stance, self._was_stance, self._anchor, self.normal
        )
        self._was_stance = stance
        self.max_slip = max(self.max_slip, drift)
        if self.traces is None:
            err = tracking_error(self._q_ref, d.qpos)
            self.max_tracking_error = max(self.max_tracking_error, err)

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counts by name (non-zero only)."""
        counts = self.data.warning.number
        return {WARNING_NAMES[i]: int(n) for i, n in enumerate(counts) if n}

    def run(self, duration: float, progress=None) -> WalkResult:
        """Run for ``duration`` simulated seconds (or until the walk stops)."""
        if not np.isfinite(duration) or duration <= 0:
            raise ValueError(f"duration must be > 0 s, got {duration!r}")
        n = int(round(duration / self.dt))
        for start in range(0, n, PROGRESS_EVERY):
            if progress is not None:
                progress(start, n)
            if not self.advance(min(PROGRESS_EVERY, n - start)):
                break
        return self.result()

    def run_phases(self, n_phases: int, progress=None) -> WalkResult:
        """Run ``n_phases`` whole gait phases."""
        if int(n_phases) != n_phases or n_phases < 1:
            raise ValueError(f"n_phases must be an integer >= 1, got {n_phases!r}")
        return self.run(n_phases * self.planner.phase_duration, progress)

    def result(self) -> WalkResult:
        """Summary of the walk so far."""
        duration = self.meter.time
        distance = self.trunk_advance() - self._start_advance
        return WalkResult(
            duration=duration,
            distance=distance,
            energy=self.meter.energy,
            average_power=self.meter.average_power,
            average_speed=distance / duration if duration > 0 else 0.0,
            cot=cost_of_transport(self.meter.energy, self.mass, distance),
            stop_reason=self.stop_reason,
            solver_status=dict(self.status_counts),
            warnings=self.warnings(),
            max_slip=self.max_slip,
            max_tracking_error=self.max_tracking_error,
            traces=self.traces,
        )
