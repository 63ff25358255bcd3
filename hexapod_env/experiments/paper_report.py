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


def _groups(table: list[dict], group_keys: tuple[str, ...], field: str) -> dict:
    """{group key: {controller: row[field]}} over the QP controllers."""
    groups: dict[tuple, dict[str, float]] = {}
    for r in table:
        if r["controller"] in QP:
            groups.setdefault(tuple(r[k] for k in group_keys), {})[r["controller"]] = r[field]
    return groups


def _verdict(powers: dict[str, float]) -> str:
    """ "yes" when the energy QP has the lowest power, with its savings against the others."""
    best = min(powers, key=powers.get)
    mark = "yes" if best == "energy" else f"**no** (lowest: {best})"
    savings = ", ".join(
        f"vs {c} {_pct(powers['energy'], powers[c]):+.2f} %" for c in powers if c != "energy"
    )
    return f"{mark} ({savings})"


def order_text(powers: dict[str, float]) -> str:
    """The controllers from lowest to highest power, e.g. "energy < pinv < torque"."""
    return " < ".join(sorted(powers, key=powers.get))


def energy_lowest(table: list[dict], group_keys: tuple[str, ...]) -> bool:
    """Whether the energy QP has the lowest average power in every group."""
    return all(
        min(p, key=p.get) == "energy"
        for p in _groups(table, group_keys, "average_power_W").values()
    )


def ordering_lines(table: list[dict], group_keys: tuple[str, ...], label: str) -> list[str]:
    """Does the energy QP have the lowest average power in every group? One line per group,
    with the paper's verdict and savings beside ours where the paper gives the figures."""
    ours = _groups(table, group_keys, "average_power_W")
    paper = _groups(table, group_keys, "paper_power_W")
    lines = []
    for key, powers in ours.items():
        where = ", ".join(f"{k} {v}" for k, v in zip(group_keys, key, strict=True))
        line = f"- {label} {where}: energy QP lowest: {_verdict(powers)}"
        theirs = paper.get(key, {})
        if set(theirs) == set(powers) and all(isinstance(v, float) for v in theirs.values()):
            line += f"; paper: {_verdict(theirs)}"
        lines.append(line)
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


EQ2_READINGS = ("contact", "torque")
"""The two readings of eq. (2): minimum-norm contact forces (the default) and torques."""


def eq2_rows(rows: list[dict], t3: list[dict], t4: list[dict]) -> list[dict]:
    """Both readings of eq. (2) through Tables 3 and 4: per group, the pseudo-inverse power
    of each reading beside the paper's and the power ordering of the three QPs each gives."""
    other = {}
    for r in rows:
        if r["tag"] == "eq2_torque_table3":
            other[("table3", r["regime"], r["slope"], r["speed"])] = r
        elif r["tag"].startswith("eq2_torque_"):
            other[("table4", r["tag"].split("_")[-1])] = r
    out = []
    studies = (
        (t3, ("regime", "slope_deg", "speed"), "table3"),
        (t4, ("terrain",), "table4"),
    )
    for table, keys, study in studies:
        ours = _groups(table, keys, "average_power_W")
        paper = _groups(table, keys, "paper_power_W")
        for key, powers in ours.items():
            alt = other.get((study, *key))
            if alt is None or set(powers) != set(QP):
                continue
            powers_torque = {**powers, "pinv": alt["average_power"]}
            theirs = paper.get(key, {})
            out.append(
                {
                    "study": study,
                    "group": " ".join(str(k) for k in key),
                    "paper_pinv_W": theirs.get("pinv", ""),
                    "pinv_contact_W": powers["pinv"],
                    "pinv_torque_W": alt["average_power"],
                    "paper_order": order_text(theirs) if set(theirs) == set(QP) else "",
                    "order_contact": order_text(powers),
                    "order_torque": order_text(powers_torque),
                    "fallback_torque_reading": _fallbacks(alt),
                }
            )
    return out


def eq2_ft_rows(rows: list[dict], cfg) -> list[dict]:
    """F_t/F_n of LF and RH under both readings (Figs. 6, 9: numerical, quasi-static, slowest
    speed; Figs. 17, 20: closed loop), with the paper's values where its text gives them."""
    v0 = min(cfg.speeds)
    figures = (
        ("Fig. 6", "numerical", 0.0, pv.FT_FN_NUMERICAL_FLAT.get("pinv")),
        ("Fig. 9", "numerical", 20.0, None),
        ("Fig. 17", "closed", 0.0, pv.FT_FN_CLOSED_FLAT.get("pinv")),
        ("Fig. 20", "closed", cfg.closed_slope, pv.FT_FN_CLOSED_SLOPE.get("pinv")),
    )
    tags = {"numerical": ("table3", "eq2_torque_table3")}
    tags["closed"] = tuple(f"{a}_{t}" for a in ("table4", "eq2_torque") for t in ("flat", "slope"))
    out = []
    for fig, kind, slope, paper in figures:
        found = {
            r["pinv_variant"]: r
            for r in rows
            if r["controller"] == "pinv"
            and r["tag"] in tags[kind]
            and r["slope"] == slope
            and (kind == "closed" or (r["regime"] == "quasi_static" and r["speed"] == v0))
        }
        if set(found) != set(EQ2_READINGS):
            continue
        out.append(
            {
                "figure": fig,
                "slope_deg": slope,
                "paper_LF_RH": "" if paper is None else f"{paper[0]} / {paper[1]}",
                "contact_LF_RH": f"{found['contact']['ft_fn_LF']:.3f} / "
                f"{found['contact']['ft_fn_RH']:.3f}",
                "torque_LF_RH": f"{found['torque']['ft_fn_LF']:.3f} / "
                f"{found['torque']['ft_fn_RH']:.3f}",
            }
        )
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
    eq2 = eq2_rows(rows, t3, t4)
    eq2_ft = eq2_ft_rows(rows, cfg)
    _write_csv(out / "eq2_readings.csv", eq2)
    _write_csv(out / "eq2_readings_ft_fn.csv", eq2_ft)
    make_plots(out, t3, t4, fig10, traces, ft)
    summary = write_report(out, cfg, t3, t4, fig10, ft, kappa, sens, eq2, eq2_ft)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def eq2_lines(eq2: list[dict], eq2_ft: list[dict]) -> list[str]:
    """The report's section on the two readings of eq. (2)."""
    if not eq2:
        return []
    lines = ["## Pseudo-inverse: the two readings of eq. (2), side by side", ""]
    lines += [
        "`contact`: minimum-norm contact forces λ = (G_bᵀ)⁺ b_b, then τ from the joint rows",
        '(the default, `PseudoInverse(variant="contact")`); `torque`: eq. (2) as written, the',
        'minimum-norm torque (`variant="torque"`), which equals the torque QP wherever no',
        "inequality is active. Orders list the three QPs from lowest to highest power.",
        "",
    ]
    lines += md_table(
        eq2,
        [
            "study",
            "group",
            "paper_pinv_W",
            "pinv_contact_W",
            "pinv_torque_W",
            "paper_order",
            "order_contact",
            "order_torque",
        ],
    )
    for reading in EQ2_READINGS:
        col = f"order_{reading}"
        for study in ("table3", "table4"):
            sel = [r for r in eq2 if r["study"] == study and r["paper_order"]]
            same = sum(r[col] == r["paper_order"] for r in sel)
            lines.append(
                f"- `{reading}` reading, {study}: the paper's ordering in {same} of "
                f"{len(sel)} groups"
            )
        t4 = [r for r in eq2 if r["study"] == "table4" and r["paper_pinv_W"] != ""]
        dev = ", ".join(
            f"{r['group']} {r[f'pinv_{reading}_W']:.1f} W "
            f"({-_pct(r[f'pinv_{reading}_W'], r['paper_pinv_W']):+.1f} % vs the paper's "
            f"{r['paper_pinv_W']} W)"
            for r in t4
        )
        lines.append(f"- `{reading}` reading, Table 4 pseudo-inverse: {dev}")
    lines += ["", "F_t/F_n of the pseudo-inverse (LF / RH) under each reading:", ""]
    lines += md_table(
        eq2_ft, ["figure", "slope_deg", "paper_LF_RH", "contact_LF_RH", "torque_LF_RH"]
    )
    lines += [
        "",
        "The default stays `contact`: it is the reading that gives the paper's contact",
        "behaviour (Fig. 6's near-zero tangential ratio on flat ground, which only a",
        "minimum-norm force distribution has) and Table 3's ordering; the `torque` reading",
        "matches Table 4's pseudo-inverse power but, being the torque QP without constraints,",
        "gives the torque QP's tangential ratios and Table 3 ordering (see the lines above).",
        "The paper's own simulation can hardly have used both; which it used cannot be told",
        "from its text. Both stay reachable (`PseudoInverse(variant=...)`,",
        "`WalkerConfig(pinv_variant=...)`).",
        "",
    ]
    return lines


DIFFERENCES = [
    "## Differences from the paper: where their causes are measured",
    "",
    "Beyond the two readings of eq. (2) above, the causes of the other differences (Table 3's",
    "margins on 20°, the energy QP's F_t/F_n in Figs. 6 and 17, the Joule floor of the",
    "objective) are measured outside this campaign, by `benchmarks/paper_differences.py` and",
    "`benchmarks/min_joule_sweep.py`; their tables, with the commands that made them and the",
    "paper's values beside ours, are in the repository's",
    "`docs/paper_results/investigations/README.md`.",
    "",
]
"""Report section pointing to the measured causes of the differences from the paper."""


def write_report(out, cfg, t3, t4, fig10, ft, kappa, sens, eq2=(), eq2_ft=()) -> dict:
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
        + ", ".join(f"{c} {v}" for c, v in pv.FT_FN_CLOSED_FLAT.items())
        + "; closed loop 10° (Fig. 20, order assumed as Fig. 17's): "
        + ", ".join(f"{c} {v}" for c, v in pv.FT_FN_CLOSED_SLOPE.items())
        + f"; numerical 20° (Fig. 9): torque RH {pv.FT_FN_NUMERICAL_SLOPE_RH_TORQUE}",
        "",
    ]
    lines += eq2_lines(list(eq2), list(eq2_ft))
    lines += DIFFERENCES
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
        "numerical_energy_lowest": energy_lowest(t3, ("regime", "slope_deg", "speed")),
        "closed_energy_lowest": energy_lowest(t4, ("terrain",)),
    }
    return summary


__all__ = ["write_results"]
