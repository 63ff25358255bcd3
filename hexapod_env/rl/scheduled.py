"""The scheduled constant: tuned constants looked up from the commanded speed and the slope.

A tuned-constants file (:mod:`hexapod_env.rl.tuning`) holds the best fixed action of each
(speed, slope) setting of a grid. :class:`ConstantTable` interpolates it bilinearly between
the grid's settings, so it gives an action for any command, and :class:`ScheduledAgent`
acts with it from what the env observes (its ``commanded_speed`` and ``slope`` entries). It is
the hand-made adaptive baseline, and what :mod:`hexapod_env.rl.imitation` clones into a
policy as a warm start.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexapod_env import PLANE_TASKS
from hexapod_env.envs.task import observed
from hexapod_env.rl.tuning import check_constant, parse_tuned, read_record

PLANE_TASK_KWARGS = frozenset({"qp_every"})
"""The env kwargs a plane task's tuned constants may have been tuned with for another id's
scheduled constant (:data:`hexapod_env.PLANE_TASKS`): how often the QP is solved changes the
walk's energy by about 0.03 %; any other (friction, terrain, gait, motors) changes the task."""


@dataclass(frozen=True)
class ConstantTable:
    """Actions on a full grid of settings, interpolated bilinearly between them.

    Attributes:
        env_id: Env the actions are for.
        speeds: Grid speeds, ascending [m/s].
        slopes: Grid slopes, ascending [deg].
        actions: ``actions[i, j]`` is the action at ``speeds[i]``, ``slopes[j]``, shape
            (len(speeds), len(slopes), action size) [-1, 1].
        source: The file it was read from ("" if built in code).
    """

    env_id: str
    speeds: tuple[float, ...]
    slopes: tuple[float, ...]
    actions: np.ndarray
    source: str = ""

    @classmethod
    def from_file(
        cls, path: str | Path, env_id: str, action_space, flag: str = "--clone-from"
    ) -> ConstantTable:
        """Read a tuned-constants file (``tuned_actions.json``) of ``env_id``, or of its plane
        task where it has one (:data:`hexapod_env.PLANE_TASKS`: Gait-v1's for the course
        task, whose episodes vary too much to tune per setting).

        Its settings must form a full grid (every speed at every slope), and every action
        must fit ``action_space`` (a Gymnasium ``Box``).

        Raises:
            ValueError: naming ``flag`` (the option that gave the file) and the file: not a
                tuned-constants file of ``env_id``, a grid with holes, or an action that does
                not fit.
        """
        where = f"{flag} {path}"
        if not Path(path).is_file():
            raise ValueError(f"{where}: no such file (a tuned_actions.json)")
        data = read_record(Path(path), where)
        return cls.from_record(data, env_id, action_space, where, str(path))

    @classmethod
    def from_record(
        cls, data, env_id: str, action_space, where: str, source: str = ""
    ) -> ConstantTable:
        """:meth:`from_file` of a tuned-constants record already read (a dict as the file
        holds it, or :meth:`as_record`'s); ``where`` starts every error message."""
        plane = (PLANE_TASKS[env_id],) if env_id in PLANE_TASKS else ()
        tuned_on, kwargs, rows = parse_tuned(data, env_id, where, also=plane)
        other = sorted(set(kwargs or {}) - PLANE_TASK_KWARGS)
        if tuned_on != env_id and other:
            raise ValueError(
                f"{where}: tuned on {tuned_on} with env kwargs {other}, which change the plane "
                f"task itself; {env_id}'s scheduled constant takes the plane task's constants "
                f"tuned with at most {sorted(PLANE_TASK_KWARGS)} set"
            )
        for setting, action in rows.items():
            check_constant(where, setting, action, action_space)
        speeds = tuple(sorted({s.speed for s in rows}))
        slopes = tuple(sorted({s.slope for s in rows}))
        by_pair = {(s.speed, s.slope): a for s, a in rows.items()}
        holes = [(v, a) for v in speeds for a in slopes if (v, a) not in by_pair]
        if holes:
            raise ValueError(
                f"{where}: its settings must form a full grid of speeds {list(speeds)} and "
                f"slopes {list(slopes)}; missing (speed, slope) {holes}"
            )
        grid = np.array([[by_pair[(v, a)] for a in slopes] for v in speeds], float)
        return cls(env_id, speeds, slopes, grid, source)

    def as_record(self) -> dict:
        """The table as a tuned-constants record of :attr:`env_id` (plain JSON types), which
        :meth:`from_record` reads back to the same table."""
        rows = [
            {"speed": v, "slope": a, "action": self.actions[i, j].tolist()}
            for i, v in enumerate(self.speeds)
            for j, a in enumerate(self.slopes)
        ]
        return {"env_id": self.env_id, "settings": rows}

    def zeroed(self) -> ConstantTable:
        """The same grid with every action zero (a residual's own scheduled correction)."""
        return ConstantTable(
            self.env_id, self.speeds, self.slopes, np.zeros_like(self.actions), self.source
        )

    @functools.cached_property
    def _padded(self) -> np.ndarray:
        """:attr:`actions` with its last row and column repeated, so that a one-point axis
        (weight 0 on the copy) interpolates as any other."""
        return np.pad(self.actions, ((0, 1), (0, 1), (0, 0)), mode="edge")

    def action(self, speed: float, slope_deg: float) -> np.ndarray:
        """The interpolated action at a command [m/s] and slope [deg]; outside the grid the
        nearest edge's (no extrapolation).

        Raises:
            ValueError: a non-finite speed or slope.
        """
        if not (math.isfinite(speed) and math.isfinite(slope_deg)):
            raise ValueError(f"speed and slope must be finite, got {speed!r}, {slope_deg!r}")
        i, u = _cell(self.speeds, speed)
        j, w = _cell(self.slopes, slope_deg)
        a = self._padded
        lo = (1 - w) * a[i, j] + w * a[i, j + 1]
        hi = (1 - w) * a[i + 1, j] + w * a[i + 1, j + 1]
        return ((1 - u) * lo + u * hi).astype(np.float32)


def _cell(grid: tuple[float, ...], x: float) -> tuple[int, float]:
    """Lower index of the grid interval holding ``x`` (clamped to the grid) and the
    fraction [0, 1] of the way to the next point; (0, 0) for a one-point grid."""
    if len(grid) == 1:
        return 0, 0.0
    x = min(max(x, grid[0]), grid[-1])
    i = min(int(np.searchsorted(grid, x, side="right")) - 1, len(grid) - 2)
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


class ScheduledAgent:
    """Acts with a :class:`ConstantTable` at the observed command and slope.

    Args:
        table: The constants.
        structure: The env's ``observation_structure`` (name → size), which says where the
            ``commanded_speed`` [m/s] and ``slope`` [rad] entries lie in an observation.
    """

    def __init__(self, table: ConstantTable, structure: dict[str, int]):
        self.table, self.structure = table, dict(structure)

    def act(self, obs) -> np.ndarray:
        speed = float(observed(obs, self.structure, "commanded_speed")[0])
        slope = math.degrees(float(observed(obs, self.structure, "slope")[0]))
        return self.table.action(speed, slope)
