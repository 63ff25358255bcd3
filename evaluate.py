"""Shim of ``hexapod-evaluate`` (:mod:`hexapod_env.rl.evaluate_cli`); see ``--help``."""

import sys

from hexapod_env.rl.evaluate_cli import main

if __name__ == "__main__":
    sys.exit(main())
