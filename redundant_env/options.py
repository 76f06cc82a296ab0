"""Options with ranges: :class:`Interval` (an allowed range, its check and its text in the docs)
and :class:`Option` (a keyword's default, range, unit and meaning). The envs' options
(:mod:`redundant_env.envs.config`) and each tracking law's own options
(:mod:`redundant_env.control.laws`) are written with them, so that the validation and the docs'
argument table cannot disagree."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Interval", "Option", "range_end"]


def range_end(v: float) -> str:
    """A range end for the docs: multiples of π as such (``2π``), others in ``%g``."""
    k = v / math.pi
    if v != 0.0 and abs(k - round(k)) < 1e-12 and abs(k) <= 4:
        n = round(k)
        return {1: "π", -1: "-π"}.get(n, f"{n}π")
    return f"{v:g}"


@dataclass(frozen=True)
class Interval:
    """An allowed range of a numeric option: ``[lo, hi]``, ends open or closed, ``+inf`` allowed."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    allow_inf: bool = False

    def text(self) -> str:
        """The range as written in the docs, e.g. ``(0, 1e+05]`` or ``[1, 1e+06] or inf``."""
        lb, rb = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
        return f"{lb}{range_end(self.lo)}, {range_end(self.hi)}{rb}" + (" or inf" if self.allow_inf else "")

    def check(self, name: str, value: object) -> float:
        """``value`` as a float; :class:`ValueError` naming ``name`` and the range if outside."""
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"{name} must be a number in {self.text()}, got {value!r}")
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (self.allow_inf and v > 0)):
            fin = "finite or +inf" if self.allow_inf else "finite"
            raise ValueError(f"{name} must be {fin}, in {self.text()}, got {value!r}")
        bad_lo = v <= self.lo if self.lo_open else v < self.lo
        bad_hi = (v >= self.hi if self.hi_open else v > self.hi) and not (self.allow_inf and math.isinf(v))
        if bad_lo or bad_hi:
            raise ValueError(f"{name} must be in {self.text()}, got {value!r}")
        return v


@dataclass(frozen=True)
class Option:
    """A numeric keyword option: its ``default``, allowed ``interval``, ``unit`` and ``meaning``
    (the docs' argument table)."""

    default: float
    interval: Interval
    unit: str
    meaning: str

    def check(self, name: str, value: object) -> float:
        """``value`` as a float in :attr:`interval` (``ValueError`` naming ``name`` if not)."""
        return self.interval.check(name, value)
