"""Make a policy folder safe to ship, or a pickled statistics file readable without pickle.

    python -m hexapod_env.rl.ship_policy npz runs/x/final/vecnormalize.pkl  # vecnormalize.npz
    python -m hexapod_env.rl.ship_policy folder agents/pretrained/ElSpiderGait-v1

``npz`` writes the observation statistics of each ``vecnormalize.pkl`` (or checkpoint
``model_vecnormalize_<N>_steps.pkl``) as a ``.npz`` beside it, which ``evaluate.py`` reads by
default. It unpickles the file to do so, which runs the pickle's code: only for files you
trust (your own runs). ``folder`` does that for the folder's ``vecnormalize.pkl`` and then
writes ``manifest.json``, the sha256 of every file in the folder, which loading checks.
Run it again after changing any shipped file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexapod_env.rl.model_files import (
    ObsStatistics,
    unpickle_vecnormalize,
    write_manifest,
)


def pickle_to_npz(pkl: Path) -> Path:
    """Write ``<stem>.npz`` beside a trusted VecNormalize pickle; returns it."""
    pkl = Path(pkl)
    return ObsStatistics.from_vecnormalize(unpickle_vecnormalize(pkl)).save(pkl.with_suffix(".npz"))


def ship_folder(folder: Path) -> Path:
    """The ``.npz`` of the folder's ``vecnormalize.pkl`` (where it has one), then its
    ``manifest.json``; returns the manifest. The old manifest is not consulted, and it stays
    until the new one replaces it: a pickle that does not load leaves the folder as it was."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder")
    pkl = folder / "vecnormalize.pkl"
    if pkl.is_file():
        pickle_to_npz(pkl)
    return write_manifest(folder)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hexapod_env.rl.ship_policy",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    p.add_argument("command", choices=("npz", "folder"))
    p.add_argument("paths", nargs="+", type=Path)
    args = p.parse_args(argv)
    for path in args.paths:
        try:
            done = pickle_to_npz(path) if args.command == "npz" else ship_folder(path)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from None
        print(f"wrote {done}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
