"""A dense QP with bounds and two-sided rows, and the solver backends that take it.

    minimise ½ xᵀ H x + fᵀ x   subject to   lb ≤ x ≤ ub,   lo ≤ C x ≤ hi

The first ``n_eq`` rows of C are equalities (lo = hi). Backends keep per-key state (warm
start and problem structure per stance set) and forget it on :meth:`reset`. Statuses are
reported by name (:data:`SOLVED` and friends), never by a solver's integer code.

Dense Cholesky factorisation and solve of small SPD systems, compiled (≤ ~30 unknowns).

LAPACK through NumPy costs several microseconds of call overhead per solve; these loops
run inside other kernels with none (the warm active-set step, the minimum-norm forces).

Warm active-set step: solve a QP exactly on the previous step's active set, if it is optimal.

From one 1 kHz control step to the next the optimal active set of the force distribution
rarely changes (DAQP needs 1.1 iterations per step on average along a replayed walk, and
most of its time goes into refreshing its factorisation for new data). So before calling
the full solver, :func:`solve_on_active_set` takes the last optimal active set 𝒜 as a guess
and solves the equality-constrained QP it defines,

    minimise ½ xᵀ D x + fᵀ x   subject to   a_iᵀ x = β_i  (i ∈ 𝒜),        D diagonal,

by fixing the variables whose bounds are active and eliminating the rest through the Schur
complement S = A_F D_F⁻¹ A_Fᵀ of the active rows (one small Cholesky factorisation), then
refining x itself on the active rows (see :func:`_attempt`: x recovered from the multipliers
alone misses those rows by ~1e-7 where D spans seven decades). The result is accepted only
if it satisfies the KKT conditions of the *whole* QP: every bound and row, active or not,
holds within ``primal_tol`` (the active ones as equalities, so round-off cannot slip
through) and every active inequality's multiplier has the sign of a binding constraint
(within ``dual_tol``). For a convex QP those conditions are
sufficient for optimality, so an accepted step is the same optimum the full solver would
return, to round-off. Otherwise nothing is returned and the caller runs the full solver.

Conventions are those of :class:`~hexapod_env.control.qp.QP`: bounds on x and on the rows of
C in one pair of arrays (``lower``, ``upper``) of length n + m, the first ``n_eq`` rows of C
equalities. ``side[i]`` is +1 where constraint i is active at its upper bound, −1 at its
lower bound, 0 where inactive.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.control.base import all_finite
from hexapod_env.jit import kernel


@kernel
def cholesky(S, m) -> bool:
    """In-place lower Cholesky factor of the leading m×m block of S; False if not PD."""
    return cholesky_pivot(S, m) < 0


@kernel
def cholesky_pivot(S, m) -> int:
    """:func:`cholesky`, returning −1 on success, else the first pivot j whose row of the
    leading (j+1)×(j+1) block depends (numerically) on the rows before it."""
    for j in range(m):
        d = S[j, j]
        for p in range(j):
            d -= S[j, p] * S[j, p]
        if not d > 1e-14 * (1.0 + abs(S[j, j])):
            return j
        d = math.sqrt(d)
        S[j, j] = d
        for i in range(j + 1, m):
            s = S[i, j]
            for p in range(j):
                s -= S[i, p] * S[j, p]
            S[i, j] = s / d
    return -1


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


ACCEPTED = 0
NOT_OPTIMAL = 1
"""An inactive constraint is violated or an active one has a multiplier of the wrong sign."""
DEPENDENT = 2
"""The active rows are (numerically) linearly dependent: S is not positive definite. The
first active inequality row that depends on the rows before it (in row order) is then
suggested to leave the active set (:func:`_attempt`)."""
REFINEMENTS = 1
"""Steps of iterative refinement of the solution on the active rows (:func:`_attempt`)."""
WARM_UPDATES = 8
"""Changes of the guessed active set that the controllers' warm step may make before it
gives the step to the full solver (:func:`solve_on_active_set`'s ``updates``)."""


@kernel
def _row_patterns(C):
    """(cols, counts): the nonzero columns of each row of C, ascending, ``cols[r, :counts[r]]``."""
    m, n = C.shape
    cols = np.empty((m, n), dtype=np.int64)
    counts = np.zeros(m, dtype=np.int64)
    for r in range(m):
        c = 0
        for i in range(n):
            if C[r, i] != 0.0:
                cols[r, c] = i
                c += 1
        counts[r] = c
    return cols, counts


@kernel
def _attempt(H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side):
    """:func:`solve_on_active_set`'s solve and KKT check, with the change of the active
    set that the check suggests.

    Returns:
        (code, index, side): on :data:`NOT_OPTIMAL`, the constraint (index into
        ``lower``/``upper``, −1 for none) whose side to set to ``side`` next: the most
        violated inactive bound or row (made active at the violated bound) or, where the
        primal point is feasible, the active inequality whose multiplier is most negative
        (made inactive). A primal violation of an active row, which only round-off causes,
        suggests nothing. On :data:`DEPENDENT`, the first active row that the factorisation
        of S finds dependent on the rows before it, made inactive, so that the working set
        stays linearly independent, as in a dual active-set method: where a new bound fixes
        a variable that an active row also holds (u ≥ 0 with u − τ ≥ 0 active: both would
        fix τ = 0 as τ changes sign), that row leaves. An equality row suggests nothing.
    """
    n, m = C.shape[1], C.shape[0]
    # C's rows are sparse (2–3 entries of 36 but for the equalities); every sum below runs
    # over a row's nonzero entries only, in ascending order. The terms left out are exact
    # zeros, so each sum is the dense one's (up to the sign of a zero result).
    cols, counts = _row_patterns(C)
    fixed = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if side[i] > 0:
            fixed[i], x[i] = True, upper[i]
        elif side[i] < 0:
            fixed[i], x[i] = True, lower[i]
    rows = np.empty(m, dtype=np.int64)
    na = 0
    for r in range(m):
        if r < n_eq or side[n + r] != 0:
            rows[na] = r
            na += 1
    # β_a − (fixed part of row a).
    beta = np.empty(na)
    for a in range(na):
        r = rows[a]
        s = upper[n + r] if (r < n_eq or side[n + r] > 0) else lower[n + r]
        for p in range(counts[r]):
            i = cols[r, p]
            if fixed[i]:
                s -= C[r, i] * x[i]
        beta[a] = s
    dinv = np.zeros(n)
    for i in range(n):
        if not fixed[i]:
            dinv[i] = 1.0 / H[i, i]
    # S μ = −(β + A D⁻¹ f): the multipliers of the active rows.
    S = np.empty((na, na))
    mu = np.empty(na)
    for a in range(na):
        ra = rows[a]
        acc = 0.0
        for p in range(counts[ra]):
            i = cols[ra, p]
            acc += C[ra, i] * dinv[i] * f[i]
        mu[a] = -(beta[a] + acc)
        for b in range(a + 1):
            rb = rows[b]
            s = 0.0
            for p in range(counts[ra]):
                i = cols[ra, p]
                if C[rb, i] != 0.0:
                    s += C[ra, i] * dinv[i] * C[rb, i]
            S[a, b] = s
            S[b, a] = s
    pivot = cholesky_pivot(S, na)
    if pivot >= 0:
        r = rows[pivot]
        return DEPENDENT, (n + r if r >= n_eq else -1), 0
    cho_solve(S, na, mu)
    # x_F = −D_F⁻¹ (f + A_Fᵀ μ) loses the active rows: where D is tiny (the u variables'
    # regularisation, ~1e-10 against ~1e-3 for τ) x_F is a large multiple of a small
    # difference, so μ's round-off (~1e-17) becomes ~1e-7 of x_F. Refining μ cannot mend that
    # (its correction lies below μ's last digit), so x itself is refined: with the residual r
    # of the active rows, S δ = r, x_F −= D_F⁻¹ A_Fᵀ δ and μ += δ (the projection onto the
    # active rows in D's metric, keeping stationarity); one step leaves ~1e-13.
    grad = np.empty(n)
    for i in range(n):
        grad[i] = f[i]
    for a in range(na):
        r = rows[a]
        for p in range(counts[r]):
            i = cols[r, p]
            grad[i] += C[r, i] * mu[a]
    for i in range(n):
        if not fixed[i]:
            x[i] = -dinv[i] * grad[i]
    resid = np.empty(na)
    for _ in range(REFINEMENTS):
        for a in range(na):
            r = rows[a]
            v = -beta[a]
            for p in range(counts[r]):
                i = cols[r, p]
                if not fixed[i]:
                    v += C[r, i] * x[i]
            resid[a] = v
        cho_solve(S, na, resid)
        step = np.zeros(n)
        for a in range(na):
            mu[a] += resid[a]
            r = rows[a]
            for p in range(counts[r]):
                i = cols[r, p]
                step[i] += C[r, i] * resid[a]
        for i in range(n):
            grad[i] += step[i]
            if not fixed[i]:
                x[i] -= dinv[i] * step[i]
    # The checks are those of the plain KKT test, in the same arithmetic; the worst failure
    # of each kind is kept as the suggested change.
    worst_primal, add, add_side = -1.0, -1, 0
    worst_dual, drop = -1.0, -1
    for i in range(n):
        if fixed[i]:
            nu = -(H[i, i] * x[i] + grad[i])
            if nu * side[i] < -dual_tol and -(nu * side[i]) > worst_dual:
                worst_dual, drop = -(nu * side[i]), i
            new_side[i] = side[i]
        else:
            new_side[i] = 0
            if x[i] < lower[i] - primal_tol and lower[i] - x[i] > worst_primal:
                worst_primal, add, add_side = lower[i] - x[i], i, -1
            elif x[i] > upper[i] + primal_tol and x[i] - upper[i] > worst_primal:
                worst_primal, add, add_side = x[i] - upper[i], i, 1
    for a in range(na):
        r = rows[a]
        if r >= n_eq and mu[a] * side[n + r] < -dual_tol and -(mu[a] * side[n + r]) > worst_dual:
            worst_dual, drop = -(mu[a] * side[n + r]), n + r
    off_bound = False
    for r in range(m):
        # Every row is checked, the active ones too: round-off in the solve would show here.
        new_side[n + r] = 1 if r < n_eq else side[n + r]
        v = 0.0
        for p in range(counts[r]):
            i = cols[r, p]
            v += C[r, i] * x[i]
        low, high = lower[n + r], upper[n + r]
        below, above = v < low - primal_tol, v > high + primal_tol
        if r < n_eq or side[n + r] > 0:  # active at the upper bound: must sit on it
            off_bound |= below or above or v < high - primal_tol
        elif side[n + r] < 0:
            off_bound |= below or above or v > low + primal_tol
        elif below and low - v > worst_primal:
            worst_primal, add, add_side = low - v, n + r, -1
        elif above and v - high > worst_primal:
            worst_primal, add, add_side = v - high, n + r, 1
    if off_bound:
        return NOT_OPTIMAL, -1, 0
    if add >= 0:
        return NOT_OPTIMAL, add, add_side
    if drop >= 0:
        return NOT_OPTIMAL, drop, 0
    return ACCEPTED, -1, 0


@kernel
def solve_on_active_set(
    H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side, updates=0
) -> int:
    """Solve the QP on the guessed active set ``side`` and check its optimality; where the
    check fails, change the guess by one constraint and try again, up to ``updates`` times.

    Each change is the one :func:`_attempt` suggests: the most violated inactive bound or row
    becomes active, or, at a feasible point, the active inequality with the most negative
    multiplier becomes inactive (one step of a primal-dual active-set method), or, where the
    active rows are dependent, the first dependent inequality row becomes inactive; where that
    row is the one just made active, the last of its variables held at a bound is freed
    instead (the working set stays linearly independent, and the change is an exchange of
    the two constraints, as a dual active-set method's drop step makes it). Only a point
    that passes the whole KKT check is accepted, whatever the number of changes, so an
    accepted result is the QP's optimum either way; ``side`` itself is never written.

    Args:
        H: Diagonal Hessian as an (n, n) array (only the diagonal is read; must be > 0).
        f: Linear cost (n,). C: Rows (m, n). lower, upper: Bounds (n + m,).
        n_eq: Leading rows of C that are equalities (always active).
        side: Guessed active set (n + m,) int: +1 upper, −1 lower, 0 inactive.
        primal_tol: Largest accepted violation of an inactive bound or row.
        dual_tol: Largest accepted multiplier of the wrong sign.
        x: Output solution (n,), written whatever the outcome.
        new_side: Output active set (n + m,) of the accepted solution (equalities as +1).
        updates: Changes of the guess allowed after the first attempt.

    Returns:
        :data:`ACCEPTED`, :data:`NOT_OPTIMAL` or :data:`DEPENDENT`.
    """
    code, index, value = _attempt(
        H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side
    )
    if code == ACCEPTED or index < 0 or updates <= 0:
        return code
    n = C.shape[1]
    guess = side.copy()  # the caller's guess stays as it was (and may be read-only)
    for _ in range(updates):
        guess[index] = value
        added = index if value != 0 else -1
        code, index, value = _attempt(
            H, f, C, lower, upper, n_eq, guess, primal_tol, dual_tol, x, new_side
        )
        if code == DEPENDENT and index >= 0 and index == added:
            # The row just made active depends on the working set through a variable that an
            # active bound fixes (v = u − τ ≥ 0 reached while u = 0: τ changes sign); that
            # bound leaves instead, so the new row stays.
            index = _fixed_variable(C, guess, added - n)
        if code == ACCEPTED or index < 0:
            return code
    return code


@kernel
def _fixed_variable(C, side, r) -> int:
    """The last variable of row ``r`` of C held at a bound by ``side``, or −1 if none."""
    for i in range(C.shape[1] - 1, -1, -1):
        if side[i] != 0 and C[r, i] != 0.0:
            return i
    return -1


def sides_from_multipliers(lam: np.ndarray) -> np.ndarray:
    """Active set in :func:`solve_on_active_set`'s convention from DAQP's multipliers.

    DAQP reports λ > 0 for a constraint at its upper bound and λ < 0 at its lower bound.
    """
    return np.sign(lam).astype(np.int64)


def is_diagonal(H: np.ndarray) -> bool:
    """Whether H is diagonal with a positive diagonal (the warm step's requirement)."""
    d = np.diag(H)
    return bool(np.all(d > 0.0) and np.count_nonzero(H) == np.count_nonzero(d))


INF = 1e30
"""Stand-in for an infinite bound in solver calls."""

SOLVED = "solved"
INFEASIBLE = "infeasible"
MAX_ITER = "max_iter"
NUMERICAL = "numerical_error"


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

    @classmethod
    def failed(cls, qp: QP, status: str, solve_time: float = 0.0) -> QPResult:
        """A solve of ``qp`` that gave no solution: x NaN, no row active, no iterations."""
        return cls(np.full(qp.n, np.nan), status, 0, np.zeros(qp.m, dtype=bool), solve_time)


class DaqpBackend:
    """DAQP, a dual active-set solver: exact at its tolerance, with a warm active-set step.

    One workspace per key (stance set and variant) is set up once and then updated in place,
    so each solve starts from the previous step's active set (warm start). Before that, where
    H is diagonal, the previous optimal active set is tried directly
    (:func:`~hexapod_env.control.qp.solve_on_active_set`): if its solution passes the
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
        self._note_h(qp, key, update_h)
        if warm:
            result = self._warm(qp, key, start)
            if result is not None:
                return result
        return self._daqp_solve(qp, key, self._h_pending.pop(key), start)

    def _warm_side(self, key) -> np.ndarray | None:
        """The last optimal active set of ``key`` if the warm step may use it, else None
        (also read by the controller's own warm step and, through
        :class:`~hexapod_env.control.fast.WarmStart`, by the walker's fast step)."""
        if not (self.warm_active_set and self._diagonal.get(key, False)):
            return None
        return self._sides.get(key)

    def _accept_warm(self, key, side: np.ndarray, hits: int = 1) -> None:
        """Record a solution obtained with the warm step on ``_warm_side(key)``, whose optimal
        active set is ``side`` (the caller must not write to it afterwards); ``hits``: the
        warm steps this stands for (the last of a run of them, each on the one before)."""
        self._sides[key] = side
        self.warm_hits += hits

    def _warm(self, qp: QP, key, start: float) -> QPResult | None:
        side = self._warm_side(key)
        if side is None or side.shape[0] != qp.n + qp.m:
            return None
        x, new_side = np.empty(qp.n), np.empty_like(side)
        code = solve_on_active_set(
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
            WARM_UPDATES,
        )
        if code != ACCEPTED:
            return None
        self._accept_warm(key, new_side)
        active = new_side[qp.n :] != 0
        return QPResult(x, SOLVED, 0, active, time.perf_counter() - start)

    def infeasible(self, qp: QP, key, update_h: bool = True) -> QPResult:
        """The result of a solve of ``qp`` that the caller knows to be infeasible, without
        running DAQP (status infeasible, 0 iterations), and the state a failed solve leaves
        (``key``'s workspace and warm start dropped): later solves go as if DAQP had been
        called. ``update_h`` as for :meth:`solve`."""
        self._note_h(qp, key, update_h)
        self._h_pending.pop(key)
        self._drop(key)
        return QPResult.failed(qp, INFEASIBLE)

    def _note_h(self, qp: QP, key, update_h: bool) -> None:
        """Record, before a solve of ``key``, whether its H is diagonal (the warm step's
        requirement) and whether DAQP must refresh H (``update_h``: H changed)."""
        if update_h or key not in self._diagonal:
            self._diagonal[key] = is_diagonal(qp.H)
        self._h_pending[key] = self._h_pending.get(key, False) or update_h

    def _drop(self, key) -> None:
        """Forget ``key``'s workspace and warm start, as after a failed solve."""
        self._models.pop(key, None)
        self._sides.pop(key, None)

    def _daqp_solve(self, qp: QP, key, update_h: bool, start: float) -> QPResult:
        n = qp.n
        model = self._models.get(key)
        if model is None or model[1] != qp.shape:
            sense = np.zeros(n + qp.m, dtype=np.int32)
            sense[n : n + qp.n_eq] = 5
            ws = self._daqp.Model()
            flag = ws.setup(qp.H, qp.f, qp.C, qp.upper, qp.lower, sense)[0]
            if flag < 0:  # no workspace to solve with (an infeasible or unfactorable QP)
                self._drop(key)
                status = self._STATUS.get(flag, NUMERICAL)
                return QPResult.failed(qp, status, time.perf_counter() - start)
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
            self._drop(key)
            x = np.full(n, np.nan)
        else:
            side = sides_from_multipliers(lam)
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

    def infeasible(self, qp: QP, key, update_h: bool = True) -> QPResult:
        """A solve of ``qp`` that the caller knows to be infeasible: OSQP runs all the same,
        since its iterates, which the next solve of ``key`` starts from, move with every
        solve, failed or not (its result then says what OSQP found)."""
        return self.solve(qp, key, update_h)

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
