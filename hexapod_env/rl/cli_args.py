"""Command-line values shared by ``train.py`` and ``evaluate.py``."""

from __future__ import annotations

import json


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
