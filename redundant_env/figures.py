"""Figures of runs (matplotlib): one row per run with the path and the arm, the commanded
torques, the tracking errors and ``h(t)`` — the paper's Figures 1 and 2.

A run is anything with the arrays of :class:`RunTrace`: a
:class:`~redundant_env.simulate.SimulationRecord` (control rate) or a trace an evaluator records
at the agent rate.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .control.computed_torque import ComputedTorqueController
from .files import atomic_savefig
from .robot.kinematics import joint_positions
from .tasks.circle import TaskSetup

__all__ = ["RunTrace", "draw_figure", "save_figure"]


class RunTrace(Protocol):
    """Samples of one run (SI units): times, joint angles, tool point and target, the commanded
    torque and ``h``."""

    t: NDArray[np.float64]  #: (N,) s
    q: NDArray[np.float64]  #: (N, 3) rad
    x: NDArray[np.float64]  #: (N, 2) m
    x_d: NDArray[np.float64]  #: (N, 2) m
    tau_cmd: NDArray[np.float64]  #: (N, 3) N·m
    h: NDArray[np.float64]  #: (N,) m²


def save_figure(records: Mapping[str, RunTrace], setup: TaskSetup, h_max: float, path: Path) -> None:
    """:func:`draw_figure`, written atomically (temporary file, then rename) as PNG."""
    atomic_savefig(draw_figure(records, setup, h_max), path)


def draw_figure(records: Mapping[str, RunTrace], setup: TaskSetup, h_max: float) -> Any:
    """One row per run: path and arm, commanded torques, tracking errors, h(t); a matplotlib
    figure (the caller saves and closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limits = np.array(ComputedTorqueController().model.torque_limits)
    fig, axes = plt.subplots(len(records), 4, figsize=(17, 3.6 * len(records)), squeeze=False)
    path_all = setup.task.desired(np.linspace(0, setup.task.period, 400))[0]
    for row, (name, rec) in zip(axes, records.items(), strict=True):
        ax = row[0]
        ax.plot(path_all[:, 0], path_all[:, 1], "k:", lw=1, label="desired")
        ax.plot(rec.x[:, 0], rec.x[:, 1], "C0", lw=1.2, label="tool")
        for k in np.linspace(0, len(rec.t) - 1, 7).astype(int):
            pts = joint_positions(rec.q[k])
            ax.plot(pts[:, 0], pts[:, 1], "-o", color="0.45", ms=2.5, lw=1.2, alpha=0.8)
        ax.plot(*setup.x_singular, "rx", ms=9, mew=2, label="x0 = f(q0)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=7, loc="lower left")
        ax = row[1]
        for j in range(3):
            ax.plot(rec.t, rec.tau_cmd[:, j], f"C{j}", lw=1, label=f"τ{j + 1} commanded")
            ax.axhline(limits[j], color=f"C{j}", ls="--", lw=0.6)
            ax.axhline(-limits[j], color=f"C{j}", ls="--", lw=0.6)
        ax.set_yscale("symlog", linthresh=10.0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("torque (N·m), dashed: limits")
        ax.legend(fontsize=7)
        ax = row[2]
        e_mm = (rec.x_d - rec.x) * 1e3
        ax.plot(rec.t, e_mm[:, 0], label="e_x")
        ax.plot(rec.t, e_mm[:, 1], label="e_z")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("tracking error (mm)")
        ax.legend(fontsize=7)
        ax = row[3]
        ax.plot(rec.t, rec.h / h_max, "C3")
        ax.axhline(0.25, color="0.5", ls=":", lw=0.8)
        ax.axhline(0.02, color="0.5", ls=":", lw=0.8)
        ax.set_ylim(0, 1)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("h / h_max")
    fig.tight_layout()
    return fig
