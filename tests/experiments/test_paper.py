"""The paper campaign end to end on a reduced configuration."""

import csv
import json

import numpy as np
import pytest

from hexapod_env.experiments.paper import CampaignConfig, campaign_jobs, run_campaign


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "run"
    summary = run_campaign(out, CampaignConfig.quick(), progress=False)
    return out, summary


def read_csv(path):
    with path.open() as f:
        return list(csv.DictReader(f))


def test_files_appear(campaign):
    out, _ = campaign
    for name in (
        "report.md",
        "config.json",
        "summary.json",
        "table3_numerical.csv",
        "table4_closed_loop.csv",
        "fig10_cot_vs_slope.csv",
        "ft_fn_LF_RH.csv",
        "traces_power_energy.csv",
        "kappa_extension.csv",
        "motor_sensitivity.csv",
        "fig4_flat_power_cot.png",
        "fig16_flat_energy.png",
        "fig10_cot_vs_slope.png",
        "table4_fig17_fig20.png",
        "fig5_flat_instantaneous_power.png",
        "fig6_ft_fn_numerical.png",
        "fig9_ft_fn_numerical.png",
        "eq2_readings.csv",
        "eq2_readings_ft_fn.csv",
    ):
        assert (out / name).exists(), name
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["jobs"] == len(campaign_jobs(CampaignConfig.quick()))
    run = json.loads((out / "run.json").read_text())  # how the folder was made (issue 21)
    assert run["package"] == "hexapod-env" and "git_commit" in run and run["env_id"] is None


def test_numbers_finite_and_consistent_with_report(campaign):
    out, summary = campaign
    report = (out / "report.md").read_text()
    t3 = read_csv(out / "table3_numerical.csv")
    t4 = read_csv(out / "table4_closed_loop.csv")
    assert len(t3) == 12 and len(t4) == 8  # 2 regimes x 2 slopes x 3 controllers
    for row in t3 + t4:
        p, cot = float(row["average_power_W"]), float(row["cot"])
        assert np.isfinite(p) and p > 0 and np.isfinite(cot) and cot > 0
        assert f"{p:.4g}" in report and f"{cot:.4g}" in report
    for row in t4:
        assert row["stop_reason"] == ""
    assert [r["average_power_W"] for r in summary["table4"]] == [
        pytest.approx(float(r["average_power_W"])) for r in t4
    ]


def test_existing_folder_is_never_overwritten(campaign):
    out, _ = campaign
    with pytest.raises(FileExistsError):
        run_campaign(out, CampaignConfig.quick(), progress=False)


def test_both_readings_of_eq2_are_side_by_side(campaign):
    """Issue 20: the pseudo-inverse read as minimum-norm torque goes through both tables and
    the F_t/F_n figures beside the default minimum-norm contact forces."""
    out, _ = campaign
    rows = read_csv(out / "eq2_readings.csv")
    groups = {(r["study"], r["group"]) for r in rows}
    assert ("table4", "flat") in groups and ("table4", "slope") in groups
    assert sum(r["study"] == "table3" for r in rows) == 4  # 2 regimes x 2 slopes, one speed
    for r in rows:
        assert float(r["pinv_contact_W"]) != float(r["pinv_torque_W"])
        assert r["paper_order"] == "energy < pinv < torque"
    figures = {r["figure"]: r for r in read_csv(out / "eq2_readings_ft_fn.csv")}
    assert set(figures) == {"Fig. 6", "Fig. 9", "Fig. 17", "Fig. 20"}
    contact_lf = float(figures["Fig. 6"]["contact_LF_RH"].split("/")[0])
    torque_lf = float(figures["Fig. 6"]["torque_LF_RH"].split("/")[0])
    assert contact_lf < 0.01 < 0.2 < torque_lf  # no internal forces vs the torque QP's
    report = (out / "report.md").read_text()
    assert "two readings of eq. (2)" in report
    assert "; paper: yes (vs torque" in report  # the paper's verdict beside ours
