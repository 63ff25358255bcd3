"""hexapod_env.rl.evaluation_report: the comparison against the energy-QP baseline."""

import math

import pytest

from hexapod_env.rl.evaluation_report import paired_change_ci, target_rows


def row(agent, cot, speed_achieved, falls=0, speed=0.1, slope=0.0):
    return {
        "agent": agent,
        "speed": speed,
        "slope": slope,
        "cot": cot,
        "achieved_speed": speed_achieved,
        "falls": falls,
    }


def test_target_rows_measure_each_agent_against_the_baseline_and_tuned_constant():
    summary = [
        row("baseline:energy", 1.0, 0.1),
        row("tuned_constant", 0.9, 0.1),
        row("policy", 0.79, 0.0951),  # −21 %, −4.9 %: meets the target
        row("baseline:energy", 2.0, 0.2, speed=0.2),
        row("policy", 1.5, 0.2, speed=0.2),  # −25 % but one fall
        row("policy", 0.5, 0.18, speed=0.3),  # no baseline in this setting: left out
    ]
    summary[4]["falls"] = 1
    rows = {(r["agent"], r["speed"]): r for r in target_rows(summary)}
    assert set(rows) == {("tuned_constant", 0.1), ("policy", 0.1), ("policy", 0.2)}
    p = rows[("policy", 0.1)]
    assert p["cot_change_pct"] == pytest.approx(-21.0)
    assert p["speed_error_pct"] == pytest.approx(-4.9)
    assert p["vs_tuned_pct"] == pytest.approx(100 * (0.79 - 0.9) / 0.9)
    assert p["meets_target"] is True
    assert rows[("policy", 0.2)]["meets_target"] is False  # the fall
    assert rows[("policy", 0.2)]["vs_tuned_pct"] is None  # no tuned constant there
    assert rows[("tuned_constant", 0.1)]["meets_target"] is False  # only −10 %


def test_target_rows_with_speed_error_or_infinite_cot_fail_the_target():
    summary = [
        row("baseline:energy", 1.0, 0.1),
        row("slow", 0.5, 0.094),  # −6 % speed
        row("stuck", math.inf, 0.0),
    ]
    rows = {r["agent"]: r for r in target_rows(summary)}
    assert rows["slow"]["meets_target"] is False and rows["slow"]["cot_change_pct"] == -50.0
    assert rows["stuck"]["cot_change_pct"] is None and rows["stuck"]["meets_target"] is False


def test_the_change_against_the_tuned_constant_gets_a_paired_confidence_interval():
    def episode(agent, e, cot):
        return {"agent": agent, "speed": 0.1, "slope": 0.0, "episode": e, "cot": cot}

    tuned = [1.0, 1.2, 0.8, 1.0]
    offsets = [0.05, 0.03, 0.07, 0.05]  # paired differences: mean 0.05, sd 0.01633
    rows = [episode("tuned_constant", e, c) for e, c in enumerate(tuned)]
    rows += [
        episode("policy", e, c + d) for e, (c, d) in enumerate(zip(tuned, offsets, strict=True))
    ]
    rows.append(episode("policy", 9, 5.0))  # no tuned episode on seed 9: unpaired, left out
    lo, hi = paired_change_ci(rows, "policy", "tuned_constant", 0.1, 0.0)
    half = 3.182446 * 0.0163299 / 2.0  # t(0.975, 3) sd / sqrt(4)
    assert (lo, hi) == pytest.approx((100 * (0.05 - half), 100 * (0.05 + half)), rel=1e-5)
    # The unpaired spread of the CoTs themselves (±0.2) would give a far wider interval.
    assert hi - lo < 10.0
    assert paired_change_ci(rows[:1] + rows[4:5], "policy", "tuned_constant", 0.1, 0.0) is None
    summary = [
        row("baseline:energy", 1.0, 0.1),
        row("tuned_constant", 1.0, 0.1),
        row("policy", 1.05, 0.1),
    ]
    (policy,) = [r for r in target_rows(summary, rows=rows) if r["agent"] == "policy"]
    assert policy["vs_tuned_ci_pct"] == pytest.approx((lo, hi))
    assert all(r["vs_tuned_ci_pct"] is None for r in target_rows(summary))  # without rows


def test_a_reference_that_missed_its_speed_meets_no_target(tmp_path):
    """Issue 21 point 12: at 0.35 m/s the energy-QP baseline walks 44 % slow; a policy that
    halves its CoT on speed is not "meeting the target" against it, and summary.md shows the
    reference's own speed error."""
    from hexapod_env.rl.evaluation_report import summarise, write_outputs

    def episode(agent, speed, cot, achieved):
        return {
            "agent": agent,
            "speed": speed,
            "slope": 0.0,
            "episode": 0,
            "cot": cot,
            "average_power_W": 100.0,
            "achieved_speed": achieved,
            "fell": False,
            "solver_failures": 0,
            "mean_action": [0.0],
            "power_trace": {"time": [1.0], "power": [100.0]},
        }

    rows = [
        episode("baseline:energy", 0.35, 1.0, 0.196),  # −44 %
        episode("policy", 0.35, 0.5, 0.35),
        episode("baseline:energy", 0.1, 1.0, 0.1),
        episode("policy", 0.1, 0.5, 0.1),
    ]
    summary = summarise(rows)
    targets = {r["speed"]: r for r in target_rows(summary)}
    assert targets[0.35]["reference_speed_error_pct"] == pytest.approx(-44.0)
    assert targets[0.35]["cot_change_pct"] == pytest.approx(-50.0)
    assert targets[0.35]["meets_target"] is False and not targets[0.35]["reference_on_speed"]
    assert targets[0.1]["meets_target"] is True and targets[0.1]["reference_on_speed"]
    write_outputs(tmp_path, "hexapod_env/ElSpiderGait-v1", rows, summary)
    lines = (tmp_path / "summary.md").read_text().splitlines()
    header = next(line for line in lines if line.startswith("| agent | speed | slope | cot |"))
    assert "| reference speed error |" in header
    (row,) = [line for line in lines if line.startswith("| policy | 0.35 | 0 | 0.5 |")]
    assert "| -44.0 % |" in row and row.endswith("| no (reference off speed) |")
    (ok,) = [line for line in lines if line.startswith("| policy | 0.1 | 0 | 0.5 |")]
    assert ok.endswith("| yes |")


def test_the_scheduled_constant_gets_its_own_column_where_it_ran(tmp_path):
    from hexapod_env.rl.evaluation_report import summarise, write_outputs

    def episode(agent, e, cot, commanded=0.1):
        return {
            "agent": agent, "speed": 0.1, "slope": 0.0, "episode": e, "cot": cot,
            "achieved_speed": 0.1, "commanded_speed": commanded, "fell": False,
            "solver_failures": 0, "average_power_W": 1.0, "mean_action": [0.0],
            "power_trace": {"time": [1.0], "power": [1.0]},
        }  # fmt: skip

    rows = [episode("baseline:energy", e, 1.0) for e in range(3)]
    rows += [episode("scheduled_constant", e, c) for e, c in enumerate([0.8, 0.9, 0.7])]
    rows += [episode("policy", e, c) for e, c in enumerate([0.7, 0.8, 0.6])]
    summary = summarise(rows)
    targets = {r["agent"]: r for r in target_rows(summary, rows=rows)}
    assert targets["policy"]["vs_scheduled_pct"] == pytest.approx(-12.5)
    lo, hi = targets["policy"]["vs_scheduled_ci_pct"]
    assert lo == pytest.approx(-12.5) and hi == pytest.approx(-12.5)  # every pair differs by 0.1
    assert targets["scheduled_constant"]["vs_scheduled_pct"] is None
    assert targets["policy"]["vs_tuned_pct"] is None  # no tuned constant ran
    write_outputs(tmp_path, "env", rows, summary)
    md = (tmp_path / "summary.md").read_text()
    assert "| vs scheduled constant |" in md and "-12.5 % [-12.5, -12.5]" in md
    write_outputs(tmp_path, "env", rows, summary[::2])
    assert "vs scheduled constant" not in (tmp_path / "summary.md").read_text()


def test_the_speed_error_is_against_the_mean_command_of_a_schedule():
    """With a schedule the setting's speed is only the initial command: the rows compare
    with the episodes' time-weighted mean command."""
    base, stepped = row("baseline:energy", 1.0, 0.15), row("policy", 0.7, 0.1425)
    base["commanded_speed"] = stepped["commanded_speed"] = 0.15
    (policy,) = target_rows([base, stepped])
    assert policy["speed_error_pct"] == pytest.approx(-5.0)
    assert policy["reference_speed_error_pct"] == pytest.approx(0.0)


def test_episodes_report_their_mean_command():
    """A held command comes back exactly (not rounded by the time weighting); a stepped one
    as the time-weighted mean of the steps' commands."""
    import numpy as np

    from hexapod_env.envs.commands import RandomSpeedSteps
    from hexapod_env.rl.episodes import Setting, ZeroAgent, run_episode

    held = run_episode("hexapod_env/ElSpiderGait-v1", ZeroAgent((6,)), Setting(0.13, 0.0), 0, {}, 3)
    assert held["commanded_speed"] == 0.13
    steps = RandomSpeedSteps(mean_hold=0.8, min_hold=0.5, speeds=(0.1, 0.3))
    kwargs = {"speed_schedule": steps}
    stepped = run_episode(
        "hexapod_env/ElSpiderGait-v1", ZeroAgent((6,)), Setting(0.1, 0.0), 1, kwargs, 6
    )
    assert 0.1 < stepped["commanded_speed"] < 0.3 and stepped["commanded_speed"] != 0.1
    assert np.isfinite(stepped["cot"])
