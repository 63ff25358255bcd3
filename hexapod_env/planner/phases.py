"""Phase-by-phase plan of trunk poses and footholds in the terrain frame.

Phase ``k`` moves the trunk by one step length along terrain x; the legs the gait swings in it
travel from their lift-off points to landing targets, the others stay put. Landing targets are
symmetric about the neutral foot position: a leg supports the trunk for ``n - 1`` phases of an
``n``-phase period, so it lands ``(n - 1) * step_length / 2`` ahead of its neutral position
relative to the trunk pose at the end of the phase, and lifts off the same distance behind it.
The robot starts with every foot at its neutral position (the home stance).

Within a phase the trunk moves from its start to its end pose: height along the normal, roll
and pitch interpolate linearly in the normalised S-curve ``s(t)`` (Fig. 12); so does the
position along terrain x in the ``"stop_and_go"`` body motion, while ``"continuous"`` motion
uses :class:`hexapod_env.planner.blend.RateBlend` with the end rates :attr:`Phase.x_rates`.
The attitude is ``R = R_y(pitch) R_x(roll)`` (no yaw), so its angular velocity in the terrain
frame is ``w = roll' R_y(pitch) e_x + pitch' e_y``.

On a terrain course (``PlannerConfig.terrain``) the terrain frame is the world: each
foothold is dropped onto the ground under it (:func:`course_feet`), the swing lift clears the
ground between lift-off and landing (:func:`swing_clearance`), and the trunk's end pose of
each phase follows the ground averaged over the stance footprint (:func:`course_pose`): its
height above that mean and its pitch with the mean's slope. Tilting phases (where that pitch
changes) are sampled by the general path of eq. 40.

Each phase is generated with the configuration current at the time (see
:meth:`PhaseSequence.set_config`): its end pose takes the configured height and attitude, its
swing legs land on the configured neutral positions, its duration is ``step_length / speed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexapod_env.model import robot
from hexapod_env.planner.config import CONTINUOUS, PlannerConfig
from hexapod_env.planner.gaits import Gait, get_gait

_G = robot.GEOMETRY
RADIAL_DIRECTIONS = np.array([robot.mount_rotation(leg)[:, 0] for leg in robot.LEG_NAMES])
"""Unit radial direction of every leg in the trunk frame (6, 3) [-]."""


def neutral_feet(body_x: float, stance_width: float, stance_shift: float = 0.0) -> np.ndarray:
    """Neutral foot centres (6, 3) [m] in the terrain frame for the trunk at ``body_x`` [m].

    The neutral position is the home foot position (thigh horizontal, shank vertical) moved
    radially by ``stance_width`` [m] and along terrain x by ``stance_shift`` [m], with the foot
    sphere resting on the terrain.
    """
    reach = _G.trunk_radius + _G.coxa_length + _G.thigh_length + stance_width
    feet = RADIAL_DIRECTIONS * reach
    feet[:, 0] += body_x
    if stance_shift:
        feet[:, 0] += stance_shift
    feet[:, 2] = _G.foot_radius
    return feet


COURSE_WINDOW = 1.0
"""Half-width of the ground average the trunk follows on a course [m]: about the stance
footprint's half-length (0.95 m), so that the trunk's height and pitch follow the ground
under the feet and a kink is smoothed over some 2 m of walking."""


def course_pose(course, x: float, cfg: PlannerConfig, attitude: bool = True) -> BodyPose:
    """The trunk pose over a course at ``x`` [m]: its centre ``body_height`` above the local
    mean ground along that mean's normal, and pitched with the mean's slope.

    The local mean ground is the course's average over x ± :data:`COURSE_WINDOW`
    (:meth:`~hexapod_env.model.terrain.Course.mean_height`), a plane of slope ``a``
    (:meth:`~hexapod_env.model.terrain.Course.mean_slope`); the trunk centre sits
    ``body_height / cos(a)`` above it vertically and its pitch is ``body_pitch - a`` (nose up
    uphill); ``attitude`` False leaves out the configured roll and pitch offsets (the home
    pose).
    """
    a = float(course.mean_slope(x, COURSE_WINDOW))
    z = float(course.mean_height(x, COURSE_WINDOW)) + cfg.body_height / math.cos(a)
    roll, pitch = (cfg.body_roll, cfg.body_pitch) if attitude else (0.0, 0.0)
    return BodyPose(x, z, roll, pitch - a)


def course_feet(course, pose: BodyPose, cfg: PlannerConfig, ahead: float = 0.0) -> np.ndarray:
    """Footholds (6, 3) [m] on a course for the trunk pose ``pose`` (:func:`course_pose`).

    Each neutral foot (:func:`neutral_feet`) is placed relative to the local mean ground as on
    a plane, moved ``ahead`` [m] along world x, and dropped vertically onto the real ground
    under it: the sphere's centre one foot radius from the ground along its normal (on a
    planar piece, the point above the ground at x by ``foot_radius / cos(slope)``).
    """
    feet = neutral_feet(0.0, cfg.stance_width, cfg.stance_shift)
    a = float(course.mean_slope(pose.x, COURSE_WINDOW))
    height = pose.height - float(course.mean_height(pose.x, COURSE_WINDOW))
    c, s = math.cos(a), math.sin(a)
    # Relative to the trunk in the mean ground's frame, then into the world (R_y(-a)).
    rel_x, rel_z = feet[:, 0], feet[:, 2] - height * c
    x = pose.x + c * rel_x - s * rel_z + ahead
    feet[:, 0] = x
    feet[:, 2] = course.foot_height(x, feet[:, 1], _G.foot_radius)
    return feet


def swing_clearance(course, start: np.ndarray, end: np.ndarray, samples: int = 41) -> float:
    """How far the ground (plus a foot radius) rises above the straight line from ``start``
    to ``end`` (foot centres, (3,) [m]) anywhere between them [m], 0 if nowhere: the lift a
    swing needs beyond its step height to clear a crest between lift-off and landing."""
    if start[0] == end[0] and start[1] == end[1]:
        return 0.0
    p = np.linspace(0.0, 1.0, samples)
    if start[0] != end[0]:  # add the kinks on the way
        p = np.union1d(p, (course.kinks(start[0], end[0]) - start[0]) / (end[0] - start[0]))
    x, y = start[0] + p * (end[0] - start[0]), start[1] + p * (end[1] - start[1])
    ground = course.foot_height(x, y, _G.foot_radius)
    return float(max(0.0, np.max(ground - (start[2] + p * (end[2] - start[2])))))


@dataclass(frozen=True)
class BodyPose:
    """Trunk pose relative to the terrain frame.

    Attributes:
        x: Trunk-centre position along terrain x (uphill) [m]; terrain y is always 0.
        height: Trunk-centre height along the terrain normal [m].
        roll: Rotation about the trunk x axis [rad].
        pitch: Rotation about the terrain y axis [rad].
    """

    x: float
    height: float
    roll: float = 0.0
    pitch: float = 0.0


def attitude_entries(roll: float, pitch: float):
    """Rows of the rotation ``R_y(pitch) R_x(roll)`` as float triples (compilable)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return (cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr)


def attitude_matrix(roll: float, pitch: float) -> np.ndarray:
    """Rotation ``R_y(pitch) R_x(roll)`` (3, 3) for angles [rad]."""
    return np.array(attitude_entries(roll, pitch))


@dataclass(frozen=True, eq=False)
class Phase:
    """One planned phase in the terrain frame.

    Attributes:
        index: Phase number k [-], from 0.
        start_time: Start time of the phase [s].
        start: Trunk pose at the start of the phase.
        end: Trunk pose at the end of the phase.
        swing: Boolean (6,) mask of the legs swinging in this phase.
        feet_start: Foot centres at the start of the phase (6, 3) [m].
        feet_delta: Displacement of each foot over the phase (6, 3) [m]; zero for support legs.
        lift: Lift height of each foot (6,) [m]: the step height for swing legs (on a course
            plus :func:`swing_clearance`, so that a crest between lift-off and landing is
            cleared by the step height), else 0.
        duration: Phase duration ``step_length / speed`` [s].
        config: Configuration the phase was generated with.
        x_rates: Trunk rate along terrain x at the start and the end over the mean rate [-]
            (continuous body motion, see :class:`hexapod_env.planner.blend.RateBlend`); (0, 0)
            in stop-and-go motion.
    """

    index: int
    start_time: float
    start: BodyPose
    end: BodyPose
    swing: np.ndarray
    feet_start: np.ndarray
    feet_delta: np.ndarray
    lift: np.ndarray
    duration: float
    config: PlannerConfig
    x_rates: tuple[float, float] = (0.0, 0.0)

    @property
    def feet_end(self) -> np.ndarray:
        """Foot centres at the end of the phase (6, 3) [m]."""
        return self.feet_start + self.feet_delta

    @property
    def swing_duration(self) -> float:
        """Duration of the swing, from the phase start [s]."""
        return self.config.swing_fraction * self.duration


class PhaseSequence:
    """Lazily generated, cached sequence of :class:`Phase` objects.

    Phases are generated on first use with the current :attr:`config`. A run of phases generated
    with one configuration forms a segment starting at phase ``m``, time ``t_m`` and trunk
    position ``x_m``; in it phase ``k`` starts at ``t_m + (k - m) T`` and ends at
    ``x_m + (k + 1 - m) L``, so an unchanged configuration repeats exactly (no summed rounding).

    Args:
        config: Configuration of the first phases; it also sets the home stance.
        n_phases: Number of phases of a finite plan (the last one stops the trunk in continuous
            body motion), or None.
    """

    def __init__(self, config: PlannerConfig, n_phases: int | None = None):
        self.config = config
        self.gait: Gait = get_gait(config.gait)
        self.n_phases = n_phases
        self._phases: list[Phase] = []
        self.starts: list[float] = []  # start times of the generated phases [s], read only
        self.course = config.terrain
        if self.course is None:
            self._home = (
                neutral_feet(0.0, config.stance_width, config.stance_shift),
                BodyPose(0.0, config.body_height),
            )
        else:
            pose = course_pose(self.course, 0.0, config, attitude=False)
            self._home = (course_feet(self.course, pose, config), pose)
        self._feet, self._pose = self._home
        self._segment = (0, 0.0, 0.0)

    def __len__(self) -> int:
        """Number of phases generated so far."""
        return len(self._phases)

    def __getitem__(self, k: int) -> Phase:
        """Phase ``k`` (k >= 0), generating all phases up to it on first use."""
        if k < 0:
            raise IndexError(f"phase index must be >= 0, got {k}")
        while len(self._phases) <= k:
            phase = self._next_phase()
            self._phases.append(phase)
            self.starts.append(phase.start_time)
        return self._phases[k]

    def start_time(self, k: int) -> float:
        """Start time of phase ``k`` [s]; predicted with :attr:`config` if not generated yet."""
        if k < len(self._phases):
            return self._phases[k].start_time
        m, t_m, _ = self._segment
        return t_m + (k - m) * self.config.phase_duration

    def index_at(self, t: float) -> int:
        """Phase ``k`` of the current segment with ``start_time(k) <= t < start_time(k + 1)``.

        For times ``t`` [s] at or after the start of the first phase not generated yet.
        """
        m, t_m, _ = self._segment
        k = max(m, m + int((t - t_m) // self.config.phase_duration))
        if self.start_time(k + 1) <= t:
            return k + 1
        if k > m and self.start_time(k) > t:
            return k - 1
        return k

    def truncate(self, n: int) -> None:
        """Forget the phases from ``n`` on (``n`` at least the start of the current segment)."""
        if n < self._segment[0]:
            raise ValueError(f"cannot truncate into an earlier configuration (phase {n})")
        del self._phases[n:]
        del self.starts[n:]
        if n == 0:
            self._feet, self._pose = self._home
        else:
            last = self._phases[-1]
            self._feet, self._pose = last.feet_start + last.feet_delta, last.end

    def set_config(self, config: PlannerConfig) -> None:
        """Generate the phases not generated yet with ``config``, starting a new segment.

        Call :meth:`truncate` first to regenerate phases that already exist.
        """
        k = len(self._phases)
        self._segment = (k, self.start_time(k), self._pose.x)
        self.config = config

    def repeats(self, k: int) -> bool:
        """True if generated phase ``k`` is phase ``k - n`` shifted by whole steps and phases.

        That holds when the phases ``k - 2n`` to ``k`` (``n`` phases per period) share one
        configuration and trunk timing: each depends only on the configurations of the period
        before it, and from phase ``n`` on every foot has left the home stance.
        """
        n = self.gait.n_phases
        if k < 2 * n or self.course is not None:  # a course differs from phase to phase
            return False
        phases = self._phases
        cfg = phases[k].config
        if phases[k].x_rates != phases[k - n].x_rates:
            return False
        return all(phases[j].config == cfg for j in range(k - 2 * n, k))

    def _x_rates(self, k: int, cfg: PlannerConfig) -> tuple[float, float]:
        """Start and end rate of the continuous trunk law of phase ``k`` (see Phase)."""
        if cfg.body_motion != CONTINUOUS:
            return 0.0, 0.0
        end = 0.0 if self.n_phases is not None and k == self.n_phases - 1 else 1.0
        if k == 0:
            return 0.0, end
        prev = self._phases[k - 1]
        prev_speed = prev.config.step_length / prev.duration
        return prev_speed / (cfg.step_length / cfg.phase_duration), end

    def _next_phase(self) -> Phase:
        cfg = self.config
        k = len(self._phases)
        m, t_m, x_m = self._segment
        start = self._pose
        x_end = x_m + (k + 1 - m) * cfg.step_length
        swing = self.gait.swing_mask(k)
        ahead = 0.5 * (self.gait.n_phases - 1) * cfg.step_length
        feet_start = self._feet
        lift = np.where(swing, cfg.step_height, 0.0)
        if self.course is None:
            end = BodyPose(x_end, cfg.body_height, cfg.body_roll, cfg.body_pitch)
            target = neutral_feet(end.x, cfg.stance_width, cfg.stance_shift)
            target[:, 0] += ahead
        else:  # footholds on the ground under them; lift over any crest on the way
            end = course_pose(self.course, x_end, cfg)
            target = course_feet(self.course, end, cfg, ahead)
            for leg in np.flatnonzero(swing):
                lift[leg] += swing_clearance(self.course, feet_start[leg], target[leg])
        delta = np.where(swing[:, None], target - feet_start, 0.0)
        phase = Phase(
            index=k,
            start_time=t_m + (k - m) * cfg.phase_duration,
            start=start,
            end=end,
            swing=swing,
            feet_start=feet_start,
            feet_delta=delta,
            lift=lift,
            duration=cfg.phase_duration,
            config=cfg,
            x_rates=self._x_rates(k, cfg),
        )
        for arr in (swing, feet_start, delta, phase.lift):
            arr.flags.writeable = False
        self._feet = feet_start + delta
        self._pose = end
        return phase
