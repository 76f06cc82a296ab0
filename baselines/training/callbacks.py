"""The training's SB3 callbacks: the evaluation with the leaderboard's metrics, which keeps the
best model, and the periodic checkpoints (:func:`make_callbacks`)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from redundant_env.files import atomic_path, atomic_write_text

from ..agents import HISTORY_FILE, POLICY_FILE, save_policy
from ..scoring.leaderboard import ENV_ID
from .checkpoints import BEST_RECORD, Checkpoints, Clock
from .randomise import recipe
from .settings import train_spec

__all__ = ["BEST_RECORD", "make_callbacks"]


def make_callbacks(
    run_dir: Path,
    eval_freq: int,
    checkpoint_freq: int,
    history: list,
    clock: Clock,
    checkpoints: Checkpoints,
    no_best: bool = False,
    score: Callable[[Any], dict[str, Any]] | None = None,
    on_eval: Callable[[dict[str, Any]], None] | None = None,
):
    """The training's callbacks: the evaluation (keeping the best model) and the checkpoints."""
    from stable_baselines3.common.callbacks import CallbackList

    evaluate_model = score or train_spec(ENV_ID).evaluator(ENV_ID, {}, recipe(None))
    evaluation = _evaluation_callback(run_dir, eval_freq, history, clock, no_best, evaluate_model, on_eval)
    return CallbackList([evaluation, _checkpoint_callback(checkpoint_freq, clock, checkpoints)])


def _evaluation_callback(
    run_dir: Path,
    eval_freq: int,
    history: list,
    clock: Clock,
    no_best: bool,
    evaluate_model: Callable[[Any], dict[str, Any]],
    on_eval: Callable[[dict[str, Any]], None] | None,
) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class LeaderboardEval(BaseCallback):
        """Every ``eval_freq`` steps: the env's evaluation (``TrainSpec.evaluator``) with the
        leaderboard's metrics; logs them and keeps the best model by the primary score (the return).
        A row's ``wall_s`` is the run's wall time at the evaluation, ``train_s`` the same without
        the evaluations before it (the training's own seconds, as the jax trainer's rows)."""

        def __init__(self) -> None:
            super().__init__()
            self.best = -np.inf if no_best else max((h["return"] for h in history), default=-np.inf)
            self.next_eval = (history[-1]["timesteps"] if history else 0) + eval_freq
            #: seconds of the run's evaluations so far (``train_s``: the run's seconds without them;
            #: a resumed run counts those before its last evaluation, where its history has them)
            last = history[-1] if history else {}
            self.eval_s = last["wall_s"] - last["train_s"] if "train_s" in last else 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.next_eval += eval_freq
                start = clock()
                m = evaluate_model(self.model)
                row = {
                    "timesteps": int(self.num_timesteps),
                    "wall_s": start,
                    "train_s": start - self.eval_s,
                } | m
                history.append(row)
                for k, v in row.items():
                    self.logger.record(f"leaderboard/{k}", v)
                self.logger.dump(self.num_timesteps)  # written now, not at the next episode's log
                if m["return"] > self.best:
                    self.best = m["return"]
                    self._keep_best(m["return"])
                atomic_write_text(run_dir / HISTORY_FILE, json.dumps(history, indent=1) + "\n")
                self.eval_s += clock() - start
                if on_eval is not None:
                    on_eval(row)
            return True

        def _keep_best(self, score: float) -> None:
            save_policy(self.model.policy, run_dir / f"best_{POLICY_FILE}")
            with atomic_path(run_dir / "best_model.zip") as tmp:
                self.model.save(tmp)
            best = {"timesteps": int(self.num_timesteps), "return": score}
            atomic_write_text(run_dir / BEST_RECORD, json.dumps(best) + "\n")

    return LeaderboardEval()


def _checkpoint_callback(checkpoint_freq: int, clock: Clock, checkpoints: Checkpoints) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Periodic(BaseCallback):
        """A checkpoint every ``checkpoint_freq`` steps."""

        def __init__(self) -> None:
            super().__init__()
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.num_timesteps

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last >= checkpoint_freq:
                self.last = self.num_timesteps
                checkpoints.save(self.model, clock())
            return True

    return Periodic()
