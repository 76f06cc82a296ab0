"""A first-order Takagi-Sugeno ANFIS (Jang 1993) in PyTorch, float64, batched.

Layers, for inputs ``x`` of shape ``(B, n_inputs)`` (scaled to [0, 1] with the stored input
range first):

1. membership degrees ``μ_jk(x_j)`` of ``m_j`` sets per input (:mod:`anfis.membership`);
2. rule firing strengths by the product t-norm over a grid partition: one rule per combination
   of sets, ``w_i = Π_j μ_j,k_i(j)(x_j)``, ``R = Π_j m_j`` rules (paper eq. 19);
3. normalised strengths ``w̄_i = w_i / Σ w``;
4. first-order consequents ``y_i = p_i0 + Σ_j p_ij x_j`` (paper eq. 17);
5. output ``ŷ = Σ_i w̄_i y_i`` (paper eq. 18).

The output is linear in the consequents: ``ŷ = Φ(x) θ`` with the design matrix
``Φ = [w̄_i, w̄_i x_1, …, w̄_i x_n]_i`` (:meth:`ANFIS.design_matrix`), which hybrid learning
solves by least squares (:mod:`anfis.train`).

Files: :meth:`ANFIS.save` writes JSON of named arrays (no pickle). :meth:`ANFIS.load` treats the
file as untrusted: it bounds the file size (:data:`MAX_FILE_BYTES`) and the declared sizes
(:data:`MAX_INPUTS`, :data:`MAX_SETS`, :data:`MAX_RULES`) before anything is allocated, accepts
only exact JSON integers for counts and JSON numbers for parameters (no strings, booleans or
floats standing in for integers), checks the format tag, every shape and that every number is
finite, and raises :class:`ValueError` for anything else — deep nesting and out-of-range
literals included.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from torch import nn

from redundant_env.files import atomic_write_text, read_json

from .membership import DTYPE, MF_TYPES, MembershipFunction, make_mf

__all__ = ["ANFIS", "FORMAT", "MAX_FILE_BYTES", "MAX_INPUTS", "MAX_RULES", "MAX_SETS"]

FORMAT = "redundant-puma/anfis/v1"

#: Largest net file :meth:`ANFIS.load` reads, bytes (the shipped nets are under 2 kB).
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Bounds on a net's size: inputs, sets per input, rules (the product of the sets).
MAX_INPUTS = 8
MAX_SETS = 64
MAX_RULES = 20_000


class ANFIS(nn.Module):
    """First-order TSK ANFIS with grid-partition premises.

    Args:
        n_inputs: number of inputs.
        mfs_per_input: sets per input (an int for all, or one per input), each >= 2.
        mf_type: ``"gbellmf"``, ``"gaussmf"``, ``"psigmf"`` or ``"pimf"``.
        input_ranges: ``(lo, hi)`` per input for the [0, 1] scaling (default [0, 1]).
    """

    lo: torch.Tensor  # buffers (register_buffer), declared for the type checker
    hi: torch.Tensor
    rules: torch.Tensor

    def __init__(
        self,
        n_inputs: int,
        mfs_per_input: int | Sequence[int],
        mf_type: str = "gbellmf",
        input_ranges: Sequence[tuple[float, float]] | None = None,
    ) -> None:
        super().__init__()
        if not _is_int(n_inputs) or not 1 <= n_inputs <= MAX_INPUTS:
            raise ValueError(f"n_inputs must be an int in [1, {MAX_INPUTS}], got {n_inputs!r}")
        given = [mfs_per_input] * n_inputs if _is_int(mfs_per_input) else list(mfs_per_input)  # type: ignore[arg-type]
        if len(given) != n_inputs or any(not _is_int(k) or not 2 <= k <= MAX_SETS for k in given):  # type: ignore[operator]
            raise ValueError(
                f"mfs_per_input must be ints in [2, {MAX_SETS}], one per input, got {mfs_per_input!r}"
            )
        m = [int(k) for k in given]  # type: ignore[arg-type]
        if math.prod(m) > MAX_RULES:
            raise ValueError(f"mfs_per_input {m} give {math.prod(m)} rules, more than {MAX_RULES}")
        if mf_type not in MF_TYPES:
            raise ValueError(f"mf_type must be one of {sorted(MF_TYPES)}, got {mf_type!r}")
        ranges = (
            [(0.0, 1.0)] * n_inputs if input_ranges is None else [tuple(map(float, r)) for r in input_ranges]
        )
        if len(ranges) != n_inputs or any(
            not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) for lo, hi in ranges
        ):
            raise ValueError(f"input_ranges must be {n_inputs} finite (lo < hi) pairs, got {input_ranges!r}")
        self.n_inputs = n_inputs
        self.mfs_per_input = m
        self.mf_type = mf_type
        self.register_buffer("lo", torch.tensor([r[0] for r in ranges], dtype=DTYPE))
        self.register_buffer("hi", torch.tensor([r[1] for r in ranges], dtype=DTYPE))
        self.mfs = nn.ModuleList([make_mf(mf_type, k) for k in m])
        self.register_buffer(
            "rules", torch.tensor(list(itertools.product(*[range(k) for k in m])), dtype=torch.long)
        )
        self.consequents = nn.Parameter(torch.zeros(self.n_rules, n_inputs + 1, dtype=DTYPE))

    @property
    def memberships(self) -> list[MembershipFunction]:
        """The membership functions of each input, in input order."""
        return [cast(MembershipFunction, mf) for mf in self.mfs]

    @property
    def n_rules(self) -> int:
        return int(np.prod(self.mfs_per_input))

    def scale(self, x: torch.Tensor) -> torch.Tensor:
        """Inputs in their range -> [0, 1]."""
        x = torch.as_tensor(x, dtype=DTYPE)
        if x.ndim == 1 and self.n_inputs == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"x must have shape (B, {self.n_inputs}), got {tuple(x.shape)}")
        return (x - self.lo) / (self.hi - self.lo)

    def normalized_strengths(self, z: torch.Tensor) -> torch.Tensor:
        """``w̄`` of the scaled inputs ``z`` ``(B, n_inputs)``, shape ``(B, R)``."""
        w = torch.ones(z.shape[0], self.n_rules, dtype=DTYPE)
        for j, mf in enumerate(self.memberships):
            w = w * mf(z[:, j])[:, self.rules[:, j]]
        total = w.sum(dim=1, keepdim=True)
        return w / torch.clamp(total, min=1e-300)

    def design_matrix(self, x: torch.Tensor) -> torch.Tensor:
        """``Φ`` with ``ŷ = Φ θ``, ``θ = consequents.flatten()``, shape ``(B, R (n+1))``."""
        z = self.scale(x)
        wn = self.normalized_strengths(z)
        ones = torch.ones(z.shape[0], 1, dtype=DTYPE)
        zz = torch.cat([ones, z], dim=1)  # (B, n+1)
        return (wn[:, :, None] * zz[:, None, :]).reshape(z.shape[0], -1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``ŷ`` of shape ``(B,)``."""
        return self.design_matrix(x) @ self.consequents.reshape(-1)

    def predict(self, x: Any) -> np.ndarray:
        """NumPy in, NumPy out, no autograd."""
        with torch.no_grad():
            return self.forward(torch.as_tensor(np.asarray(x, dtype=np.float64))).numpy()

    # ---------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "n_inputs": self.n_inputs,
            "mfs_per_input": self.mfs_per_input,
            "mf_type": self.mf_type,
            "input_ranges": [
                [float(a), float(b)] for a, b in zip(self.lo.tolist(), self.hi.tolist(), strict=True)
            ],
            "premises": [mf.params.detach().tolist() for mf in self.memberships],
            "consequents": self.consequents.detach().tolist(),
        }

    def save(self, path: str | Path, extra: dict[str, Any] | None = None) -> None:
        """Write the net as JSON (atomically); ``extra`` adds documentation keys."""
        d = self.to_dict()
        if extra:
            d["meta"] = extra
        atomic_write_text(path, json.dumps(d, indent=1) + "\n")

    @classmethod
    def from_dict(cls, d: Any) -> ANFIS:
        """The net described by a parsed file; :class:`ValueError` unless every entry has the
        exact type and shape the format prescribes (checked before any allocation)."""
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(f"not an ANFIS file of format {FORMAT!r}")
        missing = [
            k
            for k in ("n_inputs", "mfs_per_input", "mf_type", "input_ranges", "premises", "consequents")
            if k not in d
        ]
        if missing:
            raise ValueError(f"corrupt ANFIS file: missing {missing}")
        n = d["n_inputs"]
        if not _is_json_int(n) or not 1 <= n <= MAX_INPUTS:
            raise ValueError(
                f"corrupt ANFIS file: n_inputs must be an integer in [1, {MAX_INPUTS}], got {n!r}"
            )
        m = d["mfs_per_input"]
        if (
            not isinstance(m, list)
            or len(m) != n
            or any(not _is_json_int(k) or not 2 <= k <= MAX_SETS for k in m)
        ):
            raise ValueError(
                f"corrupt ANFIS file: mfs_per_input must be {n} integers in [2, {MAX_SETS}], got {_short(m)}"
            )
        rules = math.prod(m)
        if rules > MAX_RULES:
            raise ValueError(f"corrupt ANFIS file: {m} sets give {rules} rules, more than {MAX_RULES}")
        kind = d["mf_type"]
        if not isinstance(kind, str) or kind not in MF_TYPES:
            raise ValueError(
                f"corrupt ANFIS file: mf_type must be one of {sorted(MF_TYPES)}, got {_short(kind)}"
            )
        ranges = _numbers(d["input_ranges"], (n, 2), "input_ranges")
        premises = d["premises"]
        if not isinstance(premises, list) or len(premises) != n:
            raise ValueError(f"corrupt ANFIS file: premises must be {n} blocks, one per input")
        k = MF_TYPES[kind].n_params
        prem = [_numbers(p, (m[j], k), f"premises[{j}]") for j, p in enumerate(premises)]
        cons = _numbers(d["consequents"], (rules, n + 1), "consequents")
        try:
            net = cls(n, list(m), kind, [tuple(r) for r in ranges.tolist()])
        except ValueError as exc:
            raise ValueError(f"corrupt ANFIS file: {exc}") from exc
        try:
            mfs = [type(mf)(torch.from_numpy(p)) for p, mf in zip(prem, net.memberships, strict=True)]
        except ValueError as exc:  # a zero width: NaN memberships
            raise ValueError(f"corrupt ANFIS file: {exc}") from exc
        with torch.no_grad():
            for mf, checked in zip(net.memberships, mfs, strict=True):
                mf.params.copy_(checked.params)
            net.consequents.copy_(torch.from_numpy(cons))
        points = max(2, min(33, int(4096 ** (1.0 / n))))  # a grid of at most about 4,096 inputs
        axes = [np.linspace(lo, hi, points) for lo, hi in ranges.tolist()]
        grid = np.stack(np.meshgrid(*axes), axis=-1)
        if not np.all(np.isfinite(net.predict(grid.reshape(-1, n)))):
            raise ValueError("corrupt ANFIS file: the net's output is not finite over its input range")
        return net

    @classmethod
    def load(cls, path: str | Path) -> ANFIS:
        """Read a file written by :meth:`save`; ``ValueError`` if it is not one (too large, not
        JSON, nested too deeply, wrong types, shapes or sizes, non-finite numbers)."""
        d = read_json(path, MAX_FILE_BYTES)
        try:
            return cls.from_dict(d)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc


def _is_int(v: Any) -> bool:
    """An integer (Python or NumPy), not a bool."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _is_json_int(v: Any) -> bool:
    """An integer literal of the JSON file: exactly ``int`` (``true``, ``1.0``, ``"1"`` are not)."""
    return type(v) is int


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


def _numbers(obj: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    """A ``rows × cols`` list of lists of JSON numbers as a float64 array; ``ValueError`` if the
    nesting, the lengths or a type differ (no strings or booleans coerced to numbers)."""
    rows, cols = shape
    if not isinstance(obj, list) or len(obj) != rows:
        raise ValueError(f"corrupt ANFIS file: {name} must be a list of {rows} rows")
    for i, row in enumerate(obj):
        if not isinstance(row, list) or len(row) != cols:
            raise ValueError(f"corrupt ANFIS file: {name}[{i}] must be a list of {cols} numbers")
        for v in row:
            if type(v) not in (int, float):
                raise ValueError(f"corrupt ANFIS file: {name}[{i}] holds {_short(v)}, not a number")
    try:
        out = np.array(obj, dtype=np.float64)
    except OverflowError as exc:  # an integer literal beyond the float range
        raise ValueError(f"corrupt ANFIS file: {name} holds a number out of range") from exc
    if not np.all(np.isfinite(out)):
        raise ValueError(f"corrupt ANFIS file: {name} holds non-finite numbers")
    return out
