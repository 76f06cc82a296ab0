"""``RedundantPuma-v1``'s rows and its scorer: what the sweep, the leaderboard, training's
evaluation and the learning curves share.

The rows: the classical ones at their swept settings (:data:`SETTINGS`, the best of the train
sweep; the grids :data:`GRIDS`), the v1 ANFIS and the shipped agents — each a loader
(:func:`v1_rows`) that builds its policies only when the row runs, so a missing or corrupt
artefact fails its own row. The scorer (:mod:`baselines.scoring.scorer`, re-exported here):
:func:`rollout` runs one episode of a policy on the task of each seed in one vector env (the
tasks are given by seed, ``reset(options={"task_seeds": …})``, so every row sees the same
tasks); per episode the return (the primary score), success (no termination and ``min h >= 5 %``
of ``h_max``, as the env's ``info["is_success"]``), ``min h``, and the means of the score's
terms. :func:`summarize_row`: the IQM of the returns with its 95 % percentile-bootstrap CI that
resamples tasks and an agent row's training seeds (:mod:`baselines.scoring.stats`), the success
fraction, and against ``analytic-gradient`` on the same tasks the IQM difference and the
probability of improvement (per task, ``P(X > Y) + ½ P(X = Y)`` over the two rows' runs, averaged
over tasks), each with its CI.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import redundant_env  # noqa: F401  (registers the env ids)
from redundant_env.control import laws
from redundant_env.envs.spec import V1
from redundant_env.tasks.suite import SPLITS

from ..modern import JParsePolicy, ManipulabilityQPPolicy
from ..policies import (
    AnalyticGradientPolicy,
    ConstantPolicy,
    DampedLeastSquaresPolicy,
    MultiCriterionPolicy,
    NoAvoidancePolicy,
    Policy,
    RandomPolicy,
)
from ..privileged import MPPIPolicy, OraclePlannerPolicy
from .metrics import iqm, wilson_interval
from .rows import anfis_models
from .scorer import rollout
from .spec import V1_BENCHMARK
from .stats import compare, iqm_interval, score_matrix

__all__ = [
    "EVAL_NOISE",
    "GRIDS",
    "SETTINGS",
    "SINGULAR_FRACTION",
    "TEST_SETS",
    "V1_EVAL_SEEDS",
    "V1_ID",
    "RowLoader",
    "agent_folders",
    "agent_rows",
    "ceiling_for",
    "classical_rows",
    "learned_rows",
    "make_row",
    "rollout",
    "rollout_agents",
    "summarize_row",
    "v1_agents_folder",
    "v1_rows",
]

V1_ID = V1_BENCHMARK.env_id
#: Success: the episode runs to its end and ``min h`` stays above this fraction of ``h_max``.
SINGULAR_FRACTION = V1.success_min_h_fraction
#: The best setting of each swept row on the train split (``python -m baselines.scoring.benchmark sweep``).
SETTINGS: dict[str, dict[str, float]] = {
    "analytic-gradient": {"alpha": 300.0},
    "multi-criterion": {"alpha": 150.0, "k": 1.0},
    "constant-drift": {"value": 0.03},
    "damped-least-squares": {"lambda_max": 0.01, "threshold": 0.05},
    "j-parse": {"gamma": 0.05, "gain": 0.5, "alpha": 150.0},
    "manipulability-qp": {"alpha": 1200.0, "xi": 1.0, "influence": 1.0},
    "oracle-planner": {"gain": 0.0},
    "mppi": {"horizon": 40, "samples": 32, "sigma": 0.3, "temperature": 0.1, "smoothing": 0.97},
}
#: The grids of the sweep.
GRIDS: dict[str, list[dict[str, float]]] = {
    "analytic-gradient": [{"alpha": a} for a in (25.0, 50.0, 75.0, 150.0, 300.0)],
    "multi-criterion": [{"alpha": a, "k": k} for a in (75.0, 150.0, 300.0) for k in (0.3, 1.0, 3.0)],
    "constant-drift": [{"value": v} for v in (-0.05, -0.03, -0.02, 0.02, 0.03, 0.05)],
    "damped-least-squares": [
        {"lambda_max": lm, "threshold": ht} for lm in (0.002, 0.01, 0.05) for ht in (0.002, 0.02, 0.05)
    ],
    # J-PARSE's γ and feedback gain, with and without the multi-criterion self-motion
    "j-parse": [
        {"gamma": g, "gain": k, "alpha": a}
        for a in (150.0, 0.0)
        for g in (0.05, 0.1, 0.2, 0.3)
        for k in (0.5, 1.0, 2.0)
    ],
    "oracle-planner": [{"gain": g} for g in (0.0, 0.05, 0.1, 0.2, 0.5, 1.0)],
    "mppi": [
        {"horizon": hz, "samples": 32, "sigma": 0.3, "temperature": 0.1, "smoothing": c}
        for hz in (20, 40, 80)
        for c in (0.9, 0.97)
    ],
    "manipulability-qp": [
        {"alpha": a, "xi": xi, "influence": ri}
        for a in (300.0, 600.0, 1200.0)
        for xi in (0.3, 1.0)
        for ri in (0.5, 1.0, 1.5)
    ],
}
_MAKERS: dict[str, Callable[..., Policy]] = {
    "analytic-gradient": AnalyticGradientPolicy,
    "multi-criterion": MultiCriterionPolicy,
    "constant-drift": ConstantPolicy,
    "damped-least-squares": DampedLeastSquaresPolicy,
    "j-parse": JParsePolicy,
    "manipulability-qp": ManipulabilityQPPolicy,
    "oracle-planner": OraclePlannerPolicy,
    "mppi": MPPIPolicy,
}
#: The train tasks that an agent's training evaluation scores (IQM of their returns,
#: ``baselines.training.train``); the classical rows were tuned on train tasks 0–31.
V1_EVAL_SEEDS = tuple(range(SPLITS["train"][0], SPLITS["train"][0] + 16))
#: The encoder-level noise a robust recipe's training evaluation adds (v1's ``noise-q`` and
#: ``noise-qd`` levels together), on the same train tasks.
EVAL_NOISE = {"obs_noise_q": 0.002, "obs_noise_qd": 0.02}
#: Test seeds of the leaderboard: two disjoint sets of 30 (the ranking must agree on both), the
#: benchmark spec's (:data:`baselines.scoring.spec.V1_BENCHMARK`).
TEST_SETS = {name: list(seeds) for name, seeds in V1_BENCHMARK.task_sets.items()}


def make_row(name: str, setting: dict[str, float]) -> Policy:
    """The swept row ``name`` (a key of :data:`GRIDS`) at ``setting``."""
    return _MAKERS[name](**setting)


def classical_rows(controller: str = laws.DEFAULT_LAW) -> list[Policy]:
    """The classical rows of the v1 leaderboard at their swept settings (under a ``controller``
    other than ``pinv``: without ``damped-least-squares``, a controller of its own)."""
    rows: list[Policy] = [NoAvoidancePolicy(), RandomPolicy()]
    rows += [_MAKERS[name](**kw) for name, kw in SETTINGS.items()]
    return [p for p in rows if laws.is_default(controller) or "controller" not in p.env_kwargs]


def learned_rows(models: Path | None = None) -> list[Policy]:
    """The learned rows whose files exist: the ANFIS of ``python -m baselines.training.anfis_v1``."""
    from anfis.policy import MODELS, V1Policy

    folder = MODELS if models is None else Path(models)
    return [V1Policy.from_folder(folder)] if (folder / "v1.json").exists() else []


def v1_agents_folder() -> Path:
    """Where the shipped v1 agents are (``python -m baselines.training.ray_sweep run`` gathers them there)."""
    from ..agents import AGENTS

    return AGENTS / "v1"


#: The agent families that have rows of their own, ``<algo>-<family>``, beside the plain SB3
#: agents (``<algo>``): a training recipe's (``robust``), the jax trainer's (``jax``: the
#: same network and algorithm, trained by :mod:`baselines.training.jax_ppo`) and both
#: (``robust-jax``); their folders are ``leaderboards/agents/<version>-<family>``
#: (:func:`baselines.training.settings.agents_folder`).
ROW_FAMILIES = ("robust", "jax", "robust-jax")


def agent_folders(version: str = "v1", agents: Path | None = None) -> dict[str, list[tuple[str, Path]]]:
    """Each agent row's runs, ``{row: [(seed, folder), ...]}``: the plain agents of ``agents``
    (default: the version's folder, ``leaderboards/agents/v1`` or ``v2``) as ``<algo>`` and,
    without ``agents``, those of each family of :data:`ROW_FAMILIES` as ``<algo>-<family>``
    (found by name, nothing opened)."""
    from ..agents import AGENTS, discover

    out = dict(discover(Path(agents) if agents is not None else AGENTS / version))
    if agents is None:
        for name in ROW_FAMILIES:
            out.update(
                {f"{algo}-{name}": runs for algo, runs in discover(AGENTS / f"{version}-{name}").items()}
            )
    return out


#: A row of the leaderboard, not yet loaded: ``() -> [(training seed or None, policy), ...]``.
RowLoader = Callable[[], list[tuple[int | None, Policy]]]


def _load_agents(algo: str, runs: list[tuple[str, Path]], root: Path) -> list[tuple[int | None, Policy]]:
    from ..agents import load_agent

    return [(int(seed), load_agent(folder, folder.parent, V1_ID, algo)) for seed, folder in runs]


def _single(policy: Policy) -> list[tuple[int | None, Policy]]:
    return [(None, policy)]


def _load_anfis(models: Path) -> list[tuple[int | None, Policy]]:
    from anfis.policy import V1Policy

    return [(None, V1Policy.from_folder(models))]


def v1_rows(
    controller: str = laws.DEFAULT_LAW, agents: Path | None = None, models: Path | None = None
) -> dict[str, RowLoader]:
    """Every row of the v1 leaderboard by name, loaded only when it runs (a bad artefact then
    fails its own row): the classical rows at their swept settings, ``anfis-v1`` if
    ``models/v1.json`` exists (default ``anfis/models``), one row per agent algorithm in
    ``agents`` (default ``leaderboards/agents/v1``; folders found by name, nothing opened)."""
    rows: dict[str, RowLoader] = {p.name: functools.partial(_single, p) for p in classical_rows(controller)}
    folder = anfis_models() if models is None else Path(models)
    if (folder / "v1.json").exists():
        rows["anfis-v1"] = functools.partial(_load_anfis, folder)
    for name, runs in agent_folders("v1", agents).items():
        rows[name] = functools.partial(_load_agents, name, runs, Path())
    return rows


def agent_rows(agents: Path | None = None) -> dict[str, list[tuple[int, Policy]]]:
    """``{algo: [(training seed, policy), ...]}`` of the shipped v1 agents (safe format,
    :func:`baselines.agents.load_policy`), loaded now; one leaderboard row per algorithm."""
    return {
        name: [(int(s), p) for s, p in _load_agents(name, runs, Path())]  # type: ignore[arg-type]
        for name, runs in agent_folders("v1", agents).items()
    }


def rollout_agents(
    agents: list[tuple[int, Policy]], seeds: Sequence[int], **env_kwargs: Any
) -> list[dict[str, Any]]:
    """Every seed's agent on every task: the episodes of one row, each tagged ``train_seed``."""
    return [{**e, "train_seed": s} for s, p in agents for e in rollout(p, seeds, **env_kwargs)]


def ceiling_for(env_kwargs: Mapping[str, Any]) -> dict[int, float] | None:
    """The DP ceilings of the test tasks (``redundant_env/data/v1_ceiling.npz``) where the env
    options keep the tasks' paths and length (noise, the perturbed plant and the controller do;
    ``path_speed`` and ``max_episode_steps`` do not: ``None``)."""
    if {"path_speed", "max_episode_steps"} & set(env_kwargs):
        return None
    return _dp_ceilings()


@functools.cache
def _dp_ceilings() -> dict[int, float]:
    from redundant_env.tasks.ceiling_table import load_ceiling

    return load_ceiling(kind="dp")


def summarize_row(
    episodes: list[dict[str, Any]],
    reference: list[dict[str, Any]] | None,
    ceiling: Mapping[int, float] | None = None,
) -> dict[str, Any]:
    """IQM of the returns with its 95 % CI (resampling tasks and, for an agent row, its training
    seeds: :mod:`baselines.scoring.stats`), each training seed's IQM, the success fraction with
    its Wilson CI, the means of the terms and, against ``reference`` (the analytic gradient's
    episodes on the same tasks), the IQM difference and the probability of improvement, each with
    its CI; ``information``, ``"privileged"`` where its episodes are marked so (the policy knew
    the path or the plant), else ``"feedback"``."""
    m = score_matrix(episodes)
    iqm_, lo, hi = iqm_interval(m)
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
            for k_ in ("min_h_frac", "mean_h_frac", "rms_error_mm", "tau_dyn_sq", "effort", "limit")
        },
        "worst_min_h_frac": float(min(e["min_h_frac"] for e in episodes)),
        # what the row knows: the observation only, or the path or the plant (its episodes say)
        "information": "privileged"
        if any(e.get("information") == "privileged" for e in episodes)
        else "feedback",
    }
    seeds = sorted({e["train_seed"] for e in episodes if e.get("train_seed") is not None})
    if seeds:
        row["seed_iqms"] = {str(s): float(iqm(m[i])) for i, s in enumerate(seeds)}
    if reference is not None:
        row.update(compare(m, score_matrix(reference)))
    tasks = sorted({int(e["task_seed"]) for e in episodes})
    if ceiling is not None and all(t in ceiling for t in tasks):  # the IQM of per-task ratios
        pct, lo, hi = iqm_interval(100.0 * m / np.array([ceiling[t] for t in tasks]))
        row["ceiling_pct"], row["ceiling_pct_ci"] = pct, [lo, hi]
    return row
