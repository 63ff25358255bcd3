"""The planner's compiled sampling (planner/sampling.py and the timing laws): the same bits as
its plain-Python definition."""

import copy
import pickle

import numpy as np
import pytest

from hexapod_env import jit
from hexapod_env.planner import Planner, PlannerConfig, blend, scurve, swing
from hexapod_env.planner.blend import blend_value
from hexapod_env.planner.scurve import SCurve, scurve_value
from hexapod_env.planner.swing import PROFILE_IDS, SwingTiming, swing_value


@pytest.fixture
def pure_python(monkeypatch):
    """The laws' plain-Python definitions, every helper they call included (a compiled
    function's ``py_func`` would still call its compiled helpers)."""
    # Compile first: numba resolves a kernel's helpers when it compiles it.
    scurve_value(1.0, SCurve(1.0)._knots, 0.5)
    blend_value(1.0, 0.5, 1.5, 0.5)
    swing_value(0.8, 0.2, 0, 0.1)
    for module, names in (
        (scurve, ("_first_half", "scurve_value")),
        (blend, ("_g", "blend_value")),
        (swing, ("quintic", "cycloid", "_law", "_scaled", "swing_value")),
    ):
        for name in names:
            monkeypatch.setattr(module, name, getattr(module, name).py_func)
    return scurve.scurve_value, blend.blend_value, swing.swing_value


def test_the_laws_are_compiled():
    assert jit.ENABLED  # numba is installed for the tests: the comparisons below are real
    assert hasattr(scurve_value, "py_func") and hasattr(swing_value, "py_func")


def _times(duration: float, n: int = 4000) -> list[float]:
    """Random times over and around [0, duration], plus the ends and the middle."""
    rng = np.random.default_rng(7)
    inside = rng.uniform(-0.05 * duration, 1.05 * duration, n).tolist()
    return inside + [0.0, duration, 0.5 * duration, -1e-300, duration * (1 + 1e-16)]


@pytest.mark.parametrize(("jerk", "accel"), [(0.1, 0.1), (0.25, 0.0), (0.05, 0.4)])
def test_the_compiled_s_curve_is_its_python_definition_bit_for_bit(pure_python, jerk, accel):
    curve = SCurve(1.37, jerk, accel)
    python = pure_python[0]
    for t in _times(curve.duration):
        assert scurve_value(curve.duration, curve._knots, t) == python(
            curve.duration, curve._knots, t
        )


@pytest.mark.parametrize(("start", "end"), [(1.0, 1.0), (0.0, 1.0), (0.7, 1.9), (1.0, 0.0)])
def test_the_compiled_rate_blend_is_its_python_definition_bit_for_bit(pure_python, start, end):
    python = pure_python[1]
    for t in _times(0.9):
        assert blend_value(0.9, start, end, t) == python(0.9, start, end, t)


@pytest.mark.parametrize("profile", sorted(PROFILE_IDS))
def test_the_compiled_swing_timing_is_its_python_definition_bit_for_bit(pure_python, profile):
    timing = SwingTiming(0.8, 0.2, profile)
    number, python = PROFILE_IDS[profile], pure_python[2]
    for tau in _times(timing.duration):
        assert swing_value(0.8, 0.2, number, tau) == python(0.8, 0.2, number, tau)


@pytest.mark.parametrize("body_motion", ["stop_and_go", "continuous"])
@pytest.mark.parametrize("profile", ["polynomial", "cycloid"])
def test_a_plain_sample_in_one_call_equals_the_timing_joints_and_world_calls(body_motion, profile):
    planner = Planner(PlannerConfig(speed=0.2, body_motion=body_motion, swing_profile=profile))
    plain = 0
    for t in np.linspace(0.0, 3 * planner.phase_duration, 301):
        k = planner._phase_index(t)
        planner.ensure_phase(k)
        kernel = planner._kernel(k)
        if not kernel.plain:
            continue
        plain += 1
        tau = t - planner._phases.starts[k]
        timing = kernel.timing(tau)
        joints, vectors = kernel.plain_sample(tau)
        assert np.array_equal(joints, kernel.plain_joints(timing))  # bit for bit
        world, rotation = kernel.world(timing)
        assert np.array_equal(vectors, world) and rotation is kernel.fixed_world_rotation
        sample = planner.sample(float(t))
        assert np.array_equal(sample.q, joints[0]) and np.array_equal(sample.qdd, joints[2])
        assert np.array_equal(sample.foot_velocities, vectors[11:17])
    assert plain > 200


@pytest.mark.parametrize("body_motion", ["stop_and_go", "continuous"])
def test_a_packed_phase_unpacks_to_its_kernel_arrays(body_motion):
    """PhaseKernel.packed holds the very arrays the sampling kernels read (views of one
    buffer), and phase_views gives them back inside a kernel, shapes and values alike; so in
    a copied or unpickled planner."""
    built = Planner(PlannerConfig(speed=0.2, body_motion=body_motion, step_height=0.1))
    for k in range(4):
        built.ensure_phase(k)
    for planner in (built, copy.deepcopy(built), pickle.loads(pickle.dumps(built))):
        for k in range(4):
            _check_packed(planner._kernel(k))


def _check_packed(kernel) -> None:
    """A phase kernel's arrays are views of its packed buffer, as phase_views gives them, and
    its plain sample reads that buffer."""
    from hexapod_env.planner.kernel import PHASE_ROWS, phase_views

    buffer, layout, swing = kernel.packed
    assert layout.shape == (len(PHASE_ROWS), 3) and swing is kernel.arrays[6]
    unpacked = phase_views(buffer, layout, swing)
    assert len(unpacked) == len(kernel.arrays) == len(PHASE_ROWS) + 1
    for mine, theirs in zip(unpacked, kernel.arrays, strict=True):
        assert mine.shape == theirs.shape and mine.dtype == theirs.dtype
        assert np.array_equal(mine, theirs)
        assert np.shares_memory(theirs, swing if theirs.dtype == bool else buffer)
    if kernel.plain:  # a change in the buffer moves the sample
        assert all(np.shares_memory(a, buffer) for a in kernel.sample_args if a.dtype != bool)
        joints, _ = kernel.plain_sample(0.3 * kernel.duration)
        buffer[layout[PHASE_ROWS.index("coef"), 0]] += 0.01  # leg 0's affine term A
        assert not np.array_equal(kernel.plain_sample(0.3 * kernel.duration)[0], joints)
