"""evaluate.py / train.py as a user meets them with other people's or broken files: run.json
provenance, tuned constants under other env kwargs, bad model and statistics files, code in
pickles, the shipped files' manifest, and the tuning budget note (issue 21, points 8, 9, 11, 13).
"""

import hashlib
import json
import pickle
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_COMPARE

from hexapod_env.rl import evaluate_cli as evaluate
from hexapod_env.rl import train_cli as train

ROOT = Path(__file__).resolve().parents[2]
"""The repository root (the shims train.py and evaluate.py, README.md, agents/)."""
ENV = "hexapod_env/ElSpiderBody-v0"
SHIPPED = ROOT / "agents" / "pretrained" / "ElSpiderBody-v0"
CLI = [*TINY_COMPARE, "--env", ENV]


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def policy_copy(folder: Path, files=("model.zip", "vecnormalize.pkl", "vecnormalize.npz")) -> Path:
    """A user's copy of the shipped Body-v0 policy (no manifest): returns its model.zip."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in files:
        shutil.copy(SHIPPED / name, folder / name)
    return folder / "model.zip"


# --- point 8: provenance -------------------------------------------------------------------


def test_compare_records_how_its_results_were_made(tmp_path, monkeypatch):
    from importlib.metadata import version

    from matplotlib.figure import Figure

    titles = []
    save = Figure.savefig

    def spy(fig, *a, **kw):
        titles.append(fig.get_suptitle())
        return save(fig, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", spy)
    out = tmp_path / "cmp"
    kwargs = {"qp_every": 4, "friction": 0.5}
    argv = [*CLI, "--env-kwargs", json.dumps(kwargs), "--out", str(out)]
    assert evaluate.main(argv) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["command"] == ["evaluate.py", *argv]
    assert run["env_id"] == ENV and run["env_kwargs"] == kwargs
    model, stats = run["files"]["model"], run["files"]["vecnormalize"]
    assert model == {"path": str(SHIPPED / "model.zip"), "sha256": digest(SHIPPED / "model.zip")}
    assert stats["path"] == str(SHIPPED / "vecnormalize.npz")  # the code-free file by default
    assert stats["sha256"] == digest(SHIPPED / "vecnormalize.npz")
    assert run["package_version"] == version("hexapod-env")
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    assert run["git_commit"].split("+")[0] == head
    text = json.dumps(kwargs, sort_keys=True)
    assert f"Env kwargs: `{text}`" in (out / "summary.md").read_text()
    assert len(titles) == 4 and all(t == f"{ENV} {text}" for t in titles)


def test_run_json_without_git_records_null_and_the_run_goes_on(tmp_path, monkeypatch):
    import hexapod_env.experiments.provenance as prov

    monkeypatch.setattr(prov, "SOURCE_ROOT", tmp_path / "installed-copy")  # no .git there
    out = tmp_path / "cmp"
    assert evaluate.main([*CLI, "--out", str(out)]) == 0
    assert json.loads((out / "run.json").read_text())["git_commit"] is None
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # a checkout, but no git program
    assert prov.git_commit(ROOT) is None


def tuned_file(folder: Path, **extra) -> Path:
    folder.mkdir(parents=True)
    rows = [{"speed": 0.1, "slope": 0.0, "action": [0.0, 0.0, 0.0, 0.0]}]
    (folder / "tuned_actions.json").write_text(
        json.dumps({"env_id": ENV, **extra, "settings": rows})
    )
    return folder


def test_tuned_from_refuses_constants_tuned_under_other_env_kwargs(tmp_path):
    mu5 = tuned_file(tmp_path / "mu05", env_kwargs={"friction": 0.5})
    old = tuned_file(tmp_path / "old")  # written before the kwargs were recorded
    with pytest.raises(SystemExit, match=r'tuned under --env-kwargs \{"friction": 0.5\}'):
        evaluate.main([*CLI, "--tuned-from", str(mu5), "--out", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match="does not record the env kwargs"):
        evaluate.main([*CLI, "--tuned-from", str(old), "--out", str(tmp_path / "b")])
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    out = tmp_path / "c"
    kw = ["--env-kwargs", json.dumps({"friction": 0.5})]
    assert evaluate.main([*CLI, *kw, "--tuned-from", str(mu5), "--out", str(out)]) == 0
    saved = json.loads((out / "tuned_actions.json").read_text())
    assert saved["env_kwargs"] == {"friction": 0.5}
    run = json.loads((out / "run.json").read_text())
    assert run["files"]["tuned_from"]["sha256"] == digest(mu5 / "tuned_actions.json")


# --- point 9: bad model files ------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncated", "random"])
def test_a_broken_model_is_refused_before_any_episode(tmp_path, damage):
    model = policy_copy(tmp_path / "p")
    data = model.read_bytes()
    rng = np.random.default_rng(0)
    bad = data[: len(data) // 2] if damage == "truncated" else rng.bytes(len(data))
    model.write_bytes(bad)
    out = tmp_path / "cmp"
    with pytest.raises(SystemExit, match=rf"model {model} is not a loadable PPO or SAC model"):
        evaluate.main([*CLI, "--model", str(model), "--out", str(out)])
    assert not out.exists()


def test_garbage_statistics_are_refused_naming_the_file(tmp_path):
    model = policy_copy(tmp_path / "p")
    pkl, npz = model.with_name("vecnormalize.pkl"), model.with_name("vecnormalize.npz")
    pkl.write_bytes(b"garbage, not a pickle\n" * 10)
    npz.write_bytes(b"garbage, not an npz\n" * 10)
    for flags, bad in [((), npz), (("--vecnormalize", str(pkl)), pkl)]:
        out = tmp_path / f"cmp-{bad.suffix[1:]}"
        with pytest.raises(SystemExit, match=f"statistics file {bad.resolve()} is not"):
            evaluate.main([*CLI, "--model", str(model), *flags, "--out", str(out)])
        assert not out.exists()
    # A well-formed .npz with a NaN mean would feed the policy NaN observations.
    with np.load(SHIPPED / "vecnormalize.npz") as z:
        fields = {k: z[k] for k in z.files}
    fields["mean"][0] = np.nan
    np.savez(npz, **fields)
    with pytest.raises(SystemExit, match=f"statistics file {npz.resolve()}: mean and var must"):
        evaluate.main([*CLI, "--model", str(model), "--out", str(tmp_path / "nan")])
    # A zero variance with a zero epsilon divides by zero: NaN or inf observations. And a NaN
    # epsilon.
    for var0, eps in [(0.0, 0.0), (1.0, np.nan)]:
        fields["mean"][0], fields["var"][0], fields["epsilon"] = 0.0, var0, eps
        np.savez(npz, **fields)
        with pytest.raises(SystemExit, match="var \\+ epsilon > 0 for every entry"):
            evaluate.main([*CLI, "--model", str(model), "--out", str(tmp_path / "zero")])
        assert not (tmp_path / "zero").exists()


def test_resume_from_a_zip_with_an_edited_data_entry_is_refused(tmp_path, capsys):
    model = policy_copy(tmp_path / "p")
    edited = tmp_path / "p" / "edited.zip"
    with zipfile.ZipFile(model) as zin, zipfile.ZipFile(edited, "w") as zout:
        for name in zin.namelist():
            entry = zin.read(name)
            if name == "data":
                data = json.loads(entry)
                del data["policy_class"]
                entry = json.dumps(data).encode()
            zout.writestr(name, entry)
    run = tmp_path / "run"
    argv = ["--env", ENV, "--run-dir", str(run), "--total-steps", "8", "--n-envs", "1"]
    with pytest.raises(SystemExit, match=rf"--resume {edited}: not a loadable PPO model"):
        train.main([*argv, "--resume", str(edited), "--no-progress"])
    assert not run.exists()
    # A garbage vecnormalize.pkl beside a good zip: the file is named.
    pkl = model.with_name("vecnormalize.pkl")
    pkl.write_bytes(b"123\n" * 20)
    with pytest.raises(SystemExit, match=rf"statistics file {pkl} does not load"):
        train.main([*argv, "--resume", str(model), "--no-progress"])
    assert not run.exists()


# --- point 11: the tuning budget -----------------------------------------------------------


def test_tune_below_the_scan_budget_says_so_and_the_bar_counts_candidates(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = [a for a in CLI if a != "--no-progress"]
    assert evaluate.main([*argv, "--tune", "3", "--tune-steps", "1", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "--tune 3 is below the 18 candidates the coordinate scan of this 4-D action" in err
    bar = [line for line in err.replace("\r", "\n").splitlines() if line.startswith("tuning")]
    assert bar and "3/3" in bar[-1] and "candidate" in bar[-1]
    assert "below the 18 candidates" in json.loads((out / "run.json").read_text())["tuning_note"]


# --- point 13: safe loading ----------------------------------------------------------------


class RunsCode:
    """A 'statistics' pickle that writes a file when unpickled (what an attacker's would do)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def test_the_default_path_never_unpickles_statistics(tmp_path):
    marker = tmp_path / "code-ran"
    model = policy_copy(tmp_path / "p")
    with open(model.with_name("vecnormalize.pkl"), "wb") as f:
        pickle.dump(RunsCode(marker), f)
    # Beside its .npz: the npz is read, the pickle never opened.
    out = tmp_path / "cmp"
    assert evaluate.main([*CLI, "--model", str(model), "--out", str(out)]) == 0
    assert not marker.exists()
    run = json.loads((out / "run.json").read_text())
    assert run["files"]["vecnormalize"]["path"].endswith("vecnormalize.npz")
    # Alone: refused, and still not unpickled.
    model.with_name("vecnormalize.npz").unlink()
    with pytest.raises(SystemExit, match="a pickle runs code when loaded"):
        evaluate.main([*CLI, "--model", str(model), "--out", str(tmp_path / "cmp2")])
    assert not marker.exists() and not (tmp_path / "cmp2").exists()


def test_shipped_statistics_npz_normalise_exactly_as_the_pickles(tmp_path):
    from hexapod_env.rl.model_files import load_statistics

    rng = np.random.default_rng(3)
    for folder in sorted((ROOT / "agents" / "pretrained").iterdir()):
        with open(folder / "vecnormalize.pkl", "rb") as f:
            vec = pickle.load(f)  # the shipped file, checked against its manifest below
        stats = load_statistics(folder / "vecnormalize.npz")
        obs = (rng.normal(size=(64, *stats.mean.shape)) * 5).astype(np.float32)
        np.testing.assert_array_equal(stats.normalize_obs(obs), vec.normalize_obs(obs))


def test_every_shipped_file_is_in_its_manifest_and_matches():
    for folder in sorted((ROOT / "agents" / "pretrained").iterdir()):
        listed = json.loads((folder / "manifest.json").read_text())["files"]
        files = {p.name for p in folder.iterdir() if p.is_file()} - {"manifest.json"}
        assert set(listed) == files, folder
        for name, sha in listed.items():
            assert digest(folder / name) == sha, folder / name


@pytest.mark.parametrize("name", ["model.zip", "vecnormalize.npz"])
def test_a_changed_shipped_file_is_refused_on_load(tmp_path, name):
    folder = tmp_path / "ElSpiderBody-v0"
    shutil.copytree(SHIPPED, folder)
    with open(folder / name, "ab") as f:
        f.write(b"\0")
    out = tmp_path / "cmp"
    with pytest.raises(SystemExit, match=f"{folder / name} has sha256 .* changed since"):
        evaluate.main([*CLI, "--model", str(folder / "model.zip"), "--out", str(out)])
    assert not out.exists()
    with pytest.raises(SystemExit, match="changed since it was shipped"):
        train.main(
            ["--env", ENV, "--run-dir", str(tmp_path / "run"), "--total-steps", "8"]
            + ["--init-from", str(folder / "model.zip"), "--no-progress"]
        )
    assert not (tmp_path / "run").exists()


def test_readme_and_help_warn_that_a_policy_from_elsewhere_runs_code(capsys):
    for main in (evaluate.main, train.main):
        with pytest.raises(SystemExit):
            main(["--help"]) if main is train.main else main(["compare", "--help"])
        assert "runs its author's code" in " ".join(capsys.readouterr().out.split())
    readme = (ROOT / "README.md").read_text()
    assert "runs the code" in readme and "vecnormalize.npz" in readme
