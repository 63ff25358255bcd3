"""Policy folders and their files as a user meets them through ``ship_policy``,
``evaluate.py`` and ``train.py``: manifests that are missing or malformed, and model or
statistics files that are not what their name says (review defects 4, 6 and 12)."""

import json
import shutil
from pathlib import Path

import pytest
from conftest import TINY_COMPARE

from hexapod_env.rl import evaluate_cli as evaluate
from hexapod_env.rl import model_files, ship_policy
from hexapod_env.rl import train_cli as train

ROOT = Path(__file__).resolve().parents[2]
ENV = "hexapod_env/ElSpiderBody-v0"
SHIPPED = ROOT / "agents" / "pretrained" / "ElSpiderBody-v0"
COMPARE = [*TINY_COMPARE, "--env", ENV]


def shipped_copy(folder: Path) -> Path:
    """A copy of the shipped Body-v0 folder, manifest included; returns the folder."""
    shutil.copytree(SHIPPED, folder)
    return folder


# --- defect 4: ship_policy keeps the manifest; shipped folders need one ---------------------


def test_ship_policy_keeps_the_old_manifest_when_the_pickle_does_not_load(tmp_path, capsys):
    folder = shipped_copy(tmp_path / "sp")
    before = (folder / "manifest.json").read_text()
    (folder / "vecnormalize.pkl").write_bytes(b"\x80\x04garbage, not a pickle")
    with pytest.raises(SystemExit) as e:
        ship_policy.main(["folder", str(folder)])
    assert "vecnormalize.pkl" in str(e.value)
    assert (folder / "manifest.json").read_text() == before
    assert not (folder / "manifest.json.new").exists()


def test_ship_policy_rewrites_the_manifest(tmp_path):
    folder = shipped_copy(tmp_path / "sp")
    (folder / "README.md").write_text("edited\n")
    assert ship_policy.main(["folder", str(folder)]) == 0
    listed = json.loads((folder / "manifest.json").read_text())["files"]
    assert listed["README.md"] == model_files.sha256(folder / "README.md")
    assert "manifest.json.new" not in listed and not (folder / "manifest.json.new").exists()


def test_a_shipped_folder_without_manifest_is_refused(tmp_path, monkeypatch):
    agents = tmp_path / "agents"
    folder = shipped_copy(agents / "pretrained" / "ElSpiderBody-v0")
    (folder / "manifest.json").unlink()
    out = tmp_path / "o"
    monkeypatch.setattr(model_files, "AGENTS", agents)
    with pytest.raises(ValueError, match="has no manifest.json"):
        model_files.verify_manifest(folder / "model.zip")
    with pytest.raises(SystemExit, match="has no manifest.json"):
        evaluate.main([*COMPARE, "--model", str(folder / "model.zip"), "--out", str(out)])
    assert not out.exists()
    # a user's own folder without one is still fine (nothing to check against)
    own = shipped_copy(tmp_path / "own")
    (own / "manifest.json").unlink()
    model_files.verify_manifest(own / "model.zip")


# --- defect 6: a manifest whose "files" is not an object ------------------------------------


@pytest.mark.parametrize("files", [None, "model.zip", 5, ["model.zip"], {"model.zip": 5}])
def test_a_manifest_of_the_wrong_shape_is_not_a_manifest(tmp_path, files, capsys):
    folder = shipped_copy(tmp_path / "m")
    (folder / "manifest.json").write_text(json.dumps({"files": files}))
    out = tmp_path / "out"
    with pytest.raises(SystemExit, match=r"manifest.json is not a manifest"):
        evaluate.main([*COMPARE, "--model", str(folder / "model.zip"), "--out", str(out)])
    assert not out.exists()
    for flag in ("--resume", "--init-from"):
        run = tmp_path / f"run{flag}"
        argv = ["--env", ENV, "--run-dir", str(run), "--total-steps", "8", "--no-progress"]
        with pytest.raises(SystemExit, match=r"manifest.json is not a manifest"):
            train.main([*argv, flag, str(folder / "model.zip")])
        assert not run.exists()


# --- defect 12: messages that say what is wrong ---------------------------------------------


def test_a_model_folder_and_random_statistics_are_named_for_what_they_are(tmp_path):
    folder = tmp_path / "p"
    folder.mkdir()
    (folder / "model.zip").mkdir()
    with pytest.raises(ValueError, match="is a folder, not a model .zip"):
        model_files.load_model(folder / "model.zip")
    stats = tmp_path / "vecnormalize.npz"
    stats.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ValueError, match="is not an .npz archive") as e:
        model_files.load_statistics(stats)
    assert "allow_pickle" not in str(e.value)


def test_a_truncated_init_from_zip_is_not_a_model(tmp_path):
    cut = tmp_path / "cut" / "model.zip"
    cut.parent.mkdir()
    cut.write_bytes((SHIPPED / "model.zip").read_bytes()[:2000])
    run = tmp_path / "run"
    argv = ["--env", ENV, "--run-dir", str(run), "--total-steps", "8", "--no-progress"]
    with pytest.raises(SystemExit, match=r"--init-from .*not a Stable-Baselines3 model zip"):
        train.main([*argv, "--init-from", str(cut)])
    assert not run.exists()
