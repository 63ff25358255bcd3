"""The kernel cache: one folder per version of the package's sources."""

import os
import time

from hexapod_env import jit
from hexapod_env.control.active_set import solve_on_active_set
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


def test_old_versions_beyond_the_newest_few_are_pruned(tmp_path):
    root = tmp_path / "__pycache__"
    names = [f"kernels-{i:02d}" for i in range(6)]
    for i, name in enumerate(names):
        (root / name).mkdir(parents=True)
        stamp = time.time() - 100 * (6 - i)  # kernels-05 newest
        os.utime(root / name, (stamp, stamp))
    (root / "other").mkdir()
    jit.prune_caches(root, "kernels-00", keep=2)
    left = sorted(p.name for p in root.iterdir())
    assert left == ["kernels-00", "kernels-04", "kernels-05", "other"]
