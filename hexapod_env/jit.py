"""Just-in-time compilation of the small per-step array kernels, with numba when installed.

The controllers and the walker run a handful of tiny array computations every physics step
(3×3 inverses, 24×24 products, eq. 13's power, eq. 41's PD term). As NumPy expressions each
is a dozen array operations of 1–5 µs of call overhead apiece; compiled, each kernel is one
call of about a microsecond. :func:`kernel` compiles a function in numba's nopython mode with
an on-disk cache (one folder per version of the package's sources: :func:`cache_folder`), so
only the first run after a change pays the compilation (about a minute).
``error_model="numpy"`` makes a division by zero give ±inf or NaN, as NumPy does, instead of
raising.

Without numba the kernels run unchanged as plain Python on NumPy arrays: the same results,
only much slower. Kernels are therefore written in the subset both understand (loops over
arrays, ``math`` functions, scalar arithmetic).
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import os
import shutil
import time
from pathlib import Path

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None

ENABLED = numba is not None
"""Whether kernels are compiled (numba importable)."""
PACKAGE = Path(__file__).resolve().parent
KEEP_OLD_CACHES = 2
"""Caches of other package versions kept besides the current one (for processes still
running older sources); older ones are removed at import once :data:`PRUNE_AGE` old."""
PRUNE_AGE = 86400.0
"""Age [s] of an old version's cache folder before it may be removed (a process still running
that version writes into it only while it compiles, which a day outlasts)."""


def package_digest(package: Path = PACKAGE) -> str:
    """SHA-256 of every Python source under ``package`` (paths and contents) and numba's
    version."""
    digest = hashlib.sha256(str(getattr(numba, "__version__", "")).encode())
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def prune_caches(
    root: Path, current: str, keep: int = KEEP_OLD_CACHES, min_age: float = PRUNE_AGE
) -> None:
    """Remove the ``kernels-*`` folders under ``root`` other than ``current`` and the
    ``keep`` most recently changed others, if unchanged for ``min_age`` [s]. Folders that
    vanish meanwhile (another process pruning) are skipped."""
    old = []
    for path in root.glob("kernels-*"):
        try:
            if path.name != current and path.is_dir():
                old.append((path.stat().st_mtime, path))
        except OSError:
            continue
    old.sort(reverse=True)
    now = time.time()
    for mtime, path in old[keep:]:
        if now - mtime >= min_age:
            shutil.rmtree(path, ignore_errors=True)


def _package_locator(folder: Path):
    """A numba cache locator class that files the package's kernels under ``folder``, by
    their folder in the package; None where this numba has no such hook."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    base = getattr(caching, "InTreeCacheLocator", None)
    base = base or getattr(caching, "_InTreeCacheLocator", None)
    if not (impl and base and isinstance(getattr(impl, "_locator_classes", None), list)):
        return None, None

    class PackageLocator(base):
        """numba's in-tree cache of a package file, moved into the folder of the package's
        digest (:func:`cache_folder`)."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            relative = Path(py_file).resolve().parent.relative_to(PACKAGE)
            self._cache_path = str(folder / relative)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _in_package(py_file):
                return None
            return super().from_function(py_func, py_file)

    return impl, PackageLocator


def _in_package(path) -> bool:
    try:
        Path(path).resolve().relative_to(PACKAGE)
    except (ValueError, OSError):
        return False
    return True


def cache_folder() -> Path | None:
    """Where the package's compiled kernels are cached: ``__pycache__/kernels-<digest>``
    beside this module, or None (no cache: compiled in each process).

    numba keys a cached kernel on the source of the file that defines it only, so a kernel
    calling one from another module would keep running that callee's old machine code after
    the callee changed (in a working copy, or after an upgrade that leaves ``__pycache__``
    behind). Each version of the package's sources therefore gets its own folder, named by
    their digest (:func:`package_digest`): a process running older sources reads and writes
    only the folder of its own version. None where numba's cache locators cannot be
    extended, are overridden by ``NUMBA_CACHE_LOCATOR_CLASSES``, or the folder is not
    writable.
    """
    if numba is None or getattr(numba.config, "CACHE_LOCATOR_CLASSES", ""):
        return None
    name = "kernels-" + package_digest()[:20]
    root = PACKAGE / "__pycache__"
    folder = root / name
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:  # pragma: no cover - a read-only install
        return None
    global _LOCATOR
    impl, _LOCATOR = _package_locator(folder)
    if _LOCATOR is None:
        return None
    impl._locator_classes.insert(0, _LOCATOR)  # this import's own class (a copy has its own)
    with contextlib.suppress(OSError):  # another process pruning: nothing lost
        prune_caches(root, name)
    return folder


_LOCATOR = None
"""The cache locator class of this import of the package (:func:`cache_folder`)."""
CACHE_FOLDER = cache_folder()
"""The package's kernel cache (:func:`cache_folder`); None: kernels are not cached."""


def kernel(fn):
    """Compile ``fn`` with numba (nopython, NumPy error model) when available; cached on
    disk (:data:`CACHE_FOLDER`) if ``fn`` is defined in this package, so kernels defined
    elsewhere (tests) that call the package's are compiled afresh in each process."""
    if numba is None:  # pragma: no cover
        return fn
    cache = CACHE_FOLDER is not None and _in_package(inspect.getfile(fn))
    dispatcher = numba.njit(cache=cache, nogil=True, error_model="numpy")(fn)
    if cache and type(_locator_of(dispatcher)) is not _LOCATOR:
        # numba fell back to a cache keyed on this file alone (the package folder could not
        # be written): no cache rather than one that can go stale.
        from numba.core.caching import NullCache

        dispatcher._cache = NullCache()
    return dispatcher


def _locator_of(dispatcher):
    """The cache locator numba chose for ``dispatcher`` (None if it has none)."""
    impl = getattr(getattr(dispatcher, "_cache", None), "_impl", None)
    return getattr(impl, "_locator", None)


if numba is not None:
    unroll = numba.literal_unroll
else:  # pragma: no cover

    def unroll(items):
        """Iterate over a heterogeneous tuple (numba's ``literal_unroll``)."""
        return items


__all__ = ["CACHE_FOLDER", "ENABLED", "cache_folder", "kernel", "package_digest", "unroll"]
