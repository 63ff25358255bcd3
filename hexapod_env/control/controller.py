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
    all_finite,
    check_target,
    pd_torque,
)
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.energy import PowerModel
from hexapod_env.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.robot import N_JOINTS, N_LEGS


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
        self._tau_lo = -self.tau_limit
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
        check_target(target)
        forces = np.zeros((N_LEGS, 3))
        state_ok = all_finite(qpos, qvel)
        if dyn is not None:
            state_ok = state_ok and all_finite(dyn.M, dyn.h, dyn.Jc)
        if not state_ok:
            info = SolveInfo(status="fallback_hold", failure="non_finite_state")
            return self._hold(forces, info, start)
        tau_opt, lam, info = self.optimise(dyn, qvel, target)
        if not all_finite(tau_opt, lam):
            info.failure = info.failure or "non_finite_solution"
            info.status = "fallback_hold"
            return self._hold(forces, info, start)
        if dyn is not None:
            forces[dyn.stance, :] = lam.reshape(-1, 3)
        tau = tau_opt + pd_torque(self._kp, self._kd, qpos[7:], qvel[6:], target)
        tau = tau.clip(self._tau_lo, self.tau_limit)
        self._last_tau = tau
        info.solve_time = time.perf_counter() - start
        return ControlOutput(tau, tau_opt, forces, info)

    def hold(
        self, tau_opt: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, target: ControlTarget
    ) -> ControlOutput:
        """Eq. (41) with a previously computed optimiser term (QP slower than the PD rate)."""
        tau = tau_opt + pd_torque(self._kp, self._kd, qpos[7:], qvel[6:], target)
        if not all_finite(tau):
            return self._hold(
                np.zeros((N_LEGS, 3)),
                SolveInfo("fallback_hold", failure="non_finite_state"),
                time.perf_counter(),
            )
        tau = tau.clip(self._tau_lo, self.tau_limit)
        self._last_tau = tau
        return ControlOutput(tau, tau_opt, np.zeros((N_LEGS, 3)), SolveInfo(status="held"))

    def _hold(self, forces, info: SolveInfo, start: float) -> ControlOutput:
        tau = self._last_tau.copy()
        info.solve_time = time.perf_counter() - start
        return ControlOutput(tau, np.zeros(N_JOINTS), forces, info)
