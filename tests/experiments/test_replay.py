"""The kinematic replay of the numerical study (Table 3) with the paper's ideal drives."""

import numpy as np
import pytest

from hexapod_env.control import EnergyQP, ForceLimits
from hexapod_env.experiments.replay import replay
from hexapod_env.model.motors import DEFAULT_MOTORS, IDEAL_MOTORS
from hexapod_env.planner import PlannerConfig


@pytest.mark.parametrize(
    "config, quasi_static",
    [
        (PlannerConfig(speed=0.3, slope_deg=5.0), True),
        (PlannerConfig(speed=0.1, body_motion="continuous"), False),
    ],
    ids=["0.3m/s-5deg-quasi-static", "0.1m/s-continuous-dynamic"],
)
def test_ideal_motor_replays_solve_every_step(config, quasi_static):
    """Issue 20: with R = 0 the energy QP's Hessian is only its Joule floor; at 1e-8 DAQP
    failed on feasible problems here (2 and 8 fallbacks; a conic solver solves them all)."""
    res = replay(config, "energy", 6, IDEAL_MOTORS, quasi_static=quasi_static)
    assert set(res.solver_status) == {"solved"}, res.solver_status


@pytest.mark.parametrize("bad", [0.0, -1e-6, 1.0, float("nan"), "1e-6", True])
def test_min_joule_out_of_range_names_the_parameter(bad):
    with pytest.raises(ValueError, match="min_joule"):
        EnergyQP(min_joule=bad)


def test_controller_options_reach_the_controller():
    """A floor far above the old default changes the ideal-motor optimum (the sweep of
    benchmarks/min_joule_sweep.py measures by how much)."""
    cfg = PlannerConfig(speed=0.3)
    low = replay(cfg, "energy", 2, IDEAL_MOTORS, quasi_static=True)
    high = replay(
        cfg, "energy", 2, IDEAL_MOTORS, quasi_static=True, controller_options={"min_joule": 1e-3}
    )
    assert high.average_power > low.average_power * 1.01


def test_friction_frame_world_bounds_world_tangential_forces():
    """Issue 20, point 5: ``friction_frame="world"`` writes the pyramid (eqs. 34-36) with world
    z as the normal; the default is the terrain frame, and on flat ground both are one."""
    slope = PlannerConfig(speed=0.3, slope_deg=20.0)
    args = ("energy", 1, IDEAL_MOTORS)
    terrain = replay(slope, *args, quasi_static=True, dt=0.01)
    default = replay(slope, *args, quasi_static=True, dt=0.01, friction_frame="terrain")
    world = replay(slope, *args, quasi_static=True, dt=0.01, friction_frame="world")
    assert np.array_equal(terrain.forces, default.forces)
    loaded = world.stance & (world.forces[..., 2] > 1.0)
    f = world.forces[loaded]
    assert np.all(np.abs(f[:, :2]) <= ForceLimits().friction * f[:, 2:] + 1e-6)
    assert np.all(f[:, 2] >= ForceLimits().normal_min - 1e-6)
    assert not np.allclose(world.forces, terrain.forces)
    flat = PlannerConfig(speed=0.3)
    a = replay(flat, *args, quasi_static=True, dt=0.01)
    b = replay(flat, *args, quasi_static=True, dt=0.01, friction_frame="world")
    assert np.allclose(a.forces, b.forces)
    with pytest.raises(ValueError, match="friction_frame"):
        replay(flat, *args, dt=0.01, friction_frame="slope")


def test_meter_motors_meters_apart_from_the_controller():
    """Issue 20, point 6: ``meter_motors`` meters the power with other drives than the QP's
    objective uses; the forces stay the controller's, None (the default) meters with its own."""
    cfg = PlannerConfig(speed=0.3)
    ideal = replay(cfg, "energy", 1, IDEAL_MOTORS, quasi_static=True, dt=0.01)
    same = replay(
        cfg, "energy", 1, IDEAL_MOTORS, quasi_static=True, dt=0.01, meter_motors=IDEAL_MOTORS
    )
    lossy = replay(
        cfg, "energy", 1, IDEAL_MOTORS, quasi_static=True, dt=0.01, meter_motors=DEFAULT_MOTORS
    )
    own = replay(cfg, "energy", 1, DEFAULT_MOTORS, quasi_static=True, dt=0.01)
    assert same.average_power == ideal.average_power
    assert np.array_equal(lossy.forces, ideal.forces)
    # Copper loss counted: more power than ideal, and more than the QP that weighs it (own).
    assert lossy.average_power > own.average_power > ideal.average_power
    with pytest.raises(TypeError, match="meter_motors"):
        replay(cfg, "energy", 1, dt=0.01, meter_motors="default")
