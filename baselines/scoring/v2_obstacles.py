"""``RedundantPuma-v2``'s obstacle variant: its sweep and its leaderboard
(``python -m baselines.scoring.v2_obstacles sweep|evaluate``).

The variant's tasks are the obstacle table's (``redundant_env/data/v2_obstacles.npz``,
:mod:`redundant_env.tasks.obstacles`): ``sweep`` runs every setting of :data:`GRIDS_OBSTACLES`
on its train tasks (``RedundantPuma-v2-obstacles-sweep.md``), ``evaluate`` every row of
:func:`obstacle_rows` at the best settings (:data:`SETTINGS_OBSTACLES`, a test checks that they
agree with the committed sweep) on its test tasks, under real sensing
(``RedundantPuma-v2-obstacles.md``): the return's IQM with its CI, the IQM of the per-task ratios
to the task's DP ceiling over collision-free configurations, the episodes ending early (and
in contact), the ranking on two disjoint halves of the tasks, and each rule's distance below the
best feedback classical row. The rows: every classical row of the plain v2 board but MPPI
(whose rollouts would need the discs), the oracle on the collision-free plan, the
obstacle-aware law (``clearance-gradient``) and the rules, ``clearance-push`` among them.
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
from redundant_env.tasks.obstacles import load_obstacles
from redundant_env.tasks.suite_v2 import SPLITS

from ..obstacle_policies import ClearanceGradientPolicy, ClearancePushPolicy
from ..policies import NoAvoidancePolicy, Policy, RandomPolicy
from .metrics import iqm
from .scorer import rollout
from .stats import iqm_interval, score_matrix
from .v1_scoring import summarize_row
from .v1_sweep import run_grids, write_sweep
from .v1_tables import ci
from .v2_benchmark import rules_below
from .v2_scoring import _MAKERS as V2_MAKERS
from .v2_scoring import GRIDS_V2, SETTINGS_V2, V2_ID

__all__ = [
    "GRIDS_OBSTACLES",
    "RULES_OBSTACLES",
    "SETTINGS_OBSTACLES",
    "evaluate",
    "main",
    "obstacle_rows",
    "sweep",
]

KEY = f"{V2_ID}-obstacles"
ENV_KWARGS: dict[str, Any] = {"obstacles": True}
#: the rows swept on the variant's train tasks
GRIDS_OBSTACLES: dict[str, list[dict[str, Any]]] = {
    "clearance-gradient": [
        {"alpha": a, "k": k, "kappa": kp, "influence": d}
        for a in (75.0, 150.0, 300.0)
        for k in (1.0, 3.0)
        for kp in (0.1, 0.3, 1.0, 3.0)
        for d in (0.05, 0.1, 0.2)
    ],
    "clearance-push": [{"gain": g} for g in (1.0, 3.0, 10.0, 30.0, 100.0)],
    **{k: v for k, v in GRIDS_V2.items() if k not in ("mppi", "oracle-planner")},
}
#: the rules (:mod:`baselines.rules`, :class:`~baselines.obstacle_policies.ClearancePushPolicy`)
RULES_OBSTACLES = ("constant-drift", "gradient-sign", "joint-centring", "fold-push", "clearance-push")
#: the best setting of each swept row on the variant's train tasks (the oracle: v2's)
SETTINGS_OBSTACLES: dict[str, dict[str, Any]] = {
    "oracle-planner": SETTINGS_V2["oracle-planner"],
    "clearance-gradient": {"alpha": 150.0, "k": 1.0, "kappa": 0.3, "influence": 0.05},
    "clearance-push": {"gain": 3.0},
    "analytic-gradient": {"alpha": 50.0},
    "multi-criterion": {"alpha": 150.0, "k": 3.0},
    "constant-drift": {"value": -0.02},
    "damped-least-squares": {"lambda_max": 0.01, "threshold": 0.05},
    "j-parse": {"gamma": 0.05, "gain": 1.0, "alpha": 150.0},
    "manipulability-qp": {"alpha": 1200.0, "xi": 0.3, "influence": 1.0},
    "gradient-sign": {"value": 0.02},
    "joint-centring": {"gain": 10.0},
    "fold-push": {"t0": 0.6, "duration": 0.3, "value": 0.5},
}
_MAKERS = {**V2_MAKERS, "clearance-gradient": ClearanceGradientPolicy, "clearance-push": ClearancePushPolicy}


def make_row(name: str, setting: dict[str, Any]) -> Policy:
    """The row ``name`` at ``setting``."""
    return _MAKERS[name](**setting)


def obstacle_rows(settings: dict[str, dict[str, Any]] | None = None) -> dict[str, Policy]:
    """Every row of the variant's board by name (see the module), at ``settings``."""
    chosen = SETTINGS_OBSTACLES if settings is None else settings
    rows: dict[str, Policy] = {p.name: p for p in (NoAvoidancePolicy(), RandomPolicy())}
    rows.update({n: make_row(n, kw) for n, kw in chosen.items()})
    return rows


def task_seeds(split: str) -> list[int]:
    """The obstacle table's tasks of ``split``, in seed order."""
    lo, hi = SPLITS[split]
    return sorted(s for s in load_obstacles() if lo <= s < hi)


def sweep(out: Path, names: list[str] | None = None) -> dict[str, Any]:
    """Every setting of :data:`GRIDS_OBSTACLES` on the variant's train tasks (see the module)."""
    seeds = task_seeds("train")
    result: dict[str, Any] = {"env": V2_ID, "variant": "obstacles", "split": "train", "task_seeds": seeds}
    result["rows"] = run_grids(GRIDS_OBSTACLES, make_row, seeds, V2_ID, names, ENV_KWARGS)
    command = "python -m baselines.scoring.v2_obstacles sweep"
    title = "# RedundantPuma-v2, obstacle variant: sweep on the train split"
    source = f"Generated by `{command}` (the {len(seeds)} train tasks of `v2_obstacles.npz`, real sensing)."
    write_sweep(out, KEY, title, source, result, command)
    return result


def _pct(eps: list[dict[str, Any]], ceiling: dict[int, float], tasks: set[int]) -> list[float]:
    eps = [e for e in eps if int(e["task_seed"]) in tasks]
    if not eps:
        return [float("nan")] * 3
    ts = sorted({int(e["task_seed"]) for e in eps})
    return list(iqm_interval(100.0 * score_matrix(eps) / np.array([ceiling[t] for t in ts])))


def evaluate(out: Path, names: Sequence[str] | None = None) -> dict[str, Any]:
    """Score the rows (``names``: a subset) on the variant's test tasks and write its board."""
    seeds = task_seeds("test")
    dp = load_obstacles(kind="dp")
    start = load_obstacles(kind="dp_start")
    switching = {s for s in seeds if load_obstacles(kind="switches")[s] > 0}
    half = len(seeds) // 2
    sets = {"A": set(seeds[:half]), "B": set(seeds[half:])}
    finite_start = np.array([start[s] for s in seeds])
    result: dict[str, Any] = {
        "env": V2_ID, "variant": "obstacles", "task_seeds": seeds,
        "ceiling": {
            "dp_iqm": float(iqm(np.array([dp[s] for s in seeds]))),
            "start_branch_blocked": int(np.sum(~np.isfinite(finite_start))),
            "switching_tasks": sorted(switching),
        },
        "rows": {}, "sets": {k: {} for k in sets}, "failed": {},
    }  # fmt: skip
    for name, policy in obstacle_rows().items():
        if names is not None and name not in names:
            continue
        t0 = time.perf_counter()
        try:
            eps = rollout(policy, seeds, env_id=V2_ID, **ENV_KWARGS)
        except Exception as exc:  # a row fails alone
            result["failed"][name] = f"{type(exc).__name__}: {exc}"
            continue
        row = summarize_row(eps, None, dp)
        row["ended_early"] = int(sum(e["terminated"] for e in eps))
        row["contacts"] = int(sum(e["termination"] == "contact" for e in eps))
        row["ceiling_pct_switching"] = _pct(eps, dp, switching)
        row["ceiling_pct_staying"] = _pct(eps, dp, set(seeds) - switching)
        result["rows"][name] = row
        for k, ts in sets.items():
            result["sets"][k][name] = float(
                iqm(score_matrix([e for e in eps if e["task_seed"] in ts]).ravel())
            )
        pct = row.get("ceiling_pct", float("nan"))
        print(
            f"{name:22s} IQM {row['return_iqm']:8.1f}  {pct:5.1f} % of ceiling, "
            f"{row['ended_early']} ended early ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    result["rules"] = rules_below(result["rows"], RULES_OBSTACLES)
    command = "python -m baselines.scoring.v2_obstacles evaluate"
    atomic_write_group(
        out,
        KEY,
        {
            f"{KEY}.json": json.dumps(result, indent=1),
            f"{KEY}.md": "\n".join(markdown(result, command)) + "\n",
            f"{KEY}{RUN_SUFFIX}": json.dumps(run_record(command), indent=1) + "\n",
        },
    )
    return result


def _p(v: Any) -> str:
    return "—" if not v or v[0] != v[0] else f"{v[0]:.1f} [{v[1]:.1f}, {v[2]:.1f}]"


def markdown(result: dict[str, Any], command: str) -> list[str]:
    """The board's Markdown: the rows ranked (feedback, then privileged), the sets, the rules."""
    rows, c, seeds = result["rows"], result["ceiling"], result["task_seeds"]
    n, n_sw = len(seeds), len(c["switching_tasks"])
    md = [
        "# RedundantPuma-v2, obstacle variant: every row on the test split under real sensing",
        "",
        f"Generated by `{command}`; the {n} test tasks of `redundant_env/data/v2_obstacles.npz` "
        f"(seeds {seeds[0]}–{seeds[-1]}), `obstacles=True`, the env's default sensing. Settings: the best "
        f"of the train-split sweep (`{KEY}-sweep.md`). Ceiling: the DP over collision-free configurations "
        f"of both branches and the folds, IQM {c['dp_iqm']:.1f}; its plan passes the fold on {n_sw} of "
        f"the {n} tasks; the start branch alone has no collision-free plan on {c['start_branch_blocked']}. "
        "`% of ceiling`: the IQM of the per-task ratios with its 95 % bootstrap CI; `switch` / `stay`: "
        "the same where the plan passes the fold / does not; `ended early`: episodes terminated "
        "(of them in contact).",
        "",
    ]
    if result["failed"]:
        md += [f"* failed: `{k}`: {v.replace('|', '/')}" for k, v in result["failed"].items()] + [""]
    md += [
        "## The leaderboard",
        "",
        "| rank | row | information | return IQM [95 % CI] | % of ceiling | switch | stay "
        "| ended early (contact) | mean h/h_max |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    order: list[tuple[str, str]] = []
    for cls, mark in (("feedback", ""), ("privileged", "P")):
        names = sorted(
            (k for k, r in rows.items() if r["information"] == cls), key=lambda k: -rows[k]["return_iqm"]
        )
        order += [(f"{mark}{i}", k) for i, k in enumerate(names, 1)]
    for rank, k in order:
        r = rows[k]
        total = [r.get("ceiling_pct", float("nan")), *r.get("ceiling_pct_ci", [0.0, 0.0])]
        md.append(
            f"| {rank} | {k} | {r['information']} | {ci(r)} | {_p(total)} | {_p(r['ceiling_pct_switching'])} "
            f"| {_p(r['ceiling_pct_staying'])} | {r['ended_early']} ({r['contacts']}) "
            f"| {r['mean_h_frac']:.3f} |"
        )
    md += ["", "## The two sets of test tasks", "", "| row | set A IQM | set B IQM |", "|---|---|---|"]
    md += [
        f"| {k} | {result['sets']['A'].get(k, float('nan')):.1f} "
        f"| {result['sets']['B'].get(k, float('nan')):.1f} |"
        for _, k in order
    ]
    rules = result.get("rules") or {}
    if rules:
        md += ["", "## Hand-made rules", "", f"The best feedback classical row: `{rules['best_classical']}` "
               f"(IQM {rules['best_iqm']:.1f}). Each rule's IQM below it:", ""]  # fmt: skip
        md += [f"* `{k}`: {v:.1f} % below" for k, v in rules["percent_below"].items()]
    md += ["", f"The run's record: `{KEY}{RUN_SUFFIX}` beside this file (not committed)."]
    return md


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.scoring.v2_obstacles", description=__doc__.split("\n")[0]
    )
    ap.add_argument("command", choices=["sweep", "evaluate"])
    ap.add_argument("--rows", nargs="+", default=None, metavar="NAME", help="only these rows")
    ap.add_argument("--out", type=Path, default=Path("leaderboards"))
    a = ap.parse_args(argv)
    if a.command == "sweep":
        sweep(a.out, a.rows)
    else:
        evaluate(a.out, a.rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
