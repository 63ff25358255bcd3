import numpy as np
import pytest

from hexapod_env.control import make_controller
from hexapod_env.experiments.stand import stand


def test_pd_holds_home_height_for_5s():
    res = stand(make_controller("pd"), seconds=5.0)
    assert res.warnings == 0
    assert 0.525 - res.min_height < 0.02 and res.max_height - 0.525 < 0.02
    assert res.average_power > 0 and np.isfinite(res.energy)
    assert res.cot == float("inf")


def test_bad_duration():
    with pytest.raises(ValueError, match="seconds"):
        stand(make_controller("pd"), seconds=-1.0)


def test_unknown_controller():
    with pytest.raises(ValueError, match="controller"):
        make_controller("mpc")
