"""The walk: planner → force distribution → MuJoCo physics at 1 kHz, metering energy.

:class:`Walker` (:mod:`~hexapod_env.walker.loop`) is the loop; :mod:`~hexapod_env.walker.config`
holds its settings, state checks and result; actuation (eq. 41's PD term in MuJoCo's
actuators), plan-to-state helpers and traces sit beside it, with the fast solve step
(:mod:`~hexapod_env.walker.fast`).
"""

from hexapod_env.walker.config import WalkerConfig, WalkResult
from hexapod_env.walker.loop import SLIP_EVERY, Walker

__all__ = ["SLIP_EVERY", "WalkResult", "Walker", "WalkerConfig"]
