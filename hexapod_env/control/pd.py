"""Position control only: the paper's hardware baseline (Fig. 22), eq. (41) with Opt = 0."""

from __future__ import annotations

import numpy as np

from hexapod_env.control.base import ControlTarget, SolveInfo
from hexapod_env.control.controller import Controller
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.robot import N_JOINTS


class PDController(Controller):
    """τ = K_P (q_d − q) + K_D (q̇_d − q̇): no model, no force distribution."""

    name = "pd"

    def optimise(self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget):
        """Zero optimiser term; reports no contact forces (none are planned)."""
        return np.zeros(N_JOINTS), np.zeros(3 * len(dyn.stance)), SolveInfo()
