"""The task of the ElSpider environments: what the policy observes, how a step is rewarded
and when an episode ends, over the walker's state (the env classes build the walker, take the
actions and pass the results here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexapod_env.checks import check_real, dataclass_from
from hexapod_env.model import robot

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
PREVIEW_STRUCTURE = {
    "next_commanded_speed": 1,  # the command after the next change [m/s]
    "time_to_command_change": 1,  # time until that change, at most 10 s [s]
}
"""Entries appended to :data:`OBSERVATION_STRUCTURE` when the env has a ``speed_schedule``
(:meth:`~hexapod_env.envs.commands.SpeedCommand.preview`)."""


TERRAIN_AHEAD_X = (0.0, 0.3, 0.6, 1.0, 1.5)
"""Distances ahead of the trunk centre along the walking direction (terrain +x) at which the
ground is sampled for the ``terrain_ahead`` entry [m]."""
TERRAIN_SIDE_Y = (-0.8, 0.0, 0.8)
"""Offsets beside the trunk centre (terrain y, left positive) at which the ground is sampled
for the ``terrain_ahead`` entry [m]: the centre line and about the feet's lateral reach on
either side (the middle legs' neutral feet stand 0.85 m out)."""
TERRAIN_STRUCTURE = {
    "terrain_ahead": len(TERRAIN_AHEAD_X) * len(TERRAIN_SIDE_Y),  # [m]
    "foothold_heights": robot.N_LEGS,  # [m]
}
"""Entries appended (after :data:`PREVIEW_STRUCTURE`'s, where present) when the env observes
the terrain (``observe_terrain=True``), each a ground height [m] relative to the ground under
the trunk centre, in the terrain frame (along world z on a course or rough ground; on a plane
every entry is 0, its slope being the ``slope`` entry):

- ``terrain_ahead``: at the points :data:`TERRAIN_AHEAD_X` ahead × :data:`TERRAIN_SIDE_Y`
  beside the trunk centre, row by row (the first row at x 0 ahead, y −0.8, 0, 0.8 m), see
  :func:`terrain_ahead`;
- ``foothold_heights``: per leg (:data:`~hexapod_env.model.robot.LEG_NAMES` order), under
  the foot's next foothold of the plan, see :func:`foothold_heights`.
"""


def observation_structure(preview: bool, terrain: bool = False) -> dict[str, int]:
    """The observation layout, name → size in order: :data:`OBSERVATION_STRUCTURE`, then
    :data:`PREVIEW_STRUCTURE` if ``preview`` (an env with a speed schedule), then
    :data:`TERRAIN_STRUCTURE` if ``terrain`` (an env that observes the terrain)."""
    return {
        **OBSERVATION_STRUCTURE,
        **(PREVIEW_STRUCTURE if preview else {}),
        **(TERRAIN_STRUCTURE if terrain else {}),
    }


def ground_point(walker) -> tuple[float, float]:
    """The trunk centre's (x, y) in the terrain frame [m] (the world's on a course)."""
    return float(walker.data.qpos[0]), float(walker.data.qpos[1])


def terrain_ahead(walker, ground) -> np.ndarray:
    """Ground heights ahead of and beside the trunk relative to the ground under its centre,
    (len(TERRAIN_AHEAD_X) × len(TERRAIN_SIDE_Y),) [m], row by row along x.

    Args:
        walker: The walk observed.
        ground: The episode's :class:`~hexapod_env.model.terrain.Course` or
            :class:`~hexapod_env.model.terrain.RoughGround` (its ``height_at``), or None for
            the plane (all 0).
    """
    n = len(TERRAIN_AHEAD_X) * len(TERRAIN_SIDE_Y)
    if ground is None:
        return np.zeros(n)
    x, y = ground_point(walker)
    gx, gy = np.meshgrid(np.add(x, TERRAIN_AHEAD_X), np.add(y, TERRAIN_SIDE_Y), indexing="ij")
    heights = ground.height_at(gx.ravel(), gy.ravel()) - ground.height_at(x, y)
    return np.asarray(heights, dtype=float)


def next_footholds(walker) -> np.ndarray:
    """Each foot's next foothold of the plan (6, 3) [m] in the terrain frame.

    A foot in the swing of the walker's current phase lands where that phase puts it; every
    other foot (standing, or landed for the rest of the phase) next lands one stride of the
    plan in force ahead of where it stands: ``n × step_length`` along x (``n`` the gait's
    phases per period; the nominal plan's stride, each foot swinging once a period). In the
    gait envs an observation falls at a phase boundary, before the action plans the next
    phase, so every foot reads the stride ahead. The stride is the plan's own in steady
    walking on a plane; on a course the planner's landing point also moves with the change of
    the ground's mean slope over the stride (a few mm of height on the 12° / −8° test hill),
    and a foot's first swing from the home stance lands half a step further.
    """
    plan, planner = walker.last_plan, walker.planner
    k, fraction = (0, 0.0) if plan is None else (plan.phase_index, plan.phase_fraction)
    if planner.n_phases is not None and k >= planner.n_phases:  # a finite plan has ended
        k, fraction = planner.n_phases - 1, 1.0
    phase = planner.phase(k)  # handed out already (phase 0 by every env's reset)
    feet = np.array(phase.feet_end)
    swinging = phase.swing & (fraction < phase.config.swing_fraction)
    feet[~swinging, 0] += planner.period_phases * planner.config.step_length
    return feet


def foothold_heights(walker, ground) -> np.ndarray:
    """Ground height under each foot's :func:`next_footholds` relative to the ground under
    the trunk centre, (6,) [m]; all 0 on the plane (``ground`` None)."""
    if ground is None:
        return np.zeros(robot.N_LEGS)
    feet = next_footholds(walker)
    x, y = ground_point(walker)
    return np.asarray(ground.height_at(feet[:, 0], feet[:, 1]) - ground.height_at(x, y), float)


def observed(obs, structure: dict[str, int], name: str) -> np.ndarray:
    """The entry ``name`` of an observation laid out as ``structure`` (name → size, in
    order; an env's ``observation_structure``), as a view of ``obs``.

    Raises:
        KeyError: ``name`` is not an entry of ``structure``.
        ValueError: ``obs`` does not have the size ``structure`` adds up to.
    """
    obs = np.asarray(obs)
    if obs.shape != (sum(structure.values()),):
        raise ValueError(f"obs has shape {obs.shape}, its structure ({sum(structure.values())},)")
    if name not in structure:
        raise KeyError(f"no observation entry {name!r}; the entries are {list(structure)}")
    names, sizes = list(structure), list(structure.values())
    start = sum(sizes[: names.index(name)])
    return obs[start : start + structure[name]]


GROUND_WINDOW = 0.1
"""Window of simulated time over which the walk is checked for lost ground [s]."""
MAX_SPEED_ERROR = 1.5
"""Largest |v̄ − v*| over one :data:`GROUND_WINDOW` before the episode ends as
``lost_ground:speed`` [m/s]: three times the fastest command. Ordinary walks (zero and random
actions on flat ground, 0.05–0.5 m/s) stay below 1.0 m/s; the slide at 30° on μ 0.05 passes
it after 0.4 s."""
MAX_FOOT_SLIP = 1.0
"""Largest in-plane drift of a stance foot from its touchdown point before the episode ends
as ``lost_ground:slip`` [m] (ten nominal step lengths; sampled every 10 physics steps).
Ordinary walks on flat ground stay below 0.72 m under random actions and 0.31 m under the
zero action at 0.5 m/s; it ends slides too slow for the speed bound (30° on μ 0.5)."""
COT_BOUND = 500.0
"""Bound on the cost of transport the reward charges per step, |CoT| ≤ 500 [-] (the 0.1 s
steps of the body env reach 250 under random actions at 0.05 m/s: 40 kW for 0.1 s)."""


MAX_REWARD_WEIGHT = 1e6
"""Largest reward weight [-]: far above any useful setting (the defaults are 0–20), and low
enough that no term can overflow a float or a VecNormalize's return statistics (a weight of
1e300 made the first reward ~1e300 and the return variance inf)."""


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
            check_real(f"reward weight {name}", value, 0.0, MAX_REWARD_WEIGHT)
        if not self.speed_tolerance < 0.5:
            raise ValueError(
                f"speed_tolerance must be within [0, 0.5), got {self.speed_tolerance!r}"
            )

    @classmethod
    def from_arg(cls, reward_weights) -> RewardWeights:
        """The weights an env's ``reward_weights`` argument gives: None (the defaults), a
        RewardWeights, or a mapping of some of its field names to values.

        Raises:
            TypeError: any other type (a string, a number, a list), or an unknown name.
        """
        if reward_weights is None:
            return cls()
        return dataclass_from(cls, "reward_weights", reward_weights, "None, a RewardWeights")

    def speed_term(self, speed: float, commanded: float) -> float:
        """The speed term of the reward for an average speed ``speed`` against ``commanded``
        [m/s]: −w_speed · max(|relative error| − tolerance, 0)²."""
        excess = max(abs(speed - commanded) / commanded - self.speed_tolerance, 0.0)
        return -self.speed * excess**2  # as −w e² was written before: the same bits at tol 0


_DOWN = np.array([0.0, 0.0, -1.0])
_DOWN.flags.writeable = False
"""Gravity's direction in the world [-]."""


def observe(
    walker,
    commanded_speed: float,
    slope_deg: float,
    position: float,
    last_power: float,
    preview: tuple[float, float] | None = None,
    terrain: np.ndarray | None = None,
    extra: tuple[float, ...] = (),
) -> np.ndarray:
    """The observation (:func:`observation_structure`) of a walker's state.

    Args:
        walker: The walk observed.
        commanded_speed: v* in force [m/s]. slope_deg: Terrain slope [deg].
        position: Position within the gait period in [0, 1) (:func:`gait_position`).
        last_power: Average electrical power over the last env step [W].
        preview: (next commanded speed [m/s], time until it [s]) where the env has a speed
            schedule (:data:`PREVIEW_STRUCTURE`); None leaves them out.
        terrain: The :data:`TERRAIN_STRUCTURE` entries, concatenated in its order [m], where
            the env observes the terrain; None leaves them out.
        extra: An env's own entries after all of these, each in its own unit
            (``ElSpiderBody-v1``'s average speeds [m/s]).
    """
    w = walker
    d = w.data
    rot = d.xmat[w.index.trunk_body].reshape(3, 3)
    phase = 2.0 * math.pi * position
    parts = (
        (commanded_speed, math.radians(slope_deg)),
        rot.T @ _DOWN,
        rot.T @ d.qvel[:3],
        d.qvel[3:6],
        d.qpos[7:],
        d.qvel[6:],
        w.index.feet_in_contact(d),
        (math.sin(phase), math.cos(phase), last_power / 1000.0),
        () if preview is None else preview,
        () if terrain is None else terrain,
        extra,
    )
    obs = np.empty(sum(len(p) for p in parts))
    start = 0
    for part in parts:
        obs[start : start + len(part)] = part
        start += len(part)
    if not np.isfinite(obs).all():
        # A diverged state never reaches the policy as NaN: the episode ends with a reason.
        obs = np.nan_to_num(obs, nan=0.0, posinf=1e6, neginf=-1e6)
    return obs.astype(np.float32)


def gait_position(walker) -> float:
    """Position of the walker's last plan sample within the gait period, in [0, 1) [-]."""
    plan = walker.last_plan
    if plan is None:
        return 0.0
    n = walker.planner.period_phases
    return ((plan.phase_index % n) + plan.phase_fraction) / n


def lost_ground(speed: float, commanded: float, max_slip: float) -> str:
    """Why the robot has lost the ground, or "", after a window of average trunk speed
    ``speed`` along the slope against the command ``commanded`` [m/s], with ``max_slip`` the
    walk's largest stance-foot drift so far [m]: ``lost_ground:speed`` for |v̄ − v*| >
    :data:`MAX_SPEED_ERROR`, ``lost_ground:slip`` for a drift beyond :data:`MAX_FOOT_SLIP`."""
    if not abs(speed - commanded) <= MAX_SPEED_ERROR:  # NaN included
        return "lost_ground:speed"
    if max_slip > MAX_FOOT_SLIP:
        return "lost_ground:slip"
    return ""


def bounded_speed(speed: float, commanded: float) -> float:
    """``speed`` [m/s] clipped to ``commanded`` ± :data:`MAX_SPEED_ERROR`, as the reward
    charges it: the episode ends once a 0.1 s window leaves that band, so its last step is
    charged at the bound."""
    return min(max(speed, commanded - MAX_SPEED_ERROR), commanded + MAX_SPEED_ERROR)


def reward_terms(
    weights: RewardWeights, cot: float, speed: float, commanded: float, ended: bool
) -> dict:
    """The reward terms of a step, each clipped to its bound (the gait env's Rewards).

    Args:
        weights: The env's reward weights.
        cot: Cost of transport of the step against the commanded distance [-].
        speed: Average trunk speed along the slope over the step [m/s].
        commanded: Commanded speed v* [m/s].
        ended: Whether the episode ends with this step (fall, divergence, lost ground).
    """
    wt, v_cmd = weights, commanded
    cot = min(max(cot, -COT_BOUND), COT_BOUND)
    v = bounded_speed(speed, v_cmd)
    return {
        "reward_cot": -wt.cot * cot,
        "reward_speed": wt.speed_term(v, v_cmd),
        "reward_alive": 0.0 if ended else wt.alive,
        "reward_fall": -wt.fall if ended else 0.0,
        "reward_progress": wt.progress * v / v_cmd if wt.progress else 0.0,
    }
