import mujoco
import numpy as np
import pytest
from conftest import random_state

from hexapod_env.dynamics import MujocoDynamics, PinocchioDynamics, make_dynamics


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(a).max()


def test_pinocchio_matches_mujoco_on_random_states(flat_model):
    rng = np.random.default_rng(42)
    data = mujoco.MjData(flat_model)
    mj, pn = MujocoDynamics(flat_model), PinocchioDynamics()
    for trial in range(25):
        data.qpos[:], data.qvel[:] = random_state(flat_model, rng, vel_scale=2.0)
        mujoco.mj_forward(flat_model, data)
        stance = tuple(sorted(rng.choice(6, size=3 + trial % 4, replace=False)))
        a, b = mj.compute(data, stance), pn.compute(data, stance)
        assert a.Jc.shape == (3 * len(stance), 24)
        assert rel_err(a.M, b.M) < 1e-9
        assert rel_err(a.h, b.h) < 1e-9
        assert rel_err(a.Jc, b.Jc) < 1e-9
        assert rel_err(a.Jcdot_v, b.Jcdot_v) < 1e-9


def test_jacobian_predicts_foot_velocity(flat_model):
    rng = np.random.default_rng(1)
    data = mujoco.MjData(flat_model)
    data.qpos[:], data.qvel[:] = random_state(flat_model, rng)
    mujoco.mj_forward(flat_model, data)
    dyn = MujocoDynamics(flat_model)
    sites = dyn.index.foot_site
    x0 = data.site_xpos[sites].copy()
    jc = dyn.compute(data, range(6)).Jc
    eps = 1e-7
    qpos = data.qpos.copy()
    mujoco.mj_integratePos(flat_model, qpos, data.qvel, eps)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(flat_model, data)
    fd = (data.site_xpos[sites] - x0).ravel() / eps
    np.testing.assert_allclose(jc @ data.qvel, fd, atol=1e-5)


def test_unmapped_velocity_would_disagree(flat_model):
    """Guards the convention mapping: feeding MuJoCo's world-frame velocity unmapped fails."""
    rng = np.random.default_rng(7)
    data = mujoco.MjData(flat_model)
    data.qpos[:], data.qvel[:] = random_state(flat_model, rng, vel_scale=2.0)
    mujoco.mj_forward(flat_model, data)
    pn = PinocchioDynamics()
    q, v = pn.to_pinocchio(data.qpos, data.qvel)
    assert not np.allclose(v[:3], data.qvel[:3])
    assert (
        rel_err(MujocoDynamics(flat_model).compute(data, range(6)).h, pn.compute(data, range(6)).h)
        < 1e-9
    )


def test_unknown_backend(flat_model):
    with pytest.raises(ValueError, match="backend"):
        make_dynamics("bullet", flat_model)


def test_compiled_foot_jacobians_equal_mj_jac_site(flat_model):
    rng = np.random.default_rng(7)
    data = mujoco.MjData(flat_model)
    dyn = MujocoDynamics(flat_model)
    ref = np.empty((3, flat_model.nv))
    for trial in range(10):
        data.qpos[:], data.qvel[:] = random_state(flat_model, rng, vel_scale=2.0)
        mujoco.mj_forward(flat_model, data)
        stance = tuple(int(i) for i in sorted(rng.choice(6, size=1 + trial % 6, replace=False)))
        out = dyn.compute(data, stance, with_jdot=False)
        assert out.stance == stance
        for row, leg in enumerate(stance):
            mujoco.mj_jacSite(flat_model, data, ref, None, int(dyn.index.foot_site[leg]))
            assert np.array_equal(out.Jc[3 * row : 3 * row + 3], ref)  # bit for bit


def test_stance_forms_and_checks(flat_model):
    data = mujoco.MjData(flat_model)
    mujoco.mj_forward(flat_model, data)
    dyn = MujocoDynamics(flat_model)
    a = dyn.compute(data, (0, 2, 4))
    b = dyn.compute(data, np.array([0, 2, 4]), with_jdot=False)
    c = dyn.compute(data, (np.int64(0), np.int64(2), np.int64(4)))
    assert a.stance == b.stance == c.stance == (0, 2, 4)
    assert all(type(i) is int for i in b.stance + c.stance)
    assert np.array_equal(a.Jc, b.Jc) and np.array_equal(a.Jc, c.Jc)
    assert not b.Jcdot_v.any() and not b.Jcdot_v.flags.writeable  # shared zeros, read-only
    with pytest.raises(ValueError, match=r"stance must hold leg indices in \[0, 6\)"):
        dyn.compute(data, (0, 6))
