"""Desired tool paths ``x_d(t)``: one representation, one evaluation per backend.

Every path is a closed curve written as a short Fourier series in a phase ``θ`` that advances at
a constant rate (units m, s, rad)::

    θ(t)   = phase0 + ω t
    x_d(t) = c + Σ_{k=1..K} (a_k cos kθ + b_k sin kθ)          (K = PATH_HARMONICS = 3)

so ``ẋ_d = Σ kω (−a_k sin kθ + b_k cos kθ)`` and ``ẍ_d = −Σ (kω)² (a_k cos kθ + b_k sin kθ)``.
A path is its packed row (:data:`redundant_env.layout.PATH`): the engine's compiled kernel and
the numpy reference (:func:`evaluate`) both evaluate that row, so a new family — an ellipse
(``a_1``, ``b_1`` free), a figure-eight (``b_1 = (A, 0)``, ``b_2 = (0, B)``), any closed curve of
three harmonics — is a subclass of :class:`Path` that fills the coefficients, and nothing else
changes. The paper's circle (:class:`CircleTask`) is ``a_1 = (r, 0)``, ``b_1 = (0, r)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import as_real_array
from .layout import PATH, PATH_HARMONICS

__all__ = ["CircleTask", "Path", "evaluate", "phase"]

Array = NDArray[np.float64]


def phase(row: ArrayLike, t: ArrayLike) -> Array:
    """The path angle ``θ(t) = phase0 + ω t`` (rad) of packed path row(s) at times ``t`` (s)."""
    P = np.asarray(row, dtype=np.float64)
    return P[..., PATH.phase0] + P[..., PATH.omega] * as_real_array(t, "t")


def evaluate(row: ArrayLike, t: ArrayLike) -> tuple[Array, Array, Array]:
    """``(x_d, ẋ_d, ẍ_d)`` of packed path row(s) ``row`` (``(..., PATH.size)``) at times ``t``
    (s, broadcast against the rows' leading shape); each of shape ``broadcast + (2,)``.

    The numpy reference of the kernel's path evaluation; the sums run in the kernel's order
    (centre first, then harmonic by harmonic), so a circle evaluates to the same bits in both.
    """
    P = np.asarray(row, dtype=np.float64)
    w = P[..., PATH.omega]
    th = phase(P, t)
    x = np.broadcast_to(P[..., PATH.center], np.broadcast(th[..., None], P[..., PATH.center]).shape).copy()
    v = np.zeros_like(x)
    a = np.zeros_like(x)
    for k in range(1, PATH_HARMONICS + 1):
        ak, bk = P[..., getattr(PATH, f"a{k}")], P[..., getattr(PATH, f"b{k}")]
        if not (ak.any() or bk.any()):
            continue  # a zero harmonic adds exact zeros: skipping it changes no bit
        ck, sk = np.cos(k * th)[..., None], np.sin(k * th)[..., None]
        kw = (k * w)[..., None]
        x = x + ak * ck + bk * sk
        va, vb = kw * ak, kw * bk
        v = v + va * (-sk) + vb * ck
        a = a - (kw * va) * ck - (kw * vb) * sk
    return x, v, a


class Path:
    """A desired tool path: subclasses set :attr:`row` (the packed coefficients) and
    :attr:`period` (s, one lap); :meth:`desired` evaluates it."""

    row: Array  #: (PATH.size,) the packed Fourier coefficients
    period: float  #: s

    def desired(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """``(x_d, ẋ_d, ẍ_d)`` at time(s) ``t`` (s), each of shape ``t.shape + (2,)``."""
        return evaluate(self.row, t)

    def phase(self, t: ArrayLike) -> Array:
        """The path angle ``θ(t) = phase0 + ω t`` (rad)."""
        return phase(self.row, t)


def _pack(
    center: tuple[float, float], omega: float, phase0: float, **harmonics: tuple[float, float]
) -> Array:
    row = np.zeros(PATH.size)
    row[PATH.center] = center
    row[PATH.omega] = omega
    row[PATH.phase0] = phase0
    for name, value in harmonics.items():
        row[getattr(PATH, name)] = value
    row.setflags(write=False)
    return row


@dataclass(frozen=True)
class CircleTask(Path):
    """The paper's path: ``x_d(t) = center + radius (cos θ, sin θ)``, ``θ = phase0 + ω t``.

    ``ω = direction · 2π / period``; ``direction`` is +1 (counter-clockwise in the ``x``-``z``
    plane) or -1. Units: m, s, rad.
    """

    center: tuple[float, float]
    radius: float
    period: float
    phase0: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        c = tuple(as_real_array(self.center, "center (m)", (2,)).reshape(-1).tolist())
        if len(c) != 2:
            raise ValueError(f"center must be two finite numbers (m), got {self.center!r}")
        object.__setattr__(self, "center", c)
        for name in ("radius", "period", "phase0"):
            v = as_real_array(getattr(self, name), name)
            if v.ndim != 0:
                raise ValueError(f"{name} must be a number, got {getattr(self, name)!r}")
            object.__setattr__(self, name, float(v))
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise ValueError(f"radius must be finite and > 0 m, got {self.radius!r}")
        if not (math.isfinite(self.period) and self.period > 0.0):
            raise ValueError(f"period must be finite and > 0 s, got {self.period!r}")
        if not math.isfinite(self.phase0):
            raise ValueError(f"phase0 must be finite (rad), got {self.phase0!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        r = self.radius
        object.__setattr__(self, "row", _pack(c, self.omega, self.phase0, a1=(r, 0.0), b1=(0.0, r)))

    @property
    def omega(self) -> float:
        """Signed angular rate of the path parameter, rad/s."""
        return self.direction * 2.0 * math.pi / self.period
