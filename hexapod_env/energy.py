"""DC-motor electrical power, energy metering and cost of transport (paper eqs. 10–14).

Per joint the electrical power is (eq. 10 differentiated, eq. 13)

    P = Δ_κ(c ω τ) + r τ²,   c = K_V / (K_T η),   r = R / (K_T² η² N²),

with Δ_κ(x) = x for x ≥ 0 and κ η² x for x < 0. κ = 0 is the paper's Δ (eq. 11): negative
work is lost. κ > 0 (an extension) returns the fraction κ of the mechanical power that flows
back through the gear (efficiency η on the way back, hence η²·x = η·ω τ) to the supply.
Δ_κ stays convex for every κ ∈ [0, 1], which keeps the energy QP convex.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.checks import check_real
from hexapod_env.jit import kernel
from hexapod_env.model.motors import DEFAULT_MOTORS, MotorParams, RobotMotors

STANDARD_GRAVITY = 9.81
"""g used for the cost of transport [m/s²]."""


def power_terms(c, r, regen, omega, tau):
    """Eq. (13) summand per joint [W]: Δ_κ(c ω τ) + r τ², with Δ_κ(x) = max(x, κη² x).

    The max form equals Δ_κ because 0 ≤ κη² ≤ 1. Plain arithmetic: broadcasts over arrays
    and also runs on scalars inside compiled kernels.
    """
    x = c * omega * tau
    return np.maximum(x, regen * x) + r * tau * tau


_power_terms = kernel(power_terms)


def electrical_power(c, r, regen, omega, tau) -> np.ndarray:
    """Eq. (13) summand per joint [W] (:func:`power_terms`) for array-likes of any shape."""
    return power_terms(c, r, regen, np.asarray(omega, dtype=float), np.asarray(tau, dtype=float))


@kernel
def total_power(c, r, regen, omega, tau) -> float:
    """Σ_j of :func:`power_terms` over one joint vector, summed in NumPy's pairwise order.

    For 8 ≤ n ≤ 128 NumPy's ``sum`` keeps eight partial sums and combines them pairwise;
    repeating that order keeps the result bit-identical to ``power_terms(...).sum()``.
    """
    n = tau.shape[0]
    if n < 8:
        total = 0.0
        for j in range(n):
            total += _power_terms(c[j], r[j], regen[j], omega[j], tau[j])
        return total
    part = np.empty(8)
    for j in range(8):
        part[j] = _power_terms(c[j], r[j], regen[j], omega[j], tau[j])
    i = 8
    while i < n - n % 8:
        for j in range(8):
            part[j] += _power_terms(c[i + j], r[i + j], regen[i + j], omega[i + j], tau[i + j])
        i += 8
    total = (part[0] + part[1]) + (part[2] + part[3])
    total += (part[4] + part[5]) + (part[6] + part[7])
    while i < n:
        total += _power_terms(c[i], r[i], regen[i], omega[i], tau[i])
        i += 1
    return total


def check_kappa(kappa: float) -> float:
    """Validate a regeneration fraction κ ∈ [0, 1] and return it as float."""
    return check_real("kappa", kappa, 0.0, 1.0)


def one_state(coeffs: np.ndarray, omega, tau) -> bool:
    """Whether ``omega`` and ``tau`` are one float64 joint vector each, shaped as ``coeffs``."""
    return (
        type(omega) is np.ndarray
        and type(tau) is np.ndarray
        and omega.shape == tau.shape == coeffs.shape
        and omega.dtype == tau.dtype == np.float64
    )


class PowerModel:
    """Per-joint coefficients of the power model for all 18 joints.

    Args:
        motors: Motor constants per joint type.
        kappa: Regeneration fraction κ ∈ [0, 1] (0: the paper's model).

    Attributes:
        c: Mechanical-power coefficient K_V/(K_T η) per joint [-].
        r: Joule coefficient R/(K_T² η² N²) per joint [W/(N·m)²].
        regen: Slope of Δ_κ for negative arguments, κ η² per joint [-].
        kappa: Regeneration fraction [-].
    """

    def __init__(self, motors: RobotMotors = DEFAULT_MOTORS, kappa: float = 0.0):
        self.motors = motors
        self.kappa = check_kappa(kappa)
        self.c = motors.per_joint("mech_coeff")
        self.r = motors.per_joint("joule_coeff")
        self.regen = self.kappa * motors.per_joint("efficiency") ** 2

    def joint_power(self, omega, tau) -> np.ndarray:
        """Electrical power of each joint, eq. (13) summand [W].

        Args:
            omega: Joint velocities, shape (..., 18) [rad/s].
            tau: Joint torques, shape (..., 18) [N·m].
        """
        return electrical_power(self.c, self.r, self.regen, omega, tau)

    def power(self, omega, tau) -> np.ndarray | float:
        """Total electrical power, eq. (13) [W]; sums over the last axis."""
        if one_state(self.c, omega, tau):  # the per-step hot path
            return total_power(self.c, self.r, self.regen, omega, tau)
        return self.joint_power(omega, tau).sum(axis=-1)


def motor_power(omega, tau, params: MotorParams, kappa: float = 0.0) -> np.ndarray:
    """Electrical power of one motor type for any array shape, eq. (10) integrand [W]."""
    regen = check_kappa(kappa) * params.efficiency**2
    return electrical_power(params.mech_coeff, params.joule_coeff, regen, omega, tau)


def cost_of_transport(energy: float, mass: float, distance: float) -> float:
    """CoT = E / (m g L), eq. (14) [-]; ``inf`` for a non-positive distance."""
    if distance <= 0.0:
        return float("inf")
    return float(energy) / (float(mass) * STANDARD_GRAVITY * float(distance))


class EnergyMeter:
    """Integrates electrical energy from applied torque and measured velocity (eq. 12).

    Call :meth:`update` once per physics step with the torque actually applied to the joints
    (optimiser term plus PD term, after clipping) and the measured joint velocities.

    Args:
        model: Power model to meter with.

    Attributes:
        energy: Integrated electrical energy [J].
        time: Integrated time [s].
        last_power: Power of the last update [W].
        peak_power: Largest instantaneous power seen [W].
    """

    def __init__(self, model: PowerModel | None = None):
        self.model = model if model is not None else PowerModel()
        self._acc = np.zeros(4)  # energy, time, last power, peak power
        self.reset()

    def reset(self) -> None:
        """Zero the accumulated energy and time."""
        self._acc[:] = 0.0

    @property
    def energy(self) -> float:
        return float(self._acc[0])

    @property
    def time(self) -> float:
        return float(self._acc[1])

    @property
    def last_power(self) -> float:
        return float(self._acc[2])

    @property
    def peak_power(self) -> float:
        return float(self._acc[3])

    def update(self, omega: np.ndarray, tau: np.ndarray, dt: float) -> float:
        """Add one step of duration ``dt`` [s] at constant power; returns that power [W]."""
        m = self.model
        if one_state(m.c, omega, tau):  # the per-step hot path, in one compiled call
            return meter_step(self._acc, m.c, m.r, m.regen, omega, tau, float(dt))
        return _accumulate(self._acc, float(m.power(omega, tau)), float(dt))

    @property
    def accumulator(self) -> np.ndarray:
        """The live (4,) state that :func:`meter_step` updates: energy [J], time [s], last
        and peak power [W]."""
        return self._acc

    @property
    def average_power(self) -> float:
        """Energy divided by metered time [W] (0 before the first update)."""
        return self.energy / self.time if self.time > 0.0 else 0.0


@kernel
def _accumulate(acc, p, dt) -> float:
    """One step at constant power ``p`` [W] into ``acc`` (energy, time, last, peak)."""
    acc[0] += p * dt
    acc[1] += dt
    acc[2] = p
    if p > acc[3]:  # as Python's max(peak, p): a NaN power leaves the peak alone
        acc[3] = p
    return p


@kernel
def meter_step(acc, c, r, regen, omega, tau, dt) -> float:
    """:func:`total_power` of one joint vector accumulated into ``acc``; returns it [W]."""
    return _accumulate(acc, total_power(c, r, regen, omega, tau), dt)
