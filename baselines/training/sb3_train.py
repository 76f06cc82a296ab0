"""One training run with stable-baselines3: :func:`train_sb3`, the run of
:func:`baselines.training.train.train` with ``trainer="sb3"`` (the module docs of
:mod:`baselines.training.train` describe the run: its files, checkpoints and resumption)."""

from __future__ import annotations

import copy
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_text
from redundant_env.provenance import git_commit, versions

from ..agents import CONFIG_FILE, HISTORY_FILE, POLICY_FILE, policy_settings, save_policy
from .callbacks import BEST_RECORD, make_callbacks
from .checkpoints import Checkpoints, Clock, forget_best_after
from .randomise import Recipe
from .randomise import recipe as get_recipe
from .settings import recipe_settings, train_command, train_spec

__all__ = ["train_sb3"]


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"sac": SAC, "td3": TD3, "ppo": PPO}
    if algo not in classes:
        raise ValueError(f"algo must be one of {sorted(classes)}, got {algo!r}")
    return classes[algo]


def train_sb3(
    algo: str,
    timesteps: int,
    seed: int,
    num_envs: int,
    run_dir: Path,
    eval_freq: int,
    checkpoint_freq: int,
    resume: bool,
    progress: bool,
    allow_empty_buffer: bool,
    env_id: str,
    hyperparams: dict[str, Any] | None,
    env_kwargs: dict[str, Any] | None,
    command: str | None,
    on_eval: Callable[[dict[str, Any]], None] | None,
    recipe: str | Recipe | None,
) -> dict[str, Any]:
    """:func:`baselines.training.train.train`'s run with stable-baselines3."""
    import torch

    cls, spec, chosen = _algo_class(algo), train_spec(env_id), get_recipe(recipe)
    settings = {**recipe_settings(algo, env_id, chosen.name)[0], **copy.deepcopy(hyperparams or {})}
    env_kwargs = dict(env_kwargs or {})
    torch.set_num_threads(1)
    run_dir.mkdir(parents=True, exist_ok=True)
    checkpoints = Checkpoints(run_dir / "checkpoints")
    env = spec.make_env(env_id, num_envs, seed, env_kwargs, chosen)
    if resume:
        model, clock, history, forgot_best = _resumed(cls, env, run_dir, checkpoints, allow_empty_buffer)
    else:  # settings copied: SB3 writes into policy_kwargs (use_sde)
        history, clock, forgot_best = [], Clock(), False
        model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0, tensorboard_log=str(run_dir / "tb"),
                    **chosen.model_settings(copy.deepcopy(settings)))  # fmt: skip
    eval_freq = _checked_budget(algo, timesteps, eval_freq, settings)
    score = spec.evaluator(env_id, env_kwargs, chosen)
    callbacks = make_callbacks(run_dir, eval_freq, checkpoint_freq, history, clock, checkpoints, forgot_best,
                               score, on_eval)  # fmt: skip
    remaining = max(timesteps - int(model.num_timesteps), 0)
    _learn(model, env, remaining, callbacks, progress, resume, checkpoints, clock)
    _save_final(model, run_dir, checkpoints, clock)
    config = _config(algo, env_id, env_kwargs, seed, num_envs, settings, model, eval_freq, clock, history)
    config.update(recipe=chosen.record(), observation={"frames": chosen.frames})
    config["train_time_s"] = config["wall_time_s"] - callbacks.callbacks[0].eval_s  # without the evaluations
    cli = train_command(algo, timesteps, seed, num_envs, env_id, chosen.name)
    config.update(command=command or cli, git_commit=git_commit(), versions=versions())
    atomic_write_text(run_dir / CONFIG_FILE, json.dumps(config, indent=1) + "\n")
    atomic_write_text(run_dir / HISTORY_FILE, json.dumps(history, indent=1) + "\n")
    return config


def _config(
    algo: str,
    env_id: str,
    env_kwargs: dict[str, Any],
    seed: int,
    num_envs: int,
    settings: dict[str, Any],
    model: Any,
    eval_freq: int,
    clock: Clock,
    history: list[dict[str, Any]],
) -> dict[str, Any]:
    """The run's ``config.json`` (before its command and provenance)."""
    return {
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "timesteps": int(model.num_timesteps),
        "seed": seed,
        "env_seeds": [seed + i for i in range(num_envs)],
        **train_spec(env_id).eval_record,
        "num_envs": num_envs,
        "hyperparams": settings,
        "policy": policy_settings(model.policy),
        "eval_freq": eval_freq,
        "wall_time_s": clock(),
        "torch_threads": 1,
        "best_return": max((h["return"] for h in history), default=None),
    }


def _resumed(
    cls: Any, env: Any, run_dir: Path, checkpoints: Checkpoints, allow_empty_buffer: bool
) -> tuple[Any, Clock, list[dict[str, Any]], bool]:
    """The run's newest readable checkpoint: ``(model, clock, history so far, best forgotten)``."""
    model, record = checkpoints.load_newest(cls, env, allow_empty_buffer)
    clock = Clock(record.get("wall_time_s", 0.0))
    done = int(model.num_timesteps)
    history: list[dict[str, Any]] = []
    if (run_dir / HISTORY_FILE).exists():
        history = [h for h in json.loads((run_dir / HISTORY_FILE).read_text()) if h["timesteps"] <= done]
    return model, clock, history, forget_best_after(run_dir, done)


def _checked_budget(algo: str, timesteps: int, eval_freq: int, settings: dict[str, Any]) -> int:
    """The evaluation interval (at most ``timesteps``), with a warning for a run too short to learn."""
    if eval_freq > timesteps:
        print(f"eval_freq {eval_freq} > timesteps {timesteps}: evaluating once, at the end", file=sys.stderr)
        eval_freq = timesteps
    starts = settings.get("learning_starts", 0)
    if timesteps <= starts:
        print(
            f"warning: timesteps {timesteps} <= learning_starts {starts} of {algo}: no gradient step will "
            "run, the agent stays at its initialisation (a smoke run)",
            file=sys.stderr,
        )
    return eval_freq


def _learn(
    model: Any,
    env: Any,
    remaining: int,
    callbacks: Any,
    progress: bool,
    resume: bool,
    checkpoints: Checkpoints,
    clock: Clock,
) -> None:
    """Learn ``remaining`` steps; on :class:`KeyboardInterrupt` a checkpoint, then re-raised."""
    try:
        if remaining:
            model.learn(
                remaining,
                callback=callbacks,
                progress_bar=progress,
                reset_num_timesteps=not resume,
                tb_log_name="run",
            )
    except KeyboardInterrupt:
        checkpoints.save(model, clock())
        print(
            f"interrupted at {model.num_timesteps} steps; checkpoint saved, continue with --resume",
            file=sys.stderr,
        )
        raise
    finally:
        env.close()


def _save_final(model: Any, run_dir: Path, checkpoints: Checkpoints, clock: Clock) -> None:
    """The final checkpoint and model, and the best policy where no evaluation ran."""
    if int(model.num_timesteps) not in checkpoints.newest_first()[:1]:
        checkpoints.save(model, clock())
    model.save(run_dir / "final_model.zip")
    if not (run_dir / f"best_{POLICY_FILE}").exists():  # no evaluation ran: the final model
        save_policy(model.policy, run_dir / f"best_{POLICY_FILE}")
        model.save(run_dir / "best_model.zip")
        best = {"timesteps": int(model.num_timesteps), "return": None}
        atomic_write_text(run_dir / BEST_RECORD, json.dumps(best) + "\n")
