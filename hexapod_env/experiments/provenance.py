"""How a results or run folder was made: ``run.json`` (command line, env, models, code version).

Every folder that ``train.py`` or ``evaluate.py`` writes gets one ``run.json``, so that a run
with ``{"friction": 0.5}`` can be told from a default one and a result can be traced back to
the exact model file (its sha256) and code (package version and git commit). The git commit
is None where the code is not a git checkout (an installed copy) or git is missing: the
record never makes a run fail.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

RUN_FILE = "run.json"
"""The provenance record of a results or run folder."""
PACKAGE = "hexapod-env"
"""The distribution whose version is recorded."""
SOURCE_ROOT = Path(__file__).resolve().parents[2]
"""The folder holding the ``hexapod_env`` package: a git checkout, or site-packages."""


def sha256(path: str | Path) -> str:
    """The hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def package_version() -> str | None:
    """The installed version of :data:`PACKAGE`, or None where it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(PACKAGE)
    except PackageNotFoundError:
        return None


def git_commit(root: Path | None = None) -> str | None:
    """The commit checked out at ``root`` (default :data:`SOURCE_ROOT`), with ``+dirty`` when
    tracked files differ from it; None where ``root`` is no git checkout or git is absent.

    Only ``root``'s own ``.git`` counts, so an installed copy inside some other repository
    (a virtual environment in a project folder) is not given that project's commit.
    """
    root = Path(root or SOURCE_ROOT)
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):  # git missing, not a repository, hung
        return None
    return f"{head}+dirty" if dirty else head or None


def model_entry(path: str | Path | None) -> dict | None:
    """``{"path": <absolute>, "sha256": ...}`` of a model-side file, or None for none."""
    if not path:
        return None
    path = Path(path).resolve()
    return {"path": str(path), "sha256": sha256(path) if path.is_file() else None}


ENTRY_POINTS = ("hexapod-evaluate", "hexapod-train", "evaluate.py", "train.py")
"""Program names a user runs: the console scripts and the repository's shims."""


def program_name(default: str) -> str:
    """The program the user ran, for a command line in ``run.json``: ``sys.argv[0]``'s name
    when it is one of :data:`ENTRY_POINTS`, ``python -m <module>`` for a CLI module run with
    ``-m``, else ``default`` (``main`` called from Python)."""
    import sys

    name = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    if name in ENTRY_POINTS:
        return name
    if name in ("evaluate_cli.py", "train_cli.py"):
        return f"python -m hexapod_env.rl.{name.removesuffix('.py')}"
    return default


def run_record(
    command: list[str],
    env_id: str | None,
    env_kwargs: dict | None,
    files: dict[str, str | Path | None] | None = None,
    **extra,
) -> dict:
    """The provenance of a folder about to be written.

    Args:
        command: The command line (program name first).
        env_id: Registered env id (None where the folder spans several, e.g. the paper).
        env_kwargs: The env keyword arguments every agent ran with.
        files: Model-side files by role (``"model"``, ``"vecnormalize"``, ``"resume"``...):
            each recorded with its absolute path and sha256 (None entries as None).
        extra: Further JSON-serialisable fields.
    """
    return {
        "command": list(command),
        "env_id": env_id,
        "env_kwargs": env_kwargs if env_kwargs is None else dict(env_kwargs),
        "files": {k: model_entry(v) for k, v in (files or {}).items()},
        "package": PACKAGE,
        "package_version": package_version(),
        "git_commit": git_commit(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **extra,
    }


def write_run_record(folder: Path, record: dict) -> Path:
    """Write ``run.json`` into ``folder``; where one exists (a resumed run), the new record
    is appended to its ``"resumes"`` list instead, so the first start stays on top."""
    path = Path(folder) / RUN_FILE
    if path.is_file():
        first = json.loads(path.read_text())
        first.setdefault("resumes", []).append(record)
        record = first
    path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    return path
