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
            }
        )
    return out


def write_outputs(
    out: Path, env_id: str, rows: list[dict], summary: list[dict], failures=()
) -> None:
    """``episodes.csv``, ``summary.md``, ``summary.json``, ``failures.json`` and the plot."""
    (out / "failures.json").write_text(json.dumps([asdict(f) for f in failures], indent=2))
    if rows:
        with (out / "episodes.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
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
        plot_summary(out, summary)


def plot_summary(out: Path, summary: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    slopes = sorted({r["slope"] for r in summary})
    fig, axes = plt.subplots(1, len(slopes), figsize=(4.5 * len(slopes), 3.6), squeeze=False)
    for ax, slope in zip(axes[0], slopes, strict=True):
        for agent in sorted({r["agent"] for r in summary}):
            pts = sorted(
                (r["speed"], r["cot"])
                for r in summary
                if r["agent"] == agent and r["slope"] == slope
            )
            ax.plot(*zip(*pts, strict=True), marker="o", label=agent)
        ax.set(xlabel="commanded speed [m/s]", ylabel="CoT [-]", title=f"slope {slope}°")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "cot_vs_speed.png", dpi=110)
    plt.close(fig)


def _last_line(text: str) -> str:
    lines = text.strip().splitlines()
    return lines[-1] if lines else "(no message)"
