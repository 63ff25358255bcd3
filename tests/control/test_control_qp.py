"""Energy QP, torque QP and pseudo-inverse on seeded random states (issue: controllers)."""

import mujoco
import numpy as np
import pytest
from conftest import SUPPORT_SETS, control_case

from hexapod_env.control import EnergyQP, ForceLimits, PseudoInverse, TorqueQP
from hexapod_env.control.energy_qp import paper_qp
from hexapod_env.control.reference import solve_reference
from hexapod_env.dynamics import MujocoDynamics

N_STATES = 216  # 2 slopes x 9 stance sets x 12 states


def cases(slope_models):
    rng = np.random.default_rng(2019)
    for slope, model in slope_models.items():
        data = mujoco.MjData(model)
        dyn_backend = MujocoDynamics(model)
        for stance in SUPPORT_SETS:
            for _ in range(N_STATES // (2 * len(SUPPORT_SETS))):
                qpos, qvel, target = control_case(model, rng, slope, stance)
                data.qpos[:], data.qvel[:] = qpos, qvel
                mujoco.mj_forward(model, data)
                yield slope, dyn_backend.compute(data, stance, False), qpos, qvel, target


def check_constraints(ctrl, dyn, target, out, tol=1e-6):
    """Eq. (28) to 1e-6 relative; (33)–(36) to solver tolerance; swing feet unloaded."""
    b = dyn.M @ target.qdd + dyn.h
    full = np.concatenate([np.zeros(6), out.tau_opt])
    lam_world = out.forces[list(dyn.stance)].ravel()
    residual = full + dyn.Jc.T @ lam_world - b
    assert np.abs(residual).max() <= tol * np.abs(b).max()
    swing = [i for i in range(6) if i not in dyn.stance]
    assert np.all(out.forces[swing] == 0.0)
    rot = ctrl.problem(dyn, target).rot
    local = out.forces[list(dyn.stance)] @ rot  # (t1, t2, n) per foot
    mu, fmin = ctrl.limits.friction, ctrl.limits.normal_min
    scale = 1e-6 * np.abs(local).max()
    assert np.all(local[:, 2] >= fmin - scale)
    assert np.all(np.abs(local[:, 0]) + np.abs(local[:, 1]) <= mu * local[:, 2] + scale)
    assert np.all(np.abs(out.tau_opt) <= ctrl.tau_limit * (1 + 1e-9))


def test_random_states(slope_models):
    energy, torque, pinv = EnergyQP(), TorqueQP(), PseudoInverse()
    power = energy.power_model
    n, pinv_feasible, stance_sizes = 0, 0, set()
    for _slope, dyn, qpos, qvel, target in cases(slope_models):
        n += 1
        stance_sizes.add(len(dyn.stance))
        e = energy.compute(dyn, qpos, qvel, target)
        t = torque.compute(dyn, qpos, qvel, target)
        p = pinv.compute(dyn, qpos, qvel, target)
        assert e.info.status == "solved" and t.info.status == "solved"
        check_constraints(energy, dyn, target, e)
        check_constraints(torque, dyn, target, t)
        ref = solve_reference(paper_qp(energy.problem(dyn, target), power, target.qd))
        assert ref.status == "solved"
        p_ref = power.power(target.qd, ref.x[:18] - ref.x[18:36])
        p_e = power.power(target.qd, e.tau_opt)
        assert p_e == pytest.approx(p_ref, rel=1e-4, abs=1e-6)
        assert e.info.predicted_power == pytest.approx(p_e, rel=1e-12)
        tol = 1e-6 * max(1.0, abs(p_ref))
        assert p_e <= power.power(target.qd, t.tau_opt) + tol
        try:
            check_constraints(energy, dyn, target, p)
        except AssertionError:
            continue
        pinv_feasible += 1
        assert p_e <= power.power(target.qd, p.tau_opt) + tol
    assert n >= 200 and stance_sizes == {3, 4, 5, 6}
    assert pinv_feasible > 0  # the comparison with the pseudo-inverse was exercised


def test_osqp_backend_matches_daqp(slope_models):
    daqp_ctrl, osqp_ctrl = EnergyQP(), EnergyQP(solver="osqp", solver_settings={"eps": 1e-7})
    power = daqp_ctrl.power_model
    for i, (_s, dyn, qpos, qvel, target) in enumerate(cases(slope_models)):
        if i % 12:
            continue
        a = daqp_ctrl.compute(dyn, qpos, qvel, target)
        b = osqp_ctrl.compute(dyn, qpos, qvel, target)
        assert b.info.status == "solved"
        pa, pb = power.power(target.qd, a.tau_opt), power.power(target.qd, b.tau_opt)
        assert pb == pytest.approx(pa, rel=1e-4)


def test_eq2_equals_torque_qp_when_no_inequality_is_active(slope_models):
    torque = TorqueQP(limits=ForceLimits(friction=2.0, normal_min=0.0))
    eq2 = PseudoInverse(variant="torque")
    compared = 0
    for _s, dyn, qpos, qvel, target in cases(slope_models):
        t = torque.compute(dyn, qpos, qvel, target)
        if any(t.info.active.values()):
            continue
        p = eq2.compute(dyn, qpos, qvel, target)
        np.testing.assert_allclose(p.tau_opt, t.tau_opt, atol=1e-6 * np.abs(t.tau_opt).max())
        compared += 1
    assert compared >= 20


def test_min_norm_contact_forces_have_no_tangential_part_standing(flat_model, home_data):
    from hexapod_env.control.base import ControlTarget

    dyn = MujocoDynamics(flat_model).compute(home_data, range(6), False)
    target = ControlTarget(tuple(range(6)), np.zeros(18), np.zeros(18), np.zeros(24))
    out = PseudoInverse().compute(dyn, home_data.qpos, home_data.qvel, target)
    ft = np.linalg.norm(out.forces[:, :2], axis=1)
    assert np.all(ft / out.forces[:, 2] < 1e-9)
    # Eq. (2) as written loads the feet tangentially (the paper's 0.38 with six feet).
    out2 = PseudoInverse(variant="torque").compute(dyn, home_data.qpos, home_data.qvel, target)
    ratio = np.linalg.norm(out2.forces[:, :2], axis=1) / out2.forces[:, 2]
    assert ratio.mean() > 0.1


def test_regeneration_lowers_the_optimum(slope_models):
    plain, regen = EnergyQP(), EnergyQP(kappa=0.6)
    lower = 0
    for i, (_s, dyn, qpos, qvel, target) in enumerate(cases(slope_models)):
        if i % 6:
            continue
        a = plain.compute(dyn, qpos, qvel, target)
        b = regen.compute(dyn, qpos, qvel, target)
        ref = solve_reference(paper_qp(regen.problem(dyn, target), regen.power_model, target.qd))
        p_ref = regen.power_model.power(target.qd, ref.x[:18] - ref.x[18:36])
        assert b.info.predicted_power == pytest.approx(p_ref, rel=1e-4, abs=1e-6)
        assert b.info.predicted_power <= a.info.predicted_power + 1e-6
        lower += b.info.predicted_power < a.info.predicted_power - 1e-3
    assert lower > 0
