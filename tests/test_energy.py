import numpy as np
import pytest

from hexapod_env.energy import (
    EnergyMeter,
    PowerModel,
    cost_of_transport,
    motor_power,
)
from hexapod_env.model.motors import DEFAULT_MOTORS, THIGH_MOTOR

P = THIGH_MOTOR  # K_T = K_V = 0.15, R = 0.2, N = 160, eta = 0.8
C = 0.15 / (0.15 * 0.8)  # 1.25
R = 0.2 / (0.15**2 * 0.8**2 * 160**2)  # 5.425347e-4 W/(N m)^2


def test_hand_computed_positive_work():
    # omega = 2 rad/s, tau = 100 N m: 1.25 * 200 + R * 1e4
    assert motor_power(2.0, 100.0, P) == pytest.approx(250.0 + R * 1e4, rel=1e-12)


def test_negative_work_is_lost_without_regeneration():
    assert motor_power(-2.0, 100.0, P) == pytest.approx(R * 1e4, rel=1e-12)
    assert motor_power(2.0, -100.0, P) == pytest.approx(R * 1e4, rel=1e-12)


def test_zero_velocity_is_pure_joule():
    assert motor_power(0.0, 540.0, P) == pytest.approx(R * 540.0**2, rel=1e-12)
    assert motor_power(0.0, 540.0, P) == pytest.approx(158.2, abs=0.1)


def test_regeneration_fraction():
    # kappa = 0.5: returns 0.5 * eta^2 of the negative electrical term
    expected = 0.5 * 0.8**2 * C * (-200.0) + R * 1e4
    assert motor_power(-2.0, 100.0, P, kappa=0.5) == pytest.approx(expected, rel=1e-12)
    assert motor_power(2.0, 100.0, P, kappa=0.5) == pytest.approx(250.0 + R * 1e4)


def test_vectorised_matches_scalar():
    rng = np.random.default_rng(3)
    model = PowerModel(DEFAULT_MOTORS, kappa=0.3)
    omega = rng.normal(size=(50, 18))
    tau = rng.normal(size=(50, 18)) * 300
    per_joint = model.joint_power(omega, tau)
    assert per_joint.shape == (50, 18)
    for row in range(3):
        for j, jt in enumerate(("coxa", "thigh", "shank") * 6):
            params = getattr(DEFAULT_MOTORS, jt)
            want = motor_power(omega[row, j], tau[row, j], params, 0.3)
            assert per_joint[row, j] == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(model.power(omega, tau), per_joint.sum(axis=1))


def test_meter_integrates_and_cot():
    meter = EnergyMeter(PowerModel())
    omega = np.zeros(18)
    tau = np.zeros(18)
    tau[1] = 540.0
    for _ in range(1000):
        meter.update(omega, tau, 1e-3)
    assert meter.energy == pytest.approx(R * 540.0**2, rel=1e-9)
    assert meter.average_power == pytest.approx(R * 540.0**2, rel=1e-9)
    assert cost_of_transport(100.0, 10.0, 2.0) == pytest.approx(100.0 / (10.0 * 9.81 * 2.0))
    assert cost_of_transport(100.0, 10.0, 0.0) == float("inf")


@pytest.mark.parametrize("kappa", [-0.1, 1.5, float("nan")])
def test_bad_kappa_names_parameter(kappa):
    with pytest.raises(ValueError, match="kappa"):
        PowerModel(kappa=kappa)


def test_single_state_power_is_bit_identical_to_the_array_sum():
    model = PowerModel(kappa=0.4)
    rng = np.random.default_rng(8)
    for _ in range(200):
        omega, tau = rng.normal(size=18) * 2.0, rng.normal(size=18) * 500.0
        assert model.power(omega, tau) == model.joint_power(omega, tau).sum()


def test_meter_compiled_and_general_paths_agree_bit_for_bit():
    rng = np.random.default_rng(3)
    fast, slow = EnergyMeter(PowerModel(kappa=0.3)), EnergyMeter(PowerModel(kappa=0.3))
    energy, peak = 0.0, 0.0
    for _ in range(200):
        omega, tau = rng.normal(0, 2, 18), rng.normal(0, 200, 18)
        p = fast.update(omega, tau, 1e-3)  # (18,) float64 arrays: the compiled path
        assert slow.update(omega.tolist(), tau.tolist(), 1e-3) == p  # lists: the general path
        energy += p * 1e-3
        peak = max(peak, p)
    assert fast.energy == slow.energy == energy  # same sums in the same order
    assert fast.peak_power == slow.peak_power == peak
    assert fast.time == pytest.approx(0.2) and fast.last_power == p
    fast.update(np.full(18, np.nan), np.zeros(18), 1e-3)
    assert fast.peak_power == peak and np.isnan(fast.last_power)  # NaN never becomes the peak
    fast.reset()
    assert fast.energy == fast.time == fast.peak_power == 0.0 and fast.average_power == 0.0
