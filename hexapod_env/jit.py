"""Just-in-time compilation of the small per-step array kernels, with numba when installed.

The controllers and the walker run a handful of tiny array computations every physics step
(3×3 inverses, 24×24 products, eq. 13's power, eq. 41's PD term). As NumPy expressions each
is a dozen array operations of 1–5 µs of call overhead apiece; compiled, each kernel is one
call of about a microsecond. :func:`kernel` compiles a function in numba's nopython mode with
an on-disk cache (``__pycache__`` beside the module, renewed whenever any source of the
package changes: :func:`fresh_cache`), so only the first run after a change pays the
compilation. ``error_model="numpy"`` makes a division by zero give ±inf or NaN, as
NumPy does, instead of raising.

Without numba the kernels run unchanged as plain Python on NumPy arrays: the same results,
only much slower. Kernels are therefore written in the subset both understand (loops over
arrays, ``math`` functions, scalar arithmetic).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None

ENABLED = numba is not None
"""Whether kernels are compiled (numba importable)."""
PACKAGE = Path(__file__).resolve().parent
STAMP = PACKAGE / "__pycache__" / "kernels.stamp"
"""The package digest the on-disk kernel cache was built from (see :func:`fresh_cache`)."""


def package_digest(package: Path = PACKAGE) -> str:
    """SHA-256 of every Python source under ``package`` (paths and contents) and numba's
    version."""
    digest = hashlib.sha256(str(getattr(numba, "__version__", "")).encode())
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def fresh_cache(package: Path = PACKAGE, stamp: Path = STAMP) -> bool:
    """Make the package's on-disk kernel cache safe to use; False where it cannot be.

    numba keys a cached kernel on the source of the file that defines it only, so a kernel
    that calls one from another module would keep running that callee's old machine code
    after the callee changed (in a working copy, or after an upgrade that leaves the
    ``__pycache__`` folders behind). So the cache is tied to the whole package: when the
    digest of its sources differs from :data:`STAMP`'s, every cached kernel file
    (``__pycache__/*.nbi``, ``*.nbc``) of the package is removed first and the first calls
    compile anew (about a minute in all). Where the package folder is not writable the
    kernels are compiled in each process instead (``cache=False``).
    """
    try:
        digest = package_digest(package)
        if stamp.is_file() and stamp.read_text() == digest:
            return True
        for pattern in ("__pycache__/*.nbi", "__pycache__/*.nbc"):
            for path in package.rglob(pattern):
                path.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
        return True
    except OSError:  # pragma: no cover - a read-only install
        return False


CACHE = ENABLED and fresh_cache()
"""Whether kernels are cached on disk (:func:`fresh_cache`)."""


def kernel(fn):
    """Compile ``fn`` with numba (nopython, NumPy error model, cached on disk where
    :data:`CACHE`) when available."""
    if numba is None:  # pragma: no cover
        return fn
    return numba.njit(cache=CACHE, nogil=True, error_model="numpy")(fn)


if numba is not None:
    unroll = numba.literal_unroll
else:  # pragma: no cover

    def unroll(items):
        """Iterate over a heterogeneous tuple (numba's ``literal_unroll``)."""
        return items


__all__ = ["CACHE", "ENABLED", "fresh_cache", "kernel", "package_digest", "unroll"]
