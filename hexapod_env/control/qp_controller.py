"""Force-distribution controllers built on :class:`ForceProblem`, with the fallback chain.

A QP controller contributes only its objective (and any variables of its own); the
constraints of eqs. (28)–(36) are assembled once, here, for all of them, by
:class:`ConstraintQP`. A failed solve never reaches the actuators: the chain is full QP →
QP without friction rows and torque bounds ("fallback_relaxed") → pseudo-inverse
("fallback_pinv"); a non-finite result at the end holds the last valid torque
(:class:`~hexapod_env.control.controller.Controller`).

Eq. (33) bounds all 18 joints, but a swing joint's torque is fixed by its own leg's dynamics
(no contact force loads it), so a swing torque over its limit makes the full QP infeasible
whatever the forces: the step is then reported as "fallback_swing_limit" (failure
"swing_torque_limit"), with the QP over the stance legs and all their constraints solved, and
the actuator clips the swing torque (eq. 41). Like every status but "solved", it is counted
among the walk's solver failures.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import NamedTuple

import numpy as np

from hexapod_env.control import force_kernels as fk
from hexapod_env.control import qp_kernels as qk
from hexapod_env.control.base import ControlTarget, PDGains, SolveInfo
from hexapod_env.control.controller import Controller
from hexapod_env.control.pinv import pinv_solution
from hexapod_env.control.problem import ForceLimits, ForceProblem, contact_frame, stance_layout
from hexapod_env.control.qp import INF, QP, make_backend
from hexapod_env.dynamics import NV, ContactDynamics
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.model.robot import N_JOINTS

VELOCITY_SOURCES = ("planned", "measured")
OBJECTIVE_CONSTANT, OBJECTIVE_ENERGY = 0, 1
"""Values of :attr:`QPController.warm_objective`: the linear cost is constant once written,
or eq. (13)'s energy terms of ω (:func:`~hexapod_env.control.energy_qp._energy_objective`)."""
SWING_STATUS, SWING_FAILURE = "fallback_swing_limit", "swing_torque_limit"
"""Status and failure name of a step whose swing-joint torque exceeds its limit (eq. 33), so
that the full QP is infeasible; the QP over the stance legs is solved instead."""
DYNAMICS_TOL = 1e-6
"""Largest accepted norm of eq. (28)'s base-row residual, relative to √(1 + ‖base wrench‖²)."""


class ForceController(Controller):
    """A controller whose optimiser term comes from a contact-force distribution.

    Args:
        motors, gains, kappa: See :class:`Controller`.
        limits: Friction coefficient and normal-force floor the controller assumes.
        velocity: Joint velocities ω used in the power objective: ``"planned"`` (q̇_d, the
            default: smooth, and the velocity the planned q̈_d belongs to) or ``"measured"``.
    """

    def __init__(
        self,
        motors: RobotMotors = DEFAULT_MOTORS,
        gains: PDGains = PDGains(),
        kappa: float = 0.0,
        limits: ForceLimits = ForceLimits(),
        velocity: str = "planned",
    ):
        if velocity not in VELOCITY_SOURCES:
            raise ValueError(f"velocity must be one of {VELOCITY_SOURCES}, got {velocity!r}")
        self.limits = limits
        self.velocity = velocity
        super().__init__(motors, gains, kappa)

    def problem(self, dyn: ContactDynamics, target: ControlTarget) -> ForceProblem:
        """The shared constraint data for this state and target."""
        return ForceProblem(dyn, target.qdd, target.normal, self.tau_limit, self.limits)

    def omega(self, qvel: np.ndarray, target: ControlTarget) -> np.ndarray:
        """Joint velocities for the objective (see ``velocity``) [rad/s]."""
        return target.qd if self.velocity == "planned" else qvel[6:]


class WarmCall(NamedTuple):
    """One warm step's arguments (:meth:`QPController.warm_call`).

    ``static``, ``side``, ``out`` are those of :func:`qp_kernels.warm_distribution`.
    """

    key: tuple
    qp: QP
    static: tuple
    side: np.ndarray
    out: tuple

    @property
    def tau_opt(self) -> np.ndarray:
        """The optimiser torque τ_opt (18,) that the warm step writes into ``out`` [N·m]."""
        return self.out[2]

    @property
    def world(self) -> np.ndarray:
        """The stance forces (3k,) in the world frame that it writes into ``out`` [N]."""
        return self.out[3]


class ConstraintQP:
    """Eqs. (28)–(36) on x = [τ_s (3k); extra], assembled in place step after step.

    The stance-joint torques τ_s are the variables; the forces follow leg by leg as
    λ = λ0 − L τ_s (:meth:`ForceProblem.leg_maps`), so the torque limits (33) are bounds on x.
    Rows: the 6 base-dynamics equalities of eq. (28), the unilateral floor (34) per foot,
    unless ``relaxed`` the friction pyramid (35)–(36), then the caller's constant ``extra``
    rows. ``relaxed`` also drops the torque bounds. One instance per stance set keeps its
    arrays (and so the solver's warm start) from one step to the next. :meth:`fill` also
    checks eq. (33) on the swing joints, which are constants here
    (:func:`~hexapod_env.control.qp_kernels.swing_within_limits`).

    Args:
        k: Number of stance feet.
        limits: Friction coefficient and normal-force floor.
        relaxed: Drop friction rows and torque bounds (first fallback).
        n_extra: Variables the controller adds after τ_s.
        extra_rows: Constant rows over all variables, (r, 3k + n_extra), with their bounds
            ``extra_lo``, ``extra_hi``.
    """

    def __init__(
        self,
        k,
        limits: ForceLimits,
        relaxed,
        n_extra=0,
        extra_rows=None,
        extra_lo=None,
        extra_hi=None,
    ):
        nf = 3 * k
        n_rows_per_foot = 1 if relaxed else 5
        n_extra_rows = 0 if extra_rows is None else extra_rows.shape[0]
        kinds = [("dynamics", 6), ("normal", k)]
        if not relaxed:
            kinds.append(("friction", 4 * k))
        if n_extra_rows:
            kinds.append(("extra", n_extra_rows))
        m = 6 + n_rows_per_foot * k + n_extra_rows
        self.k, self.nf, self.relaxed, self.limits = k, nf, relaxed, limits
        self.qp = QP(nf + n_extra, m, 6, kinds)
        self._friction = limits.friction_block() if not relaxed else np.zeros((0, 3))
        self._mfoot = 6 + k + (0 if relaxed else 4 * k)
        if n_extra_rows:
            self.qp.C[self._mfoot :] = extra_rows
            self.qp.lo[self._mfoot :] = extra_lo
            self.qp.hi[self._mfoot :] = extra_hi

    def fill(self, problem: ForceProblem) -> tuple[QP, bool]:
        """Write this step's constraint data into the QP; returns it and whether eq. (33)
        holds on the swing joints (always True when relaxed)."""
        problem.check_legs()
        qp = self.qp
        swing_ok = qk.fill_constraints(
            problem.data,
            problem.k,
            self._friction,
            self.limits.normal_min,
            problem.tau_limit,
            problem.stance_joints,
            qp.n,
            qp.C,
            qp.lower,
            qp.upper,
        )
        return qp, swing_ok


class QPController(ForceController):
    """A :class:`ForceController` whose distribution is a QP over the shared constraints.

    Subclasses define the QP's extra variables and constant rows (:meth:`extra_structure`)
    and its objective (:meth:`set_objective`); the constraints come from
    :class:`ConstraintQP`.

    Args:
        solver: Backend name, ``"daqp"`` (default: exact active set, fastest in
            ``benchmarks/bench_controllers.py``) or ``"osqp"``.
        solver_settings: Keyword settings for the backend (e.g. ``iter_limit``, ``eps``).
        Other arguments: see :class:`ForceController`.
    """

    warm_objective: int | None = None
    """How :meth:`set_objective` changes f from step to step, for compiled callers that
    write it themselves (:data:`OBJECTIVE_CONSTANT`, :data:`OBJECTIVE_ENERGY`); None: not
    known, so the caller must call :meth:`set_objective`."""

    def __init__(self, *args, solver: str = "daqp", solver_settings: dict | None = None, **kw):
        self.backend = make_backend(solver, **(solver_settings or {}))
        super().__init__(*args, **kw)

    def reset(self) -> None:
        super().reset()
        self.backend.reset()
        self._templates: dict = {}
        self._buffers: dict = {}

    def extra_structure(self, k: int) -> dict:
        """Keyword arguments of :class:`ConstraintQP` for the controller's own variables."""
        return {}

    @abstractmethod
    def set_objective(self, qp: QP, problem: ForceProblem, omega: np.ndarray) -> bool:
        """Write H, f (and bounds of extra variables); return whether H changed."""

    def build_qp(self, problem: ForceProblem, omega: np.ndarray, relaxed: bool):
        """The filled QP for this step, whether its H changed since the last one and whether
        the swing joints' torques are within their limits (eq. 33; True when relaxed)."""
        key = (problem.stance, relaxed)
        template = self._templates.get(key)
        if template is None:
            template = ConstraintQP(
                problem.k, self.limits, relaxed, **self.extra_structure(problem.k)
            )
            self._templates[key] = template
        qp, swing_ok = template.fill(problem)
        return qp, self.set_objective(qp, problem.stance_joints, omega), swing_ok

    def optimise(self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget):
        omega = self.omega(qvel, target)
        warm, tried = self._warm_optimise(dyn, target, omega)
        if warm is not None:
            return warm
        problem = self.problem(dyn, target)
        failure, iterations = "", 0
        for relaxed in (False, True):
            try:
                qp, h_changed, swing_ok = self.build_qp(problem, omega, relaxed)
            except np.linalg.LinAlgError:
                failure = "singular_leg"
                break
            if not swing_ok:
                failure = SWING_FAILURE
            key = (problem.stance, relaxed)
            res = self.backend.solve(qp, key, h_changed, warm=not (tried and not relaxed))
            iterations += res.iterations
            if res.ok:
                solution = self._solution(problem, qp, res.x, res.active_rows, omega)
                if solution is not None:
                    tau, world, predicted, active = solution
                    status = "fallback_relaxed" if relaxed else "solved"
                    status = status if swing_ok else SWING_STATUS
                    info = SolveInfo(status, iterations, 0.0, predicted, active, failure)
                    return tau, world, info
                res.status = "inconsistent_solution"
            failure = failure or res.status
        tau, lam, info = pinv_solution(problem)
        info.status, info.failure, info.iterations = "fallback_pinv", failure, iterations
        info.predicted_power = float(self.power_model.power(omega, tau))
        return tau, problem.world_forces(lam), info

    def _warm_optimise(self, dyn: ContactDynamics, target: ControlTarget, omega: np.ndarray):
        """The step on the last optimal active set in one compiled call.

        Same kernels and same result as the general path below when its warm step is
        accepted; a None result (the general path then runs) for a new stance set, a backend
        without the warm step, or a guess that fails the KKT check.

        Returns:
            ((τ, world forces, info) or None, whether the warm step was tried).
        """
        call = self.warm_call(dyn.stance, omega)
        if call is None:
            return None, False
        code, residual, predicted = qk.warm_distribution(
            (dyn.M, dyn.h, dyn.Jc),
            np.asarray(target.qdd, dtype=float),
            contact_frame(target.normal),
            call.static,
            call.side,
            omega,
            call.out,
        )
        if code != 0 or not residual <= DYNAMICS_TOL**2:
            return None, code != 3
        info = self.accept_warm(call, predicted)
        return (call.tau_opt, call.world, info), True

    def warm_call(self, stance: tuple[int, ...], omega: np.ndarray) -> WarmCall | None:
        """The arguments of :func:`qp_kernels.warm_distribution` for ``stance``, with this
        step's objective written (None where the warm step is not available: a new stance
        set or a backend without it). Pass the result to :meth:`accept_warm` if the caller's
        warm step is accepted."""
        backend = self.backend
        key = (stance, False)
        side = backend.warm_side(key) if hasattr(backend, "warm_side") else None
        template = self._templates.get(key)
        if side is None or template is None:
            return None
        qp = template.qp
        cached = self._buffers.get(key)
        if cached is None or cached[1].shape != side.shape:
            cached = self._warm_buffers(key, template, NV, side)
        static, new_side = cached
        self.set_objective(qp, static[0], omega)
        counts = np.empty(len(qp.row_kinds), dtype=np.int64)
        out = (np.empty(qp.n), new_side, np.empty(N_JOINTS), np.empty(template.nf), counts)
        return WarmCall(key, qp, static, side, out)

    def accept_warm(self, call: WarmCall, predicted: float, hits: int = 1) -> SolveInfo:
        """Keep an accepted warm step's active set as the next guess; returns its info
        (``hits``: how many accepted warm steps this settles, the last one ``call``)."""
        self.backend.accept_warm(call.key, call.out[1], hits)
        self._buffers[call.key] = (call.static, call.side)  # the old guess: next output buffer
        return SolveInfo("solved", 0, 0.0, predicted, active_counts(call.qp, call.out[4]))

    def _warm_buffers(self, key, template: ConstraintQP, nv: int, side: np.ndarray):
        """The per-stance-set arguments of :func:`qp_kernels.warm_distribution`, built once."""
        qp, power, backend = template.qp, self.power_model, self.backend
        static = (
            stance_layout(key[0]),
            np.empty(fk.problem_size(template.k, nv)),
            template._friction,
            self.limits.normal_min,
            self.tau_limit,
            (qp.H, qp.f, qp.C, qp.lower, qp.upper, qp.n_eq),
            (backend.settings["primal_tol"], backend.dual_tol),
            (power.c, power.r, power.regen),
            qp.kind_starts,
        )
        return static, np.empty_like(side)

    def _solution(self, problem: ForceProblem, qp: QP, x, active_rows, omega):
        """(τ, world forces, predicted power [W], active rows per kind) of an optimal x.

        Returns None where the base rows of eq. (28) miss :data:`DYNAMICS_TOL`.
        """
        problem.check_legs()
        power = self.power_model
        tau, world = np.empty(N_JOINTS), np.empty(problem.nf)
        counts = np.empty(len(qp.row_kinds), dtype=np.int64)
        residual, predicted = qk.solution(
            problem.data,
            problem.k,
            problem.rot,
            x,
            power.c,
            power.r,
            power.regen,
            omega,
            active_rows,
            qp.kind_starts,
            tau,
            world,
            counts,
        )
        if not residual <= DYNAMICS_TOL**2:
            return None
        return tau, world, predicted, active_counts(qp, counts) if active_rows.size else {}


def count_active(qp: QP, active_rows: np.ndarray) -> dict[str, int]:
    """Active rows per kind (equalities excluded)."""
    if not active_rows.size:
        return {}
    counts = np.empty(len(qp.row_kinds), dtype=np.int64)
    qk.count_rows(active_rows, qp.kind_starts, counts)
    return active_counts(qp, counts)


def active_counts(qp: QP, counts: np.ndarray) -> dict[str, int]:
    """The per-kind row counts as a (new) dict by kind name (equalities excluded)."""
    key = counts.tobytes()
    memo = qp.active_memo.get(key)
    if memo is None:
        pairs = zip(qp.row_kinds, counts.tolist(), strict=True)
        memo = {kind: n for (kind, _), n in pairs if kind != "dynamics"}
        if len(qp.active_memo) < 256:
            qp.active_memo[key] = memo
    return dict(memo)


__all__ = [
    "INF",
    "SWING_FAILURE",
    "SWING_STATUS",
    "ConstraintQP",
    "ForceController",
    "QPController",
    "WarmCall",
    "count_active",
]
