"""Between planner samples and MuJoCo states: the target of eq. (41) and state replay.

The planner speaks world-frame trunk motion; MuJoCo's free joint takes world-frame linear
velocity and trunk-frame angular velocity. These two functions are the only place where one
is turned into the other.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hexapod_env.control.base import ControlTarget
from hexapod_env.jit import kernel


def plan_target(plan, trunk_xmat: np.ndarray, normal: np.ndarray) -> ControlTarget:
    """Controller target from a plan sample, accelerations in MuJoCo's convention.

    The free joint's angular velocity is in the trunk frame, ω_b = Rᵀ ω_w, so its derivative
    is ω̇_b = Rᵀ ω̇_w (the Ṙᵀ ω_w term is −ω_b × ω_b = 0); the linear part stays in the world.

    Args:
        plan: Planner sample. trunk_xmat: Trunk rotation, row-major (9,). normal: Terrain normal.
    """
    qdd = np.empty(24)
    _target_acceleration(
        plan.body_acceleration,
        plan.body_angular_acceleration,
        plan.qdd,
        trunk_xmat.reshape(-1),
        qdd,
    )
    return ControlTarget(stance_indices(plan.stance), plan.q, plan.qd, qdd, normal)


@kernel
def _target_acceleration(linear, angular_world, joints, xmat, out) -> None:
    """out = [linear (world); Rᵀ angular_world (trunk frame); joints], R row-major ``xmat``."""
    for i in range(3):
        out[i] = linear[i]
        out[3 + i] = (
            xmat[i] * angular_world[0]
            + xmat[3 + i] * angular_world[1]
            + (xmat[6 + i] * angular_world[2])
        )
    for j in range(joints.shape[0]):
        out[6 + j] = joints[j]


_STANCE_INDICES: dict[tuple[str, bytes], tuple[int, ...]] = {}


def stance_indices(mask: np.ndarray) -> tuple[int, ...]:
    """Indices of the legs set in a stance mask (6,), memoised (a mask has 64 values)."""
    key = (mask.dtype.char, mask.tobytes())
    stance = _STANCE_INDICES.get(key)
    if stance is None:
        stance = tuple(np.flatnonzero(mask).tolist())
        if len(_STANCE_INDICES) < 1024:
            _STANCE_INDICES[key] = stance
    return stance


def set_plan_state(model: mujoco.MjModel, data: mujoco.MjData, plan) -> None:
    """Write a plan sample's pose and velocities into ``data`` (MuJoCo's conventions)."""
    data.qpos[:3] = plan.body_position
    mujoco.mju_mat2Quat(data.qpos[3:7], plan.body_rotation.ravel())
    data.qpos[7:] = plan.q
    data.qvel[:3] = plan.body_velocity
    data.qvel[3:6] = plan.body_rotation.T @ plan.body_angular_velocity
    data.qvel[6:] = plan.qd
