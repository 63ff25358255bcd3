"""The warm active-set step: exact on a correct guess, refused on a wrong one, same as DAQP."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import replay_states

import hexapod_env
from hexapod_env.control import EnergyQP, TorqueQP
from hexapod_env.control import qp as aset
from hexapod_env.control.energy_qp import U_REGULARISATION, split_terms
from hexapod_env.control.qp import INF, QP, DaqpBackend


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


def split_qp(tau: float):
    """The energy QP's split in one joint: x = (τ, u), τ fixed to ``tau`` by the equality,
    v = u − τ ≥ 0 the row, u ≥ 0 a bound, a cost on u and v: the optimum u = max(τ, 0)."""
    qp = QP(2, 2, 1, [("eq", 1), ("v", 1)])
    qp.H[:] = np.diag([2.0, 2e-7])
    qp.f[:] = [-0.5, 1.0]  # g_u = 0.5, g_v = 0.5: f = (−g_v, g_u + g_v)
    qp.C[0] = [1.0, 0.0]
    qp.lo[0] = qp.hi[0] = tau
    qp.C[1] = [-1.0, 1.0]
    qp.lo[1] = 0.0
    qp.lb[:] = [-10.0, 0.0]
    qp.ub[:] = [10.0, INF]
    return qp


@pytest.mark.parametrize(
    ("tau", "guess", "optimum", "sides"),
    [
        # τ turned negative: u = τ breaks u ≥ 0, whose bound then makes v's row dependent
        # (both would fix τ = 0): v's row leaves.
        (-1.0, [0, 0, 1, -1], [-1.0, 0.0], [0, -1, 1, 0]),
        # τ turned positive: v = −τ breaks v ≥ 0, whose row is dependent while u's bound
        # holds: u's bound leaves (the row just made active stays).
        (1.0, [0, -1, 1, 0], [1.0, 1.0], [0, 0, 1, -1]),
    ],
    ids=["bound-added", "row-added"],
)
def test_a_sign_change_of_a_split_torque_is_mended_on_the_warm_step(tau, guess, optimum, sides):
    """The change that a sign change of τ asks for makes the working set dependent; the
    drop rule exchanges the two constraints, so two updates reach the exact optimum (before
    it, the step gave up as DEPENDENT whatever the number of updates)."""
    qp, side = split_qp(tau), np.array(guess)
    x, new_side = np.empty(qp.n), np.empty_like(side)
    args = (qp.H, qp.f, qp.C, qp.lower, qp.upper, qp.n_eq, side, 1e-9, 1e-9, x, new_side)
    assert aset.solve_on_active_set(*args, 1) == aset.DEPENDENT  # one change: dependent
    assert aset.solve_on_active_set(*args, 2) == aset.ACCEPTED
    np.testing.assert_allclose(x, optimum, rtol=0, atol=1e-12)
    assert new_side.tolist() == sides
    res = DaqpBackend(warm_active_set=False).solve(qp, "split")
    np.testing.assert_allclose(x, res.x, rtol=0, atol=1e-9)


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


def split_regularised_qp(seed):
    """The energy QP's shape with seeded random data: three stance legs, x = [τ (9); u (9)],
    H = diag(2r, 2·U_REGULARISATION·r) (seven decades apart), f = [−g_v; g_u + g_v] of random
    joint velocities, 6 base equalities on τ with a right-hand side of ~1e3, the rows
    v = u − τ ≥ 0, u ≥ 0 and the torque limits as bounds (:mod:`hexapod_env.control.energy_qp`).
    """
    rng = np.random.default_rng(seed)
    nf = 9
    r = np.tile([2.24e-3, 5.4e-4, 5.4e-4], 3)  # the ElSpider's Joule coefficients [W/(N·m)²]
    limit = np.tile([400.0, 1200.0, 800.0], 3)
    qp = QP(2 * nf, 6 + nf, 6, [("base", 6), ("split", nf)])
    qp.H[np.diag_indices(2 * nf)] = np.concatenate([2.0 * r, 2.0 * U_REGULARISATION * r])
    g_u, g_v = split_terms(1.25, 0.0, rng.normal(0.0, 0.3, nf))  # the ElSpider's c, κη²
    qp.f[:] = np.concatenate([-g_v, g_u + g_v])
    base = rng.normal(size=(6, nf))
    qp.C[:6, :nf] = base
    qp.lo[:6] = qp.hi[:6] = base @ rng.uniform(-300.0, 300.0, nf)
    qp.C[6:] = np.hstack([-np.eye(nf), np.eye(nf)])
    qp.lo[6:] = 0.0
    qp.lb[:nf], qp.ub[:nf] = -limit, limit
    qp.lb[nf:] = 0.0
    return qp


HARD_SEEDS = range(12)


@pytest.mark.parametrize("seed", HARD_SEEDS)
def test_warm_step_on_daqps_active_set_passes_the_kkt_check(seed):
    """With H spanning seven decades the warm step, given the active set DAQP finds optimal,
    returns DAQP's solution and passes the check at the backend's own tolerance. (Recovering
    x from the multipliers alone, as before, missed the active rows by 5e-8..3e-7: refused for
    8 of these 12 seeds, 5e-8..1e-7 away from DAQP's solution for the other 4.)"""
    qp = split_regularised_qp(seed)
    daqp = DaqpBackend(warm_active_set=False)
    res = daqp.solve(qp, "k")
    assert res.ok
    side = daqp._sides["k"]
    assert np.count_nonzero(side[qp.n + qp.n_eq :]) > 0  # some v = u − τ ≥ 0 rows bind
    x, new_side = np.empty(qp.n), np.empty_like(side)
    tol = daqp.settings["primal_tol"]
    code = aset.solve_on_active_set(
        qp.H, qp.f, qp.C, qp.lower, qp.upper, qp.n_eq, side, tol, daqp.dual_tol, x, new_side
    )
    assert code == aset.ACCEPTED
    np.testing.assert_allclose(x, res.x, rtol=0, atol=1e-10)
    assert new_side.tolist() == side.tolist()


@pytest.mark.parametrize(("qp_every", "bound"), [(1, 0.02), (4, 0.08)])
def test_random_actions_stay_on_the_warm_step(qp_every, bound):
    """Through gym.make, one env step of seeded random actions (1,560 physics steps): the
    solves that leave the warm step for DAQP stay below ``bound``.

    The DAQP calls left are those at the start of a stance phase: the first solve of a stance
    set has no active set to start from, and the next one or two change more constraints
    than :data:`~hexapod_env.control.qp.WARM_UPDATES` mends. This walk has four stance phases
    and 8 (qp_every=1) or 9 (qp_every=4) DAQP calls; the bounds allow ~30, four times as many.
    Before the warm step refined x itself, 468 of 1,560 (30 %) and 119 of 391 solves went to
    DAQP.
    """
    env = gym.make(hexapod_env.GAIT_V1_ENV_ID, speed=0.1, qp_every=qp_every)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    env.step(rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32))
    walker = env.unwrapped.walker
    solves = sum(n for status, n in walker.status_counts.items() if status != "held")
    daqp_calls = solves - walker.controller.backend.warm_hits
    env.close()
    assert solves > 350
    assert 0 < daqp_calls <= bound * solves
