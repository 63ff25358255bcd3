"""Floating-base rigid-body dynamics for a stance set: M, h, J_c and J̇_c q̇ (paper eq. 1).

    M q̈ + h = Sᵀ τ + J_cᵀ λ                                                        (1)

Everything is returned in MuJoCo's generalised-velocity convention, so that the controller
can consume either backend unchanged: free-joint linear velocity in the WORLD frame, angular
velocity in the BODY frame, then the 18 joint rates. Pinocchio's free flyer uses body-frame
linear velocity; with T = blockdiag(R, I₃, I₁₈) (orthogonal) and v_mj = T v_pin:

    M_mj = T M_pin Tᵀ,   J_mj = J_pin Tᵀ,
    h_mj = T (h_pin − M_pin[:, :3] (ω_b × v_b)),   (J̇v)_mj = (J̇v)_pin − J_pin[:, :3] (ω_b × v_b),

the ω_b × v_b terms coming from Ṫᵀ v_mj. J_c holds the world-frame linear Jacobian of each
stance foot's sphere centre (site ``<leg>_foot``), 3 rows per foot in the order given.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from hexapod_env.jit import kernel
from hexapod_env.model.robot import LEG_NAMES, ROBOT_XML, RobotIndex

NV = 24
"""Generalised velocities: 6 free-joint + 18 joints."""


@dataclass
class ContactDynamics:
    """Dynamics terms of eq. (1) for one state and stance set (MuJoCo velocity convention).

    Attributes:
        M: Joint-space inertia matrix, (24, 24) [kg, kg·m, kg·m²].
        h: Bias forces (Coriolis, centrifugal, gravity), (24,) [N, N·m].
        Jc: Stacked stance-foot Jacobians, (3k, 24) [m/rad, -].
        Jcdot_v: J̇_c q̇, (3k,) [m/s²].
        stance: Indices of the stance legs into LEG_NAMES, length k.
    """

    M: np.ndarray
    h: np.ndarray
    Jc: np.ndarray
    Jcdot_v: np.ndarray
    stance: tuple[int, ...]


class MujocoDynamics:
    """M, h, J_c from MuJoCo's own computation (≈ 3 µs per call).

    Requires that ``data`` has been through ``mj_forward`` or ``mj_step1`` at the current
    state (positions and velocities), which fills the inertia, ``qfrc_bias``, ``cdof`` and
    ``subtree_com``.
    """

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.index = RobotIndex(model)
        self._Jdot = np.zeros((3, model.nv))
        self._foot_body = model.site_bodyid[self.index.foot_site].copy()
        self._sites = tuple(int(s) for s in self.index.foot_site)
        self._chains = foot_chains(model, self._foot_body)  # dofs moving each foot (6, nv)
        self._roots = model.body_rootid[self._foot_body].astype(np.int64)  # each foot's tree
        # Per checked stance tuple: itself (ints), its leg and foot-site indices as arrays.
        self._stances: dict[tuple, tuple[tuple[int, ...], np.ndarray, np.ndarray]] = {}
        self._no_jdot: dict[int, np.ndarray] = {}

    def compute(self, data: mujoco.MjData, stance, with_jdot: bool = True) -> ContactDynamics:
        """Dynamics at the state held in ``data`` for the stance legs (indices).

        Without ``with_jdot``, ``Jcdot_v`` is a shared read-only zero vector.
        """
        m = self.model
        known = self._stances.get(stance) if type(stance) is tuple else None
        stance, legs, sites = known if known is not None else self._check_stance(stance)
        M = np.empty((m.nv, m.nv))
        mujoco.mj_fullM(m, data, M)
        jc = np.empty((3 * len(stance), m.nv))
        cdof, com, xpos = data.cdof, data.subtree_com, data.site_xpos
        foot_jacobians(cdof, com, xpos, sites, legs, self._chains, self._roots, jc)
        jdv = self._jdot_v(data, stance) if with_jdot else self._zeros(3 * len(stance))
        return ContactDynamics(M, data.qfrc_bias.copy(), jc, jdv, stance)

    def _stance_arrays(self, stance: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """``(foot sites, legs)`` of the stance legs (indices) as int64 arrays."""
        known = self._stances.get(stance) if type(stance) is tuple else None
        _, legs, sites = known if known is not None else self._check_stance(stance)
        return sites, legs

    def _jdot_v(self, data: mujoco.MjData, stance: tuple[int, ...]) -> np.ndarray:
        """J̇_c q̇ of the stance feet (3k,) [m/s²]."""
        jdv = np.empty(3 * len(stance))
        for row, leg in enumerate(stance):
            point = data.site_xpos[self._sites[leg]]
            mujoco.mj_jacDot(self.model, data, self._Jdot, None, point, self._foot_body[leg])
            jdv[3 * row : 3 * row + 3] = self._Jdot @ data.qvel
        return jdv

    def _check_stance(self, stance) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
        """The stance as a tuple of ints with its leg and foot-site index arrays, memoised."""
        stance = tuple(int(i) for i in stance)
        if any(not 0 <= i < len(LEG_NAMES) for i in stance):
            raise ValueError(f"stance must hold leg indices in [0, {len(LEG_NAMES)}), got {stance}")
        legs = np.array(stance, dtype=np.int64)
        known = (stance, legs, self.index.foot_site[legs].astype(np.int64))
        if len(self._stances) < 64:  # a hexapod has 64 stance sets
            self._stances[stance] = known
        return known

    def _zeros(self, n: int) -> np.ndarray:
        z = self._no_jdot.get(n)
        if z is None:
            z = self._no_jdot[n] = np.zeros(n)
            z.flags.writeable = False
        return z


def foot_chains(model: mujoco.MjModel, bodies: np.ndarray) -> np.ndarray:
    """Per foot body, a mask over the dofs (nv,) that move it: its kinematic chain."""
    chains = np.zeros((len(bodies), model.nv), dtype=np.bool_)
    for row, body in enumerate(bodies):
        dof = model.body_dofadr[body] + model.body_dofnum[body] - 1
        if model.body_dofnum[body] == 0:  # a body without dofs: start at its parent's
            b = body
            while b > 0 and model.body_dofnum[b] == 0:
                b = model.body_parentid[b]
            dof = model.body_dofadr[b] + model.body_dofnum[b] - 1
        while dof >= 0:
            chains[row, dof] = True
            dof = model.dof_parentid[dof]
    return chains


@kernel
def foot_jacobians(cdof, subtree_com, site_xpos, sites, legs, chains, roots, out) -> None:
    """World-frame translational Jacobians (3 rows each) of the foot sites, as mj_jacSite.

    Column ``i`` of a foot's chain is ``cdof_lin + cdof_ang × (p − c)``, with ``p`` the site
    and ``c`` the centre of mass of its tree (MuJoCo's motion vectors are about it); the other
    columns are zero.
    """
    for r in range(legs.shape[0]):
        leg, site = legs[r], sites[r]
        root = roots[leg]
        o0 = site_xpos[site, 0] - subtree_com[root, 0]
        o1 = site_xpos[site, 1] - subtree_com[root, 1]
        o2 = site_xpos[site, 2] - subtree_com[root, 2]
        for i in range(out.shape[1]):
            if chains[leg, i]:
                c = cdof[i]
                out[3 * r, i] = c[3] + (c[1] * o2 - c[2] * o1)
                out[3 * r + 1, i] = c[4] + (c[2] * o0 - c[0] * o2)
                out[3 * r + 2, i] = c[5] + (c[0] * o1 - c[1] * o0)
            else:
                out[3 * r, i] = 0.0
                out[3 * r + 1, i] = 0.0
                out[3 * r + 2, i] = 0.0


class PinocchioDynamics:
    """M, h, J_c from pinocchio on the same MJCF: the controller's own model (≈ 30 µs)."""

    def __init__(self, model_path=ROBOT_XML):
        self.pin_model = pin.buildModelFromMJCF(str(model_path))
        self.pin_data = self.pin_model.createData()
        names = [self.pin_model.names[i] for i in range(2, self.pin_model.njoints)]
        expected = [f"{leg}_{jt}" for leg in LEG_NAMES for jt in ("coxa", "thigh", "shank")]
        if names != expected:
            raise ValueError(f"pinocchio joint order {names} differs from {expected}")
        self.frames = [self._foot_frame(leg) for leg in LEG_NAMES]

    def _foot_frame(self, leg: str) -> int:
        for fid, frame in enumerate(self.pin_model.frames):
            if frame.name == f"{leg}_foot" and frame.type == pin.FrameType.OP_FRAME:
                return fid
        # Older parsers register the site as a body frame; fall back to any frame of that name.
        return self.pin_model.getFrameId(f"{leg}_foot")

    @staticmethod
    def to_pinocchio(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map MuJoCo (qpos, qvel) to pinocchio (q, v): quaternion order and velocity frame."""
        q = np.concatenate([qpos[:3], qpos[4:7], qpos[3:4], qpos[7:]])
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, qpos[3:7])
        v = qvel.copy()
        v[:3] = rot.reshape(3, 3).T @ qvel[:3]
        return q, v

    def compute_state(self, qpos, qvel, stance, with_jdot: bool = True) -> ContactDynamics:
        """Dynamics at the MuJoCo state (qpos (25,), qvel (24,)) for the stance legs."""
        model, data = self.pin_model, self.pin_data
        stance = tuple(int(i) for i in stance)
        q, v = self.to_pinocchio(np.asarray(qpos, float), np.asarray(qvel, float))
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        h_pin = pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rot = data.oMi[1].rotation
        t = np.eye(NV)
        t[:3, :3] = rot
        wxv = np.cross(v[3:6], v[:3])
        jc = np.empty((3 * len(stance), NV))
        jdv = np.zeros(3 * len(stance))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for row, leg in enumerate(stance):
            fid = self.frames[leg]
            j_pin = pin.getFrameJacobian(model, data, fid, lwa)[:3]
            jc[3 * row : 3 * row + 3] = j_pin @ t.T
            if with_jdot:
                acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
                jdv[3 * row : 3 * row + 3] = acc - j_pin[:, :3] @ wxv
        m_mj = t @ m_pin @ t.T
        h_mj = t @ (h_pin - m_pin[:, :3] @ wxv)
        return ContactDynamics(m_mj, h_mj, jc, jdv, stance)

    def compute(self, data: mujoco.MjData, stance, with_jdot: bool = True) -> ContactDynamics:
        """Same interface as :meth:`MujocoDynamics.compute`, from ``data.qpos``/``qvel``."""
        return self.compute_state(data.qpos, data.qvel, stance, with_jdot)


BACKENDS = ("mujoco", "pinocchio")


def make_dynamics(backend: str, model: mujoco.MjModel):
    """Build a dynamics backend by name: ``"mujoco"`` or ``"pinocchio"``."""
    if backend == "mujoco":
        return MujocoDynamics(model)
    if backend == "pinocchio":
        return PinocchioDynamics()
    raise ValueError(f"dynamics backend must be one of {BACKENDS}, got {backend!r}")


def jacobian_inputs(dynamics: MujocoDynamics, stance: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """The index arrays :func:`foot_jacobians` takes for the stance legs (indices) of
    ``dynamics``' model: ``(foot sites, legs, chains, roots)``, int64 copies (for a compiled
    caller that evaluates J_c itself, as :meth:`MujocoDynamics.compute` does).

    Raises:
        ValueError: a stance index outside [0, 6).
    """
    sites, legs = dynamics._stance_arrays(stance)
    return sites.copy(), legs.copy(), dynamics._chains.copy(), dynamics._roots.copy()
