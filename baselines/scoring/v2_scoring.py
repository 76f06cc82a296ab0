"""``RedundantPuma-v2``'s rows and their sweep on the train split.

Every row of v1 plays v2 through the same scorer (:func:`baselines.scoring.scorer.rollout` on
``RedundantPuma-v2``: real sensing, the path preview): the classical rows, the privileged ones
(the oracle planner on the two-branch plan), the hand-made rules of :mod:`baselines.rules`,
and v1's ANFIS and agents as trained on v1 (an agent reads the observation's first 24 fields,
v1's observation at the same indices). Each swept row's setting is the best of
:data:`GRIDS_V2` on train tasks ``0 … 31`` of v2's train split (``python -m
baselines.scoring.v2_benchmark sweep``); :data:`SETTINGS_V2` holds them (a test checks that
they agree with the committed sweep).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from redundant_env.envs.spec import V2
from redundant_env.tasks.suite_v2 import SPLITS

from ..policies import (
    NoAvoidancePolicy,
    Policy,
    RandomPolicy,
)
from ..rules import FoldPushPolicy, GradientSignPolicy, JointCentringPolicy
from .v1_scoring import _MAKERS as V1_MAKERS
from .v1_scoring import GRIDS, RowLoader
from .v1_sweep import run_grids, write_sweep

__all__ = ["GRIDS_V2", "RULES", "SETTINGS_V2", "V2_EVAL_SEEDS", "V2_ID", "make_row", "sweep", "v2_rows"]

V2_ID = V2.id
#: The v2 train tasks an agent's training evaluation scores (the first 16 of v2's train split;
#: v2's classical rows were tuned on its train tasks 0–31).
V2_EVAL_SEEDS = tuple(range(SPLITS["train"][0], SPLITS["train"][0] + 16))
#: v2's sweeps: v1's grids (the oracle on the two-branch plan) and the rules'.
GRIDS_V2: dict[str, list[dict[str, Any]]] = {
    **{k: v for k, v in GRIDS.items() if k != "oracle-planner"},
    "oracle-planner": [{"gain": g, "folds": True} for g in (0.0, 0.05, 0.2)],
    "constant-drift": [{"value": v} for v in (-0.05, -0.03, -0.02, -0.01, 0.01, 0.02, 0.03, 0.05)],
    "gradient-sign": [{"value": v} for v in (0.02, 0.05, 0.1, 0.2, 0.4)],
    "joint-centring": [{"gain": g} for g in (0.3, 1.0, 3.0, 10.0)],
    "fold-push": [
        {"t0": t0, "duration": d, "value": v}
        for t0 in (0.6, 0.9, 1.2, 1.5)
        for d in (0.1, 0.3)
        for v in (0.25, 0.5, 1.0)
    ],
}
#: The hand-made one-line rules (:mod:`baselines.rules`; ``constant-drift`` among them).
RULES = ("constant-drift", "gradient-sign", "joint-centring", "fold-push")
#: The best setting of each swept row on v2's train tasks 0–31.
SETTINGS_V2: dict[str, dict[str, Any]] = {
    "analytic-gradient": {"alpha": 150.0},
    "multi-criterion": {"alpha": 150.0, "k": 1.0},
    "constant-drift": {"value": 0.03},
    "damped-least-squares": {"lambda_max": 0.01, "threshold": 0.05},
    "j-parse": {"gamma": 0.05, "gain": 1.0, "alpha": 150.0},
    "mppi": {"horizon": 80, "samples": 32, "sigma": 0.3, "temperature": 0.1, "smoothing": 0.97},
    "manipulability-qp": {"alpha": 1200.0, "xi": 1.0, "influence": 1.0},
    "oracle-planner": {"gain": 0.0, "folds": True},
    "gradient-sign": {"value": 0.05},
    "joint-centring": {"gain": 10.0},
    "fold-push": {"t0": 0.6, "duration": 0.3, "value": 1.0},
}
_MAKERS: dict[str, Callable[..., Policy]] = {
    **V1_MAKERS,
    "gradient-sign": GradientSignPolicy,
    "joint-centring": JointCentringPolicy,
    "fold-push": FoldPushPolicy,
}


def make_row(name: str, setting: dict[str, Any]) -> Policy:
    """The swept row ``name`` (a key of :data:`GRIDS_V2`) at ``setting``."""
    return _MAKERS[name](**setting)


def _single(policy: Policy) -> list[tuple[int | None, Policy]]:
    return [(None, policy)]


def _load_agents(algo: str, runs: list[tuple[str, Path]], root: Path) -> list[tuple[int | None, Policy]]:
    from redundant_env.envs.spec import V1
    from redundant_env.layout import OBS_V1

    from ..agents import load_agent

    return [(int(seed), load_agent(folder, root, V1.id, algo, fields=OBS_V1.size)) for seed, folder in runs]


def v2_rows(settings: dict[str, dict[str, Any]] | None = None) -> dict[str, RowLoader]:
    """Every row of the v2 leaderboard by name, loaded when it runs: no avoidance, random, the
    swept rows at ``settings`` (default :data:`SETTINGS_V2`), v1's ANFIS, v1's agents (their
    first 24 fields) and v2's own agents (``<algo>-robust``, ``leaderboards/agents/v2-robust``)."""
    from ..agents import discover
    from .rows import anfis_models
    from .v1_scoring import _load_anfis, agent_folders, v1_agents_folder

    chosen = SETTINGS_V2 if settings is None else settings
    rows: dict[str, RowLoader] = {
        p.name: functools.partial(_single, p) for p in (NoAvoidancePolicy(), RandomPolicy())
    }
    rows.update({n: functools.partial(_single, make_row(n, kw)) for n, kw in chosen.items()})
    folder = anfis_models()
    if (folder / "v1.json").exists():
        rows["anfis-v1"] = functools.partial(_load_anfis, folder)
    root = v1_agents_folder()
    for algo, runs in discover(root).items():
        rows[algo] = functools.partial(_load_agents, algo, runs, root)
    for name, runs in agent_folders("v2").items():  # v2's own agents (the robust recipe's)
        rows[name] = functools.partial(_load_v2_agents, name, runs)
    return rows


def _load_v2_agents(name: str, runs: list[tuple[str, Path]]) -> list[tuple[int | None, Policy]]:
    from ..agents import load_agent

    return [(int(seed), load_agent(folder, folder.parent, V2_ID, name)) for seed, folder in runs]


def sweep(episodes: int, out: Path, names: list[str] | None = None) -> dict[str, Any]:
    """Every setting of :data:`GRIDS_V2` (of the rows ``names``, default all) on v2's train
    tasks ``0 … episodes-1``; written as ``RedundantPuma-v2-sweep.json`` and ``.md``."""
    seeds = list(range(SPLITS["train"][0], SPLITS["train"][0] + episodes))
    result: dict[str, Any] = {"env": V2_ID, "split": "train", "task_seeds": [seeds[0], seeds[-1]], "rows": {}}
    result["rows"] = run_grids(GRIDS_V2, make_row, seeds, V2_ID, names)
    command = f"python -m baselines.scoring.v2_benchmark sweep --episodes {episodes}"
    title = "# RedundantPuma-v2: sweep of the classical rows and the rules on the train split"
    source = f"Generated by `{command}` (train task seeds {seeds[0]}–{seeds[-1]}, real sensing)."
    write_sweep(out, V2_ID, title, source, result, command)
    return result
