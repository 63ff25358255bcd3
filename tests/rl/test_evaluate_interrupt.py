"""evaluate.py stopped by Ctrl-C (SIGINT to its process group, as a terminal sends it): the
episodes that finished stay in episodes.jsonl, and it exits with 130 and one message, no
traceback from the main process or its pool workers. A real subprocess of a small grid."""

import json
import signal
import subprocess
import sys
from pathlib import Path

from conftest import interrupt_when

ROOT = Path(__file__).resolve().parents[2]


def default_ctrl_c() -> None:
    """In the child before it starts: SIGINT as a terminal's shell leaves it (a test run
    started in the background has it ignored, and Python then never raises
    KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_keeps_the_finished_episodes_and_exits_cleanly(tmp_path):
    out = tmp_path / "grid"
    cmd = [sys.executable, str(ROOT / "evaluate.py"), "compare"]
    cmd += ["--env", "hexapod_env/ElSpiderBody-v0", "--speeds", "0.1", "--slopes", "0"]
    cmd += ["--controllers", "energy", "--episodes", "200", "--max-steps", "2"]
    cmd += ["--env-kwargs", json.dumps({"qp_every": 4}), "--workers", "2", "--no-progress"]
    cmd += ["--out", str(out)]
    proc = subprocess.Popen(
        cmd,
        preexec_fn=default_ctrl_c,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job has
    )
    log = out / "episodes.jsonl"
    three = lambda: log.is_file() and len(log.read_text().splitlines()) >= 3  # noqa: E731
    err = interrupt_when(proc, three, "three episodes")
    assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert f"interrupted: SIGINT; the episodes that finished are in {log}" in err
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert 3 <= len(rows) < 200 and all(r["agent"] == "baseline:energy" for r in rows)


def test_an_interruption_before_any_episode_says_nothing_had_finished(tmp_path, capsys):
    from hexapod_env.rl.evaluate_cli import interrupted

    log = tmp_path / "episodes.jsonl"
    log.write_text("")  # opened for appending, no episode written yet
    assert interrupted(log, "the episodes that finished") == 130
    assert capsys.readouterr().err == "interrupted: SIGINT; nothing had finished yet\n"
    log.write_text('{"agent": "baseline:energy"}\n')
    interrupted(log, "the episodes that finished")
    assert f"the episodes that finished are in {log}" in capsys.readouterr().err
