"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import json
import platform
from pathlib import Path


def write_json(data, path: str) -> Path:
    """Write benchmark results (with the machine they ran on) as JSON and say where."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"machine": platform.processor() or platform.machine(), "results": data}
    out.write_text(json.dumps(payload, indent=2))
    print(f"wrote {out}")
    return out
