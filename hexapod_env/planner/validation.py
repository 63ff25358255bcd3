"""Reachability and joint-limit checks of planned phases and of offset samples.

A phase is checked once, when it is generated, at :data:`VALIDATION_SAMPLES` evenly spaced
times plus the swing segment boundaries. A sample with a trunk offset leaves the checked plan,
so :func:`check_sample` tests its joint targets on the spot.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.model import robot
from hexapod_env.planner import kinematics
from hexapod_env.planner.kernel import PhaseKernel

VALIDATION_SAMPLES = 50
"""Evenly spaced samples per phase checked by :func:`check_phase` [-]."""

_LOW, _HIGH = (lim.tolist() for lim in robot.joint_limits())
_BOUNDS = tuple(
    (10 * (j // 3) + j % 3, low - kinematics.LIMIT_TOL, high + kinematics.LIMIT_TOL)
    for j, (low, high) in enumerate(zip(_LOW, _HIGH, strict=True))
)
"""Index of every joint angle in the :meth:`PhaseKernel.joints` list and its bounds [rad]."""
_BOUND_INDEX = np.array([i for i, _, _ in _BOUNDS], dtype=np.int64)
_BOUND_LOW = np.array([low for _, low, _ in _BOUNDS])
_BOUND_HIGH = np.array([high for _, _, high in _BOUNDS])


@kernel
def _within(values, index, low, high) -> bool:
    """Whether every ``values[index[j]]`` lies in [low[j], high[j]] (NaN does not)."""
    for j in range(index.shape[0]):
        v = values[index[j]]
        if not low[j] <= v <= high[j]:
            return False
    return True


@kernel
def sample_within_limits(values) -> bool:
    """Whether the 60 IK values of a sample (q, q̇, q̈, reach per leg, flat) are reachable
    (finite) and within the joint limits: the test of :func:`check_sample`, compiled."""
    return _within(values, _BOUND_INDEX, _BOUND_LOW, _BOUND_HIGH)


def validation_times(kernel: PhaseKernel) -> np.ndarray:
    """Local times [s] at which :func:`check_phase` samples the phase of ``kernel``."""
    frac = kernel.phase.config.transition_fraction
    knots = kernel.swing_duration * np.array([frac, 1.0 - frac, 1.0])
    return np.union1d(np.linspace(0.0, kernel.duration, VALIDATION_SAMPLES), knots)


def check_phase(kernel: PhaseKernel, gait_name: str) -> None:
    """Check IK reachability and joint limits of the phase of ``kernel``.

    Raises:
        ValueError: naming the leg, the time and the offending target.
    """
    phase = kernel.phase
    taus = validation_times(kernel)
    grid, values = kernel.grid(taus)  # the targets and their IK, compiled
    targets = grid[..., :3].transpose(1, 0, 2)
    angles, reaches = values[..., :3].transpose(1, 0, 2), values[..., 9].T
    failures = []
    for leg, leg_targets, q, reach in zip(robot.LEG_NAMES, targets, angles, reaches, strict=True):
        bad = kinematics.first_bad_target(leg, leg_targets, q, reach, kinematics.PLAN_MAX_REACH)
        if bad is not None:
            failures.append((bad[0], leg, bad[1]))
    if failures:
        idx, leg, why = min(failures)
        t = phase.start_time + taus[idx]
        where = np.round(targets[robot.leg_index(leg), idx], 4).tolist()
        raise ValueError(
            f"planner target unreachable: leg {leg} at t = {t:.3f} s (phase {phase.index},"
            f" gait {gait_name}): foot target {where} m in the leg frame {why}"
        )


def check_sample(values: np.ndarray, targets, t: float, k: int) -> None:
    """Check the joint targets of one sample taken with a trunk offset.

    Args:
        values: The 60 floats of :meth:`PhaseKernel.joints` (q, q̇, q̈, reach per leg).
        targets: The leg-frame targets the joints were computed from (6 tuples).
        t: Sample time [s], for the message.
        k: Phase index [-], for the message.

    Raises:
        ValueError: naming the first leg whose target is out of reach or off a joint limit.
    """
    if sample_within_limits(values):  # NaN (unreachable) fails
        return
    rows = np.array(values).reshape(robot.N_LEGS, 10)
    for i, leg in enumerate(robot.LEG_NAMES):
        p = np.array(targets[i][:3]).reshape(1, 3)
        bad = kinematics.first_bad_target(leg, p, rows[i : i + 1, :3], rows[i, 9:10])
        if bad is not None:
            raise ValueError(
                f"planner target unreachable with the trunk offset: leg {leg} at t = {t:.3f} s"
                f" (phase {k}): foot target {np.round(p[0], 4).tolist()} m in the leg frame"
                f" {bad[1]}"
            )
