"""The walker's compiled paths: held steps and warm solve steps in one numba call each.

:class:`CompiledSteps` is a mixin of :class:`~hexapod_env.walker.Walker`: it decides at each
reset whether the compiled paths apply (:mod:`hexapod_env.held_steps`,
:mod:`hexapod_env.warm_step`) and runs them on the walker's own state, so that a walk is
bit-identical to stepping from Python (``WalkerConfig.compiled_held``, ``compiled_solve``).
"""

from __future__ import annotations

import time

import numpy as np

from hexapod_env import held_steps, warm_step
from hexapod_env.control.qp_controller import QPController
from hexapod_env.energy import one_state
from hexapod_env.plan_state import stance_indices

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
        self._warm_step = None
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
        (:mod:`hexapod_env.warm_step`) where the controller's warm step is available and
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
