"""The wheel as a user installs it: only ``hexapod_env`` at the top of site-packages, every
subpackage and data folder inside it, and the model loads from a non-editable install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # From a copy of the tracked files: a build in the checkout itself would leave its build
    # folder there.
    src, out = tmp_path_factory.mktemp("src") / "hexapod-env", tmp_path_factory.mktemp("wheel")
    tracked = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\n")
    for name in filter(None, tracked):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "-w", str(out), str(src)], check=True, capture_output=True)
    (path,) = out.glob("hexapod_env-*.whl")
    return path


def test_wheel_holds_only_hexapod_env_and_every_subpackage(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"hexapod_env"}
    source = {
        p.parent.relative_to(ROOT).as_posix() for p in ROOT.glob("hexapod_env/**/__init__.py")
    }
    packed = {n.rsplit("/", 1)[0] for n in names if n.endswith("/__init__.py")}
    assert source <= packed, f"subpackages missing from the wheel: {sorted(source - packed)}"
    for data in (
        "assets/elspider/elspider.xml",
        "assets/elspider/scene.xml",
        "assets/elspider/README.md",
        "assets/elspider/LICENSE",
        "agents/hyperparams/ppo.yml",
        "agents/pretrained/ElSpiderGait-v1/model.zip",
    ):
        assert f"hexapod_env/{data}" in names, data
    walker = [n.removeprefix("hexapod_env/walker/") for n in names if "/walker/_native" in n]
    assert len(walker) == 1 and walker[0].endswith(".so"), walker  # built, its source left out
    meta = [n for n in names if n.endswith(".dist-info/METADATA")]
    text = zipfile.ZipFile(wheel).read(meta[0]).decode()
    assert "License-Expression: MIT" in text
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    entry = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    scripts = zipfile.ZipFile(wheel).read(entry[0]).decode()
    assert "hexapod-train = hexapod_env.rl.train_cli:main" in scripts
    assert "hexapod-evaluate = hexapod_env.rl.evaluate_cli:main" in scripts


def test_model_loads_from_a_non_editable_install(wheel, tmp_path):
    # The wheel goes into a folder of its own that comes first on the path; the checkout's
    # editable install stays reachable for the dependencies only (the asserts below check
    # that the package and its data come from the wheel's files).
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(site),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    code = (
        # The checkout's editable install is a finder on sys.meta_path, which would win over
        # PYTHONPATH: drop it, so that the wheel's copy is the one imported.
        "import sys\n"
        "sys.meta_path[:] = [f for f in sys.meta_path\n"
        "                    if not type(f).__module__.startswith('_editable')]\n"
        "import hexapod_env\n"
        "from hexapod_env.resources import AGENTS, ASSETS\n"
        "from hexapod_env.model import robot\n"
        f"site = {str(site)!r}\n"
        "assert hexapod_env.__file__.startswith(site), hexapod_env.__file__\n"
        "from hexapod_env.walker import Walker, WalkerConfig, native\n"
        "assert native._native.__file__.startswith(site), native._native.__file__\n"
        "w = Walker(config=WalkerConfig(record=False, qp_every=4))\n"
        "assert w._native is not None and w.advance(50) and w.status_counts['held'] > 0\n"
        "assert str(ASSETS).startswith(site) and str(AGENTS).startswith(site), (ASSETS, AGENTS)\n"
        "m = robot.load_model(10.0)\n"
        "assert m.nu == 18 and abs(m.body_mass.sum() - robot.GEOMETRY.total_mass) < 1e-9\n"
        "assert (AGENTS / 'pretrained' / 'ElSpiderGait-v1' / 'model.zip').is_file()\n"
        "print('ok')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
