"""Result files: one scored row under one variant, in a versioned JSON schema.

A result file is what a user submits: the benchmark's id and version, the row's name and
settings, the variant, the env options it ran with, the task seeds, the per-episode records, the
summary, the package versions and the commit. A leaderboard is rendered from a folder of them
(:func:`load_results`), so a user's row joins the shipped rows without re-running them. A file of
another schema, or of another version of the benchmark, is refused with a message that says so.

    from baselines.scoring.results import write_result
    write_result(score(MyPolicy(), name="mine"), "results/")   # results/mine.nominal.json
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_text, read_json
from redundant_env.provenance import git_commit, versions

from .score import Score
from .spec import V1_BENCHMARK, BenchmarkSpec, benchmark

__all__ = [
    "SCHEMA",
    "ResultError",
    "join_results",
    "load_results",
    "read_result",
    "result_record",
    "write_result",
]

#: The schema's name and version; a reader refuses any other.
SCHEMA = "redundant-puma-result/1"
#: The largest result file read (bytes).
MAX_BYTES = 64 * 1024 * 1024
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}$")
_REQUIRED = ("schema", "benchmark", "row", "variant", "seeds", "episodes", "summary")


class ResultError(ValueError):
    """A result file that cannot join the leaderboard (its path and the reason in the message)."""


def _clean(x: Any) -> Any:
    """JSON-safe: numpy scalars as Python numbers, non-finite floats as ``None``."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def result_record(s: Score, commit: bool = True) -> dict[str, Any]:
    """The result file's content for the score ``s`` (``commit=False``: without the machine's
    git commit and versions, for files that must be a pure function of the code)."""
    rec: dict[str, Any] = {
        "schema": SCHEMA,
        "benchmark": s.benchmark.key(),
        "row": s.row,
        "variant": s.variant,
        "settings": s.settings,
        "env_kwargs": s.env_kwargs,
        "seeds": s.seeds,
        "train_seeds": s.train_seeds,
        "summary": s.summary,
        "episodes": s.episodes,
    }
    if commit:
        rec["provenance"] = {"git_commit": git_commit(), "versions": versions()}
    return _clean(rec)


def write_result(s: Score, folder: str | os.PathLike, commit: bool = True) -> Path:
    """Write the result file ``<folder>/<row>.<variant>.json`` atomically (a temporary file,
    then a rename: an existing file is replaced whole or not at all); returns its path."""
    if not _NAME.match(s.row):
        raise ValueError(
            f"a row's name must be letters, digits and _.+- (at most 100, not starting with one of "
            f"_.+-) to name its file; got {s.row!r}"
        )
    out = Path(folder) / f"{s.row}.{s.variant}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(result_record(s, commit), indent=1) + "\n")
    return out


def read_result(path: str | os.PathLike, spec: BenchmarkSpec | None = None) -> dict[str, Any]:
    """One result file, checked: its schema, its benchmark and version (``spec``, or the one it
    names), its variant and its records; :class:`ResultError` naming the file and the reason."""
    p = Path(path)
    try:
        rec = read_json(p, MAX_BYTES)
    except (OSError, ValueError) as e:
        raise ResultError(f"{p}: not a readable result file ({e})") from e
    if not isinstance(rec, dict) or rec.get("schema") != SCHEMA:
        got = rec.get("schema") if isinstance(rec, dict) else type(rec).__name__
        raise ResultError(f"{p}: schema {got!r}, expected {SCHEMA!r}")
    missing = [k for k in _REQUIRED if k not in rec]
    if missing:
        raise ResultError(f"{p}: missing {', '.join(missing)}")
    b = rec["benchmark"]
    try:
        target = spec or benchmark(str(b.get("id")))
    except ValueError as e:
        raise ResultError(f"{p}: {e}") from e
    if (b.get("id"), b.get("version")) != (target.id, target.version):
        raise ResultError(
            f"{p}: scored on {b.get('id')} version {b.get('version')}, but this leaderboard is "
            f"{target.id} version {target.version}: its scores are not comparable; score the row again"
        )
    if rec["variant"] not in target.variants:
        raise ResultError(f"{p}: unknown variant {rec['variant']!r}; known: {', '.join(target.variants)}")
    eps = rec["episodes"]
    if not isinstance(eps, list) or not eps or not all(isinstance(e, dict) and "return" in e for e in eps):
        raise ResultError(f"{p}: episodes must be a non-empty list of records with a return")
    return rec


def load_results(folder: str | os.PathLike, spec: BenchmarkSpec) -> dict[str, dict[str, dict[str, Any]]]:
    """Every result file ``*.json`` of ``folder`` (not ``*.run.json``): ``{row: {variant: record}}``;
    :class:`ResultError` for a bad file or two files of one row and variant."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for p in sorted(Path(folder).glob("*.json")):
        if p.name.endswith(".run.json"):
            continue
        rec = read_result(p, spec)
        row, var = rec["row"], rec["variant"]
        if var in out.setdefault(row, {}):
            raise ResultError(f"{p}: a second result of row {row!r} under {var!r}")
        out[row][var] = rec
    return out


def join_results(
    folder: Path,
    variant: str,
    sets: dict[str, dict[str, list[dict[str, Any]]]],
    seeds_of: dict[str, list[int]],
) -> list[str]:
    """Add the rows of the result files in ``folder`` (scored under ``variant`` on every
    leaderboard task) to ``sets``, split by task seed as the run splits them; their names."""
    added = []
    for row, by_variant in load_results(folder, V1_BENCHMARK).items():
        rec = by_variant.get(variant)
        if rec is None:
            continue
        if row in sets["A"]:
            raise ResultError(f"{folder}: a result file names the row {row!r}, which this run scores itself")
        if sorted(rec["seeds"]) != sorted(V1_BENCHMARK.seeds):
            raise ResultError(
                f"{folder}: row {row!r} was scored on {len(rec['seeds'])} tasks; the leaderboard needs its "
                f"{len(V1_BENCHMARK.seeds)} (score it without --tasks)"
            )
        for set_name, seeds in V1_BENCHMARK.task_sets.items():
            inside = set(seeds)
            sets[set_name][row] = [e for e in rec["episodes"] if e["task_seed"] in inside]
        if rec.get("train_seeds"):
            seeds_of[row] = [int(s) for s in rec["train_seeds"]]
        added.append(row)
    return added
