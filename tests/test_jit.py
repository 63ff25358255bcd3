"""The kernel cache: one folder per version of the package's sources."""

import os
import time

from hexapod_env import jit
from hexapod_env.control.qp import solve_on_active_set
from hexapod_env.planner.scurve import scurve_value


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    return pkg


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
    assert scurve_value._cache._cache_path == str(folder / "planner")
    assert solve_on_active_set._cache._cache_path == str(folder / "control")
    assert list((folder / "planner").glob("scurve.scurve_value-*.nbi"))


def test_kernels_defined_outside_the_package_are_not_cached():
    @jit.kernel
    def twice(x):
        return 2.0 * x

    assert twice(1.5) == 3.0
    assert type(twice._cache).__name__ == "NullCache"  # numba's cache of cache=False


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


def test_a_package_kernel_numba_would_cache_elsewhere_is_not_cached(monkeypatch):
    """Where numba picks a locator other than the package's (its folder unwritable), the
    kernel gets no cache rather than one keyed on its own file alone."""
    source = "def thrice(x):\n    return 3.0 * x\n"
    namespace = {}
    exec(compile(source, str(jit.PACKAGE / "jit.py"), "exec"), namespace)  # a package file
    kept = jit.kernel(namespace["thrice"])
    assert type(jit._locator_of(kept)) is jit._LOCATOR
    monkeypatch.setattr(jit, "_LOCATOR", type("Elsewhere", (), {}))
    dropped = jit.kernel(namespace["thrice"])
    assert dropped(2.0) == 6.0 and type(dropped._cache).__name__ == "NullCache"
