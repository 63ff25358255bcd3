"""Shared interface of the force-distribution controllers (paper eq. 41).

    τ = Opt(q, q̇, q̈_d) + K_P (q_d − q) + K_D (q̇_d − q̇)                              (41)

Every controller receives the dynamics terms of eq. (1) for the current stance set
(:class:`~hexapod_env.dynamics.ContactDynamics`) and a :class:`ControlTarget` from the planner,
and returns a :class:`ControlOutput` whose torque is always finite and within the limits.

The controller base class: eq. (41) around an optimiser term, with failure handling.

Position control only: the paper's hardware baseline (Fig. 22), eq. (41) with Opt = 0.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.control.problem import stance_layout
from hexapod_env.dynamics import ContactDynamics
from hexapod_env.energy import PowerModel
from hexapod_env.jit import kernel, unroll
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.model.robot import JOINT_TYPES, N_JOINTS, N_LEGS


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
        normal: Terrain unit normal in the world frame: one for every foot (3,), or each
            foot's own (6, 3), one row per leg in LEG_NAMES order (the stance rows are used),
            for the friction pyramid and unilateral constraint of eqs. (34)–(36) per foot.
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
        status: Solver outcome by name ("solved", "fallback_swing_limit", "fallback_relaxed",
            "fallback_pinv", "fallback_hold", "not_applicable", ...).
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


def pd_term(kp, kd, q_d, q, qd_d, qd):
    """Joint PD term K_P (q_d − q) + K_D (q̇_d − q̇) of eq. (41) [N·m].

    Plain arithmetic: applies to arrays (NumPy broadcasting) and to scalars inside kernels.
    """
    return kp * (q_d - q) + kd * (qd_d - qd)


_pd_term = kernel(pd_term)


@kernel
def eq41_torque(tau_opt, kp, kd, q_d, q, qd_d, qd, limit, out) -> int:
    """Write τ = τ_opt + PD (eq. 41) clipped to ±limit into ``out`` (18,) [N·m].

    Returns:
        0 when done, 2 if some unclipped torque was not finite, 3 if an input's length
        differs from ``out``'s (nothing written).
    """
    n = out.shape[0]
    for a in unroll((tau_opt, kp, kd, q_d, q, qd_d, qd, limit)):
        if a.shape[0] != n:
            return 3
    finite = True
    for j in range(n):
        tau = tau_opt[j] + _pd_term(kp[j], kd[j], q_d[j], q[j], qd_d[j], qd[j])
        finite = finite and math.isfinite(tau)
        hi = limit[j]
        out[j] = hi if tau > hi else (-hi if tau < -hi else tau)
    return 0 if finite else 2


@kernel
def eq41_output(tau_opt, lam, flat_index, kp, kd, q_d, q, qd_d, qd, limit, tau, forces) -> int:
    """The output stage of eq. (41): check the optimiser term, place forces, clip torques.

    Scatters the stance forces ``lam`` (3k,) to ``forces.ravel()[flat_index]`` and writes τ
    (:func:`eq41_torque`) into ``tau``.

    Returns:
        0 when done, 1 if τ_opt or the forces are not finite (nothing written), else the
        code of :func:`eq41_torque`; 3 also if the forces have the wrong length.
    """
    if flat_index.size and lam.size != flat_index.size:
        return 3
    if not (_finite(tau_opt) and _finite(lam)):
        return 1
    flat = forces.ravel()
    for i in range(flat_index.shape[0]):
        flat[flat_index[i]] = lam[i]
    return eq41_torque(tau_opt, kp, kd, q_d, q, qd_d, qd, limit, tau)


@kernel
def _finite(a) -> bool:
    flat = a.ravel()
    bad = False
    for i in range(flat.shape[0]):
        x = flat[i]
        bad |= (x - x) != 0.0  # NaN exactly for ±inf and NaN; branch-free, vectorises
    return not bad


@kernel
def _all_finite(arrays) -> bool:
    for a in unroll(arrays):  # noqa: SIM110 - numba cannot unroll into a generator
        if not _finite(a):
            return False
    return True


def all_finite(*arrays: np.ndarray) -> bool:
    """True when every entry of every array is finite (one compiled pass: hot path)."""
    return _all_finite(arrays)


MAX_CHECKED_STANCES = 1024
"""Bound on the memo of validated stance tuples (a walk meets a handful)."""
_CHECKED_STANCES: set[tuple] = set()


def check_inputs(target: ControlTarget, *state: np.ndarray) -> bool:
    """Reject a malformed or non-finite planner target before it reaches a solver, and say
    whether ``state`` is finite.

    Target and state are checked for finiteness in one pass.

    Raises:
        ValueError: for a malformed or non-finite target.
    """
    if (
        target.q.shape != (N_JOINTS,)
        or target.qd.shape != (N_JOINTS,)
        or target.qdd.shape != (N_JOINTS + 6,)
    ):
        raise ValueError(
            "target q, qd must have shape (18,) and qdd (24,), got "
            f"{np.shape(target.q)}, {np.shape(target.qd)}, {np.shape(target.qdd)}"
        )
    normal = target.normal
    if not isinstance(normal, np.ndarray):
        normal = np.asarray(normal, dtype=float)
    if normal.shape != (3,) and normal.shape != (N_LEGS, 3):
        raise ValueError(f"target normal must have shape (3,) or (6, 3), got {normal.shape}")
    arrays = (target.q, target.qd, target.qdd, normal)
    state_ok = _all_finite(arrays + state)
    if not state_ok and not _all_finite(arrays):
        raise ValueError("target q, qd, qdd and normal must be finite")
    stance = target.stance if type(target.stance) is tuple else tuple(target.stance)
    if stance not in _CHECKED_STANCES:
        if any(not 0 <= i < N_LEGS for i in stance):
            raise ValueError(f"target.stance must hold leg indices in [0, {N_LEGS}), got {stance}")
        if len(_CHECKED_STANCES) < MAX_CHECKED_STANCES:
            _CHECKED_STANCES.add(stance)
    return state_ok


_HELD_FORCES = np.zeros((N_LEGS, 3))
_HELD_FORCES.flags.writeable = False
"""Forces reported on a held step (no new distribution was computed): shared, read-only."""
_NO_FORCES = np.zeros(0, dtype=np.int64)
"""Flat force indices of a controller without dynamics (no stance forces are placed)."""


class Controller(ABC):
    """τ = Opt(q, q̇, q̈_d) + K_P (q_d − q) + K_D (q̇_d − q̇), eq. (41).

    Subclasses implement :meth:`optimise`. Whatever happens inside it, :meth:`compute`
    returns a finite torque within the motor limits: a non-finite state or optimiser result
    holds the last valid torque and names the failure in the info.

    Args:
        motors: Motor constants (torque limits and power model).
        gains: PD gains of eq. (41).
        kappa: Regeneration fraction κ ∈ [0, 1] of the power model.
    """

    name = "base"
    needs_dynamics = True
    """False for controllers that ignore the model (``compute`` then accepts ``dyn=None``)."""

    def __init__(
        self,
        motors: RobotMotors = DEFAULT_MOTORS,
        gains: PDGains = PDGains(),
        kappa: float = 0.0,
    ):
        self.motors = motors
        self.gains = gains
        self.power_model = PowerModel(motors, kappa)
        self.tau_limit = motors.torque_limit
        self._kp = gains.kp
        self._kd = gains.kd
        self.reset()

    def reset(self) -> None:
        """Forget solver state and the last torque (call on episode reset)."""
        self._last_tau = np.zeros(N_JOINTS)

    @abstractmethod
    def optimise(
        self, dyn: ContactDynamics, qvel: np.ndarray, target: ControlTarget
    ) -> tuple[np.ndarray, np.ndarray, SolveInfo]:
        """Optimiser term: (τ_opt (18,), stance forces (3k,) world frame, info)."""

    def compute(
        self, dyn: ContactDynamics | None, qpos: np.ndarray, qvel: np.ndarray, target: ControlTarget
    ) -> ControlOutput:
        """Torque for the MuJoCo state (qpos (25,), qvel (24,)) and the planner target."""
        start = time.perf_counter()
        if dyn is None:
            state_ok = check_inputs(target, qpos, qvel)
        else:
            state_ok = check_inputs(target, qpos, qvel, dyn.M, dyn.h, dyn.Jc)
        forces = np.zeros((N_LEGS, 3))
        if not state_ok:
            info = SolveInfo(status="fallback_hold", failure="non_finite_state")
            return self._hold(forces, info, start)
        tau_opt, lam, info = self.optimise(dyn, qvel, target)
        tau = np.empty(N_JOINTS)
        code = eq41_output(
            tau_opt,
            lam,
            _NO_FORCES if dyn is None else stance_layout(dyn.stance),
            self._kp,
            self._kd,
            target.q,
            qpos[7:],
            target.qd,
            qvel[6:],
            self.tau_limit,
            tau,
            forces,
        )
        if code == 3:
            raise ValueError(
                f"eq. (41) needs 18 joints and 3 forces per stance foot, got tau_opt "
                f"{np.shape(tau_opt)}, forces {np.shape(lam)}, q {np.shape(qpos)}"
            )
        if code:  # τ_opt, the forces or the applied torque not finite
            info.failure = info.failure or "non_finite_solution"
            info.status = "fallback_hold"
            return self._hold(np.zeros((N_LEGS, 3)), info, start)
        info.solve_time = time.perf_counter() - start
        return self._commit(tau, tau_opt, forces, info)

    def _commit(self, tau, tau_opt, forces, info: SolveInfo) -> ControlOutput:
        """The output of a finished step, keeping ``tau`` as the torque to hold should a later
        step fail (:meth:`_keep`)."""
        self._keep(tau)
        return ControlOutput(tau, tau_opt, forces, info)

    def _keep(self, tau: np.ndarray) -> None:
        """Keep ``tau`` (18,) [N·m], the applied torque of a finished step, as the torque to
        hold should a later step fail; the caller must not write to it afterwards. (A step
        finished outside :meth:`compute` reaches it through
        :class:`~hexapod_env.control.fast.WarmStart`.)"""
        self._last_tau = tau

    def hold(
        self, tau_opt: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, target
    ) -> ControlOutput:
        """Eq. (41) with a previously computed optimiser term (QP slower than the PD rate).

        ``target`` needs only ``q`` and ``qd`` (a :class:`ControlTarget` or a plan sample).
        """
        tau = self._eq41(tau_opt, qpos, qvel, target)
        if tau is None:
            return self._hold(
                np.zeros((N_LEGS, 3)),
                SolveInfo("fallback_hold", failure="non_finite_state"),
                time.perf_counter(),
            )
        self._last_tau = tau
        return ControlOutput(tau, tau_opt, _HELD_FORCES, SolveInfo(status="held"))

    def _eq41(self, tau_opt, qpos, qvel, target: ControlTarget) -> np.ndarray | None:
        """Eq. (41) clipped to the torque limits, or None where it is not finite."""
        tau = np.empty(N_JOINTS)
        kp, kd, limit = self._kp, self._kd, self.tau_limit
        code = eq41_torque(tau_opt, kp, kd, target.q, qpos[7:], target.qd, qvel[6:], limit, tau)
        if code == 3:
            raise ValueError(f"eq. (41) needs 18 joints, got tau_opt {np.shape(tau_opt)}")
        return None if code else tau

    def _hold(self, forces, info: SolveInfo, start: float) -> ControlOutput:
        tau = self._last_tau.copy()
        info.solve_time = time.perf_counter() - start
        return ControlOutput(tau, np.zeros(N_JOINTS), forces, info)


class PDController(Controller):
    """τ = K_P (q_d − q) + K_D (q̇_d − q̇): no model, no force distribution.

    Args:
        gains: PD gains; defaults to the stiffer :data:`POSITION_GAINS`.
        Other arguments: see :class:`Controller`.
    """

    name = "pd"
    needs_dynamics = False

    def __init__(self, motors=DEFAULT_MOTORS, gains: PDGains | None = None, kappa: float = 0.0):
        super().__init__(motors, gains if gains is not None else POSITION_GAINS, kappa)

    def optimise(self, dyn: ContactDynamics | None, qvel: np.ndarray, target: ControlTarget):
        """Zero optimiser term; reports no contact forces (none are planned)."""
        return np.zeros(N_JOINTS), np.zeros(3 * len(target.stance)), SolveInfo()
