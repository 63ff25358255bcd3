"""Reproduce the paper's experiments: numerical study (Table 3, Figs. 4–10) and closed loop
(Table 4, Figs. 16–20, 22), energy QP against torque QP, pseudo-inverse and PD.

Every experiment is a :class:`Job` run in a worker process; :func:`run_campaign` writes the
results folder (CSV per figure, ``report.md``, PNG plots, ``config.json``).
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexapod_env.experiments.replay import replay
from hexapod_env.experiments.runners import LocalRunner
from hexapod_env.model.motors import DEFAULT_MOTORS, IDEAL_MOTORS
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

LEGS_OF_INTEREST = {"LF": 0, "RH": 5}
"""The two legs the paper analyses (Figs. 6, 9, 17, 20)."""
TRACE_STEP = 10
"""Down-sampling of stored traces [physics steps] (10 ms)."""


@dataclass(frozen=True)
class CampaignConfig:
    """What the campaign runs.

    Attributes:
        speeds: Commanded speeds of the numerical study [m/s] (Table 3).
        slopes: Slopes of the CoT-against-slope study [deg] (Fig. 10).
        fig10_speeds: Speeds of the CoT-against-slope study [m/s].
        trace_speeds: Speeds whose power traces are plotted (Figs. 5, 8) [m/s].
        numerical_phases: Gait phases replayed per numerical run [-].
        closed_speed: Commanded speed of the closed-loop study [m/s] (paper: 0.133 achieved).
        closed_slope: Slope of the closed-loop slope run [deg] (paper: 10).
        closed_phases: Gait phases walked per closed-loop run [-].
        body_motion: Trunk profile of the dynamic numerical regime: "continuous" (default; the
            paper's rest-to-rest S-curve needs 6–18 m/s² at 0.3–0.5 m/s, beyond friction) or
            "stop_and_go". The quasi-static regime and the closed loop use "stop_and_go".
        regimes: Numerical regimes to run for Table 3 ("quasi_static", "dynamic").
        kappa_extension: Regeneration fraction of the κ > 0 extension row [-].
        sensitivity: Joule-resistance scale factors for the motor-constant sensitivity [-].
        workers: Worker processes.
    """

    speeds: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5)
    slopes: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0)
    fig10_speeds: tuple[float, ...] = (0.3, 0.5)
    trace_speeds: tuple[float, ...] = (0.1, 0.3, 0.5)
    numerical_phases: int = 6
    closed_speed: float = 0.133
    closed_slope: float = 10.0
    closed_phases: int = 10
    body_motion: str = "continuous"
    regimes: tuple[str, ...] = ("quasi_static", "dynamic")
    kappa_extension: float = 0.5
    sensitivity: tuple[float, ...] = (0.5, 2.0)
    workers: int = 2

    @classmethod
    def quick(cls) -> CampaignConfig:
        """A reduced campaign (one speed, one slope, short walks) for tests and smoke runs."""
        return cls(
            speeds=(0.1,),
            slopes=(0.0,),
            fig10_speeds=(0.1,),
            trace_speeds=(0.1,),
            numerical_phases=2,
            closed_phases=2,
            sensitivity=(2.0,),
        )


@dataclass(frozen=True)
class Job:
    """One experiment run.

    Attributes:
        kind: "numerical" (kinematic replay) or "closed" (MuJoCo closed loop).
        regime: Numerical study only: "quasi_static" (gravity alone, the regime Table 3's
            linear power-speed relation implies) or "dynamic" (full eq. 1 with q̈_d).
        controller: energy, torque, pinv or pd. speed [m/s]. slope [deg].
        phases: Gait phases. kappa: Regeneration fraction. resistance_scale: Factor on R.
        tag: Which study the job belongs to. trace: Keep down-sampled traces.
        pinv_variant: Reading of eq. (2) for the pseudo-inverse (``"contact"``: minimum-norm
            contact forces, the default; ``"torque"``: minimum-norm torque).
    """

    kind: str
    controller: str
    speed: float
    slope: float
    phases: int
    body_motion: str = "stop_and_go"
    regime: str = "quasi_static"
    kappa: float = 0.0
    resistance_scale: float = 1.0
    tag: str = ""
    trace: bool = False
    pinv_variant: str = "contact"
    extra: dict = field(default_factory=dict)


def _mean_ratio(forces: np.ndarray, stance: np.ndarray, rot: np.ndarray, leg: int) -> float:
    """Average F_t/F_n of a leg over the steps where it stands and carries > 1 N."""
    local = forces[:, leg] @ rot
    fn = local[:, 2]
    mask = stance[:, leg] & (fn > 1.0)
    if not mask.any():
        return float("nan")
    return float(np.mean(np.hypot(local[mask, 0], local[mask, 1]) / fn[mask]))


def run_job(job: Job) -> dict:
    """Run one experiment and return its row (plus traces when asked)."""
    from hexapod_env.control.problem import contact_frame
    from hexapod_env.model.robot import terrain_normal

    planner = PlannerConfig(speed=job.speed, slope_deg=job.slope, body_motion=job.body_motion)
    rot = contact_frame(terrain_normal(job.slope))
    row = dataclasses.asdict(job)
    row.pop("extra")
    options = {"variant": job.pinv_variant} if job.controller == "pinv" else {}
    if job.kind == "numerical":
        motors = IDEAL_MOTORS
        res = replay(
            planner,
            job.controller,
            job.phases,
            motors=motors,
            kappa=job.kappa,
            quasi_static=job.regime == "quasi_static",
            controller_options=options,
        )
        forces, stance, time, power = res.forces, res.stance, res.time, res.power
        energy = np.cumsum(power) * (time[1] - time[0])
        row.update(
            average_power=res.average_power,
            cot=res.cot,
            distance=res.distance,
            solver_status=res.solver_status,
            stop_reason="",
        )
    else:
        motors = DEFAULT_MOTORS.scaled(resistance=job.resistance_scale)
        walker = Walker(
            planner,
            WalkerConfig(
                controller=job.controller,
                kappa=job.kappa,
                motors=motors,
                record=True,
                pinv_variant=job.pinv_variant,
            ),
        )
        res = walker.run_phases(job.phases)
        tr = res.traces.arrays()
        forces, stance, time, power, energy = (
            tr["contact_forces"],
            tr["stance"],
            tr["time"],
            tr["power"],
            tr["energy"],
        )
        row.update(
            average_power=res.average_power,
            cot=res.cot,
            distance=res.distance,
            average_speed=res.average_speed,
            solver_status=res.solver_status,
            stop_reason=res.stop_reason,
            max_slip=res.max_slip,
        )
    for name, leg in LEGS_OF_INTEREST.items():
        row[f"ft_fn_{name}"] = _mean_ratio(forces, stance, rot, leg)
    if job.trace:
        sl = slice(None, None, TRACE_STEP)
        row["trace_data"] = {
            "time": time[sl].tolist(),
            "power": power[sl].tolist(),
            "energy": energy[sl].tolist(),
        }
    return row


def campaign_jobs(cfg: CampaignConfig) -> list[Job]:
    """Every job of the campaign, tagged by the study it feeds."""
    qp = ("energy", "torque", "pinv")
    jobs = []
    for regime in cfg.regimes:
        motion = "stop_and_go" if regime == "quasi_static" else cfg.body_motion
        for slope in (0.0, 20.0):
            for v in cfg.speeds:
                for c in qp:
                    trace = regime == "quasi_static" and v in cfg.trace_speeds
                    jobs.append(
                        Job(
                            "numerical",
                            c,
                            v,
                            slope,
                            cfg.numerical_phases,
                            motion,
                            regime=regime,
                            tag="table3",
                            trace=trace,
                        )
                    )
    # The other reading of eq. (2), minimum-norm torque, through both tables (issue 20).
    for regime in cfg.regimes:
        motion = "stop_and_go" if regime == "quasi_static" else cfg.body_motion
        for slope in (0.0, 20.0):
            for v in cfg.speeds:
                jobs.append(
                    Job(
                        "numerical",
                        "pinv",
                        v,
                        slope,
                        cfg.numerical_phases,
                        motion,
                        regime=regime,
                        tag="eq2_torque_table3",
                        pinv_variant="torque",
                    )
                )
    for v in cfg.fig10_speeds:
        for slope in cfg.slopes:
            for c in qp:
                jobs.append(Job("numerical", c, v, slope, cfg.numerical_phases, tag="fig10"))
    for terrain, slope in (("flat", 0.0), ("slope", cfg.closed_slope)):
        for c in (*qp, "pd"):
            jobs.append(
                Job(
                    "closed",
                    c,
                    cfg.closed_speed,
                    slope,
                    cfg.closed_phases,
                    tag=f"table4_{terrain}",
                    trace=True,
                )
            )
        jobs.append(
            Job(
                "closed",
                "pinv",
                cfg.closed_speed,
                slope,
                cfg.closed_phases,
                tag=f"eq2_torque_{terrain}",
                pinv_variant="torque",
            )
        )

    def flat_closed(c: str, **kw) -> Job:
        return Job("closed", c, cfg.closed_speed, 0.0, cfg.closed_phases, **kw)

    for c in qp:
        jobs.append(flat_closed(c, kappa=cfg.kappa_extension, tag="kappa"))
        jobs += [flat_closed(c, resistance_scale=x, tag="sensitivity") for x in cfg.sensitivity]
    return jobs


def run_campaign(
    out_dir: str | os.PathLike,
    cfg: CampaignConfig,
    progress: bool = True,
    runner=None,
    record: dict | None = None,
) -> dict:
    """Run every job and write the results folder.

    Args:
        runner: An :mod:`hexapod_env.experiments.runners` runner (default: ``cfg.workers``
            local processes).
            Each finished job is appended to ``jobs.jsonl`` as it arrives.
        record: The folder's provenance
            (:func:`hexapod_env.experiments.provenance.run_record`), written as
            ``run.json`` first (default: one made here, without a command line).
    """
    from hexapod_env.experiments.paper_report import write_results
    from hexapod_env.experiments.provenance import run_record, write_run_record

    out = Path(out_dir)
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"results folder {out} exists and is not empty; choose another")
    out.mkdir(parents=True, exist_ok=True)
    write_run_record(out, record or run_record([], None, None))
    jobs = campaign_jobs(cfg)
    (out / "config.json").write_text(
        json.dumps(
            {
                "campaign": dataclasses.asdict(cfg),
                "jobs": len(jobs),
                "note": "deterministic (no random draws); motors: hexapod_env/model/motors.py",
            },
            indent=2,
        )
    )
    # Longest jobs first keeps every worker busy to the end.
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i].phases / jobs[i].speed)
    runner = runner or LocalRunner(cfg.workers)
    log = (out / "jobs.jsonl").open("a")

    def keep(k: int, row: dict) -> None:
        log.write(json.dumps({"job": order[k], **row}, default=_jsonable) + "\n")
        log.flush()

    with runner, log:
        done, failures = runner.map(
            run_job,
            [jobs[i] for i in order],
            desc="paper campaign",
            progress=progress,
            on_result=keep,
        )
    if failures:
        (out / "failures.json").write_text(
            json.dumps([dataclasses.asdict(f) for f in failures], indent=2)
        )
        raise RuntimeError(
            f"{len(failures)} of {len(jobs)} campaign jobs failed (see {out / 'failures.json'}); "
            f"the finished ones are in {out / 'jobs.jsonl'}"
        )
    rows: list[dict | None] = [None] * len(jobs)
    for k, row in enumerate(done):
        rows[order[k]] = row
    summary = write_results(out, cfg, rows)
    return summary


__all__ = ["CampaignConfig", "Job", "campaign_jobs", "run_campaign", "run_job"]


def _jsonable(x):
    """numpy values in a job's row, for the streamed ``jobs.jsonl``."""
    return x.tolist() if hasattr(x, "tolist") else str(x)
