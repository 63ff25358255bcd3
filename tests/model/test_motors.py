import dataclasses

import pytest

from hexapod_env.model.motors import DEFAULT_MOTORS, THIGH_MOTOR, MotorParams


def test_coefficients_from_constants():
    p = THIGH_MOTOR
    assert p.mech_coeff == pytest.approx(p.k_v / (p.k_t * p.efficiency))
    assert p.joule_coeff == pytest.approx(
        p.resistance / (p.k_t**2 * p.efficiency**2 * p.gear_ratio**2)
    )


def test_drives_sized_for_a_tripod():
    # A tripod stance foot carries ~1080 N at 0.5 m from the thigh joint: ~540 N·m.
    assert THIGH_MOTOR.torque_limit >= 540.0
    # Motor-side current at that torque stays within what a frameless torque motor's peak allows.
    current = 540.0 / (THIGH_MOTOR.k_t * THIGH_MOTOR.gear_ratio * THIGH_MOTOR.efficiency)
    assert current < 60.0
    assert DEFAULT_MOTORS.torque_limit.shape == (18,)


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_t", -0.1),
        ("k_v", 0.0),
        ("resistance", -1.0),
        ("gear_ratio", -5.0),
        ("efficiency", 1.2),
        ("efficiency", 0.0),
        ("torque_limit", float("nan")),
    ],
)
def test_bad_constants_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(THIGH_MOTOR, **{field: value})


def test_scaled_copy():
    doubled = DEFAULT_MOTORS.scaled(resistance=2.0)
    assert doubled.thigh.resistance == pytest.approx(2 * THIGH_MOTOR.resistance)
    assert isinstance(doubled.coxa, MotorParams)
