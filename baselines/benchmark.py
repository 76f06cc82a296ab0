"""``RedundantPuma-v1``: the sweep of the classical baselines on the train split, and the
leaderboard of the test split.

    python -m baselines.benchmark sweep      [--episodes 32]   # train seeds 0 … N-1
    python -m baselines.benchmark evaluate   [--perturbed] [--controller pinv|pid|adaptive]
    python -m baselines.benchmark curves                      # the agents' learning curves

Every row runs its episodes in one vector env (``gym.make_vec``, one engine call per step for
all of them); the tasks are given by seed (``reset(options={"task_seeds": …})``), so each row
sees the same tasks. Per episode: the return (the primary score), success (no termination and
``min h >= 5 %`` of ``h_max``), ``min h``, and the means of the score's terms. Per row: the IQM
of the returns with its 95 % percentile-bootstrap CI (:func:`baselines.metrics.bootstrap_iqm`,
``scipy.stats.bootstrap``), the success fraction, and the probability of improvement over
``analytic-gradient``, ``P(X > Y) + ½ P(X = Y)`` over pairs of episodes, the Mann–Whitney ``U``
divided by ``n m`` (``scipy.stats.mannwhitneyu``).

``--controller`` picks the tracking controller under every row (default: computed torque,
``pinv``); a table under another controller is ``RedundantPuma-v1[-perturbed]-<controller>`` and
has no ``damped-least-squares`` row (that row is a controller of its own: it replaces ``J⁺``).

The parameters of each classical row (:data:`SETTINGS`) are the best of the sweep on the train
split, ``leaderboards/RedundantPuma-v1-sweep.json`` (a test checks that they agree); the test
split is never used to choose anything.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import stats

import redundant_env  # noqa: F401  (registers the env ids)
from redundant_env.files import atomic_write_group, figure_png
from redundant_env.layout import H_MAX
from redundant_env.provenance import git_commit, versions
from redundant_env.suite import SPLITS

from .leaderboard import CONTROLLER_TEXT
from .metrics import bootstrap_iqm, wilson_interval
from .pareto import draw_pareto
from .policies import (
    AnalyticGradientPolicy,
    ConstantPolicy,
    DampedLeastSquaresPolicy,
    MultiCriterionPolicy,
    NoAvoidancePolicy,
    Policy,
    RandomPolicy,
)

#: The ``controller`` options a table can run under.
CONTROLLERS = tuple(CONTROLLER_TEXT)

__all__ = ["CONTROLLERS", "SETTINGS", "V1_ID", "classical_rows", "main", "rollout", "summarize_row"]

V1_ID = "RedundantPuma-v1"
#: Success: the episode runs to its end and ``min h`` stays above this fraction of ``h_max``.
SINGULAR_FRACTION = 0.05
#: The best setting of each swept row on the train split (``python -m baselines.benchmark sweep``).
SETTINGS: dict[str, dict[str, float]] = {
    "analytic-gradient": {"alpha": 300.0},
    "multi-criterion": {"alpha": 150.0, "k": 1.0},
    "constant-drift": {"value": 0.03},
    "damped-least-squares": {"lambda_max": 0.01, "threshold": 0.05},
}
#: The grids of the sweep.
GRIDS: dict[str, list[dict[str, float]]] = {
    "analytic-gradient": [{"alpha": a} for a in (25.0, 50.0, 75.0, 150.0, 300.0)],
    "multi-criterion": [{"alpha": a, "k": k} for a in (75.0, 150.0, 300.0) for k in (0.3, 1.0, 3.0)],
    "constant-drift": [{"value": v} for v in (-0.05, -0.03, -0.02, 0.02, 0.03, 0.05)],
    "damped-least-squares": [
        {"lambda_max": lm, "threshold": ht} for lm in (0.002, 0.01, 0.05) for ht in (0.002, 0.02, 0.05)
    ],
}
_MAKERS: dict[str, Callable[..., Policy]] = {
    "analytic-gradient": AnalyticGradientPolicy,
    "multi-criterion": MultiCriterionPolicy,
    "constant-drift": ConstantPolicy,
    "damped-least-squares": DampedLeastSquaresPolicy,
}
#: The train tasks that an agent's training evaluation scores (IQM of their returns,
#: ``baselines.train``); the classical rows were tuned on train tasks 0–31.
V1_EVAL_SEEDS = tuple(range(SPLITS["train"][0], SPLITS["train"][0] + 16))
#: Test seeds of the leaderboard: two disjoint sets of 30 (the ranking must agree on both).
TEST_SETS = {
    "A": list(range(SPLITS["test"][0], SPLITS["test"][0] + 30)),
    "B": list(range(SPLITS["test"][0] + 30, SPLITS["test"][0] + 60)),
}


def classical_rows(controller: str = "pinv") -> list[Policy]:
    """The classical rows of the v1 leaderboard at their swept settings (under a ``controller``
    other than ``pinv``: without ``damped-least-squares``, a controller of its own)."""
    rows: list[Policy] = [NoAvoidancePolicy(), RandomPolicy()]
    rows += [_MAKERS[name](**kw) for name, kw in SETTINGS.items()]
    return [p for p in rows if controller == "pinv" or "controller" not in p.env_kwargs]


def learned_rows() -> list[Policy]:
    """The learned rows whose files exist: the ANFIS of ``python -m baselines.anfis_v1``."""
    from anfis.policy import MODELS, V1Policy

    return [V1Policy.from_folder(MODELS)] if (MODELS / "v1.json").exists() else []


#: Where the shipped v1 agents are (``python -m baselines.ray_sweep run`` gathers them there).
def _v1_agents() -> Path:
    from .agents import AGENTS

    return AGENTS / "v1"


def agent_rows(agents: Path | None = None) -> dict[str, list[tuple[int, Policy]]]:
    """``{algo: [(training seed, policy), ...]}`` of the shipped v1 agents (safe format,
    :func:`baselines.agents.load_policy`); one leaderboard row per algorithm, its seeds as strata."""
    from .agents import discover, load_policy
    from .policies import SB3Policy

    root = Path(agents) if agents is not None else _v1_agents()
    out: dict[str, list[tuple[int, Policy]]] = {}
    for algo, runs in discover(root).items():
        for seed, folder in runs:
            policy, cfg = load_policy(folder, root)
            if cfg["env_id"] != V1_ID:
                raise ValueError(f"{folder}: an agent of {cfg['env_id']}, not {V1_ID}")
            out.setdefault(algo, []).append((int(seed), SB3Policy(policy, algo)))
    return out


def rollout_agents(
    agents: list[tuple[int, Policy]], seeds: Sequence[int], **env_kwargs: Any
) -> list[dict[str, Any]]:
    """Every seed's agent on every task: the episodes of one row, each tagged ``train_seed``."""
    return [{**e, "train_seed": s} for s, p in agents for e in rollout(p, seeds, **env_kwargs)]


def rollout(
    policy: Policy, seeds: Sequence[int], split: str = "test", **env_kwargs: Any
) -> list[dict[str, Any]]:
    """Run one episode of ``policy`` on the task of each seed (one vector env); per episode its
    return, termination, ``min h / h_max`` and the means of the score's terms."""
    n = len(seeds)
    kwargs = {**getattr(policy, "env_kwargs", {}), **env_kwargs}
    env = gym.make_vec(V1_ID, num_envs=n, vectorization_mode="vector_entry_point", split=split, **kwargs)
    policy.reset(0)
    obs, _ = env.reset(seed=0, options={"task_seeds": list(seeds)})
    engine = env.unwrapped._core.engine  # type: ignore[attr-defined]
    ret, done = np.zeros(n), np.zeros(n, bool)
    term = np.zeros(n, bool)
    reason = np.full(n, "", dtype=object)
    totals = np.zeros_like(engine.totals)
    sums = np.zeros((n, 4))  # h term, tau_dyn, effort, limit
    steps = np.zeros(n)
    seconds = 0.0
    while not done.all():
        t0 = time.perf_counter()
        act = np.asarray(policy(obs), dtype=np.float32).reshape(n, 1)
        seconds += time.perf_counter() - t0
        if not np.all(np.isfinite(act)):
            raise ValueError(f"{policy.name}: non-finite action")
        obs, r, te, tr, info = env.step(act)
        live = ~done
        ret[live] += r[live]
        sums[live] += np.stack([info["h_min"] / H_MAX, info["tau_dyn_sq"], info["effort"], info["limit"]], 1)[
            live
        ]
        steps[live] += 1
        end = live & (te | tr)
        term |= live & te
        reason[live & te] = info["termination"][live & te]
        totals[end] = engine.totals[end]
        done |= te | tr
    env.close()
    out = []
    for i, s in enumerate(seeds):
        m = totals[i]
        h_min = float(m[engine_metrics("h_min")]) / H_MAX
        out.append(
            {
                "task_seed": int(s),
                "return": float(ret[i]),
                "terminated": bool(term[i]),
                "termination": str(reason[i]),
                "success": bool(not term[i] and h_min >= SINGULAR_FRACTION),
                "min_h": h_min,
                "mean_h": float(sums[i, 0] / steps[i]),
                "rms_error_mm": float(np.sqrt(m[engine_metrics("e_sq")] / m[engine_metrics("steps")]) * 1e3),
                "tau_dyn_sq": float(sums[i, 1] / steps[i]),
                "effort": float(sums[i, 2] / steps[i]),
                "limit": float(sums[i, 3] / steps[i]),
                "steps": int(steps[i]),
                "policy_us_per_step": 1e6 * seconds / float(steps.max()),
            }
        )
    return out


def engine_metrics(name: str) -> int:
    from redundant_env.layout import METRICS

    return int(getattr(METRICS, name))


def summarize_row(episodes: list[dict[str, Any]], reference: list[dict[str, Any]] | None) -> dict[str, Any]:
    """IQM of the returns with its 95 % CI, the success fraction, means of the terms and the
    probability of improvement over ``reference`` (the analytic gradient's episodes)."""
    x = np.array([e["return"] for e in episodes])
    strata: dict[Any, list[float]] = {}
    for e in episodes:  # an agent row: its training seeds are the strata
        strata.setdefault(e.get("train_seed"), []).append(e["return"])
    iqm_, lo, hi = bootstrap_iqm(list(strata.values()))
    k = sum(e["success"] for e in episodes)
    frac, flo, fhi = wilson_interval(k, len(episodes))
    row: dict[str, Any] = {
        "episodes": len(episodes),
        "return_iqm": iqm_,
        "return_ci": [lo, hi],
        "success": frac,
        "success_ci": [flo, fhi],
        **{
            k_: float(np.mean([e[k_] for e in episodes]))
            for k_ in ("min_h", "mean_h", "rms_error_mm", "tau_dyn_sq", "effort", "limit")
        },
        "worst_min_h": float(min(e["min_h"] for e in episodes)),
    }
    if reference is not None:
        y = np.array([e["return"] for e in reference])
        u = stats.mannwhitneyu(x, y, alternative="two-sided").statistic
        row["prob_improvement"] = float(u / (len(x) * len(y)))
    return row


def sweep(episodes: int, out: Path) -> dict[str, Any]:
    seeds = list(range(SPLITS["train"][0], SPLITS["train"][0] + episodes))
    result: dict[str, Any] = {"env": V1_ID, "split": "train", "task_seeds": [seeds[0], seeds[-1]], "rows": {}}
    for name, grid in GRIDS.items():
        rows = []
        for kw in grid:
            eps = rollout(_MAKERS[name](**kw), seeds, split="train")
            s = summarize_row(eps, None)
            rows.append({"setting": kw, **s})
            print(f"{name:22s} {kw}  IQM {s['return_iqm']:8.1f}  success {s['success']:.2f}", flush=True)
        best = max(rows, key=lambda r: r["return_iqm"])
        result["rows"][name] = {"grid": rows, "best": best["setting"]}
    result["versions"], result["commit"] = versions(), git_commit()
    md = ["# RedundantPuma-v1: sweep of the classical baselines on the train split", ""]
    md.append(
        f"Generated by `python -m baselines.benchmark sweep --episodes {episodes}` "
        f"(train task seeds {seeds[0]}–{seeds[-1]})."
    )
    md += [
        "",
        "| row | setting | return IQM [95 % CI] | success | mean h/h_max | limit | effort |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in result["rows"].items():
        for g in r["grid"]:
            mark = " **(best)**" if g["setting"] == r["best"] else ""
            md.append(
                f"| {name} | {g['setting']}{mark} | {_ci(g)} "
                f"| {g['success']:.2f} | {g['mean_h']:.3f} | {g['limit']:.4f} | {g['effort']:.4f} |"
            )
    atomic_write_group(
        out,
        f"{V1_ID}-sweep",
        {f"{V1_ID}-sweep.json": json.dumps(result, indent=1), f"{V1_ID}-sweep.md": "\n".join(md) + "\n"},
    )
    return result


def evaluate(out: Path, perturbed: bool = False, controller: str = "pinv") -> dict[str, Any]:
    """The test-split leaderboard (both seed sets) under the tracking ``controller``, written to
    ``out`` as one group with its Pareto figure; returns the results."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {controller!r}")
    t0 = time.perf_counter()
    kw: dict[str, Any] = {"perturbed": perturbed}
    if controller != "pinv":  # under pinv the damped-least-squares row keeps its own controller
        kw["controller"] = controller
    result: dict[str, Any] = {
        "env": V1_ID,
        "split": "test",
        "perturbed": perturbed,
        "controller": controller,
        "sets": {},
        "settings": SETTINGS,
    }
    classical_seconds = 0.0
    agents = agent_rows()
    result["agents"] = {algo: [s for s, _ in runs] for algo, runs in agents.items()}
    for set_name, seeds in TEST_SETS.items():
        t_set = time.perf_counter()
        eps = {p.name: rollout(p, seeds, **kw) for p in classical_rows(controller)}
        classical_seconds += time.perf_counter() - t_set
        eps.update({p.name: rollout(p, seeds, **kw) for p in learned_rows()})
        eps.update({algo: rollout_agents(runs, seeds, **kw) for algo, runs in agents.items()})
        ref = eps["analytic-gradient"]
        rows = {name: summarize_row(e, ref) for name, e in eps.items()}
        result["sets"][set_name] = {"task_seeds": seeds, "rows": rows, "episodes": eps}
    all_eps = {
        name: result["sets"]["A"]["episodes"][name] + result["sets"]["B"]["episodes"][name]
        for name in result["sets"]["A"]["rows"]
    }
    result["rows"] = {name: summarize_row(e, all_eps["analytic-gradient"]) for name, e in all_eps.items()}
    result["wall_seconds"] = time.perf_counter() - t0  # every row
    result["classical_seconds"] = classical_seconds
    result["versions"], result["commit"] = versions(), git_commit()
    # the swept rows' grids on the same test tasks, for the figure only (chosen on train)
    seeds = TEST_SETS["A"] + TEST_SETS["B"]
    curves = {
        name: [{"setting": g, **summarize_row(rollout(_MAKERS[name](**g), seeds, **kw), None)} for g in grid]
        for name, grid in GRIDS.items()
        if name in result["rows"]
    }
    result["curves"] = curves
    suffix = "" if controller == "pinv" else f"-{controller}"
    stem = f"{V1_ID}{'-perturbed' if perturbed else ''}{suffix}"
    cmd = "python -m baselines.benchmark evaluate" + (" --perturbed" if perturbed else "")
    cmd += f" --controller {controller}" if suffix else ""
    md = [
        f"# {stem}: classical, ANFIS and agent rows on the test split",
        "",
        f"Generated by `{cmd}`; {len(TEST_SETS['A']) + len(TEST_SETS['B'])} test tasks per row "
        f"(seeds {TEST_SETS['A'][0]}–{TEST_SETS['B'][-1]}). Settings: the best of the train-split sweep. "
        f"Tracking controller: `{controller}` ({CONTROLLER_TEXT[controller]}); plant: "
        + ("perturbed (masses and inertias × U(0.9, 1.1), payload U(0, 1) kg)." if perturbed else "nominal."),
        "",
    ]
    if agents:
        md += [
            "Agent rows (trained on the train split, `python -m baselines.ray_sweep run`, "
            "`leaderboards/agents/v1/`): every training seed's agent plays every task; the IQM pools "
            "them and its CI resamples within each seed (stratified bootstrap); seeds: "
            + "; ".join(f"{a} {', '.join(map(str, s))}" for a, s in result["agents"].items())
            + ".",
            "",
        ]
    md += _table(result["rows"], "All 60 test tasks")
    for set_name, s in result["sets"].items():
        md += _table(s["rows"], f"Set {set_name} (seeds {s['task_seeds'][0]}–{s['task_seeds'][-1]})")
    extra = time.perf_counter() - t0 - result["wall_seconds"]
    md.append(
        f"Wall time on this machine: {result['classical_seconds']:.1f} s for the classical rows, "
        f"{result['wall_seconds']:.1f} s for every row "
        f"(the figure's curves through the swept grids: {extra:.1f} s more)."
    )
    md += ["", f"![Pareto figure](figures/v1/{stem}-pareto.png)"]
    title = f"{stem}: 60 test tasks; curves through the swept settings (chosen on the train split)"
    fig = draw_pareto(result["rows"], curves, title)
    files: dict[str, bytes | str] = {
        f"{stem}.json": json.dumps(result, indent=1),
        f"{stem}.md": "\n".join(md) + "\n",
        f"figures/v1/{stem}-pareto.png": figure_png(fig),
    }
    atomic_write_group(out, stem, files)
    return result


def v1_learning_curves(agents: Path | None = None) -> dict[str, Any]:
    """The v1 agents' learning curves: per algorithm, at each evaluation, the IQM over training
    seeds of their score (the IQM of the returns on the train tasks of
    :data:`V1_EVAL_SEEDS`) with its 95 % bootstrap CI over seeds; and the
    classical rows' and the ANFIS's score on the same train tasks (their horizontal lines)."""
    from .agents import discover, read_json
    from .metrics import iqm

    root = Path(agents) if agents is not None else _v1_agents()
    curves: dict[str, Any] = {}
    for algo, runs in discover(root).items():
        hists = {int(s): read_json(f / "history.json", 16 * 1024 * 1024) for s, f in runs}
        steps = sorted(set.intersection(*[{h["timesteps"] for h in hist} for hist in hists.values()]))
        points = []
        for t in steps:
            vals = [next(h["return"] for h in hist if h["timesteps"] == t) for hist in hists.values()]
            mid, lo, hi = bootstrap_iqm([vals])
            points.append({"timesteps": t, "iqm": mid, "ci": [lo, hi], "seeds": vals})
        walls = [hist[-1]["wall_s"] for hist in hists.values() if hist]
        curves[algo] = {"seeds": sorted(hists), "points": points, "wall_s": walls}
    lines = {}
    for name in ("analytic-gradient", "multi-criterion"):
        eps = rollout(_MAKERS[name](**SETTINGS[name]), V1_EVAL_SEEDS, split="train")
        lines[name] = float(iqm(np.array([e["return"] for e in eps])))
    for p in learned_rows():
        lines[p.name] = float(iqm(np.array([e["return"] for e in rollout(p, V1_EVAL_SEEDS, split="train")])))
    return {"eval_task_seeds": list(V1_EVAL_SEEDS), "split": "train", "curves": curves, "lines": lines}


def write_curves(out: Path) -> dict[str, Any]:
    """``python -m baselines.benchmark curves``: the shipped v1 agents' learning curves (IQM over
    seeds, 95 % CIs) against the classical rows on the same train tasks, as JSON and a figure."""
    from .curves import plot_v1_learning_curves

    data = v1_learning_curves()
    data["versions"], data["commit"] = versions(), git_commit()
    data["command"] = "python -m baselines.benchmark curves"
    stem = f"{V1_ID}-learning-curves"
    fig = plot_v1_learning_curves(data, f"{V1_ID}: agents (train split) against the classical rows")
    atomic_write_group(
        out,
        stem,
        {f"{stem}.json": json.dumps(data, indent=1) + "\n", f"figures/v1/{stem}.png": figure_png(fig)},
    )
    return data


def _table(rows: dict[str, dict[str, Any]], title: str) -> list[str]:
    order = sorted(rows, key=lambda n: -rows[n]["return_iqm"])
    md = [
        f"## {title}",
        "",
        "| rank | policy | return IQM [95 % CI] | P(improvement over analytic) | success | mean h/h_max "
        "| min h/h_max | RMS e (mm) | τ beyond gravity | effort | limit |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k, n in enumerate(order, 1):
        r = rows[n]
        md.append(
            f"| {k} | {n} | {_ci(r)} | {r.get('prob_improvement', float('nan')):.2f} "
            f"| {r['success']:.2f} | {r['mean_h']:.3f} | {r['min_h']:.3f} | {r['rms_error_mm']:.3f} "
            f"| {r['tau_dyn_sq']:.4f} | {r['effort']:.4f} | {r['limit']:.4f} |"
        )
    return [*md, ""]


def _ci(r: dict[str, Any]) -> str:
    return f"{r['return_iqm']:.1f} [{r['return_ci'][0]:.1f}, {r['return_ci'][1]:.1f}]"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=["sweep", "evaluate", "curves"])
    ap.add_argument("--episodes", type=int, default=32, help="train tasks per sweep setting")
    ap.add_argument("--perturbed", action="store_true", help="evaluate on the perturbed-plant variant")
    ap.add_argument(
        "--controller",
        choices=list(CONTROLLERS),
        default="pinv",
        help="the tracking controller under every row",
    )
    ap.add_argument("--out", type=Path, default=Path("leaderboards"))
    a = ap.parse_args(argv)
    if a.command == "sweep":
        sweep(a.episodes, a.out)
    elif a.command == "curves":
        write_curves(a.out)
    else:
        r = evaluate(a.out, a.perturbed, a.controller)
        print(
            f"v1 rows evaluated in {r['wall_seconds']:.1f} s (classical rows {r['classical_seconds']:.1f} s)",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
