"""Phase schedule of the planner: lazy generation, per-phase configuration and checks.

Phases are generated on first use with the configuration current at the time, and each new
phase is checked for reachability and joint limits when it is generated, unless it repeats an
earlier one relative to the trunk. The first two periods are generated (and checked) on
construction, provisionally: until a phase has been handed out (sampled or asked for), a
configuration change replaces it. Phase durations may vary from phase to phase, so the start
times are stored and a time is located by bisection.
"""

from __future__ import annotations

import math
import numbers

from hexapod_env.model import robot
from hexapod_env.planner.config import FIXED_FIELDS, PlannerConfig
from hexapod_env.planner.kernel import PhaseKernel
from hexapod_env.planner.phases import Phase, PhaseSequence
from hexapod_env.planner.validation import check_phase


class PhaseSchedule:
    """Phases of a straight walk up the terrain, generated and checked one after the other.

    Args:
        config: Planner parameters of the first phases (and of all of them unless
            :meth:`set_config` changes them).
        n_phases: Number of phases to plan, or None for an unbounded plan generated lazily.

    Attributes:
        config: Configuration of the phases generated from now on.
        phase_duration: Phase duration of the *initial* configuration [s]; see
            :meth:`phase_duration_of` once :meth:`set_config` has changed the speed or step.
        swing_duration: Swing duration of the initial configuration [s].

    Raises:
        ValueError: if ``n_phases`` is not a positive integer, or (from :meth:`validate`) if
            any joint target of the first two periods is unreachable or outside the limits.
    """

    _span: tuple | None = None
    """The support phase of the last :meth:`~hexapod_env.planner.Planner.stance_mask` query:
    (start [s], end [s], swing duration [s], swing stance mask); None once the plan changes."""

    def __init__(self, config: PlannerConfig | None = None, n_phases: int | None = None):
        self.config = config if config is not None else PlannerConfig()
        if n_phases is not None and (
            isinstance(n_phases, bool) or not isinstance(n_phases, int) or n_phases < 1
        ):
            raise ValueError(f"n_phases must be a positive integer or None, got {n_phases!r}")
        self.n_phases = n_phases
        cfg = self.config
        self._phases = PhaseSequence(cfg, n_phases)
        self.gait = self._phases.gait
        self.phase_duration = cfg.phase_duration
        self.swing_duration = cfg.swing_fraction * self.phase_duration
        self.terrain_rotation = robot.terrain_rotation(cfg.slope_deg)
        self._kernels: list[PhaseKernel] = []
        self._used = 0  # phases handed out, kept by set_config; later ones are provisional
        self.validate()

    @property
    def period_phases(self) -> int:
        """Phases per gait period [-]."""
        return self.gait.n_phases

    @property
    def duration(self) -> float:
        """Total planned time [s] (with the current configuration); ``math.inf`` if unbounded."""
        return math.inf if self.n_phases is None else self.phase_start_time(self.n_phases)

    def phase_start_time(self, k: int) -> float:
        """Start time of phase ``k`` [s]; predicted with :attr:`config` if not generated yet."""
        if k < 0:
            raise ValueError(f"phase index must be >= 0, got {k}")
        return self._phases.start_time(k)

    def phase_end_time(self, k: int) -> float:
        """End time of phase ``k`` [s], the start of phase ``k + 1``."""
        return self.phase_start_time(k + 1)

    def phase_duration_of(self, k: int) -> float:
        """Duration of phase ``k`` [s]; predicted with :attr:`config` if not generated yet."""
        if k < 0:
            raise ValueError(f"phase index must be >= 0, got {k}")
        if k < len(self._phases):
            return self._phases[k].duration
        return self.config.phase_duration

    def phase(self, k: int) -> Phase:
        """Planned phase ``k`` (terrain-frame footholds, trunk poses); as :meth:`ensure_phase`."""
        return self.ensure_phase(k)

    def swing_legs(self, k: int) -> tuple[str, ...]:
        """Names of the legs that swing in phase ``k``."""
        return self.gait.swing_legs(k)

    def set_config(self, config: PlannerConfig) -> None:
        """Use ``config`` for every phase not generated yet.

        A phase is generated once it has been sampled or asked for (:meth:`phase`,
        :meth:`ensure_phase`); call this at a phase boundary before sampling into the next
        phase. The new phases start from the end pose and footholds of the last generated one:
        their end poses take the new height and attitude, their swing legs land on the new
        neutral positions, and their durations follow the new step length and speed. They are
        checked when generated (see :meth:`ensure_phase`).

        Raises:
            ValueError: naming the field if ``config`` changes one of
                :data:`~hexapod_env.planner.config.FIXED_FIELDS` (gait, slope, body motion).
        """
        if not isinstance(config, PlannerConfig):
            raise TypeError(f"config must be a PlannerConfig, got {type(config).__name__}")
        for name in FIXED_FIELDS:
            old, new = getattr(self.config, name), getattr(config, name)
            if new != old:
                raise ValueError(f"{name} cannot change during a plan: {old!r} -> {new!r}")
        if config == self.config:
            return
        self._truncate(self._used)
        self._phases.set_config(config)
        self.config = config
        self._span = None

    def ensure_phase(self, k: int) -> Phase:
        """Generate phases up to ``k`` and check their reachability and joint limits.

        Raises:
            ValueError: if ``k`` is out of range, or from :func:`check_phase` (naming the leg
                and the time) if a new phase is unreachable; the planner is then left as it was,
                so that :meth:`set_config` may pick other parameters before a retry.
        """
        if isinstance(k, bool) or not isinstance(k, numbers.Integral) or k < 0:
            raise ValueError(f"phase index must be an integer >= 0, got {k!r}")
        k = int(k)
        if self.n_phases is not None and k >= self.n_phases:
            raise ValueError(f"phase index must be < n_phases = {self.n_phases}, got {k}")
        self._generate(k)
        self._used = max(self._used, k + 1)
        self._span = None
        return self._phases[k]

    def _generate(self, k: int) -> None:
        """Generate and check phases up to ``k``; undo them all if one is unreachable."""
        phases = self._phases
        n_before = len(phases)
        try:
            for j in range(n_before, k + 1):
                phases[j]
                if not phases.repeats(j):
                    check_phase(self._kernel(j), self.gait.name)
        except ValueError:
            self._truncate(n_before)
            raise

    def _truncate(self, n: int) -> None:
        self._phases.truncate(n)
        del self._kernels[n:]
        self._span = None

    def _kernel(self, k: int) -> PhaseKernel:
        """Float kernel of phase ``k``, built on first use and kept."""
        kernels = self._kernels
        while len(kernels) <= k:
            kernels.append(PhaseKernel(self._phases[len(kernels)], self.terrain_rotation))
        return kernels[k]

    def validate(self) -> None:
        """Check IK reachability and joint limits of the plan generated so far.

        Generates the first two periods (provisionally: :meth:`set_config` may still replace
        them) and checks every generated phase with :func:`check_phase`, except those that
        repeat an earlier phase relative to the trunk (unchanged configuration over two
        periods, :meth:`PhaseSequence.repeats`). Phases generated later are checked then.

        Raises:
            ValueError: naming the leg, the time and the offending target.
        """
        n_check = 2 * self.period_phases
        if self.n_phases is not None:
            n_check = min(n_check, self.n_phases)
        n_before = len(self._phases)
        self._generate(n_check - 1)
        for k in range(n_before):
            if not self._phases.repeats(k):
                check_phase(self._kernel(k), self.gait.name)
