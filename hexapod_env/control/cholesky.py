"""Dense Cholesky factorisation and solve of small SPD systems, compiled (≤ ~30 unknowns).

LAPACK through NumPy costs several microseconds of call overhead per solve; these loops
run inside other kernels with none (the warm active-set step, the minimum-norm forces).
"""

from __future__ import annotations

import math

from hexapod_env.jit import kernel


@kernel
def cholesky(S, m) -> bool:
    """In-place lower Cholesky factor of the leading m×m block of S; False if not PD."""
    for j in range(m):
        d = S[j, j]
        for p in range(j):
            d -= S[j, p] * S[j, p]
        if not d > 1e-14 * (1.0 + abs(S[j, j])):
            return False
        d = math.sqrt(d)
        S[j, j] = d
        for i in range(j + 1, m):
            s = S[i, j]
            for p in range(j):
                s -= S[i, p] * S[j, p]
            S[i, j] = s / d
    return True


@kernel
def cho_solve(S, m, rhs) -> None:
    """Solve (L Lᵀ) y = rhs in place, L the factor left in S by :func:`cholesky`."""
    for i in range(m):
        s = rhs[i]
        for p in range(i):
            s -= S[i, p] * rhs[p]
        rhs[i] = s / S[i, i]
    for i in range(m - 1, -1, -1):
        s = rhs[i]
        for p in range(i + 1, m):
            s -= S[p, i] * rhs[p]
        rhs[i] = s / S[i, i]
