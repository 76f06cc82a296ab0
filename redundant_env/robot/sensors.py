"""What the policy measures: joint encoders, velocities by filtered differences, a latency.

A real arm reports joint angles as encoder counts, not as real numbers, and no sensor reports
joint velocities: a controller differentiates the counts and filters the result, and the whole
measurement reaches the decision a little late. :class:`Encoders` models the three, per joint
and per control step ``dt`` (the engine runs it inside the compiled step):

* **quantisation**: ``q_m = r · round(q / r)``, ``r = 2π / counts_per_turn`` rad;
* **velocity**: the difference of successive counts, ``(q_m(k) − q_m(k−1)) / dt``, through a
  first-order low-pass filter of cut-off ``velocity_cutoff_hz``: ``v ← v + α (raw − v)`` with
  ``α = 1 − exp(−2π f_c dt)``;
* **latency**: the observation an agent step ends with is the measurement taken
  ``latency_steps`` control steps before its end (its path features at that instant too).

The defaults, and why: 2¹⁶ counts per joint turn (``r`` ≈ 9.6e-5 rad, 0.0055°) is the order of
an industrial arm's joint resolution; a difference of such counts over 1 ms swings by
``r / dt`` ≈ 0.1 rad/s, and a 50 Hz filter brings its noise to about 0.015 rad/s (the level at
which v1's agents, trained on exact velocities, lost half their return) at the price of a lag
of ``1 / (2π f_c)`` ≈ 3 ms; a latency of 2 control steps (2 ms) is one servo cycle of transport
and one of computation. The tracking controller is not given these measurements: it stands for
the robot's own joint servo; what is modelled is what the redundancy-resolution policy reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Encoders"]


@dataclass(frozen=True)
class Encoders:
    """Joint encoders, their differentiated and filtered velocity, and the measurement's latency.

    Attributes:
        counts_per_turn: encoder counts per joint revolution (> 0; ``inf``: no quantisation).
        velocity_cutoff_hz: the velocity filter's cut-off, Hz (> 0; ``inf``: the raw difference).
        latency_steps: control steps between the measurement and the end of an agent step (>= 0,
            fewer than the agent step's control steps).
    """

    counts_per_turn: float = 2.0**16
    velocity_cutoff_hz: float = 50.0
    latency_steps: int = 2

    def __post_init__(self) -> None:
        for name in ("counts_per_turn", "velocity_cutoff_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
                raise ValueError(f"{name} must be a number > 0 (inf: off), got {v!r}")
        lat = self.latency_steps
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or lat < 0:
            raise ValueError(f"latency_steps must be an int >= 0, got {lat!r}")

    @property
    def resolution(self) -> float:
        """One count, rad (0: no quantisation)."""
        return 0.0 if math.isinf(self.counts_per_turn) else 2.0 * math.pi / self.counts_per_turn

    def alpha(self, dt: float) -> float:
        """The filter's gain per control step of ``dt`` s (1: no filter)."""
        return (
            1.0
            if math.isinf(self.velocity_cutoff_hz)
            else 1.0 - math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * dt)
        )

    def quantise(self, q: ArrayLike) -> NDArray[np.float64]:
        """``q`` (rad, any shape) as the encoders report it."""
        r = self.resolution
        q = np.asarray(q, dtype=np.float64)
        return q.copy() if r == 0.0 else r * np.floor(q / r + 0.5)

    def row(self, dt: float) -> NDArray[np.float64]:
        """The engine's row (:data:`redundant_env.layout.SENSE`): on, resolution, gain, latency."""
        return np.array([1.0, self.resolution, self.alpha(dt), float(self.latency_steps)])
