"""The walker's compiled paths: held steps and warm solve steps in one numba call each.

:class:`CompiledSteps` is a mixin of :class:`~hexapod_env.walker.Walker`: it decides at each
reset whether the compiled paths apply (:mod:`hexapod_env.walker.held_steps`,
:mod:`hexapod_env.walker.warm_step`) and runs them on the walker's own state, so that a walk is
bit-identical to stepping from Python (``WalkerConfig.compiled_held``, ``compiled_solve``).
"""

from __future__ import annotations

import time

import numpy as np

from hexapod_env.control.qp_controller import QPController
from hexapod_env.energy import one_state
from hexapod_env.model import robot
from hexapod_env.walker import held_steps, warm_run, warm_step
from hexapod_env.walker.plan_state import stance_indices

SLIP_EVERY = 10
"""Physics steps between slip and tracking-error samples when traces are off (also sampled
at every stance change)."""


class CompiledSteps:
    """Held runs and warm solve steps of a :class:`~hexapod_env.walker.Walker` (a mixin: it
    works on the walker's attributes)."""

    def _setup_compiled(self) -> None:
        """Which compiled paths this walk may take, and the warm step's fixed arguments."""
        self._compiled_held = (
            self.config.compiled_held
            and held_steps.AVAILABLE
            and self.traces is None
            and one_state(self.meter.model.c, self._qvel_before, self._applied)
        )
        self._compiled_solve = (
            self._compiled_held
            and self.config.compiled_solve
            and warm_step.AVAILABLE
            and isinstance(self.controller, QPController)
            and hasattr(self.controller.backend, "warm_side")  # DAQP's warm active-set step
            and self.config.dynamics == "mujoco"
        )
        self._compiled_run = (
            self._compiled_solve
            and self.config.compiled_run
            and self.controller.warm_objective is not None
        )
        self._warm_step = None
        self._zero_omega = np.zeros(robot.N_JOINTS)  # warm_call's ω: the run writes f itself
        # Scratch of the compiled runs: τ (18,), the plan sample's joint rows and vectors.
        self._run_buffers = (
            np.empty(robot.N_JOINTS),
            np.empty((3, robot.N_JOINTS)),
            np.empty((17, 3)),
        )
        self._foot_site = np.ascontiguousarray(self.index.foot_site, dtype=np.int64)
        if self._compiled_solve:
            self._warm_step = warm_step.WarmStep(
                self.model,
                self.data,
                self.controller,
                self.dynamics,
                self.normal,
                self.dt,
                (self._controls, self._q_refs),
                self._checks,
                (self.meter.accumulator, *self._power_args, self._qvel_before, self._applied),
            )

    def _compiled_step(self, t: float, stance: np.ndarray, limit: int):
        """A solve step at time ``t`` [s] (and up to ``limit`` − 1 steps after it) through the
        compiled paths: :meth:`_warm_run` where the plan is plain, else :meth:`_warm_solve`.

        Returns:
            (plan sample, whether ``mj_step1`` ran, steps run): the plan is None when every
            step ran compiled; otherwise the ``steps run`` are done and :meth:`_solve` must
            finish the step after them, now at ``data.time``, with that plan.
        """
        if self._compiled_run and self.modulator is None:
            result = self._warm_run(t, stance, limit)
            if result is not None:
                return result
        return self._warm_solve(t, stance, limit - 1)

    def _warm_run(self, t: float, stance: np.ndarray, limit: int):
        """Up to ``limit`` steps of a plain phase from the solve step at time ``t`` [s] in
        one compiled call (:mod:`hexapod_env.walker.warm_run`), then the bookkeeping the Python
        steps would have done; None where the phase is not plain or no warm step is at hand.
        Returns as :meth:`_compiled_step`."""
        phase = self.planner.plain_phase(t)
        ctrl = self.controller
        legs = stance_indices(stance)
        call = None if phase is None else ctrl.warm_call(legs, self._zero_omega)
        if call is None:
            return None
        args, start, end, swing_duration = phase
        fixed = self._warm_step.run_args(legs, call)  # pointers, tables, warnings
        x, new_side, tau_opt, world, counts = call.out
        # The last accepted solve's τ_opt, counts, τ and forces (a refused one leaves
        # partial values in the working buffers).
        last = (np.empty_like(tau_opt), np.empty_like(counts), np.empty(robot.N_JOINTS))
        last += (np.zeros((robot.N_LEGS, 3)),)
        buffers = self._run_buffers
        outputs = (buffers[0], np.zeros((robot.N_LEGS, 3)))  # eq. (41) fills stance rows only
        solver = (
            (call.side, new_side),
            0,
            ctrl.warm_objective,
            ctrl.velocity == "measured",
            (x, tau_opt, world, counts),
            outputs,
            last,
            buffers[1:],
            fixed[5],
        )
        maxima = np.array([self.max_slip, self.max_tracking_error])
        d = self.data
        slip = (d.site_xpos, self._foot_site, stance, self._was_stance, self._anchor, maxima)
        in_swing = t - start < swing_duration
        state = (
            t,
            self._steps,
            self.config.qp_every,
            limit,
            SLIP_EVERY,
            stance is not self._was_stance,
        )
        begin = time.perf_counter()
        exit_code, code, ran, solves, row, left, predicted, t_solve, parity, sampled, t_last = (
            warm_run.warm_run(
                *fixed[:5],
                (*args, start, end, swing_duration, in_swing),
                solver,
                slip,
                state,
            )
        )
        self.max_slip, self.max_tracking_error = float(maxima[0]), float(maxima[1])
        if sampled:
            self._was_stance = stance
        self._steps += ran
        if solves:
            self._settle_run(call, stance, solves, parity, predicted, last, t_solve, begin)
            self._block_row, self._block_left = row, left
            self._q_ref = self._q_refs[row - 1]
        if ran > solves:  # after "solved": the key order of Python stepping
            self.status_counts["held"] = self.status_counts.get("held", 0) + ran - solves
        if exit_code == warm_run.STOPPED:
            self._stop_on(code, False)
        elif ran and d.time <= t_last:  # MuJoCo's silent reset of the clock
            self._stop_on(0, True)
        if exit_code == warm_run.REFUSED_STEP and not self.stop_reason:
            return self._plan(d.time), True, ran  # mj_step1 ran for the step at d.time
        return None, True, ran

    def _settle_run(self, call, stance, solves, parity, predicted, last, t_solve, begin):
        """The controller's warm state, the counts, the block and the last output after
        ``solves`` accepted solves of a compiled run begun at ``begin`` (perf_counter)."""
        ctrl = self.controller
        if parity == 0:  # an even number of solves: the guess is back in the first buffer
            x, new_side, tau_opt, world, counts = call.out
            call = call._replace(side=new_side, out=(x, call.side, tau_opt, world, counts))
        info = ctrl.accept_warm(call._replace(out=(*call.out[:4], last[1])), predicted, solves)
        info.solve_time = (time.perf_counter() - begin) / solves  # with MuJoCo's steps
        self.last_output = ctrl.commit(last[2], last[0], last[3], info)
        self.last_plan = self.planner.sample(t_solve)
        self.status_counts["solved"] = self.status_counts.get("solved", 0) + solves
        self._block_stance = stance

    def _held_count(self, t: float, steps: int, stance, limit: int) -> int:
        """How many held steps of the block may run in one call from time ``t`` [s] with
        ``steps`` done: at most ``limit``, up to where the plan's stance set leaves ``stance``,
        and through the next step that samples slip."""
        count, dt = 0, self.dt
        for _ in range(limit):
            if self.stance_mask(t) is not stance:
                break
            t += dt
            count += 1
            steps += 1
            if steps % SLIP_EVERY == 0:
                break
        return count

    def _held_run(self, limit: int) -> int:
        """Up to ``limit`` held steps of the current block in one compiled call; returns how
        many ran (0: the next step must go through :meth:`step`).

        The run ends where the plan's stance set changes (a new block starts there) and after
        a step that samples slip, which is then done here as :meth:`_check` would.
        """
        d, stance = self.data, self._block_stance
        t_start = d.time
        count = self._held_count(t_start, self._steps, stance, min(limit, self._block_left))
        if count == 0:
            return 0
        m, meter, row = self.model, self.meter, self._block_row
        ran, code = held_steps.held_steps(
            held_steps.MJ_STEP,
            m._address,
            d._address,
            (self._controls, row, count, self._ctrl, self._joint_qvel, self._qvel_before),
            self._checks,
            (meter.accumulator, *self._power_args, self._applied, self.dt),
        )
        self._after_held(row, ran, code, stance, t_start)
        return ran

    def _after_held(self, row: int, ran: int, code: int, stance, t_start: float) -> None:
        """Bookkeeping after ``ran`` compiled held steps from block row ``row`` and time
        ``t_start`` [s] whose last state code was ``code``: counts, block position, stop
        reason (also on MuJoCo's silent reset of the clock), slip sample."""
        self.status_counts["held"] = self.status_counts.get("held", 0) + ran
        self._steps += ran
        self._block_row, self._block_left = row + ran, self._block_left - ran
        self._q_ref = self._q_refs[row + ran - 1]
        t_before = t_start
        for _ in range(ran - 1):  # the clock before the last step, as MuJoCo counts it
            t_before += self.dt
        stopped = self._stop_on(code, code == 0 and self.data.time <= t_before)
        if not stopped and self._steps % SLIP_EVERY == 0:
            self._check_slip(stance)

    def _warm_solve(self, t: float, stance: np.ndarray, limit: int):
        """The solve step, and up to ``limit`` held steps after it, in one compiled call
        (:mod:`hexapod_env.walker.warm_step`) where the controller's warm step is available and
        accepted.

        Returns:
            (plan sample, whether ``mj_step1`` ran, steps run): the plan is None when the
            steps ran (metered and checked); otherwise :meth:`_solve` must finish the solve
            step with that plan.
        """
        plan = self._plan(t)
        ctrl = self.controller
        legs = stance_indices(plan.stance)
        omega = ctrl.omega(self.data.qvel, plan)  # the plan sample has the target's qd
        call = ctrl.warm_call(legs, omega)
        if call is None:
            return plan, False, 0
        n, held, t_next = self.config.qp_every, 0, t + self.dt
        if limit and n > 1 and (self._steps + 1) % SLIP_EVERY and stance is self._was_stance:
            held = self._held_count(t_next, self._steps + 1, stance, min(limit, n - 1))
        start = time.perf_counter()
        solved, code, predicted, ran, tau, forces = self._warm_step(plan, legs, call, omega, held)
        if solved == warm_step.REFUSED:
            return plan, True, 0
        info = ctrl.accept_warm(call, predicted)
        info.solve_time = time.perf_counter() - start  # here with MuJoCo's steps around it
        self.last_output, self.last_plan = ctrl.commit(tau, call.tau_opt, forces, info), plan
        self._q_ref = self._q_refs[0]
        self._block_stance, self._block_row, self._block_left = stance, 1, n - 1
        self.status_counts["solved"] = self.status_counts.get("solved", 0) + 1
        self._steps += 1
        if ran:  # the solve step's state was sound and it sampled no slip
            self._after_held(1, ran, code, stance, t_next)
        else:
            self._check(t, stance, "solved", code)
        return None, True, 1 + ran
