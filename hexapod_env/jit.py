"""Just-in-time compilation of the small per-step array kernels, with numba when installed.

The controllers and the walker run a handful of tiny array computations every physics step
(3×3 inverses, 24×24 products, eq. 13's power, eq. 41's PD term). As NumPy expressions each
is a dozen array operations of 1–5 µs of call overhead apiece; compiled, each kernel is one
call of about a microsecond. :func:`kernel` compiles a function in numba's nopython mode
with an on-disk cache, so only the first process after a change of the sources pays the
compilation (about a minute); every later one, a Ray or subprocess worker included, loads
the machine code from disk. ``error_model="numpy"`` makes a division by zero give ±inf or
NaN, as NumPy does, instead of raising.

**The cache cannot go stale.** numba keys a cached kernel on the source of the file that
defines it only, so a kernel calling one from another module would keep running that
callee's old machine code after the callee changed (in a working copy, or after an upgrade
that leaves an old cache behind). Each version of the package's sources (and numba's) gets
its own folder instead, named by their digest (:func:`package_digest`): a process running
other sources never reads a kernel compiled from them.

**Only numba's public configuration is used.** :func:`kernel` points numba's documented
cache directory (``numba.config.CACHE_DIR``, the ``NUMBA_CACHE_DIR`` setting) at that folder
while it creates the package's dispatcher, which fixes its cache path then, and restores the
previous value at once: the user's own numba code keeps the user's setting. (A thread
decorating its own ``cache=True`` function at that very moment, while another imports this
package, would see the package's folder: import the package first in threaded code.)

Where the folder lives (:func:`cache_roots`, first writable one wins, :func:`cache_folder`;
chosen once, when this module is first imported):

1. ``<NUMBA_CACHE_DIR>/hexapod_env/kernels-<digest>`` when the user has set numba's cache
   directory: the package's kernels go where the user sends numba's, in a folder of their own;
2. ``hexapod_env/__pycache__/kernels-<digest>`` beside the sources (a checkout or an editable
   install);
3. ``$XDG_CACHE_HOME/hexapod_env/kernels-<digest>`` (default ``~/.cache``): a read-only
   install (system site-packages, a container image) shares one per-user cache;
4. none of these writable: no cache, kernels are compiled in each process, with one
   :class:`RuntimeWarning` saying so. The same holds where ``NUMBA_CACHE_LOCATOR_CLASSES``
   replaces numba's locators (numba's cache directory then may not be consulted).

Folders of older versions beyond the newest few are removed at import once a day old
(:func:`prune_caches`).

Without numba the kernels run unchanged as plain Python on NumPy arrays: the same results,
only much slower. Kernels are therefore written in the subset both understand (loops over
arrays, ``math`` functions, scalar arithmetic).
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import math
import os
import shutil
import threading
import time
import warnings
from pathlib import Path

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None

ENABLED = numba is not None
"""Whether kernels are compiled (numba importable)."""
PACKAGE = Path(__file__).resolve().parent
APP_NAME = PACKAGE.name
"""The name of the package's folder in a shared cache directory."""
KEEP_OLD_CACHES = 2
"""Caches of other package versions kept besides the current one (for processes still
running older sources); older ones are removed at import once :data:`PRUNE_AGE` old."""
PRUNE_AGE = 86400.0
"""Age [s] of an old version's cache folder before it may be removed (a process still running
that version writes into it only while it compiles, which a day outlasts)."""
OPTIONS = {"nogil": True, "error_model": "numpy"}
"""numba's compilation options of every kernel (besides ``cache``)."""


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


def user_cache_root() -> Path | None:
    """The per-user cache folder of the package: ``$XDG_CACHE_HOME/hexapod_env``, or
    ``~/.cache/hexapod_env`` where that variable is unset or not an absolute path (as the
    XDG base directory specification asks); None where there is no home folder."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):
        try:
            base = str(Path.home() / ".cache")
        except (RuntimeError, KeyError):  # no HOME and no password entry
            return None
    return Path(base) / APP_NAME


def cache_roots(package: Path = PACKAGE) -> tuple[Path, ...]:
    """The folders that may hold the ``kernels-<digest>`` folders, in the order tried: the
    user's numba cache directory (``NUMBA_CACHE_DIR``) if set, the package's
    ``__pycache__``, then the per-user cache (:func:`user_cache_root`)."""
    roots = []
    user_dir = getattr(getattr(numba, "config", None), "CACHE_DIR", "")
    if user_dir:
        roots.append(Path(user_dir).expanduser() / APP_NAME)
    roots.append(package / "__pycache__")
    user_cache = user_cache_root()
    if user_cache is not None:
        roots.append(user_cache)
    return tuple(roots)


def writable(folder: Path) -> bool:
    """Whether ``folder`` can be made (if missing) and a file written in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}-{threading.get_ident()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:
        return False
    return True


def cache_folder(package: Path = PACKAGE) -> Path | None:
    """The folder of the compiled kernels of this version of ``package``: the first writable
    ``<root>/kernels-<digest>`` of :func:`cache_roots`, or None (no cache: kernels are
    compiled in each process) with a :class:`RuntimeWarning` where none is writable or
    ``NUMBA_CACHE_LOCATOR_CLASSES`` is set.

    The probe of the chosen folder (a file written and removed) renews its time stamp: a
    version in use counts as recently changed, so the processes of other versions that
    share its root keep it. Old versions' folders in that root are pruned
    (:func:`prune_caches`).
    """
    if numba is None:
        return None
    if numba.config.CACHE_LOCATOR_CLASSES:
        warnings.warn(
            f"{APP_NAME}: NUMBA_CACHE_LOCATOR_CLASSES is set, so numba may not cache the "
            "package's kernels where their version is known; they are compiled in each "
            "process instead (about a minute at the first walk)",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    name = "kernels-" + package_digest(package)[:20]
    roots = cache_roots(package)
    for root in roots:
        if writable(root / name):
            with contextlib.suppress(OSError):  # another process pruning: nothing lost
                prune_caches(root, name)
            return root / name
    warnings.warn(
        f"{APP_NAME}: no writable folder for the compiled-kernel cache (tried "
        + ", ".join(str(root) for root in roots)
        + "); kernels are compiled in each process (about a minute at the first walk). "
        "Set NUMBA_CACHE_DIR or XDG_CACHE_HOME to a writable folder to cache them.",
        RuntimeWarning,
        stacklevel=2,
    )
    return None


CACHE_FOLDER = cache_folder()
"""The package's kernel cache (:func:`cache_folder`); None: kernels are not cached."""


@contextlib.contextmanager
def numba_cache_dir(folder: Path):
    """Point numba's cache directory (``numba.config.CACHE_DIR``) at ``folder`` inside the
    ``with`` block, then restore the previous value (also on an exception)."""
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(folder)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = saved


def in_folder(path, folder: Path) -> bool:
    """Whether ``path`` (a str, a Path or None) lies inside ``folder``."""
    if path is None:
        return False
    try:
        Path(path).resolve().relative_to(folder.resolve())
    except (ValueError, OSError):
        return False
    return True


def kernel(fn):
    """Compile ``fn`` with numba (nopython, NumPy error model) when available.

    A function defined in this package is cached on disk in :data:`CACHE_FOLDER`: numba's
    cache directory points there while the dispatcher is made (it fixes its cache path
    then) and is restored right after. Should numba still choose another place (the folder
    became unwritable since the import), the kernel gets no cache rather than one keyed on
    its own file alone. Functions defined elsewhere (tests) that call the package's kernels
    are compiled afresh in each process.
    """
    if numba is None:  # pragma: no cover
        return fn
    if CACHE_FOLDER is None or not in_folder(inspect.getfile(fn), PACKAGE):
        return numba.njit(cache=False, **OPTIONS)(fn)
    try:
        with numba_cache_dir(CACHE_FOLDER):
            dispatcher = numba.njit(cache=True, **OPTIONS)(fn)
    except RuntimeError:  # numba found no writable place at all
        return numba.njit(cache=False, **OPTIONS)(fn)
    stats = getattr(dispatcher, "stats", None)  # None: NUMBA_DISABLE_JIT left fn as it is
    if stats is not None and not in_folder(stats.cache_path, CACHE_FOLDER):
        return numba.njit(cache=False, **OPTIONS)(fn)
    return dispatcher


class Arena:
    """Named arrays carved out of one contiguous buffer, so that a kernel receives them as
    one array and a table of ``(offset, rows, columns)`` (:func:`vector`, :func:`matrix`).

    An array of more than two dimensions is listed with its first dimension as rows and the
    product of the others as columns (the kernel reshapes it).

    Args:
        shapes: Name → shape of each array.
        order: The names in the order of the table, as the kernels index it.
        dtype: Element type of the buffer.

    Raises:
        ValueError: if ``shapes`` does not list exactly ``order``, in that order.
    """

    def __init__(
        self, shapes: dict[str, tuple[int, ...]], order: tuple[str, ...], dtype=np.float64
    ):
        if tuple(shapes) != order:
            raise ValueError(f"arena arrays must be {order}, in that order; got {tuple(shapes)}")
        rows, offset = [], 0
        for shape in shapes.values():
            r, c = (1, shape[0]) if len(shape) == 1 else (shape[0], math.prod(shape[1:]))
            rows.append((offset, r, c))
            offset += r * c
        self.buffer = np.zeros(offset, dtype=dtype)
        self.layout = np.array(rows, dtype=np.int64).reshape(len(rows), 3)
        self._shapes = dict(shapes)
        self._views = self._make_views()

    def _make_views(self) -> dict[str, np.ndarray]:
        """Name → view of :attr:`buffer` for each row of :attr:`layout`."""
        rows = zip(self._shapes.items(), self.layout.tolist(), strict=True)
        return {
            name: self.buffer[start : start + r * c].reshape(shape)
            for (name, shape), (start, r, c) in rows
        }

    def __getitem__(self, name: str) -> np.ndarray:
        """The named array (a view into :attr:`buffer`)."""
        return self._views[name]

    def __getstate__(self) -> dict:
        # A copy's views must be of the copy's buffer: made again in __setstate__.
        return {"buffer": self.buffer, "layout": self.layout, "_shapes": self._shapes}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._views = self._make_views()


@kernel
def vector(buffer, layout, i):
    """Row ``i`` of an :class:`Arena`'s table as a flat view of its buffer."""
    start = layout[i, 0]
    return buffer[start : start + layout[i, 1] * layout[i, 2]]


@kernel
def matrix(buffer, layout, i):
    """Row ``i`` of an :class:`Arena`'s table as a (rows, columns) view of its buffer."""
    start, rows, cols = layout[i, 0], layout[i, 1], layout[i, 2]
    return buffer[start : start + rows * cols].reshape((rows, cols))


if numba is not None:
    unroll = numba.literal_unroll
else:  # pragma: no cover

    def unroll(items):
        """Iterate over a heterogeneous tuple (numba's ``literal_unroll``)."""
        return items


__all__ = [
    "Arena",
    "CACHE_FOLDER",
    "ENABLED",
    "cache_folder",
    "cache_roots",
    "kernel",
    "matrix",
    "package_digest",
    "unroll",
    "user_cache_root",
    "vector",
]
