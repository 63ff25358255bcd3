"""Shared machinery of the ElSpider environments: kwargs, observation, reward, rendering.

The two registered environments differ only in what an action changes (the next gait phase,
or the trunk trajectory over the next 0.1 s) and in how long an env step lasts; everything
else — the walker underneath, the observation, the reward terms, termination and rendering —
lives here once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hexapod_env.energy import STANDARD_GRAVITY, check_kappa
from hexapod_env.envs.render import FrameClock, SceneView, has_display
from hexapod_env.model import robot
from hexapod_env.model.motors import DEFAULT_MOTORS, RobotMotors
from hexapod_env.planner import BODY_MOTIONS, GAITS, PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

CONTROLLERS = ("energy", "torque", "pinv", "pd")

OBSERVATION_STRUCTURE = {
    "commanded_speed": 1,  # [m/s]
    "slope": 1,  # terrain slope [rad]
    "gravity_body": 3,  # unit gravity direction in the trunk frame [-]
    "trunk_linear_velocity": 3,  # trunk frame [m/s]
    "trunk_angular_velocity": 3,  # trunk frame [rad/s]
    "joint_positions": 18,  # [rad]
    "joint_velocities": 18,  # [rad/s]
    "foot_contacts": 6,  # 1 if the foot touches the ground [-]
    "gait_phase": 2,  # sin, cos of 2π × position within the gait period [-]
    "last_power": 1,  # average electrical power over the last env step [kW]
}
"""Observation layout: name → size, in order (float32)."""
OBS_SIZE = sum(OBSERVATION_STRUCTURE.values())


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the environment docstrings for the formulas).

    Attributes:
        cot: Weight of the cost of transport over the step [-].
        speed: Weight of the squared relative speed error [-].
        alive: Reward per env step while not fallen [-].
        fall: Penalty on termination by fall or physics divergence [-].
        progress: Reward per unit of relative speed v̄ / v* [-]. The CoT term charges the
            energy of the step against the commanded distance, so alone it pays a policy for
            walking slower; with this term the two read −(E − w m g d) / (m g v* Δt), d the
            distance walked. The episode's cost of transport E / (m g d) is least where
            E − c m g d is, c that least cost (Dinkelbach's argument), so a weight near the
            CoT aimed at makes the per-step reward follow energy per distance to first order.
            0 (the default) leaves the term out.
        speed_tolerance: Relative speed error the speed term lets pass free [-], in [0, 0.5):
            it charges w_speed · max(|v̄ − v*| / v* − tol, 0)². The evaluation accepts a speed
            within 5 % of the command and compares energy per metre; a quadratic charge from
            zero error makes the policy pay for walking a few percent fast where that saves
            energy per metre (and the tuned-constant search does not pay). 0 (the default):
            the plain quadratic.
    """

    cot: float = 1.0
    speed: float = 2.0
    alive: float = 1.5
    fall: float = 20.0
    progress: float = 0.0
    speed_tolerance: float = 0.0

    def __post_init__(self):
        for name, value in vars(self).items():
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"reward weight {name} must be finite and >= 0, got {value!r}")
        if not self.speed_tolerance < 0.5:
            raise ValueError(
                f"speed_tolerance must be within [0, 0.5), got {self.speed_tolerance!r}"
            )

    def speed_term(self, speed: float, commanded: float) -> float:
        """The speed term of the reward for an average speed ``speed`` against ``commanded``
        [m/s]: −w_speed · max(|relative error| − tolerance, 0)²."""
        excess = max(abs(speed - commanded) / commanded - self.speed_tolerance, 0.0)
        return -self.speed * excess**2  # as −w e² was written before: the same bits at tol 0


def speed_range(speed) -> tuple[float, float]:
    """Commanded speed as a (low, high) range [m/s]; a number gives a fixed speed."""
    lo, hi = (speed, speed) if np.ndim(speed) == 0 else tuple(speed)
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)) or not 0.05 <= lo <= hi <= 0.5:
        raise ValueError(f"speed must be within [0.05, 0.5] m/s (low <= high), got {speed!r}")
    return lo, hi


def slope_range(slope_deg) -> tuple[float, float]:
    """Terrain slope as a (low, high) range [deg]; a number gives a fixed slope."""
    if np.ndim(slope_deg) == 0:
        slope = robot.check_slope(slope_deg)
        return slope, slope
    lo, hi = tuple(slope_deg)
    lo, hi = robot.check_slope(lo), robot.check_slope(hi)
    if lo > hi:
        raise ValueError(
            f"slope_deg must be a number or (low, high) with low <= high, got {slope_deg!r}"
        )
    return lo, hi


class ElSpiderBase(gym.Env):
    """Common base; see :class:`~hexapod_env.envs.gait.ElSpiderGaitEnv` for the arguments."""

    # "human" (MuJoCo's viewer) is offered only where a display exists: without one, GLFW
    # cannot start and MuJoCo would end the process.
    metadata = {
        "render_modes": (["human"] if has_display() else [])
        + ["rgb_array", "depth_array", "rgb_array_list"],
        "render_fps": 30,
    }

    def __init__(
        self,
        controller: str = "energy",
        gait: str = "tripod",
        speed=0.1,
        slope_deg=0.0,
        friction: float = 0.8,
        qp_every: int = 1,
        motors: RobotMotors = DEFAULT_MOTORS,
        kappa: float = 0.0,
        reset_noise_scale: float = 0.005,
        reward_weights: RewardWeights | dict | None = None,
        dynamics: str = "mujoco",
        body_motion: str = "stop_and_go",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 320,
        camera: str = "track",
    ):
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        if gait not in GAITS:
            raise ValueError(f"gait must be one of {tuple(GAITS)}, got {gait!r}")
        if render_mode == "human" and not has_display():
            raise ValueError("render_mode 'human' needs a display (DISPLAY is not set)")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        if not math.isfinite(reset_noise_scale) or not 0.0 <= reset_noise_scale <= 0.05:
            raise ValueError(
                f"reset_noise_scale must be within [0, 0.05] rad, got {reset_noise_scale!r}"
            )
        self.slope_range = slope_range(slope_deg)
        check_kappa(kappa)
        self.speed_range = speed_range(speed)
        if isinstance(reward_weights, dict):
            reward_weights = RewardWeights(**reward_weights)
        self.weights = reward_weights or RewardWeights()
        if body_motion not in BODY_MOTIONS:
            raise ValueError(f"body_motion must be one of {BODY_MOTIONS}, got {body_motion!r}")
        self.gait = gait
        self.body_motion = body_motion
        self.slope_deg = self.slope_range[0]
        self.reset_noise_scale = float(reset_noise_scale)
        self.walker_config = WalkerConfig(
            controller=controller,
            dynamics=dynamics,
            qp_every=qp_every,
            friction=friction,
            kappa=kappa,
            motors=motors,
            record=False,
        )
        self._make_walker()
        self.mass = self.walker.mass
        self.render_mode = render_mode
        self._view = SceneView(int(width), int(height), camera)
        fps = self.metadata["render_fps"]
        self._clock = FrameClock(fps) if render_mode == "rgb_array_list" else None
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        self.observation_structure = dict(OBSERVATION_STRUCTURE)
        self.commanded_speed = self.speed_range[0]
        self._last_power = 0.0

    # ------------------------------------------------------------------ episode
    def _make_walker(self) -> None:
        """(Re)build the walker, and with it the MuJoCo model, for ``self.slope_deg``."""
        self.walker = Walker(self.nominal_config(self.speed_range[0]), self.walker_config)
        self.on_new_walker()

    def on_new_walker(self) -> None:
        """Hook for subclasses: called whenever a walker (and model) has been built."""

    def nominal_config(self, speed: float) -> PlannerConfig:
        """The paper's nominal plan at a commanded speed (what the zero action reproduces)."""
        return PlannerConfig(
            gait=self.gait, speed=speed, slope_deg=self.slope_deg, body_motion=self.body_motion
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        lo, hi = self.speed_range
        self.commanded_speed = float(self.np_random.uniform(lo, hi)) if hi > lo else lo
        lo, hi = self.slope_range
        if hi > lo:  # a new terrain, so a new model: ~50 ms, once per episode
            self.slope_deg = float(self.np_random.uniform(lo, hi))
            self._view.close()  # the renderer is bound to the old model
            self._make_walker()
        self.walker.planner_config = self.nominal_config(self.commanded_speed)
        self.walker.reset(self.np_random, self.reset_noise_scale)
        self._last_power = 0.0
        self._totals = {"energy": 0.0, "distance": 0.0, "solver_failures": 0}
        if self._clock is not None:  # before on_reset: the gait env walks its first phase there
            self._clock.start(self.walker.time, self._rgb_frame())
        self.on_reset()
        return self._observation(), self._info_reset()

    def on_reset(self) -> None:
        """Hook for subclasses (called at the end of :meth:`reset`)."""

    def _info_reset(self) -> dict:
        return {"commanded_speed": self.commanded_speed, "slope_deg": self.slope_deg}

    def check_action(self, action) -> np.ndarray:
        """Validate an action: shape and finiteness; out-of-box values are clipped to [-1, 1].

        Raises:
            ValueError: for a wrong shape or a NaN/inf entry (never passed on to MuJoCo).
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def run_walker(self, until_time: float) -> dict:
        """Run physics until ``until_time`` [s]; returns energy, distance, time and failures."""
        w = self.walker
        w.replan()  # the action just taken applies from this very step
        e0, x0, t0 = w.meter.energy, w.trunk_advance(), w.time
        f0 = sum(
            n for s, n in w.status_counts.items() if s not in ("solved", "held", "not_applicable")
        )
        clock = self._clock
        if clock is None:
            w.advance(w.steps_until(until_time))
        while clock is not None and w.time < until_time - 0.5 * w.dt and w.step():
            clock.tick(w.time, self._rgb_frame)
        failures = sum(
            n for s, n in w.status_counts.items() if s not in ("solved", "held", "not_applicable")
        )
        return {
            "energy": w.meter.energy - e0,
            "distance": w.trunk_advance() - x0,
            "duration": w.time - t0,
            "solver_failures": failures - f0,
        }

    def finish_step(self, seg: dict, extra_info: dict | None = None):
        """Reward, termination and info for a finished segment of walking."""
        w, wt = self.walker, self.weights
        duration = max(seg["duration"], w.dt)
        v_cmd = self.commanded_speed
        cot = seg["energy"] / (self.mass * STANDARD_GRAVITY * v_cmd * duration)
        speed = seg["distance"] / duration
        terminated = w.stop_reason != ""
        terms = {
            "reward_cot": -wt.cot * cot,
            "reward_speed": wt.speed_term(speed, v_cmd),
            "reward_alive": 0.0 if terminated else wt.alive,
            "reward_fall": -wt.fall if terminated else 0.0,
            "reward_progress": wt.progress * speed / v_cmd if wt.progress else 0.0,
        }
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
            "solver_failures": seg["solver_failures"],
            "physics_warnings": int(w.data.warning.number.sum()),
            "termination_reason": w.stop_reason,
            "episode_energy": self._totals["energy"],
            "episode_distance": self._totals["distance"],
            **(extra_info or {}),
        }
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, False, info

    # ------------------------------------------------------------------ observation
    def gait_position(self) -> float:
        """Position within the gait period in [0, 1) [-]."""
        plan = self.walker.last_plan
        if plan is None:
            return 0.0
        n = self.walker.planner.period_phases
        return ((plan.phase_index % n) + plan.phase_fraction) / n

    def _observation(self) -> np.ndarray:
        w = self.walker
        d = w.data
        rot = d.xmat[w.index.trunk_body].reshape(3, 3)
        contacts = np.zeros(robot.N_LEGS)
        feet = w.index.foot_geom
        for i in range(d.ncon):
            con = d.contact[i]
            contacts[(feet == con.geom1) | (feet == con.geom2)] = 1.0
        phase = 2.0 * math.pi * self.gait_position()
        obs = np.concatenate(
            [
                [self.commanded_speed, math.radians(self.slope_deg)],
                rot.T @ np.array([0.0, 0.0, -1.0]),
                rot.T @ d.qvel[:3],
                d.qvel[3:6],
                d.qpos[7:],
                d.qvel[6:],
                contacts,
                [math.sin(phase), math.cos(phase)],
                [self._last_power / 1000.0],
            ]
        )
        # A diverged state never reaches the policy as NaN: the episode ends with a reason.
        return np.nan_to_num(obs, nan=0.0, posinf=1e6, neginf=-1e6).astype(np.float32)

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
