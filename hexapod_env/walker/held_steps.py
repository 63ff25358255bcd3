"""The held physics steps between two optimiser solves, run in one compiled call.

With ``qp_every`` > 1 most physics steps only write the next precomputed control row, call
``mj_step``, meter the power (eq. 12) and check the state. In Python that is about a dozen
calls per step around MuJoCo's own work; here a run of such steps is one call of a numba
kernel that calls MuJoCo's ``mj_step`` in its C library (the function the Python bindings
wrap, found with ``ctypes``, called by address from compiled code on the bindings' own
``mjModel`` / ``mjData`` memory), so the result is bit-identical to stepping from Python.

:data:`AVAILABLE` is False where numba or MuJoCo's shared library cannot be loaded; the walker
then steps from Python as before.
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco

from hexapod_env import jit
from hexapod_env.energy import meter_step
from hexapod_env.jit import kernel
from hexapod_env.walker.config import state_check


def _library() -> ctypes.CDLL | None:
    """MuJoCo's C library as shipped with the Python bindings (None: not found)."""
    folder = os.path.dirname(mujoco.__file__)
    names = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
    names += sorted(glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    names += sorted(glob.glob(os.path.join(folder, "mujoco.dll")))
    for name in names:
        try:
            lib = ctypes.CDLL(name)
            lib.mj_step  # noqa: B018 - the library must export the step functions
        except (OSError, AttributeError):
            continue
        return lib
    return None


def mj_address(name: str) -> int | None:
    """Address of MuJoCo's C function ``name`` (None where numba or the library is absent)."""
    lib = _LIBRARY
    if lib is None:
        return None
    try:
        return ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
    except AttributeError:
        return None


_LIBRARY = _library() if jit.ENABLED else None
MJ_STEP = mj_address("mj_step")
"""Address of MuJoCo's ``void mj_step(const mjModel*, mjData*)`` [-]."""
AVAILABLE = MJ_STEP is not None
"""Whether held steps can run compiled (numba and MuJoCo's C library both loaded)."""

if jit.ENABLED:
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def call_void(typingctx, address, pointers):
        """Call the C function ``void f(void*, ...)`` at ``address`` with ``pointers``, a
        tuple of integer addresses (one per argument).

        Compiled code may call a C function by address at no cost; passing a ``ctypes``
        function object instead would cost about 3 µs of dispatch per kernel call.
        """
        if not isinstance(address, types.Integer) or not isinstance(pointers, types.UniTuple):
            return None
        if not isinstance(pointers.dtype, types.Integer):
            return None
        n = pointers.count

        def codegen(context, builder, signature, args):
            ptr = ir.IntType(8).as_pointer()
            fn = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [ptr] * n).as_pointer())
            values = cgutils.unpack_tuple(builder, args[1], n)
            builder.call(fn, [builder.inttoptr(v, ptr) for v in values])
            return context.get_dummy_value()

        return types.void(address, pointers), codegen

else:  # pragma: no cover - exercised only where numba is absent

    def call_void(address, pointers):
        """Without numba nothing calls C by address (:data:`AVAILABLE` is False)."""
        raise RuntimeError("calling MuJoCo's C functions by address needs numba")


@kernel
def held_steps(mj_step, model_ptr, data_ptr, block, checks, meter):
    """Run rows ``first .. first + count − 1`` of a block of held controls, stopping early.

    Each step, exactly as the walker's Python step: save the joint velocity, write the row's
    control, ``mj_step``, meter the power from the applied torque and the saved velocity,
    check the state.

    Args:
        mj_step: Address of MuJoCo's ``mj_step`` (:data:`MJ_STEP`).
        model_ptr, data_ptr: ``_address`` of the ``MjModel`` / ``MjData`` whose arrays are
            passed below.
        block: ``(controls (n, 18), first, count, ctrl, joint_qvel, qvel_before)``: the
            block's control rows and views into ``MjData`` (``ctrl``, ``qvel[6:]``) plus a
            scratch vector (18,).
        checks: ``(qpos, qvel, trunk_xmat, normal, fall_height, cos_tilt, warnings)``, the
            arguments of :func:`~hexapod_env.walker.config.state_check`.
        meter: ``(acc, c, r, regen, applied, dt)``: the energy meter's accumulator and power
            coefficients, ``actuator_force`` and the step [s] (:func:`energy.meter_step`).

    Returns:
        (steps run, state code of the last one): the run stops after the first step whose
        code is not 0.
    """
    controls, first, count, ctrl, joint_qvel, qvel_before = block
    qpos, qvel, xmat, normal, fall_height, cos_tilt, warnings = checks
    acc, c, r, regen, applied, dt = meter
    for i in range(count):
        for j in range(joint_qvel.shape[0]):
            qvel_before[j] = joint_qvel[j]
        row = controls[first + i]
        for j in range(ctrl.shape[0]):
            ctrl[j] = row[j]
        call_void(mj_step, (model_ptr, data_ptr))
        meter_step(acc, c, r, regen, qvel_before, applied, dt)
        code = state_check(qpos, qvel, xmat, normal, fall_height, cos_tilt, warnings)
        if code != 0:
            return i + 1, code
    return count, 0


__all__ = ["AVAILABLE", "MJ_STEP", "call_void", "held_steps", "mj_address"]
