"""The training settings of each env version: the SB3 settings tables, the budgets, and a
:class:`TrainSpec` per env id (its settings, budget, training env, evaluation and run folder).

:func:`baselines.training.train.train` reads everything env-specific from the spec of its ``env_id``
(:data:`TRAIN_SPECS`); rl-zoo3's files (:mod:`baselines.training.zoo`) and the Ray sweep
(:mod:`baselines.training.ray_sweep`) read the same tables.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..policies import SB3Policy
from ..scoring.leaderboard import ENV_ID
from ..scoring.metrics import iqm
from ..scoring.rows import run_episodes
from ..scoring.v1_scoring import EVAL_NOISE, V1_EVAL_SEEDS, V1_ID, rollout
from ..scoring.v2_scoring import V2_EVAL_SEEDS, V2_ID
from .randomise import RECIPES, Recipe, make_training_env, recipe

__all__ = [
    "EVAL_NOISE",
    "HYPERPARAMS",
    "HYPERPARAMS_V1",
    "ROBUST_TIMESTEPS",
    "SEARCH_BASE_V1",
    "SETTINGS_BY_ENV",
    "TRAIN_SPECS",
    "V1_NUM_ENVS",
    "V1_TIMESTEPS",
    "V2_EVAL_SEEDS",
    "TrainSpec",
    "agents_folder",
    "check_counts",
    "recipe_settings",
    "train_command",
    "train_spec",
]

#: Settings of each algorithm (SB3 keyword arguments); the networks are small on purpose (CPU).
_OFF_POLICY: dict[str, Any] = {
    "learning_rate": 3e-4,
    "buffer_size": 200_000,
    "batch_size": 256,
    "learning_starts": 2_000,
    "gamma": 0.99,
    "tau": 0.005,
    "train_freq": 1,
    "gradient_steps": 1,
    "policy_kwargs": {"net_arch": [64, 64]},
}
HYPERPARAMS: dict[str, dict[str, Any]] = {
    "sac": dict(_OFF_POLICY),
    "td3": {**_OFF_POLICY, "learning_rate": 1e-3},
    "ppo": {
        "learning_rate": 3e-4,
        "n_steps": 2048,
        "batch_size": 64,
        "n_epochs": 10,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "policy_kwargs": {"net_arch": [64, 64]},
    },
}
#: The settings on ``RedundantPuma-v1`` (the train split): the best of each algorithm's search
#: (``python -m baselines.training.ray_sweep search``, ``leaderboards/searches/<algo>.json``; a test checks
#: that they agree) over the search's starting point, v0's settings (PPO: ``n_steps`` 256 and
#: ``batch_size`` 256 per env of :data:`V1_NUM_ENVS`).
HYPERPARAMS_V1: dict[str, dict[str, Any]] = {
    "sac": {**_OFF_POLICY, "learning_rate": 0.0006000075993611759, "gamma": 0.98},
    "td3": {**_OFF_POLICY, "learning_rate": 0.0008803774642925566, "batch_size": 128, "tau": 0.02},
    "ppo": {
        "learning_rate": 0.0009519592150539824,
        "n_steps": 128,
        "batch_size": 256,
        "n_epochs": 5,
        "gamma": 0.995,
        "gae_lambda": 0.95,
        "ent_coef": 0.001,
        "policy_kwargs": {"net_arch": [128, 128]},
    },
}
#: The settings the searches started from (what a search's sampled values are set over).
SEARCH_BASE_V1: dict[str, dict[str, Any]] = {
    "sac": dict(_OFF_POLICY),
    "td3": {**_OFF_POLICY, "learning_rate": 1e-3},
    "ppo": {**HYPERPARAMS["ppo"], "n_steps": 256, "batch_size": 256},
}
#: The settings of each env id.
SETTINGS_BY_ENV: dict[str, dict[str, dict[str, Any]]] = {
    ENV_ID: HYPERPARAMS,
    V1_ID: HYPERPARAMS_V1,
}
#: Env-steps of each algorithm's v1 agents (``python -m baselines.training.ray_sweep run``).
V1_TIMESTEPS = {"ppo": 500_000, "sac": 50_000, "td3": 50_000}
#: Env-steps of each algorithm's agents under a robust recipe (randomised sensing and plants:
#: more to learn than the nominal task; ``python -m baselines.training.ray_sweep run --recipe robust``).
ROBUST_TIMESTEPS = {"ppo": 2_000_000, "sac": 100_000, "td3": 100_000}
#: Default number of training arms on v1 per algorithm (one compiled vector env).
V1_NUM_ENVS = {"sac": 1, "td3": 4, "ppo": 16}
#: The settings of ``(env id, recipe, algorithm)`` where they are not v1's shipped ones
#: (:data:`HYPERPARAMS_V1`, :data:`V1_NUM_ENVS`), as ``(SB3 settings, num_envs)``: the best of the
#: recipe's own search (``python -m baselines.training.ray_sweep search --env E --recipe R``,
#: ``leaderboards/searches/<v1|v2>-<recipe>/<algo>.json``; a test checks that they agree).
#: Empty: v1's robust search's best (``leaderboards/searches/v1-robust/ppo.json``, 1020.3 at
#: seed 0) did worse over five seeds on the train tasks than v1's shipped settings (`docs/agents.md`,
#: the robust section), so the robust agents keep those.
RECIPE_SETTINGS: dict[tuple[str, str, str], tuple[dict[str, Any], int]] = {}


def recipe_settings(algo: str, env_id: str = V1_ID, recipe_name: str = "plain") -> tuple[dict[str, Any], int]:
    """``(SB3 settings, num_envs)`` that ``algo`` trains with on ``env_id`` under the recipe
    ``recipe_name`` (a copy): :data:`RECIPE_SETTINGS` where it has them, else the env's
    (:class:`TrainSpec`: :data:`HYPERPARAMS_V1` and :data:`V1_NUM_ENVS` on v1 and v2); never fewer
    arms than the recipe's perturbed share needs (:attr:`Recipe.min_envs`: SAC's one arm is four
    under ``robust``, one of them perturbed)."""
    spec = train_spec(env_id)
    if algo not in spec.hyperparams:
        raise ValueError(f"algo must be one of {sorted(spec.hyperparams)}, got {algo!r}")
    default = (spec.hyperparams[algo], spec.num_envs[algo])
    hyper, num_envs = RECIPE_SETTINGS.get((env_id, recipe_name, algo), default)
    return copy.deepcopy(hyper), max(int(num_envs), recipe(recipe_name).min_envs)


#: Env-steps and training envs of v0's shipped agents (every algorithm).
V0_TIMESTEPS, V0_NUM_ENVS = 50_000, 1


_V1_TERMS = ("min_h_frac", "rms_error_mm", "limit", "effort")


def _score_v0(env_id: str, env_kwargs: dict[str, Any], chosen: Recipe) -> Callable[[Any], dict[str, Any]]:
    """v0's evaluation: one episode of the task (reset with seed 0), the leaderboard's metrics."""

    def score_v0(model: Any) -> dict[str, Any]:
        m = run_episodes(SB3Policy(model, "agent"), [0], env_id, **env_kwargs)[0][0]
        keys = ("return", "success", "min_h_frac", "rms_error_mm", "peak_abs_tau_cmd", "mean_abs_tau_1")
        return {k: m[k] for k in keys}

    return score_v0


Evaluator = Callable[[str, dict[str, Any], Recipe], Callable[[Any], dict[str, Any]]]


def _suite_scorer(seeds: tuple[int, ...]) -> Evaluator:
    """A suite's evaluation (v1's, v2's): one episode on each train task of ``seeds`` in one
    vector env; the IQM of their returns, the mean return, the success fraction and the terms'
    means. Under a recipe with ``eval_noisy`` the same tasks also run under :data:`EVAL_NOISE`,
    and ``return`` is the mean of the two IQMs (``return_nominal``, ``return_noisy``)."""

    def evaluator(env_id: str, env_kwargs: dict[str, Any], chosen: Recipe) -> Callable[[Any], dict[str, Any]]:
        return functools.partial(_score_suite, seeds, env_id, env_kwargs, chosen)

    return evaluator


def _score_suite(
    seeds: tuple[int, ...], env_id: str, env_kwargs: dict[str, Any], chosen: Recipe, model: Any
) -> dict[str, Any]:
    policy = SB3Policy(model, "agent", frames=chosen.frames)
    eps = rollout(policy, seeds, split="train", env_id=env_id, **env_kwargs)
    x = np.array([e["return"] for e in eps])
    row = {
        "return": float(iqm(x)),
        "return_mean": float(x.mean()),
        "success": float(np.mean([e["success"] for e in eps])),
        **{k: float(np.mean([e[k] for e in eps])) for k in _V1_TERMS},
    }
    if chosen.eval_noisy:
        noisy = rollout(policy, seeds, split="train", env_id=env_id, **{**env_kwargs, **EVAL_NOISE})
        y = float(iqm(np.array([e["return"] for e in noisy])))
        row.update(return_nominal=row["return"], return_noisy=y, **{"return": 0.5 * (row["return"] + y)})
    return row


def _vec_env_v0(env_id: str, num_envs: int, seed: int, env_kwargs: dict[str, Any], chosen: Recipe) -> Any:
    """v0's training env: ``num_envs`` single envs (``make_vec_env``); the plain recipe only."""
    from stable_baselines3.common.env_util import make_vec_env

    if chosen != RECIPES["plain"]:
        raise ValueError(f"{env_id} trains with the plain recipe only, got recipe {chosen.name!r}")
    return make_vec_env(env_id, n_envs=num_envs, seed=seed, env_kwargs=env_kwargs)


def _vec_env_v1(env_id: str, num_envs: int, seed: int, env_kwargs: dict[str, Any], chosen: Recipe) -> Any:
    """v1's (and v2's) training env: the train split, ``num_envs`` arms of the native vector env
    in the recipe's groups, randomised and stacked as it says
    (:func:`baselines.training.randomise.make_training_env`; ``is_success``: SB3 logs it as the
    success rate, ``rollout/success_rate``)."""
    from .sb3_vec import NativeVecEnv

    return make_training_env(env_id, num_envs, seed, env_kwargs, chosen, NativeVecEnv)


@dataclass(frozen=True)
class TrainSpec:
    """How agents train on one env id.

    Attributes:
        env_id: the Gymnasium id.
        hyperparams: SB3 keyword arguments per algorithm.
        timesteps, num_envs: the shipped agents' budget per algorithm.
        runs: the default runs folder of its agents (under ``runs/``).
        make_env: ``(env_id, num_envs, seed, env_kwargs, recipe) -> VecEnv``.
        evaluator: ``(env_id, env_kwargs, recipe) -> (model -> metrics)``, the callback's evaluation.
        eval_record: what the evaluation ran on, for the run's config.
        cli: the flag ``python -m baselines.training.train`` needs for this env (``""``: the default).
        searches: the folder of its plain-recipe searches under ``leaderboards/searches`` (``""``:
            that folder itself, v1's shipped searches).
    """

    env_id: str
    hyperparams: Mapping[str, dict[str, Any]]
    timesteps: Mapping[str, int]
    num_envs: Mapping[str, int]
    runs: Path
    make_env: Callable[[str, int, int, dict[str, Any], Recipe], Any]
    evaluator: Evaluator
    eval_record: Mapping[str, Any]
    cli: str = ""
    searches: str = ""


#: The training of each env id.
TRAIN_SPECS: dict[str, TrainSpec] = {
    ENV_ID: TrainSpec(
        ENV_ID,
        HYPERPARAMS,
        dict.fromkeys(HYPERPARAMS, V0_TIMESTEPS),
        dict.fromkeys(HYPERPARAMS, V0_NUM_ENVS),
        Path(""),
        _vec_env_v0,
        _score_v0,
        {"eval_env_seed": 0},
    ),
    V1_ID: TrainSpec(
        V1_ID,
        HYPERPARAMS_V1,
        V1_TIMESTEPS,
        V1_NUM_ENVS,
        Path("v1"),
        _vec_env_v1,
        _suite_scorer(V1_EVAL_SEEDS),
        {"eval_task_seeds": list(V1_EVAL_SEEDS), "split": "train"},
        cli=f" --env {V1_ID}",
    ),
    # v2 (the branch suite under real sensing) with v1's recipe: its settings and arms, its own
    # train split and evaluation tasks; no agents shipped yet
    V2_ID: TrainSpec(
        V2_ID,
        HYPERPARAMS_V1,
        V1_TIMESTEPS,
        V1_NUM_ENVS,
        Path("v2"),
        _vec_env_v1,
        _suite_scorer(V2_EVAL_SEEDS),
        {"eval_task_seeds": list(V2_EVAL_SEEDS), "split": "train"},
        cli=f" --env {V2_ID}",
        searches="v2",
    ),
}


def agents_folder(env_id: str = V1_ID, recipe_name: str = "plain", trainer: str = "sb3") -> Path:
    """Where a sweep's agents go: ``leaderboards/agents/v1`` (v1, the plain recipe, SB3), else
    ``leaderboards/agents/<v1|v2>-<recipe>[-<trainer>]`` without ``plain`` (``v1-robust``: the
    boards' ``<algo>-robust`` rows; ``v1-jax``: ``<algo>-jax``; ``v2-robust-jax``:
    ``<algo>-robust-jax``; :data:`baselines.scoring.v1_scoring.ROW_FAMILIES`)."""
    from ..agents import AGENTS

    runs = train_spec(env_id).runs
    parts = [p for p in (recipe_name, trainer) if p not in ("plain", "sb3")]
    return AGENTS / "-".join([str(runs), *parts])


def check_counts(**counts: object) -> None:
    """``ValueError`` naming the first count that is no int ``>= 1``."""
    for name, v in counts.items():
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")


def train_command(
    algo: str, timesteps: int, seed: int, num_envs: int, env_id: str, recipe_name: str, trainer: str = "sb3"
) -> str:
    """The ``python -m baselines.training.train`` command line of a run (its config's ``command``)."""
    cli = "python -m baselines.training.train" + ("" if trainer == "sb3" else f" --trainer {trainer}")
    cli += f" --algo {algo} --timesteps {timesteps} --seed {seed} --num-envs {num_envs}"
    return cli + (f" --recipe {recipe_name}" if recipe_name != "plain" else "") + train_spec(env_id).cli


def train_spec(env_id: str) -> TrainSpec:
    """The training of ``env_id``; ``ValueError`` naming the known ids."""
    if env_id not in TRAIN_SPECS:
        raise ValueError(f"env_id must be one of {sorted(TRAIN_SPECS)}, got {env_id!r}")
    return TRAIN_SPECS[env_id]
