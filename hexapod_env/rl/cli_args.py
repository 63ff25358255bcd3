"""Command-line values shared by ``train.py`` and ``evaluate.py``."""

from __future__ import annotations

import json
from pathlib import Path


def env_kwargs(text: str, reserved: tuple[str, ...] = ()) -> dict:
    """``--env-kwargs``: a JSON object of env keyword arguments.

    Args:
        text: The flag's value.
        reserved: Keywords the command sets itself, refused here.

    Raises:
        SystemExit: not JSON, not an object, or a reserved keyword.
    """
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise SystemExit(f"--env-kwargs is not valid JSON: {e}") from None
    if not isinstance(value, dict):
        raise SystemExit("--env-kwargs must be a JSON object")
    taken = sorted(set(reserved) & value.keys())
    if taken:
        raise SystemExit(f"--env-kwargs may not set {taken}: this command sets them")
    return value


def check_creatable(path: str | Path, flag: str) -> None:
    """Refuse an output folder that cannot be made, before any work starts: the folder is
    made (with missing parents) and removed again, so nothing is left behind. An existing
    folder is left to the command's own rule (most refuse one).

    Raises:
        SystemExit: naming ``flag``, the folder and why (a file on its path, no permission,
            a read-only file system).
    """
    path = Path(path)
    if path.exists():
        return
    made = []
    try:
        for folder in reversed([path, *path.parents]):
            if folder.exists():
                if not folder.is_dir():
                    raise NotADirectoryError(f"{folder} is a file, not a folder")
                continue
            folder.mkdir()
            made.append(folder)
    except OSError as e:
        raise SystemExit(f"error: {flag} {path}: cannot create the folder: {e}") from None
    finally:
        for folder in reversed(made):
            folder.rmdir()
