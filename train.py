"""Shim of ``hexapod-train`` (:mod:`hexapod_env.rl.train_cli`); see ``--help``."""

import sys

from hexapod_env.rl.train_cli import main

if __name__ == "__main__":
    sys.exit(main())
