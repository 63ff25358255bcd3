"""Solve steps in one compiled call: the same walk as solving from Python, bit for bit."""

import copy
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig, warm_run, warm_step
from hexapod_env.walker.config import FELL


def _record(monkeypatch, module, name: str, pick) -> list:
    """``pick(result)`` of each call of ``module.name`` during the test."""
    codes, inner = [], getattr(module, name)

    def counted(*args):
        result = inner(*args)
        codes.append(pick(result))
        return result

    monkeypatch.setattr(module, name, counted)
    return codes


@pytest.fixture
def kernel_codes(monkeypatch):
    """(solve code, state code, held steps run) of each :func:`warm_step.warm_step` call."""
    return _record(monkeypatch, warm_step, "warm_step", lambda r: (r[0], r[1], r[3]))


@pytest.fixture
def run_codes(monkeypatch):
    """(exit code, state code, steps run, solves) of each :func:`warm_run.warm_run` call."""
    return _record(monkeypatch, warm_run, "warm_run", lambda r: r[:4])


class _PassThrough:
    """A modulator that changes nothing: the plan's own samples, through the modulated path."""

    def sample(self, planner, t):
        return planner.sample(t)

    def stance_mask(self, planner, t):
        return planner.stance_mask(t)


def _walk(
    compiled: bool, controller: str, qp_every: int, n_steps=1200, modulated=False, run=True
) -> Walker:
    config = WalkerConfig(
        controller=controller,
        qp_every=qp_every,
        record=False,
        compiled_solve=compiled,
        compiled_run=run,
    )
    walker = Walker(PlannerConfig(speed=0.3), config)
    if modulated:
        walker.modulator = _PassThrough()
    walker.advance(n_steps)
    return walker


def _assert_same_walk(a: Walker, b: Walker) -> None:
    assert a.status_counts == b.status_counts
    assert a.time == b.time and a.stop_reason == b.stop_reason == ""
    for name in ("qpos", "qvel", "ctrl", "actuator_force"):
        np.testing.assert_array_equal(getattr(a.data, name), getattr(b.data, name))
    np.testing.assert_array_equal(a.meter.accumulator, b.meter.accumulator)
    assert (a.max_slip, a.max_tracking_error) == (b.max_slip, b.max_tracking_error)
    for name in ("tau", "tau_opt", "forces"):
        np.testing.assert_array_equal(getattr(a.last_output, name), getattr(b.last_output, name))
    np.testing.assert_array_equal(a.controller._last_tau, b.controller._last_tau)


@pytest.mark.parametrize("controller", ["energy", "torque"])
@pytest.mark.parametrize("qp_every", [1, 4])
def test_compiled_runs_walk_bit_identically(run_codes, kernel_codes, controller, qp_every):
    """The plain plan's steps go through compiled runs: the same walk as Python's steps."""
    assert warm_step.AVAILABLE  # numba, MuJoCo's library and its mj_fullM(m, d, dst)
    fast = _walk(True, controller, qp_every)
    assert fast._compiled_solve
    codes = list(run_codes)
    slow = _walk(False, controller, qp_every)
    assert not slow._compiled_solve and len(run_codes) == len(codes)  # slow: never called
    assert not kernel_codes  # a plain plan: no single compiled solve steps
    # The 0.3 m/s start has warm steps that the KKT check refuses: both exits are met, and
    # runs of several solve steps, even and odd numbers of them (the active-set buffers
    # alternate).
    exits = [c[0] for c in codes]
    assert exits.count(warm_run.DONE) > 0 and exits.count(warm_run.REFUSED_STEP) > 20
    solves = [c[3] for c in codes]
    assert max(solves) >= 5 and sum(c[2] for c in codes) > 100
    assert any(n >= 2 and n % 2 == 0 for n in solves) and any(n % 2 for n in solves)
    assert fast.status_counts.get("fallback_relaxed", 0) > 0
    _assert_same_walk(fast, slow)
    backends = fast.controller.backend, slow.controller.backend
    assert backends[0].warm_hits == backends[1].warm_hits > 0


@pytest.mark.parametrize("controller", ["energy", "torque"])
@pytest.mark.parametrize("qp_every", [1, 4])
@pytest.mark.parametrize("why", ["modulated", "runs_off"])
def test_compiled_solve_steps_walk_bit_identically(
    run_codes, kernel_codes, controller, qp_every, why
):
    """Single compiled solve steps (the plan a modulator's, here a pass-through one, or
    ``compiled_run`` off): the same walk as Python's steps."""
    modulated = why == "modulated"
    fast = _walk(True, controller, qp_every, modulated=modulated, run=modulated)
    codes = [c[0] for c in kernel_codes]
    assert not run_codes and fast._compiled_run is modulated  # a modulator: runs unused
    slow = _walk(False, controller, qp_every, modulated=modulated)
    assert codes.count(warm_step.ACCEPTED) > 20 and codes.count(warm_step.REFUSED) > 0
    _assert_same_walk(fast, slow)


@pytest.mark.parametrize("modulated", [False, True])
def test_a_refused_compiled_step_is_finished_from_python(
    run_codes, kernel_codes, monkeypatch, modulated
):
    """With a tolerance no residual meets, every compiled solve step refuses after mj_step1
    and Python solves it: the same walk."""
    module, name = (warm_step, "warm_step") if modulated else (warm_run, "warm_run")
    monkeypatch.setattr(module, name, _refusing(getattr(module, name)))
    walks = [_walk(compiled, "energy", 1, 300, modulated) for compiled in (True, False)]
    _assert_same_walk(*walks)
    codes = kernel_codes if modulated else run_codes
    refused = warm_step.REFUSED if modulated else warm_run.REFUSED_STEP
    assert len(codes) > 150 and {c[0] for c in codes} == {refused}
    assert walks[0].status_counts["solved"] > 150  # solved from Python after each refusal


@pytest.mark.parametrize("controller", ["energy", "torque"])
def test_swing_torque_limit_steps_walk_bit_identically(run_codes, controller):
    """Issue 20: a swing torque over its limit makes the QP infeasible; the compiled step
    refuses it and Python reports it ("fallback_swing_limit"): the same walk either way.
    The wave gait at 0.3 m/s swings one leg six steps per phase, beyond its coxa's limit."""
    walks = []
    for compiled in (True, False):
        config = WalkerConfig(controller=controller, record=False, compiled_solve=compiled)
        walker = Walker(PlannerConfig(gait="wave", speed=0.3), config)
        walker.advance(400)
        walks.append(walker)
    fast, slow = walks
    assert fast._compiled_solve and not slow._compiled_solve
    assert fast.status_counts.get("fallback_swing_limit", 0) > 20
    assert fast.status_counts.get("solved", 0) > 20
    assert {c[0] for c in run_codes} >= {warm_run.REFUSED_STEP}
    _assert_same_walk(fast, slow)


def _refusing(inner):
    def refuse(pointers, walk, walk_scalars, *rest):
        walk_scalars = walk_scalars.copy()
        walk_scalars[1] = -1.0  # a squared residual tolerance never met: always refused
        return inner(pointers, walk, walk_scalars, *rest)

    return refuse


def test_a_stop_on_a_compiled_solve_step_ends_the_walk_there():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=1, record=False))
    walker.advance(5)
    walker.data.qpos[2] = 0.05  # the trunk on the ground: the next step falls
    assert not walker.step()
    assert walker.stop_reason == "fall"
    assert walker.status_counts == {"solved": 6}
    assert not walker.advance(5) and walker.time == pytest.approx(0.006)


@pytest.mark.parametrize("modulated", [False, True])
def test_a_fall_on_a_held_step_inside_a_compiled_call_stops_the_walk_there(
    run_codes, kernel_codes, modulated
):
    """The trunk sinks as the walk starts: a fall height between its heights after steps 22
    and 23 makes step 23, the second held step of the block solved on step 21, the first
    fallen one."""
    config = WalkerConfig(qp_every=4, record=False, compiled_held=False, compiled_solve=False)
    probe = Walker(PlannerConfig(speed=0.1), config)
    heights = [probe.step() and probe.trunk_height() for _ in range(24)]
    fall_height = 0.5 * (heights[21] + heights[22])
    assert min(heights[:22]) > fall_height > heights[22]
    walks = []
    for compiled in (True, False):
        config = WalkerConfig(
            qp_every=4, record=False, compiled_solve=compiled, fall_height=fall_height
        )
        walker = Walker(PlannerConfig(speed=0.1), config)
        if modulated:
            walker.modulator = _PassThrough()
        assert not walker.advance(100)
        walks.append(walker)
    fast, slow = walks
    if modulated:
        assert kernel_codes[-1] == (warm_step.ACCEPTED, FELL, 2)  # its 2nd held step fell
    else:
        assert run_codes[-1][:2] == (warm_run.STOPPED, FELL) and run_codes[-1][3] >= 1
    assert fast.stop_reason == slow.stop_reason == "fall"
    assert fast.status_counts == slow.status_counts == {"solved": 6, "held": 17}
    assert fast.time == slow.time == pytest.approx(0.023)
    np.testing.assert_array_equal(fast.data.qpos, slow.data.qpos)
    np.testing.assert_array_equal(fast.meter.accumulator, slow.meter.accumulator)


def test_the_body_env_steps_the_same_with_and_without_compiled_solves(monkeypatch):
    """The body env's modulated plan samples go through the compiled step too."""

    def episode():
        env = gym.make("hexapod_env/ElSpiderBody-v0", speed=0.2, qp_every=2)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        rewards = []
        for _ in range(4):
            obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            rewards.append(reward)
        env.close()
        return obs, rewards, env.unwrapped.walker._compiled_solve

    fast = episode()
    monkeypatch.setattr(warm_step, "AVAILABLE", False)
    slow = episode()
    assert fast[2] and not slow[2]
    np.testing.assert_array_equal(fast[0], slow[0])
    assert fast[1] == slow[1]


@pytest.mark.parametrize(
    "duplicate", [copy.deepcopy, lambda w: pickle.loads(pickle.dumps(w))], ids=["copy", "pickle"]
)
def test_a_copied_walker_steps_its_own_mujoco_data(duplicate):
    """The compiled paths hold addresses of MuJoCo's structures: a copy binds its own."""
    original = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    original.advance(200)
    twin = duplicate(original)
    assert twin._compiled_solve and np.shares_memory(twin._ctrl, twin.data.ctrl)
    before = original.data.qpos.copy()
    twin.advance(100)
    assert original.time == pytest.approx(0.2) and twin.time == pytest.approx(0.3)
    np.testing.assert_array_equal(original.data.qpos, before)  # untouched by the twin
    original.advance(100)
    # The same walk, to rounding: a copied DAQP backend rebuilds its workspaces.
    np.testing.assert_allclose(original.data.qpos, twin.data.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(original.meter.accumulator, twin.meter.accumulator, rtol=1e-12)
    assert original.status_counts == twin.status_counts


def test_the_walker_imports_and_walks_without_numba():
    """Without numba the kernels run as Python and the compiled paths are off."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "from hexapod_env.planner import PlannerConfig\n"
        "from hexapod_env.walker import Walker, WalkerConfig\n"
        "w = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False, qp_every=4))\n"
        "assert w.advance(20) and not (w._compiled_held or w._compiled_solve)\n"
        "print(w.status_counts)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "{'solved': 5, 'held': 15}"
