"""Position control only: the paper's hardware baseline (Fig. 22), eq. (41) with Opt = 0."""

from __future__ import annotations

import numpy as np

from hexapod_env.control.base import POSITION_GAINS, ControlTarget, PDGains, SolveInfo
from hexapod_env.control.controller import Controller
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.model.motors import DEFAULT_MOTORS
from hexapod_env.model.robot import N_JOINTS


class PDController(Controller):
    """τ = K_P (q_d − q) + K_D (q̇_d − q̇): no model, no force distribution.

    Args:
        gains: PD gains; defaults to the stiffer :data:`POSITION_GAINS`.
        Other arguments: see :class:`Controller`.
    """

    name = "pd"
    needs_dynamics = False

    def __init__(self, motors=DEFAULT_MOTORS, gains: PDGains | None = None, kappa: float = 0.0):
        super().__init__(motors, gains if gains is not None else POSITION_GAINS, kappa)

    def optimise(self, dyn: ContactDynamics | None, qvel: np.ndarray, target: ControlTarget):
        """Zero optimiser term; reports no contact forces (none are planned)."""
        return np.zeros(N_JOINTS), np.zeros(3 * len(target.stance)), SolveInfo()
