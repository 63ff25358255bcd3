"""A gait phase's plan from an action, with fallbacks where the action's phase is out of reach.

Each phase starts where the last one left the trunk and the feet, so after a run of long or
short steps even the nominal step from there can bring a support foot out of reach. The envs
that set footholds (the gait envs once per phase, ``ElSpiderBody-v1`` at 10 Hz) try the
action's phase first, then the nominal one, then recovery steps, in that order.
"""

from __future__ import annotations

import dataclasses

from hexapod_env.planner import Planner, PlannerConfig


def shortest_step(ranges) -> float:
    """The shortest step of an action box: its ``step_length`` row's value at −1 [m]."""
    return next(r.low for r in ranges if r.name == "step_length")


def recovery_configs(
    planner: Planner, k: int, nominal: PlannerConfig, shortest_step: float
) -> tuple[tuple[str, PlannerConfig], ...]:
    """The fallbacks for phase ``k`` when the action's phase is unreachable, in order.

    The recovery steps move the trunk by ``shortest_step`` [m] at the nominal speed, which
    keeps the support feet close to where the last (checked) phase left them, and land the
    swing feet near their neutral positions, so that the stance returns towards the nominal
    one within a gait period: first with phase ``k - 1``'s body height and stance width (the
    trunk holds its posture), then with the nominal ones.

    Args:
        planner: The walk's planner; phase ``k - 1`` must exist (``k >= 1``).
        k: Index of the phase to plan [-].
        nominal: The nominal plan at the commanded speed.
        shortest_step: The shortest step of the action box [m].

    Returns:
        ``(source, config)`` pairs: ``("nominal", nominal)`` then two ``"recovery"`` steps.
    """
    short = dataclasses.replace(nominal, step_length=shortest_step)
    last = planner.phase(k - 1).config
    hold = dataclasses.replace(short, body_height=last.body_height, stance_width=last.stance_width)
    return (("nominal", nominal), ("recovery", hold), ("recovery", short))


def plan_phase(planner: Planner, k: int, candidates) -> str:
    """Plan phase ``k`` with the first reachable of ``candidates``; returns its source.

    Args:
        planner: The walk's planner; phase ``k`` must not have been handed out yet.
        k: Index of the phase to plan [-].
        candidates: ``(source, config)`` pairs, tried in order.

    Returns:
        The source of the phase that was planned, or ``""`` when none is reachable (the
        planner is then left with phase ``k`` not generated).
    """
    for source, config in candidates:
        try:
            planner.set_config(config)
            planner.ensure_phase(k)
        except ValueError:  # the legs' workspace or joint limits
            continue
        return source
    return ""
