"""The table of a v1 task's upper references (``python -m redundant_env.tasks.ceiling_table``).

``redundant_env/data/v1_ceiling.npz``: the leaderboard's test tasks, the static bound
(:func:`.ceiling.static_bound`) and the DP ceiling (:func:`.ceiling_dp.dp_ceiling`) of each, for
the nominal episode (1,200 agent steps of 10 control steps of 1 ms); a test rebuilds a sample.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..files import atomic_path
from .ceiling import static_bound
from .ceiling_dp import dp_ceiling
from .suite import SPLITS

__all__ = ["CEILING_PATH", "build", "load_ceiling", "main"]

CEILING_PATH = Path(__file__).resolve().parents[1] / "data" / "v1_ceiling.npz"


def build(seeds: list[int]) -> dict[str, NDArray[np.float64]]:
    """The table's arrays: ``seeds``, each one's ``static`` bound and ``dp`` ceiling
    (:func:`.ceiling_dp.dp_ceiling`)."""
    return {
        "seeds": np.array(seeds, np.int64),
        "static": np.array([static_bound(s) for s in seeds]),
        "dp": np.array([dp_ceiling(s) for s in seeds]),
    }


def load_ceiling(path: Path = CEILING_PATH, kind: str = "static") -> dict[int, float]:
    """``{task seed: value}`` of the committed table: ``kind`` ``"static"`` (the bound) or
    ``"dp"`` (the DP ceiling)."""
    if kind not in ("static", "dp"):
        raise ValueError(f"kind must be 'static' or 'dp', got {kind!r}")
    with np.load(path) as z:
        return {int(s): float(v) for s, v in zip(z["seeds"], z[kind], strict=True)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="The static bounds and DP ceilings of v1's leaderboard tasks.")
    ap.add_argument(
        "--tasks", type=int, default=60, help="the first N test tasks (default: the leaderboard's 60)"
    )
    ap.add_argument("--out", type=Path, default=CEILING_PATH)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    lo = SPLITS["test"][0]
    table = build(list(range(lo, lo + a.tasks)))
    with atomic_path(a.out) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **table)  # type: ignore[arg-type]
    middle = {k: np.sort(table[k])[a.tasks // 4 : a.tasks - a.tasks // 4].mean() for k in ("static", "dp")}
    print(
        f"{a.out}: {a.tasks} tasks in {time.perf_counter() - t0:.0f} s; IQM: static bound "
        f"{middle['static']:.1f}, DP ceiling {middle['dp']:.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
