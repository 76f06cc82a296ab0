"""Fixed-step simulation of the arm under computed-torque control.

Control runs at ``1/dt`` (1 kHz by default) with a zero-order hold: at each step the controller
computes the torque from the measured state, and the plant's forward dynamics are integrated over
the step by classical RK4 with that torque held. 1 kHz is the rate the paper's PUMA-class
controllers use; with ``Kp = 400 s⁻²`` the closed loop's fastest pole (about 20 rad/s, and the
null-space servo's 20 s⁻¹) is far below the integrator's stability limit. Measured on the
default task with the analytic self-motion (α = 75): halving ``dt`` changes the mean torques by
at most 0.05 % (τ3; τ1 0.01 %) and min h by 0.02 %; the micrometre-level tracking error is the
zero-order hold's and halves with ``dt`` (``test_halving_the_step_changes_the_analytic_run_little``,
run with ``-m slow``). Without self-motion the torque spike at the singular
point depends on ``dt`` (it is an ill-conditioned event), its occurrence does not.
``tests/test_simulate.py`` checks RK4's fourth-order convergence and energy conservation.

The plant (``plant``) and the controller's model (``controller.model``) are separate
:class:`~redundant_env.params.PumaParams`, so model mismatch is one argument away.

A run stops early, with the reason in :attr:`SimulationRecord.status`, when the state becomes
non-finite (``"non-finite state"``) or leaves the joint limits of the plant
(``"joint limit"``); the record then holds only the samples before that step, never a NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .control import ComputedTorqueController
from .dynamics import forward_dynamics
from .kinematics import KinematicState, as_joint_array, kinematic_state
from .params import PumaParams
from .task import CircleTask

__all__ = ["SelfMotion", "SimulationRecord", "rk4_step", "simulate", "summarize"]

Array = NDArray[np.float64]

#: ``self_motion(t, q, qd, state) -> s``: the null-space speed (rad/s) at time t (s), given the
#: measured state and the controller's kinematic state for it; ``None`` for the pure law 6a.
SelfMotion = Callable[[float, Array, Array, KinematicState], float]


def rk4_step(q: Array, qd: Array, tau: Array, dt: float, params: PumaParams) -> tuple[Array, Array]:
    """One classical RK4 step of ``q̈ = FD(q, q̇, tau)`` with ``tau`` held (batched)."""

    def f(qq: Array, vv: Array) -> Array:
        return forward_dynamics(qq, vv, tau, params)

    a1 = f(q, qd)
    q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
    a2 = f(q2, v2)
    q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
    a3 = f(q3, v3)
    q4, v4 = q + dt * v3, qd + dt * a3
    a4 = f(q4, v4)
    q_next = q + dt / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
    qd_next = qd + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, qd_next


@dataclass
class SimulationRecord:
    """Samples of one run, one per control step ``k`` at ``t[k] = k dt`` (state before the step,
    torque applied during it). Units: s, rad, rad/s, N·m, m, m², rad/s.
    """

    t: Array  #: (N,)
    q: Array  #: (N, 3)
    qd: Array  #: (N, 3)
    tau: Array  #: (N, 3) applied (saturated) torque
    tau_cmd: Array  #: (N, 3) commanded torque before saturation
    x: Array  #: (N, 2) tool position
    x_d: Array  #: (N, 2) desired position
    h: Array  #: (N,) manipulability
    self_motion: Array  #: (N,) null-space speed s (0 where the pure law 6a ran)
    status: str  #: "completed", "non-finite state" or "joint limit"
    dt: float

    @property
    def error(self) -> Array:
        """Tracking error ``x_d - x``, (N, 2), m."""
        return self.x_d - self.x

    @property
    def saturated(self) -> Array:
        """(N, 3) bool: the command exceeded the torque limit."""
        return self.tau != self.tau_cmd


def simulate(
    task: CircleTask,
    q0: Array,
    qd0: Array,
    duration: float,
    controller: ComputedTorqueController | None = None,
    self_motion: SelfMotion | None = None,
    plant: PumaParams | None = None,
    dt: float = 1e-3,
) -> SimulationRecord:
    """Run the controller on the plant along ``task`` for ``duration`` s from ``(q0, qd0)``."""
    ctrl = ComputedTorqueController() if controller is None else controller
    plant = ctrl.model if plant is None else plant
    if not (math.isfinite(dt) and 0.0 < dt <= 0.1):
        raise ValueError(f"dt must be in (0, 0.1] s, got {dt!r}")
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration!r}")
    q = as_joint_array(q0, "q0").astype(float).copy()
    qd = as_joint_array(qd0, "qd0").astype(float).copy()
    if q.shape != (3,) or qd.shape != (3,):
        raise ValueError("q0 and qd0 must have shape (3,)")
    n = round(duration / dt)
    t = np.arange(n, dtype=np.float64) * dt
    xd_all = task.desired(t)
    rec = {k: np.zeros((n, 3)) for k in ("q", "qd", "tau", "tau_cmd")}
    rec_x = np.zeros((n, 2))
    rec_h = np.zeros(n)
    rec_s = np.zeros(n)
    lims = None if plant.joint_limits is None else np.array(plant.joint_limits)
    if lims is not None and np.any((q < lims[:, 0]) | (q > lims[:, 1])):
        raise ValueError(f"q0 = {q} is outside the plant's joint limits {plant.joint_limits}")
    status = "completed"
    k = 0
    for k in range(n):
        x_d, xd_d, xdd_d = xd_all[0][k], xd_all[1][k], xd_all[2][k]
        s = None
        if self_motion is not None:
            state = kinematic_state(q, qd, ctrl.model)
            s = float(self_motion(float(t[k]), q, qd, state))
            out = ctrl.command(q, qd, x_d, xd_d, xdd_d, s, state=state)
        else:
            out = ctrl.command(q, qd, x_d, xd_d, xdd_d)
        if not np.all(np.isfinite(out.tau_cmd)):
            status = "non-finite state"
            break
        rec["q"][k], rec["qd"][k], rec["tau"][k], rec["tau_cmd"][k] = q, qd, out.tau, out.tau_cmd
        rec_x[k] = out.state.x
        rec_h[k] = out.state.h
        rec_s[k] = 0.0 if s is None else s
        q_new, qd_new = rk4_step(q, qd, out.tau, dt, plant)
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
            status = "non-finite state"
            k += 1
            break
        q, qd = q_new, qd_new
        if lims is not None and np.any((q < lims[:, 0]) | (q > lims[:, 1])):
            status = "joint limit"
            k += 1
            break
    else:
        k = n
    m = k
    return SimulationRecord(
        t=t[:m],
        q=rec["q"][:m],
        qd=rec["qd"][:m],
        tau=rec["tau"][:m],
        tau_cmd=rec["tau_cmd"][:m],
        x=rec_x[:m],
        x_d=xd_all[0][:m],
        h=rec_h[:m],
        self_motion=rec_s[:m],
        status=status,
        dt=dt,
    )


def summarize(record: SimulationRecord, h_max: float | None = None) -> dict[str, float | str]:
    """Scalar scores of one run (the paper's Table 2 and more).

    Keys: ``mean_abs_tau_{1,2,3}`` (N·m, applied torque), ``peak_abs_tau_cmd_{1,2,3}`` (N·m,
    commanded before saturation), ``saturated_steps``, ``mean_abs_ex_mm``, ``mean_abs_ez_mm``,
    ``rms_error_mm``, ``max_error_mm``, ``min_h`` (m²), ``t_min_h`` (s), ``status``, ``duration``
    (s simulated); with ``h_max`` also ``min_h_frac`` (min h / h_max).
    """
    if len(record.t) == 0:
        raise ValueError("record is empty: nothing to summarize")
    e_mm = record.error * 1e3
    out: dict[str, float | str] = {}
    for j in range(3):
        out[f"mean_abs_tau_{j + 1}"] = float(np.mean(np.abs(record.tau[:, j])))
    for j in range(3):
        out[f"peak_abs_tau_cmd_{j + 1}"] = float(np.max(np.abs(record.tau_cmd[:, j])))
    out["saturated_steps"] = float(np.count_nonzero(record.saturated.any(axis=1)))
    out["mean_abs_ex_mm"] = float(np.mean(np.abs(e_mm[:, 0])))
    out["mean_abs_ez_mm"] = float(np.mean(np.abs(e_mm[:, 1])))
    out["rms_error_mm"] = float(np.sqrt(np.mean(np.sum(e_mm**2, axis=1))))
    out["max_error_mm"] = float(np.max(np.linalg.norm(e_mm, axis=1)))
    i = int(np.argmin(record.h))
    out["min_h"] = float(record.h[i])
    out["t_min_h"] = float(record.t[i])
    if h_max is not None:
        out["min_h_frac"] = float(record.h[i] / h_max)
    out["status"] = record.status
    out["duration"] = float(len(record.t) * record.dt)
    return out
