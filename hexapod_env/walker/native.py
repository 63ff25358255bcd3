"""The walker's compiled loop: its physics steps, energy meter and state checks in C++.

:class:`NativeLoop` runs the steps of :meth:`~hexapod_env.walker.Walker.advance` in the C++
extension ``hexapod_env.walker._native`` (``_native.cpp``): MuJoCo's ``mj_step`` (or
``mj_step1``/``mj_step2`` around a solve), eq. (12)'s meter, the fall and divergence check
and the sampled slip and tracking error, exactly as the readable Python loop
(:meth:`~hexapod_env.walker.Walker._step`, the reference) runs them. Its solve steps call back
into the walker, which answers them with the fast solve step
(:mod:`hexapod_env.walker.fast`) on the extension's own ``mjData``, whose arrays the loop
copies into the fast step's state arena after each ``mj_step1``; whatever the fast step
cannot answer (a new stance set, a refused solve) the loop hands back undone, and the walker
runs that step in Python. After an accepted fast step the walker may open a window
(``arm``): the loop then answers the solve steps of that stance mask and plan phase itself,
calling the fast step's kernel with the walker's arguments, and the walker takes its
bookkeeping of them afterwards (``window``).

The extension owns a copy of the walker's ``mjModel``, made from its MJB bytes when the walker
binds (at each reset: a change to ``walker.model`` takes effect at the next
:meth:`~hexapod_env.walker.Walker.reset`, as the environments' randomisation does it), and an
``mjData`` of its own. Each run starts from the walker's integration state
(``mj_getState``, ``mjSTATE_INTEGRATION``) and MuJoCo warning counts, and ends by handing
them back: the state before the run's last step with the controls that step applied, from
which the walker replays that one step with ``mj_step`` in its own ``MjData`` (so that every
derived quantity there is MuJoCo's own, as after the Python loop), or the state before a
step handed back. A fatal MuJoCo error in a run raises :class:`MujocoFatalError` with
MuJoCo's message, and the process lives on.

The extension is compiled against one MuJoCo release (``pyproject.toml`` pins it); importing
this module with another one loaded raises :class:`ImportError` naming both.
"""

from __future__ import annotations

import mujoco
import numpy as np

import hexapod_env.walker._native as _native
from hexapod_env.model import robot


def check_release(header: int, library: int) -> None:
    """Refuse a MuJoCo library of another release than the headers the loop was built with
    (``mjVERSION_HEADER``, ``mj_version()``: e.g. 4002000 for 4.2.0).

    Raises:
        ImportError: naming both releases and how to rebuild.
    """
    if header != library:
        raise ImportError(
            f"hexapod_env's compiled walker loop was built against MuJoCo {header} but MuJoCo "
            f"{library} is loaded: reinstall hexapod-env for this MuJoCo (pip install -e . in "
            "a checkout), or install the MuJoCo release pyproject.toml pins"
        )


check_release(_native.HEADER_VERSION, _native.library_version())

MujocoFatalError = _native.MujocoFatalError
"""A fatal MuJoCo error in a run (its message is MuJoCo's)."""
DONE, EVENT, HAND_BACK = _native.DONE, _native.EVENT, _native.HAND_BACK
"""How :meth:`NativeLoop.run` ended: every step run; the last step run stops the walk; the
step after those run was handed back undone."""
SOLVED, HELD, SOLVED_IN_PYTHON = _native.SOLVED, _native.HELD, _native.SOLVED_IN_PYTHON
"""The walker's answers to the loop at a step whose stance the loop does not know (besides
:data:`HAND_BACK`): a fast solve step; a held step; a step the walker solved itself."""
STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""The part of MjData a run takes from the walker and gives back."""


def model_bytes(model: mujoco.MjModel) -> np.ndarray:
    """The model's MJB bytes (``mj_saveModel``), as a uint8 array."""
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer


class NativeLoop:
    """The compiled loop of one walker, and the buffers a run exchanges with it.

    Args:
        walker: The walker (its model, meter, checks' thresholds, block arrays and fast
            solve step's state arena).
    """

    def __init__(self, walker):
        power = walker.meter.model
        self.loop = _native.NativeLoop(
            model_bytes(walker.model),
            int(walker.index.trunk_body),
            [int(s) for s in walker.index.foot_site],
            np.array(walker.normal, dtype=float),
            float(walker.config.fall_height),
            float(walker._cos_tilt),
            np.array(walker.ground, dtype=float).reshape(-1, 2),
            *(
                np.array(np.broadcast_to(v, robot.N_JOINTS), dtype=float)
                for v in (power.c, power.r, power.regen)
            ),
            walker._controls,
            walker._q_refs,
            walker._fast.state.buffer,
            walker._fast.state.layout,
        )
        self.state = np.zeros(self.loop.state_size)
        self.warnings = np.zeros((mujoco.mjtWarning.mjNWARNING.value, 2), dtype=np.int32)
        self.block = np.zeros(3, dtype=np.int64)
        self.steps = np.zeros(1, dtype=np.int64)
        self.counts = np.array([0, 0, -1], dtype=np.int64)
        """The solved and held steps the loop ran and counted, and which came first (-1:
        neither), since the walker last took them into its counts (:meth:`flush_counts`)."""
        self.reply = np.zeros(4, dtype=np.int64)
        """The walker's reply to the loop's question (``_native.cpp``'s ``run``)."""
        self.outcome = np.full(4, -1, dtype=np.int64)
        """How the last run ended, as :meth:`run` returns it (first item -1: it raised)."""
        self.samples = np.zeros(2)
        self.stance = np.ones(robot.N_LEGS, dtype=bool)
        """The stance mask of the block the run continues (the slip samples read it)."""
        self.ctrl = self.loop.ctrl()
        """The loop's actuator controls (18,) (a view of its mjData)."""

    def flush_counts(self, status_counts: dict[str, int]) -> None:
        """Add the steps the loop counted to ``status_counts``, in the order they came first
        (as the Python loop adds them), and empty :attr:`counts`."""
        solved, held, first = (int(c) for c in self.counts)
        for name, n in (
            (("held", held), ("solved", solved))
            if first == 1
            else (
                ("solved", solved),
                ("held", held),
            )
        ):
            if n:
                status_counts[name] = status_counts.get(name, 0) + n
        self.counts[:] = (0, 0, -1)

    def take(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Read the walker's integration state and warning counts into :attr:`state`."""
        mujoco.mj_getState(model, data, self.state, STATE)
        self.warnings[:, 0] = data.warning.lastinfo
        self.warnings[:, 1] = data.warning.number

    def give(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write :attr:`state` and the warning counts back into the walker's MjData."""
        mujoco.mj_setState(model, data, self.state, STATE)
        data.warning.lastinfo[:] = self.warnings[:, 0]
        data.warning.number[:] = self.warnings[:, 1]

    def run(
        self, n: int, meter: np.ndarray, anchors: np.ndarray, dt: float, slip_every: int, solve
    ) -> tuple:
        """Up to ``n`` steps from :attr:`state` (see ``_native.cpp``'s ``run``)."""
        return self.loop.run(
            n,
            self.state,
            self.warnings,
            self.block,
            self.steps,
            meter,
            self.counts,
            self.reply,
            self.samples,
            self.stance,
            anchors,
            dt,
            slip_every,
            solve,
            self.outcome,
        )


__all__ = [
    "DONE",
    "EVENT",
    "HAND_BACK",
    "MujocoFatalError",
    "NativeLoop",
    "check_release",
    "model_bytes",
]
