"""The kernel cache: one folder per version of the package's sources, reached through numba's
public cache directory setting only."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numba
import pytest

from hexapod_env import jit
from hexapod_env.control.qp import solve_on_active_set
from hexapod_env.planner.scurve import scurve_value

PRIVATE_NUMBA_NAMES = ("_locator_classes", "_CacheImpl", "NullCache", "dispatcher._cache")


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    return pkg


@pytest.fixture
def no_user_settings(monkeypatch, tmp_path):
    """No NUMBA_CACHE_DIR of the user's, and the per-user cache in a temporary folder."""
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg"


def _package_function(source: str, name: str):
    """A function whose code claims a file of the package (as a package kernel does)."""
    namespace = {}
    exec(compile(source, str(jit.PACKAGE / "jit.py"), "exec"), namespace)
    return namespace[name]


def _fresh_python(script: str, cwd: Path, **env) -> dict:
    """Run ``script`` in a new interpreter (cwd first on its path) and parse its last line."""
    environ = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    environ.update(env)
    out = subprocess.run(
        [sys.executable, "-c", script],
        cwd=cwd,
        env=environ,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_digest_changes_with_any_source_of_the_package(tmp_path):
    pkg = _package(tmp_path)
    before = jit.package_digest(pkg)
    assert jit.package_digest(pkg) == before
    (pkg / "sub" / "b.py").write_text("y = 3\n")  # a callee's module, not the caller's
    assert jit.package_digest(pkg) != before
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    assert jit.package_digest(pkg) == before
    (pkg / "c.py").write_text("")
    assert jit.package_digest(pkg) != before


def test_package_kernels_are_cached_in_the_folder_of_this_version():
    folder = jit.CACHE_FOLDER
    assert folder is not None and folder.name == "kernels-" + jit.package_digest()[:20]
    scurve_value(1.0, (0.1,) * 11, 0.5)
    planner = Path(scurve_value.stats.cache_path)
    assert planner.parent == folder and planner.name.startswith("planner_")
    control = Path(solve_on_active_set.stats.cache_path)
    assert control.parent == folder and control.name.startswith("control_")
    assert list(planner.glob("scurve.scurve_value-*.nbi"))


def test_kernels_defined_outside_the_package_are_not_cached():
    @jit.kernel
    def twice(x):
        return 2.0 * x

    assert twice(1.5) == 3.0
    assert twice.stats.cache_path is None  # numba's cache=False


def test_a_writable_package_keeps_its_kernels_in_its_pycache(tmp_path, no_user_settings):
    pkg = _package(tmp_path)
    folder = jit.cache_folder(pkg)
    assert folder == pkg / "__pycache__" / ("kernels-" + jit.package_digest(pkg)[:20])
    assert folder.is_dir() and not no_user_settings.exists()


def test_a_read_only_package_keeps_its_kernels_in_the_user_cache(
    tmp_path, monkeypatch, no_user_settings
):
    pkg = _package(tmp_path)
    probe = jit.writable
    monkeypatch.setattr(jit, "writable", lambda f: not jit.in_folder(f, pkg) and probe(f))
    folder = jit.cache_folder(pkg)
    assert folder == no_user_settings / "hexapod_env" / ("kernels-" + jit.package_digest(pkg)[:20])
    assert folder.is_dir() and not (pkg / "__pycache__").exists()


def test_the_user_cache_defaults_to_dot_cache_in_home(tmp_path, monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert jit.user_cache_root() == tmp_path / ".cache" / "hexapod_env"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")  # ignored, as XDG says
    assert jit.user_cache_root() == tmp_path / ".cache" / "hexapod_env"


def test_with_nothing_writable_kernels_are_compiled_per_process_with_a_warning(
    tmp_path, monkeypatch, no_user_settings
):
    monkeypatch.setattr(jit, "writable", lambda folder: False)
    with pytest.warns(RuntimeWarning, match="no writable folder.*compiled in each process"):
        assert jit.cache_folder(_package(tmp_path)) is None


def test_a_user_numba_cache_dir_holds_the_package_folder_nested(tmp_path, monkeypatch):
    pkg = _package(tmp_path)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "mine"))
    folder = jit.cache_folder(pkg)
    assert folder == tmp_path / "mine" / "hexapod_env" / ("kernels-" + jit.package_digest(pkg)[:20])
    assert not (pkg / "__pycache__").exists()


def test_replaced_numba_locators_mean_no_cache_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.setattr(numba.config, "CACHE_LOCATOR_CLASSES", "InTreeCacheLocator")
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_LOCATOR_CLASSES"):
        assert jit.cache_folder(_package(tmp_path)) is None


def test_choosing_the_folder_prunes_old_versions_in_its_root(
    tmp_path, monkeypatch, no_user_settings
):
    pkg = _package(tmp_path)
    root = pkg / "__pycache__"
    for i in range(4):  # four old versions, days old
        (root / f"kernels-old{i}").mkdir(parents=True)
        stamp = time.time() - 86400.0 * (2 + i)
        os.utime(root / f"kernels-old{i}", (stamp, stamp))
    folder = jit.cache_folder(pkg)
    assert sorted(p.name for p in root.iterdir()) == sorted(
        [folder.name, "kernels-old0", "kernels-old1"]
    )


def test_the_folder_in_use_counts_as_recent_for_other_versions_pruning(tmp_path, no_user_settings):
    pkg = _package(tmp_path)
    folder = jit.cache_folder(pkg)
    stamp = time.time() - 86400.0 * 5
    os.utime(folder, (stamp, stamp))  # filled days ago, unchanged since
    assert jit.cache_folder(pkg) == folder
    assert time.time() - folder.stat().st_mtime < 3600.0


def test_old_versions_beyond_the_newest_few_are_pruned_once_a_day_old(tmp_path):
    root = tmp_path / "__pycache__"
    for i in range(7):  # kernels-01..03 changed 1-3 hours ago, kernels-04..06 days ago
        (root / f"kernels-{i:02d}").mkdir(parents=True)
        stamp = time.time() - (3600.0 * i if i <= 3 else 86400.0 * i)
        os.utime(root / f"kernels-{i:02d}", (stamp, stamp))
    (root / "other").mkdir()
    jit.prune_caches(root, "kernels-00", keep=2)
    left = sorted(p.name for p in root.iterdir())
    # kept: the current one, the two newest others (01, 02), and 03, under a day old
    assert left == ["kernels-00", "kernels-01", "kernels-02", "kernels-03", "other"]


def test_decorating_a_kernel_leaves_the_users_numba_cache_dir_as_it_was(tmp_path, monkeypatch):
    mine = str(tmp_path / "mine")
    monkeypatch.setattr(numba.config, "CACHE_DIR", mine)
    before = dict(os.environ)
    kept = jit.kernel(_package_function("def thrice(x):\n    return 3.0 * x\n", "thrice"))
    assert mine == numba.config.CACHE_DIR and dict(os.environ) == before
    assert jit.in_folder(kept.stats.cache_path, jit.CACHE_FOLDER)  # fixed at decoration
    with pytest.raises(KeyError), jit.numba_cache_dir(tmp_path / "ours"):
        raise KeyError("restored on an exception too")
    assert mine == numba.config.CACHE_DIR


def test_a_package_kernel_numba_would_cache_elsewhere_is_not_cached(tmp_path, monkeypatch):
    """Where numba cannot use the package's folder (it became unwritable after the import)
    and picks another place, the kernel gets no cache rather than one keyed on its own
    file alone."""
    (tmp_path / "file").write_text("")
    monkeypatch.setattr(jit, "CACHE_FOLDER", tmp_path / "file" / "kernels-x")  # cannot exist
    dropped = jit.kernel(_package_function("def thrice(x):\n    return 3.0 * x\n", "thrice"))
    assert dropped.stats.cache_path is None and dropped(2.0) == 6.0


USER_SCRIPT = """\
import json, numba
from hexapod_env import jit
from hexapod_env.planner.scurve import scurve_value
from mine import plus_one  # the user's module, on PYTHONPATH
plus_one(1.0)
scurve_value(1.0, (0.1,) * 11, 0.5)
stats = scurve_value.stats
print(json.dumps({"config": numba.config.CACHE_DIR, "folder": str(jit.CACHE_FOLDER),
                  "ours": stats.cache_path, "mine": plus_one.stats.cache_path,
                  "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def test_a_fresh_process_loads_package_kernels_from_the_cache_and_keeps_the_users_dir(tmp_path):
    """Two new processes with the user's NUMBA_CACHE_DIR set: the package's kernels land in
    a folder of their own under it; the second process compiles none of them (all loaded),
    and the user's own kernel still goes where the user sent it."""
    (tmp_path / "mine.py").write_text(
        "import numba\n\n@numba.njit(cache=True)\ndef plus_one(x):\n    return x + 1.0\n"
    )
    user_dir = tmp_path / "numba-cache"
    root = Path(__file__).resolve().parents[1]  # the checkout under test comes first
    env = {"NUMBA_CACHE_DIR": str(user_dir), "PYTHONPATH": str(tmp_path)}
    first = _fresh_python(USER_SCRIPT, root, **env)
    second = _fresh_python(USER_SCRIPT, root, **env)
    folder = user_dir / "hexapod_env" / ("kernels-" + jit.package_digest()[:20])
    assert first["folder"] == second["folder"] == str(folder)
    assert first["misses"] > 0  # compiled and written by the first process
    assert second["hits"] > 0 and second["misses"] == 0  # loaded, not compiled
    assert Path(second["ours"]).parent == folder
    assert second["config"] == str(user_dir)
    assert Path(second["mine"]).parent == user_dir  # not in the package's folder


CALLER_SCRIPT = """\
import json
from stalepkg import jit
from stalepkg.caller import total
value = total(2.0)
stats = total.stats
print(json.dumps({"value": value, "folder": str(jit.CACHE_FOLDER),
                  "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def test_a_changed_callee_in_another_module_is_never_run_from_a_stale_cache(tmp_path):
    """A package built on this module: its caller's cached machine code inlines a kernel of
    another module; after that callee changes (the caller's file does not), a new process
    runs the new callee, from a new folder."""
    pkg = tmp_path / "stalepkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copy(jit.PACKAGE / "jit.py", pkg / "jit.py")
    (pkg / "callee.py").write_text(
        "from stalepkg.jit import kernel\n\n@kernel\ndef gain():\n    return 3.0\n"
    )
    (pkg / "caller.py").write_text(
        "from stalepkg.callee import gain\nfrom stalepkg.jit import kernel\n\n"
        "@kernel\ndef total(x):\n    return x * gain()\n"
    )
    xdg = str(tmp_path / "xdg")
    first = _fresh_python(CALLER_SCRIPT, tmp_path, XDG_CACHE_HOME=xdg)
    again = _fresh_python(CALLER_SCRIPT, tmp_path, XDG_CACHE_HOME=xdg)
    assert first["value"] == again["value"] == 6.0
    assert first["misses"] == 1 and again["hits"] == 1 and again["misses"] == 0
    (pkg / "callee.py").write_text(
        "from stalepkg.jit import kernel\n\n@kernel\ndef gain():\n    return 5.0\n"
    )
    changed = _fresh_python(CALLER_SCRIPT, tmp_path, XDG_CACHE_HOME=xdg)
    assert changed["value"] == 10.0
    assert changed["folder"] != first["folder"] and changed["misses"] == 1
    assert Path(first["folder"]).parent == pkg / "__pycache__"


def test_the_package_patches_no_private_numba_internals():
    hits = [
        f"{path.relative_to(jit.PACKAGE)}: {name}"
        for path in sorted(jit.PACKAGE.rglob("*.py"))
        for name in PRIVATE_NUMBA_NAMES
        if name in path.read_text()
    ]
    assert hits == []
