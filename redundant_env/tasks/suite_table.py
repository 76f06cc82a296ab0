"""The built tasks of the suites' splits (``RedundantPuma-v1``, ``-v2``): a table, so that a
reset is a lookup.

Building a task of :mod:`redundant_env.tasks.suite` (placement, crossings, the traced-back start) takes
10–80 ms, far more than the steps of an episode. ``python -m redundant_env.tasks.suite_table --build``
builds every seed of both splits for the nominal model once (nominal and perturbed variants
share the path and the start; the table keeps the perturbation's draws) into
:data:`TABLE_PATH`, plain float arrays read without pickle. :func:`task_setup` returns a seed's
task from the table (rebuilt once per process, then cached), or builds it where the table does
not hold it (another seed, another controller model). ``tests/test_suite.py`` rebuilds a sample
and compares it bit for bit. A suite is a :class:`Suite` (:data:`V1_SUITE`, :data:`V2_SUITE`:
its sampler, splits, families and file); ``--suite v2`` builds v2's table.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..engine import pack_params
from ..engine.paths import FourierCurve
from ..files import atomic_path
from ..robot.kinematics import forward_kinematics
from ..robot.params import PumaParams
from . import suite_v2
from .circle import TaskConfig, TaskSetup
from .suite import EPISODE_SECONDS, FAMILIES, SPLITS, SuiteTask, make_suite_setup, sample_task

__all__ = [
    "SUITES",
    "TABLE_PATH",
    "V1_SUITE",
    "V2_SUITE",
    "Suite",
    "build_table",
    "load_table",
    "main",
    "task_setup",
]

Array = NDArray[np.float64]

#: The built tasks of both splits for the nominal model
#: (``python -m redundant_env.tasks.suite_table --build``).
TABLE_PATH = Path(__file__).resolve().parents[1] / "data" / "v1_tasks.npz"
#: v2's table (``python -m redundant_env.tasks.suite_table --build --suite v2``).
V2_TABLE_PATH = TABLE_PATH.with_name("v2_tasks.npz")
_NOMINAL = PumaParams()
#: The command that rebuilds the table.
REBUILD = "python -m redundant_env.tasks.suite_table --build"
_HARMONICS = {"circle": 1, "ellipse": 1, "figure-eight": 2, "fourier": 3, "drift": 3}
#: Columns of the table: name -> width (the coefficient block is 3 harmonics × (a, b) × 2).
_COLUMNS = {
    "family": 1, "center": 2, "coefficients": 12, "period": 1, "phase0": 1, "direction": 1,
    "polar_angle": 1, "depth": 1, "t_first": 1, "offset": 1, "mass_factors": 3, "payload": 1,
    "q_singular": 3, "q_tangent": 3, "q_start": 3, "qd_start": 3,
}  # fmt: skip


@dataclass(frozen=True, eq=False)
class Suite:
    """A task suite whose tasks a table holds: its ``name`` (``--suite``), sampler ``(seed,
    perturbed, params) -> SuiteTask``, ``splits`` (seed ranges), path ``families`` (the table's
    family codes) and the table's ``columns`` (name -> width)."""

    name: str
    sample: Callable[..., SuiteTask]
    splits: dict[str, tuple[int, int]]
    families: tuple[str, ...]
    columns: dict[str, int]

    @property
    def path(self) -> Path:
        """Its committed table (read at call time: a test may point it elsewhere)."""
        return TABLE_PATH if self.name == "v1" else V2_TABLE_PATH

    @property
    def rebuild(self) -> str:
        """The command that rebuilds its table."""
        return REBUILD if self.name == "v1" else f"{REBUILD} --suite {self.name}"


#: v1's suite (:mod:`.suite`); v2's (:mod:`.suite_v2`: v1's columns and the placement's turn).
V1_SUITE = Suite("v1", sample_task, SPLITS, FAMILIES, _COLUMNS)
V2_SUITE = Suite(
    "v2", suite_v2.sample_task, suite_v2.SPLITS, suite_v2.FAMILIES_V2, {**_COLUMNS, "rotation": 1}
)
SUITES = {s.name: s for s in (V1_SUITE, V2_SUITE)}


def _table_row(seed: int, suite: Suite = V1_SUITE) -> Array:
    """One table row: the nominal and perturbed task of ``seed`` share all but the plant."""
    p = PumaParams()
    nominal, perturbed = suite.sample(seed, False, p), suite.sample(seed, True, p)
    st = make_suite_setup(nominal, p)
    coef = np.zeros(12)
    flat = np.array(nominal.path.coefficients, dtype=float).reshape(-1)
    coef[: flat.size] = flat
    cells = [
        [suite.families.index(nominal.family)], nominal.path.center, coef, [nominal.path.period],
        [nominal.path.phase0], [nominal.path.direction], [nominal.polar_angle], [nominal.depth],
        [nominal.t_first], [nominal.offset], perturbed.mass_factors, [perturbed.payload],
        st.q_singular, st.q_tangent, st.q_start, st.qd_start,
    ]  # fmt: skip
    if "rotation" in suite.columns:
        cells.append([nominal.rotation])
    return np.concatenate([np.asarray(c, dtype=float) for c in cells])


def build_table(
    seeds: list[int] | None = None, workers: int = 2, suite: Suite = V1_SUITE
) -> dict[str, Array]:
    """The table of ``seeds`` (default: both splits of ``suite``), built in ``workers`` processes."""
    import multiprocessing

    seeds = [s for lo, hi in suite.splits.values() for s in range(lo, hi)] if seeds is None else list(seeds)
    if workers > 1:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            rows = pool.starmap(_table_row, [(s, suite) for s in seeds], chunksize=25)
    else:
        rows = [_table_row(s, suite) for s in seeds]
    return {
        "seeds": np.array(seeds, dtype=np.int64),
        "rows": np.array(rows),
        "model": pack_params(PumaParams()),
    }


@functools.lru_cache(maxsize=4)
def load_table(
    path: Path | None = None, suite: Suite = V1_SUITE
) -> tuple[dict[int, int], Array, Array] | None:
    """``(seed -> row index, rows, model row)`` of ``suite``'s table at ``path`` (default
    :attr:`Suite.path`), or ``None`` if it is absent; ``ValueError`` if it is damaged."""
    path = suite.path if path is None else path
    if not path.exists():
        return None
    damaged = f"{path}: the {suite.name} task table is damaged ({{}}); rebuild it with {suite.rebuild}"
    try:
        with np.load(path, allow_pickle=False) as z:
            seeds, rows, model = z["seeds"], z["rows"], z["model"]
    except Exception as exc:  # BadZipFile, EOFError, KeyError, an object array (pickle), ...
        raise ValueError(damaged.format(f"{type(exc).__name__}: {exc}")) from exc
    width, model_width = sum(suite.columns.values()), pack_params(_NOMINAL).size
    if (
        seeds.ndim != 1
        or seeds.dtype.kind not in "iu"
        or rows.dtype.kind != "f"
        or rows.shape != (seeds.size, width)
        or model.dtype.kind != "f"
        or model.shape != (model_width,)
        or np.unique(seeds).size != seeds.size
        or not (np.all(np.isfinite(rows)) and np.all(np.isfinite(model)))
    ):
        raise ValueError(damaged.format("wrong shapes, types or values"))
    families = rows[:, 0]
    if not np.all((families >= 0) & (families < len(suite.families)) & (families == np.round(families))):
        raise ValueError(damaged.format("a path family out of range"))
    return {int(s): i for i, s in enumerate(seeds)}, rows, model


@functools.lru_cache(maxsize=16384)
def _table_task(seed: int, perturbed: bool, suite: Suite = V1_SUITE) -> tuple[SuiteTask, TaskSetup]:
    """The task of a seed of the table, rebuilt once per process (then a cache hit)."""
    table = load_table(None, suite)
    assert table is not None
    return _from_row(seed, table[1][table[0][seed]], perturbed, suite)


def _from_row(seed: int, row: Array, perturbed: bool, suite: Suite = V1_SUITE) -> tuple[SuiteTask, TaskSetup]:
    c: dict[str, Array] = {}
    k = 0
    for name, width in suite.columns.items():
        c[name], k = row[k : k + width], k + width
    family = suite.families[int(c["family"][0])]
    coef = c["coefficients"].reshape(3, 2, 2)[: _HARMONICS[family]]
    pairs = tuple((tuple(float(v) for v in a), tuple(float(v) for v in b)) for a, b in coef)
    path = FourierCurve(
        (float(c["center"][0]), float(c["center"][1])), pairs, float(c["period"][0]),  # type: ignore[arg-type]
        float(c["phase0"][0]), int(c["direction"][0]),
    )  # fmt: skip
    factors = tuple(float(f) for f in c["mass_factors"]) if perturbed else (1.0, 1.0, 1.0)
    task = SuiteTask(
        seed, family, path, float(c["polar_angle"][0]), float(c["depth"][0]), float(c["t_first"][0]),
        float(c["offset"][0]), factors, float(c["payload"][0]) if perturbed else 0.0,  # type: ignore[arg-type]
        float(c["rotation"][0]) if "rotation" in c else 0.0,
    )  # fmt: skip
    arrays = [c[n].copy() for n in ("q_singular", "q_tangent", "q_start", "qd_start")]
    q0, q_tan, q_start, qd_start = arrays
    x0 = forward_kinematics(q0, _NOMINAL)
    for arr in (*arrays, x0):
        arr.setflags(write=False)
    cfg = TaskConfig(period=path.period, t_tangent=task.t_first, duration=EPISODE_SECONDS)
    return task, TaskSetup(path, q0, x0, q_tan, q_start, qd_start, EPISODE_SECONDS, cfg)  # type: ignore[arg-type]


def task_setup(
    seed: int,
    perturbed: bool = False,
    params: PumaParams | None = None,
    backend: str = "auto",
    suite: Suite = V1_SUITE,
) -> tuple[SuiteTask, TaskSetup]:
    """The task of ``seed`` of ``suite`` and its start: from the table where it holds the seed
    for this model (a lookup), else built (its sampler, :func:`make_suite_setup`)."""
    p = PumaParams() if params is None else params
    table = load_table(None, suite)
    if table is not None and seed in table[0] and np.array_equal(pack_params(p), table[2]):
        return _table_task(int(seed), bool(perturbed), suite)
    task = suite.sample(seed, perturbed, p)
    return task, make_suite_setup(task, p, backend)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Build a suite's task table (both splits, nominal model).")
    ap.add_argument("--build", action="store_true", required=True)
    ap.add_argument("--suite", choices=sorted(SUITES), default="v1")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="default: the suite's committed table")
    a = ap.parse_args(argv)
    suite = SUITES[a.suite]
    a.out = suite.path if a.out is None else a.out
    t0 = time.perf_counter()
    table = build_table(workers=a.workers, suite=suite)
    with atomic_path(a.out) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **table)  # type: ignore[arg-type]
    print(f"{a.out}: {table['seeds'].size} tasks in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
