"""Shared machinery of the ElSpider environments: kwargs, observation, reward, rendering.

The two registered environments differ only in what an action changes (the next gait phase,
or the trunk trajectory over the next 0.1 s) and in how long an env step lasts; everything
else — the walker underneath, the observation, the reward terms, termination and rendering —
lives here once.
"""

from __future__ import annotations

from decimal import Decimal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hexapod_env.checks import check_bool, check_choice, check_real
from hexapod_env.energy import STANDARD_GRAVITY, check_kappa
from hexapod_env.envs import task
from hexapod_env.envs.commands import (
    RandomSpeedSteps,
    SpeedCommand,
    episode_command,
    schedule_from_arg,
)
from hexapod_env.envs.randomize import RobotRandomization
from hexapod_env.envs.ranges import real_range
from hexapod_env.envs.render import FrameClock, SceneView, check_view, has_display
from hexapod_env.model import robot
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.model.terrain import (
    Course,
    CourseRanges,
    RoughGround,
    as_course,
    random_course,
    random_rough,
)
from hexapod_env.planner import BODY_MOTIONS, GAITS, PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

CONTROLLERS = ("energy", "torque", "pinv", "pd")

CONTROLLER_FRICTION_RATIO = 0.75
"""Default μ of the controller's friction pyramid as a fraction of the ground's [-].

A real robot does not know the ground's μ; planning with an underestimate keeps the planned
forces inside the true cone despite that error and the PD term's own tangential force. The
QPs' pyramid (eqs. 35–36) is inscribed in the cone, so any ratio ≤ 1 plans holdable forces;
0.75 tolerates a 25 % overestimate of μ and is the ratio the environments have always used
(controller 0.6 on the default ground 0.8)."""


def speed_range(speed) -> tuple[float, float]:
    """Commanded speed as a (low, high) range [m/s]; a number gives a fixed speed."""
    return real_range("speed", speed, 0.05, 0.5, "m/s")


def slope_range(slope_deg) -> tuple[float, float]:
    """Terrain slope as a (low, high) range [deg]; a number gives a fixed slope."""
    return real_range("slope_deg", slope_deg, 0.0, robot.MAX_SLOPE_DEG, "deg")


PLANE, COURSE, ROUGH = "plane", "course", "rough"
TERRAINS = (PLANE, COURSE, ROUGH)
"""Named values of the ``terrain`` kwarg: today's plane, a course drawn per episode, or rough
ground drawn per episode."""


def terrain_from_arg(terrain):
    """The ``terrain`` kwarg as None (the plane of ``slope_deg``), a fixed :class:`Course` or
    :class:`RoughGround`, the :class:`CourseRanges` a course is drawn from per episode, or
    ``"rough"`` (rough ground of the default amplitude and wavelength, its seed drawn per
    episode).

    Accepts "plane" (or None), "course" (the default ranges), a CourseRanges, a Course, a
    list of (length [m], slope [deg]) pairs, "rough", or a RoughGround.

    Raises:
        TypeError, ValueError: naming ``terrain`` (or the segment and its parameter).
    """
    if terrain is None or (isinstance(terrain, str) and terrain == PLANE):
        return None
    if isinstance(terrain, str):
        if terrain not in TERRAINS:
            raise ValueError(
                f"terrain must be one of {TERRAINS}, a Course or a list of "
                f"(length [m], slope [deg]) pairs, got {terrain!r}"
            )
        return CourseRanges() if terrain == COURSE else ROUGH
    if isinstance(terrain, CourseRanges):
        return terrain
    if isinstance(terrain, RoughGround):
        return None if terrain.is_plane else terrain
    try:
        course = as_course(terrain)
    except (TypeError, ValueError) as error:
        raise type(error)(f"terrain: {error}") from None
    return None if course.is_plane else course


def default_controller_friction(friction: float) -> float:
    """The controller's μ when none is given: :data:`CONTROLLER_FRICTION_RATIO` × the ground's
    μ, multiplied as the decimal figures they are written as (0.75 × 0.8 is 0.6, where binary
    floating point gives 0.6000000000000001)."""
    return float(Decimal(repr(float(friction))) * Decimal(repr(CONTROLLER_FRICTION_RATIO)))


class ElSpiderBase(gym.Env):
    """Common base; see :class:`~hexapod_env.envs.gait.ElSpiderGaitEnv` for the arguments."""

    # The class lists every mode it implements, so that gym.make hands "human" to the env
    # (and its own message) instead of wrapping it in Gymnasium's HumanRendering; an
    # instance lists "human" only where a display exists (GLFW cannot start without one).
    metadata = {
        "render_modes": ["human", "rgb_array", "depth_array", "rgb_array_list"],
        "render_fps": 30,
    }

    def __init__(
        self,
        controller: str = "energy",
        gait: str = "tripod",
        speed=0.1,
        slope_deg=0.0,
        friction: float = 0.8,
        controller_friction: float | None = None,
        qp_every: int = 1,
        motors: RobotMotors = DEFAULT_MOTORS,
        kappa: float = 0.0,
        reset_noise_scale: float = 0.005,
        reward_weights: task.RewardWeights | dict | None = None,
        dynamics: str = "mujoco",
        body_motion: str = "stop_and_go",
        speed_schedule=None,
        randomize=None,
        terrain=None,
        observe_terrain: bool = False,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 320,
        camera: str = "track",
    ):
        modes = [m for m in type(self).metadata["render_modes"] if m != "human" or has_display()]
        self.metadata = {**type(self).metadata, "render_modes": modes}
        check_choice("controller", controller, CONTROLLERS)
        check_choice("gait", gait, tuple(GAITS))
        if render_mode == "human" and not has_display():
            raise ValueError(
                "render_mode 'human' opens MuJoCo's viewer, which needs a display (neither "
                "DISPLAY nor WAYLAND_DISPLAY is set); offscreen modes work without one: "
                f"{modes}"
            )
        if render_mode is not None:
            check_choice("render_mode", render_mode, modes)
        self.reset_noise_scale = check_real(
            "reset_noise_scale", reset_noise_scale, 0.0, 0.05, unit="rad"
        )
        self.slope_range = slope_range(slope_deg)
        self.terrain = terrain_from_arg(terrain)
        """None (the plane), a fixed Course or RoughGround, the CourseRanges a course is drawn
        from per episode, or "rough" (rough ground drawn per episode)."""
        if self.terrain is not None and self.slope_range != (0.0, 0.0):
            raise ValueError(
                f"slope_deg must be 0 with a terrain course (the course sets the slopes), "
                f"got {slope_deg!r}"
            )
        self.course = self.terrain if isinstance(self.terrain, Course | RoughGround) else None
        """This episode's course or rough ground (None on the plane, and before the first
        reset when drawn)."""
        check_kappa(kappa)
        self.speed_range = speed_range(speed)
        self.speed_schedule = schedule_from_arg(speed_schedule)
        steps = self.speed_schedule if isinstance(self.speed_schedule, RandomSpeedSteps) else None
        if (
            steps is not None
            and steps.speeds is None
            and not (self.speed_range[1] > self.speed_range[0])
        ):
            raise ValueError(
                "speed_schedule with random steps draws each new command from the speed "
                "range: speed must be a (low, high) range with low < high within [0.05, 0.5] "
                f"m/s (or the schedule its own, RandomSpeedSteps(speeds=...)), got {speed!r}"
            )
        self.randomization = RobotRandomization.from_arg(randomize)
        self.weights = task.RewardWeights.from_arg(reward_weights)
        check_choice("body_motion", body_motion, BODY_MOTIONS)
        mu = robot.check_friction(friction)
        if controller_friction is None:
            controller_friction = default_controller_friction(mu)
        self.gait = gait
        self.body_motion = body_motion
        self.slope_deg = self.slope_range[0]
        self._nominal = None  # (inputs, course, config) of the last nominal_config
        self.walker_config = WalkerConfig(
            controller=controller,
            dynamics=dynamics,
            qp_every=qp_every,
            friction=mu,
            controller_friction=controller_friction,
            kappa=kappa,
            motors=motors,
            record=False,
        )
        self._make_walker()
        self.mass = self.walker.mass
        self.render_mode = render_mode
        self._view = SceneView(*check_view(self.walker.model, width, height, camera))
        fps = self.metadata["render_fps"]
        self._clock = FrameClock(fps) if render_mode == "rgb_array_list" else None
        self.observe_terrain = check_bool("observe_terrain", observe_terrain)
        """Whether the observation ends with the terrain entries (:data:`~hexapod_env.envs.
        task.TERRAIN_STRUCTURE`)."""
        self.observation_structure = task.observation_structure(
            self.speed_schedule is not None, self.observe_terrain
        )
        n_obs = sum(self.observation_structure.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.commanded_speed = self.speed_range[0]
        self.command = SpeedCommand(self.commanded_speed)
        self.robot_draw = None
        """This episode's :class:`~hexapod_env.envs.randomize.RobotDraw` (None without
        ``randomize``)."""
        self._last_power = 0.0
        self._reset_done = False  # step() before the first reset() is refused

    # ------------------------------------------------------------------ episode
    def _make_walker(self) -> None:
        """(Re)build the walker, and with it the MuJoCo model, for ``self.slope_deg``."""
        self.walker = Walker(self.nominal_config(self.speed_range[0]), self.walker_config)
        self.on_new_walker()

    def on_new_walker(self) -> None:
        """Hook for subclasses: called whenever a walker (and model) has been built."""

    def nominal_config(self, speed: float) -> PlannerConfig:
        """The paper's nominal plan at a commanded speed (what the zero action reproduces);
        the last one made is kept while its inputs stay (a config is frozen)."""
        key = (self.gait, speed, self.slope_deg, self.body_motion)
        kept = self._nominal
        if kept is not None and kept[0] == key and kept[1] is self.course:
            return kept[2]
        config = PlannerConfig(
            gait=self.gait,
            speed=speed,
            slope_deg=self.slope_deg,
            body_motion=self.body_motion,
            terrain=self.course,
        )
        self._nominal = (key, self.course, config)
        return config

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode. ``options`` is accepted for Gymnasium's signature and must be
        None or a dict; these envs take no options, so its entries are not read."""
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be None or a dict, got {type(options).__name__}")
        super().reset(seed=seed)
        lo, hi = self.speed_range
        self.commanded_speed = float(self.np_random.uniform(lo, hi)) if hi > lo else lo
        lo, hi = self.slope_range
        if hi > lo:  # a new terrain, so a new model: ~50 ms, once per episode
            self.slope_deg = float(self.np_random.uniform(lo, hi))
            self._view.close()  # the renderer is bound to the old model
            self._make_walker()
        elif isinstance(self.terrain, CourseRanges) or self.terrain == ROUGH:  # a new model
            if self.terrain == ROUGH:
                self.course = random_rough(self.np_random)
            else:
                self.course = random_course(self.np_random, self.terrain)
            self._view.close()
            self._make_walker()
        if self.randomization is not None:  # before the walker's reset, which binds anew
            cfg = self.walker_config
            self.robot_draw = self.randomization.draw(self.np_random)
            self.robot_draw.apply(self.walker, cfg.motors, cfg.kappa)
        self.walker.planner_config = self.nominal_config(self.commanded_speed)
        self.walker.reset(self.np_random, self.reset_noise_scale)
        self.command = episode_command(
            self.speed_schedule, self.commanded_speed, self.speed_range, self.np_random
        )
        self._last_power = 0.0
        self._totals = {"energy": 0.0, "distance": 0.0, "solver_failures": 0}
        self._window_start, self._window_steps = self.walker.trunk_advance(), 0
        if self._clock is not None:  # before on_reset: the gait env walks its first phase there
            self._clock.start(self.walker.time, self._rgb_frame())
        self.on_reset()
        self.commanded_speed = self.command.at(self.walker.time)
        self._reset_done = True
        return self._observation(), self._info_reset()

    def on_reset(self) -> None:
        """Hook for subclasses (called at the end of :meth:`reset`)."""

    def _info_reset(self) -> dict:
        info = {
            "commanded_speed": self.commanded_speed,
            "slope_deg": self.slope_deg,
            **self._friction_info(),
        }
        if self.course is not None:
            info["terrain"] = self.course
            info["ground_slope_deg"] = self.ground_slope()
        if self.robot_draw is not None:
            info["robot"] = self.robot_draw.as_info()
        return info

    def check_action(self, action) -> np.ndarray:
        """Validate an action: type, shape and finiteness; out-of-box values are clipped to
        [-1, 1].

        Raises:
            TypeError: for entries that are not real numbers (strings, booleans, complex
                numbers, objects): never converted silently.
            ValueError: for a wrong shape or a NaN/inf entry (never passed on to MuJoCo).
            gymnasium.error.ResetNeeded: before the first :meth:`reset`.
        """
        if not self._reset_done:
            raise gym.error.ResetNeeded("call reset() before step()")
        try:
            raw = np.asarray(action)
        except ValueError as e:  # a ragged nesting of lists
            shape = self.action_space.shape
            raise ValueError(f"action must be an array of shape {shape}: {e}") from None
        if raw.dtype.kind not in "iuf":
            raise TypeError(
                f"action must be an array of real numbers (int or float) in [-1, 1], got "
                f"dtype {raw.dtype} ({action!r})"
            )
        a = raw.astype(np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def run_walker(self, until_time: float) -> dict:
        """Run physics until ``until_time`` [s]; returns energy, distance, time and failures.

        Every :data:`GROUND_WINDOW` of simulated time since reset (whichever env step it falls
        in) the walk is checked for lost ground (:meth:`lost_ground`) and stopped with the
        reason, so a slide ends within 0.1 s however long an env step lasts.
        """
        w = self.walker
        self.follow_command()
        w.replan()  # the action just taken applies from this very step
        e0, x0, t0 = w.meter.energy, w.trunk_advance(), w.time
        f0 = sum(
            n for s, n in w.status_counts.items() if s not in ("solved", "held", "not_applicable")
        )
        left = w.steps_until(until_time)
        window = round(task.GROUND_WINDOW / w.dt)
        while left > 0 and not w.stop_reason:
            k = min(left, window - self._window_steps)
            self._walk(k)
            left -= k
            self._window_steps += k
            if self._window_steps == window and not w.stop_reason:
                x = w.trunk_advance()
                reason = self.lost_ground((x - self._window_start) / (window * w.dt))
                if reason:
                    w.stop(reason)  # later steps walk no further, as after a fall
                self._window_start, self._window_steps = x, 0
        failures = sum(
            n for s, n in w.status_counts.items() if s not in ("solved", "held", "not_applicable")
        )
        return {
            "energy": w.meter.energy - e0,
            "distance": w.trunk_advance() - x0,
            "duration": w.time - t0,
            "solver_failures": failures - f0,
        }

    def _walk(self, n_steps: int) -> None:
        """``n_steps`` physics steps (fewer if the walk stops), grabbing video frames when
        they are due in ``rgb_array_list`` mode."""
        w, clock = self.walker, self._clock
        if clock is None:
            w.advance(n_steps)
            return
        for _ in range(n_steps):
            if not w.step():
                return
            clock.tick(w.time, self._rgb_frame)

    def follow_command(self) -> None:
        """Make the nominal plan follow the command in force, before a segment is walked.

        With a ``speed_schedule``, the phases not generated yet take the nominal plan at the
        command in force now (:meth:`nominal_config`), from the phase after the current one
        (the body env's; the gait env plans each phase from the command itself and overrides
        this). That next phase is generated and checked at once; where it is out of the legs'
        reach the plan keeps its speed and the next step tries again.
        """
        if self.speed_schedule is None:
            return
        planner, plan = self.walker.planner, self.walker.last_plan
        old, new = planner.config, self.nominal_config(self.commanded_speed)
        if new == old:
            return
        planner.set_config(new)
        try:
            planner.ensure_phase(0 if plan is None else plan.phase_index + 1)
        except ValueError:  # the legs' workspace or joint limits
            planner.set_config(old)

    def lost_ground(self, speed: float) -> str:
        """:func:`~hexapod_env.envs.task.lost_ground` after a window of average trunk speed
        ``speed`` [m/s], against the command in force at the window's end."""
        commanded = self.command.at(self.walker.time)
        return task.lost_ground(speed, commanded, self.walker.max_slip)

    def reward_terms(
        self, cot: float, speed: float, ended: bool, commanded: float | None = None
    ) -> dict:
        """:func:`~hexapod_env.envs.task.reward_terms` of a step under this env's weights,
        against the step's commanded speed ``commanded`` [m/s] (None: the command in force)."""
        v_cmd = self.commanded_speed if commanded is None else commanded
        return task.reward_terms(self.weights, cot, speed, v_cmd, ended)

    def finish_step(self, seg: dict, extra_info: dict | None = None):
        """Reward, termination and info for a finished segment of walking.

        The step's command v* is the time-weighted mean of the commanded speed over the
        segment (:meth:`~hexapod_env.envs.commands.SpeedCommand.mean`; the held command where
        none changes), so the CoT charges the energy against the commanded distance ∫ v* dt;
        afterwards :attr:`commanded_speed` is the command in force at the segment's end.
        """
        w = self.walker
        duration = max(seg["duration"], w.dt)
        v_cmd = self.command.mean(w.time - seg["duration"], w.time)
        cot = seg["energy"] / (self.mass * STANDARD_GRAVITY * v_cmd * duration)
        speed = seg["distance"] / duration
        terminated = w.stop_reason != ""
        terms = self.reward_terms(cot, speed, terminated, v_cmd)
        self.commanded_speed = self.command.at(w.time)
        reward = (
            terms["reward_cot"]
            + terms["reward_speed"]
            + terms["reward_alive"]
            + terms["reward_fall"]
            + terms["reward_progress"]
        )
        self._last_power = seg["energy"] / duration
        self._totals["energy"] += seg["energy"]
        self._totals["distance"] += seg["distance"]
        self._totals["solver_failures"] += seg["solver_failures"]
        info = {
            **terms,
            "energy": seg["energy"],
            "distance": seg["distance"],
            "duration": seg["duration"],
            "cot": cot,
            "average_power": self._last_power,
            "speed": speed,
            "commanded_speed": v_cmd,
            **self._friction_info(),
            "solver_failures": seg["solver_failures"],
            "physics_warnings": int(w.data.warning.number.sum()),
            "max_foot_slip": w.max_slip,
            "termination_reason": w.stop_reason,
            "episode_energy": self._totals["energy"],
            "episode_distance": self._totals["distance"],
            **(extra_info or {}),
        }
        if self.course is not None:
            info["ground_slope_deg"] = self.ground_slope()
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, False, info

    def _friction_info(self) -> dict:
        """The ground's μ (this episode's draw with ``randomize``) and the μ the controller
        plans with [-]."""
        cfg = self.walker_config
        mu = cfg.friction if self.robot_draw is None else self.robot_draw.friction
        return {"friction": mu, "controller_friction": cfg.controller_friction}

    def ground_slope(self) -> float:
        """The slope of the ground under the trunk centre [deg]: the plane's ``slope_deg``,
        or on a course the slope of its segment there, on rough ground the slope along x
        under the trunk's x on the centre line (positive uphill along +x)."""
        if self.course is None:
            return self.slope_deg
        return float(self.course.slope_at(self.walker.data.qpos[0]))

    # ------------------------------------------------------------------ observation
    def gait_position(self) -> float:
        """Position within the gait period in [0, 1) [-]."""
        return task.gait_position(self.walker)

    def terrain_ahead(self) -> np.ndarray:
        """Ground heights at :data:`~hexapod_env.envs.task.TERRAIN_AHEAD_X` ahead ×
        :data:`~hexapod_env.envs.task.TERRAIN_SIDE_Y` beside the trunk centre relative to the
        ground under it, row by row along x (15,) [m]; all 0 on a plane
        (:func:`~hexapod_env.envs.task.terrain_ahead`)."""
        return task.terrain_ahead(self.walker, self.course)

    def foothold_heights(self) -> np.ndarray:
        """Ground height under each foot's next planned foothold relative to the ground under
        the trunk centre (6,) [m]; all 0 on a plane
        (:func:`~hexapod_env.envs.task.foothold_heights`)."""
        return task.foothold_heights(self.walker, self.course)

    def _observation(self) -> np.ndarray:
        preview = terrain = None
        if self.speed_schedule is not None:
            preview = self.command.preview(self.walker.time)
        if self.observe_terrain:
            terrain = np.concatenate([self.terrain_ahead(), self.foothold_heights()])
        return task.observe(
            self.walker,
            self.commanded_speed,
            self.ground_slope(),
            self.gait_position(),
            self._last_power,
            preview,
            terrain,
            self.observation_extra(),
        )

    def observation_extra(self) -> tuple[float, ...]:
        """A subclass's entries at the end of the observation (none here)."""
        return ()

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self._clock is not None:
            return self._clock.take()
        return self._view.render(self.walker.model, self.walker.data, self.render_mode)

    def _rgb_frame(self):
        return self._view.render(self.walker.model, self.walker.data, "rgb_array")

    def close(self):
        self._view.close()
