"""Just-in-time compilation of the small per-step array kernels, with numba when installed.

The controllers and the walker run a handful of tiny array computations every physics step
(3×3 inverses, 24×24 products, eq. 13's power, eq. 41's PD term). As NumPy expressions each
is a dozen array operations of 1–5 µs of call overhead apiece; compiled, each kernel is one
call of about a microsecond. :func:`kernel` compiles a function in numba's nopython mode with
an on-disk cache (``__pycache__`` beside the module), so only the first run after a change
pays the compilation. ``error_model="numpy"`` makes a division by zero give ±inf or NaN, as
NumPy does, instead of raising.

Without numba the kernels run unchanged as plain Python on NumPy arrays: the same results,
only much slower. Kernels are therefore written in the subset both understand (loops over
arrays, ``math`` functions, scalar arithmetic).
"""

from __future__ import annotations

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None

ENABLED = numba is not None
"""Whether kernels are compiled (numba importable)."""


def kernel(fn):
    """Compile ``fn`` with numba (nopython, cached, NumPy error model) when available."""
    if numba is None:  # pragma: no cover
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


if numba is not None:
    unroll = numba.literal_unroll
else:  # pragma: no cover

    def unroll(items):
        """Iterate over a heterogeneous tuple (numba's ``literal_unroll``)."""
        return items


__all__ = ["ENABLED", "kernel", "unroll"]
