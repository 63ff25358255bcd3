"""Torque optimisation baseline: minimise Σ w τ² under the same constraints (paper ref. [19])."""

from __future__ import annotations

import numpy as np

from hexapod_env.control.qp import QP
from hexapod_env.control.qp_controller import OBJECTIVE_CONSTANT, QPController

WEIGHTS = ("uniform", "joule")


class TorqueQP(QPController):
    """min τᵀ W τ over the stance-leg joints, with the constraints of eqs. (28)–(36).

    Args:
        weights: ``"uniform"`` (W = I, the paper's torque optimisation) or ``"joule"``
            (W = diag(r): minimum Joule heating). Other arguments: see :class:`QPController`.
    """

    name = "torque"
    warm_objective = OBJECTIVE_CONSTANT  # set_objective writes H once and never f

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
