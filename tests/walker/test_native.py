"""The compiled loop against the Python loop: the same walk, bit for bit, on every path the
compiled loop takes (and the steps it hands back), through falls, divergence and MuJoCo's
fatal errors."""

import copy
import pickle
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import small_arena_xml

from hexapod_env.envs.body import TrajectoryModulator
from hexapod_env.model import robot
from hexapod_env.model.terrain import Course
from hexapod_env.planner import BodyOffset, PlannerConfig
from hexapod_env.planner.offsets import from_modulation
from hexapod_env.walker import Walker, WalkerConfig, native
from hexapod_env.walker import fast as fast_module
from hexapod_env.walker.loop import Walker as LoopWalker

HILL = Course.from_list([(1.0, 12.0), (1.0, -12.0)], start=0.8)


class _Warped:
    """A modulator sampled in the fast step's kernel, with its own clock (τ = 1.1 t) and
    trunk offsets, whose stance mask is the planner's at its ``planner_time``."""

    OFFSET = BodyOffset((0.01, 0.02, 0.1), (0.02, 0.1, 0.5), (-0.01, 0.05, 0.3))

    def planner_time(self, t):
        return 1.1 * t

    def modulation(self, t, out):
        out[:] = (1.1, 0.0, *self.OFFSET.height, *self.OFFSET.roll, *self.OFFSET.pitch)
        return self.planner_time(t)

    def sample(self, planner, t):
        return planner.sample(self.planner_time(t), self.OFFSET, (1.1, 0.0))

    def stance_mask(self, planner, t):
        return planner.stance_mask(self.planner_time(t))


class _Lifting(_Warped):
    """:class:`_Warped` until planner time 0.4 s, then asking the trunk 0.6 m up: out of the
    legs' reach (the fast step refuses, the reference sample raises)."""

    LIFTED = BodyOffset((0.6, 0.0, 0.0))

    def _offset(self, tau):
        return self.OFFSET if tau < 0.4 else self.LIFTED

    def modulation(self, t, out):
        tau = self.planner_time(t)
        offset = self._offset(tau)
        out[:] = (1.1, 0.0, *offset.height, *offset.roll, *offset.pitch)
        return tau

    def sample(self, planner, t):
        tau = self.planner_time(t)
        return planner.sample(tau, self._offset(tau), (1.1, 0.0))


class _Wobbly(_Warped):
    """A modulator whose planner time runs backwards at times: τ = t + A sin(W t) with
    A W = 2, so σ = 1 + 2 cos(W t) dips below 0 every seven physics steps (no
    ``clock_runs_forward``: each held step's stance is asked for)."""

    W = 2.0 * np.pi / 0.007
    A = 2.0 / W

    def planner_time(self, t):
        return t + self.A * np.sin(self.W * t)

    def _rate(self, t):
        return 1.0 + 2.0 * np.cos(self.W * t), -2.0 * self.W * np.sin(self.W * t)

    def modulation(self, t, out):
        out[:] = (*self._rate(t), *(0.0,) * 9)
        return self.planner_time(t)

    def sample(self, planner, t):
        return planner.sample(self.planner_time(t), BodyOffset(), self._rate(t))


def _walker(native_loop: bool, qp_every=4, modulator=None, planner=None, **config) -> Walker:
    config = WalkerConfig(qp_every=qp_every, record=False, native=native_loop, **config)
    walker = Walker(planner or PlannerConfig(speed=0.1), config)
    walker.modulator = modulator
    return walker


def _advance(walker: Walker, chunks) -> list[bool]:
    return [walker.advance(n) for n in chunks]


def _digest(walker: Walker) -> dict:
    """Everything a walk leaves that the loop could change."""
    d = walker.data
    arrays = ("qpos", "qvel", "qacc", "qacc_warmstart", "ctrl", "actuator_force", "site_xpos")
    arrays += ("xmat", "sensordata", "cfrc_ext", "qfrc_constraint")
    return {
        **{name: getattr(d, name).copy() for name in arrays},
        "time": d.time,
        "warnings": d.warning.number.copy(),
        "ncon": d.ncon,
        "meter": walker.meter.accumulator.copy(),
        "statuses": list(walker.status_counts.items()),  # in the order they first came
        "stop": walker.stop_reason,
        "samples": (walker.max_slip, walker.max_tracking_error),
        "block": (walker._block_row, walker._block_left, walker._steps),
    }


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key, value in a.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(value, b[key], err_msg=key)
        else:
            assert value == b[key], key


def _both_loops(python_steps: list, chunks, qp_every: int, **kwargs) -> float:
    """Walk the advances ``chunks`` in either loop and assert the same digests; returns the
    share of steps the compiled loop ran [-] (``python_steps``: the fixture's list)."""
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, qp_every, **kwargs)
        _advance(walker, chunks)
        walks.append(_digest(walker))
        if native_loop:
            compiled_share = 1.0 - len(python_steps) / sum(chunks)
    _assert_same(*walks)
    return compiled_share


@pytest.fixture
def python_steps(monkeypatch):
    """How many steps the Python loop (``Walker._step``) ran during the test."""
    calls, inner = [], LoopWalker._step

    def counted(self):
        calls.append(self.data.time)
        return inner(self)

    monkeypatch.setattr(LoopWalker, "_step", counted)
    return calls


@pytest.mark.parametrize("qp_every", [1, 4, 7])
@pytest.mark.parametrize("modulated", [False, True], ids=["plain", "warped"])
def test_the_compiled_loop_walks_as_the_python_loop(python_steps, qp_every, modulated):
    """Uneven advances (a block cut by an advance's end, advances of one step): the same
    state, derived quantities, energy, statuses and samples after each; the compiled loop
    ran almost every step."""
    chunks = [1, 333, 1, 2, 500, 163]
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, qp_every, _Warped() if modulated else None)
        digests = []
        for n in chunks:
            assert walker.advance(n)
            digests.append(_digest(walker))
        walks.append(digests)
        if native_loop:
            compiled_steps = sum(chunks) - len(python_steps)
    for a, b in zip(*walks, strict=True):
        _assert_same(a, b)
    assert compiled_steps > 0.97 * sum(chunks)


def _bookkeeping(walker: Walker) -> dict:
    """What the walker keeps of its last solve steps, which the compiled loop's window hands
    it afterwards (Walker._take_window)."""
    out, plan, ctrl = walker.last_output, walker.last_plan, walker.controller
    return {
        "tau": out.tau,
        "tau_opt": out.tau_opt,
        "forces": out.forces,
        "power": out.info.predicted_power,
        "status": out.info.status,
        "plan_q": plan.q,
        "plan_qdd": plan.qdd,
        "plan_body": plan.body_acceleration,
        "held_torque": ctrl._last_tau,
        "warm_hits": ctrl.backend.warm_hits,
        **{f"guess {key}": side.copy() for key, side in ctrl.backend._sides.items()},
    }


@pytest.mark.parametrize("qp_every", [1, 4])
@pytest.mark.parametrize("modulated", [False, True], ids=["plain", "body"])
def test_the_compiled_loops_window_answers_the_solves_as_the_walker(
    monkeypatch, qp_every, modulated
):
    """After a fast solve step the compiled loop answers the solve steps itself while the
    stance mask and phase stay (its window): the walker is asked about once per advance (a
    run starts with the window closed) and phase, besides the solves the fast step refuses
    (solved through the reference path), and keeps what it would have kept of each solve
    (the last output and plan sample, the controller's held torque, warm-step count and
    active sets), as the Python loop does; under the body env's modulator too, with new
    targets between advances."""
    calls, inner = [], LoopWalker._native_solve

    def counted(self, *args):
        answer = inner(self, *args)
        calls.append(answer)
        return answer

    monkeypatch.setattr(LoopWalker, "_native_solve", counted)
    targets = ([1.1, 0.01, 0.02, -0.01], [0.9, -0.01, -0.01, 0.02], [1.0, 0.0, 0.0, 0.0])
    walks = []
    for native_loop in (True, False):
        calls.clear()
        modulator = TrajectoryModulator() if modulated else None
        walker = _walker(native_loop, qp_every, modulator)
        digests = []
        for values in targets * 4:
            if modulator is not None:
                modulator.set_target(walker.data.time, np.array(values))
            assert walker.advance(100)
            digests.append((_digest(walker), _bookkeeping(walker)))
        walks.append(digests)
        if native_loop:  # besides the steps solved through the reference path
            asked = len(calls) - calls.count(native.SOLVED_IN_PYTHON)
            assert 0 < asked < 3 * len(targets * 4)  # of 1,200 steps
            assert walker.controller.backend.warm_hits > 0.9 * 1200 / qp_every
    for (a, book_a), (b, book_b) in zip(*walks, strict=True):
        _assert_same(a, b)
        assert book_a.keys() == book_b.keys()
        for key, value in book_a.items():
            np.testing.assert_array_equal(value, book_b[key], err_msg=key)


@pytest.mark.parametrize(
    "planner",
    [
        PlannerConfig(speed=0.1, slope_deg=10.0),
        PlannerConfig(speed=0.1, gait="quadruped", slope_deg=20.0),
        PlannerConfig(speed=0.05, gait="wave"),
        PlannerConfig(speed=0.1, terrain=HILL),
    ],
    ids=["tripod-10deg", "quadruped-20deg", "wave", "course"],
)
def test_gaits_slopes_and_courses_walk_as_the_python_loop(python_steps, planner):
    """Each stance change is handed back, and the course's touchdowns change the feet's
    normals there too: the same walks, most of whose steps ran compiled."""
    assert _both_loops(python_steps, [700, 1300], 4, planner=planner) > 0.9


def test_the_torque_qp_walks_as_the_python_loop(python_steps):
    assert _both_loops(python_steps, [999], 3, controller="torque") > 0.9


@pytest.mark.parametrize("qp_every", [4, 5])
def test_a_modulator_whose_clock_runs_backwards_walks_as_the_python_loop(python_steps, qp_every):
    """Held steps counted one by one where planner time may decrease within a block: the
    compiled loop's blocks end where the Python loop's stance queries end them."""
    assert not getattr(_Wobbly(), "clock_runs_forward", False)
    share = _both_loops(python_steps, [4000], qp_every, modulator=_Wobbly())
    assert share > 0.5  # the rest: new stance sets, handed back, and their reference solves


def test_a_plan_out_of_reach_halts_both_loops_on_the_same_step(python_steps):
    """A modulated trunk target out of reach within a stance set: the compiled loop's
    reference solve halts the walk (``plan_unreachable``, actuators off) on the step the
    Python loop halts it, with the same block, state and energy."""
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, 4, _Lifting())
        assert not walker.advance(600)
        walks.append(_digest(walker))
        if native_loop:
            halted_at = walker.data.time - walker.dt  # the halting step's start [s]
            assert not python_steps or max(python_steps) < halted_at - 0.5 * walker.dt
    _assert_same(*walks)
    assert walks[0]["stop"] == "plan_unreachable"
    assert np.all(walks[0]["ctrl"] == 0.0)


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_exception_in_a_solve_leaves_both_loops_able_to_walk_on(monkeypatch, error):
    """An exception from the fast solve kernel's 40th call (a bug, or Ctrl-C) reaches the
    caller from either loop, in the compiled one from a call its window made itself; the
    walker keeps the steps run before it (its meter's clock is MuJoCo's), and walks on from
    there as the Python loop does."""
    inner = fast_module.solve_kernel
    walks = []
    for native_loop in (True, False):
        callers = []

        def failing(*args, callers=callers):
            callers.append(sys._getframe(1).f_code.co_name)
            if len(callers) == 40:
                raise error("injected")
            return inner(*args)

        monkeypatch.setattr(fast_module, "solve_kernel", failing)
        walker = _walker(native_loop, 4)
        with pytest.raises(error, match="injected"):
            walker.advance(400)
        # The compiled loop's window calls the kernel from C++, under NativeLoop.run.
        assert callers[-1] == ("run" if native_loop else "_run")
        assert walker.meter.accumulator[1] == walker.data.time > 0.0
        assert walker._steps == round(walker.data.time / walker.dt)
        assert not walker.stop_reason
        assert walker.advance(300)
        walks.append(_digest(walker))
    _assert_same(*walks)


@pytest.mark.parametrize("qp_every", [1, 4])
def test_a_fall_stops_both_loops_on_the_same_step(qp_every):
    """A fall height between the trunk's heights after two consecutive steps: both loops stop
    there, with the same state and energy, and later advances do nothing."""
    probe = _walker(False, qp_every)
    heights = [probe.step() and probe.trunk_height() for _ in range(40)]
    k = 30 if qp_every == 1 else 34  # a held step of the block solved on step 33
    fall_height = 0.5 * (heights[k - 1] + heights[k])
    assert min(heights[:k]) > fall_height > heights[k]
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, qp_every, fall_height=fall_height)
        assert not walker.advance(100)
        assert not walker.advance(5)
        walks.append(_digest(walker))
    _assert_same(*walks)
    assert walks[0]["stop"] == "fall" and walks[0]["time"] == pytest.approx(0.001 * (k + 1))


def test_a_non_finite_state_stops_both_loops_the_same_way():
    """NaN written into the joint velocities between two advances: MuJoCo's bad-velocity
    reset and warning, the walk stopped, nothing non-finite in the actuators."""
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, 4)
        assert walker.advance(50)
        walker.data.qvel[10] = np.nan
        assert not walker.advance(50)
        assert np.isfinite(walker.data.ctrl).all()
        walks.append(_digest(walker))
    _assert_same(*walks)
    assert walks[0]["stop"].startswith("mujoco_warning:")


def test_the_body_env_steps_the_same_in_both_loops(monkeypatch):
    """Body-v0's random actions: the trajectory modulator's samples in the compiled loop, the
    fallback chain through the reference path, so often that the walk moves to the Python
    loop (and back); Body-v1 stays in the compiled loop, Gait-v1 too but where a stumble
    takes many solves to the fallbacks: the same episodes."""

    def episode(env_id, **kwargs):
        env = gym.make(env_id, speed=0.2, **kwargs)
        obs, _ = env.reset(seed=3)
        env.action_space.seed(3)
        out, walker = [obs], env.unwrapped.walker
        for _ in range(5):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            out += [obs, reward, terminated, truncated, info]
            loops.append(walker._prefer_python)
        out.append(list(walker.status_counts.items()))
        env.close()
        return out, walker

    loops = []
    for env_id, kwargs in (
        ("hexapod_env/ElSpiderBody-v0", {"qp_every": 2}),
        ("hexapod_env/ElSpiderBody-v1", {"qp_every": 4}),
        ("hexapod_env/ElSpiderGait-v1", {"qp_every": 4}),
    ):
        loops.clear()
        quick, walker = episode(env_id, **kwargs)
        python_loop = list(loops)
        assert isinstance(walker.modulator, (TrajectoryModulator, type(None)))
        assert walker._native is not None and walker._native_ready()
        with monkeypatch.context() as m:
            m.setattr(LoopWalker, "_native_ready", lambda self: False)
            reference, _ = episode(env_id, **kwargs)
        for a, b in zip(quick, reference, strict=True):
            if isinstance(a, np.ndarray):
                np.testing.assert_array_equal(a, b, err_msg=env_id)
            else:
                assert a == b, env_id
        statuses = dict(quick[-1])
        assert statuses.get("held", 0) > 0
        if env_id.endswith("Body-v0"):  # fallbacks, solved in Python
            assert statuses.get("fallback_pinv", 0) + statuses.get("fallback_relaxed", 0) > 0
            assert any(python_loop)
        elif env_id.endswith("Body-v1"):
            assert not any(python_loop)
    assert dict(quick[-1])["solved"] > 0


@pytest.mark.parametrize(
    "duplicate", [copy.deepcopy, lambda w: pickle.loads(pickle.dumps(w))], ids=["copy", "pickle"]
)
def test_a_copied_walker_makes_its_own_compiled_loop(duplicate):
    """A copy mid-walk gets a loop of its own (its own model copy and mjData): the copy and
    the original walk on as the Python loop's copy and original do, and neither disturbs
    the other. (A copy does not continue bit for bit as its original: it rebuilds the fast
    step's caches, which moves the last digits, in the Python loop as well.)"""
    walks = []
    for native_loop in (True, False):
        original = _walker(native_loop, 4)
        original.advance(300)
        twin = duplicate(original)
        assert (twin._native is None) == (not native_loop)
        assert twin._native is None or twin._native is not original._native
        for walker in (twin, original):
            walker.advance(400)
        walks.append((_digest(twin), _digest(original)))
    for a, b in zip(*walks, strict=True):
        _assert_same(a, b)


def test_the_loop_copies_the_model_at_reset():
    """A change to the walker's model (here the trunk's mass, as the environments'
    randomisation makes it) reaches the compiled loop at the next reset."""
    walks = []
    for native_loop in (True, False):
        walker = _walker(native_loop, 4)
        walker.model.body_mass[walker.index.trunk_body] += 30.0
        walker.reset()
        walker.advance(600)
        walks.append(_digest(walker))
    _assert_same(*walks)
    light = _walker(True, 4)
    light.advance(600)
    assert not np.array_equal(light.data.qpos, walks[0]["qpos"])


def test_advances_of_no_steps_change_nothing():
    walker = _walker(True, 4)
    walker.advance(10)
    before = _digest(walker)
    assert walker.advance(0) and walker.advance(-3)
    _assert_same(_digest(walker), before)


def test_a_fatal_mujoco_error_in_the_compiled_loop_ends_the_walk_with_its_message(monkeypatch):
    """The compiled loop swapped for one built from the same robot with an arena too small for
    the contact solver: MuJoCo's fatal error in its held step ends the walk with MuJoCo's
    message, nothing non-finite reached the actuators, and the bindings' own error handler
    is back (their calls raise their own exception)."""
    walker = _walker(True, 4)
    assert walker.advance(10) and walker._block_left > 0  # the next step is a held one
    monkeypatch.setattr(robot, "scene_xml", small_arena_xml(robot.scene_xml))
    robot._compiled.cache_clear()
    try:
        small = _walker(True, 4)
    finally:
        robot._compiled.cache_clear()
    loop = native.NativeLoop(small)
    walker._native = loop
    calls, inner = [], LoopWalker._step

    def counted(self):
        calls.append(self)
        return inner(self)

    monkeypatch.setattr(LoopWalker, "_step", counted)
    assert not walker.advance(10)
    assert not calls  # the error came from the compiled loop
    assert walker.stop_reason.startswith("mujoco_error:mj_stackAlloc: out of memory")
    assert np.all(walker.data.ctrl == 0.0)
    assert not small.advance(10)  # its first step runs in Python: the bindings raise
    assert calls == [small] and small.stop_reason.startswith("mujoco_error:mj_stackAlloc")


def test_another_mujoco_release_is_refused_at_import():
    with pytest.raises(ImportError, match="built against MuJoCo 4002000 but MuJoCo 4003000"):
        native.check_release(4002000, 4003000)
    native.check_release(native._native.HEADER_VERSION, mujoco.mj_version())


def test_the_loop_refuses_a_solve_state_that_does_not_fit_its_model():
    """The compiled loop writes the fast step's state arena (fast.STATE_ROWS) in C++: it
    checks the arena's table against its model before any write."""
    from hexapod_env.jit import Arena
    from hexapod_env.walker.fast import STATE_ROWS

    walker = _walker(True, 4)
    good = walker._fast.state
    shapes = {name: good[name].shape for name in STATE_ROWS}
    try:
        walker._fast.state = Arena(shapes | {"qvel": (3,)}, STATE_ROWS)
        with pytest.raises(ValueError, match="solve_layout: row 1 does not fit"):
            native.NativeLoop(walker)
        nv = walker.model.nv
        walker._fast.state = Arena(shapes | {"cdof": (6, nv)}, STATE_ROWS)  # its size, transposed
        with pytest.raises(ValueError, match="solve_layout: row 3 does not fit"):
            native.NativeLoop(walker)
        walker._fast.state = Arena(shapes, STATE_ROWS)
        walker._fast.state.layout[7, 0] += 1  # the mass matrix past the buffer's end
        with pytest.raises(ValueError, match="solve_layout: row 7 does not fit"):
            native.NativeLoop(walker)
        walker._fast.state = Arena(
            {name: shapes[name] for name in STATE_ROWS[:-1]}, STATE_ROWS[:-1]
        )
        with pytest.raises(ValueError, match=r"solve_layout must be \(8, 3\)"):
            native.NativeLoop(walker)
    finally:
        walker._fast.state = good
    assert native.NativeLoop(walker).ctrl.shape == (robot.N_JOINTS,)


def _arm_inside_a_run(walker: Walker, inside) -> None:
    """Call ``inside()`` from the compiled loop's first solve callback of an advance (where
    the walker opens its window), then let the walker open it as usual."""
    opened = walker._open_window

    def once(stance):
        walker._open_window = opened
        inside()
        opened(stance)

    walker._open_window = once
    assert walker.advance(10)


def test_the_loops_window_refuses_arguments_that_do_not_fit():
    """``NativeLoop.arm`` takes a window only from the solve callback of a running loop, and
    checks what it keeps before any step uses it: the tuples' lengths, the active-set choice,
    the torque buffers (apart) and spans, and a modulated plan's three modulation arrays
    (each float64 of 11, not converted, the first two apart); a ValueError names them."""
    walker = _walker(True, 4)
    loop = walker._native.loop
    tau, span2, span3 = np.zeros(robot.N_JOINTS), np.zeros(2), np.zeros(3)
    args, warm = (0, 1, 2, 3, 4), (None, None)

    def arm(**changes):
        given = {"kernel": print, "args": args, "warm": warm, "side": 0, "tau": tau}
        given |= {"tau_kept": tau.copy(), "phase_span": span2, "stance_span": span3}
        given |= {"early": True, "late": False}
        loop.arm(**(given | changes))

    with pytest.raises(ValueError, match="only from the solve callback of a running loop"):
        arm()
    refused = []

    def hostile():
        good, both = np.zeros(11), np.zeros(22)
        clock = {"clock": print, "clock_args": (), "modulation": good}
        cases = [
            ({"args": args[:4]}, "args must hold 5 items and warm 2"),
            ({"warm": (None,) * 3}, "args must hold 5 items and warm 2"),
            ({"side": 2}, "side must be 0 or 1"),
            ({"tau_kept": np.zeros(17)}, r"tau and tau_kept must be \(18,\), apart"),
            ({"tau_kept": tau}, r"tau and tau_kept must be \(18,\), apart"),
            ({"stance_span": np.zeros(2)}, r"phase_span must be \(2,\) and stance_span \(3,"),
            (
                clock | {"modulation": both[:11], "modulation_kept": both[5:16], "scratch": good},
                "lie apart",
            ),
        ]
        for scratch in (None, np.zeros(10), np.zeros(11, dtype=np.float32), [0.0] * 11):
            changes = clock | {"modulation_kept": good.copy(), "scratch": scratch}
            cases.append((changes, "a clock needs modulation, modulation_kept and"))
        for changes, message in cases:
            with pytest.raises(ValueError, match=message):
                arm(**changes)
            refused.append(message)

    _arm_inside_a_run(walker, hostile)
    assert len(refused) == 11


def test_the_loops_window_refuses_a_call_from_its_own_kernel():
    """A kernel or clock the window calls cannot run the loop again, nor open or take its
    window (each a ValueError from inside the step, which reaches the caller of
    ``advance``); the walker walks on."""
    walker = _walker(True, 1, TrajectoryModulator())
    native_loop = walker._native
    inner = walker._open_window
    state = (native_loop.state, native_loop.warnings)

    def again(*args):  # the loop's run, asked from inside a step
        block, steps, reply = native_loop.block, native_loop.steps, native_loop.reply
        native_loop.loop.run(
            1,
            *state,
            block,
            steps,
            walker.meter.accumulator,
            native_loop.counts,
            reply,
            native_loop.samples,
            native_loop.stance,
            walker._anchor,
            walker.dt,
            1,
            print,
            native_loop.outcome,
        )

    def taking(*args):
        native_loop.loop.window()

    for call, message in ((again, "the loop is running"), (taking, "not from inside")):

        def broken(stance, call=call):
            inner(stance)
            if walker._window_stance is not None:
                kernel, args, warm, side, tau, span = walker._fast.window()
                window = {"kernel": call, "args": args, "warm": warm, "side": side}
                window |= {"tau": tau, "tau_kept": walker._fast.tau_kept, "phase_span": span}
                window |= {"stance_span": np.array(walker.planner.stance_window(stance)[:3])}
                window |= {"early": True, "late": False}
                native_loop.loop.arm(**window)

        walker._open_window = broken
        with pytest.raises(ValueError, match=message):
            walker.advance(50)
    walker._open_window = inner
    assert walker.advance(50)
    assert walker.meter.accumulator[1] == walker.data.time
    assert walker._steps == round(walker.data.time / walker.dt)


def test_ctrl_c_inside_the_compiled_loop_leaves_the_walk_to_go_on():
    """A KeyboardInterrupt raised by a signal while the compiled loop runs a phase without
    Python (its window) leaves it before the next step: the walker keeps the steps run
    (meter and step count on MuJoCo's clock) and walks on as the Python loop does."""
    import signal

    walker, reference = _walker(True, 1), _walker(False, 1)
    assert walker.advance(10) and reference.advance(10)
    previous = signal.signal(signal.SIGALRM, signal.default_int_handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.005)
        with pytest.raises(KeyboardInterrupt):
            walker.advance(700)  # within the first swing phase: no hand-back, about 20 ms
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert 10 < walker._steps < 710
    assert walker.meter.accumulator[1] == walker.data.time
    assert walker._steps == round(walker.data.time / walker.dt)
    assert walker.advance(1000 - walker._steps) and reference.advance(990)
    _assert_same(_digest(walker), _digest(reference))


def test_a_modulator_that_replaces_the_compiled_methods_walks_as_the_python_loop():
    """A TrajectoryModulator subclass or instance whose ``modulation`` (or planner time)
    differs from the compiled blend gets no compiled modulation, so the compiled loop asks
    it at each solve step: both loops walk its plan, bit for bit."""

    class Lowered(TrajectoryModulator):
        def modulation(self, t, out):
            tau = super().modulation(t, out)
            out[2] -= 0.02  # the trunk 2 cm lower
            return tau

        def sample(self, planner, t):
            tau = self.modulation(t, self._scratch)
            return planner.sample(tau, *from_modulation(self._scratch))

    assert TrajectoryModulator().compiled_modulation() is not None
    assert Lowered().compiled_modulation() is None
    patched = TrajectoryModulator()
    patched.planner_time = lambda t: 0.0
    assert patched.compiled_modulation() is None
    walks = [_walker(native_loop, 1, Lowered()) for native_loop in (True, False)]
    walks.append(_walker(True, 1, TrajectoryModulator()))
    for walker in walks:
        assert walker.advance(600)
    _assert_same(_digest(walks[0]), _digest(walks[1]))
    assert walks[0].trunk_height() < walks[2].trunk_height() - 0.01  # the override walked


def test_a_fatal_error_after_a_reference_solve_counts_as_in_the_python_loop(monkeypatch):
    """An arena just large enough for the first steps (21 KB): the compiled loop's second
    step is solved through the reference path, then ``mj_step2`` fails fatally. The status of
    that step is counted only once it ends, as the Python loop counts it: both walks stop on
    the same step with the same counts."""
    original = robot.scene_xml

    def scene(slope_deg, friction):
        xml = original(slope_deg, friction)
        head = xml.index(">", xml.index("<mujoco")) + 1
        return xml[:head] + '<size memory="21K"/>' + xml[head:]

    monkeypatch.setattr(robot, "scene_xml", scene)
    robot._compiled.cache_clear()
    try:
        walks = [
            _walker(native_loop, 1, planner=PlannerConfig(gait="wave", speed=0.2))
            for native_loop in (True, False)
        ]
    finally:
        robot._compiled.cache_clear()
    asked, inner = [], LoopWalker._native_solve

    def counted(self, *args):
        asked.append(inner(self, *args))
        return asked[-1]

    monkeypatch.setattr(LoopWalker, "_native_solve", counted)
    for walker in walks:
        assert not walker.advance(150)
        assert walker.stop_reason.startswith("mujoco_error:mj_stackAlloc: out of memory")
    assert asked[-1] == native.SOLVED_IN_PYTHON  # the native walk's last step
    assert walks[0].status_counts == walks[1].status_counts
    assert walks[0]._steps == walks[1]._steps
    assert walks[0].meter.accumulator[1] == walks[1].meter.accumulator[1]
