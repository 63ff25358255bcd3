import mujoco
import numpy as np
import pytest

from hexapod_env.model import robot
from hexapod_env.model.motors import DEFAULT_MOTORS


def test_model_compiles_with_table2_mass(flat_model):
    assert flat_model.nq == 25 and flat_model.nv == 24 and flat_model.nu == 18
    assert sum(flat_model.body_mass) == pytest.approx(319.9, abs=0.1)
    assert robot.GEOMETRY.total_mass == pytest.approx(319.9, abs=1e-9)


def test_names_resolve_in_canonical_order(flat_model):
    idx = robot.RobotIndex(flat_model)
    names = [mujoco.mj_id2name(flat_model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, 19)]
    assert tuple(names) == robot.JOINT_NAMES
    assert len(set(idx.foot_site)) == robot.N_LEGS


def test_home_footprint(home_data, flat_model):
    feet = home_data.site_xpos[robot.RobotIndex(flat_model).foot_site]
    length = np.ptp(feet[:, 0])
    width = np.ptp(feet[:, 1])
    # Table 2 geometry with thigh horizontal, shank vertical: foot radius 1.08 m from centre.
    assert length == pytest.approx(2 * 1.08 * np.cos(np.pi / 6), abs=1e-6)
    assert width == pytest.approx(2 * 1.08, abs=1e-6)
    assert abs(length - 1.9) < 0.05
    # The paper's 2.1 m width is 6 cm below what Table 2's links give (2.16 m); see
    # assets/elspider/README.md.
    assert abs(width - 2.1) < 0.07
    # Feet touch the ground (sphere centres one radius up) and the trunk is at home height.
    np.testing.assert_allclose(feet[:, 2], robot.GEOMETRY.foot_radius, atol=1e-9)
    assert home_data.qpos[2] == pytest.approx(0.525)


def test_xml_limits_match_python_constants(flat_model):
    lo, hi = robot.joint_limits()
    np.testing.assert_allclose(flat_model.jnt_range[1:, 0], lo, atol=1e-6)
    np.testing.assert_allclose(flat_model.jnt_range[1:, 1], hi, atol=1e-6)
    np.testing.assert_allclose(flat_model.actuator_ctrlrange[:, 1], DEFAULT_MOTORS.torque_limit)
    np.testing.assert_allclose(flat_model.actuator_ctrlrange[:, 0], -DEFAULT_MOTORS.torque_limit)


def test_random_torques_raise_no_warning(flat_model):
    rng = np.random.default_rng(0)
    data = mujoco.MjData(flat_model)
    data.qpos[:] = robot.home_qpos(flat_model)
    limit = DEFAULT_MOTORS.torque_limit
    for _ in range(1000):
        data.ctrl[:] = rng.uniform(-limit, limit)
        mujoco.mj_step(flat_model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("slope", [0.0, 10.0, 20.0, 30.0])
def test_slope_scene_feet_on_plane(slope):
    model = robot.load_model(slope, friction=0.6)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home_qpos(model, slope)
    mujoco.mj_forward(model, data)
    feet = data.site_xpos[robot.RobotIndex(model).foot_site]
    heights = feet @ robot.terrain_normal(slope)
    np.testing.assert_allclose(heights, robot.GEOMETRY.foot_radius, atol=1e-9)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert model.geom_friction[floor, 0] == pytest.approx(0.6)


@pytest.mark.parametrize("slope", [-1.0, 30.5, float("nan")])
def test_bad_slope_names_parameter(slope):
    with pytest.raises(ValueError, match="slope_deg"):
        robot.load_model(slope)


@pytest.mark.parametrize("friction", [0.0, -0.2, 3.0])
def test_bad_friction_names_parameter(friction):
    with pytest.raises(ValueError, match="friction"):
        robot.load_model(0.0, friction)


def test_unknown_leg_names_parameter():
    with pytest.raises(ValueError, match="leg"):
        robot.leg_index("XX")
    with pytest.raises(ValueError, match="leg"):
        robot.leg_indices(["LF", "LQ"])
    assert robot.leg_indices(["LF", "RH"]) == [0, 5]


@pytest.mark.parametrize("slope", [5.0, 20.0])
def test_floor_normal_matches_terrain_normal(slope):
    model = robot.load_model(slope)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    normal = data.geom_xmat[floor].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(normal, robot.terrain_normal(slope), atol=1e-12)


def test_feet_in_contact_flags_each_foot_touching_anything(flat_model, home_data):
    """RobotIndex.feet_in_contact: 1 for a foot geom in any contact (either side), as a
    search over MuJoCo's contact structs finds them; 0 for feet in the air."""
    index = robot.RobotIndex(flat_model)
    d = mujoco.MjData(flat_model)
    for lift, expected_on in ((-0.01, True), (1.0, False)):  # pressed into the floor, in the air
        d.qpos[:] = home_data.qpos
        d.qpos[2] += lift
        mujoco.mj_forward(flat_model, d)
        expected = np.zeros(robot.N_LEGS)
        for i in range(d.ncon):
            geoms = (d.contact[i].geom1, d.contact[i].geom2)
            for leg, geom in enumerate(index.foot_geom):
                if geom in geoms:
                    expected[leg] = 1.0
        assert np.array_equal(index.feet_in_contact(d), expected)
        assert bool(expected.all()) == expected_on
