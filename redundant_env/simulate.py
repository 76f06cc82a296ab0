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
:class:`~redundant_env.robot.params.PumaParams`, so model mismatch is one argument away.

The loop is the engine's (:class:`~redundant_env.engine.Engine`, one arm, one control step per
call): :func:`simulate` records its state before each step and its results. A run stops early,
with the reason in :attr:`SimulationRecord.status`, by the engine's rules: a non-finite command
or state (``"non-finite"``), a joint outside the plant's limits (``"joint limit"``) and, when
given, a commanded torque beyond ``torque_limit_factor`` times its limit (``"torque"``) or a
tracking error beyond ``max_tracking_error`` (``"tracking"``); the record then holds only the
samples that ran, never a NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .control.computed_torque import ComputedTorqueController
from .engine import Engine
from .engine.paths import Path
from .layout import STEP, Status
from .robot.kinematics import KinematicState, as_joint_array, kinematic_state
from .robot.params import PumaParams

__all__ = ["SelfMotion", "SimulationRecord", "simulate", "summarize"]

Array = NDArray[np.float64]

#: ``self_motion(t, q, qd, state) -> s``: the null-space speed (rad/s) at time t (s), given the
#: measured state and the controller's kinematic state for it; ``None`` for the pure law 6a.
SelfMotion = Callable[[float, Array, Array, KinematicState], float]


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
    status: str  #: "completed" or the termination reason (:data:`redundant_env.layout.REASONS`)
    dt: float
    totals: Array | None = None  #: the engine's episode totals (:data:`~redundant_env.layout.METRICS`)

    @property
    def error(self) -> Array:
        """Tracking error ``x_d - x``, (N, 2), m."""
        return self.x_d - self.x

    @property
    def saturated(self) -> Array:
        """(N, 3) bool: the command exceeded the torque limit."""
        return self.tau != self.tau_cmd


def _checked_start(
    q0: Array, qd0: Array, duration: float, dt: float, plant: PumaParams
) -> tuple[Array, Array]:
    """The start state as float copies; ``ValueError`` for a bad step, duration, shape or a start
    outside the plant's joint limits."""
    if not (math.isfinite(dt) and 0.0 < dt <= 0.1):
        raise ValueError(f"dt must be in (0, 0.1] s, got {dt!r}")
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration!r}")
    q = as_joint_array(q0, "q0").astype(float).copy()
    qd = as_joint_array(qd0, "qd0").astype(float).copy()
    if q.shape != (3,) or qd.shape != (3,):
        raise ValueError("q0 and qd0 must have shape (3,)")
    lims = None if plant.joint_limits is None else np.array(plant.joint_limits)
    if lims is not None and np.any((q < lims[:, 0]) | (q > lims[:, 1])):
        raise ValueError(f"q0 = {q} is outside the plant's joint limits {plant.joint_limits}")
    return q, qd


def simulate(
    task: Path,
    q0: Array,
    qd0: Array,
    duration: float,
    controller: ComputedTorqueController | None = None,
    self_motion: SelfMotion | None = None,
    plant: PumaParams | None = None,
    dt: float = 1e-3,
    backend: str = "auto",
    torque_limit_factor: float = math.inf,
    max_tracking_error: float = math.inf,
) -> SimulationRecord:
    """Run the controller on the plant along ``task`` for ``duration`` s from ``(q0, qd0)``.

    ``self_motion=None`` runs the pure law 6a (no null-space servo); ``backend`` is the engine's.
    """
    ctrl = ComputedTorqueController() if controller is None else controller
    plant = ctrl.model if plant is None else plant
    q, qd = _checked_start(q0, qd0, duration, dt, plant)
    n = round(duration / dt)
    eng = Engine(1, dt, 1, backend)
    eng.place(
        0, q, qd, task, plant, ctrl, torque_limit_factor, max_tracking_error, servo=self_motion is not None
    )
    rec = np.zeros((n, 3 + 3 + 1 + STEP.size))  # q, q̇, s, the step's results
    speed = np.zeros(1)
    status = Status.OK
    m = 0
    for _ in range(n):
        q, qd, t = eng.q[0].copy(), eng.qd[0].copy(), float(eng.t[0])
        if self_motion is not None:
            s = float(self_motion(t, q, qd, kinematic_state(q, qd, ctrl.model)))
            if not math.isfinite(s):
                raise ValueError(
                    f"self_motion returned {s!r} at t = {t:.4f} s: it must be a finite speed (rad/s)"
                )
            speed[0] = s
        out = eng.step(speed)[0]
        if out[STEP.control_steps] > 0:  # the step ran (a non-finite command does not)
            rec[m, 0:3], rec[m, 3:6], rec[m, 6], rec[m, 7:] = q, qd, speed[0], out
            m += 1
        status = Status(int(out[STEP.status]))
        if status != Status.OK:
            break
    r = rec[:m, 7:]
    return SimulationRecord(
        t=np.arange(m, dtype=np.float64) * dt,
        q=rec[:m, 0:3],
        qd=rec[:m, 3:6],
        tau=r[:, STEP.tau],
        tau_cmd=r[:, STEP.tau_cmd],
        x=r[:, STEP.x],
        x_d=r[:, STEP.x_d],
        h=r[:, STEP.h],
        self_motion=rec[:m, 6],
        status=status.reason or "completed",
        dt=dt,
        totals=eng.totals[0].copy(),
    )


def summarize(record: SimulationRecord, h_max: float | None = None) -> dict[str, float | str]:
    """Scalar scores of one run (the paper's Table 2 and more).

    Keys: ``mean_abs_tau_{1,2,3}`` (N·m, applied torque), ``peak_abs_tau_cmd_{1,2,3}`` (N·m,
    commanded before saturation), ``saturated_steps``, ``mean_abs_ex_mm``, ``mean_abs_ez_mm``,
    ``rms_error_mm``, ``max_error_mm``, ``min_h_m2`` (m²), ``t_min_h`` (s), ``status``, ``duration``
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
    out["min_h_m2"] = float(record.h[i])
    out["t_min_h"] = float(record.t[i])
    if h_max is not None:
        out["min_h_frac"] = float(record.h[i] / h_max)
    out["status"] = record.status
    out["duration"] = float(len(record.t) * record.dt)
    return out
