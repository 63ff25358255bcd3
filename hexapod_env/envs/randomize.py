"""Randomised robots: a payload on the trunk, the ground's μ and the motor constants, drawn
per episode from documented ranges (an env's ``randomize`` argument), none of them observed.

Who knows what:

- the physics (the MuJoCo model) gets the drawn payload (mass, centre of mass and inertia of
  the trunk, :func:`~hexapod_env.model.variants.set_payload`) and the ground's μ;
- the energy meter, the real robot's power (eqs. 10–13), uses the drawn motor constants: R and
  K_T scaled from the nominal ``motors`` (K_V with K_T, equal in SI units), so c = K_V/(K_T η)
  keeps its value and r = R/(K_T² η² N²) scales by s_R / s_K²;
- the controller keeps the nominal ``motors`` (its objective and torque limits) and its
  ``controller_friction`` (by default 0.75 × the ``friction`` argument, not the drawn μ). Its
  dynamics model is the one limit of the current design: with ``dynamics="mujoco"`` (the
  default, and the only one with the fast solve step) the QP reads M and h from the physics
  model, so it does know the payload (as a robot that has weighed its load would); with
  ``dynamics="pinocchio"`` it plans with its own nominal model and does not;
- the reward's cost of transport divides by the robot's nominal mass (319.9 kg), payload left
  out, so its scale does not reveal the payload either.

The draws are in ``info["robot"]`` at reset (:meth:`RobotDraw.as_info`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from hexapod_env.checks import dataclass_from
from hexapod_env.energy import EnergyMeter, PowerModel
from hexapod_env.envs.ranges import real_range
from hexapod_env.model import robot, variants
from hexapod_env.model.motors import RobotMotors

PAYLOAD_HEIGHT = robot.GEOMETRY.trunk_height / 2
"""Height of the payload's centre above the trunk's centre, in the trunk frame [m]: a point
mass on the trunk's top face."""
LIMITS = {
    "payload_mass": (0.0, variants.MAX_PAYLOAD, "kg", False),
    "payload_x": (-0.3, 0.3, "m", False),
    "payload_y": (-0.3, 0.3, "m", False),
    "friction": (0.0, 2.0, "-", True),
    "resistance_scale": (0.0, 3.0, "-", True),
    "torque_constant_scale": (0.5, 2.0, "-", False),
}
"""Allowed interval of each :class:`RobotRandomization` range: (low, high, unit, low open)."""


@dataclass(frozen=True)
class RobotRandomization:
    """Ranges of the per-episode robot draws; each is drawn uniformly from its (low, high)
    pair (a number, or low == high, fixes it). ``randomize=True`` takes these defaults.

    Attributes:
        payload_mass: Point mass on the trunk's top face [kg], within [0, 100]. Default
            (0, 40): up to an eighth of the robot's 319.9 kg.
        payload_x: Its position forward of the trunk's centre, trunk frame [m], within
            [−0.3, 0.3] (the trunk's radius is 0.4 m). Default (−0.1, 0.1).
        payload_y: Its position to the left of the trunk's centre [m], within [−0.3, 0.3].
            Default (−0.1, 0.1).
        friction: The ground's Coulomb μ [-], within (0, 2]. Default (0.6, 1.0): the nominal
            0.8 ± 0.2, never below the controller's default 0.6, so the QP's friction pyramid
            stays inside every drawn cone.
        resistance_scale: Winding resistance R as a multiple of the nominal ``motors``' [-],
            within (0, 3]. Default (0.8, 1.25): copper's resistance changes by ~0.4 %/K, so
            about ±25–60 K of winding temperature.
        torque_constant_scale: Torque constant K_T (and with it K_V) as a multiple of the
            nominal [-], within [0.5, 2]. Default (0.9, 1.1): magnet temperature and
            manufacturing spread.
    """

    payload_mass: tuple[float, float] = (0.0, 40.0)
    payload_x: tuple[float, float] = (-0.1, 0.1)
    payload_y: tuple[float, float] = (-0.1, 0.1)
    friction: tuple[float, float] = (0.6, 1.0)
    resistance_scale: tuple[float, float] = (0.8, 1.25)
    torque_constant_scale: tuple[float, float] = (0.9, 1.1)

    def __post_init__(self):
        for name, (low, high, unit, low_open) in LIMITS.items():
            value = getattr(self, name)
            pair = real_range(f"randomize.{name}", value, low, high, unit, low_open=low_open)
            object.__setattr__(self, name, pair)

    @classmethod
    def from_arg(cls, value) -> RobotRandomization | None:
        """The ranges an env's ``randomize`` argument gives: None or False (off), True (the
        defaults), a RobotRandomization, or a mapping of some of its field names to ranges.

        Raises:
            TypeError: any other type, or an unknown name.
            ValueError: a range outside its field's interval, or with low > high.
        """
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        return dataclass_from(cls, "randomize", value, "None, False, True, a RobotRandomization")

    def draw(self, rng: np.random.Generator) -> RobotDraw:
        """One robot: every field drawn uniformly from its range, in the fields' order (one
        draw each, fixed ones included, so that the number of draws never changes)."""
        v = {f.name: float(rng.uniform(*getattr(self, f.name))) for f in fields(self)}
        return RobotDraw(
            payload_mass=v["payload_mass"],
            payload_position=(v["payload_x"], v["payload_y"], PAYLOAD_HEIGHT),
            friction=v["friction"],
            resistance_scale=v["resistance_scale"],
            torque_constant_scale=v["torque_constant_scale"],
        )


@dataclass(frozen=True)
class RobotDraw:
    """One episode's robot (:meth:`RobotRandomization.draw`).

    Attributes:
        payload_mass: Payload on the trunk [kg].
        payload_position: Its centre in the trunk frame (x, y, z) [m].
        friction: The ground's μ [-].
        resistance_scale: R / R_nominal [-].
        torque_constant_scale: K_T / K_T,nominal (= K_V / K_V,nominal) [-].
    """

    payload_mass: float
    payload_position: tuple[float, float, float]
    friction: float
    resistance_scale: float
    torque_constant_scale: float

    def motors(self, nominal: RobotMotors) -> RobotMotors:
        """The drawn motors: ``nominal`` with R and K_T (and K_V) scaled."""
        s = self.torque_constant_scale
        return nominal.scaled(resistance=self.resistance_scale, k_t=s, k_v=s)

    def as_info(self) -> dict:
        """The draws as plain numbers, for ``info["robot"]``."""
        return asdict(self)

    def apply(self, walker, nominal: RobotMotors, kappa: float) -> None:
        """Give the walker's physics and meter this robot (before its ``reset``, which binds
        the meter and the fast step anew): the payload and μ into its MuJoCo model, the drawn
        motors into a new energy meter. Its controller keeps the ``nominal`` motors."""
        variants.set_payload(walker.model, self.payload_mass, self.payload_position)
        variants.set_ground_friction(walker.model, self.friction)
        walker.meter = EnergyMeter(PowerModel(self.motors(nominal), kappa))
