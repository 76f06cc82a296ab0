"""The obstacle variant of ``RedundantPuma-v2``: one or two discs per task, built once into a table.

``python -m redundant_env.tasks.obstacles`` writes ``redundant_env/data/v2_obstacles.npz``: for
the first ``--tasks`` test and ``--train`` train tasks of v2's suite that admit a placement (in
seed order; the build tries ``--extra`` times as many seeds and says which it left out), the
discs of each, the
number of draws it took, and the task's DP ceiling over the collision-free configurations of
both branches and the folds between them (``dp``), on the start branch only (``dp_start``),
the switches of the two-branch plan and the time of its first (``switches``,
``first_switch``), as :mod:`.ceiling_table` has them for the plain suite.

**The draw** (:func:`draw_discs`, from the task's seed, a stream of its own: the task itself is
v2's). The number of discs is 1 or 2 (even odds). Each disc is placed against the start
branch's static-maximum configuration (the configuration of largest ``h / h_max`` less the
joint barrier on the start elbow branch, at the tool point of that instant) at a time drawn in
[2, 11] s (a second disc at least 2 s from the first): on the upper arm or the forearm (even
odds), at a fraction U(0.3, 0.9) of the link from its inner end, on either side, radius
ρ ~ U(0.03, 0.06) m, its rim 5 mm into the link's capsule: holding that configuration would be
a contact. A placement counts if the start configuration clears the disc by more than the
barrier's start (:data:`~redundant_env.robot.obstacles.CLEARANCE_START`), the tool's path
(every agent step's ``x_d`` as a point) clears it by at least 1.5 cm and it lies off the
shoulder; each disc tries up to :data:`PLACEMENT_TRIES` placements (time, link, point, side
and radius drawn afresh). A draw is kept if a collision-free plan exists: the two-branch DP over
collision-free configurations has a finite value. Otherwise the task draws again (at most
:data:`MAX_DRAWS` times; a task with none kept is left out of the table, and the build says so).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..files import atomic_path
from ..robot.obstacles import CLEARANCE_START, LINK_RADIUS, MAX_DISCS, clearance, link_points
from .ceiling_dp import FOLD_GRID, _recursion, branch_switches, dp_plan
from .suite_table import V2_SUITE, task_setup

__all__ = ["MAX_DRAWS", "OBSTACLES_PATH", "build", "draw_discs", "load_obstacles", "main", "obstacle_task"]

Array = NDArray[np.float64]
OBSTACLES_PATH = Path(__file__).resolve().parents[1] / "data" / "v2_obstacles.npz"
#: draws tried per task before it is left out
MAX_DRAWS = 8
#: the tool path's least clearance from a disc, m
PATH_CLEARANCE = 0.015
#: how far a disc's rim reaches into the link's capsule at the placing configuration, m
OVERLAP = 0.005
#: placements tried per disc (a time, a link, a point, a side, a radius each)
PLACEMENT_TRIES = 50
STEPS, AGENT_DT = 1200, 0.01
#: the table's columns beyond ``seeds`` and ``discs``
COLUMNS = ("draws", "dp", "dp_start", "switches", "first_switch")


def _static_path(x: Array, q0: Array) -> Array:
    """The start branch's static-maximum configuration at each of the tool points ``x``:
    ``(T, 3)`` rad (NaN where the branch cannot reach)."""
    from ..layout import H_MAX
    from ._ceiling_kernel import layers
    from .ceiling import _GEO, _HI, _LO, _WRAPS

    phi = np.linspace(-math.pi, math.pi, FOLD_GRID, endpoint=False)
    q, _n, value = layers(np.ascontiguousarray(x), phi, 0.5, _WRAPS, _GEO, _LO, _HI, H_MAX)
    g0 = int(np.argmin(np.abs((phi - q0.sum() + math.pi) % (2 * math.pi) - math.pi)))
    e0 = int(np.nanargmin([np.abs(q[0, e, g0, :2] - q0[:2]).max() for e in (0, 1)]))
    best = np.max(value[:, e0], axis=1)  # (T, G)
    g = np.argmax(best, axis=1)
    out = q[np.arange(len(x)), e0, g]
    out[~np.isfinite(best[np.arange(len(x)), g])] = np.nan
    return out


def _placement(rng: np.random.Generator, q: Array) -> Array:
    """A disc against the upper arm or the forearm of ``q`` (see the module)."""
    pts = link_points(q)
    k = int(rng.integers(2))  # 0: shoulder → elbow, 1: elbow → wrist
    a, b = pts[k], pts[k + 1]
    u = rng.uniform(0.3, 0.9)
    side = 1.0 if rng.random() < 0.5 else -1.0
    rho = rng.uniform(0.03, 0.06)
    d = (b - a) / np.linalg.norm(b - a)
    normal = np.array([-d[1], d[0]]) * side
    centre = a + u * (b - a) + normal * (rho + LINK_RADIUS - OVERLAP)
    return np.array([centre[0], centre[1], rho])


def _clear(disc: Array, x: Array, q0: Array) -> bool:
    """Whether ``disc`` clears the start ``q0`` by more than the barrier's start, the tool's
    path ``x`` by :data:`PATH_CLEARANCE` and the shoulder by 5 cm."""
    row = np.zeros((MAX_DISCS, 3))
    row[0] = disc
    gap = np.linalg.norm(x - disc[:2], axis=-1) - disc[2] - LINK_RADIUS
    return bool(
        clearance(q0, row)[0] > CLEARANCE_START
        and gap.min() >= PATH_CLEARANCE
        and np.linalg.norm(disc[:2]) > disc[2] + 0.05
    )


def draw_discs(rng: np.random.Generator, static: Array, x: Array, q0: Array) -> Array | None:
    """One draw of a task's discs ``(MAX_DISCS, 3)`` against its start branch's static path
    ``static`` (``(T, 3)``), or ``None`` where a disc found no placement that passes the
    checks before the DP's in :data:`PLACEMENT_TRIES` tries."""
    n = 1 if rng.random() < 0.5 else 2
    times: list[float] = []
    discs = np.zeros((MAX_DISCS, 3))
    for i in range(n):
        for _ in range(PLACEMENT_TRIES):
            t = rng.uniform(2.0, 11.0)
            q = static[round(t / AGENT_DT)]
            if any(abs(t - s) < 2.0 for s in times) or not np.all(np.isfinite(q)):
                continue
            disc = _placement(rng, q)
            if _clear(disc, x, q0):
                discs[i] = disc
                times.append(t)
                break
        else:
            return None
    return discs


def obstacle_task(seed: int) -> tuple[Array | None, int, tuple[float, float, float, float]]:
    """Task ``seed``'s discs (``None``: none kept in :data:`MAX_DRAWS` draws), the draws it took
    and its references ``(dp, dp_start, switches, first_switch)`` (see the module)."""
    _task, setup = task_setup(seed, suite=V2_SUITE)
    x = setup.task.desired(np.arange(STEPS + 1) * AGENT_DT)[0]
    q0 = np.asarray(setup.q_start)
    static = _static_path(x, q0)
    rng = np.random.default_rng([int(seed), 0xD15C])
    for draw in range(1, MAX_DRAWS + 1):
        discs = draw_discs(rng, static, x, q0)
        if discs is None:
            continue
        with np.errstate(invalid="ignore"):
            dp, plan = dp_plan(x, q0, AGENT_DT, grid=FOLD_GRID, folds=True, discs=discs)
        if not np.isfinite(dp):
            continue
        with np.errstate(invalid="ignore"):
            start = _recursion(x, q0, AGENT_DT, grid=FOLD_GRID, discs=discs)[0]
        sw = branch_switches(plan, AGENT_DT)
        return discs, draw, (dp, start, float(sw.size), float(sw[0]) if sw.size else float("nan"))
    return None, MAX_DRAWS, (float("nan"),) * 4


def build(seeds: list[int], workers: int = 1) -> dict[str, NDArray[Any]]:
    """The table's arrays for ``seeds`` (the tasks with discs kept), over ``workers`` processes."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    if workers == 1:
        rows = [obstacle_task(s) for s in seeds]
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            rows = list(pool.map(obstacle_task, seeds))
    kept = [(s, r) for s, r in zip(seeds, rows, strict=True) if r[0] is not None]
    out: dict[str, NDArray[Any]] = {
        "seeds": np.array([s for s, _ in kept], np.int64),
        "discs": np.array([r[0] for _, r in kept]).reshape(-1, MAX_DISCS, 3),
        "draws": np.array([r[1] for _, r in kept], np.int64),
        "left_out": np.array([s for s, r in zip(seeds, rows, strict=True) if r[0] is None], np.int64),
    }
    for k, name in enumerate(COLUMNS[1:]):
        out[name] = np.array([r[2][k] for _, r in kept])
    return out


def _first(table: dict[str, NDArray[Any]], wanted: dict[str, int]) -> dict[str, NDArray[Any]]:
    """The first ``wanted[split]`` kept tasks of each split of ``table`` (in seed order)."""
    keep = np.zeros(len(table["seeds"]), bool)
    for split, k in wanted.items():
        lo, hi = V2_SUITE.splits[split]
        keep[np.flatnonzero((table["seeds"] >= lo) & (table["seeds"] < hi))[:k]] = True
    out = {k: v[keep] for k, v in table.items() if k != "left_out"}
    out["left_out"] = table["left_out"]
    return out


@cache
def _table(path: str) -> dict[str, NDArray[Any]]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def load_obstacles(path: Path | None = None, kind: str = "discs") -> dict[int, Any]:
    """``{task seed: value}`` of the committed obstacle table: ``kind`` ``"discs"`` (``(2, 3)``
    arrays) or one of :data:`COLUMNS`."""
    if kind != "discs" and kind not in COLUMNS:
        raise ValueError(f"kind must be 'discs' or one of {COLUMNS}, got {kind!r}")
    z = _table(str(OBSTACLES_PATH if path is None else path))
    pairs = zip(z["seeds"], z[kind], strict=True)
    return {int(s): (v.copy() if kind == "discs" else float(v)) for s, v in pairs}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="The obstacle tasks of RedundantPuma-v2 (see the module).")
    ap.add_argument("--tasks", type=int, default=60, help="the first N test tasks (default: the board's 60)")
    ap.add_argument("--train", type=int, default=32, help="and the first N train tasks (the sweeps' 32)")
    ap.add_argument("--extra", type=float, default=1.4, help="seeds tried per task wanted")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=OBSTACLES_PATH)
    a = ap.parse_args(argv)
    sp = V2_SUITE.splits
    for name, split in (("tasks", "test"), ("train", "train")):
        if not 0 <= getattr(a, name) <= sp[split][1] - sp[split][0]:
            raise SystemExit(f"--{name} must be between 0 and its split's size, got {getattr(a, name)}")
    t0 = time.perf_counter()
    tries = {k: math.ceil(a.extra * getattr(a, k)) for k in ("tasks", "train")}
    seeds = list(range(sp["test"][0], sp["test"][0] + tries["tasks"]))
    seeds += list(range(sp["train"][0], sp["train"][0] + tries["train"]))
    table = _first(build(seeds, a.workers), {"test": a.tasks, "train": a.train})
    with atomic_path(a.out) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **table)  # type: ignore[arg-type]
    test = table["seeds"] >= sp["test"][0]
    dp, start, sw = table["dp"][test], table["dp_start"][test], table["switches"][test]
    iq = lambda v: float(np.sort(v)[len(v) // 4 : len(v) - len(v) // 4].mean())  # noqa: E731
    print(
        f"{a.out}: {len(table['seeds'])} of {len(seeds)} tasks kept in {time.perf_counter() - t0:.0f} s "
        f"({a.workers} processes; left out: {table['left_out'].tolist()}); draws per task "
        f"{table['draws'].mean():.2f} (max {table['draws'].max()}); the {int(test.sum())} test tasks: "
        f"DP IQM {iq(dp):.1f}, start branch only {iq(start):.1f}, the plan switches on {int((sw > 0).sum())}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
