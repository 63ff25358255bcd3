"""The kernel cache is renewed whenever any source of the package changes."""

from hexapod_env import jit


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "__pycache__").mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    return pkg


def _cached(pkg):
    names = ("a.f-1.py311.nbi", "a.f-1.py311.1.nbc")
    for folder in (pkg / "__pycache__", pkg / "sub" / "__pycache__"):
        for name in names:
            (folder / name).write_bytes(b"machine code")
    return sorted(p.name for p in pkg.rglob("*.nb?"))


def test_an_unchanged_package_keeps_its_cache(tmp_path):
    pkg = _package(tmp_path)
    stamp = pkg / "__pycache__" / "kernels.stamp"
    assert jit.fresh_cache(pkg, stamp) and stamp.read_text() == jit.package_digest(pkg)
    cached = _cached(pkg)
    assert jit.fresh_cache(pkg, stamp)
    assert sorted(p.name for p in pkg.rglob("*.nb?")) == cached and len(cached) == 4


def test_a_change_in_any_source_clears_every_cached_kernel(tmp_path):
    pkg = _package(tmp_path)
    stamp = pkg / "__pycache__" / "kernels.stamp"
    jit.fresh_cache(pkg, stamp)
    before = jit.package_digest(pkg)
    _cached(pkg)
    (pkg / "sub" / "b.py").write_text("y = 3\n")  # a callee's module, not the caller's
    assert jit.package_digest(pkg) != before
    assert jit.fresh_cache(pkg, stamp)
    assert not list(pkg.rglob("*.nb?"))  # stale machine code gone, both folders
    assert stamp.read_text() == jit.package_digest(pkg)
    assert (pkg / "__pycache__").is_dir()  # other cached files stay


def test_the_package_itself_is_stamped():
    assert jit.CACHE  # the test environment can write its package folder
    assert jit.STAMP.read_text() == jit.package_digest()
