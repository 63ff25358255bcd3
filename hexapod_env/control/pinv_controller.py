"""The pseudo-inverse baseline as a controller (see :mod:`hexapod_env.control.pinv`)."""

from __future__ import annotations

import numpy as np

from hexapod_env.control.base import ControlTarget
from hexapod_env.control.pinv import VARIANTS, pinv_solution
from hexapod_env.control.qp_controller import ForceController
from hexapod_env.dynamics import ContactDynamics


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
