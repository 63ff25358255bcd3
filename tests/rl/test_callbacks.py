"""Training callbacks: episode metrics averaged until the logger writes them."""

import math
from types import SimpleNamespace

import pytest
from stable_baselines3.common.logger import Logger

from hexapod_env.energy import STANDARD_GRAVITY
from hexapod_env.rl.callbacks import MASS, EnergyMetricsCallback


def step(cb, infos, dones):
    cb.locals = {"infos": infos, "dones": dones}
    assert cb._on_step()


def info(energy=0.0, distance=0.0, duration=1.0, speed=0.1, fell=False, failures=0):
    return {
        "episode_energy": energy,
        "episode_distance": distance,
        "duration": duration,
        "speed": speed,
        "commanded_speed": 0.1,
        "termination_reason": "fall" if fell else "",
        "solver_failures": failures,
    }


def test_metrics_are_means_over_the_episodes_since_the_last_dump():
    cb = EnergyMetricsCallback()
    log = Logger(folder=None, output_formats=[])
    cb.model = SimpleNamespace(logger=log)  # what the callback reads of the algorithm
    # Env 0 ends an episode of two steps; env 1 one of one step, with a fall.
    step(cb, [info(duration=1.0, speed=0.12), info(1000.0, 1.0, 2.0, 0.1, True, 3)], [False, True])
    step(cb, [info(500.0, 2.0, 1.0, 0.1, failures=1), info()], [True, False])
    assert log.name_to_value["episode/count"] == 2
    assert log.name_to_value["episode/energy_J"] == pytest.approx(750.0)
    assert log.name_to_value["episode/fall"] == pytest.approx(0.5)
    assert log.name_to_value["episode/solver_failures"] == pytest.approx(2.0)
    assert log.name_to_value["episode/average_power_W"] == pytest.approx((500.0 + 250.0) / 2)
    assert log.name_to_value["episode/speed_error"] == pytest.approx((0.01 + 0.0) / 2)
    cots = [1000.0 / (MASS * STANDARD_GRAVITY * 1.0), 500.0 / (MASS * STANDARD_GRAVITY * 2.0)]
    assert log.name_to_value["episode/cot"] == pytest.approx(sum(cots) / 2)
    log.dump(0)  # a new mean starts after every write
    step(cb, [info(300.0, 0.0), info(200.0, 1.0)], [True, True])
    assert log.name_to_value["episode/count"] == 2
    assert log.name_to_value["episode/no_progress"] == pytest.approx(0.5)
    # The episode without progress stays out of the CoT mean instead of making it inf.
    assert log.name_to_value["episode/cot"] == pytest.approx(200.0 / (MASS * STANDARD_GRAVITY))
    assert math.isfinite(log.name_to_value["episode/energy_J"])
