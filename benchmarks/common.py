"""Helpers shared by the benchmark scripts.

Timings on a shared VM drift with the host's load. So every JSON also records the share of
CPU time the hypervisor stole from this VM while the script ran (``cpu_steal_pct``, from
``/proc/stat``; None where that is unavailable) and, where a script asks for it, the time of
a bare ``mj_step`` of the standing robot (``reference_mj_step_us``): runs made in different
states of the machine can then be compared.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path


def _cpu_ticks() -> tuple[int, int] | None:
    """(steal, total) jiffies of all CPUs since boot, or None off Linux."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except OSError:
        return None
    ticks = [int(v) for v in fields[:8]]  # user nice system idle iowait irq softirq steal
    return ticks[7], sum(ticks)


_START = _cpu_ticks()


def cpu_steal_pct() -> float | None:
    """Percentage of CPU time stolen by the hypervisor since this module was imported."""
    now = _cpu_ticks()
    if now is None or _START is None or now[1] <= _START[1]:
        return None
    return 100.0 * (now[0] - _START[0]) / (now[1] - _START[1])


def reference_mj_step_us(steps: int = 2000) -> float:
    """Median-of-5 time of one bare ``mj_step`` of the robot standing on flat ground, its
    actuators holding the controls of one walker step [µs]."""
    import mujoco

    from hexapod_env.walker import Walker, WalkerConfig

    walker = Walker(config=WalkerConfig(record=False))
    walker.step()
    model, data = walker.model, walker.data
    times = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(steps // 5):
            mujoco.mj_step(model, data)
        times.append((time.perf_counter() - start) / (steps // 5) * 1e6)
    return sorted(times)[2]


def write_json(data, path: str, reference: bool = False) -> Path:
    """Write benchmark results (with the machine they ran on and its state) as JSON.

    Args:
        reference: Also measure, print and record :func:`reference_mj_step_us`.
    """
    reference_us = reference_mj_step_us() if reference else None
    if reference_us is not None:
        print(f"reference: a bare mj_step of the standing robot takes {reference_us:.1f} us")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "machine": platform.processor() or platform.machine(),
        "cpu_steal_pct": cpu_steal_pct(),
        "reference_mj_step_us": reference_us,
        "results": data,
    }
    out.write_text(json.dumps(payload, indent=2))
    steal = payload["cpu_steal_pct"]
    print(
        f"CPU time stolen by the hypervisor during the run: {steal:.1f} %"
        if steal is not None
        else "CPU steal: not available"
    )
    print(f"wrote {out}")
    return out
