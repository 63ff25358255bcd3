"""The energy QP's saving against the other controllers, from ``evaluate.py compare`` folders.

Reads each folder's ``episodes.csv`` (zero-action baselines ``baseline:<controller>`` on the
same held-out seeds) and prints, per folder, a markdown table: each controller's mean CoT,
the energy QP's paired CoT change against it [%] with its 95 % interval (episodes paired by
seed, :func:`hexapod_env.rl.evaluation_report.paired_change_ci`), falls and mean speed.

Usage (from the repository root)::

    PYTHONPATH=$PWD python benchmarks/controller_saving.py results/course results/rough
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from hexapod_env.rl.evaluation_report import paired_change_ci

ENERGY = "baseline:energy"


def read_rows(folder: Path) -> list[dict]:
    """The episodes of a compare folder, typed."""
    with open(folder / "episodes.csv", newline="") as f:
        return [
            {
                "agent": r["agent"],
                "speed": float(r["speed"]),
                "slope": float(r["slope"]),
                "episode": int(r["episode"]),
                "cot": float(r["cot"]),
                "achieved_speed": float(r["achieved_speed"]),
                "fell": r["fell"] == "True",
            }
            for r in csv.DictReader(f)
        ]


def table(rows: list[dict]) -> str:
    """The markdown table of one folder (one speed and slope)."""
    speed, slope = rows[0]["speed"], rows[0]["slope"]
    agents = [a for a in dict.fromkeys(r["agent"] for r in rows) if a.startswith("baseline:")]
    lines = [
        "| controller | episodes | CoT | energy QP's CoT change against it [%] (95 % CI) "
        "| falls | speed [m/s] |",
        "|---|---|---|---|---|---|",
    ]
    for agent in agents:
        mine = [r for r in rows if r["agent"] == agent]
        cot = float(np.mean([r["cot"] for r in mine]))
        if agent == ENERGY:
            change = "–"
        else:
            energy = {r["episode"]: r["cot"] for r in rows if r["agent"] == ENERGY}
            paired = [(energy[r["episode"]], r["cot"]) for r in mine if r["episode"] in energy]
            mean = 100.0 * (np.mean([e for e, _ in paired]) / np.mean([c for _, c in paired]) - 1)
            lo, hi = paired_change_ci(rows, ENERGY, agent, speed, slope)
            change = f"{mean:+.1f} ({lo:+.1f} to {hi:+.1f})"
        falls = sum(r["fell"] for r in mine)
        v = float(np.mean([r["achieved_speed"] for r in mine]))
        lines.append(
            f"| {agent.split(':')[1]} | {len(mine)} | {cot:.3f} | {change} | {falls} | {v:.4f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="evaluate.py compare results")
    args = parser.parse_args(argv)
    for folder in args.folders:
        print(f"### {folder}\n\n{table(read_rows(folder))}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
