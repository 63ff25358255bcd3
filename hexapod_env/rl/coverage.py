"""The coverage table of an evaluation grid: one agent against the reference, speeds down and
slopes across, as the shipped policies' ``coverage.md`` show it.

Reads the ``targets.json`` that ``evaluate.py compare`` writes (its rows are
:func:`hexapod_env.rl.evaluation_report.target_rows`), so the table is remade from a results
folder by anyone, with no walking::

    python -m hexapod_env.rl.coverage results/body-v1-residual-coverage --out coverage_table.md

Each cell: the agent's CoT (its speed error against the command, falls if any) · the
reference's CoT (its speed error) · whether the agent meets the project's target there.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from hexapod_env.rl.evaluation_report import REFERENCE

TARGETS_FILE = "targets.json"
"""The per-setting target rows in a results folder."""


def read_targets(folder: Path) -> list[dict]:
    """The target rows of a results folder.

    Raises:
        ValueError: no readable ``targets.json`` there, or one that is not a list of rows.
    """
    path = Path(folder) / TARGETS_FILE
    try:
        rows = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: no readable {TARGETS_FILE} ({type(e).__name__}: {e})") from None
    keys = {"agent", "speed", "slope", "cot", "reference_cot", "speed_error_pct", "falls"}
    if not isinstance(rows, list) or not all(isinstance(r, dict) and keys <= set(r) for r in rows):
        raise ValueError(f"{path}: not a list of target rows with the keys {sorted(keys)}")
    return rows


def coverage_table(rows: list[dict], agent: str, label: str = "") -> list[str]:
    """Markdown lines of ``agent``'s cells over the grid its rows span (speeds [m/s] down,
    slopes [deg] across); a setting it did not run is "–".

    Raises:
        ValueError: ``agent`` has no row (naming the agents that have).
    """
    mine = {(r["speed"], r["slope"]): r for r in rows if r["agent"] == agent}
    if not mine:
        agents = sorted({r["agent"] for r in rows})
        raise ValueError(f"agent {agent!r} has no rows; the rows are of {agents}")
    speeds = sorted({v for v, _ in mine})
    slopes = sorted({a for _, a in mine})
    head = f"| {label + ', ' if label else ''}speed [m/s] | " + " | ".join(
        f"{a:g}°" for a in slopes
    )
    lines = [head + " |", "|---|" + "---|" * len(slopes)]
    for v in speeds:
        cells = [_cell(mine[(v, a)]) if (v, a) in mine else "–" for a in slopes]
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return lines


def _cell(r: dict) -> str:
    falls = f", {r['falls']} falls" if r["falls"] else ""
    own = f"{_cot(r['cot'])} ({r['speed_error_pct']:+.1f} %{falls})"
    ref_error = r.get("reference_speed_error_pct")
    ref = _cot(r["reference_cot"]) + ("" if ref_error is None else f" ({ref_error:+.0f} %)")
    if r.get("meets_target"):
        verdict = "yes"
    elif r.get("reference_on_speed", True):
        verdict = "no"
    else:
        verdict = "no, QP off speed"
    return f"{own} · {ref} · {verdict}"


def _cot(value: float | None) -> str:
    """A CoT to 3 significant digits; ∞ where nothing was walked (not finite, or None)."""
    return f"{value:.3g}" if value is not None and math.isfinite(value) else "∞"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hexapod_env.rl.coverage",
        description="The coverage table (speeds × slopes) of one agent against the "
        "reference, from an `evaluate.py compare` results folder.",
    )
    p.add_argument("results", help="results folder (with targets.json)")
    p.add_argument("--agent", default="policy", help="agent of the cells (default policy)")
    p.add_argument("--label", default="", help="first header cell's prefix (e.g. tripod)")
    p.add_argument("--out", default="", help="markdown file to write (default: print)")
    args = p.parse_args(argv)
    try:
        lines = coverage_table(read_targets(Path(args.results)), args.agent, args.label)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    note = f"Reference: `{REFERENCE}` (zero action). From `{args.results}`."
    text = "\n".join([*lines, "", note]) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
