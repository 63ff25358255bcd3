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

import functools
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

    # The ground interface the planner and the walker use (shared with RoughGround).
    def height_at(self, x, y):
        """Ground height z at (``x``, ``y``) [m] (the course does not vary with y)."""
        return self.height(x) + np.zeros_like(y, dtype=float)

    def normal_at(self, x, y) -> np.ndarray:
        """Unit ground normal at (``x``, ``y``) [m], (..., 3)."""
        return self.normal(np.broadcast_to(x, np.broadcast(x, y).shape))

    def foot_height(self, x, y, radius: float):
        """Centre height [m] of a sphere of ``radius`` [m] resting on the ground above
        (``x``, ``y``): ``radius / cos(slope)`` above the ground at x, exact on a segment."""
        return self.height_at(x, y) + radius / np.cos(np.radians(self.slope_at(x)))

    def kinks(self, x0: float, x1: float) -> np.ndarray:
        """The breaks strictly between ``x0`` and ``x1`` [m] (where the ground kinks)."""
        lo, hi = min(x0, x1), max(x0, x1)
        return self.breaks[(self.breaks > lo) & (self.breaks < hi)]

    def profile(self) -> np.ndarray:
        """The ground as rows (x [m], z [m]) of a piecewise-linear profile along x, flat
        beyond its ends (the walker's fall check measures heights from it), (n + 1, 2)."""
        return np.column_stack([self.breaks, self.heights])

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


MAX_ROUGH_AMPLITUDE = 0.05
"""Largest RMS height of rough ground [m]."""
ROUGH_WAVELENGTH_RANGE = (0.3, 3.0)
"""Shortest and longest wavelength of rough ground [m]."""


@dataclass(frozen=True)
class RoughGround:
    """Rough ground: a smooth random heightfield z(x, y) of zero mean about the plane z = 0.

    z is a sum of ``n_waves`` plane waves of one wavelength in random directions with random
    phases (from ``seed``), scaled to an RMS height of ``amplitude``, and faded in over the
    metre after ``start`` (flat before it: the robot starts on the plane)::

        z(x, y) = w(x) · amplitude · √(2 / N) · Σᵢ sin(k (cos θᵢ x + sin θᵢ y) + φᵢ),
        k = 2π / wavelength,   w: 0 before start, a smoothstep to 1 over [start, start + 1]

    The MuJoCo scene holds it as a heightfield sampled every :attr:`resolution` metres
    (:func:`~hexapod_env.model.robot.scene_xml`); the triangles between samples depart from
    z by at most about amplitude · √(2N) · (k · resolution)² / 8 (1.8 mm at the defaults;
    measured: 1.7 mm at most, 0.25 mm on average, tests/model/test_terrain.py). The trunk
    follows the mean plane z = 0; each foothold lies on z.

    Attributes:
        amplitude: RMS height [m], within [0, 0.05]; 0 is the plane.
        wavelength: Wavelength of every wave [m], within [0.3, 3].
        seed: Seed of the directions and phases (an integer >= 0).
        n_waves: Number of waves N [-], within [1, 32].
        start: Where the roughness begins to fade in along x [m], within [0, 20].
        length: Extent of the heightfield along x from ``start`` − 5 m [m], within [5, 100].
        half_width: Half-extent along y [m], within [2, 10].
        resolution: Heightfield grid step [m], within [0.01, 0.1].
    """

    amplitude: float = 0.02
    wavelength: float = 0.6
    seed: int = 0
    n_waves: int = 8
    start: float = 1.5
    length: float = 30.0
    half_width: float = 3.0
    resolution: float = 0.04

    def __post_init__(self):
        check_real("amplitude", self.amplitude, 0.0, MAX_ROUGH_AMPLITUDE, unit="m")
        check_real("wavelength", self.wavelength, *ROUGH_WAVELENGTH_RANGE, unit="m")
        check_integer("seed", self.seed, 0, 2**63 - 1)
        check_integer("n_waves", self.n_waves, 1, 32)
        check_real("start", self.start, 0.0, MAX_START, unit="m")
        check_real("length", self.length, 5.0, 100.0, unit="m")
        check_real("half_width", self.half_width, 2.0, 10.0, unit="m")
        check_real("resolution", self.resolution, 0.01, 0.1, unit="m")

    @property
    def is_plane(self) -> bool:
        """Whether the ground is flat (zero amplitude)."""
        return self.amplitude == 0.0

    @property
    def end(self) -> float:
        """x where the heightfield ends [m] (the plane z = 0 beyond it)."""
        return self.start - 5.0 + self.length

    @functools.cached_property
    def _waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cos θ, sin θ, φ) of the waves, drawn from ``seed`` once."""
        rng = np.random.default_rng(self.seed)
        theta = rng.uniform(0.0, 2.0 * np.pi, self.n_waves)
        phase = rng.uniform(0.0, 2.0 * np.pi, self.n_waves)
        return np.cos(theta), np.sin(theta), phase

    def _fade(self, x):
        """w(x) and dw/dx: the smoothstep fade-in over [start, start + 1]."""
        u = np.clip(np.asarray(x, dtype=float) - self.start, 0.0, 1.0)
        inside = (u > 0.0) & (u < 1.0)
        return u * u * (3.0 - 2.0 * u), np.where(inside, 6.0 * u * (1.0 - u), 0.0)

    def _field(self, x, y):
        """(z, dz/dx, dz/dy) of the unfaded waves."""
        c, s, phase = self._waves
        k = 2.0 * np.pi / self.wavelength
        scale = self.amplitude * math.sqrt(2.0 / self.n_waves)
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        arg = k * (x[..., None] * c + y[..., None] * s) + phase
        z = scale * np.sin(arg).sum(-1)
        cos = np.cos(arg)
        return z, scale * k * (cos * c).sum(-1), scale * k * (cos * s).sum(-1)

    def height_at(self, x, y):
        """Ground height z at (``x``, ``y``) [m]."""
        w, _ = self._fade(x)
        return w * self._field(x, y)[0]

    def normal_at(self, x, y) -> np.ndarray:
        """Unit ground normal at (``x``, ``y``) [m], (..., 3)."""
        w, dw = self._fade(x)
        z, zx, zy = self._field(x, y)
        gx, gy = w * zx + dw * z, w * zy
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def foot_height(self, x, y, radius: float):
        """Centre height [m] of a sphere of ``radius`` [m] resting on the ground above
        (``x``, ``y``): ``radius / n_z`` above it (exact on a plane; the ground's curvature
        radius, ≥ wavelength² / (4π² · amplitude · √(2N)), is far larger than a foot)."""
        return self.height_at(x, y) + radius / self.normal_at(x, y)[..., 2]

    def kinks(self, x0: float, x1: float) -> np.ndarray:
        """No kinks: the ground is smooth."""
        return np.zeros(0)

    def profile(self) -> np.ndarray:
        """No profile: the walker's fall check measures from the mean plane z = 0."""
        return np.zeros((0, 2))

    def mean_height(self, x, half_width: float):
        """The mean ground the trunk follows: the plane z = 0 [m]."""
        return np.zeros_like(np.asarray(x, dtype=float))

    def mean_slope(self, x, half_width: float):
        """Its slope: 0 [rad]."""
        return np.zeros_like(np.asarray(x, dtype=float))

    def slope_at(self, x):
        """Slope along x of the ground at (x, 0) [deg] (positive uphill towards +x)."""
        n = self.normal_at(x, np.zeros_like(np.asarray(x, dtype=float)))
        values = np.degrees(np.arctan2(-n[..., 0], n[..., 2]))
        return float(values) if np.ndim(values) == 0 else values

    def grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The heightfield's sample points and heights: x (ncol,), y (nrow,), z (nrow, ncol)
        [m], rows along y from −half_width, columns along x from ``start`` − 5 m."""
        ncol = int(round(self.length / self.resolution)) + 1
        nrow = int(round(2.0 * self.half_width / self.resolution)) + 1
        x = np.linspace(self.start - 5.0, self.end, ncol)
        y = np.linspace(-self.half_width, self.half_width, nrow)
        return x, y, self.height_at(x[None, :], y[:, None])


def random_rough(
    rng: np.random.Generator, amplitude: float = 0.02, wavelength: float = 0.6, start: float = 0.5
) -> RoughGround:
    """:class:`RoughGround` of the given amplitude [m], wavelength [m] and start [m] with a
    seed drawn from ``rng`` (the default start fades the roughness in under the front feet
    of the home stance, fully rough from 1.5 m)."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return RoughGround(amplitude, wavelength, int(rng.integers(0, 2**31)), start=start)


Terrain = Course | RoughGround
"""A ground other than the plane of a slope: a course of segments or rough ground."""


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
