"""Force-distribution controllers built on :class:`ForceProblem`, with the fallback chain.

A QP controller contributes only its objective (and any variables of its own); the
constraints of eqs. (28)–(36) are assembled once, here, for all of them, by
:class:`ConstraintQP`. A failed solve never reaches the actuators: the chain is full QP →
QP without friction rows and torque bounds ("fallback_relaxed") → pseudo-inverse
("fallback_pinv"); a non-finite result at the end holds the last valid torque
(:class:`~hexapod_env.control.controller.Controller`).
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from hexapod_env.control.base import ControlTarget, PDGains, SolveInfo
from hexapod_env.control.controller import Controller
from hexapod_env.control.pinv import pinv_solution
from hexapod_env.control.problem import ForceLimits, ForceProblem
from hexapod_env.control.qp import INF, QP, make_backend
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.motors import DEFAULT_MOTORS, RobotMotors

VELOCITY_SOURCES = ("planned", "measured")
DYNAMICS_TOL = 1e-6
"""Largest accepted norm of eq. (28)'s base-row residual, relative to 1 + ‖base wrench‖."""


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


class ConstraintQP:
    """Eqs. (28)–(36) on x = [τ_s (3k); extra], assembled in place step after step.

    The stance-joint torques τ_s are the variables; the forces follow leg by leg as
    λ = λ0 − L τ_s (:meth:`ForceProblem.leg_maps`), so the torque limits (33) are bounds on x.
    Rows: the 6 base-dynamics equalities of eq. (28), the unilateral floor (34) per foot,
    unless ``relaxed`` the friction pyramid (35)–(36), then the caller's constant ``extra``
    rows. ``relaxed`` also drops the torque bounds. One instance per stance set keeps its
    arrays (and so the solver's warm start) from one step to the next.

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
        # Per foot, the matrix turning λ_i into its row entries: 6 base rows, the normal row,
        # and (unless relaxed) the 4 friction rows. The base part is filled every step.
        self._w = np.zeros((k, 6 + n_rows_per_foot, 3))
        self._w[:, 6, 2] = 1.0
        if not relaxed:
            self._w[:, 7:, :] = limits.friction_block()
        self._scatter = self._scatter_index(k, n_rows_per_foot)
        self._mfoot = 6 + k + (0 if relaxed else 4 * k)
        if n_extra_rows:
            self.qp.C[self._mfoot :] = extra_rows
            self.qp.lo[self._mfoot :] = extra_lo
            self.qp.hi[self._mfoot :] = extra_hi

    @staticmethod
    def _scatter_index(k: int, per_foot: int) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of every entry of the (k, 6 + per_foot, 3) foot blocks in C."""
        rows = np.empty((k, 6 + per_foot, 3), dtype=int)
        cols = np.empty_like(rows)
        for i in range(k):
            rows[i, :6] = np.arange(6)[:, None]
            rows[i, 6] = 6 + i  # normal row of foot i
            for r in range(per_foot - 1):  # friction rows of foot i
                rows[i, 7 + r] = 6 + k + 4 * i + r
            cols[i] = 3 * i + np.arange(3)[None, :]
        return rows.ravel(), cols.ravel()

    def fill(self, problem: ForceProblem) -> QP:
        """Write this step's constraint data into the QP and return it."""
        k, nf, qp = self.k, self.nf, self.qp
        inv, lam0 = problem.leg_maps()
        self._w[:, :6, :] = problem.Gb_T.reshape(6, k, 3).transpose(1, 0, 2)
        rows = self._w @ inv  # (k, 6 + per_foot, 3): λ_i-rows mapped onto τ_i
        qp.C[self._scatter] = -rows.ravel()
        offsets = (self._w @ lam0.reshape(k, 3, 1))[:, :, 0]  # each row's value at τ_s = 0
        eq = problem.b_base - offsets[:, :6].sum(axis=0)
        lo, hi = qp.lo, qp.hi
        lo[:6] = eq
        hi[:6] = eq
        lo[6 : 6 + k] = self.limits.normal_min - offsets[:, 6]
        if not self.relaxed:
            hi[6 + k : self._mfoot] = -offsets[:, 7:].ravel()
            limit = problem.tau_limit[problem.stance_joints]
            qp.lower[:nf] = -limit
            qp.upper[:nf] = limit
        return qp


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

    def __init__(self, *args, solver: str = "daqp", solver_settings: dict | None = None, **kw):
        self.backend = make_backend(solver, **(solver_settings or {}))
        super().__init__(*args, **kw)

    def reset(self) -> None:
        super().reset()
        self.backend.reset()
        self._templates: dict = {}

    def extra_structure(self, k: int) -> dict:
        """Keyword arguments of :class:`ConstraintQP` for the controller's own variables."""
        return {}

    @abstractmethod
    def set_objective(self, qp: QP, problem: ForceProblem, omega: np.ndarray) -> bool:
        """Write H, f (and bounds of extra variables); return whether H changed."""

    def build_qp(self, problem: ForceProblem, omega: np.ndarray, relaxed: bool):
        """The filled QP for this step and whether its H changed since the last one."""
        key = (problem.stance, relaxed)
        template = self._templates.get(key)
        if template is None:
            template = ConstraintQP(
                problem.k, self.limits, relaxed, **self.extra_structure(problem.k)
            )
            self._templates[key] = template
        qp = template.fill(problem)
        return qp, self.set_objective(qp, problem, omega)

    def optimise(self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget):
        problem = self.problem(dyn, target)
        omega = self.omega(qvel, target)
        failure, iterations = "", 0
        for relaxed in (False, True):
            try:
                qp, h_changed = self.build_qp(problem, omega, relaxed)
            except np.linalg.LinAlgError:
                failure = "singular_leg"
                break
            res = self.backend.solve(qp, (problem.stance, relaxed), h_changed)
            iterations += res.iterations
            if res.ok:
                lam = problem.forces_from_torque(res.x[: problem.nf])
                if self._consistent(problem, lam):
                    tau = problem.torque(lam)
                    info = SolveInfo(
                        status="fallback_relaxed" if relaxed else "solved",
                        iterations=iterations,
                        predicted_power=float(self.power_model.power(omega, tau)),
                        active=count_active(qp, res.active_rows),
                        failure=failure,
                    )
                    return tau, problem.world_forces(lam), info
                res.status = "inconsistent_solution"
            failure = failure or res.status
        tau, lam, info = pinv_solution(problem)
        info.status, info.failure, info.iterations = "fallback_pinv", failure, iterations
        info.predicted_power = float(self.power_model.power(omega, tau))
        return tau, problem.world_forces(lam), info

    @staticmethod
    def _consistent(problem: ForceProblem, lam: np.ndarray) -> bool:
        """Base rows of eq. (28) hold to :data:`DYNAMICS_TOL`."""
        base = problem.b_base
        residual = problem.Gb_T @ lam - base
        return bool(residual @ residual <= DYNAMICS_TOL**2 * (1.0 + base @ base))


def count_active(qp: QP, active_rows: np.ndarray) -> dict[str, int]:
    """Active rows per kind (equalities excluded)."""
    if not active_rows.size:
        return {}
    sums = np.add.reduceat(active_rows, qp.kind_starts, dtype=np.int64).tolist()
    return {kind: n for (kind, _), n in zip(qp.row_kinds, sums, strict=True) if kind != "dynamics"}


__all__ = ["INF", "ConstraintQP", "ForceController", "QPController", "count_active"]
