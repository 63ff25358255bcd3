"""Force-distribution controllers (paper Sec. II–III, eq. 41)."""

from hexapod_env.control.base import (
    Controller,
    ControlOutput,
    ControlTarget,
    PDController,
    PDGains,
    SolveInfo,
)
from hexapod_env.control.energy_qp import EnergyQP
from hexapod_env.control.problem import ForceLimits
from hexapod_env.control.qp_controller import PseudoInverse, TorqueQP

CONTROLLERS = {"energy": EnergyQP, "torque": TorqueQP, "pinv": PseudoInverse, "pd": PDController}


def make_controller(name: str, **kwargs) -> Controller:
    """Build a controller by name (see :data:`CONTROLLERS`)."""
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller must be one of {sorted(CONTROLLERS)}, got {name!r}") from None
    return cls(**kwargs)


__all__ = [
    "CONTROLLERS",
    "ControlOutput",
    "ControlTarget",
    "Controller",
    "EnergyQP",
    "ForceLimits",
    "PseudoInverse",
    "TorqueQP",
    "PDController",
    "PDGains",
    "SolveInfo",
    "make_controller",
]
