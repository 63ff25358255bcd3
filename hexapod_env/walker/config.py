"""Settings and outcome of a walk, and the per-step state check of the walker.

:class:`WalkerConfig` holds the low-level settings of :class:`~hexapod_env.walker.Walker`,
:class:`WalkResult` its summary; :func:`state_check` is the compiled test for a diverged or
fallen robot that the walker runs after every physics step, :func:`slip_sample` and
:func:`tracking_error` its sampled foot-slip and tracking measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexapod_env.checks import check_integer, check_real
from hexapod_env.control import PDGains
from hexapod_env.control.pinv import VARIANTS as PINV_VARIANTS
from hexapod_env.dynamics import BACKENDS as DYNAMICS_BACKENDS
from hexapod_env.energy import meter_step
from hexapod_env.jit import kernel
from hexapod_env.model import robot
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.walker.traces import Traces

DIVERGED, FELL, WARNED = 1, 2, 3
"""Codes of :func:`state_check`."""
BAD_STATE_WARNINGS = (3, 4, 5)
"""MuJoCo warnings that stop a walk: mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC."""
MAX_QP_EVERY = 100
"""Most physics steps per optimiser solve [-]: 0.1 s at 1 kHz, one body-env action period
(longer blocks follow references planned too long ago to be a closed-loop controller)."""


SLIP_EVERY = 10
"""Physics steps between slip and tracking-error samples when traces are off (also sampled
at every stance change)."""


@kernel
def ground_height(ground, x) -> tuple[float, float]:
    """Height [m] and rise dz/dx [-] at ``x`` [m] of the piecewise-linear ground through the
    rows (x, z) of ``ground`` (n, 2), flat beyond its ends (at a break, the piece beginning
    there); (0, 0) for no rows (the plane)."""
    n = ground.shape[0]
    if n == 0 or x < ground[0, 0]:
        return (ground[0, 1] if n else 0.0), 0.0
    for i in range(1, n):
        if x < ground[i, 0]:
            x0, z0, x1, z1 = ground[i - 1, 0], ground[i - 1, 1], ground[i, 0], ground[i, 1]
            rise = (z1 - z0) / (x1 - x0)
            return z0 + rise * (x - x0), rise
    return ground[n - 1, 1], 0.0


@kernel
def state_check(qpos, qvel, trunk_xmat, normal, fall_height, cos_tilt, warnings, ground) -> int:
    """0 for a sound state, :data:`WARNED` after a MuJoCo bad-state warning (counts in
    ``warnings``, MjData's ``warning.number``), :data:`DIVERGED` if not finite, :data:`FELL`
    if fallen.

    Fallen: the trunk centre lower than ``fall_height`` above the terrain plane through the
    origin (along ``normal``), or the trunk's z axis (column 2 of the row-major
    ``trunk_xmat``) tilted from the normal by more than arccos(``cos_tilt``). Over a course's
    ``ground`` profile (rows (x, z), :func:`ground_height`; none on a plane) the height is
    the trunk's above the ground under it and the tilt is from that ground's normal.
    """
    for w in BAD_STATE_WARNINGS:
        if warnings[w]:
            return WARNED
    bad = False
    for i in range(qpos.shape[0]):
        bad |= (qpos[i] - qpos[i]) != 0.0  # NaN exactly for ±inf and NaN
    for i in range(qvel.shape[0]):
        bad |= (qvel[i] - qvel[i]) != 0.0
    if bad:
        return DIVERGED
    height = qpos[0] * normal[0] + qpos[1] * normal[1] + qpos[2] * normal[2]
    up = trunk_xmat[2] * normal[0] + trunk_xmat[5] * normal[1] + trunk_xmat[8] * normal[2]
    if ground.shape[0]:  # over a course: the world's z is the plane's normal
        z, rise = ground_height(ground, qpos[0])
        height -= z
        up = (trunk_xmat[8] - rise * trunk_xmat[2]) / math.sqrt(1.0 + rise * rise)
    if height < fall_height or up < cos_tilt:
        return FELL
    return 0


@kernel
def meter_and_check(meter, qvel_before, applied, dt, checks) -> int:
    """After a physics step: eq. (12)'s energy of the step into the meter
    (:func:`~hexapod_env.energy.meter_step`), then :func:`state_check`'s code.

    Args:
        meter: ``(acc, c, r, regen)``: the meter's accumulator and power coefficients.
        qvel_before: Joint velocities before the step (18,) [rad/s].
        applied: The actuators' torque of the step (18,) [N·m]. dt: The step [s].
        checks: The arguments of :func:`state_check`.
    """
    acc, c, r, regen = meter
    meter_step(acc, c, r, regen, qvel_before, applied, dt)
    qpos, qvel, trunk_xmat, normal, fall_height, cos_tilt, warnings, ground = checks
    return state_check(qpos, qvel, trunk_xmat, normal, fall_height, cos_tilt, warnings, ground)


@kernel
def slip_sample(site_xpos, foot_site, stance, was_stance, anchor, normal) -> float:
    """Largest in-plane drift of a stance foot from its touchdown point [m] (-1: none).

    Feet that touch down now (``stance`` and not ``was_stance``) get their anchor (6, 3) set
    to where they are. The drift is the foot's displacement from the anchor with its
    component along the terrain ``normal`` removed.
    """
    worst = -1.0
    for leg in range(stance.shape[0]):
        if not stance[leg]:
            continue
        f = site_xpos[foot_site[leg]]
        if not was_stance[leg]:
            anchor[leg, 0], anchor[leg, 1], anchor[leg, 2] = f[0], f[1], f[2]
        d0, d1, d2 = f[0] - anchor[leg, 0], f[1] - anchor[leg, 1], f[2] - anchor[leg, 2]
        along = d0 * normal[0] + d1 * normal[1] + d2 * normal[2]
        d0, d1, d2 = d0 - along * normal[0], d1 - along * normal[1], d2 - along * normal[2]
        worst = max(worst, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    return worst


@kernel
def tracking_error(q_ref, qpos) -> float:
    """max_j |q_ref[j] − q[j]| over the joints, q = ``qpos[7:]`` [rad]."""
    worst = 0.0
    for j in range(q_ref.shape[0]):
        worst = max(worst, abs(q_ref[j] - qpos[7 + j]))
    return worst


@dataclass(frozen=True)
class WalkerConfig:
    """Low-level settings of a walk.

    Attributes:
        controller: ``"energy"``, ``"torque"``, ``"pinv"`` or ``"pd"``.
        dynamics: Controller model, ``"mujoco"`` (default: measured ~10× cheaper) or
            ``"pinocchio"``.
        qp_every: Physics steps per optimiser solve and plan sample [-], an integer within
            [1, :data:`MAX_QP_EVERY`] (also at every stance change); in between, the PD term
            follows references expanded to second order (:mod:`hexapod_env.walker.actuation`).
        friction: Ground Coulomb friction of the simulated terrain [-].
        controller_friction: μ assumed by the QPs' friction pyramid [-], within (0, 2]
            (the environments default it to 0.75 × ``friction``).
        normal_min: Normal-force floor of the QPs [N].
        kappa: Regeneration fraction of the power model [-].
        motors: Motor constants (power model and torque limits).
        gains: PD gains of eq. (41); None takes each controller's default (the position-control
            baseline uses stiffer gains, see ``control.base.POSITION_GAINS``).
        solver: QP backend, ``"daqp"`` or ``"osqp"``.
        pinv_variant: Reading of eq. (2) for ``controller="pinv"``: ``"contact"`` (default,
            minimum-norm contact forces) or ``"torque"`` (minimum-norm torque), see
            :mod:`hexapod_env.control.pinv`.
        fall_height: Trunk height above the terrain below which the robot has fallen [m].
        fall_tilt_deg: Trunk tilt from the terrain normal beyond which it has fallen [deg].
        record: Keep per-step traces (power, forces, tracking error, ...).
        fast: Take each solve step whose warm optimiser step is accepted through one compiled
            call (:mod:`hexapod_env.walker.fast`; bit-identical, for the QP controllers with
            the DAQP solver on the ``"mujoco"`` dynamics). False solves every step through
            the layers' Python APIs (the reference, for comparison).
        native: With ``fast`` and no traces, run the physics steps in the compiled loop
            (:mod:`hexapod_env.walker.native`; bit-identical to the Python loop, which
            False keeps, as with traces).
    """

    controller: str = "energy"
    dynamics: str = "mujoco"
    qp_every: int = 1
    friction: float = 0.8
    controller_friction: float = 0.6
    normal_min: float = 5.0
    kappa: float = 0.0
    motors: RobotMotors = DEFAULT_MOTORS
    gains: PDGains | None = None
    solver: str = "daqp"
    pinv_variant: str = "contact"
    fall_height: float = 0.3
    fall_tilt_deg: float = 30.0
    record: bool = True
    fast: bool = True
    native: bool = True

    def __post_init__(self):
        check_integer("qp_every", self.qp_every, 1, MAX_QP_EVERY)
        if not 0.0 < self.fall_height < robot.GEOMETRY.home_height:
            raise ValueError(f"fall_height must be within (0, 0.525) m, got {self.fall_height!r}")
        if not 0.0 < self.fall_tilt_deg < 90.0:
            raise ValueError(f"fall_tilt_deg must be within (0, 90), got {self.fall_tilt_deg!r}")
        robot.check_friction(self.friction)
        if self.pinv_variant not in PINV_VARIANTS:
            raise ValueError(
                f"pinv_variant must be one of {PINV_VARIANTS}, got {self.pinv_variant!r}"
            )
        check_real("controller_friction", self.controller_friction, 0.0, 2.0, low_open=True)
        if not isinstance(self.motors, RobotMotors):  # a wrong type, as every check says
            raise TypeError(
                f"motors must be a hexapod_env.model.motors.RobotMotors (DEFAULT_MOTORS, or one "
                f"made from it with dataclasses.replace), got {self.motors!r}"
            )
        if not isinstance(self.dynamics, str):
            raise TypeError(
                f"dynamics must be a str, one of {DYNAMICS_BACKENDS}, got {self.dynamics!r}"
            )


@dataclass
class WalkResult:
    """Summary of a walk (traces in :attr:`traces` when recorded).

    Attributes:
        duration: Simulated time [s]. distance: Trunk advance along the terrain x axis [m].
        energy: Metered electrical energy [J]. average_power: energy / duration [W].
        average_speed: distance / duration [m/s]. cot: E/(m g d) [-].
        stop_reason: "" for a completed walk, else "fall", "divergence", "plan_singular" (a
            plan sample with non-finite joint targets), "plan_unreachable" (a modulated
            trunk out of the legs' reach), "mujoco_warning:…", or a reason a task gave
            :meth:`~hexapod_env.walker.Walker.stop` (the environments' "lost_ground:speed",
            "lost_ground:slip" and "plan_unreachable" where no phase is reachable).
        solver_status: Count of controller calls per status name.
        warnings: MuJoCo warning counts by name (non-zero only).
        max_slip: Largest in-plane displacement of any stance foot within one stance
            phase [m]. max_tracking_error: Largest |q_d − q| [rad]. Both are sampled every
            step when traces are recorded, else every :data:`SLIP_EVERY` steps.
    """

    duration: float
    distance: float
    energy: float
    average_power: float
    average_speed: float
    cot: float
    stop_reason: str
    solver_status: dict[str, int]
    warnings: dict[str, int]
    max_slip: float
    max_tracking_error: float
    traces: Traces | None = None

    @property
    def fell(self) -> bool:
        return self.stop_reason != ""

    @property
    def solver_failures(self) -> int:
        """Controller calls whose optimiser did not solve the full problem."""
        ok = {"solved", "held", "not_applicable"}
        return sum(n for status, n in self.solver_status.items() if status not in ok)
