"""Gait-timing environment: one action per gait phase over the energy QP (semi-MDP)."""

from __future__ import annotations

import dataclasses

import numpy as np
from gymnasium import spaces

from hexapod_env.envs import phasing
from hexapod_env.envs.base import ElSpiderBase
from hexapod_env.envs.ranges import ActionRange, map_action
from hexapod_env.planner.gaits import nominal_step_length

GAIT_ACTIONS = (
    ActionRange("swing_fraction", 0.5, 0.8, 1.0, "-"),
    ActionRange("duration_scale", 0.75, 1.0, 1.3, "-"),
    ActionRange("step_length", 0.06, 0.1, 0.14, "m"),
    ActionRange("step_height", 0.04, 0.08, 0.12, "m"),
    ActionRange("body_height", 0.42, 0.525, 0.6, "m"),
    ActionRange("stance_width", -0.25, 0.0, 0.12, "m"),
)
"""Action dimensions of v0: name, value at −1, 0 (the paper's nominal plan) and +1, unit."""

_V1_WIDER = {
    "step_length": {"high": 0.25},
    "step_height": {"low": 0.03},
    "body_height": {"high": 0.75},
}
GAIT_ACTIONS_V1 = tuple(r._replace(**_V1_WIDER.get(r.name, {})) for r in GAIT_ACTIONS)
"""Action dimensions of v1: v0's with longer steps, lower step height and a taller stance.

v0's best fixed actions at 0.1–0.3 m/s sat in its box's corners (step length 0.14 m, step
height 0.04 m, body height 0.60 m); v1 opens those three edges (see the class's version
history). The nominal values, so the zero action, are v0's.
"""


def gait_ranges(ranges: tuple[ActionRange, ...], gait: str) -> tuple[ActionRange, ...]:
    """``ranges`` with the step-length row scaled to the gait's nominal step length, so the
    zero action is the gait's nominal plan (:attr:`~hexapod_env.planner.gaits.Gait.step_length`:
    × 1 for tripod and quadruped, × 0.8 for wave)."""
    out = []
    for r in ranges:
        if r.name == "step_length":
            scale = nominal_step_length(gait) / r.nominal
            r = r._replace(low=r.low * scale, nominal=r.nominal * scale, high=r.high * scale)
        out.append(r)
    return tuple(out)


class ElSpiderGaitEnv(ElSpiderBase):
    """ElSpider hexapod: choose the next gait phase's timing and posture (``ElSpiderGait-v0``).

    ## Description
    The 330 kg, 18-joint ElSpider hexapod (Wang et al., IEEE Access 2019) walks up a plane
    under the paper's motion planner (S-curve trunk, tripod/quadruped/wave gait) and an
    energy-minimising QP force distribution with joint PD (eq. 41) at 1 kHz. Each env step
    is one gait phase (a semi-MDP step): the action sets that phase's timing, step and
    posture, then the walker runs the whole phase. The zero action is the paper's nominal
    plan: rolling it out is the "pure QP" baseline.

    ## Action Space
    ``Box(-1, 1, (6,), float32)``, mapped piecewise-linearly so that 0 is nominal:

    | # | action | −1 | 0 | +1 | unit |
    |---|--------|----|---|----|------|
    | 0 | swing duration as a fraction of the phase | 0.5 | 0.8 | 1.0 | - |
    | 1 | support/body-move duration, × step_length / commanded speed | 0.75 | 1.0 | 1.3 | - |
    | 2 | step length (trunk advance per phase; × 0.8 for wave) | 0.06 | 0.10 | 0.14 | m |
    | 3 | step height | 0.04 | 0.08 | 0.12 | m |
    | 4 | body height above the terrain | 0.42 | 0.525 | 0.60 | m |
    | 5 | stance width (radial foot offset; < 0: feet nearer the trunk) | −0.25 | 0 | 0.12 | m |

    Values outside [−1, 1] are clipped; NaN or inf raise ``ValueError``; entries that are not
    real numbers (strings, booleans, complex) raise ``TypeError``. An action whose phase
    would leave the legs' workspace is replaced by the nominal phase or, where that is out of
    reach too (a phase starts where the last one left the feet), by a recovery step (the
    shortest step of the box, see :meth:`recovery_configs`) and flagged with
    ``info["unreachable_action"] = True``; ``info["phase_source"]`` says which ("action",
    "nominal", "recovery"). The policy sees it through the reward. A valid action never
    raises.

    ## Observation Space
    ``Box(-inf, inf, (56,), float32)``; ``env.observation_structure`` gives name → size:
    commanded speed [m/s], slope [rad], gravity direction in the trunk frame (3), trunk linear
    velocity (3, trunk frame) [m/s], trunk angular velocity (3, trunk frame) [rad/s], joint
    positions (18) [rad], joint velocities (18) [rad/s], foot contacts (6) {0, 1}, gait phase
    (sin, cos of 2π × position in the period), last step's average power [kW]. The commanded
    speed is the one in force at the end of the last step.

    With a ``speed_schedule`` the observation has 58 entries: two more at its end, the next
    commanded speed [m/s] (``next_commanded_speed``) and the time until it [s]
    (``time_to_command_change``, at most 10 s,
    :data:`~hexapod_env.envs.commands.PREVIEW_HORIZON`); with no change ahead they read the
    current command and 10 s. Nothing of ``randomize``'s draws is observed.

    ## Rewards
    With E the electrical energy metered over the phase (DC-motor model, eqs. 10–13), Δt its
    duration, v̄ the trunk's average speed along the slope, v* the commanded speed and w the
    weights (``reward_weights``), each term bounded per step (with a ``speed_schedule``, v*
    is the time-weighted mean command over the step, ∫ v* dt / Δt, so the CoT charges E
    against the commanded distance; ``info["commanded_speed"]`` is that v*; m is the robot's
    nominal mass, 319.9 kg, a ``randomize`` payload left out):

    | term | formula | bounds |
    |------|---------|--------|
    | ``reward_cot`` | −w_cot · CoT, CoT = E / (m g v* Δt) clipped to ±C | [−w_cot C, w_cot C] |
    | ``reward_speed`` | −w_speed · max(abs(v − v*) / v* − tol, 0)² | [−w_speed (V/v* − tol)², 0] |
    | ``reward_alive`` | w_alive while the episode goes on | {0, w_alive} |
    | ``reward_fall`` | −w_fall on the step that terminates it | {−w_fall, 0} |
    | ``reward_progress`` | w_progress · v / v* | w_progress · [1 − V/v*, 1 + V/v*] |

    with C = :data:`~hexapod_env.envs.task.COT_BOUND` = 500 (negative only with
    regeneration), V = :data:`~hexapod_env.envs.task.MAX_SPEED_ERROR` = 1.5 m/s, v = v̄
    clipped to [v* − V, v* + V] (the episode ends once a 0.1 s window leaves that band, so
    the clip binds on its last step) and tol the ``speed_tolerance`` (0 by default: the
    plain quadratic). At the slowest command, 0.05 m/s, V / v* = 30: ``reward_speed`` ≥
    −900 w_speed. ``info["cot"]`` and ``info["speed"]`` are the unclipped measurements.
    reward = the sum of the terms (each is in ``info``); see :class:`RewardWeights` for the
    progress term. Default weights: ``RewardWeights()``.

    ## Starting State
    The first pose of the nominal plan (home stance, thigh horizontal, shank vertical) with
    joint noise uniform in ±``reset_noise_scale`` rad; the commanded speed is drawn per episode
    from ``speed`` when it is a (low, high) range, and with ``randomize`` a robot (payload,
    ground μ, motor constants; in ``info["robot"]`` at reset). All randomness comes from
    ``self.np_random`` (random command steps too, drawn as the episode reaches them).

    ## Episode End
    Terminated, with ``info["termination_reason"]``, on

    - a fall (``"fall"``: trunk below 0.3 m or tilted over 30° from the terrain normal),
      physics divergence (``"divergence"``, ``"mujoco_warning:…"``, ``"plan_singular"``),
    - no reachable phase (``"plan_unreachable"``: neither the action's, the nominal nor a
      recovery phase; the step then walks no further, ``info["phase_source"]`` is "" and the
      reward is the terms' bounded values for zero energy and distance, fall penalty
      included),
    - lost ground: every 0.1 s of simulated time
      (:data:`~hexapod_env.envs.task.GROUND_WINDOW`, also within a long step) the trunk's
      average speed along the slope over those 0.1 s must stay within 1.5 m/s of the command
      (else ``"lost_ground:speed"``), and no stance foot may have drifted more than 1.0 m in
      the terrain plane from where it touched down (else ``"lost_ground:slip"``;
      :data:`~hexapod_env.envs.task.MAX_FOOT_SLIP`). Ordinary walks on flat ground stay
      below 1.0 m/s and 0.72 m even under random actions; a slide on a slope steeper than the
      friction angle ends within 0.4 s. A walk that stops during ``reset``'s start-up phase
      ends at the first step, without walking further.

    ``info["max_foot_slip"]`` is the largest drift so far [m]. Truncated only by
    ``TimeLimit`` (``max_episode_steps=16`` phases when made with gym.make). ``reset`` runs
    the first (nominal, start-up) phase of the plan, so every action sets one whole later
    phase.

    ## Arguments
    ``controller`` ("energy" | "torque" | "pinv" | "pd"), ``gait`` ("tripod" | "quadruped" |
    "wave"), ``speed`` (m/s, number or (low, high) within [0.05, 0.5]), ``slope_deg`` (deg,
    number or (low, high) within [0, 30]; a range is drawn per episode, with a new terrain
    model at each reset), ``friction`` (ground μ, (0, 2]), ``controller_friction`` (the μ of
    the QPs' friction pyramid, (0, 2]; None, the default, takes 0.75 × ``friction``: a real
    robot does not know μ, and an underestimate keeps the planned forces holdable, see
    :data:`~hexapod_env.envs.base.CONTROLLER_FRICTION_RATIO`; both are in ``info`` as
    ``friction`` and ``controller_friction``), ``qp_every`` (integer physics steps per QP
    solve and plan sample, [1, 100]; 4 runs about twice as fast, see docs/speed.md),
    ``motors`` (:class:`~hexapod_env.model.motors.RobotMotors`), ``kappa`` (regeneration, 0–1),
    ``reset_noise_scale`` [rad], ``reward_weights`` (RewardWeights or dict), ``dynamics``
    ("mujoco" | "pinocchio"), ``body_motion`` ("stop_and_go", the paper's rest-to-rest trunk,
    or "continuous", needed above ~0.2 m/s), ``render_mode``, ``width`` and ``height``
    (integer pixels within the scene's offscreen buffer, [1, 1280] × [1, 720]), ``camera``
    (a camera of the model: "track"). Every argument is checked when the env is made: a
    wrong type raises ``TypeError``, a value out of range ``ValueError``, naming it.

    ``speed_schedule`` (default None: the command is held all episode) makes the commanded
    speed change within an episode, from the command drawn from ``speed``:
    True or a :class:`~hexapod_env.envs.commands.RandomSpeedSteps` (steps to a speed drawn
    uniformly from its ``speeds`` or, where it has none, from the ``speed`` range, which must
    then be a range, after holds of
    ``min_hold`` + an exponential of mean ``mean_hold − min_hold`` [s]; defaults 4 s mean,
    1 s least), or a list of (time [s], speed [m/s]) pairs /
    :class:`~hexapod_env.envs.commands.SpeedProfile` (times > 0 and strictly increasing,
    speeds within [0.05, 0.5] m/s). Each phase is planned at the command in force at its
    start, so the zero action walks the nominal plan at the new speed; the lost-ground check
    compares with the command in force at each window's end.

    ``terrain`` (default None or "plane": the plane of ``slope_deg``, as before) walks a
    course of planar segments along +x (:mod:`hexapod_env.model.terrain`), up and down within
    ±20°, continuous in height, over a flat lead-in: "course" draws one per episode from the
    env's ``np_random`` at reset (a new model each episode) within
    :class:`~hexapod_env.model.terrain.CourseRanges`' defaults (3–5 segments of 2–4 m, slopes
    within ±15°, kinks of at most 15°, starting 1.5 m ahead), or a CourseRanges for others; a
    :class:`~hexapod_env.model.terrain.Course` or a list of (length [m], slope [deg]) pairs
    is walked every episode. "rough" walks rough ground
    (:class:`~hexapod_env.model.terrain.RoughGround`: a smooth random heightfield of 2 cm RMS
    height and 0.6 m wavelength, faded in from 0.5 m to 1.5 m ahead of the start, its seed
    drawn per episode), or a
    RoughGround of other amplitude (≤ 5 cm) and wavelength (0.3–3 m). ``slope_deg`` must then
    be 0. The planner puts each foot on the
    ground under it and the trunk follows the ground; the QPs use each stance foot's own
    ground normal; the observation's slope is the slope under the trunk, also in
    ``info["ground_slope_deg"]`` [deg] (and the course or rough ground in ``info["terrain"]``
    at reset).

    ``observe_terrain`` (default False: the observation above) appends the terrain ahead,
    after the speed schedule's entries where there are any
    (:data:`~hexapod_env.envs.task.TERRAIN_STRUCTURE`): ``terrain_ahead`` (15), the ground
    height [m] at 0, 0.3, 0.6, 1.0 and 1.5 m ahead of the trunk centre along +x ×
    −0.8, 0 and 0.8 m beside it, row by row, and ``foothold_heights`` (6), the ground height
    [m] under each foot's next foothold of the plan (:func:`~hexapod_env.envs.task.
    next_footholds`), both relative to the ground under the trunk centre; all 0 on a plane
    (its slope is the ``slope`` entry). The walk itself is the same with or without them.

    ``randomize`` (default None: off) draws a robot per episode: True for
    :class:`~hexapod_env.envs.randomize.RobotRandomization`'s default ranges, or a
    RobotRandomization / a dict of some of its fields: payload mass [kg] (0–40) and position
    on the trunk's top face [m] (±0.1), the ground's μ (0.6–1.0), and scales of the winding
    resistance R (0.8–1.25) and torque constant K_T (0.9–1.1, K_V with it). The physics gets
    the payload and μ, the energy meter the motor constants; the controller keeps the
    nominal ``motors`` and its ``controller_friction`` (from the ``friction`` argument, not
    the drawn μ). With ``dynamics="mujoco"`` (the default) the QP's M and h are the
    physics model's, so the controller does know the payload; with ``"pinocchio"`` it plans
    with its own nominal model. ``info["friction"]`` is the drawn μ.

    ## Rendering
    ``render_mode``: "rgb_array" or "depth_array" (offscreen, EGL; the frame after the step),
    "rgb_array_list" (the frames at 30 Hz of simulated time during the steps since the last
    ``render()``, for smooth videos: one step is a whole phase), or "human" (MuJoCo's viewer;
    it needs a display: without one the env refuses it when made). Camera ``track`` follows
    the trunk. ``gymnasium.wrappers.RecordVideo`` keeps one frame per step; for real-time
    video of whole episodes use :class:`hexapod_env.envs.RecordVideo` (the same wrapper,
    keeping every frame) on ``render_mode="rgb_array_list"``.

    ## Version History
    - v1 (:class:`ElSpiderGaitV1Env`): wider action box, :data:`GAIT_ACTIONS_V1` (step length
      up to 0.25 m, step height down to 0.03 m, body height up to 0.75 m); all else as v0.
    - v0: initial release.
    """

    ACTION_RANGES = GAIT_ACTIONS
    """The action box of this version (class attribute; v1 overrides it)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.action_ranges = gait_ranges(self.ACTION_RANGES, self.gait)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.action_ranges),), np.float32)

    def follow_command(self) -> None:
        """Nothing: each phase is planned from the command in force at its start
        (:meth:`phase_config`, :meth:`recovery_configs`)."""

    def phase_config(self, action: np.ndarray):
        """The planner configuration of the next phase for an (already clipped) action, at
        the command in force at the phase's start (:attr:`commanded_speed`)."""
        values = map_action(self.action_ranges, action)
        base = self.nominal_config(self.commanded_speed)
        phase_time = values["step_length"] / self.commanded_speed * values["duration_scale"]
        return dataclasses.replace(
            base,
            swing_fraction=values["swing_fraction"],
            step_length=values["step_length"],
            speed=values["step_length"] / phase_time,
            step_height=values["step_height"],
            body_height=values["body_height"],
            stance_width=values["stance_width"],
        )

    def recovery_configs(self, k: int) -> tuple:
        """The fallbacks for phase ``k`` when the action's phase is unreachable, in order
        (:func:`~hexapod_env.envs.phasing.recovery_configs`, with the box's shortest step,
        the ``step_length`` row's value at −1)."""
        shortest = phasing.shortest_step(self.action_ranges)
        nominal = self.nominal_config(self.commanded_speed)
        return phasing.recovery_configs(self.walker.planner, k, nominal, shortest)

    def plan_phase(self, k: int, action: np.ndarray) -> str:
        """Plan phase ``k`` for a clipped action; returns where the phase came from.

        ``"action"`` when the action's phase is reachable, else the first reachable of
        :meth:`recovery_configs` (``"nominal"`` or ``"recovery"``), or ``""`` when none is
        (the planner is then left as it was, with phase ``k`` not generated).
        """
        try:
            candidates = (("action", self.phase_config(action)),)
        except ValueError:  # outside the planner's ranges
            candidates = ()
        return phasing.plan_phase(self.walker.planner, k, candidates + self.recovery_configs(k))

    def step(self, action):
        a = self.check_action(action)
        k = self._next_phase
        source = self.plan_phase(k, a)
        if source:
            seg = self.run_walker(self.walker.planner.phase_end_time(k))
            self._next_phase = k + 1
        else:  # no phase is reachable from here: the episode ends without walking on
            self.walker.stop("plan_unreachable")
            seg = {"energy": 0.0, "distance": 0.0, "duration": 0.0, "solver_failures": 0}
        extra = {"unreachable_action": source != "action", "phase_source": source, "phase": k}
        return self.finish_step(seg, extra)

    def on_reset(self) -> None:
        # Phase 0 starts from the initial pose that reset() already fixed, so it is the
        # nominal start-up phase and runs here; each action then sets one later phase.
        self.run_walker(self.walker.planner.phase_end_time(0))
        self._next_phase = 1


class ElSpiderGaitV1Env(ElSpiderGaitEnv):
    """``ElSpiderGait-v1``: :class:`ElSpiderGaitEnv` with the wider action box of v1.

    Three rows of v0's action table change (:data:`GAIT_ACTIONS_V1`): step length 0.06 /
    0.10 / **0.25** m, step height **0.03** / 0.08 / 0.12 m and body height 0.42 / 0.525 /
    **0.75** m at −1 / 0 / +1. Everything else (observation, reward, episode end, arguments)
    is v0's. The zero action is still the paper's nominal plan, so the pure-QP baseline is
    the same in both versions. Actions whose phase would bring a knee within 8° of straight
    are unreachable (:data:`~hexapod_env.planner.kinematics.PLAN_MAX_REACH`), which the
    taller stance makes possible with long steps and wide feet.
    """

    ACTION_RANGES = GAIT_ACTIONS_V1
