"""Per-episode scores from an arm's episode totals: the one place where sums become means."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..layout import METRICS

__all__ = ["episode_scores"]


def episode_scores(totals: ArrayLike) -> dict[str, Any]:
    """Per-episode scores from an arm's :data:`~redundant_env.layout.METRICS` totals (SI units,
    errors in mm): the one place where sums become means."""
    m = np.asarray(totals, dtype=np.float64)
    n = float(m[METRICS.steps])
    if n <= 0:
        raise ValueError("no control step ran in this episode")
    tau = m[METRICS.abs_tau] / n
    e = m[METRICS.abs_e] / n
    peak = m[METRICS.tau_cmd_peak]
    return {
        **{f"mean_abs_tau_{j + 1}": float(tau[j]) for j in range(3)},
        **{f"peak_abs_tau_cmd_{j + 1}": float(peak[j]) for j in range(3)},
        "peak_abs_tau_cmd": float(np.max(peak)),
        "saturated_steps": int(m[METRICS.saturated_steps]),
        "mean_abs_ex_mm": float(e[0] * 1e3),
        "mean_abs_ez_mm": float(e[1] * 1e3),
        "rms_error_mm": float(math.sqrt(m[METRICS.e_sq] / n) * 1e3),
        "max_error_mm": float(m[METRICS.e_max] * 1e3),
        "min_h_m2": float(m[METRICS.h_min]),
        "control_steps": int(n),
    }
