"""Grid runners: results in job order, failures reported without stopping the grid."""

from __future__ import annotations

import pytest

from hexapod_env.experiments.runners import LocalRunner, RayRunner, make_runner


def _square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_local_runner_keeps_order_and_reports_failures(workers):
    seen = {}
    with LocalRunner(workers) as runner:
        results, failures = runner.map(
            _square_or_fail, list(range(6)), progress=False, on_result=seen.__setitem__
        )
    assert results == [0, 1, 4, None, 16, 25]
    assert seen == {0: 0, 1: 1, 2: 4, 4: 16, 5: 25}
    assert [f.index for f in failures] == [3]
    assert "three is not allowed" in failures[0].error and failures[0].item == "3"


def test_bad_runner_arguments():
    with pytest.raises(ValueError, match="workers"):
        LocalRunner(0)
    with pytest.raises(ValueError, match="workers"):
        RayRunner(workers=0)
    with pytest.raises(ValueError, match="max_retries"):
        RayRunner(max_retries=-1)


def test_ray_runner_must_be_opened():
    with pytest.raises(RuntimeError, match="with RayRunner"):
        RayRunner().map(_square_or_fail, [1], progress=False)


def test_make_runner_picks_ray_only_when_asked():
    assert isinstance(make_runner(False, None, 2), LocalRunner)
    assert isinstance(make_runner(True, None, 2), RayRunner)
    assert make_runner(False, "auto", 1).address == "auto"


def _exit_on_two(x: int) -> int:
    import os

    if x == 2:
        os._exit(3)  # a native crash: the worker process vanishes
    return x


def test_a_dead_pool_worker_fails_its_jobs_instead_of_hanging():
    with LocalRunner(2) as runner:
        results, failures = runner.map(_exit_on_two, list(range(4)), progress=False)
    assert 2 in [f.index for f in failures]
    assert all("worker process died" in f.error for f in failures)
    assert all(results[i] == i for i in range(4) if i not in [f.index for f in failures])
