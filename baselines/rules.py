"""Hand-made one-line rules: the rows a benchmark must keep well below its methods.

A benchmark whose best score a one-line rule reaches measures the rule, not redundancy
resolution. ``RedundantPuma-v2``'s leaderboard sweeps these on the train split beside the
classical rows (``constant-drift``, the steady drift, is one of them) and reports how far below
the best classical row each stays:

* ``gradient-sign`` — full speed up the manipulability gradient: ``a = c · sign(n · ∇h)``;
* ``joint-centring`` — the self-motion toward the middle of the joint ranges (Liégeois's
  availability alone): ``s = −g · n · u`` with ``u`` the joints' positions in their ranges;
* ``fold-push`` — a push toward the fold at a fixed time: from ``t0`` for ``duration`` s the
  self-motion at ``c`` of full speed in the direction that straightens the elbow at ``t0`` (and
  carries it through), no self-motion otherwise; ``t0``, ``duration`` and ``c`` swept on the
  train split. It stands for a script that has learned "switch the branch at t0".
"""

from __future__ import annotations

import math

import numpy as np

from redundant_env.layout import OBS_V1
from redundant_env.policy import Policy
from redundant_env.robot.params import PumaParams

__all__ = ["FoldPushPolicy", "GradientSignPolicy", "JointCentringPolicy"]

_P = PumaParams()
#: the straight elbow, rad (``θ3 = β``: the fold, where the two elbow branches meet)
BETA = math.atan2(_P.d4, _P.a3)


def _unit(name: str, v: float) -> float:
    if not (np.isfinite(v) and 0.0 <= v <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    return float(v)


class GradientSignPolicy(Policy):
    """``a = value · sign(n · ∇h)``: full speed up the gradient, whatever its size."""

    name = "gradient-sign"

    def __init__(self, value: float = 0.1) -> None:
        self.value = _unit("value", value)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return (self.value * np.sign(obs[:, OBS_V1.n_grad_h])).reshape(-1, 1).astype(np.float32)


class JointCentringPolicy(Policy):
    """``s = −gain · n · u`` (rad/s; ``u`` the joints' positions in their ranges, −1 … 1), as an
    action of ``s_max`` rad/s, clipped to ±1."""

    name = "joint-centring"

    def __init__(self, gain: float = 1.0, s_max: float = 8.0) -> None:
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain must be finite and >= 0, got {gain!r}")
        self.gain, self.s_max = float(gain), float(s_max)

    def act(self, obs: np.ndarray) -> np.ndarray:
        s = -self.gain * np.sum(obs[:, OBS_V1.n] * obs[:, OBS_V1.q_range], axis=1)
        return np.clip(s / self.s_max, -1.0, 1.0).reshape(-1, 1).astype(np.float32)


class FoldPushPolicy(Policy):
    """No self-motion but, from ``t0`` s for ``duration`` s, ``value`` of full speed toward the
    fold (the sign that decreases ``|θ3 − β|`` at ``t0``, held so that it passes through);
    ``dt`` the agent step, s (the rule counts steps since the reset)."""

    name = "fold-push"

    def __init__(self, t0: float = 1.0, duration: float = 0.3, value: float = 0.5, dt: float = 0.01) -> None:
        for nm, v in (("t0", t0), ("duration", duration), ("dt", dt)):
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{nm} must be finite and >= 0, got {v!r}")
        self.t0, self.duration, self.value, self.dt = (
            float(t0),
            float(duration),
            _unit("value", value),
            float(dt),
        )
        self._k = 0
        self._sign: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> None:
        self._k, self._sign = 0, None

    def act(self, obs: np.ndarray) -> np.ndarray:
        t = self._k * self.dt
        self._k += 1
        out = np.zeros((obs.shape[0], 1), dtype=np.float32)
        if not self.t0 <= t < self.t0 + self.duration:
            return out
        if self._sign is None or len(self._sign) != obs.shape[0]:
            q3 = np.arctan2(obs[:, OBS_V1.sin_q][:, 1], obs[:, OBS_V1.cos_q][:, 1])
            self._sign = -np.sign((q3 - BETA) * obs[:, OBS_V1.n][:, 1])
        out[:, 0] = self.value * self._sign
        return out
