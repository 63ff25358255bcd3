"""evaluate.py compare refuses bad input where it enters, before any episode runs or any
results folder is written, with a message naming the flag (review defects 1, 2, 3, 10, 17)."""

import pytest

from hexapod_env.rl import evaluate_cli as evaluate

CLI = [
    "compare",
    "--speeds",
    "0.1",
    "--slopes",
    "0",
    "--episodes",
    "1",
    "--controllers",
    "energy",
    "--max-steps",
    "1",
    "--no-progress",
]


def refused(tmp_path, *extra) -> str:
    """Run compare with ``extra`` flags; assert it stops with a message and writes nothing;
    return the message."""
    out = tmp_path / "out"
    argv = [*CLI, *extra, "--out", str(out)]
    with pytest.raises(SystemExit) as e:
        evaluate.main(argv)
    assert not out.exists()
    assert isinstance(e.value.code, str)
    return e.value.code


@pytest.mark.parametrize(
    ("flag", "value"),
    [("--speeds", "-0.1"), ("--speeds", "0"), ("--speeds", "nan"), ("--speeds", "5")]
    + [("--slopes", "45"), ("--slopes", "nan"), ("--slopes", "-1")],
)
def test_grid_outside_the_envs_range_is_refused(tmp_path, flag, value):
    msg = refused(tmp_path, flag, value)
    assert msg.startswith(f"error: {flag}:") and "within [" in msg


def test_a_foreign_env_id_is_refused(tmp_path):
    msg = refused(tmp_path, "--env", "CartPole-v1")
    assert "--env" in msg and "hexapod_env/" in msg


def test_an_unknown_video_agent_is_refused(tmp_path):
    msg = refused(tmp_path, "--video", "nobody")
    assert "--video" in msg and "nobody" in msg and "baseline:energy" in msg


@pytest.mark.parametrize("n", ["0", str(evaluate.MAX_EPISODES + 1), "100000000"])
def test_episodes_outside_its_documented_bound_are_refused(tmp_path, n):
    msg = refused(tmp_path, "--episodes", n)
    assert f"--episodes must be within [1, {evaluate.MAX_EPISODES}]" in msg
