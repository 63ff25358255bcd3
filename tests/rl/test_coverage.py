"""The coverage table remade from a results folder's targets.json
(``python -m hexapod_env.rl.coverage``)."""

import json

import pytest

from hexapod_env.rl.coverage import coverage_table, main


def row(agent, speed, slope, cot, error, meets=False, on_speed=True, falls=0):
    return {
        "agent": agent,
        "speed": speed,
        "slope": slope,
        "cot": cot,
        "reference_cot": 1.25,
        "cot_change_pct": 0.0,
        "speed_error_pct": error,
        "reference_speed_error_pct": 3.0 if on_speed else -24.0,
        "reference_on_speed": on_speed,
        "falls": falls,
        "meets_target": meets,
    }


ROWS = [
    row("policy", 0.1, 0.0, 0.557, 4.5, meets=True),
    row("policy", 0.1, 10.0, 0.825, 1.8),
    row("policy", 0.3, 0.0, 0.704, -4.1, on_speed=False),
    row("policy", 0.3, 10.0, float("inf"), -115.2, on_speed=False, falls=2),
    row("scheduled_constant", 0.2, 0.0, 0.532, 0.1),
]


def test_the_table_has_a_cell_per_setting_of_the_agent():
    lines = coverage_table(ROWS, "policy", "tripod")
    assert lines[0] == "| tripod, speed [m/s] | 0° | 10° |"
    assert (
        lines[2]
        == "| 0.1 | 0.557 (+4.5 %) · 1.25 (+3 %) · yes | 0.825 (+1.8 %) · 1.25 (+3 %) · no |"
    )
    assert lines[3].startswith("| 0.3 | 0.704 (-4.1 %) · 1.25 (-24 %) · no, QP off speed | ")
    assert lines[3].endswith("∞ (-115.2 %, 2 falls) · 1.25 (-24 %) · no, QP off speed |")
    assert len(lines) == 4  # 0.2 m/s is another agent's only


def test_a_setting_the_agent_did_not_run_is_a_dash():
    lines = coverage_table([*ROWS[:3]], "policy")
    assert lines[-1].endswith("| – |")


def test_an_unknown_agent_or_a_bad_folder_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"agent 'nobody' has no rows; the rows are of \['policy'"):
        coverage_table(ROWS, "nobody")
    with pytest.raises(SystemExit, match="no readable targets.json"):
        main([str(tmp_path)])
    (tmp_path / "targets.json").write_text(json.dumps([{"agent": "policy"}]))
    with pytest.raises(SystemExit, match="not a list of target rows"):
        main([str(tmp_path)])


def test_the_command_writes_the_table(tmp_path):
    (tmp_path / "targets.json").write_text(json.dumps(ROWS))
    out = tmp_path / "table.md"
    assert main([str(tmp_path), "--out", str(out)]) == 0
    text = out.read_text()
    assert "| 0.1 | 0.557 (+4.5 %)" in text and "Reference: `baseline:energy`" in text
