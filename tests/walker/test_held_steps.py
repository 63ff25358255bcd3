"""Held steps in one compiled call: the same walk as Python stepping, bit for bit."""

import mujoco
import numpy as np
import pytest

from hexapod_env.jit import kernel
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig, held_steps


@kernel
def _step_by_address(address, model_ptr, data_ptr, n):
    for _ in range(n):
        held_steps.call_void(address, (model_ptr, data_ptr))


def test_mj_step_by_address_is_mujocos_own():
    assert held_steps.AVAILABLE  # numba and MuJoCo's library are both installed for the tests
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    walker.step()
    model = walker.model
    a, b = mujoco.MjData(model), mujoco.MjData(model)
    for d in (a, b):
        d.qpos[:], d.qvel[:], d.ctrl[:] = walker.data.qpos, walker.data.qvel, walker.data.ctrl
    _step_by_address(held_steps.MJ_STEP, model._address, a._address, 50)
    for _ in range(50):
        mujoco.mj_step(model, b)
    assert a.time == b.time == pytest.approx(0.05)
    np.testing.assert_array_equal(a.qpos, b.qpos)
    np.testing.assert_array_equal(a.qvel, b.qvel)


def _walk_held(compiled: bool, n_steps: int) -> Walker:
    config = WalkerConfig(qp_every=4, record=False, compiled_held=compiled)
    walker = Walker(PlannerConfig(speed=0.3), config)
    if compiled:
        walker.advance(n_steps)
    else:
        for _ in range(n_steps):
            walker.step()
    return walker


def test_compiled_held_steps_walk_bit_identically_to_python_steps():
    fast, slow = _walk_held(True, 1500), _walk_held(False, 1500)  # through a stance change
    assert fast._compiled_held and not slow._compiled_held
    assert fast.status_counts["held"] > 1000
    assert fast.status_counts == slow.status_counts
    for name in ("qpos", "qvel", "ctrl", "actuator_force"):
        np.testing.assert_array_equal(getattr(fast.data, name), getattr(slow.data, name))
    assert fast.time == slow.time
    np.testing.assert_array_equal(fast.meter.accumulator, slow.meter.accumulator)
    assert (fast.max_slip, fast.max_tracking_error) == (slow.max_slip, slow.max_tracking_error)


@pytest.mark.parametrize(
    "spoil, reason",
    [
        (lambda d: d.warning[4].__setattr__("number", 1), "mujoco_warning:mjWARN_BADQVEL"),
        (lambda d: d.qpos.__setitem__(2, 0.05), "fall"),
    ],
)
def test_a_stop_inside_compiled_held_steps_ends_the_run_there(spoil, reason):
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(qp_every=4, record=False))
    walker.advance(8)  # two whole blocks; the next step solves
    walker.step()
    spoil(walker.data)
    assert not walker.advance(3)
    assert walker.stop_reason == reason
    assert walker.status_counts == {"solved": 3, "held": 7}  # stopped on its first held step
    assert not walker.advance(5) and walker.time == pytest.approx(0.010)
