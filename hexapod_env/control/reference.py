"""High-accuracy reference solves with Clarabel (interior point), for tests and benchmarks.

Clarabel is in the ``test`` extra; the controllers never need it.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control.qp import INF, INFEASIBLE, NUMERICAL, QP, SOLVED, QPResult


def solve_reference(qp: QP, tol: float = 1e-10) -> QPResult:
    """Solve ``qp`` with Clarabel at tolerance ``tol`` (finite bounds only become rows)."""
    import clarabel
    from scipy import sparse

    n = qp.n
    eq = slice(0, qp.n_eq)
    rows, rhs = [qp.C[eq]], [qp.lo[eq]]
    ineq_c, ineq_lo, ineq_hi = qp.C[qp.n_eq :], qp.lo[qp.n_eq :], qp.hi[qp.n_eq :]
    eye = np.eye(n)
    for a, lo, hi in ((ineq_c, ineq_lo, ineq_hi), (eye, qp.lb, qp.ub)):
        up = np.abs(hi) < 0.5 * INF
        dn = np.abs(lo) < 0.5 * INF
        rows += [a[up], -a[dn]]
        rhs += [hi[up], -lo[dn]]
    a_all = np.vstack(rows)
    b_all = np.concatenate(rhs)
    cones = [clarabel.ZeroConeT(qp.n_eq), clarabel.NonnegativeConeT(a_all.shape[0] - qp.n_eq)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = tol
    settings.tol_ktratio = 1e-8
    settings.max_iter = 200
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(qp.H)), qp.f, sparse.csc_matrix(a_all), b_all, cones, settings
    )
    sol = solver.solve()
    raw = str(sol.status)
    if raw.startswith("Solved") or raw.startswith("AlmostSolved"):
        status = SOLVED
    elif "Infeasible" in raw:
        status = INFEASIBLE
    else:
        status = NUMERICAL
    return QPResult(np.asarray(sol.x), status, int(sol.iterations))
