"""PNG plots of the paper campaign, laid out like the paper's figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hexapod_env.experiments import paper_values as pv  # noqa: E402

STYLE = {
    "energy": {"color": "tab:red", "marker": "o", "label": "energy opt."},
    "torque": {"color": "tab:blue", "marker": "s", "label": "torque opt."},
    "pinv": {"color": "tab:green", "marker": "^", "label": "pseudo-inverse"},
    "pd": {"color": "tab:gray", "marker": "x", "label": "position control"},
}


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_table3(out: Path, t3: list[dict]) -> None:
    """Figs. 4 and 7: average power and CoT against speed, ours (solid) and paper (dashed)."""
    for slope, name in ((0.0, "fig4_flat"), (20.0, "fig7_slope20")):
        rows = [r for r in t3 if r["slope_deg"] == slope and r["regime"] == "quasi_static"]
        if not rows:
            continue
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for c, st in STYLE.items():
            mine = sorted(
                (r["speed"], r["average_power_W"], r["cot"]) for r in rows if r["controller"] == c
            )
            if not mine:
                continue
            v, p, cot = zip(*mine, strict=True)
            axes[0].plot(v, p, marker=st["marker"], color=st["color"], label=st["label"])
            axes[1].plot(v, cot, marker=st["marker"], color=st["color"], label=st["label"])
            axes[0].plot(pv.SPEEDS, pv.TABLE3_POWER[(slope, c)], "--", color=st["color"], alpha=0.5)
            axes[1].plot(pv.SPEEDS, pv.TABLE3_COT[(slope, c)], "--", color=st["color"], alpha=0.5)
        axes[0].set(xlabel="speed [m/s]", ylabel="average power [W]", title="a) average power")
        axes[1].set(xlabel="speed [m/s]", ylabel="CoT [-]", title="b) CoT")
        axes[0].legend(fontsize=8, title="solid: ours, dashed: paper", title_fontsize=7)
        for ax in axes:
            ax.grid(alpha=0.3)
        _save(fig, out / f"{name}_power_cot.png")


def plot_traces(out: Path, traces: list[dict]) -> None:
    """Figs. 5, 8 (numerical power traces) and 16, 19, 22 (closed-loop energy)."""
    numerical = [r for r in traces if r["kind"] == "numerical"]
    for slope, name in ((0.0, "fig5_flat"), (20.0, "fig8_slope20")):
        rows = [r for r in numerical if r["slope"] == slope]
        speeds = sorted({r["speed"] for r in rows})
        if not speeds:
            continue
        fig, axes = plt.subplots(len(speeds), 1, figsize=(8, 2.4 * len(speeds)), squeeze=False)
        for ax, v in zip(axes[:, 0], speeds, strict=True):
            for r in rows:
                if r["speed"] == v:
                    st = STYLE[r["controller"]]
                    ax.plot(
                        r["trace_data"]["time"],
                        r["trace_data"]["power"],
                        color=st["color"],
                        label=st["label"],
                        lw=1,
                    )
            ax.set(ylabel="power [W]", title=f"{v} m/s")
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        axes[0, 0].legend(fontsize=8)
        _save(fig, out / f"{name}_instantaneous_power.png")
    closed = [r for r in traces if r["kind"] == "closed"]
    for terrain, name in (("flat", "fig16_flat"), ("slope", "fig19_slope")):
        rows = [r for r in closed if r["tag"].endswith(terrain)]
        if not rows:
            continue
        fig, ax = plt.subplots(figsize=(7, 3.6))
        for r in rows:
            st = STYLE[r["controller"]]
            ax.plot(
                r["trace_data"]["time"],
                r["trace_data"]["energy"],
                color=st["color"],
                label=st["label"],
            )
        ax.set(
            xlabel="time [s]",
            ylabel="energy [J]",
            title=f"cumulative energy, closed loop ({terrain})",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        _save(fig, out / f"{name}_energy.png")
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for r in rows:
            if r["controller"] in ("energy", "pd"):
                st = STYLE[r["controller"]]
                axes[0].plot(
                    r["trace_data"]["time"],
                    r["trace_data"]["power"],
                    color=st["color"],
                    label=st["label"],
                    lw=1,
                )
                axes[1].plot(r["trace_data"]["time"], r["trace_data"]["energy"], color=st["color"])
        axes[0].set(ylabel="power [W]", title=f"energy QP vs position control ({terrain})")
        axes[1].set(xlabel="time [s]", ylabel="energy [J]")
        axes[0].legend(fontsize=8)
        for ax in axes:
            ax.grid(alpha=0.3)
        _save(fig, out / f"fig22_{terrain}_energy_vs_pd.png")


def plot_fig10(out: Path, fig10: list[dict]) -> None:
    speeds = sorted({r["speed"] for r in fig10})
    if not speeds:
        return
    fig, axes = plt.subplots(1, len(speeds), figsize=(4.5 * len(speeds), 3.6), squeeze=False)
    for ax, v in zip(axes[0], speeds, strict=True):
        for c, st in STYLE.items():
            pts = sorted(
                (r["slope_deg"], r["cot"])
                for r in fig10
                if r["speed"] == v and r["controller"] == c
            )
            if pts:
                s, cot = zip(*pts, strict=True)
                ax.plot(s, cot, marker=st["marker"], color=st["color"], label=st["label"])
        ax.set(xlabel="slope [deg]", ylabel="CoT [-]", title=f"{v} m/s")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    _save(fig, out / "fig10_cot_vs_slope.png")


def plot_table4(out: Path, t4: list[dict]) -> None:
    """Table 4 as bars, ours beside the paper's, and F_t/F_n of LF and RH (Figs. 17, 20)."""
    if not t4:
        return
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    terrains = ("flat", "slope")
    for i, terrain in enumerate(terrains):
        for j, c in enumerate(("energy", "torque", "pinv", "pd")):
            r = next((r for r in t4 if r["terrain"] == terrain and r["controller"] == c), None)
            if r is None:
                continue
            x = i * 5 + j
            axes[0].bar(
                x,
                r["average_power_W"],
                color=STYLE[c]["color"],
                label=STYLE[c]["label"] if i == 0 else None,
            )
            if r["paper_power_W"] != "":
                axes[0].plot(x, r["paper_power_W"], "k_", markersize=18)
            axes[1].bar(x - 0.2, r["ft_fn_LF"], 0.4, color=STYLE[c]["color"])
            axes[1].bar(x + 0.2, r["ft_fn_RH"], 0.4, color=STYLE[c]["color"], alpha=0.5)
    for ax in axes:
        ax.set_xticks([1.5, 6.5], terrains)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set(ylabel="average power [W]", title="Table 4 (black: paper)")
    axes[1].set(ylabel="F_t / F_n", title="LF (solid) and RH (light) legs")
    axes[0].legend(fontsize=8)
    _save(fig, out / "table4_fig17_fig20.png")


def make_plots(out: Path, t3, t4, fig10, traces) -> None:
    plot_table3(out, t3)
    plot_traces(out, traces)
    plot_fig10(out, fig10)
    plot_table4(out, t4)
