"""The controller base class: eq. (41) around an optimiser term, with failure handling."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

import numpy as np

from hexapod_env.control.base import (
    ControlOutput,
    ControlTarget,
    PDGains,
    SolveInfo,
    check_inputs,
    eq41_output,
    eq41_torque,
)
from hexapod_env.control.problem import stance_layout
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.energy import PowerModel
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.model.robot import N_JOINTS, N_LEGS

_HELD_FORCES = np.zeros((N_LEGS, 3))
_HELD_FORCES.flags.writeable = False
"""Forces reported on a held step (no new distribution was computed): shared, read-only."""
_NO_FORCES = np.zeros(0, dtype=np.int64)
"""Flat force indices of a controller without dynamics (no stance forces are placed)."""


class Controller(ABC):
    """τ = Opt(q, q̇, q̈_d) + K_P (q_d − q) + K_D (q̇_d − q̇), eq. (41).

    Subclasses implement :meth:`optimise`. Whatever happens inside it, :meth:`compute`
    returns a finite torque within the motor limits: a non-finite state or optimiser result
    holds the last valid torque and names the failure in the info.

    Args:
        motors: Motor constants (torque limits and power model).
        gains: PD gains of eq. (41).
        kappa: Regeneration fraction κ ∈ [0, 1] of the power model.
    """

    name = "base"
    needs_dynamics = True
    """False for controllers that ignore the model (``compute`` then accepts ``dyn=None``)."""

    def __init__(
        self,
        motors: RobotMotors = DEFAULT_MOTORS,
        gains: PDGains = PDGains(),
        kappa: float = 0.0,
    ):
        self.motors = motors
        self.gains = gains
        self.power_model = PowerModel(motors, kappa)
        self.tau_limit = motors.torque_limit
        self._kp = gains.kp
        self._kd = gains.kd
        self.reset()

    def reset(self) -> None:
        """Forget solver state and the last torque (call on episode reset)."""
        self._last_tau = np.zeros(N_JOINTS)

    @abstractmethod
    def optimise(
        self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget
    ) -> tuple[np.ndarray, np.ndarray, SolveInfo]:
        """Optimiser term: (τ_opt (18,), stance forces (3k,) world frame, info)."""

    def compute(
        self, dyn: ContactDynamics | None, qpos: np.ndarray, qvel: np.ndarray, target: ControlTarget
    ) -> ControlOutput:
        """Torque for the MuJoCo state (qpos (25,), qvel (24,)) and the planner target."""
        start = time.perf_counter()
        if dyn is None:
            state_ok = check_inputs(target, qpos, qvel)
        else:
            state_ok = check_inputs(target, qpos, qvel, dyn.M, dyn.h, dyn.Jc)
        forces = np.zeros((N_LEGS, 3))
        if not state_ok:
            info = SolveInfo(status="fallback_hold", failure="non_finite_state")
            return self._hold(forces, info, start)
        tau_opt, lam, info = self.optimise(dyn, qvel, target)
        tau = np.empty(N_JOINTS)
        code = eq41_output(
            tau_opt,
            lam,
            _NO_FORCES if dyn is None else stance_layout(dyn.stance),
            self._kp,
            self._kd,
            target.q,
            qpos[7:],
            target.qd,
            qvel[6:],
            self.tau_limit,
            tau,
            forces,
        )
        if code == 3:
            raise ValueError(
                f"eq. (41) needs 18 joints and 3 forces per stance foot, got tau_opt "
                f"{np.shape(tau_opt)}, forces {np.shape(lam)}, q {np.shape(qpos)}"
            )
        if code:  # τ_opt, the forces or the applied torque not finite
            info.failure = info.failure or "non_finite_solution"
            info.status = "fallback_hold"
            return self._hold(np.zeros((N_LEGS, 3)), info, start)
        info.solve_time = time.perf_counter() - start
        return self.commit(tau, tau_opt, forces, info)

    def commit(self, tau, tau_opt, forces, info: SolveInfo) -> ControlOutput:
        """The output of a finished step, keeping ``tau`` as the torque to hold should a later
        step fail (for callers that ran eq. (41) on their own, e.g. compiled)."""
        self._last_tau = tau
        return ControlOutput(tau, tau_opt, forces, info)

    def hold(
        self, tau_opt: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, target
    ) -> ControlOutput:
        """Eq. (41) with a previously computed optimiser term (QP slower than the PD rate).

        ``target`` needs only ``q`` and ``qd`` (a :class:`ControlTarget` or a plan sample).
        """
        tau = self._eq41(tau_opt, qpos, qvel, target)
        if tau is None:
            return self._hold(
                np.zeros((N_LEGS, 3)),
                SolveInfo("fallback_hold", failure="non_finite_state"),
                time.perf_counter(),
            )
        self._last_tau = tau
        return ControlOutput(tau, tau_opt, _HELD_FORCES, SolveInfo(status="held"))

    def _eq41(self, tau_opt, qpos, qvel, target: ControlTarget) -> np.ndarray | None:
        """Eq. (41) clipped to the torque limits, or None where it is not finite."""
        tau = np.empty(N_JOINTS)
        kp, kd, limit = self._kp, self._kd, self.tau_limit
        code = eq41_torque(tau_opt, kp, kd, target.q, qpos[7:], target.qd, qvel[6:], limit, tau)
        if code == 3:
            raise ValueError(f"eq. (41) needs 18 joints, got tau_opt {np.shape(tau_opt)}")
        return None if code else tau

    def _hold(self, forces, info: SolveInfo, start: float) -> ControlOutput:
        tau = self._last_tau.copy()
        info.solve_time = time.perf_counter() - start
        return ControlOutput(tau, np.zeros(N_JOINTS), forces, info)
