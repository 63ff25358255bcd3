"""Force-distribution data of one control step, shared by every optimiser (eqs. 28–37).

With q̈ = q̈_d from the planner, eq. (28) splits into the 6 floating-base rows, which constrain
the contact forces alone, and the 18 joint rows, which give the joint torque affinely in them:

    G_bᵀ λ = b_b,     τ = b_j − G_jᵀ λ,     b = M q̈_d + h                          (28)–(31)

Forces λ are expressed per stance foot in its contact frame (t₁, t₂, n), n the terrain
normal under that foot (one normal for all feet on a plane, each foot's own on a course),
so the unilateral constraint (34) bounds λ_n and the friction pyramid (35)–(36) is block
sparse. Swing feet carry no force: their rows do not exist, and their joints' torque is
the constant b_j of those rows (not an optimisation variable).

The numbers themselves are computed once per step by the compiled kernels of
:mod:`hexapod_env.control.problem` into one flat buffer (:attr:`ForceProblem.data`);
the attributes here are views of it.

Compiled kernels of the force problem (:class:`~hexapod_env.control.problem.ForceProblem`).

With q̈ = q̈_d, eq. (28) splits into base rows and joint rows (eqs. 28–31),

    G_bᵀ λ = b_b,     τ = b_j − G_jᵀ λ,     b = M q̈_d + h,

and, leg by leg, λᵢ = λ0ᵢ − Lᵢ τᵢ with Lᵢ = Bᵢ⁻¹, Bᵢ leg i's 3×3 block of G_jᵀ and
λ0 = L b_s (:meth:`ForceProblem.leg_maps`). These kernels compute exactly that, once per control
step, into one flat buffer per problem laid out by :func:`problem_views`:

    b (nv) | G = Jc in the contact frame (3k × nv) | L (k × 3 × 3) | λ0 (3k)

One buffer means one allocation and one argument per kernel call on the hot path.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from hexapod_env.dynamics import ContactDynamics
from hexapod_env.jit import kernel
from hexapod_env.model.robot import N_JOINTS

SINGULAR_GAIN = 1e6
"""Largest |entry| of a leg's force-from-torque map L_i accepted before calling it singular."""


def problem_size(k: int, nv: int) -> int:
    """Length of the flat buffer of a problem with k stance feet and nv velocities."""
    return nv + 3 * k * nv + 12 * k


def problem_views(data, k):
    """(b (nv,), G (3k, nv), L (k, 3, 3), λ0 (3k,)) as views of a problem's flat buffer."""
    nf = 3 * k
    nv = (data.shape[0] - 12 * k) // (1 + nf)
    end_g = nv + nf * nv
    g = data[nv:end_g].reshape((nf, nv))
    inv = data[end_g : end_g + 9 * k].reshape((k, 3, 3))
    return data[:nv], g, inv, data[end_g + 9 * k : end_g + 12 * k]


views = kernel(problem_views)
"""Compiled :func:`problem_views`, for use inside other kernels."""


@kernel
def frame_of(rot, f):
    """Foot ``f``'s contact frame (3, 3) of ``rot`` (m, 3, 3): one frame for all feet (m = 1)
    or one per stance foot (m = k)."""
    return rot[f] if rot.shape[0] > 1 else rot[0]


@kernel
def fill_problem(M, h, Jc, qdd, rot, sj, data) -> bool:
    """Write b = M q̈_d + h, G = Jc per foot in its contact frame, L and λ0.

    ``rot`` (m, 3, 3) holds the contact frames: one for all feet (m = 1) or one per stance
    foot (m = k, :func:`frame_of`).

    Lᵢ is the closed-form (cofactor) inverse of Bᵢ, where
    Bᵢ[a, c] = ∂τ_a/∂λ_c = G[3i + c, 6 + sj[3i + a]].

    Returns:
        False when a stance leg is singular (some |Lᵢ| entry not below :data:`SINGULAR_GAIN`,
        which also catches a zero determinant).
    """
    k = sj.shape[0] // 3
    b, g, inv, lam0 = views(data, k)
    nv = b.shape[0]
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * qdd[j]
        b[i] = acc + h[i]
    for f in range(k):
        r = 3 * f
        R = frame_of(rot, f)
        rotate = R[2, 2] != 1.0  # flat ground: the contact frame is the world frame
        for a in range(3):
            for c in range(nv):
                if rotate:
                    g[r + a, c] = (
                        R[0, a] * Jc[r, c] + R[1, a] * Jc[r + 1, c] + R[2, a] * Jc[r + 2, c]
                    )
                else:
                    g[r + a, c] = Jc[r + a, c]
    regular = True
    for f in range(k):
        r = 3 * f
        c0, c1, c2 = 6 + sj[r], 6 + sj[r + 1], 6 + sj[r + 2]
        b00, b01, b02 = g[r, c0], g[r + 1, c0], g[r + 2, c0]
        b10, b11, b12 = g[r, c1], g[r + 1, c1], g[r + 2, c1]
        b20, b21, b22 = g[r, c2], g[r + 1, c2], g[r + 2, c2]
        m00 = b11 * b22 - b12 * b21
        m01 = b02 * b21 - b01 * b22
        m02 = b01 * b12 - b02 * b11
        m10 = b12 * b20 - b10 * b22
        m11 = b00 * b22 - b02 * b20
        m12 = b02 * b10 - b00 * b12
        m20 = b10 * b21 - b11 * b20
        m21 = b01 * b20 - b00 * b21
        m22 = b00 * b11 - b01 * b10
        det = b00 * m00 + b01 * m10 + b02 * m20
        L = inv[f]
        L[0, 0], L[0, 1], L[0, 2] = m00 / det, m01 / det, m02 / det
        L[1, 0], L[1, 1], L[1, 2] = m10 / det, m11 / det, m12 / det
        L[2, 0], L[2, 1], L[2, 2] = m20 / det, m21 / det, m22 / det
        for a in range(3):
            for c in range(3):
                if not abs(L[a, c]) < SINGULAR_GAIN:  # inf or NaN where det = 0
                    regular = False
        s0, s1, s2 = b[c0], b[c1], b[c2]
        for a in range(3):
            lam0[r + a] = L[a, 0] * s0 + L[a, 1] * s1 + L[a, 2] * s2
    return regular


NORMAL_FLOOR_MARGIN = 1e-3
"""How far below k·f_min [N] the total normal force that eq. (28) asks for must be before
:func:`normal_floor_unreachable` calls the step infeasible; a closer case goes to the solver,
whose own feasibility tolerance applies to its scaled rows, not to newtons."""
UNIT_WEIGHT_TOL = 1e-12
"""Largest deviation of a computed weight of :func:`normal_floor_unreachable` from 0 or 1 [-]
(they are exact to round-off, ~1e-16, for a world-frame floating base)."""


@kernel
def normal_floor_unreachable(data, k, rot, normal_min) -> bool:
    """Whether eq. (28)'s base rows ask the stance feet for less total normal force than
    eq. (34)'s floor allows, so that no contact forces meet both, whatever the friction
    pyramid and the torque bounds (the full QP and the relaxed one are then infeasible).

    With one contact frame for all feet (normal n), the combination nᵀ of the three
    translational base rows reads Σᵢ wᵢᵀ λᵢ = nᵀ b_b[:3], where wᵢ = G[3i:3i+3, :3] n is
    (0, 0, 1) for a floating base whose translational velocity is in the world frame (the
    foot Jacobian's translational block is the identity): the normal forces must sum to
    nᵀ b_b[:3], and each is at least f_min. The weights are computed, not assumed.

    Args:
        data: The problem's flat buffer (:func:`fill_problem`).
        k: Number of stance feet.
        rot: Contact frames (m, 3, 3), as :func:`fill_problem` takes them.
        normal_min: Eq. (34)'s floor f_min on each normal force [N].

    Returns:
        True where the step is certainly infeasible (nᵀ b_b[:3] below k·f_min by more than
        :data:`NORMAL_FLOOR_MARGIN`); False otherwise, and also where the feet have their own
        frames or a weight is off 0 or 1 by more than :data:`UNIT_WEIGHT_TOL` (no verdict).
    """
    if rot.shape[0] != 1:
        return False
    b, g, _, _ = views(data, k)
    n0, n1, n2 = rot[0, 0, 2], rot[0, 1, 2], rot[0, 2, 2]
    for i in range(3 * k):
        w = n0 * g[i, 0] + n1 * g[i, 1] + n2 * g[i, 2]
        expected = 1.0 if i % 3 == 2 else 0.0
        if not abs(w - expected) <= UNIT_WEIGHT_TOL:
            return False
    total = n0 * b[0] + n1 * b[1] + n2 * b[2]
    return total < k * normal_min - NORMAL_FLOOR_MARGIN


@kernel
def forces_from_torque(data, k, tau_s, lam) -> None:
    """λ = λ0 − L τ_s leg by leg, into ``lam`` (3k,) [N]."""
    _, _, inv, lam0 = views(data, k)
    for f in range(k):
        r = 3 * f
        L = inv[f]
        t0, t1, t2 = tau_s[r], tau_s[r + 1], tau_s[r + 2]
        for a in range(3):
            lam[r + a] = lam0[r + a] - (L[a, 0] * t0 + L[a, 1] * t1 + L[a, 2] * t2)


@kernel
def joint_torque(data, k, lam, tau) -> None:
    """Joint rows of eq. (28): τ = b_j − G_jᵀ λ, into ``tau`` (nv − 6,) [N·m]."""
    b, g, _, _ = views(data, k)
    for j in range(tau.shape[0]):
        acc = 0.0
        for r in range(lam.shape[0]):
            acc += g[r, 6 + j] * lam[r]
        tau[j] = b[6 + j] - acc


@kernel
def to_world(rot, lam, world) -> None:
    """Contact-frame forces (t₁, t₂, n) of each foot in the world frame, into ``world``
    (``rot``: the frames of :func:`fill_problem`)."""
    for f in range(lam.shape[0] // 3):
        r = 3 * f
        R = frame_of(rot, f)
        for a in range(3):
            world[r + a] = R[a, 0] * lam[r] + R[a, 1] * lam[r + 1] + R[a, 2] * lam[r + 2]


@kernel
def recover(data, k, rot, tau_s, tau, world) -> float:
    """τ (18,) and world forces (3k,) from optimal stance torques τ_s, written in place.

    Returns:
        Eq. (28)'s base residual ‖G_bᵀ λ − b_b‖² / (1 + ‖b_b‖²) at λ = λ0 − L τ_s [-].
    """
    lam = np.empty(3 * k)
    forces_from_torque(data, k, tau_s, lam)
    joint_torque(data, k, lam, tau)
    to_world(rot, lam, world)
    b, g, _, _ = views(data, k)
    residual, base = 0.0, 0.0
    for r in range(6):
        acc = 0.0
        for i in range(3 * k):
            acc += g[i, r] * lam[i]
        residual += (acc - b[r]) ** 2
        base += b[r] * b[r]
    return residual / (1.0 + base)


FRICTION_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]])
"""Rows of C_i in eq. (36) acting on (F_Tx, F_Ty); each row also has −μ on F_N."""


@functools.lru_cache(maxsize=64)
def _contact_frame(normal: tuple[float, float, float]) -> np.ndarray:
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(t1) < 1e-6:
        t1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
    t1 /= np.linalg.norm(t1)
    rot = np.column_stack([t1, np.cross(n, t1), n])
    rot.flags.writeable = False
    return rot


_LAST_FRAME: list = [None, None, None]
"""(normal array, its values, frame) of the last call: a walker passes the same array."""


def contact_frame(normal) -> np.ndarray:
    """Rotation whose columns are (t₁, t₂, n): t₁ is world x projected onto the terrain."""
    if isinstance(normal, np.ndarray):
        last, values, frame = _LAST_FRAME
        if normal is last and values == (normal[0], normal[1], normal[2]):
            return frame
        frame = _contact_frame(tuple(normal.tolist()))
        if normal.shape == (3,):
            _LAST_FRAME[:] = [normal, (normal[0], normal[1], normal[2]), frame]
        return frame
    return _contact_frame(tuple(float(v) for v in normal))


PER_FOOT_SHAPE = (6, 3)
"""Shape of per-foot normals: one row per leg in LEG_NAMES order (swing rows unused)."""


def contact_frames(normal, stance: tuple[int, ...]) -> np.ndarray:
    """The contact frames of the stance feet as :func:`fill_problem` takes them, (m, 3, 3).

    Args:
        normal: One terrain normal for all feet (3,), or one per leg (6, 3) in LEG_NAMES
            order (the rows of the stance legs are used).
        stance: Stance legs (indices).

    Returns:
        (1, 3, 3) for one normal; (k, 3, 3), foot by foot in stance order, for per-leg ones.

    Raises:
        ValueError: for any other shape.
    """
    shape = np.shape(normal)
    if shape == (3,):
        return contact_frame(normal)[None]
    if shape != PER_FOOT_SHAPE:
        raise ValueError(f"normal must have shape (3,) or (6, 3), got {shape}")
    normal = np.asarray(normal, dtype=float)
    return np.stack([_contact_frame(tuple(normal[leg].tolist())) for leg in stance])


@functools.lru_cache(maxsize=128)
def stance_layout(stance: tuple[int, ...]) -> np.ndarray:
    """Indices of the stance legs' joints (3k,), leg by leg (read-only)."""
    sj = np.array([3 * leg + j for leg in stance for j in range(3)], dtype=np.int64)
    sj.flags.writeable = False
    return sj


@dataclass(frozen=True)
class ForceLimits:
    """Inequality data of eqs. (34)–(36).

    Attributes:
        friction: Friction coefficient μ the controller assumes [-] (eq. 36).
        normal_min: Floor on each stance foot's normal force, eq. (34)'s F_N > 0 [N].
    """

    friction: float = 0.6
    normal_min: float = 5.0

    def __post_init__(self):
        if not np.isfinite(self.friction) or not 0.0 < self.friction <= 2.0:
            raise ValueError(f"friction must be within (0, 2], got {self.friction!r}")
        if not np.isfinite(self.normal_min) or self.normal_min < 0.0:
            raise ValueError(f"normal_min must be >= 0 N, got {self.normal_min!r}")

    def friction_block(self) -> np.ndarray:
        """C_i of eq. (36) for one foot, (4, 3); C_i λ_i ≤ 0."""
        return np.column_stack([FRICTION_SIGNS, np.full(4, -self.friction)])


class ForceProblem:
    """Equality and inequality data of one control step, in the contact-frame forces λ.

    Args:
        dyn: Dynamics terms for the stance set.
        qdd: Desired generalised acceleration (24,) (MuJoCo convention).
        normal: Terrain normal in the world: one for all feet (3,) or one per leg (6, 3).
        tau_limit: Symmetric torque limits of the 18 joints [N·m] (eq. 33).
        limits: Friction and normal-force floor.

    Attributes:
        k: Number of stance feet. nf: Number of force variables, 3k.
        b: M q̈_d + h (24,). Gb_T: G_bᵀ (6, 3k). A: G_jᵀ (18, 3k), so τ = b_j − A λ.
        stance_joints: Indices of the stance legs' joints (3k,); the others have τ = b_j.
        frames: Contact frames (t₁, t₂, n) of the stance feet, (1, 3, 3) for one normal or
            (k, 3, 3) for per-leg normals (:func:`contact_frames`).
        data: Flat buffer of b, G, L, λ0 (:func:`~hexapod_env.control.problem.problem_views`).
    """

    def __init__(self, dyn: ContactDynamics, qdd, normal, tau_limit, limits: ForceLimits):
        self.stance = dyn.stance
        self.k = k = len(dyn.stance)
        self.nf = 3 * k
        self.limits = limits
        self.tau_limit = tau_limit
        self.frames = contact_frames(normal, self.stance)
        self.stance_joints = stance_layout(self.stance)
        self.data = np.empty(problem_size(k, dyn.h.shape[0]))
        qdd = np.asarray(qdd, dtype=float)
        self._regular = fill_problem(
            dyn.M, dyn.h, dyn.Jc, qdd, self.frames, self.stance_joints, self.data
        )

    @property
    def rot(self) -> np.ndarray:
        """The one contact frame (3, 3) of every foot.

        Raises:
            ValueError: where the feet have their own normals (see :attr:`frames`).
        """
        if self.frames.shape[0] != 1:
            raise ValueError("the feet have their own contact frames: see ForceProblem.frames")
        return self.frames[0]

    def foot_frame(self, f: int) -> np.ndarray:
        """Stance foot ``f``'s contact frame (3, 3) (columns t₁, t₂, n in the world)."""
        return self.frames[f if self.frames.shape[0] > 1 else 0]

    @functools.cached_property
    def _views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return problem_views(self.data, self.k)

    @property
    def b(self) -> np.ndarray:
        """M q̈_d + h (24,)."""
        return self._views[0]

    @property
    def G(self) -> np.ndarray:
        """Stance-foot Jacobians in the contact frame, (3k, 24): [G_bᵀ, G_jᵀ] stacked as rows."""
        return self._views[1]

    @property
    def Gb_T(self) -> np.ndarray:
        """G_bᵀ (6, 3k): base rows of eq. (28)."""
        return self._views[1][:, :6].T

    @property
    def A(self) -> np.ndarray:
        """G_jᵀ (18, 3k): τ = b_j − A λ."""
        return self._views[1][:, 6:].T

    def torque(self, lam: np.ndarray) -> np.ndarray:
        """Joint torque τ = b_j − G_jᵀ λ for contact-frame forces λ (3k,) [N·m]."""
        tau = np.empty(self.b.shape[0] - 6)
        joint_torque(self.data, self.k, np.asarray(lam, dtype=float), tau)
        return tau

    def world_forces(self, lam: np.ndarray) -> np.ndarray:
        """Contact forces in the world frame, (3k,) [N]."""
        world = np.empty(self.nf)
        to_world(self.frames, np.asarray(lam, dtype=float), world)
        return world

    def recover(self, tau_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Joint torques and world forces that follow from stance-joint torques, in one pass.

        Args:
            tau_s: Stance-joint torques (the first 3k entries are used) [N·m].

        Returns:
            (τ (18,) [N·m], world-frame forces (3k,) [N], eq. (28)'s base residual
            ‖G_bᵀ λ − b_b‖² / (1 + ‖b_b‖²) [-]) at λ = λ0 − L τ_s.

        Raises:
            np.linalg.LinAlgError: if a stance leg is singular (see :meth:`leg_maps`).
        """
        self.check_legs()
        tau, world = np.empty(N_JOINTS), np.empty(self.nf)
        residual = recover(self.data, self.k, self.frames, tau_s, tau, world)
        return tau, world, residual

    def friction_matrix(self) -> np.ndarray:
        """Stacked C_i of eq. (36) acting on λ, (4k, 3k); rows must be ≤ 0."""
        return np.kron(np.eye(self.k), self.limits.friction_block())

    def normal_lower(self) -> np.ndarray:
        """Lower bounds on λ (3k,): −inf on tangential components, f_min on normal ones."""
        lo = np.full(self.nf, -np.inf)
        lo[2::3] = self.limits.normal_min
        return lo

    def leg_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Per stance leg, λᵢ = λ0ᵢ − Lᵢ τᵢ: forces from the leg's own joint torques.

        G_jᵀ is block diagonal — foot i's force only loads leg i's joints — so on the stance
        joints τ_s = b_s − Bλ with B = blockdiag(Bᵢ), Bᵢ = (foot-i rows of G_j, leg-i columns)ᵀ.
        Away from leg singularities Bᵢ is invertible, Lᵢ = Bᵢ⁻¹ and λ0 = L b_s (computed with
        the problem, :func:`~hexapod_env.control.problem.fill_problem`).

        Returns:
            (L (k, 3, 3), λ0 (3k,)).

        Raises:
            np.linalg.LinAlgError: if a stance leg is (numerically) singular.
        """
        self.check_legs()
        return self._views[2], self._views[3]

    def check_legs(self) -> None:
        """Raise np.linalg.LinAlgError if a stance leg is singular (see :meth:`leg_maps`)."""
        if not self._regular:
            raise np.linalg.LinAlgError("stance leg Jacobian is singular")

    def normal_floor_unreachable(self) -> bool:
        """Whether the step certainly has no forces that meet eqs. (28) and (34), friction
        and torque bounds aside (:func:`normal_floor_unreachable`)."""
        return normal_floor_unreachable(self.data, self.k, self.frames, self.limits.normal_min)

    def forces_from_torque(self, tau_s: np.ndarray) -> np.ndarray:
        """Contact-frame forces λ = λ0 − L τ_s for stance-joint torques τ_s (3k,) [N]."""
        self.check_legs()
        lam = np.empty(self.nf)
        forces_from_torque(self.data, self.k, np.asarray(tau_s, dtype=float), lam)
        return lam

    def violations(self, lam: np.ndarray, tau: np.ndarray) -> dict[str, float]:
        """Largest violation of each constraint for a candidate (λ, τ) [N or N·m]."""
        full = np.zeros(24)
        full[6:] = tau
        dyn_res = np.abs(full + np.concatenate([self.Gb_T, self.A]) @ lam - self.b)
        fric = self.friction_matrix() @ lam
        return {
            "dynamics": float(dyn_res.max()),
            "friction": float(max(fric.max(initial=0.0), 0.0)),
            "normal": float(max((self.limits.normal_min - lam[2::3]).max(initial=0.0), 0.0)),
            "torque": float(max((np.abs(tau) - self.tau_limit).max(), 0.0)),
        }
