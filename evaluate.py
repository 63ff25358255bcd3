"""Evaluate controllers and policies on ElSpider. Sub-commands:

- ``paper``: reproduce the paper's tables and figures (energy vs torque vs pseudo-inverse vs PD)
  into a results folder: CSV per figure, ``report.md``, PNG plots.

Run ``python evaluate.py paper --help`` for the options.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def paper(args: argparse.Namespace) -> int:
    import dataclasses

    from agents.paper import CampaignConfig, run_campaign

    cfg = CampaignConfig.quick() if args.quick else CampaignConfig()
    cfg = dataclasses.replace(cfg, workers=args.workers)
    out = Path(args.out or f"results/paper-{time.strftime('%Y%m%d-%H%M%S')}")
    start = time.perf_counter()
    summary = run_campaign(out, cfg, progress=not args.no_progress)
    print((out / "report.md").read_text())
    print(f"numerical study: energy QP lowest everywhere: {summary['numerical_energy_lowest']}")
    print(f"closed loop: energy QP lowest everywhere: {summary['closed_energy_lowest']}")
    print(f"wrote {out} in {time.perf_counter() - start:.0f} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("paper", help="reproduce the paper's experiments")
    p.add_argument("--quick", action="store_true", help="reduced campaign (one speed and slope)")
    p.add_argument("--out", help="results folder (default results/paper-<time>); must not exist")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    p.set_defaults(func=paper)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "workers", 1) < 1:
        raise SystemExit("--workers must be >= 1")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
