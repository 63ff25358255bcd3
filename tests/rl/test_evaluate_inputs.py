"""evaluate.py compare refuses bad input where it enters, before any episode runs or any
results folder is written, with a message naming the flag (review defects 1, 2, 3, 10, 17)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import TINY_COMPARE

from hexapod_env.rl import evaluate_cli as evaluate

ROOT = Path(__file__).resolve().parents[2]
"""The repository root."""
CLI = TINY_COMPARE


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


GAIT = "hexapod_env/ElSpiderGait-v1"
"""compare's default env: 6-D actions in [-1, 1]."""


def tuned_folder(tmp_path, text: str):
    folder = tmp_path / "earlier"
    folder.mkdir()
    (folder / "tuned_actions.json").write_text(text)
    return folder


def tuned_json(action) -> str:
    row = {"speed": 0.1, "slope": 0.0, "action": action}
    return json.dumps({"env_id": GAIT, "env_kwargs": {}, "settings": [row]})


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("nonsense", "is not JSON"),
        ("\x80\x81", "is not JSON"),
        ('{"env_kwargs": {}, "settings": []}', 'no "env_id"'),
        ("[1, 2]", 'no "env_id"'),
        (json.dumps({"env_id": GAIT, "env_kwargs": {}, "settings": 5}), '"settings" must be'),
        (json.dumps({"env_id": GAIT, "env_kwargs": {}, "settings": [{}]}), '"settings" must be'),
        (tuned_json([0.0, 0.0]), "has shape (2,), the env's actions (6,)"),
        (tuned_json([float("nan")] * 6), "must be finite and within the action box [-1, 1]"),
        (tuned_json([50.0] * 6), "must be finite and within the action box [-1, 1]"),
        # Strings and booleans are not numbers (float("0.3") took them before).
        (tuned_json(["0.3"] + [0.0] * 5), '"settings" must be'),
        (tuned_json([True] + [0.0] * 5), '"settings" must be'),
        (tuned_json("0.5"), '"settings" must be'),
        (tuned_json([0.0] * 6).replace('"speed": 0.1', '"speed": "0.1"'), '"settings" must be'),
    ],
)
def test_a_bad_tuned_constants_file_is_refused_naming_it(tmp_path, text, says):
    folder = tuned_folder(tmp_path, text)
    msg = refused(tmp_path, "--tuned-from", str(folder))
    assert msg.startswith(f"error: --tuned-from {folder}: {folder / 'tuned_actions.json'}")
    assert says in msg


def test_good_tuned_constants_are_still_used(tmp_path):
    folder = tuned_folder(tmp_path, tuned_json([0.5] * 6))
    out = tmp_path / "out"
    assert evaluate.main([*CLI, "--tuned-from", str(folder), "--out", str(out)]) == 0
    saved = json.loads((out / "tuned_actions.json").read_text())
    assert saved["settings"][0]["action"] == [0.5] * 6


def test_a_policy_for_other_actions_is_refused_before_the_baselines_run(tmp_path):
    gait_model = evaluate.PRETRAINED / "ElSpiderGait-v1" / "model.zip"
    msg = refused(tmp_path, "--env", "hexapod_env/ElSpiderBody-v0", "--model", str(gait_model))
    assert msg == f"error: model {gait_model} acts with shape (6,), the env (4,)"


def test_run_json_names_the_program_the_user_ran(tmp_path):
    """Run as the console script hexapod-evaluate (the file pip writes for it), run.json says
    so, not evaluate.py."""
    script = tmp_path / "hexapod-evaluate"
    script.write_text(
        "import sys\nfrom hexapod_env.rl.evaluate_cli import main\nsys.exit(main())\n"
    )
    out = tmp_path / "out"
    argv = [*CLI, "--env", "hexapod_env/ElSpiderBody-v0", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [sys.executable, str(script), *argv], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((out / "run.json").read_text())["command"] == ["hexapod-evaluate", *argv]


@pytest.mark.parametrize("n", ["0", str(evaluate.MAX_TUNE_SEEDS + 1)])
def test_tune_seeds_outside_its_bound_are_refused(tmp_path, n):
    msg = refused(tmp_path, "--tune", "3", "--tune-seeds", n)
    assert f"--tune-seeds must be within [1, {evaluate.MAX_TUNE_SEEDS}]" in msg


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (
            ["--env", "hexapod_env/ElSpiderCourse-v0", "--speeds", "0.175", "--slopes", "0", "10"],
            "the setting --speeds 0.175 --slopes 10: hexapod_env/ElSpiderCourse-v0 refuses "
            "it: slope_deg must be 0",
        ),
        (
            ["--env", "hexapod_env/ElSpiderCourse-v0", "--speeds", "0.2"]
            + ["--env-kwargs", '{"speed_schedule": true}'],  # draws from `speed`: a range
            "the setting --speeds 0.2 --slopes 0: hexapod_env/ElSpiderCourse-v0 refuses it: "
            "speed_schedule with",
        ),
    ],
)
def test_a_grid_the_env_refuses_is_refused_before_any_job(tmp_path, extra, says):
    """A grid value that every job of it would fail on is refused up front, naming it."""
    msg = refused(tmp_path, *extra)
    assert msg.startswith(f"error: {says}"), msg


@pytest.mark.parametrize("offset", ["-1", str(10**8 + 1)])
def test_a_seed_offset_outside_its_bound_is_refused(tmp_path, offset):
    assert refused(tmp_path, "--seed-offset", offset).startswith("--seed-offset must be within")


def test_a_seed_offset_walks_other_held_out_episodes(tmp_path):
    """Episode e walks seed 1,000,000 + offset + e, recorded in each row."""
    rows = {}
    for offset in (0, 7):
        out = tmp_path / f"o{offset}"
        cli = [*CLI, "--episodes", "2", "--seed-offset", str(offset), "--out", str(out)]
        assert evaluate.main(cli) == 0
        lines = (out / "episodes.jsonl").read_text().splitlines()
        baseline = [r for r in map(json.loads, lines) if r["agent"] == "baseline:energy"]
        rows[offset] = sorted((r["episode"], r["seed"], r["cot"]) for r in baseline)
    assert [s for _, s, _ in rows[0]] == [1_000_000, 1_000_001]
    assert [s for _, s, _ in rows[7]] == [1_000_007, 1_000_008]
    assert rows[0][0][2] != rows[7][0][2]  # another reset: another first step
