"""Shared fixtures: compiled models and seeded random states."""

import os

# Offscreen rendering without a display: MuJoCo's EGL backend (Mesa's software EGL).
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from hexapod_env.model import robot

TINY_COMPARE = [
    "compare",
    "--speeds",
    "0.1",
    "--slopes",
    "0",
    "--episodes",
    "1",
    "--controllers",
    "energy",
    "--max-steps",
    "1",
    "--no-progress",
]
"""``evaluate.py`` arguments of the smallest comparison (one 1-step episode of the energy-QP
baseline at 0.1 m/s on flat ground), before ``--env`` and ``--out``; the CLI tests share it."""


def tiny_ppo(**overrides) -> dict:
    """PPO hyperparameters of the smallest training runs the tests make (one env, 16-step
    rollouts, an 8-unit network), with ``overrides``: every key the YAML needs."""
    params = {
        "n_envs": 1,
        "normalize": True,
        "policy": "MlpPolicy",
        "n_steps": 16,
        "batch_size": 8,
        "n_epochs": 1,
        "gamma": 0.95,
        "gae_lambda": 0.95,
        "learning_rate": 3e-4,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": [8, 8]},
    }
    return {**params, **overrides}


@pytest.fixture(scope="session")
def flat_model():
    return robot.load_model(0.0)


@pytest.fixture
def home_data(flat_model):
    data = mujoco.MjData(flat_model)
    data.qpos[:] = robot.home_qpos(flat_model)
    mujoco.mj_forward(flat_model, data)
    return data


def random_state(model, rng, joint_spread=0.5, vel_scale=1.0):
    """A random free-flyer pose, joint angles within limits and random velocities."""
    qpos = robot.home_qpos(model)
    qpos[:3] += rng.normal(size=3) * 0.1
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    lo, hi = robot.joint_limits()
    qpos[7:] = np.clip(rng.uniform(-joint_spread, joint_spread, robot.N_JOINTS), lo, hi)
    qvel = rng.normal(size=model.nv) * vel_scale
    return qpos, qvel


SUPPORT_SETS = (
    (0, 2, 4),  # tripod LF LH RM
    (1, 3, 5),  # tripod LM RF RH
    (1, 2, 3, 4),  # without LF RH
    (0, 1, 4, 5),  # without LH RF
    (0, 2, 3, 5),  # without LM RM
    (1, 2, 3, 4, 5),
    (0, 2, 3, 4, 5),
    (0, 1, 2, 3, 4),
    (0, 1, 2, 3, 4, 5),
)
"""Statically sensible stance sets with 3–6 feet (the trunk centre inside the polygon)."""


def control_case(model, rng, slope_deg, stance):
    """A seeded (qpos, qvel, target) near the home stance on a slope, for controller tests."""
    from hexapod_env.control.base import ControlTarget

    qpos = robot.home_qpos(model, slope_deg)
    qpos[7:] += rng.uniform(-0.15, 0.15, robot.N_JOINTS)
    qvel = rng.normal(size=model.nv) * 0.3
    target = ControlTarget(
        stance=tuple(stance),
        q=qpos[7:] + rng.normal(size=robot.N_JOINTS) * 0.01,
        qd=rng.normal(size=robot.N_JOINTS) * 0.4,
        qdd=rng.normal(size=model.nv) * 0.3,
        normal=robot.terrain_normal(slope_deg),
    )
    return qpos, qvel, target


def replay_states(n_steps, gait="tripod", speed=0.1):
    """(dyn, qpos, qvel, target) along a kinematic replay of the plan (1 ms apart), for
    controller tests."""
    from hexapod_env.dynamics import MujocoDynamics
    from hexapod_env.planner import Planner, PlannerConfig
    from hexapod_env.walker.plan_state import plan_target, set_plan_state

    model = robot.load_model(0.0)
    data = mujoco.MjData(model)
    backend = MujocoDynamics(model)
    index = robot.RobotIndex(model)
    planner = Planner(PlannerConfig(gait=gait, speed=speed))
    states = []
    for i in range(n_steps):
        plan = planner.sample(i * 1e-3)
        set_plan_state(model, data, plan)
        mujoco.mj_forward(model, data)
        target = plan_target(plan, data.xmat[index.trunk_body], robot.terrain_normal(0.0))
        dyn = backend.compute(data, target.stance, with_jdot=False)
        states.append((dyn, data.qpos.copy(), data.qvel.copy(), target))
    return states


@pytest.fixture(scope="session")
def slope_models():
    return {0.0: robot.load_model(0.0), 20.0: robot.load_model(20.0)}


def assert_trunk_and_feet_rates(lo, mid, hi, h):
    """Central differences of three plan samples (t - h, t, t + h) match the sample's rates."""
    assert np.allclose(mid.body_velocity, (hi.body_position - lo.body_position) / (2 * h))
    fd_acc = (hi.body_velocity - lo.body_velocity) / (2 * h)
    assert np.allclose(mid.body_acceleration, fd_acc, atol=1e-4)
    fd_feet = (hi.foot_positions - lo.foot_positions) / (2 * h)
    assert np.allclose(mid.foot_velocities, fd_feet, atol=1e-6)
    # Angular velocity in the world frame: R' R^T = [w]x.
    spin = (hi.body_rotation - lo.body_rotation) / (2 * h) @ mid.body_rotation.T
    assert np.allclose(mid.body_angular_velocity, [spin[2, 1], spin[0, 2], spin[1, 0]])
    fd_alpha = (hi.body_angular_velocity - lo.body_angular_velocity) / (2 * h)
    assert np.allclose(mid.body_angular_acceleration, fd_alpha, atol=1e-4)


def interrupt_when(proc, ready, what: str, sig=None, group: bool = True, wait_s: float = 240):
    """Send ``sig`` (SIGINT) to a subprocess started with ``start_new_session=True`` (to its
    process group, as a terminal's Ctrl-C does, or with ``group=False`` to it alone) once
    ``ready()`` is true; returns its stderr. The process is killed if anything fails."""
    import os
    import signal
    import time

    sig = signal.SIGINT if sig is None else sig
    try:
        deadline = time.monotonic() + wait_s
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"no {what} within {wait_s} s"
            time.sleep(0.05)
        (os.killpg if group else os.kill)(proc.pid, sig)
        return proc.communicate(timeout=180)[1]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def small_arena_xml(scene_xml):
    """``robot.scene_xml`` with an arena too small for the contact solver (20 KB): MuJoCo
    fails fatally in the first physics step with contacts."""

    def scene(slope_deg, friction):
        xml = scene_xml(slope_deg, friction)
        head = xml.index(">", xml.index("<mujoco")) + 1
        return xml[:head] + '<size memory="20K"/>' + xml[head:]

    return scene
