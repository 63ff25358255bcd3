"""Changes to a compiled ElSpider model in place: a payload on the trunk, the ground's μ.

A randomised episode changes the physics without compiling a new scene: :func:`set_payload`
rewrites the trunk's inertial (mass, centre of mass, inertia) as the nominal trunk plus a
point mass, and :func:`set_ground_friction` the floor's μ. Both start from the nominal values
each time, so they can be applied again and again to one model; the MJCF is not touched.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hexapod_env.checks import check_real
from hexapod_env.model import robot

MAX_PAYLOAD = 100.0
"""Heaviest payload :func:`set_payload` accepts [kg] (about a third of the robot's mass)."""


def _trunk_id(model: mujoco.MjModel) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk"))


def _nominal_trunk() -> tuple[float, np.ndarray, np.ndarray]:
    """The trunk's mass [kg], centre of mass (3,) [m] and inertia about it (3, 3) [kg·m²]
    in the trunk frame, as the MJCF gives them (the scene's slope and μ do not change them)."""
    model = robot.load_model()
    b = _trunk_id(model)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[b])
    rot = rot.reshape(3, 3)
    inertia = rot @ np.diag(model.body_inertia[b]) @ rot.T
    return float(model.body_mass[b]), model.body_ipos[b].copy(), inertia


def _point_inertia(mass: float, offset: np.ndarray) -> np.ndarray:
    """Inertia of a point mass [kg] at ``offset`` (3,) [m] about the origin (parallel-axis
    term m (|d|² I − d dᵀ)) [kg·m²]."""
    return mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))


def set_payload(model: mujoco.MjModel, mass: float, position) -> None:
    """Make the trunk the nominal trunk plus a point mass ``mass`` [kg] at ``position``
    (3,) [m] in the trunk frame, then recompute the model's derived constants.

    The trunk body's mass, centre of mass and inertia (principal axes and moments) become
    those of the combined rigid body; ``mass=0`` restores the nominal trunk. MuJoCo's derived
    constants (subtree masses, inverse weights used by the contact solver) are recomputed with
    ``mj_setConst`` as compilation would, on a scratch MjData (the model's own data is left
    for the caller to reset).

    Raises:
        TypeError: ``mass`` not a real number, ``position`` not three of them.
        ValueError: ``mass`` outside [0, :data:`MAX_PAYLOAD`] kg or a non-finite position.
    """
    mass = check_real("payload mass", mass, 0.0, MAX_PAYLOAD, unit="kg")
    p = np.asarray(position)
    if p.shape != (3,) or p.dtype.kind not in "iuf":
        raise TypeError(f"payload position must be three real numbers [m], got {position!r}")
    p = p.astype(np.float64)
    if not np.isfinite(p).all():
        raise ValueError(f"payload position must be finite [m], got {position!r}")
    m0, c0, inertia0 = _nominal_trunk()
    total = m0 + mass
    com = (m0 * c0 + mass * p) / total
    inertia = inertia0 + _point_inertia(m0, c0 - com) + _point_inertia(mass, p - com)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:  # a proper rotation for the principal frame
        axes[:, 0] = -axes[:, 0]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    b = _trunk_id(model)
    model.body_mass[b] = total
    model.body_ipos[b] = com
    model.body_iquat[b] = quat
    model.body_inertia[b] = moments
    mujoco.mj_setConst(model, mujoco.MjData(model))


def set_ground_friction(model: mujoco.MjModel, friction: float) -> None:
    """Set the ground's sliding friction coefficient μ [-] on every ground geom (the plane or
    a course's boxes; the ground has contact priority, so its μ is the contacts';
    :func:`~hexapod_env.model.robot.scene_xml` writes the same).

    Raises:
        TypeError, ValueError: from :func:`~hexapod_env.model.robot.check_friction`.
    """
    mu = robot.check_friction(friction)
    model.geom_friction[robot.ground_geoms(model), 0] = mu
