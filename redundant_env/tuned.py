"""Tuned settings as data: the best of the committed sweeps, read from ``data/tuned.json``.

``python -m baselines.tuning.sweep`` writes its section (``sweep``: the analytic gradient's ``alpha``,
damped least squares' ``lambda_max`` and ``threshold``, the constant drift's ``constant``) and
``python -m baselines.tuning.control_sweep`` its own (``control_sweep``: the integral law's ``ki`` and
``integral_limit``, the adaptive law's ``adaptation_gain``), each the ``best`` of the results it
writes to ``leaderboards/``; the env's and the baselines' defaults are read from here
(:mod:`redundant_env.layout`). A test checks the file against the committed sweeps.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .files import atomic_write_text

__all__ = ["TUNED", "TUNED_PATH", "read_tuned", "write_tuned"]

#: The file of the tuned settings (package data).
TUNED_PATH = Path(__file__).resolve().parent / "data" / "tuned.json"


def read_tuned(path: Path = TUNED_PATH) -> dict[str, dict[str, float]]:
    """The tuned settings by section; ``ValueError`` naming the file if it is not an object of
    objects of finite numbers."""
    data = json.loads(path.read_text(encoding="utf-8"))
    ok = isinstance(data, dict) and all(
        isinstance(sec, dict)
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < float("inf")
            for v in sec.values()
        )
        for sec in data.values()
    )
    if not ok:
        raise ValueError(f"{path}: not an object of sections of finite numbers")
    return {name: {k: float(v) for k, v in sec.items()} for name, sec in data.items()}


def write_tuned(section: str, values: Mapping[str, Any], path: Path = TUNED_PATH) -> None:
    """Replace ``section`` of the file with ``values`` (numbers), the other sections kept;
    written to a temporary file and renamed."""
    data = read_tuned(path) if path.is_file() else {}
    data[section] = {k: float(v) for k, v in values.items()}
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True) + "\n")


#: The tuned settings of the package (read-only).
TUNED: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {k: MappingProxyType(v) for k, v in read_tuned().items()}
)
