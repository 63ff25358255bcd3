"""The walker's fast solve step: plan sample to actuator controls in one compiled call.

Most solve steps of a walk keep the previous step's optimal active set. For them the chain
plan sample → eq. (41)'s target → J_c → the warm force distribution → eq. (41)'s output →
the block's controls is a fixed sequence of the layers' own kernels
(:func:`~hexapod_env.planner.sampling.plain_sample` for a plain plan,
:func:`~hexapod_env.planner.sampling.modulated_sample` for one under a modulator's trunk
offsets and clock rate (the body env's),
:func:`~hexapod_env.walker.plan_state._target_acceleration`,
:func:`~hexapod_env.dynamics.foot_jacobians`,
:func:`~hexapod_env.control.qp_controller.warm_distribution`,
:func:`~hexapod_env.control.base.eq41_output`,
:func:`~hexapod_env.walker.actuation.reference_controls`), which :func:`solve_kernel` runs
back to back. The kernel calls no MuJoCo function: it reads the state after ``mj_step1``
from an arena (:data:`STATE_ROWS`, with ``mj_fullM``'s dense mass matrix), which the compiled
loop (:mod:`hexapod_env.walker.native`) writes in C++ from its own ``mjData``, and which
:meth:`FastSolve.solve` writes from the walker's MjData in the Python loop
(:meth:`~hexapod_env.walker.Walker.step`: ``mj_step1``, this step, ``mj_step2``).

Whatever the kernel cannot finish (a new stance set, a guess that fails the KKT check, a
non-finite input or output, a swing torque over its limit) it refuses before touching the
actuators, and the walker runs the readable reference solve for that step instead
(:meth:`~hexapod_env.walker.Walker._solve`), which reaches the same kernels through the
layers' Python APIs: an accepted fast step is bit-identical to it (``tests/walker``).

The kernel's arrays reach it as a few *arenas*, each one buffer with a table of named offsets
(:class:`~hexapod_env.jit.Arena`): the state after ``mj_step1`` (copies of MjData's arrays and
MuJoCo's dense mass matrix, written by the compiled loop in C++, or here from the walker's
MjData), one per walk (gains, the block's controls, the plan buffers), one per stance set
(copies of the controller's warm-step statics) and the phase's own
(:attr:`~hexapod_env.planner.kernel.PhaseKernel.packed`): few arrays, so that the call's
argument checks stay short.
"""

from __future__ import annotations

import functools
import time

import mujoco
import numpy as np

from hexapod_env.control.base import _finite, eq41_output
from hexapod_env.control.energy_qp import _energy_objective
from hexapod_env.control.fast import WarmStart
from hexapod_env.control.problem import contact_frames, stance_layout
from hexapod_env.control.qp_controller import DYNAMICS_TOL, OBJECTIVE_ENERGY, warm_distribution
from hexapod_env.dynamics import MujocoDynamics, foot_jacobians, jacobian_inputs
from hexapod_env.jit import Arena, kernel, matrix, vector
from hexapod_env.model import robot
from hexapod_env.planner.kernel import phase_arrays, phase_views, plain_phase
from hexapod_env.planner.offsets import MODULATION_SIZE, modulation
from hexapod_env.planner.sampling import modulated_sample, plain_sample
from hexapod_env.planner.validation import sample_within_limits
from hexapod_env.walker.actuation import reference_controls
from hexapod_env.walker.plan_state import _target_acceleration, stance_indices

IDENTITY = modulation()
"""The modulation of a sample without trunk offset or time scaling."""
ACCEPTED, REFUSED = 0, 1
"""Codes of :func:`solve_kernel`."""


STATE_ROWS = ("qpos", "qvel", "qfrc_bias", "cdof", "subtree_com", "site_xpos", "trunk_xmat")
STATE_ROWS += ("M",)
"""The state arena's arrays (:class:`FastSolve`): copies of MjData's after ``mj_step1``
(the trunk's ``xmat`` alone) and MuJoCo's dense mass matrix, in the order of its table."""
WALK_ROWS = ("qdd", "frames", "kp", "kd", "tau_limit", "controls", "q_refs", "joints")
WALK_ROWS += ("vectors", "tau", "forces", "scalars", "modulation", "targets", "ik")
WALK_ROWS += ("body_rotation",)
"""The walk arena's arrays (:class:`FastSolve`), in the order of its table."""
STANCE_ROWS = ("Jc", "problem", "friction", "H", "f", "C", "lower", "upper", "power_c")
STANCE_ROWS += ("power_r", "power_regen", "scalars", "x", "tau_opt", "world", "rot")
"""A stance set's float arena (:class:`StanceEntry`), in the order of its table."""
STANCE_INT_ROWS = ("sites", "legs", "flat_index", "sj", "starts", "chains", "roots", "counts")
"""A stance set's int arena, in the order of its table."""
X_QPOS, X_QVEL, X_BIAS, X_CDOF, X_SUBTREE_COM, X_SITE_XPOS, X_TRUNK_XMAT, X_M = range(8)
W_QDD, W_FRAMES, W_KP, W_KD, W_LIMIT, W_CONTROLS, W_QREFS, W_JOINTS = range(8)
W_VECTORS, W_TAU, W_FORCES, W_SCALARS, W_MODULATION, W_TARGETS, W_IK, W_BODY_ROT = range(
    8, len(WALK_ROWS)
)
GIVEN, PLAIN, MODULATED = 0, 1, 2
"""How :func:`solve_kernel` gets its plan sample: written by the caller, a plain phase's
(:func:`plain_sample`) or a phase's under the walk arena's modulation
(:func:`modulated_sample`)."""
S_JC, S_PROBLEM, S_FRICTION, S_H, S_F, S_C, S_LOWER, S_UPPER = range(8)
S_POWER_C, S_POWER_R, S_POWER_REGEN, S_SCALARS, S_X, S_TAU_OPT, S_WORLD, S_ROT = range(
    8, len(STANCE_ROWS)
)
I_SITES, I_LEGS, I_FLAT, I_SJ, I_STARTS, I_CHAINS, I_ROOTS, I_COUNTS = range(len(STANCE_INT_ROWS))


@kernel
def solve_kernel(sampling, tau, phase, state, walk, stance, warm):
    """One warm solve step after ``mj_step1`` and ``mj_fullM``: the block's controls
    written and the first of them in ``ctrl``, or a refusal with the actuators untouched.

    Args:
        sampling, tau, phase: How the plan sample reaches the walk arena's plan buffers
            (:data:`GIVEN`: the caller wrote it; :data:`PLAIN`: :func:`plain_sample` of the
            phase at its local time ``tau`` [s]; :data:`MODULATED`: :func:`modulated_sample`
            there under the arena's modulation, refused where a target is out of reach or off
            a joint limit); ``phase``: the phase packed
            (:attr:`~hexapod_env.planner.kernel.PhaseKernel.packed`).
        state: ``(buffer, layout, ctrl)``: the state arena (:data:`STATE_ROWS`, written after
            ``mj_step1``) and MjData's ``ctrl``, written on acceptance.
        walk: ``(buffer, layout)`` of the walk arena.
        stance: ``(buffer, layout, ints, int_layout)`` of the stance set's arenas.
        warm: ``(side, new_side, objective, measured)``: the guessed active set, the buffer
            for the new one, how the objective changes (:data:`OBJECTIVE_ENERGY`: eq. (13)'s
            terms of ω, else constant) and whether ω is the measured joint velocity (else q̇_d).

    Returns:
        (code, predicted power [W]): :data:`ACCEPTED` or :data:`REFUSED`.
    """
    xb, xl, ctrl = state
    qpos, qvel, h = vector(xb, xl, X_QPOS), vector(xb, xl, X_QVEL), vector(xb, xl, X_BIAS)
    cdof, subtree_com = matrix(xb, xl, X_CDOF), matrix(xb, xl, X_SUBTREE_COM)
    site_xpos, xmat = matrix(xb, xl, X_SITE_XPOS), vector(xb, xl, X_TRUNK_XMAT)
    M = matrix(xb, xl, X_M)
    wb, wl = walk
    sb, sl, si, sil = stance
    side, new_side, objective, measured = warm
    joints, vectors = matrix(wb, wl, W_JOINTS), matrix(wb, wl, W_VECTORS)
    if sampling == PLAIN:
        arrays = phase_views(phase[0], phase[1], phase[2])
        plain_sample(tau, arrays[0], arrays[5], arrays[6], arrays[8], joints, vectors)
    elif sampling == MODULATED:
        modulation, ik = vector(wb, wl, W_MODULATION), matrix(wb, wl, W_IK)
        targets, rotation = matrix(wb, wl, W_TARGETS), matrix(wb, wl, W_BODY_ROT)
        arrays = phase_views(phase[0], phase[1], phase[2])
        modulated_sample(arrays, tau, modulation, targets, ik, joints, vectors, rotation)
        if not sample_within_limits(ik.reshape(-1)):
            return REFUSED, 0.0
    q, qd, qdd_joints = joints[0], joints[1], joints[2]
    qdd, scalars = vector(wb, wl, W_QDD), vector(wb, wl, W_SCALARS)
    _target_acceleration(vectors[2], vectors[4], qdd_joints, xmat, qdd)
    Jc = matrix(sb, sl, S_JC)
    sites, legs = vector(si, sil, I_SITES), vector(si, sil, I_LEGS)
    chains, roots = matrix(si, sil, I_CHAINS), vector(si, sil, I_ROOTS)
    foot_jacobians(cdof, subtree_com, site_xpos, sites, legs, chains, roots, Jc)
    finite = _finite(q) and _finite(qd) and _finite(qdd) and _finite(qpos) and _finite(qvel)
    if not (finite and _finite(M) and _finite(h) and _finite(Jc)):
        return REFUSED, 0.0
    sj, f = vector(si, sil, I_SJ), vector(sb, sl, S_F)
    power_c, power_r = vector(sb, sl, S_POWER_C), vector(sb, sl, S_POWER_R)
    power_regen = vector(sb, sl, S_POWER_REGEN)
    joint_q, joint_qd = qpos[7:], qvel[6:]
    omega = joint_qd if measured else qd
    if objective == OBJECTIVE_ENERGY:
        _energy_objective(power_c, power_regen, omega, sj, f)
    s = vector(sb, sl, S_SCALARS)
    H, C = matrix(sb, sl, S_H), matrix(sb, sl, S_C)
    qp = (H, f, C, vector(sb, sl, S_LOWER), vector(sb, sl, S_UPPER), int(s[0]))
    limit = vector(wb, wl, W_LIMIT)
    static = (
        sj,
        vector(sb, sl, S_PROBLEM),
        matrix(sb, sl, S_FRICTION),
        s[1],
        limit,
        qp,
        (s[2], s[3]),
        (power_c, power_r, power_regen),
        vector(si, sil, I_STARTS),
    )
    tau_opt, world = vector(sb, sl, S_TAU_OPT), vector(sb, sl, S_WORLD)
    out = (vector(sb, sl, S_X), new_side, tau_opt, world, vector(si, sil, I_COUNTS))
    # Each stance foot's contact frame, gathered from the legs' frames (one per leg).
    k = legs.shape[0]
    frames, rot = matrix(wb, wl, W_FRAMES), matrix(sb, sl, S_ROT)
    for i in range(k):
        for a in range(3):
            for c in range(3):
                rot[3 * i + a, c] = frames[3 * legs[i] + a, c]
    code, residual, predicted = warm_distribution(
        (M, h, Jc), qdd, rot.reshape((k, 3, 3)), static, side, omega, out
    )
    if code != 0 or not residual <= scalars[1]:
        return REFUSED, 0.0
    kp, kd = vector(wb, wl, W_KP), vector(wb, wl, W_KD)
    tau_out, forces = vector(wb, wl, W_TAU), matrix(wb, wl, W_FORCES)
    forces[:] = 0.0
    flat = vector(si, sil, I_FLAT)
    if eq41_output(tau_opt, world, flat, kp, kd, q, joint_q, qd, joint_qd, limit, tau_out, forces):
        return REFUSED, 0.0
    controls, q_refs = matrix(wb, wl, W_CONTROLS), matrix(wb, wl, W_QREFS)
    if not reference_controls(tau_opt, kp, kd, q, qd, qdd_joints, scalars[0], controls, q_refs):
        return REFUSED, 0.0
    for j in range(ctrl.shape[0]):
        ctrl[j] = controls[0, j]
    return ACCEPTED, predicted


def _no_phase() -> tuple:
    """Stand-in packed phase for :data:`GIVEN` samples (the types of
    :attr:`~hexapod_env.planner.kernel.PhaseKernel.packed`, never read)."""
    return np.zeros(1), np.zeros((1, 3), dtype=np.int64), np.zeros(1, dtype=np.bool_)


class StanceEntry:
    """The fast step's arrays for one stance set: copies of the controller's warm-step
    statics (:meth:`~hexapod_env.control.fast.WarmStart.call`) and the step's outputs, in two
    arenas, and the pair of buffers the new active set alternates between.

    Args:
        legs: Stance legs (indices). call: The controller's warm call for them.
        dynamics: The MuJoCo dynamics backend (foot sites, chains, tree roots).
    """

    def __init__(self, legs: tuple[int, ...], call, dynamics: MujocoDynamics):
        sj, problem, friction, normal_min, _, qp, tols, power, starts = call.static
        H, f, C, lower, upper, n_eq = qp
        self.key, self.qp = call.key, call.qp
        nv = dynamics.model.nv
        floats = Arena(
            {
                "Jc": (3 * len(legs), nv),
                "problem": problem.shape,
                "friction": friction.shape,
                "H": H.shape,
                "f": f.shape,
                "C": C.shape,
                "lower": lower.shape,
                "upper": upper.shape,
                "power_c": power[0].shape,
                "power_r": power[1].shape,
                "power_regen": power[2].shape,
                "scalars": (4,),
                "x": (qp[0].shape[0],),
                "tau_opt": (robot.N_JOINTS,),
                "world": (3 * len(legs),),
                "rot": (3 * len(legs), 3),
            },
            STANCE_ROWS,
        )
        for name, value in (("friction", friction), ("H", H), ("f", f), ("C", C)):
            floats[name][:] = value
        floats["lower"][:], floats["upper"][:] = lower, upper
        for name, value in zip(("power_c", "power_r", "power_regen"), power, strict=True):
            floats[name][:] = value
        floats["scalars"][:] = (n_eq, normal_min, *tols)
        sites, leg_array, chains, roots = jacobian_inputs(dynamics, legs)
        columns = (
            ("sites", sites),
            ("legs", leg_array),
            ("flat_index", stance_layout(legs)),
            ("sj", sj),
            ("starts", starts),
            ("chains", chains),
            ("roots", roots),
            ("counts", np.zeros(len(call.qp.row_kinds), dtype=np.int64)),
        )
        shapes = {name: value.shape for name, value in columns}
        ints = Arena(shapes, STANCE_INT_ROWS, dtype=np.int64)
        for name, value in columns:
            ints[name][:] = value
        self.floats, self.ints = floats, ints
        self.arenas = (floats.buffer, floats.layout, ints.buffer, ints.layout)
        self.sides = (np.empty_like(call.side), np.empty_like(call.side))

    def new_side(self, side: np.ndarray) -> np.ndarray:
        """The buffer for the next active set: whichever of the pair ``side`` is not."""
        first, second = self.sides
        return second if side is first else first


class FastSolve:
    """:func:`solve_kernel` for one walker: its walk arena, built once per reset, and an
    entry per stance set (:class:`StanceEntry`).

    Available (:meth:`available`) for the QP controllers on the DAQP backend with MuJoCo's
    dynamics and an objective the kernel can write
    (:meth:`~hexapod_env.control.fast.WarmStart.available`); the controller is reached only
    through its :class:`~hexapod_env.control.fast.WarmStart`.

    Args:
        walker: The walker (its model, data, controller, dynamics, planner).
    """

    def __init__(self, walker):
        self.walker = walker
        ctrl, model = walker.controller, walker.model
        self.warm = WarmStart(ctrl)
        """The controller's door for this step (:class:`~hexapod_env.control.fast.WarmStart`)."""
        self._guess, self._accept = self.warm.guess, self.warm.accept  # once per solve step
        n, nv = walker.config.qp_every, model.nv
        self.arena = Arena(
            {
                "qdd": (nv,),
                "frames": (3 * robot.N_LEGS, 3),
                "kp": (robot.N_JOINTS,),
                "kd": (robot.N_JOINTS,),
                "tau_limit": (robot.N_JOINTS,),
                "controls": (n, robot.N_JOINTS),
                "q_refs": (n, robot.N_JOINTS),
                "joints": (3, robot.N_JOINTS),
                "vectors": (17, 3),
                "tau": (robot.N_JOINTS,),
                "forces": (robot.N_LEGS, 3),
                "scalars": (2,),
                "modulation": (MODULATION_SIZE,),
                "targets": (robot.N_LEGS, 9),
                "ik": (robot.N_LEGS, 10),
                "body_rotation": (3, 3),
            },
            WALK_ROWS,
        )
        a = self.arena
        self.set_normals(walker.foot_normals)
        a["kp"][:], a["kd"][:] = ctrl.gains.kp, ctrl.gains.kd
        a["tau_limit"][:] = ctrl.tau_limit
        a["scalars"][:] = (walker.dt, DYNAMICS_TOL**2)
        d = walker.data
        sources = (d.qpos, d.qvel, d.qfrc_bias, d.cdof, d.subtree_com, d.site_xpos)
        sources += (d.xmat[walker.index.trunk_body],)
        self.state = Arena(
            {name: v.shape for name, v in zip(STATE_ROWS[:-1], sources, strict=True)}
            | {"M": (nv, nv)},
            STATE_ROWS,
        )
        """The state arena the kernel reads (:data:`STATE_ROWS`), written after ``mj_step1``:
        here from the walker's own MjData, or by the compiled loop from its own (:meth:`use`)."""
        self._copies = tuple(zip((self.state[n] for n in STATE_ROWS[:-1]), sources, strict=True))
        self._full_m = functools.partial(mujoco.mj_fullM, model, d, self.state["M"])
        self._own_ctrl = d.ctrl
        self._take = True  # whether _run copies the walker's MjData into the state arena
        self._state = (self.state.buffer, self.state.layout, d.ctrl)
        self._walk = (a.buffer, a.layout)
        self._tau = a["tau"]
        self._no_phase = _no_phase()
        self._entries: dict[tuple[int, ...], StanceEntry] = {}
        self._mask, self._entry = None, None  # the stance mask of the last solve, its entry
        self._phase = (None, 0.0, 0.0, False)  # the last phase met (:meth:`_plain_phase`)
        self._modulated = (None, 0.0, 0.0)  # the last phase sampled under a modulation
        self._sampled = None  # (sampling, packed phase, its start, end) of the last sample
        self.tau_kept = np.zeros(robot.N_JOINTS)
        """The applied torque [N·m] of the last step the compiled loop's window accepted."""
        self.modulation_kept = np.zeros(MODULATION_SIZE)
        """The modulation of that step, under a modulator (the window writes it)."""
        self.scratch = np.zeros(MODULATION_SIZE)
        """A modulation the window's stance tests write (never read)."""
        self._objective = (self.warm.objective, self.warm.measured)
        self.last = None
        """(entry, predicted power [W], solve time [s]) of the last accepted step."""

    def use(self, ctrl: np.ndarray | None = None) -> None:
        """Solve on the compiled loop's mjData (:class:`~hexapod_env.walker.native.NativeLoop`):
        the loop writes :attr:`state` after each ``mj_step1``, and an accepted step writes
        the loop's ``ctrl`` (18,); None: the walker's own MjData, copied into :attr:`state`
        at each solve."""
        self._take = ctrl is None
        target = self._own_ctrl if ctrl is None else ctrl
        self._state = (self.state.buffer, self.state.layout, target)

    def set_normals(self, normals: np.ndarray) -> None:
        """Write each leg's contact frame for the ground normals ``normals`` (6, 3) under the
        feet, one row per leg (as :func:`~hexapod_env.control.problem.contact_frames`)."""
        frames = self.arena["frames"].reshape(robot.N_LEGS, 3, 3)
        frames[:] = contact_frames(normals, tuple(range(robot.N_LEGS)))

    @staticmethod
    def available(walker) -> bool:
        """Whether the walker's controller and dynamics have the fast solve step."""
        return WarmStart.available(walker.controller) and isinstance(
            walker.dynamics, MujocoDynamics
        )

    @property
    def controls(self) -> np.ndarray:
        """The block's controls (qp_every, 18), shared with the walker."""
        return self.arena["controls"]

    @property
    def q_refs(self) -> np.ndarray:
        """The block's position references (qp_every, 18), shared with the walker."""
        return self.arena["q_refs"]

    def solve(self, t: float, stance: np.ndarray, plan=None) -> bool:
        """The solve step at time ``t`` [s] for the plan's stance mask ``stance`` (6,), after
        ``mj_step1``: :func:`solve_kernel` on the state arena (:meth:`use`); returns whether it
        was accepted (else nothing was written to the actuators: solve from Python).

        Args:
            plan: The plan sample at ``t`` (a modulated plan's); None samples the planner's
                own phase in the kernel, or refuses where that phase is not plain.
        """
        entry, side = self._warm(stance)
        if side is None:
            return False
        if plan is None:
            phase = self._phase
            if not phase[1] <= t < phase[2]:  # another phase: as the planner compares
                phase = self._phase = self._plain_phase(t)
            if phase[0] is None:
                return False
            sampling = PLAIN
            if phase[3]:  # a tilting phase or a separate height law: the general sample
                self.arena["modulation"][:] = IDENTITY
                sampling = MODULATED
            self._sampled = (sampling, phase[0], phase[1], phase[2])
            return self._run(sampling, t - phase[1], phase[0], entry, side)
        self._sampled = None
        self._write_plan(plan)
        return self._run(GIVEN, 0.0, self._no_phase, entry, side)

    @property
    def modulation(self) -> np.ndarray:
        """The modulation (11,) of :meth:`solve_modulated`'s sample, written by the caller
        (:func:`~hexapod_env.planner.offsets.modulation`)."""
        return self.arena["modulation"]

    def solve_modulated(self, tau: float, stance: np.ndarray) -> bool:
        """:meth:`solve` with the plan sampled in the kernel at planner time ``tau`` [s]
        under :attr:`modulation` (any phase, :func:`modulated_sample`); refused also where a
        target is out of reach or off a joint limit (the reference then raises)."""
        entry, side = self._warm(stance)
        if side is None:
            return False
        phase = self._modulated
        if not phase[1] <= tau < phase[2]:
            arrays = phase_arrays(self.walker.planner, tau)
            phase = self._modulated = (None, tau, tau) if arrays is None else arrays[:3]
        if phase[0] is None:
            self._sampled = None
            return False
        self._sampled = (MODULATED, phase[0], phase[1], phase[2])
        return self._run(MODULATED, tau - phase[1], phase[0], entry, side)

    def _run(self, sampling: int, tau: float, phase: tuple, entry, side) -> bool:
        """:func:`solve_kernel` on the state arena (written from the walker's MjData first,
        unless the compiled loop wrote it); whether it was accepted."""
        new_side = entry.new_side(side)
        begin = time.perf_counter()
        if self._take:
            for view, source in self._copies:
                view[...] = source
            self._full_m()
        code, predicted = solve_kernel(
            sampling,
            tau,
            phase,
            self._state,
            self._walk,
            entry.arenas,
            (side, new_side, *self._objective),
        )
        if code != ACCEPTED:
            return False
        self._accept(entry.key, new_side, self._tau.copy())
        self.last = (entry, predicted, time.perf_counter() - begin)
        return True

    def window(self) -> tuple | None:
        """What the compiled loop needs to run this step's next solves itself, right after
        an accepted :meth:`solve` of the planner's own phase (``_native.cpp``'s ``arm``):
        ``(kernel, args, warm, side, tau, phase span)``: :func:`solve_kernel`; its arguments
        but ``tau`` and the warm ones; the warm arguments guessing the first and the second
        of the stance set's pair of active-set buffers; which one the guess is now; the
        kernel's applied torque (18,); the phase's (start, end) [s] of planner time. The
        same after :meth:`solve_modulated`, whose caller writes :attr:`modulation` before
        each kernel call. None after a step of a given plan, or where the guess is not one
        of the pair."""
        if self._sampled is None or self.last is None:
            return None
        entry = self.last[0]
        first, second = entry.sides
        guess = self._guess(entry.key)
        if guess is not first and guess is not second:
            return None
        sampling, packed, start, end = self._sampled
        warm = ((first, second, *self._objective), (second, first, *self._objective))
        args = (sampling, packed, self._state, self._walk, entry.arenas)
        span = np.array((start, end), dtype=float)
        return solve_kernel, args, warm, int(guess is second), self._tau, span

    def take_window(self, side: int, steps: int, predicted: float, seconds: float) -> None:
        """Record the last of ``steps`` solves the compiled loop's window accepted, on the
        entry of the last step here: its new active set (``side``: the first or the second
        of the pair), :attr:`tau_kept`, its predicted power [W] and wall time [s]."""
        entry = self.last[0]
        self._accept(entry.key, entry.sides[side], self.tau_kept.copy(), steps)
        self.last = (entry, predicted, seconds)

    def replan(self) -> None:
        """Forget the phases last met (the plan may have changed)."""
        self._phase, self._modulated = (None, 0.0, 0.0, False), (None, 0.0, 0.0)

    def output(self):
        """The :class:`~hexapod_env.control.base.ControlOutput` of the last accepted step
        (copies), with its info."""
        entry, predicted, solve_time = self.last
        a = self.arena
        return self.warm.output(
            entry.qp,
            predicted,
            entry.ints["counts"],
            a["tau"].copy(),
            entry.floats["tau_opt"].copy(),
            a["forces"].copy(),
            solve_time,
        )

    def _plain_phase(self, t: float) -> tuple:
        """``(sampling arguments or None, start [s], end [s], general)`` of the planner's
        phase at time ``t`` [s] (:func:`~hexapod_env.planner.kernel.plain_phase`, or where
        that phase is not plain, :func:`~hexapod_env.planner.kernel.phase_arrays`, sampled
        under the identity modulation as the planner samples it: ``general`` True);
        arguments None once the plan has ended (the range then covers ``t`` only)."""
        planner = self.walker.planner
        phase = plain_phase(planner, t)
        if phase is not None:
            return phase[0], phase[1], phase[2], False
        phase = phase_arrays(planner, t)
        if phase is None:
            return None, t, t, False
        return phase[0], phase[1], phase[2], True

    def _write_plan(self, plan) -> None:
        """A plan sample's targets into the plan buffers (the kernel reads them there)."""
        joints, vectors = self.arena["joints"], self.arena["vectors"]
        joints[0], joints[1], joints[2] = plan.q, plan.qd, plan.qdd
        vectors[2], vectors[4] = plan.body_acceleration, plan.body_angular_acceleration

    def _warm(self, stance: np.ndarray) -> tuple:
        """The stance set's entry and the warm QP's side data, or (entry, None) where the
        fast step cannot solve this step (a new stance set, or no warm start to step from)."""
        entry = self._entry if stance is self._mask else self._find(stance)
        if entry is None:
            return None, None
        return entry, self._guess(entry.key)

    def _find(self, stance: np.ndarray) -> StanceEntry | None:
        """The entry of a stance mask, made once the controller's warm step has statics for
        it (its H is constant by then: :meth:`~hexapod_env.control.fast.WarmStart.call`
        answers only after a solve of the set); None before."""
        legs = stance_indices(stance)
        entry = self._entries.get(legs)
        if entry is None:
            call = self.warm.call(legs)
            if call is None:
                return None
            entry = self._entries[legs] = StanceEntry(legs, call, self.walker.dynamics)
        self._mask, self._entry = stance, entry
        return entry


__all__ = ["ACCEPTED", "REFUSED", "FastSolve", "StanceEntry", "solve_kernel"]
