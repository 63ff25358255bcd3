"""The warm active-set step: exact on a correct guess, refused on a wrong one, same as DAQP."""

import mujoco
import numpy as np
import pytest

from hexapod_env.control import EnergyQP, TorqueQP
from hexapod_env.control import qp as aset
from hexapod_env.control.qp import INF, QP, DaqpBackend
from hexapod_env.dynamics import MujocoDynamics
from hexapod_env.model import robot
from hexapod_env.planner import Planner, PlannerConfig
from hexapod_env.walker.plan_state import plan_target, set_plan_state


def small_qp():
    """min ½‖x‖² − x₁ − x₂  s.t.  x₁ + x₂ ≤ 1,  x₁ − x₂ = 0,  0 ≤ x ≤ 10: optimum (½, ½)."""
    qp = QP(2, 2, 1, [("eq", 1), ("sum", 1)])
    qp.H[:] = np.eye(2)
    qp.f[:] = -1.0
    qp.C[0] = [1.0, -1.0]
    qp.lo[0] = qp.hi[0] = 0.0
    qp.C[1] = [1.0, 1.0]
    qp.hi[1] = 1.0
    qp.lb[:] = 0.0
    qp.ub[:] = 10.0
    return qp


def warm(qp, side):
    x, new_side = np.empty(qp.n), np.empty_like(side)
    code = aset.solve_on_active_set(
        qp.H, qp.f, qp.C, qp.lower, qp.upper, qp.n_eq, side, 1e-9, 1e-9, x, new_side
    )
    return code, x, new_side


def test_correct_guess_is_accepted_and_exact():
    qp = small_qp()
    code, x, side = warm(qp, np.array([0, 0, 1, 1]))
    assert code == aset.ACCEPTED
    assert np.allclose(x, [0.5, 0.5], atol=1e-14)
    assert side.tolist() == [0, 0, 1, 1]


@pytest.mark.parametrize(
    "guess",
    [
        [0, 0, 1, 0],  # sum row released: the free optimum (1, 1) violates it
        [0, 0, 1, -1],  # sum row at the wrong side: multiplier of the wrong sign
        [-1, 0, 1, 0],  # x₁ pinned at 0 (so x₂ = 0): its bound multiplier has the wrong sign
    ],
)
def test_wrong_guesses_are_refused(guess):
    code, _, _ = warm(small_qp(), np.array(guess))
    assert code == aset.NOT_OPTIMAL


@pytest.mark.parametrize(
    ("guess", "updates"),
    [
        ([0, 0, 1, 0], 1),  # add the violated sum row at its upper bound
        ([-1, 0, 1, 0], 2),  # drop x₁'s bound (wrong-sign multiplier), then add the sum row
    ],
)
def test_a_guess_a_few_constraints_off_is_mended_by_updates(guess, updates):
    """Each update changes one constraint; the result is the exact optimum, and ``side``
    itself is left as it was."""
    qp, side = small_qp(), np.array(guess)
    x, new_side = np.empty(qp.n), np.empty_like(side)
    args = (qp.H, qp.f, qp.C, qp.lower, qp.upper, qp.n_eq, side, 1e-9, 1e-9, x, new_side)
    assert aset.solve_on_active_set(*args, updates - 1) != aset.ACCEPTED
    assert aset.solve_on_active_set(*args, updates) == aset.ACCEPTED
    assert np.allclose(x, [0.5, 0.5], atol=1e-14) and new_side.tolist() == [0, 0, 1, 1]
    assert side.tolist() == guess
    side.flags.writeable = False  # a read-only guess works as well
    assert aset.solve_on_active_set(*args, updates) == aset.ACCEPTED


def test_dependent_active_rows_are_refused():
    qp = small_qp()
    qp.C[1] = [1.0, -1.0]  # the same row as the equality
    qp.hi[1] = 0.0
    code, _, _ = warm(qp, np.array([0, 0, 1, 1]))
    assert code == aset.DEPENDENT


def test_daqp_multiplier_signs_match_the_convention():
    """DAQP's λ > 0 at an upper bound and λ < 0 at a lower bound (the warm step relies on it)."""
    qp = small_qp()
    qp.f[:] = [-1.0, -1.0]
    backend = DaqpBackend(warm_active_set=False)
    res = backend.solve(qp, "k")
    assert np.allclose(res.x, [0.5, 0.5])
    assert backend._sides["k"][3] == 1  # the sum row, at its upper bound
    qp.f[:] = [1.0, 1.0]  # now the optimum is x = 0, at the lower bounds
    qp.hi[1] = INF
    res = backend.solve(qp, "k", update_h=False)
    assert np.allclose(res.x, 0.0)
    bounds = backend._sides["k"][:2]
    assert -1 in bounds and 1 not in bounds  # degenerate: one bound and the equality suffice


def replay_states(n_steps, gait="tripod", speed=0.1):
    """(dyn, qpos, qvel, target) along a kinematic replay of the plan (1 ms apart)."""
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


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_warm_step_matches_daqp_along_a_walk(cls):
    states = replay_states(600)
    warm_ctrl = cls(solver="daqp")
    cold_ctrl = cls(solver="daqp", solver_settings={"warm_active_set": False})
    solved = 0
    for state in states:
        a, b = warm_ctrl.compute(*state), cold_ctrl.compute(*state)
        assert a.info.status == b.info.status
        solved += a.info.status == "solved"
        assert np.allclose(a.tau, b.tau, rtol=0, atol=1e-8)
        assert a.info.predicted_power == pytest.approx(b.info.predicted_power, rel=1e-10)
        assert a.info.active == b.info.active
    assert solved == len(states)
    # Most steps keep the active set; the first of each stance set cannot be warm.
    assert warm_ctrl.backend.warm_hits > 0.8 * len(states)
    assert cold_ctrl.backend.warm_hits == 0


def test_reset_forgets_the_active_sets():
    states = replay_states(20)
    ctrl = EnergyQP()
    for state in states:
        ctrl.compute(*state)
    assert ctrl.backend.warm_hits > 10
    ctrl.reset()
    out = ctrl.compute(*states[0])
    assert ctrl.backend.warm_hits == 0 and out.info.iterations > 0


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_compiled_warm_path_is_the_general_path(cls):
    """The one-call warm path chains the general path's kernels: bit-identical results."""
    states = replay_states(300)
    fused, general = cls(), cls()
    general._warm_optimise = lambda *args: (None, False)
    for state in states:
        a, b = fused.compute(*state), general.compute(*state)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(a.forces, b.forces)
        assert a.info.predicted_power == b.info.predicted_power
        assert a.info.active == b.info.active and a.info.status == b.info.status
    assert fused.backend.warm_hits == general.backend.warm_hits > 250
