"""Results of an evaluation grid: per-setting summary, CSV, Markdown table and plots."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np


def summarise(rows: list[dict]) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["agent"], r["speed"], r["slope"]), []).append(r)
    out = []
    for (agent, speed, slope), rs in groups.items():
        cots = [r["cot"] for r in rs]  # one episode without forward progress makes it inf
        out.append(
            {
                "agent": agent,
                "speed": speed,
                "slope": slope,
                "episodes": len(rs),
                "cot": float(np.mean(cots)),
                "average_power_W": float(np.mean([r["average_power_W"] for r in rs])),
                "achieved_speed": float(np.mean([r["achieved_speed"] for r in rs])),
                "commanded_speed": float(np.mean([r.get("commanded_speed", speed) for r in rs])),
                "falls": int(sum(r["fell"] for r in rs)),
                "solver_failures": int(sum(r["solver_failures"] for r in rs)),
                "mean_action": np.mean([r["mean_action"] for r in rs], axis=0).round(3).tolist(),
                "params": {
                    k[len("param_") :]: float(np.mean([r[k] for r in rs]))
                    for k in rs[0]
                    if k.startswith("param_")
                },
            }
        )
    return out


REFERENCE = "baseline:energy"
"""The agent the others are measured against: the zero action over the energy QP."""
COT_CUT = 0.2
"""Issue 7's target: CoT at least this fraction below the reference [-]..."""
SPEED_TOLERANCE = 0.05
"""...with the average speed within this fraction of the command [-], and no falls. The
reference must itself be within this fraction of the command: a CoT cut against a reference
that walked at another speed compares two different tasks, and counts as no target met."""


CI_LEVEL = 0.95
"""Confidence level of the paired intervals on the change against the tuned and the
scheduled constant."""


def paired_change_ci(
    rows: list[dict], agent: str, other: str, speed: float, slope: float, level: float = CI_LEVEL
) -> tuple[float, float] | None:
    """Confidence interval [%] of ``agent``'s mean CoT change against ``other``'s in one
    setting, pairing episodes that ran on the same held-out seed (the same episode index).

    Student's t interval of the mean per-episode difference, over ``other``'s mean CoT on the
    same episodes (taken as exact): centred on the reported change where every episode of both
    is finite and paired. None with fewer than two finite pairs or a zero reference.
    """
    from scipy import stats

    def cots(name):
        return {
            r["episode"]: r["cot"]
            for r in rows
            if (r["agent"], r["speed"], r["slope"]) == (name, speed, slope)
        }

    a, b = cots(agent), cots(other)
    pairs = [(a[e], b[e]) for e in sorted(a.keys() & b.keys())]
    pairs = [(x, y) for x, y in pairs if math.isfinite(x) and math.isfinite(y)]
    if len(pairs) < 2:
        return None
    diff = np.array([x - y for x, y in pairs])
    base = float(np.mean([y for _, y in pairs]))
    if base == 0.0:
        return None
    t = stats.t.ppf(0.5 + level / 2, len(pairs) - 1)
    half, mean = float(t * diff.std(ddof=1) / math.sqrt(len(diff))), float(diff.mean())
    return 100.0 * (mean - half) / base, 100.0 * (mean + half) / base


def target_rows(
    summary: list[dict], reference: str = REFERENCE, rows: list[dict] | None = None
) -> list[dict]:
    """Every other agent against ``reference`` in each setting where both ran.

    Each row: agent, speed, slope, CoT, the reference's CoT, the CoT change [%], the speed
    error against the command [%], the reference's own speed error [%], falls, the CoT change
    against the tuned constant [%] (None without one) with, given the episode ``rows``, its
    paired :data:`CI_LEVEL` interval (:func:`paired_change_ci`; None otherwise), the same
    against the scheduled constant (``vs_scheduled_pct``, ``vs_scheduled_ci_pct``), and
    ``meets_target``: CoT at least :data:`COT_CUT` below the reference, both this agent's and
    the reference's speed within :data:`SPEED_TOLERANCE` of the command, no falls.
    """
    by_key = {(r["agent"], r["speed"], r["slope"]): r for r in summary}
    out = []
    for r in summary:
        ref = by_key.get((reference, r["speed"], r["slope"]))
        if r["agent"] == reference or ref is None:
            continue
        change = _change(r["cot"], ref["cot"])
        speed_error = _speed_error(r)
        reference_error = _speed_error(ref)
        meets = (
            change is not None
            and change <= -100.0 * COT_CUT
            and abs(speed_error) <= 100.0 * SPEED_TOLERANCE
            and abs(reference_error) <= 100.0 * SPEED_TOLERANCE
            and r["falls"] == 0
        )
        out.append(
            {
                "agent": r["agent"],
                "speed": r["speed"],
                "slope": r["slope"],
                "cot": r["cot"],
                "reference_cot": ref["cot"],
                "cot_change_pct": change,
                "speed_error_pct": speed_error,
                "reference_speed_error_pct": reference_error,
                "reference_on_speed": abs(reference_error) <= 100.0 * SPEED_TOLERANCE,
                "falls": r["falls"],
                **_against(r, "tuned_constant", "vs_tuned", by_key, rows),
                **_against(r, "scheduled_constant", "vs_scheduled", by_key, rows),
                "meets_target": bool(meets),
            }
        )
    return out


def _against(r: dict, other: str, prefix: str, by_key: dict, rows) -> dict:
    """``<prefix>_pct``: summary row ``r``'s CoT change against agent ``other``'s in its
    setting, and ``<prefix>_ci_pct``: its paired interval given the episode ``rows``; both
    None where ``other`` did not run there (or is ``r``'s agent)."""
    base = by_key.get((other, r["speed"], r["slope"]))
    if base is None or r["agent"] == other:
        return {f"{prefix}_pct": None, f"{prefix}_ci_pct": None}
    ci = None
    if rows is not None:
        ci = paired_change_ci(rows, r["agent"], other, r["speed"], r["slope"])
    return {f"{prefix}_pct": _change(r["cot"], base["cot"]), f"{prefix}_ci_pct": ci}


def _speed_error(row: dict) -> float:
    """Achieved against commanded speed of a summary row [%]: against the episodes' mean
    command, which is the setting's speed unless a schedule steps it."""
    commanded = row.get("commanded_speed", row["speed"])
    return 100.0 * (row["achieved_speed"] - commanded) / commanded


def _change(value: float, reference: float) -> float | None:
    """Relative change [%], None where either side is not finite or the reference is 0."""
    if not (math.isfinite(value) and math.isfinite(reference)) or reference == 0.0:
        return None
    return 100.0 * (value - reference) / reference


def _target_lines(rows: list[dict], reference: str) -> list[str]:
    def pct(v):
        return "–" if v is None else f"{v:+.1f} %"

    def with_ci(v, ci):
        return pct(v) if ci is None else f"{pct(v)} [{ci[0]:+.1f}, {ci[1]:+.1f}]"

    scheduled = any(r.get("vs_scheduled_pct") is not None for r in rows)
    lines = [
        "",
        f"## Against `{reference}`",
        "",
        f"Target: CoT at least {COT_CUT:.0%} below it, speed within {SPEED_TOLERANCE:.0%} of "
        "the command, no falls; the reference itself within the same speed tolerance (a "
        "comparison against a reference that missed its speed meets no target: *reference "
        f"off speed*). In brackets: the {CI_LEVEL:.0%} confidence interval of the "
        "change against the tuned (and the scheduled) constant, episodes paired by held-out "
        "seed.",
        "",
        "| agent | speed | slope | cot | reference cot | cot change | speed error "
        "| reference speed error | falls | vs tuned constant "
        + ("| vs scheduled constant " if scheduled else "")
        + "| meets target |",
        "|" + "---|" * (12 if scheduled else 11),
    ]
    for r in rows:
        against = with_ci(r["vs_tuned_pct"], r.get("vs_tuned_ci_pct"))
        if scheduled:
            against += f" | {with_ci(r.get('vs_scheduled_pct'), r.get('vs_scheduled_ci_pct'))}"
        lines.append(
            f"| {r['agent']} | {r['speed']:g} | {r['slope']:g} | {r['cot']:.4g} "
            f"| {r['reference_cot']:.4g} | {pct(r['cot_change_pct'])} "
            f"| {pct(r['speed_error_pct'])} | {pct(r['reference_speed_error_pct'])} "
            f"| {r['falls']} | {against} | {_verdict(r)} |"
        )
    return lines


def _verdict(r: dict) -> str:
    if r["meets_target"]:
        return "yes"
    return "no" if r["reference_on_speed"] else "no (reference off speed)"


def kwargs_text(env_kwargs: dict | None) -> str:
    """The env kwargs as one line of JSON, ``{}`` for the defaults."""
    return json.dumps(env_kwargs or {}, sort_keys=True)


def write_outputs(
    out: Path,
    env_id: str,
    rows: list[dict],
    summary: list[dict],
    failures=(),
    env_kwargs: dict | None = None,
) -> None:
    """``episodes.csv``, ``power_traces.csv`` (episode 0 of each agent and setting),
    ``summary.md`` (headed by the env id and ``env_kwargs``), ``summary.json``,
    ``targets.json`` (:func:`target_rows`), ``failures.json`` and the plots (their titles
    carry the env id and kwargs too)."""
    from hexapod_env.rl.evaluation_plots import plot_all

    (out / "failures.json").write_text(json.dumps([asdict(f) for f in failures], indent=2))
    flat = [{k: v for k, v in r.items() if k != "power_trace"} for r in rows]
    if flat:
        with (out / "episodes.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(flat[0]))
            w.writeheader()
            w.writerows(flat)
    traces = [r for r in rows if r["episode"] == 0 and "power_trace" in r]
    with (out / "power_traces.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["agent", "speed", "slope", "time_s", "power_W"])
        for r in traces:
            t, p = r["power_trace"]["time"], r["power_trace"]["power"]
            key = [r["agent"], r["speed"], r["slope"]]
            w.writerows([*key, ti, pi] for ti, pi in zip(t, p, strict=True))
    cols = [
        "agent",
        "speed",
        "slope",
        "episodes",
        "cot",
        "average_power_W",
        "achieved_speed",
        "commanded_speed",
        "falls",
        "solver_failures",
    ]
    lines = [
        f"# Evaluation on `{env_id}`",
        "",
        f"Env kwargs: `{kwargs_text(env_kwargs)}` (every agent; a `baseline:<c>` runs under "
        "controller `c`). How this folder was made: `run.json`.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for r in summary:
        lines.append(
            "| "
            + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols)
            + " |"
        )
    targets = target_rows(summary, rows=rows)
    if targets:
        lines += _target_lines(targets, REFERENCE)
    if failures:
        lines += ["", f"**{len(failures)} job(s) failed** (details in `failures.json`):", ""]
        lines += [f"- job {f.index}: {_last_line(f.error)}" for f in failures]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "targets.json").write_text(json.dumps(targets, indent=2))
    if summary:
        plot_all(out, summary, traces, title=f"{env_id} {kwargs_text(env_kwargs)}")


def _last_line(text: str) -> str:
    lines = text.strip().splitlines()
    return lines[-1] if lines else "(no message)"
