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
        cots = [r["cot"] for r in rs if math.isfinite(r["cot"])]
        out.append(
            {
                "agent": agent,
                "speed": speed,
                "slope": slope,
                "episodes": len(rs),
                "cot": float(np.mean(cots)) if cots else math.inf,
                "average_power_W": float(np.mean([r["average_power_W"] for r in rs])),
                "achieved_speed": float(np.mean([r["achieved_speed"] for r in rs])),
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


def write_outputs(
    out: Path, env_id: str, rows: list[dict], summary: list[dict], failures=()
) -> None:
    """``episodes.csv``, ``power_traces.csv`` (episode 0 of each agent and setting),
    ``summary.md``, ``summary.json``, ``failures.json`` and the plots."""
    from agents.evaluation_plots import plot_all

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
        "falls",
        "solver_failures",
    ]
    lines = [
        f"# Evaluation on `{env_id}`",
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
    if failures:
        lines += ["", f"**{len(failures)} job(s) failed** (details in `failures.json`):", ""]
        lines += [f"- job {f.index}: {_last_line(f.error)}" for f in failures]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if summary:
        plot_all(out, summary, traces)


def _last_line(text: str) -> str:
    lines = text.strip().splitlines()
    return lines[-1] if lines else "(no message)"
