"""Terrain courses: planar segments along the walking direction (world +x), up and down.

A :class:`Course` is a ground profile z(x) that does not depend on y: flat (z = 0) before
:attr:`Course.start`, then one planar :class:`Segment` after the other, each of a length
[m] and a slope [deg] (positive uphill towards +x), continuous in height, and flat again after
the last one at the height it reached. The transition between two segments is the kink of the
ground itself; the planner's footholds and trunk pose follow the ground
(:mod:`hexapod_env.planner.phases`), and whether the legs reach every foothold is checked
there, phase by phase, when the course is planned.

``Course()`` (no segments) is the single flat plane, today's default ground.

Ranges (:data:`MAX_COURSE_SLOPE_DEG`, :data:`MIN_SEGMENT_LENGTH` to
:data:`MAX_SEGMENT_LENGTH`, at most :data:`MAX_SEGMENTS` segments) bound any course;
:func:`random_course` draws from narrower documented ranges (:class:`CourseRanges`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.checks import check_integer, check_real

MAX_COURSE_SLOPE_DEG = 20.0
"""Steepest segment of a course, up or down [deg] (the paper studies 0-20°)."""
MIN_SEGMENT_LENGTH = 0.5
"""Shortest segment [m] (about half the stance footprint, so that a kink is met alone)."""
MAX_SEGMENT_LENGTH = 20.0
"""Longest segment [m]."""
MAX_SEGMENTS = 50
"""Most segments in one course [-]."""
MAX_START = 20.0
"""Farthest start of the first segment [m]."""


@dataclass(frozen=True)
class Segment:
    """One planar piece of a course.

    Attributes:
        length: Horizontal length along world x [m], within [0.5, 20].
        slope_deg: Slope, positive uphill towards +x [deg], within [-20, 20].
    """

    length: float
    slope_deg: float

    def __post_init__(self):
        length = check_real(
            "segment length", self.length, MIN_SEGMENT_LENGTH, MAX_SEGMENT_LENGTH, unit="m"
        )
        slope = check_real(
            "segment slope_deg",
            self.slope_deg,
            -MAX_COURSE_SLOPE_DEG,
            MAX_COURSE_SLOPE_DEG,
            unit="deg",
        )
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "slope_deg", slope)


def as_segment(value) -> Segment:
    """A :class:`Segment` from itself or a ``(length [m], slope [deg])`` pair.

    Raises:
        TypeError: for anything else. ValueError: from :class:`Segment`'s ranges.
    """
    if isinstance(value, Segment):
        return value
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise TypeError(
            f"a course segment must be a Segment or a (length [m], slope [deg]) pair, got {value!r}"
        )
    return Segment(value[0], value[1])


@dataclass(frozen=True)
class Course:
    """A ground profile of planar segments along world +x, continuous in height.

    Args:
        segments: The segments in walking order (:class:`Segment` or ``(length, slope)``
            pairs), at most :data:`MAX_SEGMENTS`; empty (the default) is the flat plane.
        start: Where the first segment begins along world x [m], within [0, 20]; the ground
            is flat at z = 0 before it (the robot starts around x = 0).

    Attributes:
        breaks: x of each segment's start and of the last one's end, (n + 1,) [m].
        heights: Ground height at each of :attr:`breaks`, (n + 1,) [m].

    Raises:
        TypeError, ValueError: naming the segment and the parameter.
    """

    segments: tuple[Segment, ...] = ()
    start: float = 0.0
    breaks: np.ndarray = field(init=False, repr=False, compare=False)
    heights: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        raw = self.segments
        if isinstance(raw, str | bytes) or not isinstance(raw, Sequence):
            raise TypeError(f"segments must be a sequence of segments, got {raw!r}")
        if len(raw) > MAX_SEGMENTS:
            raise ValueError(f"segments must hold at most {MAX_SEGMENTS} segments, got {len(raw)}")
        segments = []
        for i, value in enumerate(raw):
            try:
                segments.append(as_segment(value))
            except (TypeError, ValueError) as error:
                raise type(error)(f"segments[{i}]: {error}") from None
        object.__setattr__(self, "segments", tuple(segments))
        object.__setattr__(self, "start", check_real("start", self.start, 0.0, MAX_START, unit="m"))
        breaks = [self.start]
        heights = [0.0]
        for seg in self.segments:
            breaks.append(breaks[-1] + seg.length)
            heights.append(heights[-1] + seg.length * math.tan(math.radians(seg.slope_deg)))
        for name, values in (("breaks", breaks), ("heights", heights)):
            array = np.array(values, dtype=float)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @classmethod
    def from_list(cls, segments, start: float = 0.0) -> Course:
        """A course from ``(length [m], slope [deg])`` pairs (or :class:`Segment` objects)."""
        return cls(tuple(segments), start)

    @property
    def is_plane(self) -> bool:
        """Whether the course is the flat plane z = 0 (no segment, or all of slope 0)."""
        return all(seg.slope_deg == 0.0 for seg in self.segments)

    @property
    def end(self) -> float:
        """x where the last segment ends [m] (the flat run-out begins)."""
        return float(self.breaks[-1])

    def segment_index(self, x) -> np.ndarray | int:
        """Index of the segment holding ``x`` [m]: -1 before the start, n after the end; at a
        break the segment that begins there."""
        return np.searchsorted(self.breaks, x, side="right") - 1

    def _slopes(self) -> np.ndarray:
        """tan(slope) of the flat lead-in, every segment and the flat run-out, (n + 2,)."""
        return np.array([0.0, *(math.tan(math.radians(s.slope_deg)) for s in self.segments), 0.0])

    def height(self, x):
        """Ground height z at ``x`` [m] (scalar or array)."""
        return np.interp(x, self.breaks, self.heights)

    def slope_at(self, x):
        """Slope of the ground at ``x`` [deg], positive uphill towards +x (0 on the flat parts;
        at a break, the slope of the segment beginning there)."""
        degrees = np.array([0.0, *(s.slope_deg for s in self.segments), 0.0])
        values = degrees[np.clip(self.segment_index(x) + 1, 0, len(self.segments) + 1)]
        return float(values) if np.ndim(values) == 0 else values

    def normal(self, x) -> np.ndarray:
        """Unit ground normal in the world at ``x`` [m]: (3,) for a scalar, (..., 3) else."""
        a = np.radians(self.slope_at(x))
        return np.stack([-np.sin(a), np.zeros_like(a), np.cos(a)], axis=-1)

    def mean_height(self, x, half_width: float):
        """Mean ground height over [x − w, x + w] [m], ``w = half_width`` [m] > 0."""
        return (
            self._integral(np.add(x, half_width)) - self._integral(np.subtract(x, half_width))
        ) / (2.0 * half_width)

    def mean_slope(self, x, half_width: float):
        """Slope of :meth:`mean_height` at ``x`` [rad]: atan of the ground's rise from
        x − w to x + w over 2w."""
        rise = self.height(np.add(x, half_width)) - self.height(np.subtract(x, half_width))
        return np.arctan(rise / (2.0 * half_width))

    def _integral(self, x):
        """∫ z dx from :attr:`start` to ``x`` [m²] (z = 0 before it, constant after the end)."""
        b, z = self.breaks, self.heights
        x = np.asarray(x, dtype=float)
        cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (z[1:] + z[:-1]) * np.diff(b))])
        rises = np.append(np.diff(z) / np.diff(b), 0.0)  # the run-out is flat
        i = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 1)
        dx = np.maximum(x - b[i], 0.0)  # before the start: z = 0, no area
        return cumulative[i] + z[i] * dx + 0.5 * rises[i] * dx * dx


@dataclass(frozen=True)
class CourseRanges:
    """Ranges of :func:`random_course`.

    Attributes:
        n_segments: Fewest and most segments (inclusive) [-].
        length: Shortest and longest segment [m].
        slope_deg: Largest slope magnitude [deg], within [0, 20]; each segment's slope is drawn
            uniformly in ±this.
        max_kink_deg: Largest change of slope between two neighbouring segments (and from the
            flat lead-in to the first) [deg]; the draw keeps each slope within this of the
            previous one.
        start: Where the first segment begins [m] (the flat lead-in the robot starts on).
    """

    n_segments: tuple[int, int] = (3, 5)
    length: tuple[float, float] = (2.0, 4.0)
    slope_deg: float = 15.0
    max_kink_deg: float = 15.0
    start: float = 1.5

    def __post_init__(self):
        lo = check_integer("n_segments[0]", self.n_segments[0], 1, MAX_SEGMENTS)
        check_integer("n_segments[1]", self.n_segments[1], lo, MAX_SEGMENTS)
        lo = check_real(
            "length[0]", self.length[0], MIN_SEGMENT_LENGTH, MAX_SEGMENT_LENGTH, unit="m"
        )
        check_real("length[1]", self.length[1], lo, MAX_SEGMENT_LENGTH, unit="m")
        check_real("slope_deg", self.slope_deg, 0.0, MAX_COURSE_SLOPE_DEG, unit="deg")
        check_real("max_kink_deg", self.max_kink_deg, 0.0, 2 * MAX_COURSE_SLOPE_DEG, unit="deg")
        check_real("start", self.start, 0.0, MAX_START, unit="m")


DEFAULT_RANGES = CourseRanges()


def random_course(rng: np.random.Generator, ranges: CourseRanges = DEFAULT_RANGES) -> Course:
    """A course drawn from ``rng`` within ``ranges``.

    The number of segments is uniform in ``ranges.n_segments``, each length uniform in
    ``ranges.length``, each slope uniform within ±``ranges.slope_deg`` and within
    ±``ranges.max_kink_deg`` of the previous segment's (0 for the first: the lead-in is flat).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if not isinstance(ranges, CourseRanges):
        raise TypeError(f"ranges must be a CourseRanges, got {type(ranges).__name__}")
    n = int(rng.integers(ranges.n_segments[0], ranges.n_segments[1] + 1))
    previous, segments = 0.0, []
    for _ in range(n):
        lo = max(-ranges.slope_deg, previous - ranges.max_kink_deg)
        hi = min(ranges.slope_deg, previous + ranges.max_kink_deg)
        slope = float(rng.uniform(lo, hi))
        length = float(rng.uniform(*ranges.length))
        segments.append(Segment(length, slope))
        previous = slope
    return Course(tuple(segments), ranges.start)


def as_course(value) -> Course:
    """A :class:`Course` from itself or a list of ``(length, slope)`` pairs.

    Raises:
        TypeError: for anything else.
    """
    if isinstance(value, Course):
        return value
    if isinstance(value, str | bytes | numbers.Number) or not isinstance(value, Sequence):
        raise TypeError(
            f"a course must be a Course or a list of (length [m], slope [deg]) pairs, got {value!r}"
        )
    return Course(tuple(value))
