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

from ..layout import PATH, PATH_HARMONICS
from ..robot.kinematics import as_real_array

__all__ = ["CircleTask", "Ellipse", "FigureEight", "FourierCurve", "Path", "evaluate", "phase"]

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
    ``period`` (s, one lap); :meth:`desired` evaluates it."""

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


def _point(name: str, value: ArrayLike) -> tuple[float, float]:
    v = as_real_array(value, f"{name} (m)", (2,))
    if v.shape != (2,):
        raise ValueError(f"{name} must be two finite numbers (m), got {value!r}")
    return (float(v[0]), float(v[1]))


def _number(name: str, value: ArrayLike, positive: bool = False, unit: str = "") -> float:
    v = as_real_array(value, name)
    if v.ndim != 0:
        raise ValueError(f"{name} must be a number, got {value!r}")
    x = float(v)
    if positive and not x > 0.0:
        raise ValueError(f"{name} must be finite and > 0{' ' + unit if unit else ''}, got {value!r}")
    return x


def _direction(value: int) -> int:
    if isinstance(value, bool) or value not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {value!r}")
    return int(value)


def _rotate(psi: float, u: tuple[float, float]) -> tuple[float, float]:
    c, s = math.cos(psi), math.sin(psi)
    return (c * u[0] - s * u[1], s * u[0] + c * u[1])


class _Closed(Path):
    """Fields and checks every closed-curve family shares: the lap ``period`` (s), the path
    angle at ``t = 0`` (``phase0``, rad) and the ``direction`` of travel (+1 or -1)."""

    center: tuple[float, float]
    phase0: float
    direction: int
    rotation: float  #: oriented families only (rad)

    def _common(self) -> None:
        object.__setattr__(self, "period", _number("period", self.period, positive=True, unit="s"))
        object.__setattr__(self, "phase0", _number("phase0", self.phase0))
        object.__setattr__(self, "direction", _direction(self.direction))

    @property
    def omega(self) -> float:
        """Signed angular rate of the path parameter, rad/s."""
        return self.direction * 2.0 * math.pi / self.period

    def _oriented(self, name: str) -> tuple[float, float]:
        """Check ``center``, the positive pair ``name`` (m), ``rotation`` and the common fields of
        an oriented family; returns the pair."""
        pair = _point(name, getattr(self, name))
        if not (pair[0] > 0.0 and pair[1] > 0.0):
            raise ValueError(f"{name} must be two finite numbers > 0 m, got {getattr(self, name)!r}")
        object.__setattr__(self, "center", _point("center", self.center))
        object.__setattr__(self, name, pair)
        object.__setattr__(self, "rotation", _number("rotation", self.rotation))
        self._common()
        return pair

    def _rotate(self, u: tuple[float, float]) -> tuple[float, float]:
        return _rotate(self.rotation, u)

    def _packed(self, **harmonics: tuple[float, float]) -> Array:
        return _pack(self.center, self.omega, self.phase0, **harmonics)


@dataclass(frozen=True)
class CircleTask(_Closed):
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
        c = _point("center", self.center)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", _number("radius", self.radius, positive=True, unit="m"))
        self._common()
        r = self.radius
        object.__setattr__(self, "row", _pack(c, self.omega, self.phase0, a1=(r, 0.0), b1=(0.0, r)))


@dataclass(frozen=True)
class Ellipse(_Closed):
    """``x_d = center + R(ψ) (a cos θ, b sin θ)``: semi-axes ``axes = (a, b)`` (m, > 0), the
    first along the direction ``rotation = ψ`` (rad) from the ``x`` axis."""

    center: tuple[float, float]
    axes: tuple[float, float]
    period: float
    rotation: float = 0.0
    phase0: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        (a, b), r = self._oriented("axes"), self._rotate
        object.__setattr__(self, "row", self._packed(a1=r((a, 0.0)), b1=r((0.0, b))))


@dataclass(frozen=True)
class FigureEight(_Closed):
    """A figure-eight (the 1:2 Lissajous curve) ``x_d = center + R(ψ) (A sin θ, B sin 2θ)``:
    ``size = (A, B)`` (m, > 0) are its half-width along ``rotation = ψ`` (rad) and half-height;
    it crosses itself at ``center`` (at θ = 0 and π), one lap per ``period``."""

    center: tuple[float, float]
    size: tuple[float, float]
    period: float
    rotation: float = 0.0
    phase0: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        (w, h), r = self._oriented("size"), self._rotate
        object.__setattr__(self, "row", self._packed(b1=r((w, 0.0)), b2=r((0.0, h))))


@dataclass(frozen=True)
class FourierCurve(_Closed):
    """Any closed curve of :data:`~redundant_env.layout.PATH_HARMONICS` harmonics:
    ``x_d = center + Σ_k (a_k cos kθ + b_k sin kθ)``, with ``coefficients`` the pairs
    ``((a_1, b_1), (a_2, b_2), …)`` of 2-vectors (m); missing harmonics are zero."""

    center: tuple[float, float]
    coefficients: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    period: float
    phase0: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        c = _point("center", self.center)
        coef = tuple(self.coefficients)
        if not 1 <= len(coef) <= PATH_HARMONICS:
            raise ValueError(f"coefficients must hold 1 to {PATH_HARMONICS} harmonics, got {len(coef)}")
        pairs = tuple((_point(f"a{k}", ab[0]), _point(f"b{k}", ab[1])) for k, ab in enumerate(coef, 1))
        if not any(any(v != 0.0 for v in a + b) for a, b in pairs):
            raise ValueError("coefficients must not all be zero (the path would be a point)")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "coefficients", pairs)
        self._common()
        harmonics = {}
        for k, (a, b) in enumerate(pairs, 1):
            harmonics[f"a{k}"], harmonics[f"b{k}"] = a, b
        object.__setattr__(self, "row", _pack(c, self.omega, self.phase0, **harmonics))
