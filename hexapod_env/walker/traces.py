"""Per-step traces of a walk: power, energy, contact forces, tracking error, solver status."""

from __future__ import annotations

import mujoco
import numpy as np

from hexapod_env.control.problem import contact_frame
from hexapod_env.model.robot import N_LEGS


class Traces:
    """Append-only per-step records, exposed as arrays.

    Attributes (as arrays after :meth:`arrays`):
        time [s], power [W], energy [J], tau (n, 18) applied by the actuators [N·m],
        planned_forces (n, 6, 3) [N] (zero on held steps),
        contact_forces (n, 6, 3) measured by MuJoCo in the world frame [N],
        tracking_error (n,) max |q_d − q| [rad], stance (n, 6), trunk (n, 3) [m],
        status (n,) names.
    """

    FIELDS = (
        "time",
        "power",
        "energy",
        "tau",
        "planned_forces",
        "contact_forces",
        "tracking_error",
        "stance",
        "trunk",
        "status",
    )

    def __init__(self):
        self._rows = {name: [] for name in self.FIELDS}
        self._wrench = np.zeros(6)

    def record(self, walker, stance, forces, status: str, tracking_error: float) -> None:
        """Append the state after one physics step of ``walker``.

        Args:
            walker: The walker, just stepped. stance: The step's stance mask (6,).
            forces: Planned contact forces of the step (6, 3) [N]. status: Controller status.
            tracking_error: max |q_d − q| [rad].
        """
        rows = self._rows
        rows["time"].append(walker.data.time)
        rows["power"].append(walker.meter.last_power)
        rows["energy"].append(walker.meter.energy)
        rows["tau"].append(walker.data.actuator_force.copy())
        rows["planned_forces"].append(np.array(forces))
        rows["contact_forces"].append(self.foot_forces(walker))
        rows["tracking_error"].append(tracking_error)
        rows["stance"].append(stance.copy())
        rows["trunk"].append(walker.data.qpos[:3].copy())
        rows["status"].append(status)

    def foot_forces(self, walker) -> np.ndarray:
        """Ground reaction force on each foot in the world frame, (6, 3) [N]."""
        m, d = walker.model, walker.data
        forces = np.zeros((N_LEGS, 3))
        feet = walker.index.foot_geom
        for i in range(d.ncon):
            con = d.contact[i]
            hits = np.flatnonzero((feet == con.geom1) | (feet == con.geom2))
            if not hits.size:
                continue
            mujoco.mj_contactForce(m, d, i, self._wrench)
            frame = con.frame.reshape(3, 3)  # rows: contact normal, tangents (world)
            f_world = frame.T @ self._wrench[:3]
            # The contact normal points from geom1 to geom2; the foot receives the force
            # that pushes it away from the ground.
            sign = 1.0 if feet[hits[0]] == con.geom2 else -1.0
            forces[hits[0]] += sign * f_world
        return forces

    def __len__(self) -> int:
        return len(self._rows["time"])

    def arrays(self) -> dict[str, np.ndarray]:
        """All traces as numpy arrays."""
        return {name: np.asarray(values) for name, values in self._rows.items()}

    def friction_ratio(self, normal, measured: bool = True) -> np.ndarray:
        """F_t/F_n per leg and step, (n, 6); NaN where the foot carries no load (< 1 N)."""
        forces = np.asarray(self._rows["contact_forces" if measured else "planned_forces"])
        local = forces @ contact_frame(normal)
        fn = local[..., 2]
        ft = np.hypot(local[..., 0], local[..., 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(fn > 1.0, ft / fn, np.nan)
