"""Shared interface of the force-distribution controllers (paper eq. 41).

    τ = Opt(q, q̇, q̈_d) + K_P (q_d − q) + K_D (q̇_d − q̇)                              (41)

Every controller receives the dynamics terms of eq. (1) for the current stance set
(:class:`~hexapod_env.dynamics.ContactDynamics`) and a :class:`ControlTarget` from the planner,
and returns a :class:`ControlOutput` whose torque is always finite and within the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.robot import JOINT_TYPES, N_JOINTS, N_LEGS


@dataclass(frozen=True)
class PDGains:
    """Joint PD gains per joint type (eq. 41's K_P, K_D; also the position-control baseline).

    Sized so that pure PD holds the 330 kg trunk within 2 cm while standing (thigh: 540 N·m
    static load over 30 kN·m/rad is 0.018 rad, i.e. ~9 mm at the knee) and stays stable at
    the 1 kHz physics rate for the lightest swing link.

    Attributes:
        kp_coxa, kp_thigh, kp_shank: Proportional gains [N·m/rad].
        kd_coxa, kd_thigh, kd_shank: Derivative gains [N·m·s/rad].
    """

    kp_coxa: float = 10000.0
    kp_thigh: float = 30000.0
    kp_shank: float = 15000.0
    kd_coxa: float = 300.0
    kd_thigh: float = 600.0
    kd_shank: float = 300.0

    def __post_init__(self):
        for name, value in vars(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite gain >= 0, got {value!r}")

    @property
    def kp(self) -> np.ndarray:
        """K_P for the 18 joints [N·m/rad]."""
        return np.tile([getattr(self, f"kp_{jt}") for jt in JOINT_TYPES], N_LEGS)

    @property
    def kd(self) -> np.ndarray:
        """K_D for the 18 joints [N·m·s/rad]."""
        return np.tile([getattr(self, f"kd_{jt}") for jt in JOINT_TYPES], N_LEGS)


POSITION_GAINS = PDGains(
    kp_coxa=30000.0,
    kp_thigh=90000.0,
    kp_shank=45000.0,
    kd_coxa=480.0,
    kd_thigh=960.0,
    kd_shank=480.0,
)
"""Stiffer gains of the position-control-only baseline: with no feedforward, joint stiffness
alone must carry the load. Measured in closed loop (commanded → achieved speed, worst stance
slip): at the eq. 41 gains the feet slide on a 20° slope (0.1 → 0.083 m/s). At K_P 20000/60000/
30000 and K_D 600/1200/600 the slope walk reached 0.096 m/s, but at 0.5 m/s the damping fought
the fast leg motion and the feet slid 18 cm per stance; at these gains: 20° slope 0.1 → 0.098
m/s (slip 3 mm), 0.5 m/s → 0.512 m/s (slip 1.2 cm)."""


@dataclass
class ControlTarget:
    """What the planner asks of the low level at one instant.

    Attributes:
        stance: Indices of the support legs (into LEG_NAMES); the others carry no force.
        q: Desired joint positions q_d, (18,) [rad].
        qd: Desired joint velocities q̇_d, (18,) [rad/s].
        qdd: Desired generalised acceleration q̈_d, (24,) in MuJoCo's convention: trunk linear
            [m/s², world frame], trunk angular [rad/s², body frame], joints [rad/s²].
        normal: Terrain unit normal in the world frame, (3,).
    """

    stance: tuple[int, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))


@dataclass
class SolveInfo:
    """Diagnostics of one controller call.

    Attributes:
        status: Solver outcome by name ("solved", "fallback_relaxed", "fallback_pinv",
            "fallback_hold", "not_applicable", ...).
        iterations: Solver iterations (0 where no iterative solver ran).
        solve_time: Wall time of build + solve [s].
        predicted_power: Electrical power of the optimiser torque at the velocities used in
            the objective [W] (NaN where not applicable).
        active: Number of active constraints per kind (e.g. "friction", "torque", "normal").
        failure: Name of the first failure met before a fallback succeeded ("" if none).
    """

    status: str = "not_applicable"
    iterations: int = 0
    solve_time: float = 0.0
    predicted_power: float = float("nan")
    active: dict[str, int] = field(default_factory=dict)
    failure: str = ""


@dataclass
class ControlOutput:
    """Torques and forces of one control step.

    Attributes:
        tau: Applied joint torque τ, optimiser + PD, clipped to the limits, (18,) [N·m].
        tau_opt: Optimiser term Opt(q, q̇, q̈_d), (18,) [N·m].
        forces: Planned contact force per leg in the world frame, (6, 3) [N]; zero for swing.
        info: Solver diagnostics.
    """

    tau: np.ndarray
    tau_opt: np.ndarray
    forces: np.ndarray
    info: SolveInfo


def pd_torque(gains_kp, gains_kd, q, qd, target: ControlTarget) -> np.ndarray:
    """Joint PD term K_P (q_d − q) + K_D (q̇_d − q̇) of eq. (41) [N·m]."""
    return gains_kp * (target.q - q) + gains_kd * (target.qd - qd)


def all_finite(*arrays: np.ndarray) -> bool:
    """True when every entry of every array is finite (one reduction per array: hot path)."""
    total = 0.0
    for a in arrays:
        total += np.add.reduce(a, axis=None)
    return math.isfinite(total)


def check_target(target: ControlTarget) -> None:
    """Reject malformed or non-finite planner targets before they reach a solver."""
    if (
        target.q.shape != (N_JOINTS,)
        or target.qd.shape != (N_JOINTS,)
        or target.qdd.shape != (N_JOINTS + 6,)
    ):
        raise ValueError(
            "target q, qd must have shape (18,) and qdd (24,), got "
            f"{np.shape(target.q)}, {np.shape(target.qd)}, {np.shape(target.qdd)}"
        )
    if not all_finite(target.q, target.qd, target.qdd, target.normal):
        raise ValueError("target q, qd, qdd and normal must be finite")
    if any(not 0 <= i < N_LEGS for i in target.stance):
        raise ValueError(
            f"target.stance must hold leg indices in [0, {N_LEGS}), got {target.stance}"
        )
