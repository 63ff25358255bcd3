"""Plots of an evaluation grid: CoT against speed and slope, power traces, learned parameters."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_all(out: Path, summary: list[dict], traces: list[dict], title: str = "") -> None:
    """``cot_vs_speed.png``, ``cot_vs_slope.png``, ``power_traces.png``, ``params_vs_speed.png``,
    each with ``title`` (the env id and kwargs) above its panels."""
    plot_cot(out / "cot_vs_speed.png", summary, x="speed", panel="slope", title=title)
    plot_cot(out / "cot_vs_slope.png", summary, x="slope", panel="speed", title=title)
    if traces:
        plot_traces(out / "power_traces.png", traces, title=title)
    plot_params(out / "params_vs_speed.png", summary, title=title)


LABELS = {"speed": "commanded speed [m/s]", "slope": "slope [deg]"}
TITLES = {"speed": "{:g} m/s", "slope": "slope {:g}°"}


def _panels(n: int, width: float = 4.5, height: float = 3.4):
    fig, axes = plt.subplots(1, n, figsize=(width * n, height), squeeze=False)
    return fig, axes[0]


def _save(fig, path: Path, title: str = "") -> None:
    if title:
        fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_cot(path: Path, summary: list[dict], x: str, panel: str, title: str = "") -> None:
    """Mean CoT of every agent against ``x``, one panel per value of ``panel``."""
    values = sorted({r[panel] for r in summary})
    fig, axes = _panels(len(values))
    for ax, v in zip(axes, values, strict=True):
        for agent in sorted({r["agent"] for r in summary}):
            pts = sorted((r[x], r["cot"]) for r in summary if r["agent"] == agent and r[panel] == v)
            ax.plot(*zip(*pts, strict=True), marker="o", label=agent)
        ax.set(xlabel=LABELS[x], ylabel="CoT [-]", title=TITLES[panel].format(v))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    _save(fig, path, title)


def plot_traces(path: Path, traces: list[dict], title: str = "") -> None:
    """Average power of every env step of episode 0, one panel per setting."""
    settings = sorted({(r["speed"], r["slope"]) for r in traces})
    fig, axes = _panels(len(settings))
    for ax, (speed, slope) in zip(axes, settings, strict=True):
        for r in traces:
            if (r["speed"], r["slope"]) == (speed, slope):
                t, p = r["power_trace"]["time"], r["power_trace"]["power"]
                ax.step(t, p, where="post", label=r["agent"])
        ax.set(xlabel="time [s]", ylabel="power per env step [W]")
        ax.set_title(f"{speed:g} m/s, slope {slope:g}°")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    _save(fig, path, title)


def plot_params(path: Path, summary: list[dict], title: str = "") -> None:
    """Physical value of every action dimension (episode mean) against commanded speed."""
    names = list(summary[0]["params"])
    if not names:
        return
    fig, axes = _panels(len(names), width=3.6)
    slopes = sorted({r["slope"] for r in summary})
    for ax, name in zip(axes, names, strict=True):
        for agent in sorted({r["agent"] for r in summary}):
            for k, slope in enumerate(slopes):
                pts = sorted(
                    (r["speed"], r["params"][name])
                    for r in summary
                    if r["agent"] == agent and r["slope"] == slope
                )
                style = ("-", "--", ":", "-.")[k % 4]
                ax.plot(*zip(*pts, strict=True), style, marker="o", label=f"{agent}, {slope:g}°")
        ax.set(xlabel=LABELS["speed"], title=name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    _save(fig, path, title)
