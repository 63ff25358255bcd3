"""One benchmark script of this checkout and of another, run in turn (not a test).

This VM's speed drifts by 2× within minutes, so a before/after comparison only holds when
the two trees' runs alternate in one sitting. This runs ``SCRIPT`` (a path relative to
``benchmarks/``) from each tree in turn, ``--pairs`` times, the other tree first in odd
pairs and this one first in even pairs, each in a fresh process: this checkout's script as
it is (with this environment's install of it), the other tree's with that tree's
``hexapod_env`` (through ``PYTHONPATH``, the editable install of this checkout taken off
the import path). Each run writes its JSON into ``--out`` (``<tree>-<pair>.json``, passed
as the script's ``--out``) and its output beside it (``.log``); the last ``--tail`` lines
of each are printed.

The other tree must import as it is: a tree with the compiled loop needs its extension built
in place (``pip wheel --no-build-isolation --no-deps TREE`` and unzip the
``hexapod_env/walker/_native*.so`` into it), and an older tree may take other arguments.

Usage: python benchmarks/interleave.py --before TREE --out DIR [--pairs 3] [--tail 8]
           SCRIPT [-- SCRIPT_ARGS ...]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

BOOTSTRAP = """
import runpy, sys
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__]
for name in [m for m in sys.modules if m.startswith("hexapod_env")]:
    del sys.modules[name]
script = sys.argv[1]
sys.argv = sys.argv[1:]
sys.path.insert(0, __import__("os").path.dirname(script))
import hexapod_env
print("hexapod_env from", hexapod_env.__file__, flush=True)
runpy.run_path(script, run_name="__main__")
"""
"""Runs a script against the ``hexapod_env`` on ``PYTHONPATH``, not the editable install."""


def run_one(tree: Path, label: str, script: str, args: list[str], out: Path, pair: int) -> str:
    """Run ``script`` of ``tree``; returns its output (stdout and stderr). Raises
    ``RuntimeError`` naming the run where it fails."""
    path = tree / "benchmarks" / script
    if tree == HERE.parent:  # this checkout: the environment's own install of it
        env, command = dict(os.environ), [sys.executable, str(path), *args]
    else:
        env = dict(os.environ, PYTHONPATH=str(tree))
        command = [sys.executable, "-c", BOOTSTRAP, str(path), *args]
    command += ["--out", str(out / f"{label}-{pair}.json")]
    done = subprocess.run(command, cwd=out, env=env, capture_output=True, text=True)
    text = done.stdout + done.stderr
    (out / f"{label}-{pair}.log").write_text(text)
    if done.returncode != 0:
        raise RuntimeError(f"{label}, pair {pair}: exit code {done.returncode}\n{text[-2000:]}")
    return text


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, required=True, help="the other checkout")
    parser.add_argument("--out", type=Path, required=True, help="folder for JSONs and logs")
    parser.add_argument("--pairs", type=int, default=3, help="runs of each tree (>= 1)")
    parser.add_argument("--tail", type=int, default=8, help="output lines shown per run")
    parser.add_argument("script", help="benchmark script, relative to benchmarks/")
    parser.add_argument("script_args", nargs="*", help="its arguments (after --)")
    a = parser.parse_args(argv)
    if a.pairs < 1:
        parser.error(f"--pairs must be >= 1, got {a.pairs}")
    before = a.before.resolve()
    if not (before / "hexapod_env" / "__init__.py").is_file():
        parser.error(f"--before {before}: not a checkout of this project (no hexapod_env/)")
    trees = {"before": before, "after": HERE.parent}
    for label, tree in trees.items():
        if not (tree / "benchmarks" / a.script).is_file():
            parser.error(f"{label}: no benchmark script {tree / 'benchmarks' / a.script}")
    a.out.mkdir(parents=True, exist_ok=True)
    out = a.out.resolve()
    for pair in range(1, a.pairs + 1):
        order = ("before", "after") if pair % 2 else ("after", "before")
        for label in order:
            text = run_one(trees[label], label, a.script, a.script_args, out, pair)
            lines = [ln for ln in text.splitlines() if "it/s" not in ln and "s/it" not in ln]
            print(f"== {label}, pair {pair}", *lines[-a.tail :], sep="\n", flush=True)


if __name__ == "__main__":
    main()
