"""Rows for ``RedundantPuma-v2``'s obstacle variant: the classical obstacle-aware law and its rule.

* ``clearance-gradient`` — gradient projection of one criterion that weighs manipulability,
  joint-range availability and clearance (Liégeois 1977; Maciejewski & Klein 1985 for the
  clearance term): ``s = α h_max n · ∇w``, ``w = h / h_max − k (1/3) Σ_j u_j² − κ (max(0,
  1 − c / d))²`` with ``c`` the links' clearance (m) and ``d`` the influence distance (m): v1's
  multi-criterion law plus a potential that rises from zero at ``d`` m from a disc. It reads
  the observation's ``n · ∇c`` and ``c`` (v2's fields); ``κ = 0`` is the multi-criterion law.
* ``clearance-push`` — the hand-made rule: self-motion along the clearance gradient at a fixed
  gain, ``a = g · n · ∇c`` (m/rad of clearance per unit of action), blind to manipulability.
"""

from __future__ import annotations

import numpy as np

from redundant_env.layout import ANALYTIC_ALPHA, H_MAX, OBS_V2
from redundant_env.policy import Policy

from .policies import S_MAX, MultiCriterionPolicy

__all__ = ["ClearanceGradientPolicy", "ClearancePushPolicy"]


def _check(name: str, v: float, positive: bool = False) -> float:
    if not (np.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise ValueError(f"{name} must be finite and {'> 0' if positive else '>= 0'}, got {v!r}")
    return float(v)


def _needs_v2(obs: np.ndarray) -> None:
    if obs.shape[1] < OBS_V2.size:
        raise ValueError(
            f"the clearance rows need RedundantPuma-v2's observation ({OBS_V2.size} fields), "
            f"got {obs.shape[1]}"
        )


class ClearanceGradientPolicy(MultiCriterionPolicy):
    """Gradient projection of manipulability, joint range and clearance (see the module):
    ``alpha`` rad/s per m²/rad, ``k`` >= 0, ``kappa`` >= 0 (the clearance potential's weight,
    in units of ``h / h_max``), ``influence`` > 0 m."""

    name = "clearance-gradient"

    def __init__(
        self,
        alpha: float = ANALYTIC_ALPHA,
        k: float = 1.0,
        kappa: float = 1.0,
        influence: float = 0.1,
        s_max: float = S_MAX,
    ) -> None:
        super().__init__(alpha, k, s_max=s_max)
        self.kappa = _check("kappa", kappa)
        self.influence = _check("influence", influence, positive=True)

    def act(self, obs: np.ndarray) -> np.ndarray:
        _needs_v2(obs)
        u_j, n = obs[:, OBS_V2.q_range].astype(float), obs[:, OBS_V2.n].astype(float)
        n_grad_w = obs[:, OBS_V2.n_grad_h] - np.sum(n * u_j * self.law.row[2:5], axis=1)  # 1/rad
        c = obs[:, OBS_V2.clearance].astype(float)
        u = np.maximum(1.0 - c / self.influence, 0.0)
        # n · ∇ of −κ (1 − c/d)²: 2 κ (1 − c/d) / d · n · ∇c (n · ∇c in m/rad)
        n_grad_w = n_grad_w + 2.0 * self.kappa * u / self.influence * obs[:, OBS_V2.n_grad_clearance]
        s = self.alpha * H_MAX * n_grad_w
        return np.clip(s / self.s_max, -1.0, 1.0).reshape(-1, 1).astype(np.float32)


class ClearancePushPolicy(Policy):
    """The rule ``a = gain · n · ∇c`` (``gain`` >= 0 per m/rad; see the module)."""

    name = "clearance-push"

    def __init__(self, gain: float = 10.0) -> None:
        self.gain = _check("gain", gain)

    def act(self, obs: np.ndarray) -> np.ndarray:
        _needs_v2(obs)
        a = self.gain * obs[:, OBS_V2.n_grad_clearance].astype(float)
        return np.clip(a, -1.0, 1.0).reshape(-1, 1).astype(np.float32)
