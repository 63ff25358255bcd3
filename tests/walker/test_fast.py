"""The fast solve step against the reference: the same walk, bit for bit, on every path."""

import copy
import os
import pickle
import subprocess
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import small_arena_xml

from hexapod_env.jit import Arena, matrix, vector
from hexapod_env.model import robot
from hexapod_env.planner import BodyOffset, PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig, fast


@pytest.fixture
def kernel_codes(monkeypatch):
    """The code of each :func:`fast.solve_kernel` call during the test."""
    codes, inner = [], fast.solve_kernel

    def counted(*args):
        result = inner(*args)
        codes.append(result[0])
        return result

    monkeypatch.setattr(fast, "solve_kernel", counted)
    return codes


class _PassThrough:
    """A modulator that changes nothing: the plan's own samples, through the modulated path."""

    def sample(self, planner, t):
        return planner.sample(t)

    def stance_mask(self, planner, t):
        return planner.stance_mask(t)


class _Oscillating:
    """A modulator whose offsets (height, roll, pitch) and clock rate oscillate at 2 Hz, with
    their derivatives: its samples are taken in the fast step's kernel (``modulation``) or
    through the planner's Python API (``sample``), from the same floats."""

    OMEGA = 4.0 * np.pi  # [rad/s]

    def __init__(self, amplitudes=(0.2, 0.03, 0.06, 0.05)):
        self.amplitudes = amplitudes  # clock rate [-], height [m], roll, pitch [rad]

    def _values(self, t):
        w = self.OMEGA
        a_rate, *amps = self.amplitudes
        tau = t + a_rate * (1.0 - np.cos(w * t)) / w
        rate = (1.0 + a_rate * np.sin(w * t), a_rate * w * np.cos(w * t))
        triples = []
        for k, a in enumerate(amps):
            phase = w * t + k
            triples.append((a * np.sin(phase), a * w * np.cos(phase), -a * w * w * np.sin(phase)))
        return float(tau), tuple(map(float, rate)), [tuple(map(float, v)) for v in triples]

    def modulation(self, t, out):
        tau, rate, (height, roll, pitch) = self._values(t)
        out[:] = (*rate, *height, *roll, *pitch)
        return tau

    def sample(self, planner, t):
        tau, rate, (height, roll, pitch) = self._values(t)
        return planner.sample(tau, BodyOffset(height, roll, pitch), rate)

    def stance_mask(self, planner, t):
        return planner.stance_mask(self._values(t)[0])


def _walk(
    fast_step: bool, controller: str, qp_every: int, n_steps=1200, modulated=False, **kw
) -> Walker:
    config = WalkerConfig(controller=controller, qp_every=qp_every, record=False, fast=fast_step)
    walker = Walker(PlannerConfig(speed=kw.pop("speed", 0.3), **kw), config)
    if modulated:
        walker.modulator = modulated if modulated is not True else _PassThrough()
    walker.advance(n_steps)
    return walker


def _assert_same_walk(a: Walker, b: Walker) -> None:
    assert a.status_counts == b.status_counts
    assert a.time == b.time and a.stop_reason == b.stop_reason
    for name in ("qpos", "qvel", "ctrl", "actuator_force"):
        np.testing.assert_array_equal(getattr(a.data, name), getattr(b.data, name))
    np.testing.assert_array_equal(a.meter.accumulator, b.meter.accumulator)
    assert (a.max_slip, a.max_tracking_error) == (b.max_slip, b.max_tracking_error)
    for name in ("tau", "tau_opt", "forces"):
        np.testing.assert_array_equal(getattr(a.last_output, name), getattr(b.last_output, name))
    assert a.last_output.info.status == b.last_output.info.status
    assert a.last_output.info.active == b.last_output.info.active
    assert a.last_output.info.predicted_power == b.last_output.info.predicted_power
    np.testing.assert_array_equal(a.controller._last_tau, b.controller._last_tau)
    for name in ("q", "qd", "qdd", "body_acceleration"):
        np.testing.assert_array_equal(getattr(a.last_plan, name), getattr(b.last_plan, name))


@pytest.mark.parametrize("controller", ["energy", "torque"])
@pytest.mark.parametrize("qp_every", [1, 4])
@pytest.mark.parametrize("modulated", [False, True], ids=["plain", "modulated"])
def test_the_fast_step_walks_as_the_reference(kernel_codes, controller, qp_every, modulated):
    """Plain plans (sampled in the kernel) and modulated ones (a pass-through modulator's
    samples): the same walk as the reference solves. The 0.3 m/s start has warm steps that
    the KKT check refuses and relaxed fallbacks, so both answers of the kernel are met."""
    quick = _walk(True, controller, qp_every, modulated=modulated)
    assert quick._fast is not None
    codes = list(kernel_codes)
    reference = _walk(False, controller, qp_every, modulated=modulated)
    assert reference._fast is None and len(kernel_codes) == len(codes)  # never called
    assert codes.count(fast.ACCEPTED) > 40 and codes.count(fast.REFUSED) > 0
    _assert_same_walk(quick, reference)
    backends = quick.controller.backend, reference.controller.backend
    assert backends[0].warm_hits == backends[1].warm_hits > 0


@pytest.mark.parametrize("qp_every", [1, 3])
def test_modulated_plans_are_sampled_in_the_kernel_as_the_reference(monkeypatch, qp_every):
    """Offsets with non-zero height, roll and pitch rates and accelerations and a time warp
    (clock rate 0.8-1.2) are sampled inside the fast step (:data:`fast.MODULATED`): the same
    walk, bit for bit, as the reference's samples through ``Planner.sample``."""
    calls, inner = [], fast.solve_kernel

    def counted(*args):
        result = inner(*args)
        calls.append((args[0], result[0]))
        return result

    monkeypatch.setattr(fast, "solve_kernel", counted)
    quick = _walk(True, "energy", qp_every, 1500, modulated=_Oscillating(), speed=0.2)
    n_calls = len(calls)
    reference = _walk(False, "energy", qp_every, 1500, modulated=_Oscillating(), speed=0.2)
    assert len(calls) == n_calls  # the reference never calls the kernel
    accepted = [mode for mode, code in calls if code == fast.ACCEPTED]
    assert len(accepted) > 1000 // qp_every and set(accepted) == {fast.MODULATED}
    _assert_same_walk(quick, reference)
    assert quick.last_plan.body_angular_velocity.any()  # the offsets' rates reached the plan


def test_sign_changes_of_split_torques_stay_in_the_kernel():
    """A roll offset oscillating at 2 Hz (±0.05 rad) flips joint torques' signs often: the
    warm step's change for a sign change of τ = u − v makes its working set dependent, which
    the drop rule of :func:`~hexapod_env.control.qp.solve_on_active_set` mends in the kernel.
    The same walk as the reference, bit for bit, with 53 of 1,500 solves left to DAQP
    (measured: 79 with the rule that gave up on a dependent set, 73 with the drop rule but
    three changes per step, 79 with eight changes but no drop rule)."""
    walks = [
        _walk(f, "energy", 1, 1500, modulated=_Oscillating((0.0, 0.0, 0.05, 0.0)), speed=0.2)
        for f in (True, False)
    ]
    _assert_same_walk(*walks)
    quick = walks[0]
    solves = sum(n for status, n in quick.status_counts.items() if status != "held")
    assert solves == 1500 and quick.status_counts["solved"] > 1350
    assert solves - quick.controller.backend.warm_hits <= 65


def test_every_refused_fast_step_is_solved_by_the_reference(kernel_codes, monkeypatch):
    """With a residual tolerance nothing meets, the kernel refuses every step before it
    touches the actuators and the reference solves it: the same walk."""
    real = fast.FastSolve.__init__

    def strict(self, walker):
        real(self, walker)
        self.arena["scalars"][1] = -1.0  # a squared residual tolerance never met

    monkeypatch.setattr(fast.FastSolve, "__init__", strict)
    walks = [_walk(fast_step, "energy", 1, 300) for fast_step in (True, False)]
    _assert_same_walk(*walks)
    assert len(kernel_codes) > 150 and set(kernel_codes) == {fast.REFUSED}
    assert walks[0].status_counts["solved"] > 150  # solved by the reference each time


@pytest.mark.parametrize("controller", ["energy", "torque"])
def test_swing_torque_limit_steps_walk_as_the_reference(kernel_codes, controller):
    """Issue 20: a swing torque over its limit makes the QP infeasible; the kernel refuses
    it and the reference reports it ("fallback_swing_limit"): the same walk either way. The
    wave gait at 0.3 m/s swings one leg six steps per phase, beyond its coxa's limit."""
    quick, reference = (_walk(f, controller, 1, 400, gait="wave") for f in (True, False))
    assert quick.status_counts.get("fallback_swing_limit", 0) > 20
    assert quick.status_counts.get("solved", 0) > 20 and fast.REFUSED in kernel_codes
    _assert_same_walk(quick, reference)


@pytest.mark.parametrize("gait, slope", [("tripod", 10.0), ("tripod", 20.0), ("quadruped", 0.0)])
def test_gaits_and_slopes_walk_as_the_reference(gait, slope):
    walks = (_walk(f, "energy", 2, 600, gait=gait, slope_deg=slope) for f in (True, False))
    quick, reference = walks
    assert quick.status_counts["solved"] > 100
    _assert_same_walk(quick, reference)


def test_a_fall_on_a_fast_solve_step_ends_the_walk_there():
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=1, record=False))
    walker.advance(5)
    walker.data.qpos[2] = 0.05  # the trunk on the ground: the next step falls
    assert not walker.step()
    assert walker.stop_reason == "fall"
    assert walker.status_counts == {"solved": 6}
    assert not walker.advance(5) and walker.time == pytest.approx(0.006)


@pytest.mark.parametrize("modulated", [False, True])
def test_a_fall_on_a_held_step_stops_both_walks_there(modulated):
    """The trunk sinks as the walk starts: a fall height between its heights after steps 22
    and 23 makes step 23, the second held step of the block solved on step 21, the first
    fallen one."""
    probe = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False, fast=False))
    heights = [probe.step() and probe.trunk_height() for _ in range(24)]
    fall_height = 0.5 * (heights[21] + heights[22])
    assert min(heights[:22]) > fall_height > heights[22]
    walks = []
    for fast_step in (True, False):
        config = WalkerConfig(qp_every=4, record=False, fast=fast_step, fall_height=fall_height)
        walker = Walker(PlannerConfig(speed=0.1), config)
        if modulated:
            walker.modulator = _PassThrough()
        assert not walker.advance(100)
        walks.append(walker)
    quick, reference = walks
    assert quick.stop_reason == reference.stop_reason == "fall"
    assert quick.status_counts == reference.status_counts == {"solved": 6, "held": 17}
    assert quick.time == reference.time == pytest.approx(0.023)
    np.testing.assert_array_equal(quick.data.qpos, reference.data.qpos)
    np.testing.assert_array_equal(quick.meter.accumulator, reference.meter.accumulator)


def test_the_body_env_steps_the_same_with_and_without_the_fast_step(monkeypatch):
    """The body env's modulated plan samples go through the fast step too."""

    def episode():
        env = gym.make("hexapod_env/ElSpiderBody-v0", speed=0.2, qp_every=2)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        rewards = []
        for _ in range(4):
            obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            rewards.append(reward)
        env.close()
        return obs, rewards, env.unwrapped.walker._fast is not None

    quick = episode()
    monkeypatch.setattr(fast.FastSolve, "available", staticmethod(lambda walker: False))
    reference = episode()
    assert quick[2] and not reference[2]
    np.testing.assert_array_equal(quick[0], reference[0])
    assert quick[1] == reference[1]


@pytest.mark.parametrize(
    "duplicate", [copy.deepcopy, lambda w: pickle.loads(pickle.dumps(w))], ids=["copy", "pickle"]
)
def test_a_copied_walker_steps_its_own_mujoco_data(duplicate):
    """The fast step reads and writes MjData (its state arena's sources, ctrl): a copy makes
    its own."""
    original = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    original.advance(202)  # inside a block: the copy must go on with its held rows
    twin = duplicate(original)
    assert twin._fast is not None and np.shares_memory(twin._fast._state[2], twin.data.ctrl)
    assert np.shares_memory(twin._fast._copies[0][1], twin.data.qpos)
    assert not np.shares_memory(twin._fast.arena.buffer, original._fast.arena.buffer)
    before = original.data.qpos.copy()
    twin.advance(100)
    assert original.time == pytest.approx(0.202) and twin.time == pytest.approx(0.302)
    np.testing.assert_array_equal(original.data.qpos, before)  # untouched by the twin
    original.advance(100)
    # The same walk, to rounding: a copied DAQP backend rebuilds its workspaces.
    np.testing.assert_allclose(original.data.qpos, twin.data.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(original.meter.accumulator, twin.meter.accumulator, rtol=1e-12)
    assert original.status_counts == twin.status_counts


@pytest.mark.parametrize(
    "controller, dynamics", [("pinv", "mujoco"), ("pd", "mujoco"), ("energy", "pinocchio")]
)
def test_walks_without_the_fast_step_take_the_reference_path(controller, dynamics):
    config = WalkerConfig(controller=controller, dynamics=dynamics, qp_every=2, record=False)
    walker = Walker(PlannerConfig(speed=0.1), config)
    assert walker._fast is None
    assert walker.advance(100) and sum(walker.status_counts.values()) == 100


@pytest.mark.parametrize("fast_step", [True, False])
def test_a_fatal_mujoco_error_ends_the_walk_with_its_message(monkeypatch, fast_step):
    """An arena too small for the contact solver: MuJoCo's fatal error ends the walk with
    MuJoCo's message as the reason; the process lives on and nothing non-finite reached
    the actuators."""
    monkeypatch.setattr(robot, "scene_xml", small_arena_xml(robot.scene_xml))
    robot._compiled.cache_clear()
    try:
        walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False, fast=fast_step))
        res = walker.run(0.05)
    finally:
        robot._compiled.cache_clear()
    assert res.stop_reason.startswith("mujoco_error:")
    assert "mj_stackAlloc: out of memory" in res.stop_reason
    assert np.isfinite(walker.data.ctrl).all() and not walker.advance(10)


def test_a_fatal_mujoco_error_in_an_env_surfaces_as_an_exception(monkeypatch):
    """Where MuJoCo fails already in the env's reset (its first forward pass), the error
    surfaces as MuJoCo's own exception with its message, and the process goes on."""
    monkeypatch.setattr(robot, "scene_xml", small_arena_xml(robot.scene_xml))
    robot._compiled.cache_clear()
    try:
        env = gym.make("hexapod_env/ElSpiderGait-v1", speed=0.1)
        with pytest.raises(mujoco.FatalError, match="mj_stackAlloc: out of memory"):
            env.reset(seed=0)
        env.close()
    finally:
        robot._compiled.cache_clear()
    monkeypatch.undo()
    env = gym.make("hexapod_env/ElSpiderGait-v1", speed=0.1)
    env.reset(seed=0)
    assert not env.step(np.zeros(env.action_space.shape))[2]
    env.close()


WALK_EVERY_PATH = """
from hexapod_env.planner import BodyOffset, PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig
class PassThrough:
    def sample(self, planner, t):
        return planner.sample(t)
    def stance_mask(self, planner, t):
        return planner.stance_mask(t)
class Shaped(PassThrough):  # sampled in the fast step's kernel
    OFFSET = BodyOffset((0.01, 0.02, 0.1), (0.02, 0.1, 0.5), (-0.01, 0.05, 0.3))
    def modulation(self, t, out):
        out[:] = (1.1, 0.5, *self.OFFSET.height, *self.OFFSET.roll, *self.OFFSET.pitch)
        return 1.1 * t
    def sample(self, planner, t):
        return planner.sample(1.1 * t, self.OFFSET, (1.1, 0.5))
    def stance_mask(self, planner, t):
        return planner.stance_mask(1.1 * t)
counts = []
for fast in (True, False):
    for qp_every in (1, 3):
        for controller in ("energy", "torque", "pinv", "pd"):
            for modulator in (None, PassThrough, Shaped):
                config = WalkerConfig(controller=controller, qp_every=qp_every, fast=fast,
                                      record=modulator is not None)
                w = Walker(PlannerConfig(speed=0.3), config)
                if modulator is not None:
                    w.modulator = modulator()
                assert w.advance(150), w.stop_reason
                counts.append(sum(w.status_counts.values()))
# The fallback chain: Body-v0's random actions pull the trunk down faster than gravity (the
# normal-floor check, then the pseudo-inverse) and ask for more than friction allows (DAQP's
# infeasible verdict, then the relaxed QP).
import gymnasium as gym
import hexapod_env
env = gym.make("hexapod_env/ElSpiderBody-v0", speed=0.1, qp_every=2)
env.reset(seed=3)
env.action_space.seed(3)
for _ in range(6):
    env.step(env.action_space.sample())
statuses = env.unwrapped.walker.status_counts
assert statuses.get("fallback_pinv") and statuses.get("fallback_relaxed"), statuses
print(len(counts), min(counts), max(counts))
"""


def test_every_path_walks_with_numba_bounds_checking(tmp_path):
    """Every kernel of every path, compiled afresh with numba's bounds checks on: an index
    out of any array's range would raise IndexError. The paths: the fast solve step and the
    reference, every controller, plain and modulated plans, and the fallback chain (Body-v0's
    random actions)."""
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-c", WALK_EVERY_PATH],
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    n, least, most = map(int, out.stdout.split())
    assert n == 48 and least == most == 150


def test_the_walker_imports_and_walks_without_numba():
    """Without numba the kernels run as Python: the same walk, only slower."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "from hexapod_env.planner import BodyOffset, PlannerConfig\n"
        "from hexapod_env.walker import Walker, WalkerConfig\n"
        "w = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False, qp_every=4))\n"
        "assert w.advance(20)\n"
        "print(w.status_counts)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "{'solved': 5, 'held': 15}"


def test_an_arena_names_its_arrays_in_the_order_of_its_table():
    arena = Arena({"a": (2, 3), "b": (4,)}, ("a", "b"))
    assert arena.layout.tolist() == [[0, 2, 3], [6, 1, 4]]
    arena["a"][1, 2], arena["b"][3] = 5.0, 7.0
    assert arena.buffer[5] == 5.0 and arena.buffer[9] == 7.0
    np.testing.assert_array_equal(matrix(arena.buffer, arena.layout, 0), arena["a"])
    np.testing.assert_array_equal(vector(arena.buffer, arena.layout, 1), arena["b"])
    with pytest.raises(ValueError, match="in that order"):
        Arena({"b": (4,), "a": (2, 3)}, ("a", "b"))
    for twin in (copy.deepcopy(arena), pickle.loads(pickle.dumps(arena))):  # views of its own
        assert np.shares_memory(twin["a"], twin.buffer) and np.array_equal(twin["a"], arena["a"])
        assert not np.shares_memory(twin.buffer, arena.buffer)
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    assert walker._fast.arena.layout.shape == (len(fast.WALK_ROWS), 3)
