"""The table of a task's upper references (``python -m redundant_env.tasks.ceiling_table``).

``redundant_env/data/v1_ceiling.npz``: the leaderboard's test tasks and the train tasks the
sweeps use, the static bound (:func:`.ceiling.static_bound`) and the DP ceiling
(:func:`.ceiling_dp.dp_ceiling`) of each, for the nominal episode (1,200 agent steps of 10
control steps of 1 ms); a test rebuilds a sample. The tasks are shared out among ``--workers``
processes (the compiled search, about a second a task per core).

``--suite v2`` writes ``redundant_env/data/v2_ceiling.npz``: the static bound over both
branches, the DP ceiling over both branches and the folds between them (``dp``,
``folds=True`` on :data:`.ceiling_dp.FOLD_GRID`), the DP on the start branch only
(``dp_start``, the same grid) and the number of branch switches of the two-branch plan and the
time of its first (``switches``, ``first_switch`` s, NaN without one): about 3 s a task.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..files import atomic_path
from .ceiling import path_static_bound, static_bound
from .ceiling_dp import FOLD_GRID, _recursion, branch_switches, dp_ceiling, dp_plan
from .suite_table import SUITES, V2_SUITE, task_setup

__all__ = ["CEILING_PATH", "V2_CEILING_PATH", "build", "load_ceiling", "main"]

CEILING_PATH = Path(__file__).resolve().parents[1] / "data" / "v1_ceiling.npz"
V2_CEILING_PATH = CEILING_PATH.with_name("v2_ceiling.npz")
#: the columns of each suite's table (after ``seeds``)
_KINDS = {"v1": ("static", "dp"), "v2": ("static", "dp", "dp_start", "switches", "first_switch")}


def _references(seed: int) -> tuple[float, ...]:
    return static_bound(seed), dp_ceiling(seed)


def _references_v2(seed: int, steps: int = 1200, agent_dt: float = 0.01) -> tuple[float, ...]:
    """A v2 task's references: static bound, two-branch DP, start-branch DP, the plan's
    switches and its first switch's time."""
    task, setup = task_setup(seed, suite=V2_SUITE)
    x = task.path.desired(np.arange(steps + 1) * agent_dt)[0]
    q0 = np.asarray(setup.q_start)
    dp, plan = dp_plan(x, q0, agent_dt, grid=FOLD_GRID, folds=True)
    start = _recursion(x, q0, agent_dt, grid=FOLD_GRID)[0]
    sw = branch_switches(plan, agent_dt)
    first = float(sw[0]) if sw.size else float("nan")
    return path_static_bound(task.path, steps), dp, start, float(sw.size), first


def build(seeds: list[int], workers: int = 1, suite: str = "v1") -> dict[str, NDArray[Any]]:
    """The table's arrays: ``seeds`` and each one's references (``static`` bound, ``dp``
    ceiling, and on v2 the rest of :data:`_KINDS`), over ``workers`` processes (1: in this one)."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    fn = _references if suite == "v1" else _references_v2
    if workers == 1:
        rows = [fn(s) for s in seeds]
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            rows = list(pool.map(fn, seeds, chunksize=max(1, len(seeds) // (4 * workers))))
    out: dict[str, NDArray[Any]] = {"seeds": np.array(seeds, np.int64)}
    for k, name in enumerate(_KINDS[suite]):
        out[name] = np.array([r[k] for r in rows])
    return out


def load_ceiling(path: Path | None = None, kind: str = "static", suite: str = "v1") -> dict[int, float]:
    """``{task seed: value}`` of ``suite``'s committed table: ``kind`` ``"static"`` (the bound),
    ``"dp"`` (the DP ceiling; on v2 over both branches) or on v2 ``"dp_start"``, ``"switches"``,
    ``"first_switch"``."""
    if suite not in _KINDS or kind not in _KINDS[suite]:
        raise ValueError(
            f"kind must be one of {_KINDS.get(suite, _KINDS['v1'])} for suite {suite!r}, got {kind!r}"
        )
    path = (CEILING_PATH if suite == "v1" else V2_CEILING_PATH) if path is None else path
    with np.load(path) as z:
        return {int(s): float(v) for s, v in zip(z["seeds"], z[kind], strict=True)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="The static bounds and DP ceilings of a suite's leaderboard tasks."
    )
    ap.add_argument("--suite", choices=sorted(_KINDS), default="v1")
    ap.add_argument(
        "--tasks", type=int, default=60, help="the first N test tasks (default: the leaderboard's 60)"
    )
    ap.add_argument("--train", type=int, default=32, help="and the first N train tasks (the sweeps' 32)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: the cores)")
    ap.add_argument("--out", type=Path, default=None, help="default: the suite's committed table")
    a = ap.parse_args(argv)
    splits = SUITES[a.suite].splits
    a.out = (CEILING_PATH if a.suite == "v1" else V2_CEILING_PATH) if a.out is None else a.out
    for name in ("tasks", "train"):
        lo_, hi_ = splits["test" if name == "tasks" else "train"]
        if not 0 <= getattr(a, name) <= hi_ - lo_:
            raise SystemExit(f"--{name} must be between 0 and its split's size, got {getattr(a, name)}")
    t0 = time.perf_counter()
    lo, tr = splits["test"][0], splits["train"][0]
    table = build(list(range(lo, lo + a.tasks)) + list(range(tr, tr + a.train)), a.workers, a.suite)
    with atomic_path(a.out) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **table)  # type: ignore[arg-type]
    test = {
        k: np.sort(table[k][: a.tasks])[a.tasks // 4 : a.tasks - a.tasks // 4].mean()
        for k in ("static", "dp")
    }
    print(
        f"{a.out}: {a.tasks} test and {a.train} train tasks in {time.perf_counter() - t0:.0f} s "
        f"({a.workers} processes); the test tasks' IQM: static bound {test['static']:.1f}, "
        f"DP ceiling {test['dp']:.1f}"
    )
    if a.suite == "v2":
        n = a.tasks
        start = np.sort(table["dp_start"][:n])[n // 4 : n - n // 4].mean()
        sw, first = table["switches"][:n], table["first_switch"][:n]
        print(
            f"  start branch only: DP IQM {start:.1f}; the two-branch plan switches on {int((sw > 0).sum())} "
            f"of {n} test tasks (first switch at {np.nanmin(first) if (sw > 0).any() else float('nan'):.2f}"
            f"–{np.nanmax(first) if (sw > 0).any() else float('nan'):.2f} s), more than once on "
            f"{int((sw > 1).sum())}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
