"""PNG plots of the paper campaign, laid out like the paper's figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hexapod_env.experiments import paper_values as pv  # noqa: E402

STYLE = {
    "energy": {"color": "tab:red", "marker": "o", "label": "energy opt."},
    "torque": {"color": "tab:blue", "marker": "s", "label": "torque opt."},
    "pinv": {"color": "tab:green", "marker": "^", "label": "pseudo-inverse"},
    "pd": {"color": "tab:gray", "marker": "x", "label": "position control"},
}


def terrain_label(slope: float) -> str:
    """ "flat (0°)" or e.g. "20° slope", for titles."""
    return "flat (0°)" if slope == 0 else f"{slope:g}° slope"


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
        where = f"{terrain_label(slope)}, numerical (quasi-static)"
        axes[0].set(xlabel="speed [m/s]", ylabel="average power [W]", title=f"a) power, {where}")
        axes[1].set(xlabel="speed [m/s]", ylabel="CoT [-]", title=f"b) CoT, {where}")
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
        # Left: the power of each controller; right: each one minus the energy QP's at the
        # same instant (the curves on the left are too close to tell apart).
        fig, axes = plt.subplots(
            len(speeds), 2, figsize=(12, 2.6 * len(speeds)), squeeze=False, sharex="row"
        )
        for (ax, diff), v in zip(axes, speeds, strict=True):
            at_v = {r["controller"]: r["trace_data"] for r in rows if r["speed"] == v}
            base = np.asarray(at_v["energy"]["power"]) if "energy" in at_v else None
            for c, tr in at_v.items():
                st = STYLE[c]
                ax.plot(tr["time"], tr["power"], color=st["color"], label=st["label"], lw=1)
                if base is not None and c != "energy":
                    p = np.asarray(tr["power"])
                    diff.plot(tr["time"], p - base, color=st["color"], label=st["label"], lw=1)
            diff.axhline(0.0, color=STYLE["energy"]["color"], lw=1, label="energy opt. (zero)")
            where = f"{terrain_label(slope)}, {v} m/s"
            ax.set(ylabel="power [W]", title=f"instantaneous power, {where}")
            diff.set(ylabel="ΔP [W]", title=f"power minus the energy QP's, {where}")
            for a in (ax, diff):
                a.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        axes[-1, 1].set_xlabel("time [s]")
        axes[0, 0].legend(fontsize=8)
        axes[0, 1].legend(fontsize=8)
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
            title=f"cumulative energy, closed loop, {terrain_label(rows[0]['slope'])}",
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
        axes[0].set(
            ylabel="power [W]",
            title=f"energy QP vs position control, closed loop, {terrain_label(rows[0]['slope'])}",
        )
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
        ax.set(
            xlabel="slope [deg]",
            ylabel="CoT [-]",
            title=f"CoT against slope (0–{max(r['slope_deg'] for r in fig10):g}°), {v} m/s",
        )
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    _save(fig, out / "fig10_cot_vs_slope.png")


def _ft_panel(ax, rows: list[dict], paper: dict, title: str) -> None:
    """F_t/F_n of LF (solid) and RH (hatched) per controller, the paper's as black outlines."""
    present = [
        c for c in ("energy", "torque", "pinv", "pd") if any(r["controller"] == c for r in rows)
    ]
    for j, c in enumerate(present):
        r = next(r for r in rows if r["controller"] == c)
        for dx, leg, hatch in ((-0.2, 0, ""), (0.2, 1, "//")):
            value = r["ft_fn_LF" if leg == 0 else "ft_fn_RH"]
            ax.bar(j + dx, value, 0.4, color=STYLE[c]["color"], hatch=hatch, alpha=0.8)
            if c in paper and paper[c][leg] is not None:
                ax.bar(j + dx, paper[c][leg], 0.4, fill=False, edgecolor="k", lw=1.2)
    ax.set_xticks(range(len(present)), [STYLE[c]["label"] for c in present])
    ax.tick_params(axis="x", labelsize=7)
    ax.set(ylabel="F_t / F_n [-]", title=title)
    ax.grid(alpha=0.3, axis="y")


def _ft_legend(fig) -> None:
    """One legend below the panels (it covers no bar)."""
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor="lightgray", label="LF leg"),
        Patch(facecolor="lightgray", hatch="//", label="RH leg"),
        Patch(fill=False, edgecolor="k", label="paper"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8)


def plot_ft_numerical(out: Path, ft: list[dict]) -> None:
    """Figs. 6 and 9: numerical F_t/F_n of LF and RH per controller, paper beside ours."""
    rows = [r for r in ft if r["study"] == "numerical (quasi_static)"]
    if not rows:
        return
    speed = rows[0]["speed"]
    paper_slope = {"torque": (None, pv.FT_FN_NUMERICAL_SLOPE_RH_TORQUE)}
    figures = ((0.0, "fig6", pv.FT_FN_NUMERICAL_FLAT), (20.0, "fig9", paper_slope))
    for slope, name, paper in figures:
        sel = [r for r in rows if r["slope_deg"] == slope]
        if not sel:
            continue
        fig, ax = plt.subplots(figsize=(6, 3.8))
        where = f"{terrain_label(slope)}, numerical (quasi-static), {speed} m/s"
        _ft_panel(ax, sel, paper, f"{name.replace('fig', 'Fig. ')}: F_t/F_n, {where}")
        _ft_legend(fig)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        fig.savefig(out / f"{name}_ft_fn_numerical.png", dpi=120)
        plt.close(fig)


def plot_table4(out: Path, t4: list[dict]) -> None:
    """Table 4 as bars, ours beside the paper's, and F_t/F_n of LF and RH (Figs. 17, 20)."""
    if not t4:
        return
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    terrains = ("flat", "slope")
    slope_of = {r["terrain"]: r["slope_deg"] for r in t4}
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
                axes[0].plot(
                    x, r["paper_power_W"], "k_", markersize=18, label="paper" if x == 0 else None
                )
    axes[0].set_xticks([1.5, 6.5], [terrain_label(slope_of.get(t, 0.0)) for t in terrains])
    axes[0].grid(alpha=0.3, axis="y")
    axes[0].set(ylabel="average power [W]", title="Table 4: closed loop, 0.133 m/s")
    axes[0].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3)
    papers = {"flat": pv.FT_FN_CLOSED_FLAT, "slope": pv.FT_FN_CLOSED_SLOPE}
    for ax, terrain, fig_no in ((axes[1], "flat", 17), (axes[2], "slope", 20)):
        rows = [r for r in t4 if r["terrain"] == terrain]
        where = terrain_label(slope_of.get(terrain, 0.0))
        _ft_panel(ax, rows, papers[terrain], f"Fig. {fig_no}: F_t/F_n, closed loop, {where}")
    _ft_legend(fig)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(out / "table4_fig17_fig20.png", dpi=120)
    plt.close(fig)


def make_plots(out: Path, t3, t4, fig10, traces, ft=()) -> None:
    plot_table3(out, t3)
    plot_traces(out, traces)
    plot_fig10(out, fig10)
    plot_table4(out, t4)
    plot_ft_numerical(out, list(ft))
