"""The paper's energy QP: minimise the instantaneous electrical power (eqs. 15–27).

With τ = u − v, u, v ≥ 0 (eqs. 17–18) the power of eq. (13) becomes the QP (22)–(27), with
the errata of DESIGN section 2 and the regeneration fraction κ of :mod:`hexapod_env.energy`:

    P = (u − v)ᵀ R (u − v) + g_uᵀ u + g_vᵀ v,
    g_u = c (ω⁺ − κη² ω⁻),   g_v = c (ω⁻ − κη² ω⁺),   ω± = max(±ω, 0),   R = diag(r).   (23)–(27)

g_u + g_v = c|ω|(1 − κη²) ≥ 0, so at the optimum min(u, v) = 0 and P equals eq. (13) exactly.

Here the stance-joint torques are the variables (λ follows from them leg by leg, see
:func:`~hexapod_env.control.qp_controller.base_qp`) and v is eliminated through v = u − τ:
x = [τ_s (3k); u (3k)] for the k stance legs (swing-leg torques are fixed by their own rows of
eq. 28 and are not optimised), v ≥ 0 is the row u − τ_s ≥ 0, the torque limits are bounds, H is
diagonal, and eq. (28)'s 24 equalities shrink to the 6 base rows. :func:`paper_qp` keeps the
full formulation of eqs. (29)–(32) in (u, v, λ) with all 24 equalities, for reference solves.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control.problem import ForceProblem
from hexapod_env.control.qp import INF, QP
from hexapod_env.control.qp_controller import OBJECTIVE_ENERGY, QPController
from hexapod_env.energy import PowerModel
from hexapod_env.jit import kernel

MIN_JOULE = 1e-6
"""Floor on the Joule coefficient r in the objective [W/(N·m)²], keeping H positive definite
for ideal (R = 0) drives; the default drives (r ≥ 5.4e-4) never meet it. Chosen from the sweep of
``python benchmarks/min_joule_sweep.py`` (the 21 ideal-motor replays of the numerical study
and issue 20's case, 6 phases each): fallbacks the floor itself causes (beyond those at every
value, the infeasible steps) 89 / 18 / 6 / 1 / 0 at 1e-9 / 1e-8 / 1e-7 / 3e-7 / 1e-6, and
none above; average power against 1e-8: at most +0.020 % (mean +0.004 %) at 1e-6, +0.080 %
at 3e-6, +0.46 % at 1e-5, +8.1 % at 1e-4. 1e-6 is the smallest floor without such failures."""
U_REGULARISATION = 1e-7
"""Weight on u² relative to r, making H strictly convex for DAQP; u stays at max(τ, 0) at the
optimum, so the objective is perturbed by at most this fraction of the Joule term."""


def split_terms(c, regen, omega):
    """Linear cost (g_u, g_v) of u and v, eq. (26) with the errata and κ [W/(N·m)].

    Plain arithmetic on scalars (inside kernels) or arrays (NumPy broadcasting).

    Args:
        c: Mechanical-power coefficient [-]. regen: κη² [-]. omega: Joint velocity [rad/s].
    """
    w_pos = np.maximum(omega, 0.0)
    w_neg = np.maximum(-omega, 0.0)
    return c * (w_pos - regen * w_neg), c * (w_neg - regen * w_pos)


_split_terms = kernel(split_terms)


def split_cost(power: PowerModel, omega: np.ndarray, joints=slice(None)):
    """Eq. (26)'s (g_u, g_v) of the selected joints (see :func:`split_terms`) [W/(N·m)].

    Args:
        power: Power model. omega: Velocities of the selected joints [rad/s].
        joints: Which of the 18 joints ``omega`` belongs to (index array or slice).
    """
    return split_terms(power.c[joints], power.regen[joints], omega)


@kernel
def _energy_objective(c, regen, omega, sj, f) -> None:
    """f = [−g_v; g_u + g_v] over the stance joints ``sj`` (x = [τ_s; u], v = u − τ_s)."""
    nf = sj.shape[0]
    for i in range(nf):
        j = sj[i]
        g_u, g_v = _split_terms(c[j], regen[j], omega[j])
        f[i] = -g_v
        f[nf + i] = g_u + g_v


class EnergyQP(QPController):
    """Energy-optimal force distribution (the paper's controller).

    Args:
        min_joule: Floor on the Joule coefficient r in the objective [W/(N·m)²], > 0
            (default :data:`MIN_JOULE`). Other arguments: see :class:`QPController`.
    """

    name = "energy"
    _warm_objective = OBJECTIVE_ENERGY  # set_objective: _energy_objective, then H once

    def __init__(self, *args, min_joule: float = MIN_JOULE, **kw):
        if not isinstance(min_joule, (int, float)) or not 0.0 < min_joule < 1.0:
            raise ValueError(f"min_joule must be within (0, 1) W/(N·m)², got {min_joule!r}")
        self.min_joule = float(min_joule)
        super().__init__(*args, **kw)

    def extra_structure(self, k: int) -> dict:
        nf = 3 * k
        rows = np.hstack([-np.eye(nf), np.eye(nf)])  # v = u − τ_s ≥ 0
        return {"n_extra": nf, "extra_rows": rows, "extra_lo": 0.0, "extra_hi": INF}

    def set_objective(self, qp: QP, sj: np.ndarray, omega: np.ndarray) -> bool:
        nf = sj.shape[0]
        power = self.power_model
        _energy_objective(power.c, power.regen, omega, sj, qp.f)
        if qp.lower[nf] == 0.0:  # H and the u ≥ 0 bounds are constant once written
            return False
        r_s = np.maximum(power.r[sj], self.min_joule)
        qp.H[np.diag_indices(2 * nf)] = np.concatenate([2.0 * r_s, 2.0 * U_REGULARISATION * r_s])
        qp.lower[nf : 2 * nf] = 0.0
        return True


def paper_qp(problem: ForceProblem, power: PowerModel, omega: np.ndarray) -> QP:
    """Eqs. (22)–(37) as written: x = [u (18); v (18); λ (3k)], 24 dynamics equalities.

    Swing-leg forces are absent (their feet carry none). No regularisation: H is PSD of
    rank 18, as the paper's (23). Used for reference solves with a conic solver.
    """
    nj, nf = 18, problem.nf
    n_fric = 4 * problem.k
    qp = QP(
        2 * nj + nf, 24 + nj + n_fric, 24, [("dynamics", 24), ("torque", nj), ("friction", n_fric)]
    )
    g_u, g_v = split_cost(power, omega)
    e = np.hstack([np.eye(nj), -np.eye(nj), np.zeros((nj, nf))])  # τ = u − v, eq. (18)
    qp.H[:] = 2.0 * e.T @ (power.r[:, None] * e)  # eq. (23)
    qp.f[: 2 * nj] = np.concatenate([g_u, g_v])  # eq. (26)
    s_t = np.vstack([np.zeros((6, nj)), np.eye(nj)])
    qp.C[:24] = np.hstack([s_t, -s_t, np.vstack([problem.Gb_T, problem.A])])  # eq. (30)
    qp.C[24 : 24 + nj] = e
    qp.C[24 + nj :, 2 * nj :] = problem.friction_matrix()
    qp.lo[:24] = qp.hi[:24] = problem.b  # eq. (31)
    qp.lo[24 : 24 + nj], qp.hi[24 : 24 + nj] = -problem.tau_limit, problem.tau_limit
    qp.hi[24 + nj :] = 0.0
    qp.lb[: 2 * nj] = 0.0
    qp.lb[2 * nj :] = np.maximum(problem.normal_lower(), -INF)
    return qp
