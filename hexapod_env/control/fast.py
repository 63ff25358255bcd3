"""The control layer's door for a compiled caller: :class:`WarmStart`.

A QP controller's public API speaks the layer's own language: a state and a target in, joint
torques and contact forces out (:meth:`~hexapod_env.control.base.Controller.compute`,
:meth:`~hexapod_env.control.base.Controller.hold`). The walker's fast step
(:mod:`hexapod_env.walker.fast`) instead runs the controller's warm step itself, inside one
compiled call, from copies of the controller's per-stance-set arrays. Everything it needs from
the controller for that goes through one :class:`WarmStart` built from the controller: the warm
step's arguments for a stance set, the backend's last optimal active set (the guess), the
acceptance of a step the caller finished (the new active set, the applied torque to hold
should a later step fail) and the step's :class:`~hexapod_env.control.base.ControlOutput`.
The controller's own warm step (:meth:`QPController.optimise`) uses the same private methods,
so both record exactly the same state.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control.base import ControlOutput
from hexapod_env.control.qp import QP, DaqpBackend
from hexapod_env.control.qp_controller import QPController, WarmCall, warm_info

__all__ = ["WarmCall", "WarmStart"]


class WarmStart:
    """A QP controller's warm active-set step, for a caller that runs it compiled.

    Available (:meth:`available`) for the QP controllers on the DAQP backend whose objective
    the caller can write (:attr:`objective`).

    Args:
        controller: The QP controller.

    Raises:
        TypeError: if ``controller`` has no warm step a compiled caller can run.
    """

    def __init__(self, controller: QPController):
        if not self.available(controller):
            raise TypeError(
                "controller must be a QPController on the DAQP backend with a known objective "
                f"(EnergyQP or TorqueQP with solver='daqp'), got {controller!r}"
            )
        self.controller = controller
        self._backend: DaqpBackend = controller.backend

    @staticmethod
    def available(controller) -> bool:
        """Whether ``controller`` has a warm step a compiled caller can run."""
        return (
            isinstance(controller, QPController)
            and isinstance(controller.backend, DaqpBackend)
            and controller._warm_objective is not None
        )

    @property
    def objective(self) -> int:
        """How the objective's linear cost changes from step to step
        (:data:`~hexapod_env.control.qp_controller.OBJECTIVE_CONSTANT` or
        :data:`~hexapod_env.control.qp_controller.OBJECTIVE_ENERGY`): the caller writes it."""
        return self.controller._warm_objective

    @property
    def measured(self) -> bool:
        """Whether the objective's joint velocity is the measured one (else q̇_d)."""
        return self.controller.velocity == "measured"

    def call(self, stance: tuple[int, ...]) -> WarmCall | None:
        """The warm step's arguments for the stance legs ``stance`` (the caller writes the
        objective, :attr:`objective`), or None before the controller has solved that set."""
        return self.controller._warm_call(stance, None)

    def guess(self, key) -> np.ndarray | None:
        """The backend's last optimal active set of the QP ``key`` (:attr:`WarmCall.key`),
        the warm step's guess; None where the warm step may not start from it."""
        return self._backend._warm_side(key)

    def accept(self, key, side: np.ndarray, tau: np.ndarray, steps: int = 1) -> None:
        """Record a warm step the caller finished on :meth:`guess`'s active set: ``side`` is
        its new optimal active set, ``tau`` (18,) [N·m] the torque applied, held should a
        later step fail. The caller must not write to either afterwards. ``steps`` > 1: the
        last of that many steps, each on the one before's active set, recorded at once."""
        self._backend._accept_warm(key, side, steps)
        self.controller._keep(tau)

    def output(
        self,
        qp: QP,
        predicted: float,
        counts: np.ndarray,
        tau: np.ndarray,
        tau_opt: np.ndarray,
        forces: np.ndarray,
        solve_time: float,
    ) -> ControlOutput:
        """The controller's output for an accepted step of ``qp`` (:attr:`WarmCall.qp`), as
        :meth:`~hexapod_env.control.base.Controller.compute` reports one.

        Args:
            qp: The step's QP. predicted: Eq. (13)'s predicted power [W].
            counts: Active rows per kind of ``qp``. tau: Applied torque (18,) [N·m].
            tau_opt: Optimiser torque (18,) [N·m]. forces: Contact forces (6, 3) [N].
            solve_time: Wall time of the step [s].
        """
        info = warm_info(qp, predicted, counts)
        info.solve_time = solve_time
        return self.controller._commit(tau, tau_opt, forces, info)
