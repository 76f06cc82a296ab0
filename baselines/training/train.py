"""Train stable-baselines3 agents on ``RedundantPuma-v0``, ``-v1`` or ``-v2``; ship them to the leaderboard.

    python -m baselines.training.train --algo sac --timesteps 50000 --seed 0 [--num-envs 1]
                              [--run-dir runs/sac-seed0] [--ship leaderboards/agents]
                              [--resume [--allow-empty-buffer]]
    python -m baselines.training.train --env RedundantPuma-v1 --algo ppo --timesteps 500000 --seed 0
                              [--ship leaderboards/agents/v1]
    python -m baselines.training.train --plot            # the learning-curve figure of the shipped v0 agents

On ``RedundantPuma-v1`` a run trains on the train split (tasks drawn at each reset) in
:class:`baselines.training.sb3_vec.NativeVecEnv` (``--num-envs`` arms in one compiled call; default
:data:`V1_NUM_ENVS`), with the settings :data:`HYPERPARAMS_V1` (the best of the searches of
``python -m baselines.training.ray_sweep search``), and its evaluation callback scores the IQM of the
returns on the train tasks :data:`V1_EVAL_SEEDS` (one vector env, deterministic actions); the
test split is never seen. ``python -m baselines.training.ray_sweep run`` runs the v1 agents' seeds.
``--env RedundantPuma-v2`` trains with the same recipe on v2's train split (its observation of
42 fields, real sensing), evaluated on :data:`~baselines.training.settings.V2_EVAL_SEEDS`.

SAC, TD3 and PPO share one code path; their settings are :data:`HYPERPARAMS` (one table, here).
A run writes to ``--run-dir``: TensorBoard logs (``tb/``), checkpoints (``checkpoints/``),
``best_policy.safetensors`` and ``best_model.zip`` (the best by the leaderboard's primary
score), ``config.json`` and ``history.json``. Every ``--eval-freq`` steps an evaluation callback
plays the default task on a separate env with the leaderboard's own episode metrics
(:func:`baselines.scoring.rows.run_episodes`), logs them and keeps the best model. ``--ship`` copies
the best policy's weights, ``config.json`` (algo, settings, the policy's constructor settings,
seeds, steps, wall time, versions, git commit) and ``history.json`` to
``<ship>/<algo>-seed<S>/`` in the format of :mod:`baselines.agents` (no pickle), where
``python -m baselines.evaluate`` finds them: one row per algorithm, training seeds as strata.

**Checkpoints** (:class:`Checkpoints`): the model zip, the replay buffer (off-policy) and a
small JSON record (steps, wall time so far), every ``--checkpoint-freq`` steps, at the end of
the run and when it is interrupted (Ctrl-C); the record is written last, so a checkpoint without
one is incomplete. ``--resume`` continues from the newest checkpoint that loads, says which, and
falls back to the previous one when the newest is unreadable (a truncated file). A checkpoint
without its replay buffer is refused, since an off-policy agent would silently restart from an
empty buffer; ``--allow-empty-buffer`` accepts that, with a warning. ``wall_time_s`` counts the
whole run, across resumptions (each segment up to the checkpoint it resumed from); a best model
found after that checkpoint belongs to a discarded timeline and is dropped (``best.json`` records
where the best model comes from). The zips and buffers are pickles: training artefacts of your own
run, never loaded by the evaluator.

Seeds: the model's (``seed``: networks, exploration, replay sampling) and the training envs'
(``seed + i`` for env ``i``); the evaluation env is reset with seed 0. ``torch.set_num_threads``
is 1: with the 64×64 networks SAC ran 215 steps/s on one thread and 221 on two here, so two
runs in parallel use the two cores better.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import redundant_env  # noqa: F401
from redundant_env.files import atomic_path, atomic_write_text

from ..agents import (
    AGENTS,
    CONFIG_FILE,
    HISTORY_FILE,
    POLICY_FILE,
)
from ..scoring.curves import plot_learning_curves
from ..scoring.leaderboard import ENV_ID
from .checkpoints import KEEP, Checkpoints
from .jax_train import TRAINERS, train_jax
from .randomise import RECIPES, Recipe
from .sb3_train import train_sb3
from .settings import (
    HYPERPARAMS,
    TRAIN_SPECS,
    V1_NUM_ENVS,
    check_counts,
    recipe_settings,
    train_spec,
)

__all__ = ["AGENTS", "HYPERPARAMS", "Checkpoints", "main", "ship", "train"]

#: Default folder of the training runs (relative to the working directory).
RUNS = Path("runs")


def _default_run_dir(algo: str, seed: int, env_id: str, trainer: str = "sb3") -> Path:
    name = f"{algo}-seed{seed}" if trainer == "sb3" else f"{algo}-{trainer}-seed{seed}"
    return RUNS / train_spec(env_id).runs / name


def train(
    algo: str = "sac",
    timesteps: int = 50_000,
    seed: int = 0,
    num_envs: int = 1,
    run_dir: Path | None = None,
    eval_freq: int = 2_000,
    checkpoint_freq: int = 10_000,
    resume: bool = False,
    progress: bool = True,
    allow_empty_buffer: bool = False,
    env_id: str = ENV_ID,
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
    on_eval: Callable[[dict[str, Any]], None] | None = None,
    recipe: str | Recipe | None = None,
    trainer: str = "sb3",
) -> dict[str, Any]:
    """Train (or resume) one agent on ``env_id`` (its :class:`~baselines.training.settings.TrainSpec`:
    the training env, settings, evaluation); returns its config (also written to ``run_dir``).

    ``hyperparams``: SB3 keyword arguments over the env's defaults; ``env_kwargs``: the env's
    options, for training and evaluation; ``on_eval``: called with each evaluation's row (a
    sweep's report); ``recipe``: how it trains (:mod:`baselines.training.randomise`; ``None``: the
    plain one, v1's shipped agents'). A checkpoint is written every ``checkpoint_freq`` steps, at
    the end and on :class:`KeyboardInterrupt` (re-raised); see the module docs for ``resume``.
    ``trainer``: ``"sb3"`` (stable-baselines3) or ``"jax"`` (PPO's and SAC's compiled learners,
    :func:`baselines.training.jax_train.train_jax`: no checkpoints, so no ``resume``)."""
    check_counts(timesteps=timesteps, num_envs=num_envs, eval_freq=eval_freq, checkpoint_freq=checkpoint_freq)
    if trainer not in TRAINERS:
        raise ValueError(f"trainer must be one of {TRAINERS}, got {trainer!r}")
    run_dir = Path(run_dir or _default_run_dir(algo, seed, env_id, trainer))
    if trainer == "jax":
        if resume:
            raise ValueError("the jax trainer writes no checkpoints: --resume is for the sb3 trainer")
        return train_jax(algo, timesteps, seed, num_envs, run_dir, eval_freq, env_id, hyperparams,
                         env_kwargs, command, on_eval, recipe)  # fmt: skip
    return train_sb3(algo, timesteps, seed, num_envs, run_dir, eval_freq, checkpoint_freq, resume,
                     progress, allow_empty_buffer, env_id, hyperparams, env_kwargs, command, on_eval,
                     recipe)  # fmt: skip


def ship(run_dir: Path, dest: Path = AGENTS) -> Path:
    """Copy a run's best policy (weights), config and history to ``dest/<algo>-seed<S>/``."""
    cfg = json.loads((Path(run_dir) / CONFIG_FILE).read_text())
    out = Path(dest) / f"{cfg['algo']}-seed{cfg['seed']}"
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / POLICY_FILE) as tmp:
        shutil.copyfile(Path(run_dir) / f"best_{POLICY_FILE}", tmp)
    for name in (CONFIG_FILE, HISTORY_FILE):
        atomic_write_text(out / name, (Path(run_dir) / name).read_text())
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.training.train", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--algo", default="sac", choices=sorted(HYPERPARAMS))
    ap.add_argument(
        "--trainer",
        default="sb3",
        choices=TRAINERS,
        help="sb3 (stable-baselines3) or jax (PPO and SAC with compiled updates: the fast extra, "
        'pip install -e ".[fast]"; no checkpoints)',
    )
    ap.add_argument("--timesteps", type=int, default=50_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--env", default=ENV_ID, choices=sorted(TRAIN_SPECS), help="the env id to train on")
    ap.add_argument(
        "--recipe",
        default="plain",
        choices=sorted(RECIPES),
        help="plain (nominal plants, the env's sensing) or robust (randomised sensing and plants; v1, v2); "
        "robust-4frames, robust-8frames: with stacked observations (baselines/training/randomise.py)",
    )
    ap.add_argument(
        "--num-envs", type=int, default=None, help=f"training envs (default: 1 on v0, {V1_NUM_ENVS} on v1)"
    )
    ap.add_argument("--run-dir", type=Path, default=None, help="default: runs/<v1|v2>/<algo>[-jax]-seed<S>")
    ap.add_argument("--eval-freq", type=int, default=2_000, help="steps between evaluations")
    ap.add_argument(
        "--checkpoint-freq",
        type=int,
        default=10_000,
        help=f"steps between checkpoints; the {KEEP} newest are kept (--resume needs the newest, and "
        "falls back on the one before when the newest is unreadable)",
    )
    ap.add_argument(
        "--resume", action="store_true", help="continue from the run's newest readable checkpoint"
    )
    ap.add_argument(
        "--allow-empty-buffer",
        action="store_true",
        help="with --resume: accept a checkpoint whose replay buffer is missing (learning restarts from an "
        "empty buffer)",
    )
    ap.add_argument(
        "--ship",
        type=Path,
        default=None,
        metavar="DIR",
        help="copy the best model, config and history to DIR/<algo>-seed<S>/",
    )
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--plot", action="store_true", help="only draw the learning curves of the shipped agents")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.plot:
        print(f"figure: {plot_learning_curves()}")
        return 0
    if args.num_envs is None:
        args.num_envs = recipe_settings(args.algo, args.env, args.recipe)[1]
    if args.timesteps < 1 or args.num_envs < 1:
        ap.error("--timesteps and --num-envs must be >= 1")
    try:
        cfg = train(
            args.algo,
            args.timesteps,
            args.seed,
            args.num_envs,
            args.run_dir,
            args.eval_freq,
            args.checkpoint_freq,
            args.resume,
            not args.no_progress,
            args.allow_empty_buffer,
            env_id=args.env,
            recipe=args.recipe,
            trainer=args.trainer,
        )
    except FileNotFoundError as exc:
        if not args.resume:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(
        f"{cfg['algo']} seed {cfg['seed']}: {cfg['timesteps']} steps in {cfg['wall_time_s']:.0f} s, "
        f"best return {cfg['best_return']}"
    )
    if args.ship is not None:
        run_dir = Path(args.run_dir or _default_run_dir(args.algo, args.seed, args.env, args.trainer))
        print(f"shipped to {ship(run_dir, args.ship)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
