"""Membership functions with MATLAB's definitions and parameter order, as torch modules.

Each module holds the parameters of ``n`` membership functions of one input and maps ``x`` of
shape ``(B,)`` to membership degrees ``(B, n)``. Float64 throughout; gradients by autograd.

| MATLAB | parameters | membership |
|---|---|---|
| ``gbellmf`` | ``[a b c]`` | ``1 / (1 + |(x - c)/a|^(2b))`` |
| ``gaussmf`` | ``[σ c]`` | ``exp(-(x - c)² / (2σ²))`` |
| ``psigmf`` | ``[a1 c1 a2 c2]`` | ``sig(a1 (x - c1)) · sig(a2 (x - c2))``, ``sig(u) = 1/(1 + e^-u)`` |
| ``pimf`` | ``[a b c d]`` | 0 up to ``a``, spline rise to 1 at ``b``, 1 to ``c``, spline fall to 0 at ``d`` |

``pimf``'s rise is ``2((x-a)/(b-a))²`` up to ``(a+b)/2`` and ``1 - 2((x-b)/(b-a))²`` up to
``b``; its fall mirrors it on ``[c, d]``.

Grid-partition initialisation (:meth:`MembershipFunction.init_grid`) follows MATLAB's ``genfis`` (grid
partition): ``n`` centres evenly spread over the input range ``[lo, hi]`` with spacing
``s = (hi - lo)/(n - 1)``; bell sets get ``a = s/2`` and ``b = 2`` and Gaussians
``σ = (s/2)/sqrt(2 ln 2)``, so neighbouring sets cross at 0.5 half-way between centres. For the
sigmoid products, ``psigmf`` sets rise at ``centre - s/2`` and fall at ``centre + s/2`` with
slopes ``±8/s`` (the outer sets open towards the range ends), and ``pimf`` sets are
``[centre - s, centre, centre, centre + s]``; both also cross near 0.5 half-way.
"""

from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["MF_TYPES", "GBellMF", "GaussMF", "MembershipFunction", "PSigMF", "PiMF", "make_mf"]

DTYPE = torch.float64


class MembershipFunction(nn.Module):
    """Base class: ``n`` sets of one input; ``params`` is ``(n, n_params)`` in MATLAB order."""

    n_params: int = 0
    matlab_name: str = ""

    def __init__(self, params: torch.Tensor) -> None:
        super().__init__()
        params = torch.as_tensor(params, dtype=DTYPE)
        if params.ndim != 2 or params.shape[1] != self.n_params:
            raise ValueError(
                f"{self.matlab_name} params must have shape (n, {self.n_params}), got {tuple(params.shape)}"
            )
        if not torch.all(torch.isfinite(params)):
            raise ValueError(f"{self.matlab_name} params must be finite")
        bad = self.degenerate(params)
        if bool(bad.any()):
            k = int(torch.nonzero(bad)[0, 0])
            raise ValueError(
                f"{self.matlab_name} set {k} has a zero or negative width ({params[k].tolist()}): "
                "its membership is undefined (0/0)"
            )
        self.params = nn.Parameter(params.clone())

    @staticmethod
    def degenerate(params: torch.Tensor) -> torch.Tensor:
        """``(n,)`` bool: the sets whose parameters make the membership undefined (a zero width:
        a division by zero). None by default."""
        return torch.zeros(params.shape[0], dtype=torch.bool)

    @property
    def n(self) -> int:
        return int(self.params.shape[0])

    @classmethod
    def init_grid(cls, n: int, lo: float = 0.0, hi: float = 1.0) -> MembershipFunction:
        raise NotImplementedError

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B,) -> (B, n)
        raise NotImplementedError

    @staticmethod
    def _grid(n: int, lo: float, hi: float) -> tuple[torch.Tensor, float]:
        if n < 2:
            raise ValueError(f"a grid partition needs at least 2 sets, got {n}")
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"input range must satisfy lo < hi, got ({lo}, {hi})")
        return torch.linspace(lo, hi, n, dtype=DTYPE), (hi - lo) / (n - 1)


class GBellMF(MembershipFunction):
    """Generalised bell ``gbellmf [a b c]``: ``1 / (1 + |(x - c)/a|^(2b))``."""

    n_params = 3
    matlab_name = "gbellmf"

    @classmethod
    def init_grid(cls, n: int, lo: float = 0.0, hi: float = 1.0) -> GBellMF:
        c, s = cls._grid(n, lo, hi)
        return cls(torch.stack([torch.full_like(c, s / 2), torch.full_like(c, 2.0), c], dim=1))

    @staticmethod
    def degenerate(params: torch.Tensor) -> torch.Tensor:
        return params[:, 0] == 0.0  # the width a

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a, b, c = self.params[:, 0], self.params[:, 1], self.params[:, 2]
        u = ((x[:, None] - c) / a) ** 2  # |(x-c)/a|^(2b) = (((x-c)/a)^2)^b, smooth in a, b, c
        return 1.0 / (1.0 + u**b)


class GaussMF(MembershipFunction):
    """Gaussian ``gaussmf [σ c]``: ``exp(-(x - c)² / (2σ²))``."""

    n_params = 2
    matlab_name = "gaussmf"

    @classmethod
    def init_grid(cls, n: int, lo: float = 0.0, hi: float = 1.0) -> GaussMF:
        c, s = cls._grid(n, lo, hi)
        return cls(torch.stack([torch.full_like(c, (s / 2) / math.sqrt(2 * math.log(2))), c], dim=1))

    @staticmethod
    def degenerate(params: torch.Tensor) -> torch.Tensor:
        return params[:, 0] == 0.0  # the width σ

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        sigma, c = self.params[:, 0], self.params[:, 1]
        return torch.exp(-((x[:, None] - c) ** 2) / (2 * sigma**2))


class PSigMF(MembershipFunction):
    """Product of two sigmoids ``psigmf [a1 c1 a2 c2]``: ``sig(a1(x-c1)) · sig(a2(x-c2))``."""

    n_params = 4
    matlab_name = "psigmf"

    @classmethod
    def init_grid(cls, n: int, lo: float = 0.0, hi: float = 1.0) -> PSigMF:
        c, s = cls._grid(n, lo, hi)
        k = 8.0 / s
        c1, c2 = c - s / 2, c + s / 2
        c1[0] = lo - 10 * s  # the outer sets open towards the ends of the range
        c2[-1] = hi + 10 * s
        return cls(torch.stack([torch.full_like(c, k), c1, torch.full_like(c, -k), c2], dim=1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a1, c1, a2, c2 = (self.params[:, i] for i in range(4))
        return torch.sigmoid(a1 * (x[:, None] - c1)) * torch.sigmoid(a2 * (x[:, None] - c2))


class PiMF(MembershipFunction):
    """MATLAB's spline-based Π-shaped ``pimf [a b c d]``."""

    n_params = 4
    matlab_name = "pimf"

    @classmethod
    def init_grid(cls, n: int, lo: float = 0.0, hi: float = 1.0) -> PiMF:
        c, s = cls._grid(n, lo, hi)
        a, d = c - s, c + s
        a[0] = lo - 2 * s
        d[-1] = hi + 2 * s
        return cls(torch.stack([a, c.clone(), c.clone(), d], dim=1))

    @staticmethod
    def _rise(x: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """MATLAB's smf: 0 below a, 2((x-a)/(b-a))², 1 - 2((x-b)/(b-a))², 1 above b."""
        w = b - a
        lo = 2 * ((x - a) / w) ** 2
        hi = 1 - 2 * ((x - b) / w) ** 2
        mid = (a + b) / 2
        y = torch.where(x <= mid, lo, hi)
        return torch.where(x <= a, torch.zeros_like(y), torch.where(x >= b, torch.ones_like(y), y))

    @staticmethod
    def degenerate(params: torch.Tensor) -> torch.Tensor:
        return (params[:, 1] <= params[:, 0]) | (params[:, 3] <= params[:, 2])  # the ramps' widths

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a, b, c, d = (self.params[:, i] for i in range(4))
        xx = x[:, None]
        # zmf on [c, d] is 1 - smf on [c, d]
        return self._rise(xx, a, b) * (1 - self._rise(xx, c, d))


MF_TYPES: dict[str, type[MembershipFunction]] = {
    "gbellmf": GBellMF,
    "gaussmf": GaussMF,
    "psigmf": PSigMF,
    "pimf": PiMF,
}


def make_mf(kind: str, n: int, lo: float = 0.0, hi: float = 1.0) -> MembershipFunction:
    """``n`` grid-initialised sets of type ``kind`` (a key of :data:`MF_TYPES`)."""
    if kind not in MF_TYPES:
        raise ValueError(f"mf_type must be one of {sorted(MF_TYPES)}, got {kind!r}")
    return MF_TYPES[kind].init_grid(n, lo, hi)
