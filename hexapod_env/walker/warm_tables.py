"""The fixed arguments of the compiled solve steps, as tables of addresses.

:mod:`hexapod_env.walker.warm_step` and :mod:`hexapod_env.walker.warm_run` receive the arrays that
stay put for a walk (views into ``MjData``, the block's buffers, gains, the energy meter) and for a
stance set (J_c's buffer, eq. (41)'s force layout, the controller's warm-step statics) as two
tables (:mod:`hexapod_env.walker.array_table`): :data:`WALK` and :data:`STANCE` fix each row's
array, and :func:`walk_views` / :func:`stance_views` read them back inside a kernel, in the
same order.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.walker import array_table as at
from hexapod_env.walker.array_table import Layout

F64, I64, BOOL = np.float64, np.int64, np.bool_
WALK: Layout = (
    ("trunk_xmat", F64, 1, False),
    ("qdd", F64, 1, True),
    ("M", F64, 2, True),
    ("qfrc_bias", F64, 1, False),
    ("cdof", F64, 2, False),
    ("subtree_com", F64, 2, False),
    ("site_xpos", F64, 2, False),
    ("rot", F64, 2, False),
    ("kp", F64, 1, False),
    ("kd", F64, 1, False),
    ("tau_limit", F64, 1, False),
    ("controls", F64, 2, True),
    ("q_refs", F64, 2, True),
    ("ctrl", F64, 1, True),
    ("qpos", F64, 1, False),
    ("qvel", F64, 1, False),
    ("normal", F64, 1, False),
    ("meter_acc", F64, 1, True),
    ("meter_c", F64, 1, False),
    ("meter_r", F64, 1, False),
    ("meter_regen", F64, 1, False),
    ("qvel_before", F64, 1, True),
    ("actuator_force", F64, 1, False),
    ("chains", BOOL, 2, False),
    ("roots", I64, 1, False),
)
"""The walk's fixed arrays (:func:`walk_views` reads them back in this order): views into
``MjData``, the block's buffers, gains, the energy meter, the Jacobians' chains."""
WALK_SCALARS = ("dt", "residual_tol", "fall_height", "cos_tilt")
"""The walk's fixed scalars, in this order: physics step [s], largest accepted squared base
residual, fall height [m] and cosine of the largest tilt (:func:`state_check`)."""
STANCE: Layout = (
    ("Jc", F64, 2, True),
    ("sites", I64, 1, False),
    ("legs", I64, 1, False),
    ("flat_index", I64, 1, False),
    ("sj", I64, 1, False),
    ("problem", F64, 1, True),
    ("friction", F64, 2, False),
    ("tau_limit", F64, 1, False),
    ("H", F64, 2, False),
    ("f", F64, 1, True),
    ("C", F64, 2, True),
    ("lower", F64, 1, True),
    ("upper", F64, 1, True),
    ("power_c", F64, 1, False),
    ("power_r", F64, 1, False),
    ("power_regen", F64, 1, False),
    ("kind_starts", I64, 1, False),
)
"""A stance set's fixed arrays (:func:`stance_views` reads them back in this order): J_c's
buffer and index arguments, eq. (41)'s force layout and the controller's warm-step statics."""
STANCE_SCALARS = ("n_eq", "normal_min", "primal_tol", "dual_tol")
"""A stance set's fixed scalars, in this order (``n_eq`` stored as a float)."""
WalkArrays = namedtuple("WalkArrays", [row[0] for row in WALK])
"""The arrays of a :data:`WALK` table by row name (:func:`walk_views`)."""
StanceArrays = namedtuple("StanceArrays", [row[0] for row in STANCE])
"""The arrays of a :data:`STANCE` table by row name (:func:`stance_views`)."""


@kernel
def walk_views(w):
    """The arrays of a :data:`WALK` table, by row name (:class:`WalkArrays`)."""
    return WalkArrays(
        at.f64(w, 0),
        at.f64(w, 1),
        at.f64_2d(w, 2),
        at.f64(w, 3),
        at.f64_2d(w, 4),
        at.f64_2d(w, 5),
        at.f64_2d(w, 6),
        at.f64_2d(w, 7),
        at.f64(w, 8),
        at.f64(w, 9),
        at.f64(w, 10),
        at.f64_2d(w, 11),
        at.f64_2d(w, 12),
        at.f64(w, 13),
        at.f64(w, 14),
        at.f64(w, 15),
        at.f64(w, 16),
        at.f64(w, 17),
        at.f64(w, 18),
        at.f64(w, 19),
        at.f64(w, 20),
        at.f64(w, 21),
        at.f64(w, 22),
        at.bool_2d(w, 23),
        at.i64(w, 24),
    )


@kernel
def stance_views(s):
    """The arrays of a :data:`STANCE` table, by row name (:class:`StanceArrays`)."""
    return StanceArrays(
        at.f64_2d(s, 0),
        at.i64(s, 1),
        at.i64(s, 2),
        at.i64(s, 3),
        at.i64(s, 4),
        at.f64(s, 5),
        at.f64_2d(s, 6),
        at.f64(s, 7),
        at.f64_2d(s, 8),
        at.f64(s, 9),
        at.f64_2d(s, 10),
        at.f64(s, 11),
        at.f64(s, 12),
        at.f64(s, 13),
        at.f64(s, 14),
        at.f64(s, 15),
        at.i64(s, 16),
    )


__all__ = [
    "STANCE",
    "STANCE_SCALARS",
    "WALK",
    "WALK_SCALARS",
    "StanceArrays",
    "WalkArrays",
    "stance_views",
    "walk_views",
]
