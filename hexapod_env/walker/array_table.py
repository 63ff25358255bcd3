"""Many fixed arrays passed to a compiled kernel as one table of their addresses.

Each array argument of a numba kernel costs about 0.2 µs of unboxing per call, so a kernel
fed some fifty arrays (:mod:`hexapod_env.walker.warm_step`) spends 10 µs before it starts. Arrays
that stay put for a whole walk (views into ``MjData``, the controller's buffers) can instead
go in as one int64 table of ``(address, rows, columns)`` rows built once by :func:`pack`;
inside the kernel :func:`f64`, :func:`f64_2d`, :func:`i64` and :func:`bool_2d` turn a row back
into an array over the same memory. The values are read and written in place, so results
are bit-identical to passing the arrays themselves.

Safety rests on two rules, both kept by :func:`pack`'s callers: the table is built from a
:data:`Layout` that fixes each row's dtype and number of dimensions (checked when packing,
with the array's C-contiguity and, for rows the kernel writes, its writeability; the kernel
reads row ``i`` with the accessor of that dtype), and whoever holds a table also holds the
arrays it points to.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hexapod_env import jit

Layout = tuple[tuple[str, type, int, bool], ...]
"""Rows of a table: ``(name, dtype, ndim, written)`` each, ndim 1 or 2, ``written`` where a
kernel writes the array through the table (it must then be writeable)."""


def pack(layout: Layout, arrays: Sequence[np.ndarray]) -> np.ndarray:
    """The (n, 3) int64 table ``(address, rows, columns)`` of ``arrays``, row by ``layout``.

    Raises:
        ValueError: if the count differs from the layout's, or an array has another dtype or
            number of dimensions than its row, is not C-contiguous, or is read-only in a row
            that the kernel writes (naming the row).
    """
    if len(arrays) != len(layout):
        raise ValueError(f"pack needs {len(layout)} arrays for its layout, got {len(arrays)}")
    table = np.zeros((len(layout), 3), dtype=np.int64)
    for row, ((name, dtype, ndim, written), a) in enumerate(zip(layout, arrays, strict=True)):
        if not isinstance(a, np.ndarray) or a.dtype != dtype or a.ndim != ndim:
            found = f"{a.dtype}, {a.ndim}-D" if isinstance(a, np.ndarray) else type(a).__name__
            raise ValueError(
                f"table row {name!r} must be a {ndim}-D {np.dtype(dtype)} array, got {found}"
            )
        if not a.flags.c_contiguous:
            raise ValueError(f"table row {name!r} must be C-contiguous")
        if written and not a.flags.writeable:
            raise ValueError(f"table row {name!r} is written by the kernel: it must be writeable")
        table[row, 0] = a.ctypes.data
        table[row, 1] = a.shape[0]
        table[row, 2] = a.shape[1] if ndim == 2 else 0
    return table


if jit.ENABLED:
    import numba
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def _pointer(typingctx, address):
        """The integer ``address`` as a ``void*``."""
        if not isinstance(address, types.Integer):
            return None

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)

        return types.voidptr(address), codegen

    @jit.kernel
    def f64(table, i):
        """Row ``i`` of ``table`` as a float64 vector."""
        return numba.carray(_pointer(table[i, 0]), (table[i, 1],), np.float64)

    @jit.kernel
    def f64_2d(table, i):
        """Row ``i`` of ``table`` as a float64 matrix."""
        return numba.carray(_pointer(table[i, 0]), (table[i, 1], table[i, 2]), np.float64)

    @jit.kernel
    def i64(table, i):
        """Row ``i`` of ``table`` as an int64 vector."""
        return numba.carray(_pointer(table[i, 0]), (table[i, 1],), np.int64)

    @jit.kernel
    def bool_2d(table, i):
        """Row ``i`` of ``table`` as a boolean matrix."""
        return numba.carray(_pointer(table[i, 0]), (table[i, 1], table[i, 2]), np.bool_)

else:  # pragma: no cover - exercised only where numba is absent

    def _unavailable(table, i):
        raise RuntimeError("reading an array table needs numba")

    f64 = f64_2d = i64 = bool_2d = _unavailable


__all__ = ["Layout", "bool_2d", "f64", "f64_2d", "i64", "pack"]
