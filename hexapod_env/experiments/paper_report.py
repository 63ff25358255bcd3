"""Write the paper campaign's results: CSV per figure, Markdown report, PNG plots."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from hexapod_env.experiments import paper_values as pv

QP = ("energy", "torque", "pinv")


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def _fallbacks(row: dict) -> int:
    ok = {"solved", "held", "not_applicable"}
    return sum(n for s, n in row["solver_status"].items() if s not in ok)


def _pct(a: float, b: float) -> float:
    """Saving of a against b [%]: (b − a) / b."""
    return 100.0 * (b - a) / b if b else float("nan")


def _paper_index(speed: float) -> int | None:
    for i, v in enumerate(pv.SPEEDS):
        if abs(v - speed) < 1e-9:
            return i
    return None


def table3_rows(rows: list[dict]) -> list[dict]:
    out = []
    for r in rows:
        if r["tag"] != "table3":
            continue
        i = _paper_index(r["speed"])
        key = (r["slope"], r["controller"])
        out.append(
            {
                "regime": r["regime"],
                "slope_deg": r["slope"],
                "speed": r["speed"],
                "controller": r["controller"],
                "average_power_W": r["average_power"],
                "cot": r["cot"],
                "paper_power_W": pv.TABLE3_POWER[key][i] if i is not None else "",
                "paper_cot": pv.TABLE3_COT[key][i] if i is not None else "",
                "fallback_steps": _fallbacks(r),
            }
        )
    return out


def closed_rows(rows: list[dict], tag_prefix: str) -> list[dict]:
    out = []
    for r in rows:
        if not r["tag"].startswith(tag_prefix):
            continue
        terrain = r["tag"].split("_")[-1]
        paper = pv.TABLE4.get((terrain, r["controller"]), ("", ""))
        out.append(
            {
                "terrain": terrain,
                "slope_deg": r["slope"],
                "controller": r["controller"],
                "average_power_W": r["average_power"],
                "cot": r["cot"],
                "average_speed": r["average_speed"],
                "max_slip_m": r["max_slip"],
                "stop_reason": r["stop_reason"],
                "paper_power_W": paper[0],
                "paper_cot": paper[1],
                "ft_fn_LF": r["ft_fn_LF"],
                "ft_fn_RH": r["ft_fn_RH"],
                "fallback_steps": _fallbacks(r),
            }
        )
    return out


def ordering_lines(table: list[dict], group_keys: tuple[str, ...], label: str) -> list[str]:
    """Does the energy QP have the lowest average power in every group? One line per group."""
    groups: dict[tuple, dict[str, float]] = {}
    for r in table:
        groups.setdefault(tuple(r[k] for k in group_keys), {})[r["controller"]] = r[
            "average_power_W"
        ]
    lines = []
    for key, powers in groups.items():
        qp = {c: p for c, p in powers.items() if c in QP}
        best = min(qp, key=qp.get)
        mark = "yes" if best == "energy" else f"**no** (lowest: {best})"
        savings = ", ".join(
            f"vs {c} {_pct(qp['energy'], qp[c]):+.2f} %" for c in qp if c != "energy"
        )
        where = ", ".join(f"{k} {v}" for k, v in zip(group_keys, key, strict=True))
        lines.append(f"- {label} {where}: energy QP lowest: {mark} ({savings})")
    return lines


def md_table(rows: list[dict], cols: list[str]) -> list[str]:
    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in cols) + " |" for r in rows]
    return lines


def variant_rows(rows, t4, tag: str, field: str, nominal: float) -> list[dict]:
    """Closed-loop flat rows of a parameter study, followed by the nominal Table 4 rows."""

    def row(r, value, power):
        return {
            "controller": r["controller"],
            field: value,
            "average_power_W": power,
            "cot": r["cot"],
        }

    out = [row(r, r[field], r["average_power"]) for r in rows if r["tag"] == tag]
    out += [
        row(r, nominal, r["average_power_W"])
        for r in t4
        if r["terrain"] == "flat" and r["controller"] in QP
    ]
    return out


def write_results(out: Path, cfg, rows: list[dict]) -> dict:
    """Write every CSV, the report and the plots; returns the headline summary."""
    from hexapod_env.experiments.paper_plots import make_plots

    t3 = table3_rows(rows)
    t4 = closed_rows(rows, "table4")
    fig10 = [
        {
            "speed": r["speed"],
            "slope_deg": r["slope"],
            "controller": r["controller"],
            "cot": r["cot"],
            "average_power_W": r["average_power"],
            "fallback_steps": _fallbacks(r),
        }
        for r in rows
        if r["tag"] == "fig10"
    ]
    kappa = variant_rows(rows, t4, "kappa", "kappa", 0.0)
    sens = variant_rows(rows, t4, "sensitivity", "resistance_scale", 1.0)
    ft = [
        {
            "study": f"numerical ({r['regime']})",
            "slope_deg": r["slope"],
            "speed": r["speed"],
            "controller": r["controller"],
            "ft_fn_LF": r["ft_fn_LF"],
            "ft_fn_RH": r["ft_fn_RH"],
        }
        for r in rows
        if r["tag"] == "table3" and r["speed"] == min(cfg.speeds)
    ]
    ft += [
        {
            "study": "closed",
            "slope_deg": r["slope_deg"],
            "speed": cfg.closed_speed,
            "controller": r["controller"],
            "ft_fn_LF": r["ft_fn_LF"],
            "ft_fn_RH": r["ft_fn_RH"],
        }
        for r in t4
    ]
    traces = [r for r in rows if "trace_data" in r]
    _write_csv(out / "table3_numerical.csv", t3)
    _write_csv(out / "table4_closed_loop.csv", t4)
    _write_csv(out / "fig10_cot_vs_slope.csv", fig10)
    _write_csv(out / "ft_fn_LF_RH.csv", ft)
    _write_csv(out / "kappa_extension.csv", kappa)
    _write_csv(out / "motor_sensitivity.csv", sens)
    trace_rows = []
    for r in traces:
        for t, p, e in zip(
            r["trace_data"]["time"],
            r["trace_data"]["power"],
            r["trace_data"]["energy"],
            strict=True,
        ):
            trace_rows.append(
                {
                    "study": r["kind"],
                    "tag": r["tag"],
                    "slope_deg": r["slope"],
                    "speed": r["speed"],
                    "controller": r["controller"],
                    "time_s": t,
                    "power_W": p,
                    "energy_J": e,
                }
            )
    _write_csv(out / "traces_power_energy.csv", trace_rows)
    make_plots(out, t3, t4, fig10, traces)
    summary = write_report(out, cfg, t3, t4, fig10, ft, kappa, sens)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def write_report(out, cfg, t3, t4, fig10, ft, kappa, sens) -> dict:
    lines = ["# Paper reproduction: energy QP against torque QP, pseudo-inverse and PD", ""]
    lines += [f"Campaign settings: `{json.dumps(cfg.__dict__)}`", ""]
    lines += ["## Table 3 / Figs. 4, 7: numerical study (kinematic replay, ideal drives)", ""]
    lines += [
        "Regimes: `quasi_static` distributes gravity alone (q̈_d = 0, no velocity terms) while the",
        "power uses the planned joint velocities: the regime Table 3's constant CoT implies.",
        "`dynamic` replays the full eq. (1) with the planned accelerations (continuous trunk",
        "motion); the swing legs' inertia then adds power that grows faster than v.",
        "",
    ]
    lines += md_table(
        t3,
        [
            "regime",
            "slope_deg",
            "speed",
            "controller",
            "average_power_W",
            "paper_power_W",
            "cot",
            "paper_cot",
            "fallback_steps",
        ],
    )
    lines += [""] + ordering_lines(t3, ("regime", "slope_deg", "speed"), "numerical") + [""]
    lines += ["## Fig. 10: CoT against slope", ""]
    lines += md_table(fig10, ["speed", "slope_deg", "controller", "cot", "fallback_steps"])
    lines += ["", "## Table 4 / Figs. 16, 19: closed loop in MuJoCo", ""]
    lines += md_table(
        t4,
        [
            "terrain",
            "controller",
            "average_power_W",
            "paper_power_W",
            "cot",
            "paper_cot",
            "average_speed",
            "max_slip_m",
            "stop_reason",
        ],
    )
    lines += (
        [""]
        + ordering_lines([r for r in t4 if r["controller"] in QP], ("terrain",), "closed loop")
        + [""]
    )
    pd_lines = []
    for terrain in ("flat", "slope"):
        e = next((r for r in t4 if r["terrain"] == terrain and r["controller"] == "energy"), None)
        p = next((r for r in t4 if r["terrain"] == terrain and r["controller"] == "pd"), None)
        if e and p:
            pd_lines.append(
                f"- {terrain}: energy QP {e['average_power_W']:.1f} W against PD "
                f"{p['average_power_W']:.1f} W: saving "
                f"{_pct(e['average_power_W'], p['average_power_W']):+.2f} % "
                f"(paper, hardware: {pv.FIG22_SAVING} %)"
            )
    lines += ["## Fig. 22 analogue: energy QP against position control (closed loop)", ""]
    lines += pd_lines + [""]
    lines += ["## Figs. 6, 9, 17, 20: F_t/F_n of the LF and RH legs (average over stance)", ""]
    lines += md_table(ft, ["study", "slope_deg", "speed", "controller", "ft_fn_LF", "ft_fn_RH"])
    lines += [
        "",
        "Paper, numerical flat (Fig. 6): "
        + ", ".join(f"{c} {v}" for c, v in pv.FT_FN_NUMERICAL_FLAT.items())
        + "; closed loop flat (Fig. 17): "
        + ", ".join(f"{c} {v}" for c, v in pv.FT_FN_CLOSED_FLAT.items()),
        "",
    ]
    lines += ["## Extension: regeneration κ (closed loop, flat)", ""]
    lines += md_table(kappa, ["controller", "kappa", "average_power_W", "cot"])
    lines += ["", "## Sensitivity to the winding resistance R (closed loop, flat)", ""]
    lines += md_table(sens, ["controller", "resistance_scale", "average_power_W", "cot"])
    lines += [
        "",
        "Files: `table3_numerical.csv`, `fig10_cot_vs_slope.csv`, "
        "`table4_closed_loop.csv`, `ft_fn_LF_RH.csv`, `traces_power_energy.csv`, "
        "`kappa_extension.csv`, `motor_sensitivity.csv`, and the PNG plots.",
        "",
    ]
    (out / "report.md").write_text("\n".join(lines))
    summary = {
        "table3": t3,
        "table4": t4,
        "numerical_energy_lowest": all(
            "yes" in s for s in ordering_lines(t3, ("regime", "slope_deg", "speed"), "")
        ),
        "closed_energy_lowest": all(
            "yes" in s
            for s in ordering_lines([r for r in t4 if r["controller"] in QP], ("terrain",), "")
        ),
    }
    return summary


__all__ = ["write_results"]
