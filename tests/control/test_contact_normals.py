"""Per-foot contact normals (eqs. 34-36 per foot) in the force distribution."""

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import control_case

from hexapod_env.control import EnergyQP, ForceLimits, PseudoInverse, TorqueQP
from hexapod_env.control.problem import contact_frame
from hexapod_env.dynamics import MujocoDynamics
from hexapod_env.model import robot

CONTROLLERS = (EnergyQP, TorqueQP, PseudoInverse)


def _case(model, seed, stance, slope=0.0):
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    qpos, qvel, target = control_case(model, rng, slope, stance)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    return MujocoDynamics(model).compute(data, tuple(stance), False), qpos, qvel, target


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("slope", [0.0, 20.0])
def test_equal_per_foot_normals_give_the_single_normal_bit_for_bit(slope_models, controller, slope):
    """One normal (3,) and the same normal on every foot (6, 3) give identical outputs, on the
    general path and on the warm step (the second call on each controller)."""
    model = slope_models[slope]
    one, per_foot = controller(), controller()
    for seed, stance in enumerate([(0, 2, 4), (0, 2, 4), (0, 1, 2, 3, 4, 5), (1, 3, 5)]):
        dyn, qpos, qvel, target = _case(model, seed, stance, slope)
        tiled = dataclasses.replace(target, normal=np.tile(target.normal, (6, 1)))
        a = one.compute(dyn, qpos, qvel, target)
        b = per_foot.compute(dyn, qpos, qvel, tiled)
        assert a.info.status == b.info.status
        assert np.array_equal(a.tau, b.tau) and np.array_equal(a.tau_opt, b.tau_opt)
        assert np.array_equal(a.forces, b.forces)


def _tilted(normal_deg):
    a = np.radians(normal_deg)
    return np.array([-np.sin(a), 0.0, np.cos(a)])


@pytest.mark.parametrize("controller", [EnergyQP, TorqueQP])
def test_a_foot_with_a_tilted_normal_gets_a_tilted_friction_pyramid(flat_model, controller):
    """Foot LM stands on ground tilted by 20° (its own normal), μ = 0.1 (about 6°): its force
    lies in the pyramid about the tilted normal, so it must lean some 14° from world z, which
    the world-z pyramid would forbid. The other feet keep the world pyramid."""
    mu = 0.1
    ctrl = controller(limits=ForceLimits(friction=mu))
    stance = (0, 1, 2, 3, 4, 5)
    dyn, qpos, qvel, target = _case(flat_model, 3, stance)
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    normals[1] = _tilted(20.0)
    out = ctrl.compute(dyn, qpos, qvel, dataclasses.replace(target, normal=normals))
    assert out.info.status == "solved"
    scale = 1e-6 * np.abs(out.forces).max()
    for leg in stance:
        local = out.forces[leg] @ contact_frame(normals[leg])  # (t1, t2, n)
        assert local[2] >= ctrl.limits.normal_min - scale
        assert abs(local[0]) + abs(local[1]) <= mu * local[2] + scale
    world = out.forces[1]  # in the world frame: outside the world-z pyramid
    assert abs(world[0]) + abs(world[1]) > mu * world[2]
    lean = np.degrees(np.arctan2(np.hypot(world[0], world[1]), world[2]))
    assert lean > 20.0 - np.degrees(np.arctan(mu * np.sqrt(2))) - 1e-6
    # The same state with world z on every foot puts LM's force inside the world pyramid.
    flat = ctrl.compute(dyn, qpos, qvel, dataclasses.replace(target, normal=normals[[0]][0]))
    f = flat.forces[1]
    assert abs(f[0]) + abs(f[1]) <= mu * f[2] + scale


@pytest.mark.parametrize("normal", [np.zeros((5, 3)), np.zeros((6, 2)), np.zeros((2, 6, 3))])
def test_a_malformed_normal_is_refused(flat_model, normal):
    dyn, qpos, qvel, target = _case(flat_model, 0, (0, 2, 4))
    with pytest.raises(ValueError, match=r"normal must have shape \(3,\) or \(6, 3\)"):
        EnergyQP().compute(dyn, qpos, qvel, dataclasses.replace(target, normal=normal))


def test_a_non_finite_foot_normal_is_refused(flat_model):
    dyn, qpos, qvel, target = _case(flat_model, 0, (0, 2, 4))
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    normals[2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        EnergyQP().compute(dyn, qpos, qvel, dataclasses.replace(target, normal=normals))


def test_the_force_problem_frames(flat_model):
    from hexapod_env.control.problem import ForceProblem

    dyn, _, _, target = _case(flat_model, 0, (0, 2, 4))
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    normals[2] = _tilted(10.0)
    one = ForceProblem(dyn, target.qdd, target.normal, np.ones(18), ForceLimits())
    per = ForceProblem(dyn, target.qdd, normals, np.ones(18), ForceLimits())
    assert one.frames.shape == (1, 3, 3) and per.frames.shape == (3, 3, 3)
    np.testing.assert_allclose(per.foot_frame(1)[:, 2], normals[2])
    np.testing.assert_array_equal(one.rot, contact_frame(robot.terrain_normal(0.0)))
    with pytest.raises(ValueError, match="own contact frames"):
        per.rot  # noqa: B018
