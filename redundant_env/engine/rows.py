"""Packing of robots, controllers and rewards into the engine's rows (named layouts; a
self-motion law packs its own row: :mod:`redundant_env.control.self_motion`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..control.base import TrackingLaw
from ..layout import ADAPT, CTRL, PARAMS, REWARD
from ..robot.obstacles import CLEARANCE_START
from ..robot.params import PumaParams

__all__ = [
    "pack_controller",
    "pack_params",
    "pack_reward",
]

Array = NDArray[np.float64]


def pack_params(p: PumaParams) -> Array:
    """The :data:`~redundant_env.layout.PARAMS` row of a robot."""
    k = p.constants
    row = np.zeros(PARAMS.size)
    row[PARAMS.a2], row[PARAMS.a3], row[PARAMS.d4], row[PARAMS.d6] = p.a2, p.a3, p.d4, p.d6
    row[PARAMS.J] = k.J
    row[PARAMS.p] = k.p
    row[PARAMS.r] = k.r
    row[PARAMS.w] = np.asarray(k.w).reshape(-1)
    row[PARAMS.motor] = k.motor
    row[PARAMS.friction] = p.viscous_friction
    row[PARAMS.gravity] = p.gravity
    row[PARAMS.torque_limit] = p.torque_limits
    return row


def pack_controller(
    controller: TrackingLaw,
    torque_factor: float = math.inf,
    max_error: float = math.inf,
    joint_limits: tuple[tuple[float, float], ...] | None = None,
    servo: bool = True,
) -> tuple[Array, Array]:
    """The :data:`~redundant_env.layout.CTRL` and :data:`~redundant_env.layout.ADAPT` rows: the
    law's mode and gains (:meth:`~redundant_env.control.base.TrackingLaw.pack`), the termination
    bounds (``inf``: none) and the plant's joint limits (rad; ``None``: none). ``servo=False``
    switches the null-space servo off (``K_n = 0``): the pure law 6a (the adaptive law then takes
    the self-motion as 0: its reference has no null-space term)."""
    row = np.zeros(CTRL.size)
    adapt = np.zeros(ADAPT.size)
    controller.pack(row, adapt)
    if not servo:
        row[CTRL.kn] = 0.0
    row[CTRL.torque_factor] = torque_factor
    row[CTRL.max_error] = max_error
    lims = np.array([(-math.inf, math.inf)] * 3 if joint_limits is None else joint_limits, dtype=float)
    row[CTRL.q_lo], row[CTRL.q_hi] = lims[:, 0], lims[:, 1]
    return row, adapt


def pack_reward(
    w_h: float = 0.0,
    h_safe: float = 1.0,
    w_e: float = 0.0,
    w_tau: float = 0.0,
    penalty: float = 0.0,
    w_dyn: float = 0.0,
    w_s: float = 0.0,
    s_max: float = 1.0,
    w_lim: float = 0.0,
    lim_start: float = 0.5,
    w_clear: float = 0.0,
    clear_start: float = CLEARANCE_START,
) -> Array:
    """The :data:`~redundant_env.layout.REWARD` row (all zero weights: reward 0).

    Per engine call the reward is ``w_h min(h_min / h_safe, 1) − w_e RMS|e| / 1 mm − w_τ
    mean Σ(τ/τmax)²/3 − penalty · ended − w_dyn mean Σ((τ − g)/τmax)²/3 − w_s (s / s_max)²
    − w_lim mean barrier − w_clear mean clearance barrier``; the barrier of a joint is
    ``(max(0, |u| − lim_start) / (1 − lim_start))²`` with ``u`` its position in its range
    (−1 … 1), the clearance barrier ``(max(0, 1 − c / clear_start))²`` with ``c`` the links'
    clearance from the obstacles (m; :mod:`redundant_env.robot.obstacles`).
    """
    if not (s_max > 0.0 and 0.0 <= lim_start < 1.0):
        raise ValueError(f"s_max must be > 0 rad/s and lim_start in [0, 1), got {s_max!r}, {lim_start!r}")
    if not clear_start > 0.0:
        raise ValueError(f"clear_start must be > 0 m, got {clear_start!r}")
    row = np.zeros(REWARD.size)
    row[REWARD.w_h], row[REWARD.h_safe], row[REWARD.w_e] = w_h, h_safe, w_e
    row[REWARD.w_tau], row[REWARD.penalty] = w_tau, penalty
    row[REWARD.w_dyn], row[REWARD.w_s], row[REWARD.s_max] = w_dyn, w_s, s_max
    row[REWARD.w_lim], row[REWARD.lim_start] = w_lim, lim_start
    row[REWARD.w_clear], row[REWARD.clear_start] = w_clear, clear_start
    return row
