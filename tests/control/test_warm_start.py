"""The control layer's door for the walker's fast step (:class:`WarmStart`), and public APIs
that speak only their layer's language (issue 19)."""

import numpy as np
import pytest
from conftest import replay_states

from hexapod_env.control import Controller, EnergyQP, PDController, PseudoInverse, TorqueQP
from hexapod_env.control.fast import WarmStart
from hexapod_env.control.qp import DaqpBackend, OsqpBackend
from hexapod_env.control.qp_controller import QPController
from hexapod_env.model import robot
from hexapod_env.planner import Planner

FAST_PATH_NAMES = (
    "warm_call",
    "accept_warm",
    "warm_info",
    "warm_objective",
    "commit",
    "keep",
    "warm_side",
    "plain_phase",
    "phase_arrays",
)
"""The fast path's vocabulary that once leaked into the layers' public classes."""


PUBLIC_CLASSES = (Controller, QPController, EnergyQP, TorqueQP, PseudoInverse)
PUBLIC_CLASSES += (DaqpBackend, OsqpBackend, Planner)


@pytest.mark.parametrize("cls", PUBLIC_CLASSES)
def test_public_classes_speak_their_layers_language(cls):
    leaked = [name for name in FAST_PATH_NAMES if hasattr(cls, name)]
    assert not leaked, f"{cls.__name__} exposes the fast path's {leaked}"


@pytest.mark.parametrize(
    "make, available",
    [
        (EnergyQP, True),
        (TorqueQP, True),
        (lambda: EnergyQP(solver="osqp"), False),
        (PseudoInverse, False),
        (PDController, False),
    ],
)
def test_warm_start_exists_only_for_controllers_with_a_compiled_warm_step(make, available):
    controller = make()
    assert WarmStart.available(controller) is available
    if available:
        assert WarmStart(controller).controller is controller
    else:
        with pytest.raises(TypeError, match="controller must be a QPController on the DAQP"):
            WarmStart(controller)


@pytest.mark.parametrize("cls", [EnergyQP, TorqueQP])
def test_warm_start_reads_and_records_the_controllers_warm_state(cls):
    """No call before the controller has solved a stance set; afterwards the set's QP with the
    backend's active set as the guess. A step accepted through the door counts as a warm hit
    and its torque is what the controller holds when a later state is not finite."""
    (dyn, qpos, qvel, target), later = replay_states(2)
    controller = cls()
    warm = WarmStart(controller)
    assert warm.call(target.stance) is None
    first = controller.compute(dyn, qpos, qvel, target)
    assert first.info.status == "solved"
    call = warm.call(target.stance)
    assert call is not None and call.key == (target.stance, False)
    guess = warm.guess(call.key)
    assert guess is not None and guess.shape == call.side.shape
    np.testing.assert_array_equal(guess, call.side)

    hits = controller.backend.warm_hits
    tau = np.linspace(-5.0, 5.0, robot.N_JOINTS)
    warm.accept(call.key, guess.copy(), tau)
    assert controller.backend.warm_hits == hits + 1
    held = controller.compute(later[0], np.full_like(qpos, np.nan), later[2], later[3])
    assert held.info.status == "fallback_hold"
    np.testing.assert_array_equal(held.tau, tau)

    counts = np.zeros(len(call.qp.row_kinds), dtype=np.int64)
    out = warm.output(
        call.qp, 12.5, counts, 2.0 * tau, np.zeros(robot.N_JOINTS), np.ones((6, 3)), 1e-4
    )
    assert out.info.status == "solved" and out.info.predicted_power == 12.5
    assert out.info.solve_time == 1e-4
    np.testing.assert_array_equal(out.forces, np.ones((6, 3)))
    held = controller.compute(later[0], np.full_like(qpos, np.nan), later[2], later[3])
    np.testing.assert_array_equal(held.tau, 2.0 * tau)


def test_mujoco_dynamics_keeps_the_kernel_inputs_private(flat_model):
    """:class:`MujocoDynamics` shows M, h and J_c (``compute``); the index arrays a compiled
    caller needs come from :func:`jacobian_inputs`, and give ``compute``'s J_c."""
    import mujoco

    from hexapod_env.dynamics import MujocoDynamics, foot_jacobians, jacobian_inputs

    dynamics = MujocoDynamics(flat_model)
    instance_names = [n for n in vars(dynamics) if not n.startswith("_")]
    assert not [n for n in ("stance_arrays", "chains", "roots") if hasattr(dynamics, n)]
    assert sorted(instance_names) == ["index", "model"]
    data = mujoco.MjData(flat_model)
    mujoco.mj_forward(flat_model, data)
    stance = (0, 2, 4)
    jc = np.empty((9, flat_model.nv))
    sites, legs, chains, roots = jacobian_inputs(dynamics, stance)
    foot_jacobians(data.cdof, data.subtree_com, data.site_xpos, sites, legs, chains, roots, jc)
    np.testing.assert_array_equal(jc, dynamics.compute(data, stance).Jc)
    chains[:] = 0  # copies: the caller cannot change the dynamics through them
    np.testing.assert_array_equal(jc, dynamics.compute(data, stance).Jc)
    with pytest.raises(ValueError, match="stance must hold leg indices"):
        jacobian_inputs(dynamics, (0, 7))
