"""Failure handling, stance changes, determinism and argument checks of the controllers."""

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import SUPPORT_SETS, control_case

from hexapod_env.control import (
    EnergyQP,
    ForceLimits,
    PDController,
    PDGains,
    PseudoInverse,
    TorqueQP,
    make_controller,
)
from hexapod_env.control.problem import ForceProblem, normal_floor_unreachable
from hexapod_env.control.qp import DaqpBackend
from hexapod_env.dynamics import MujocoDynamics


@pytest.fixture
def case(flat_model):
    rng = np.random.default_rng(5)
    data = mujoco.MjData(flat_model)
    qpos, qvel, target = control_case(flat_model, rng, 0.0, (0, 2, 4))
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(flat_model, data)
    return MujocoDynamics(flat_model).compute(data, target.stance, False), qpos, qvel, target


def assert_safe(ctrl, out):
    assert np.all(np.isfinite(out.tau))
    assert np.all(np.abs(out.tau) <= ctrl.tau_limit)


@pytest.mark.parametrize("checked", [True, False], ids=["normal-floor-check", "daqp"])
@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_contradictory_bounds_fall_back(cls, checked, case, monkeypatch):
    dyn, qpos, qvel, target = case
    if not checked:  # DAQP itself finds the QPs infeasible
        monkeypatch.setattr(ForceProblem, "normal_floor_unreachable", lambda self: False)
    ctrl = cls(limits=ForceLimits(normal_min=1e6))  # no stance set can push 1 MN per foot
    out = ctrl.compute(dyn, qpos, qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status == "fallback_pinv"
    assert out.info.failure == "infeasible"
    assert (out.info.iterations == 0) is checked


@pytest.mark.parametrize("stance", [(0, 3), (2,)])
def test_fewer_than_three_feet_fall_back_instead_of_raising(stance, flat_model):
    """DAQP cannot set up the QP of one or two stance feet; the chain goes on (and holds)."""
    rng = np.random.default_rng(5)
    data = mujoco.MjData(flat_model)
    qpos, qvel, target = control_case(flat_model, rng, 0.0, stance)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(flat_model, data)
    dyn = MujocoDynamics(flat_model).compute(data, target.stance, False)
    ctrl = EnergyQP()
    out = ctrl.compute(dyn, qpos, qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status.startswith("fallback_") and out.info.failure == "numerical_error"


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_iteration_limit_is_reported(solver, case):
    dyn, qpos, qvel, target = case
    key = "iter_limit" if solver == "daqp" else "max_iter"
    ctrl = EnergyQP(solver=solver, solver_settings={key: 1})
    out = ctrl.compute(dyn, qpos, qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status == "fallback_pinv"
    assert out.info.failure == "max_iter"


@pytest.mark.parametrize("name", ["energy", "torque", "pinv", "pd"])
def test_nan_state_holds_last_valid_torque(name, case):
    dyn, qpos, qvel, target = case
    ctrl = make_controller(name)
    good = ctrl.compute(dyn, qpos, qvel, target)
    bad_qvel = qvel.copy()
    bad_qvel[3] = np.nan
    out = ctrl.compute(dyn, qpos, bad_qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status == "fallback_hold" and out.info.failure == "non_finite_state"
    np.testing.assert_array_equal(out.tau, good.tau)


def test_nan_target_is_rejected(case):
    dyn, qpos, qvel, target = case
    target.qdd = target.qdd.copy()
    target.qdd[0] = np.inf
    with pytest.raises(ValueError, match="finite"):
        EnergyQP().compute(dyn, qpos, qvel, target)


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_singular_stance_leg_falls_back_to_pinv(cls, case):
    dyn, qpos, qvel, target = case
    leg = dyn.stance[0]
    jc = dyn.Jc.copy()
    jc[0:3, 6 + 3 * leg : 9 + 3 * leg] = 0.0  # the leg's joints no longer move its foot
    singular = dataclasses.replace(dyn, Jc=jc)
    ctrl = cls()
    out = ctrl.compute(singular, qpos, qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status == "fallback_pinv" and out.info.failure == "singular_leg"


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_non_finite_dynamics_hold(bad, case):
    dyn, qpos, qvel, target = case
    ctrl = EnergyQP()
    good = ctrl.compute(dyn, qpos, qvel, target)
    m = dyn.M.copy()
    m[3, 5] = bad
    out = ctrl.compute(dataclasses.replace(dyn, M=m), qpos, qvel, target)
    assert out.info.status == "fallback_hold" and out.info.failure == "non_finite_state"
    np.testing.assert_array_equal(out.tau, good.tau)


def test_hold_rejects_a_wrong_length_optimiser_term(case):
    _, qpos, qvel, target = case
    with pytest.raises(ValueError, match="18 joints"):
        EnergyQP().hold(np.zeros(17), qpos, qvel, target)


def test_stance_changes_mid_run_match_fresh_solves(flat_model):
    rng = np.random.default_rng(11)
    data = mujoco.MjData(flat_model)
    backend = MujocoDynamics(flat_model)
    running = EnergyQP()
    for step in range(40):
        stance = SUPPORT_SETS[step % len(SUPPORT_SETS)]
        qpos, qvel, target = control_case(flat_model, rng, 0.0, stance)
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(flat_model, data)
        dyn = backend.compute(data, stance, False)
        warm = running.compute(dyn, qpos, qvel, target)
        cold = EnergyQP().compute(dyn, qpos, qvel, target)
        assert warm.info.status == "solved"
        swing = [i for i in range(6) if i not in stance]
        assert np.all(warm.forces[swing] == 0.0)
        assert warm.info.predicted_power == pytest.approx(cold.info.predicted_power, rel=1e-7)


def test_reset_makes_runs_bit_identical(flat_model):
    def run(ctrl):
        rng = np.random.default_rng(3)
        data = mujoco.MjData(flat_model)
        backend = MujocoDynamics(flat_model)
        taus = []
        for step in range(20):
            stance = SUPPORT_SETS[(step // 5) % len(SUPPORT_SETS)]
            qpos, qvel, target = control_case(flat_model, rng, 0.0, stance)
            data.qpos[:], data.qvel[:] = qpos, qvel
            mujoco.mj_forward(flat_model, data)
            taus.append(ctrl.compute(backend.compute(data, stance, False), qpos, qvel, target).tau)
        return np.array(taus)

    ctrl = EnergyQP()
    first = run(ctrl)
    ctrl.reset()
    np.testing.assert_array_equal(run(ctrl), first)


def test_pd_is_position_control_only(case):
    dyn, qpos, qvel, target = case
    gains = PDGains()
    out = PDController(gains=gains).compute(dyn, qpos, qvel, target)
    want = gains.kp * (target.q - qpos[7:]) + gains.kd * (target.qd - qvel[6:])
    limit = PDController().tau_limit
    np.testing.assert_allclose(out.tau, np.clip(want, -limit, limit))
    assert np.all(out.tau_opt == 0.0)


@pytest.mark.parametrize(
    "factory, match",
    [
        (lambda: EnergyQP(solver="cvxopt"), "solver"),
        (lambda: EnergyQP(velocity="estimated"), "velocity"),
        (lambda: PseudoInverse(variant="svd"), "variant"),
        (lambda: TorqueQP(weights="random"), "weights"),
        (lambda: ForceLimits(friction=-0.1), "friction"),
        (lambda: ForceLimits(normal_min=-1.0), "normal_min"),
        (lambda: PDGains(kp_thigh=-1.0), "kp_thigh"),
        (lambda: EnergyQP(kappa=2.0), "kappa"),
    ],
)
def test_bad_arguments_name_the_parameter(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_pinv_without_a_unique_force_distribution_holds(flat_model):
    """One stance foot cannot balance a base wrench: G_bᵀ has rank 3, so no (G_bᵀ)⁺ b_b."""
    rng = np.random.default_rng(6)
    data = mujoco.MjData(flat_model)
    qpos, qvel, target = control_case(flat_model, rng, 0.0, (1,))
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(flat_model, data)
    dyn = MujocoDynamics(flat_model).compute(data, target.stance, False)
    ctrl = make_controller("pinv")
    out = ctrl.compute(dyn, qpos, qvel, target)
    assert_safe(ctrl, out)
    assert out.info.status == "fallback_hold" and out.info.failure == "rank_deficient"


def _swing_overload(case, joint=3):
    """The tripod case with swing leg LM's coxa (joint 3) asked for an acceleration that needs
    more than its torque limit: no contact force can change that torque."""
    dyn, qpos, qvel, target = case
    assert joint // 3 not in dyn.stance
    target = dataclasses.replace(target, qdd=target.qdd.copy())
    target.qdd[6 + joint] = 60.0  # [rad/s²]: about 1.2 times the limit
    return dyn, qpos, qvel, target


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_swing_torque_over_its_limit_is_reported_not_solved(cls, case):
    """Issue 20: eq. (33) bounds all 18 joints; the QPs bounded the stance joints only and said
    "solved" with a swing torque over its limit (the full problem is infeasible)."""
    dyn, qpos, qvel, target = _swing_overload(case)
    ctrl = cls()
    within = ctrl.compute(*case)
    assert within.info.status == "solved"
    assert np.all(np.abs(within.tau_opt) <= ctrl.tau_limit)
    for _ in range(2):  # the second call meets the warm step of the first one's active set
        out = ctrl.compute(dyn, qpos, qvel, target)
        assert abs(out.tau_opt[3]) > ctrl.tau_limit[3]
        assert out.info.status == "fallback_swing_limit"
        assert out.info.failure == "swing_torque_limit"
        assert_safe(ctrl, out)  # the applied torque is clipped
        stance = np.repeat(np.isin(np.arange(6), dyn.stance), 3)
        assert np.all(np.abs(out.tau_opt[stance]) <= ctrl.tau_limit[stance] + 1e-9)


def _falling_faster_than_gravity(target):
    """The target with the trunk asked to accelerate down at 1.5 g: the feet would have to
    pull it, so no normal force meets eq. (34)'s floor."""
    qdd = np.array(target.qdd, dtype=float)
    qdd[2] = -1.5 * 9.81
    return dataclasses.replace(target, qdd=qdd)


def test_the_normal_floor_check_finds_only_unreachable_steps(case):
    dyn, qpos, qvel, target = case
    ctrl = EnergyQP()
    assert not ctrl.problem(dyn, target).normal_floor_unreachable()
    falling = _falling_faster_than_gravity(target)
    assert ctrl.problem(dyn, falling).normal_floor_unreachable()
    # Feet with their own frames get no verdict, even where each normal is the plane's.
    per_foot = dataclasses.replace(falling, normal=np.tile(falling.normal, (6, 1)))
    assert not ctrl.problem(dyn, per_foot).normal_floor_unreachable()
    # Just above the floor (k·f_min = 15 N of normal force) the solver decides.
    problem = ctrl.problem(dyn, falling)
    for total, expected in ((15.0 - 2e-3, True), (15.0 - 5e-4, False), (15.0 + 1.0, False)):
        shifted = problem.data.copy()
        shifted[2] += total - problem.b[2]  # flat ground: n = z, so Σλ_n = b_z
        assert normal_floor_unreachable(shifted, 3, problem.frames, 5.0) is expected


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_an_unreachable_normal_floor_skips_the_solver_with_the_same_result(cls, case, monkeypatch):
    """Both QPs of the chain are infeasible there (DAQP says so): the step falls back to the
    pseudo-inverse as it would after the two solves, which are not run."""
    dyn, qpos, qvel, target = case
    falling = _falling_faster_than_gravity(target)
    problem = cls().problem(dyn, falling)
    for relaxed in (False, True):
        probe = cls()
        qp, _, _ = probe.build_qp(problem, falling.qd, relaxed)
        assert probe.backend.solve(qp, (problem.stance, relaxed)).status == "infeasible"
    solves = []
    original_solve = DaqpBackend.solve
    monkeypatch.setattr(
        DaqpBackend,
        "solve",
        lambda self, *a, **k: solves.append(1) or original_solve(self, *a, **k),
    )
    checked = cls().compute(dyn, qpos, qvel, falling)
    assert not solves  # neither QP reached DAQP
    monkeypatch.setattr(ForceProblem, "normal_floor_unreachable", lambda self: False)
    solved = cls().compute(dyn, qpos, qvel, falling)
    assert len(solves) == 2
    assert checked.info.status == solved.info.status == "fallback_pinv"
    assert checked.info.failure == solved.info.failure == "infeasible"
    np.testing.assert_array_equal(checked.tau, solved.tau)
    np.testing.assert_array_equal(checked.forces, solved.forces)


def test_random_body_actions_walk_the_same_with_and_without_the_normal_floor_check(monkeypatch):
    """Body-v0's random actions pull the trunk down faster than gravity at times: those steps
    skip DAQP, and the episode is bit for bit the one that solves them."""
    import gymnasium as gym

    skipped = []
    original = DaqpBackend.infeasible
    monkeypatch.setattr(
        DaqpBackend, "infeasible", lambda self, *a: skipped.append(1) or original(self, *a)
    )

    def episode():
        env = gym.make("hexapod_env/ElSpiderBody-v0", speed=0.1, disable_env_checker=True)
        obs, _ = env.reset(seed=3)
        env.action_space.seed(3)
        rewards = []
        for _ in range(8):
            obs, reward, *_ = env.step(env.action_space.sample())
            rewards.append(reward)
        walker = env.unwrapped.walker
        env.close()
        return obs, rewards, walker.data.qpos.copy(), dict(walker.status_counts)

    checked = episode()
    assert skipped and checked[3].get("fallback_pinv", 0) > 0
    monkeypatch.setattr(ForceProblem, "normal_floor_unreachable", lambda self: False)
    solved = episode()
    np.testing.assert_array_equal(checked[0], solved[0])
    assert checked[1] == solved[1] and checked[3] == solved[3]
    np.testing.assert_array_equal(checked[2], solved[2])
