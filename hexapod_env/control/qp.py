"""A dense QP with bounds and two-sided rows, and the solver backends that take it.

    minimise ½ xᵀ H x + fᵀ x   subject to   lb ≤ x ≤ ub,   lo ≤ C x ≤ hi

The first ``n_eq`` rows of C are equalities (lo = hi). Backends keep per-key state (warm
start and problem structure per stance set) and forget it on :meth:`reset`. Statuses are
reported by name (:data:`SOLVED` and friends), never by a solver's integer code.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.control import active_set
from hexapod_env.control.base import all_finite

INF = 1e30
"""Stand-in for an infinite bound in solver calls."""

SOLVED = "solved"
INFEASIBLE = "infeasible"
MAX_ITER = "max_iter"
NUMERICAL = "numerical_error"
NON_FINITE = "non_finite_solution"


class QP:
    """Dense QP data (see module docstring), laid out as DAQP takes it.

    Bounds on x and on the rows of C live in two arrays of length n + m (``lower``,
    ``upper``): the first n entries bound x, the rest bound C x. ``lb``, ``ub``, ``lo``,
    ``hi`` are views into them. Infinite bounds are stored as ±:data:`INF`.

    Args:
        n: Number of variables. m: Number of rows of C. n_eq: Leading equality rows.
        row_kinds: (name, count) of consecutive row groups of C, for active-set reporting.

    Attributes:
        n, m: Sizes (fixed: the arrays are written in place, never replaced).
    """

    def __init__(self, n: int, m: int, n_eq: int, row_kinds: list[tuple[str, int]]):
        self.H = np.zeros((n, n))
        self.f = np.zeros(n)
        self.C = np.zeros((m, n))
        self.lower = np.full(n + m, -INF)
        self.upper = np.full(n + m, INF)
        self.n, self.m = n, m
        self.shape = (n, m)
        self.n_eq = n_eq
        self.row_kinds = row_kinds
        if sum(c for _, c in row_kinds) != m:
            raise ValueError("row_kinds must account for every row of C")
        self.kind_starts = np.cumsum([0] + [c for _, c in row_kinds[:-1]], dtype=np.int64)
        self.active_memo: dict[bytes, dict[str, int]] = {}
        """Per-kind active-row dicts by their count vector's bytes (see ``active_counts``)."""

    @property
    def lb(self) -> np.ndarray:
        return self.lower[: self.n]

    @property
    def ub(self) -> np.ndarray:
        return self.upper[: self.n]

    @property
    def lo(self) -> np.ndarray:
        return self.lower[self.n :]

    @property
    def hi(self) -> np.ndarray:
        return self.upper[self.n :]


@dataclass
class QPResult:
    """Outcome of one solve.

    Attributes:
        x: Primal solution (NaN-filled when the solver failed to return one).
        status: One of the module's status names.
        iterations: Solver iterations.
        active_rows: Boolean mask of active rows of C (empty where unknown).
        solve_time: Solver wall time [s].
    """

    x: np.ndarray
    status: str
    iterations: int = 0
    active_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    solve_time: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == SOLVED and all_finite(self.x)


class DaqpBackend:
    """DAQP, a dual active-set solver: exact at its tolerance, with a warm active-set step.

    One workspace per key (stance set and variant) is set up once and then updated in place,
    so each solve starts from the previous step's active set (warm start). Before that, where
    H is diagonal, the previous optimal active set is tried directly
    (:func:`~hexapod_env.control.active_set.solve_on_active_set`): if its solution passes the
    full KKT check it is the optimum, and DAQP is not called at all (reported with
    ``iterations=0``). Both paths give the same optimum to round-off.

    Args:
        iter_limit: Maximum active-set iterations.
        primal_tol: Primal feasibility tolerance (DAQP's, and the warm step's check).
        warm_active_set: Try the previous optimal active set before DAQP.
        dual_tol: Largest wrong-sign multiplier the warm step accepts.
    """

    name = "daqp"
    _STATUS = {1: SOLVED, 2: SOLVED, -1: INFEASIBLE, -4: MAX_ITER}

    def __init__(
        self,
        iter_limit: int = 1000,
        primal_tol: float = 1e-7,
        warm_active_set: bool = True,
        dual_tol: float = 1e-9,
    ):
        import daqp

        self._daqp = daqp
        self.settings = {"iter_limit": int(iter_limit), "primal_tol": float(primal_tol)}
        self.warm_active_set = bool(warm_active_set)
        self.dual_tol = float(dual_tol)
        self.warm_hits = 0
        """Solves answered by the warm active-set step since the last reset."""
        self.reset()

    def reset(self) -> None:
        """Drop all workspaces and with them every warm start."""
        self._models: dict = {}
        self._sides: dict = {}
        self._diagonal: dict = {}
        self._h_pending: dict = {}
        self.warm_hits = 0

    def __getstate__(self):
        # Workspaces are warm-start caches (not picklable); a copy starts cold.
        return {
            "settings": self.settings,
            "warm_active_set": self.warm_active_set,
            "dual_tol": self.dual_tol,
        }

    def __setstate__(self, state):
        self.__init__(
            **state["settings"],
            warm_active_set=state.get("warm_active_set", True),
            dual_tol=state.get("dual_tol", 1e-9),
        )

    def solve(self, qp: QP, key, update_h: bool = True, warm: bool = True) -> QPResult:
        """Solve ``qp``; ``key`` identifies problems with the same structure for warm start.

        ``update_h=False`` promises that H is unchanged since the key's last solve;
        ``warm=False`` skips the warm active-set step (the caller has just tried it).
        """
        start = time.perf_counter()
        if update_h or key not in self._diagonal:
            self._diagonal[key] = active_set.is_diagonal(qp.H)
        self._h_pending[key] = self._h_pending.get(key, False) or update_h
        if warm:
            result = self._warm(qp, key, start)
            if result is not None:
                return result
        return self._daqp_solve(qp, key, self._h_pending.pop(key), start)

    def warm_side(self, key) -> np.ndarray | None:
        """The last optimal active set of ``key`` if the warm step may use it, else None."""
        if not (self.warm_active_set and self._diagonal.get(key, False)):
            return None
        return self._sides.get(key)

    def accept_warm(self, key, side: np.ndarray, hits: int = 1) -> None:
        """Record a solution that a caller obtained with the warm step on ``warm_side(key)``
        (``hits``: the number of such warm steps in a row that this records, ``side`` the
        active set of the last)."""
        self._sides[key] = side
        self.warm_hits += hits

    def _warm(self, qp: QP, key, start: float) -> QPResult | None:
        side = self.warm_side(key)
        if side is None or side.shape[0] != qp.n + qp.m:
            return None
        x, new_side = np.empty(qp.n), np.empty_like(side)
        code = active_set.solve_on_active_set(
            qp.H,
            qp.f,
            qp.C,
            qp.lower,
            qp.upper,
            qp.n_eq,
            side,
            self.settings["primal_tol"],
            self.dual_tol,
            x,
            new_side,
            active_set.WARM_UPDATES,
        )
        if code != active_set.ACCEPTED:
            return None
        self.accept_warm(key, new_side)
        active = new_side[qp.n :] != 0
        return QPResult(x, SOLVED, 0, active, time.perf_counter() - start)

    def _daqp_solve(self, qp: QP, key, update_h: bool, start: float) -> QPResult:
        n = qp.n
        model = self._models.get(key)
        if model is None or model[1] != qp.shape:
            sense = np.zeros(n + qp.m, dtype=np.int32)
            sense[n : n + qp.n_eq] = 5
            ws = self._daqp.Model()
            ws.setup(qp.H, qp.f, qp.C, qp.upper, qp.lower, sense)
            ws.settings = self.settings
            self._models[key] = (ws, qp.shape)
        else:
            # In place: DAQP keeps pointers to these very arrays and refreshes its factors.
            ws = model[0]
            ws.update(qp.H if update_h else None, qp.f, qp.C, qp.upper, qp.lower)
        x, _, flag, info = ws.solve()
        elapsed = time.perf_counter() - start
        status = self._STATUS.get(flag, NUMERICAL)
        lam = info["lam"]
        active = lam[n:] != 0.0
        if status != SOLVED:
            self._models.pop(key, None)
            self._sides.pop(key, None)
            x = np.full(n, np.nan)
        else:
            side = active_set.sides_from_multipliers(lam)
            side[n : n + qp.n_eq] = 1
            self._sides[key] = side
        return QPResult(x, status, info["iterations"], active, elapsed)


class OsqpBackend:
    """OSQP (ADMM) with a fixed dense sparsity pattern per key, updated and warm-started.

    Args:
        eps: Absolute and relative tolerance.
        polish: Run OSQP's solution polishing (needed for accurate power).
        max_iter: Iteration limit.
    """

    name = "osqp"

    def __init__(self, eps: float = 1e-6, polish: bool = True, max_iter: int = 4000):
        import osqp
        from scipy import sparse

        self._osqp, self._sparse = osqp, sparse
        self.eps, self.polish, self.max_iter = float(eps), bool(polish), int(max_iter)
        self.reset()

    def reset(self) -> None:
        """Drop all solver workspaces (and so their warm starts)."""
        self._solvers: dict = {}

    def __getstate__(self):
        return {"eps": self.eps, "polish": self.polish, "max_iter": self.max_iter}

    def __setstate__(self, state):
        self.__init__(**state)

    def solve(self, qp: QP, key, update_h: bool = True, warm: bool = True) -> QPResult:
        """Solve ``qp``; the first solve of a key sets up a workspace, later ones update it.

        ``warm`` is accepted for interface compatibility (OSQP warm-starts its ADMM iterates).
        """
        a = np.vstack([np.eye(qp.n), qp.C])
        lo, hi = qp.lower, qp.upper
        p_upper = np.triu(qp.H)
        # Dense patterns keep the structure fixed across updates (explicit zeros are stored).
        p_mask = np.triu(np.ones_like(qp.H, bool))
        a_mask = np.ones_like(a, bool)
        p_data = p_upper.T[p_mask.T]
        a_data = a.T[a_mask.T]
        start = time.perf_counter()
        solver = self._solvers.get(key)
        if solver is None or solver[1] != a.shape:
            sp = self._sparse
            p_csc = sp.csc_matrix(p_mask.astype(float))
            a_csc = sp.csc_matrix(a_mask.astype(float))
            p_csc.data[:] = p_data
            a_csc.data[:] = a_data
            s = self._osqp.OSQP()
            s.setup(
                p_csc,
                qp.f,
                a_csc,
                lo,
                hi,
                eps_abs=self.eps,
                eps_rel=self.eps,
                polishing=self.polish,
                max_iter=self.max_iter,
                verbose=False,
                warm_starting=True,
            )
            self._solvers[key] = (s, a.shape)
        else:
            s = solver[0]
            s.update(Px=p_data, Ax=a_data, q=qp.f, l=lo, u=hi)
        res = s.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        raw = str(res.info.status).lower()
        if raw == "solved":
            status = SOLVED
        elif "infeasible" in raw:
            status = INFEASIBLE
        elif "maximum iterations" in raw:
            status = MAX_ITER
        else:
            status = NUMERICAL
        x = np.asarray(res.x, dtype=float)
        if status != SOLVED:
            x = np.full(qp.n, np.nan)
        cx = qp.C @ x
        tol = 1e-6 * (1.0 + np.abs(cx))
        active = (np.abs(cx - qp.lo) <= tol) | (np.abs(cx - qp.hi) <= tol)
        return QPResult(x, status, int(res.info.iter), active, elapsed)


BACKENDS = {"daqp": DaqpBackend, "osqp": OsqpBackend}


def make_backend(name: str, **settings):
    """Build a solver backend by name: ``"daqp"`` (default of the controllers) or ``"osqp"``."""
    if name not in BACKENDS:
        raise ValueError(f"solver must be one of {sorted(BACKENDS)}, got {name!r}")
    return BACKENDS[name](**settings)
