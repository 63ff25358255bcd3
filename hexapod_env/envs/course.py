"""The adaptive gait task: Gait-v1's actions over terrain courses, changing commands and a
randomised robot (``ElSpiderCourse-v0``)."""

from __future__ import annotations

from hexapod_env.envs.commands import RandomSpeedSteps
from hexapod_env.envs.gait import ElSpiderGaitV1Env

COURSE_SPEEDS = (0.1, 0.25)
"""Commanded speeds of the course task [m/s]: the initial command is drawn from them and each
new one too. 0.25 m/s is the fastest setting on 20° where Gait-v1's tuned constants walk on
speed (``agents/pretrained/ElSpiderGait-v1/coverage.md``)."""
COURSE_SCHEDULE = RandomSpeedSteps(speeds=COURSE_SPEEDS)
"""The course task's command schedule: a new command every 4 s on average (at least 1 s),
drawn from :data:`COURSE_SPEEDS` whatever the initial one."""
COURSE_EPISODE_PHASES = 48
"""Gait phases per episode (the registered time limit): about 5–12 m of the course."""


class ElSpiderCourseEnv(ElSpiderGaitV1Env):
    """``ElSpiderCourse-v0``: :class:`ElSpiderGaitV1Env` on the task where adapting pays.

    Only the defaults differ from Gait-v1; every argument of Gait-v1 is taken and may override
    them:

    | argument | default here | in Gait-v1 |
    |----------|--------------|------------|
    | ``terrain`` | ``"course"``: planar segments of ±15° drawn per episode | the plane |
    | ``speed`` | (0.1, 0.25) m/s: the initial command | 0.1 m/s |
    | ``speed_schedule`` | :data:`COURSE_SCHEDULE`: random steps within 0.1–0.25 m/s | held |
    | ``randomize`` | True: payload 0–40 kg, μ 0.6–1.0, R × 0.8–1.25, K_T × 0.9–1.1 | off |
    | ``observe_terrain`` | True: the ground ahead and under the next footholds | False |
    | ``qp_every`` | 4 (the shipped Gait-v1 policy's training setting) | 1 |

    The registered time limit is 48 phases (:data:`COURSE_EPISODE_PHASES`). The observation
    is Gait-v1's with the schedule's and the terrain's entries
    (:attr:`observation_structure`: 79 entries); none of the robot's draws is observed. The
    zero action is the paper's nominal plan at each phase's command, so rolling it out is the
    pure-QP baseline here too, and the scheduled constant of the plane task (the per-speed and
    per-slope tuned constants of Gait-v1, looked up at each phase) is the hand-made adaptive
    baseline (``evaluate.py compare --scheduled-from``, which takes Gait-v1's
    ``tuned_actions.json`` for this id).

    ## Version history
    - v0: first version.
    """

    DEFAULTS = {
        "terrain": "course",
        "speed": COURSE_SPEEDS,
        "speed_schedule": COURSE_SCHEDULE,
        "randomize": True,
        "observe_terrain": True,
        "qp_every": 4,
    }
    """The arguments whose defaults differ from Gait-v1's (the table above)."""

    def __init__(self, **kwargs):
        super().__init__(**{**self.DEFAULTS, **kwargs})
