"""Force-distribution controllers built on :class:`ForceProblem`, with the fallback chain.

A QP controller contributes only its objective (and any variables of its own); the
constraints of eqs. (28)–(36) are assembled once, here, for all of them, by
:class:`ConstraintQP`. A failed solve never reaches the actuators: the chain is full QP →
QP without friction rows and torque bounds ("fallback_relaxed") → pseudo-inverse
("fallback_pinv"); a non-finite result at the end holds the last valid torque
(:class:`~hexapod_env.control.base.Controller`). Where eq. (28) asks the feet for less total
normal force than eq. (34)'s floor allows (a trunk pulled down faster than gravity), both QPs
are infeasible whatever the friction and torque bounds: DAQP then gets neither
(:func:`~hexapod_env.control.problem.normal_floor_unreachable`): the same status and torque,
with the failure "infeasible" and 0 iterations whatever DAQP would have said.

Eq. (33) bounds all 18 joints, but a swing joint's torque is fixed by its own leg's dynamics
(no contact force loads it), so a swing torque over its limit makes the full QP infeasible
whatever the forces: the step is then reported as "fallback_swing_limit" (failure
"swing_torque_limit"), with the QP over the stance legs and all their constraints solved, and
the actuator clips the swing torque (eq. 41). Like every status but "solved", it is counted
among the walk's solver failures.

Compiled kernels of the QP controllers (:mod:`hexapod_env.control.qp_controller`).

:func:`fill_constraints` assembles the constraints of eqs. (28) and (33)–(36) over the
stance-joint torques from a problem's leg maps and checks eq. (33) on the swing joints
(:func:`swing_within_limits`); :func:`solution` maps the optimum back to
joint torques, world-frame forces, predicted power (eq. 13) and active-set counts;
:func:`warm_distribution` chains them around the warm active-set step for the common case.

Torque optimisation baseline: minimise Σ w τ² under the same constraints (paper ref. [19]).

The pseudo-inverse baseline as a controller (see :mod:`hexapod_env.control.pinv`).
"""

from __future__ import annotations

from abc import abstractmethod
from typing import NamedTuple

import numpy as np

from hexapod_env.control import problem as fk
from hexapod_env.control.base import Controller, ControlTarget, PDGains, SolveInfo
from hexapod_env.control.pinv import VARIANTS, pinv_solution
from hexapod_env.control.problem import ForceLimits, ForceProblem, contact_frames, stance_layout
from hexapod_env.control.problem import views as problem_views
from hexapod_env.control.qp import (
    INF,
    QP,
    WARM_UPDATES,
    DaqpBackend,
    make_backend,
    solve_on_active_set,
)
from hexapod_env.dynamics import NV, ContactDynamics
from hexapod_env.energy import total_power
from hexapod_env.jit import kernel
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.model.robot import N_JOINTS

SWING_LIMIT = 4
"""Code of :func:`warm_distribution` for a swing joint whose torque exceeds its limit."""


@kernel
def swing_within_limits(data, k, sj, tau_limit) -> bool:
    """Eq. (33) on the swing joints: whether |τ_j| ≤ limit_j for every joint not in ``sj``.

    A swing leg's torque is fixed by its own rows of eq. (28), τ_j = b_j (no stance foot's
    force loads it), so no choice of the contact forces changes it: one over its limit makes
    the whole QP infeasible.
    """
    b = problem_views(data, k)[0]
    n_base = b.shape[0] - tau_limit.shape[0]
    for j in range(tau_limit.shape[0]):
        stance = False
        for i in range(sj.shape[0]):
            stance = stance or sj[i] == j
        if not stance and not abs(b[n_base + j]) <= tau_limit[j]:
            return False
    return True


@kernel
def fill_constraints(data, k, friction, normal_min, tau_limit, sj, n, C, lower, upper) -> bool:
    """Rows of eqs. (28), (34)–(36) and bounds (33) over x = [τ_s; …], written in place.

    Foot i's force is λᵢ = λ0ᵢ − Lᵢ τᵢ, so a row wᵀλᵢ of foot i becomes −(wᵀLᵢ) τᵢ plus the
    offset wᵀλ0ᵢ, which moves to the row's bounds. Per foot the rows are: the 6 base rows
    G_bᵀ (eq. 28, equalities), the normal floor λ_n ≥ f_min (34) and, when ``friction`` has
    rows, the pyramid C_i λᵢ ≤ 0 (35)–(36). Empty ``friction`` (relaxed) also leaves the
    torque bounds (33) unwritten. Row j of C is bounded by lower[n + j], upper[n + j].

    Returns:
        Whether eq. (33) holds on the swing joints (:func:`swing_within_limits`), which are
        constants, not variables; always True when relaxed (no torque bounds).
    """
    b, g, inv, lam0 = problem_views(data, k)
    n_fric = friction.shape[0]
    for r in range(6):
        offset = 0.0
        for f in range(k):
            L = inv[f]
            w0, w1, w2 = g[3 * f, r], g[3 * f + 1, r], g[3 * f + 2, r]
            for c in range(3):
                C[r, 3 * f + c] = -(w0 * L[0, c] + w1 * L[1, c] + w2 * L[2, c])
            offset += w0 * lam0[3 * f] + w1 * lam0[3 * f + 1] + w2 * lam0[3 * f + 2]
        lower[n + r] = upper[n + r] = b[r] - offset
    for f in range(k):
        L = inv[f]
        row = 6 + f
        for c in range(3):
            C[row, 3 * f + c] = -L[2, c]
        lower[n + row] = normal_min - lam0[3 * f + 2]
        for j in range(n_fric):
            row = 6 + k + n_fric * f + j
            w0, w1, w2 = friction[j, 0], friction[j, 1], friction[j, 2]
            for c in range(3):
                C[row, 3 * f + c] = -(w0 * L[0, c] + w1 * L[1, c] + w2 * L[2, c])
            upper[n + row] = -(w0 * lam0[3 * f] + w1 * lam0[3 * f + 1] + w2 * lam0[3 * f + 2])
    if not n_fric:
        return True
    for i in range(sj.shape[0]):
        lower[i] = -tau_limit[sj[i]]
        upper[i] = tau_limit[sj[i]]
    return swing_within_limits(data, k, sj, tau_limit)


@kernel
def count_rows(active, starts, counts) -> None:
    """counts[i] = number of true entries of ``active`` in [starts[i], starts[i + 1])."""
    n_kinds, n_rows = starts.shape[0], active.shape[0]
    for i in range(n_kinds):
        end = min(starts[i + 1], n_rows) if i + 1 < n_kinds else n_rows
        total = 0
        for r in range(min(starts[i], n_rows), end):
            total += active[r]
        counts[i] = total


@kernel
def solution(data, k, rot, x, c, r, regen, omega, active, starts, tau, world, counts):
    """Everything that follows from the optimal x = [τ_s; …], in one pass.

    Writes τ (18,) and the world-frame forces (3k,) (:func:`force_kernels.recover`) and the
    active rows per kind; returns (eq. 28's relative base residual, eq. 13's power of τ [W]).
    """
    residual = fk.recover(data, k, rot, x, tau, world)
    count_rows(active, starts, counts)
    return residual, total_power(c, r, regen, omega, tau)


@kernel
def warm_distribution(dyn, qdd, rot, static, side, omega, out):
    """One whole control step on the warm path, with the kernels of the general path.

    :func:`~hexapod_env.control.problem.fill_problem`, :func:`fill_constraints`, the
    warm active-set step (:func:`~hexapod_env.control.qp.solve_on_active_set`) and
    :func:`solution`, back to back without returning to Python in between.

    Args:
        dyn: (M, h, Jc). qdd: q̈_d (nv,). rot: Contact frames (m, 3, 3), one for all feet
            or one per stance foot (:func:`~hexapod_env.control.problem.contact_frames`).
        static: What stays fixed for a stance set: (sj, problem buffer, friction block,
            normal_min, tau_limit, (H, f, C, lower, upper, n_eq) of the template with f
            already written, (primal_tol, dual_tol), (c, r, regen) of the power model,
            row-kind starts).
        side: Guessed active set. omega: Joint velocities of the objective.
        out: (x, new_side, tau, world, counts), written.

    Returns:
        (code, residual, power): code 0 when accepted, 3 for a singular leg,
        :data:`SWING_LIMIT` for a swing torque over its limit (the QP is infeasible), else the
        warm step's refusal code; residual and power as for :func:`solution`.
    """
    M, h, Jc = dyn
    sj, data, friction, normal_min, tau_limit, qp, tols, power, starts = static
    H, f, C, lower, upper, n_eq = qp
    x, new_side, tau, world, counts = out
    k = sj.shape[0] // 3
    if not fk.fill_problem(M, h, Jc, qdd, rot, sj, data):
        return 3, 0.0, 0.0
    if not fill_constraints(
        data, k, friction, normal_min, tau_limit, sj, x.shape[0], C, lower, upper
    ):
        return SWING_LIMIT, 0.0, 0.0
    code = solve_on_active_set(
        H, f, C, lower, upper, n_eq, side, tols[0], tols[1], x, new_side, WARM_UPDATES
    )
    if code != 0:
        return code, 0.0, 0.0
    n = x.shape[0]
    active = np.empty(C.shape[0], dtype=np.bool_)
    for r in range(active.shape[0]):
        active[r] = new_side[n + r] != 0
    residual, predicted = solution(
        data, k, rot, x, power[0], power[1], power[2], omega, active, starts, tau, world, counts
    )
    return 0, residual, predicted


VELOCITY_SOURCES = ("planned", "measured")
OBJECTIVE_CONSTANT, OBJECTIVE_ENERGY = 0, 1
"""Values of :attr:`QPController._warm_objective`: the linear cost is constant once written,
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
    """One warm step's arguments (:meth:`QPController._warm_call`; the walker's fast step gets
    them through :meth:`hexapod_env.control.fast.WarmStart.call`).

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
    (:func:`~hexapod_env.control.qp_controller.swing_within_limits`).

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
        swing_ok = fill_constraints(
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

    _warm_objective: int | None = None
    """How :meth:`set_objective` changes f from step to step, for compiled callers that
    write it themselves (:data:`OBJECTIVE_CONSTANT`, :data:`OBJECTIVE_ENERGY`); None: not
    known, so the caller must call :meth:`set_objective`. A subclass sets it; the fast path
    reads it as :attr:`hexapod_env.control.fast.WarmStart.objective`."""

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
        # Where eq. (28) asks for less normal force than eq. (34) allows, both QPs are
        # infeasible: each is still built (so later steps find the same state), not solved.
        unreachable = problem.normal_floor_unreachable()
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
            if unreachable:
                res = self.backend.infeasible(qp, key, h_changed)
            else:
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
        call = self._warm_call(dyn.stance, omega)
        if call is None:
            return None, False
        code, residual, predicted = warm_distribution(
            (dyn.M, dyn.h, dyn.Jc),
            np.asarray(target.qdd, dtype=float),
            contact_frames(target.normal, dyn.stance),
            call.static,
            call.side,
            omega,
            call.out,
        )
        if code != 0 or not residual <= DYNAMICS_TOL**2:
            return None, code != 3
        info = self._accept_warm(call, predicted)
        return (call.tau_opt, call.world, info), True

    def _warm_call(self, stance: tuple[int, ...], omega: np.ndarray | None) -> WarmCall | None:
        """The arguments of :func:`warm_distribution` for ``stance``, with this step's
        objective written for the joint velocities ``omega`` (None: the caller writes it, as
        :attr:`_warm_objective` says), or None where the warm step is not available (a new
        stance set or a backend without it). Pass the result to :meth:`_accept_warm` if the
        warm step is accepted."""
        backend = self.backend
        key = (stance, False)
        side = backend._warm_side(key) if isinstance(backend, DaqpBackend) else None
        template = self._templates.get(key)
        if side is None or template is None:
            return None
        qp = template.qp
        cached = self._buffers.get(key)
        if cached is None or cached[1].shape != side.shape:
            cached = self._warm_buffers(key, template, NV, side)
        static, new_side = cached
        if new_side is side:  # the guess came from another caller's buffer pair
            new_side = np.empty_like(side)
        if omega is not None:
            self.set_objective(qp, static[0], omega)
        counts = np.empty(len(qp.row_kinds), dtype=np.int64)
        out = (np.empty(qp.n), new_side, np.empty(N_JOINTS), np.empty(template.nf), counts)
        return WarmCall(key, qp, static, side, out)

    def _accept_warm(self, call: WarmCall, predicted: float) -> SolveInfo:
        """Keep an accepted warm step's active set as the next guess; returns its info."""
        self.backend._accept_warm(call.key, call.out[1])
        self._buffers[call.key] = (call.static, call.side)  # the old guess: next output buffer
        return warm_info(call.qp, predicted, call.out[4])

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
        residual, predicted = solution(
            problem.data,
            problem.k,
            problem.frames,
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


def warm_info(qp: QP, predicted: float, counts: np.ndarray) -> SolveInfo:
    """The info of an accepted warm step of ``qp`` with eq. (13)'s ``predicted`` power [W]
    and its active rows per kind ``counts`` (the controller's own warm step and the walker's
    fast step, through :meth:`hexapod_env.control.fast.WarmStart.output`, report the same)."""
    return SolveInfo("solved", 0, 0.0, predicted, active_counts(qp, counts))


def count_active(qp: QP, active_rows: np.ndarray) -> dict[str, int]:
    """Active rows per kind (equalities excluded)."""
    if not active_rows.size:
        return {}
    counts = np.empty(len(qp.row_kinds), dtype=np.int64)
    count_rows(active_rows, qp.kind_starts, counts)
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


WEIGHTS = ("uniform", "joule")


class TorqueQP(QPController):
    """min τᵀ W τ over the stance-leg joints, with the constraints of eqs. (28)–(36).

    Args:
        weights: ``"uniform"`` (W = I, the paper's torque optimisation) or ``"joule"``
            (W = diag(r): minimum Joule heating). Other arguments: see :class:`QPController`.
    """

    name = "torque"
    _warm_objective = OBJECTIVE_CONSTANT  # set_objective writes H once and never f

    def __init__(self, *args, weights: str = "uniform", **kw):
        if weights not in WEIGHTS:
            raise ValueError(f"weights must be one of {WEIGHTS}, got {weights!r}")
        self.weights = weights
        super().__init__(*args, **kw)

    def set_objective(self, qp: QP, sj: np.ndarray, omega: np.ndarray) -> bool:
        if qp.H[0, 0] != 0.0:  # constant once written
            return False
        w = self.power_model.r[sj] if self.weights == "joule" else np.ones(sj.size)
        qp.H[np.diag_indices(sj.size)] = 2.0 * w / w.max()
        return True


class PseudoInverse(ForceController):
    """Pseudo-inverse inverse dynamics, no inequalities.

    Args:
        variant: ``"contact"`` (default, minimum-norm contact forces; reproduces the paper's
            F_t/F_n) or ``"torque"`` (eq. 2 as written, minimum-norm torque).
        Other arguments: see :class:`ForceController`.
    """

    name = "pinv"

    def __init__(self, *args, variant: str = "contact", **kw):
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.variant = variant
        super().__init__(*args, **kw)

    def optimise(self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget):
        problem = self.problem(dyn, target)
        tau, lam, info = pinv_solution(problem, self.variant)
        info.predicted_power = float(self.power_model.power(self.omega(qvel, target), tau))
        return tau, problem.world_forces(lam), info


__all__ = [
    "ConstraintQP",
    "ForceController",
    "INF",
    "QPController",
    "SWING_FAILURE",
    "SWING_STATUS",
    "WarmCall",
    "count_active",
]
