"""Motor, gear and torque-limit constants of ElSpider's joints, in one place.

The paper (Wang et al. 2019) gives no motor data. The defaults below describe a drive class
suited to a 330 kg hexapod: a frameless brushless torque motor of roughly 85–115 mm stator
diameter (torque constant ~0.1–0.2 N·m/A, phase resistance ~0.1–0.3 Ω) behind a cup-type
strain-wave (harmonic) gear of ratio 100–160 with ~75–85 % efficiency. They are representative
values of that class, not copied from one particular datasheet; `assets/elspider/README.md`
records the reasoning and the sensitivity of the results is part of the experiments.

In SI units the torque constant K_T [N·m/A] and the voltage constant K_V [V·s/rad] are equal.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from hexapod_env.model.robot import JOINT_TYPES, N_LEGS


@dataclass(frozen=True)
class MotorParams:
    """DC-motor and transmission constants of one joint type (paper eqs. 4–10).

    Attributes:
        k_t: Motor torque constant K_T [N·m/A].
        k_v: Motor voltage (back-EMF) constant K_V [V·s/rad].
        resistance: Armature resistance R [Ω].
        gear_ratio: Transmission speed ratio N [-].
        efficiency: Transmission efficiency η, in (0, 1] [-].
        torque_limit: Peak joint-side torque |τ| allowed [N·m].
    """

    k_t: float
    k_v: float
    resistance: float
    gear_ratio: float
    efficiency: float
    torque_limit: float

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not np.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value!r}")
            if f.name == "resistance":
                if value < 0:
                    raise ValueError(f"resistance must be >= 0 ohm, got {value!r}")
            elif value <= 0:
                raise ValueError(f"{f.name} must be > 0, got {value!r}")
        if self.efficiency > 1:
            raise ValueError(f"efficiency must be within (0, 1], got {self.efficiency!r}")

    @property
    def mech_coeff(self) -> float:
        """c = K_V / (K_T η): electrical power per unit mechanical power [-] (eq. 10)."""
        return self.k_v / (self.k_t * self.efficiency)

    @property
    def joule_coeff(self) -> float:
        """r = R / (K_T² η² N²): Joule power per squared joint torque [W/(N·m)²] (eq. 10)."""
        return self.resistance / (self.k_t**2 * self.efficiency**2 * self.gear_ratio**2)


COXA_MOTOR = MotorParams(
    k_t=0.11, k_v=0.11, resistance=0.25, gear_ratio=120.0, efficiency=0.8, torque_limit=400.0
)
THIGH_MOTOR = MotorParams(
    k_t=0.15, k_v=0.15, resistance=0.2, gear_ratio=160.0, efficiency=0.8, torque_limit=1200.0
)
SHANK_MOTOR = MotorParams(
    k_t=0.15, k_v=0.15, resistance=0.2, gear_ratio=160.0, efficiency=0.8, torque_limit=800.0
)


@dataclass(frozen=True)
class RobotMotors:
    """Motor constants per joint type, expanded to the 18 joints on demand.

    Attributes:
        coxa: Hip-yaw drives. thigh: Hip-pitch drives. shank: Knee drives.
    """

    coxa: MotorParams = COXA_MOTOR
    thigh: MotorParams = THIGH_MOTOR
    shank: MotorParams = SHANK_MOTOR

    def per_joint(self, attr: str) -> np.ndarray:
        """Value of a :class:`MotorParams` attribute or property for all 18 joints."""
        per_type = [getattr(getattr(self, jt), attr) for jt in JOINT_TYPES]
        return np.tile(np.asarray(per_type, dtype=float), N_LEGS)

    @property
    def torque_limit(self) -> np.ndarray:
        """Peak torque of all 18 joints [N·m]."""
        return self.per_joint("torque_limit")

    def scaled(self, **factors: float) -> RobotMotors:
        """A copy with MotorParams fields multiplied by factors, e.g. ``resistance=2.0``."""
        return RobotMotors(
            *(
                replace(p, **{k: getattr(p, k) * v for k, v in factors.items()})
                for p in (self.coxa, self.thigh, self.shank)
            )
        )


DEFAULT_MOTORS = RobotMotors()

IDEAL_MOTORS = RobotMotors(
    *(replace(p, resistance=0.0, efficiency=1.0) for p in (COXA_MOTOR, THIGH_MOTOR, SHANK_MOTOR))
)
"""The paper's numerical study (Table 3): no Joule loss and 100 % mechanical efficiency."""
