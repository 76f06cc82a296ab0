"""``RedundantPuma-v2``'s leaderboard (``python -m baselines.scoring.v2_benchmark evaluate``) and
its sweep (``… sweep``).

``evaluate`` scores every row of :func:`~baselines.scoring.v2_scoring.v2_rows` on the
benchmark's 60 test tasks (:data:`~baselines.scoring.spec.V2_BENCHMARK`, two sets of 30) under
real sensing, and writes ``leaderboards/RedundantPuma-v2.json`` and ``.md``: per row the return's
IQM with its CI and the IQM of the per-task ratios to the task's two-branch DP ceiling
(``redundant_env/data/v2_ceiling.npz``) with its CI; the ranking on each set; the same ratio on
the tasks where the ceiling's plan passes the fold and on those where it does not; and how far
below the best feedback classical row each hand-made rule stays.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from redundant_env.files import atomic_write_group
from redundant_env.provenance import RUN_SUFFIX, run_record
from redundant_env.tasks.ceiling_table import load_ceiling

from .metrics import iqm
from .scorer import rollout
from .spec import V2_BENCHMARK
from .stats import iqm_interval, score_matrix
from .v1_scoring import summarize_row
from .v2_scoring import RULES, V2_ID, sweep, v2_rows

__all__ = ["agent_claims", "evaluate", "main", "rules_below"]

#: rows that are neither methods nor rules: the floor and the learned rows trained elsewhere
_FLOORS = ("no-avoidance", "random")


def _episodes(
    runs: list[tuple[int | None, Any]], seeds: Sequence[int], **env_kwargs: Any
) -> list[dict[str, Any]]:
    """The episodes of a row's runs (one policy, or one per training seed, tagged ``train_seed``)
    under ``env_kwargs`` (a variant's options)."""
    out: list[dict[str, Any]] = []
    for seed, policy in runs:
        eps = rollout(policy, seeds, env_id=V2_ID, **env_kwargs)
        out += eps if seed is None else [{**e, "train_seed": seed} for e in eps]
    return out


def _ratio(episodes: list[dict[str, Any]], ceiling: dict[int, float], tasks: set[int]) -> list[float]:
    """``[IQM, lo, hi]`` of ``100 · return / ceiling`` over the episodes on ``tasks``."""
    eps = [e for e in episodes if int(e["task_seed"]) in tasks]
    if not eps:
        return [float("nan")] * 3
    m = score_matrix(eps)
    ts = sorted({int(e["task_seed"]) for e in eps})
    return list(iqm_interval(100.0 * m / np.array([ceiling[t] for t in ts])))


def _score_row(
    load: Any, seeds: Sequence[int], dp: dict[int, float], switching: set[int]
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A row's summary on ``seeds`` (with the % of ceiling on the switching and the staying tasks
    and, for a feedback row, its IQM under exact sensing) and its episodes."""
    runs = load()
    eps = _episodes(runs, seeds)
    row = summarize_row(eps, None, dp)
    if row["information"] == "feedback":  # privileged rows read the true state anyway
        exact = _episodes(runs, seeds, **V2_BENCHMARK.variant("exact-sensing").env_kwargs)
        row["exact_sensing"] = summarize_row(exact, None, dp)["return_iqm"]
    row["ceiling_pct_switching"] = _ratio(eps, dp, switching)
    row["ceiling_pct_staying"] = _ratio(eps, dp, set(seeds) - switching)
    return row, eps


def evaluate(out: Path, names: Sequence[str] | None = None) -> dict[str, Any]:
    """Score the rows (``names``: a subset) and write the leaderboard (see the module)."""
    b = V2_BENCHMARK
    dp = load_ceiling(kind="dp", suite="v2")
    start = load_ceiling(kind="dp_start", suite="v2")
    switches = load_ceiling(kind="switches", suite="v2")
    seeds = b.seeds
    switching = {s for s in seeds if switches[s] > 0}
    result: dict[str, Any] = {
        "benchmark": b.key(),
        "task_seeds": [seeds[0], seeds[-1]],
        "ceiling": {
            "dp_iqm": float(iqm(np.array([dp[s] for s in seeds]))),
            "dp_start_iqm": float(iqm(np.array([start[s] for s in seeds]))),
            "switching_tasks": sorted(switching),
        },
        "rows": {},
        "sets": {k: {} for k in b.task_sets},
        "failed": {},
    }
    loaders = v2_rows()
    for name, load in loaders.items():
        if names is not None and name not in names:
            continue
        t0 = time.perf_counter()
        try:
            row, eps = _score_row(load, seeds, dp, switching)
        except Exception as exc:  # a row fails alone
            result["failed"][name] = f"{type(exc).__name__}: {exc}"
            continue
        result["rows"][name] = row
        for k, ts in b.task_sets.items():
            result["sets"][k][name] = float(
                iqm(score_matrix([e for e in eps if e["task_seed"] in ts]).ravel())
            )
        print(f"{name:22s} IQM {row['return_iqm']:8.1f}  {row.get('ceiling_pct', float('nan')):5.1f} % "
              f"of ceiling  ({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
    result["rules"] = rules_below(result["rows"], RULES)
    claims = agent_claims(result["rows"])
    if any(n not in ("ppo", "sac", "td3") for n in claims):  # v2's own agents (v1's are known to lose)
        result["agent_claims"] = claims
    command = "python -m baselines.scoring.v2_benchmark evaluate"
    from .v2_tables import markdown

    atomic_write_group(
        out,
        V2_ID,
        {
            f"{V2_ID}.json": json.dumps(result, indent=1),
            f"{V2_ID}.md": "\n".join(markdown(result, command)) + "\n",
            f"{V2_ID}{RUN_SUFFIX}": json.dumps(run_record(command), indent=1) + "\n",
        },
    )
    return result


def rules_below(rows: dict[str, dict[str, Any]], rules: Sequence[str]) -> dict[str, Any]:
    """The best feedback classical row of ``rows`` (neither one of the ``rules``, a floor, nor a
    learned row) and each rule's IQM as a percentage below it."""
    methods = {n: r for n, r in _classical(rows).items() if n not in rules}
    if not methods:
        return {}
    best = max(methods, key=lambda n: methods[n]["return_iqm"])
    top = methods[best]["return_iqm"]
    below = {n: 100.0 * (1.0 - rows[n]["return_iqm"] / top) for n in rules if n in rows}
    return {"best_classical": best, "best_iqm": top, "percent_below": below}


def _learned(name: str, row: dict[str, Any]) -> bool:
    """A row trained elsewhere or by learning: an agent (training seeds as strata) or v1's nets."""
    return "seed_iqms" in row or "-v1" in name


def _classical(rows: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The feedback classical rows (rules included): neither privileged, a floor nor learned."""
    return {
        n: r
        for n, r in rows.items()
        if r["information"] == "feedback" and n not in _FLOORS and not _learned(n, r)
    }


def agent_claims(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per agent row: against every feedback classical row, whether the agent's return CI lies
    wholly above the row's (``"above"``), wholly below (``"below"``) or overlaps (``"overlap"``);
    ``above_all``: above every one. The CIs resample the tasks and the agent's training seeds."""
    classical = _classical(rows)
    out: dict[str, Any] = {}
    for name, row in rows.items():
        if "seed_iqms" not in row:
            continue
        lo, hi = row["return_ci"]
        vs = {}
        for c, r in classical.items():
            clo, chi = r["return_ci"]
            vs[c] = "above" if lo > chi else ("below" if hi < clo else "overlap")
        worst = min(row["seed_iqms"].values())
        out[name] = {"against": vs, "above_all": all(v == "above" for v in vs.values()), "worst_seed": worst}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.scoring.v2_benchmark", description=__doc__.split("\n")[0]
    )
    ap.add_argument("command", choices=["sweep", "evaluate"])
    ap.add_argument("--episodes", type=int, default=32, help="sweep: train tasks per setting")
    ap.add_argument("--rows", nargs="+", default=None, metavar="NAME", help="only these rows")
    ap.add_argument("--out", type=Path, default=Path("leaderboards"))
    a = ap.parse_args(argv)
    if a.command == "sweep":
        sweep(a.episodes, a.out, a.rows)
    else:
        evaluate(a.out, a.rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
