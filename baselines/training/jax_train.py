"""The fast trainer: :func:`train_jax`, :func:`baselines.training.train.train`'s run with the
learners of :mod:`baselines.training.jax_ppo` (PPO) and :mod:`baselines.training.jax_sac` (SAC)
(``--trainer jax``; the ``fast`` extra: ``pip install -e ".[fast]"``, JAX and optax).

A run is the SB3 run's, piece for piece: the same training env (the spec's, under the recipe),
the same settings table (SB3's names and meaning), the same evaluation every ``eval_freq``
env-steps (the spec's evaluator, given the current policy as the SB3 ``ActorCriticPolicy`` it
is saved as), the same files in ``run_dir`` (``best_policy.safetensors``, ``best.json``,
``config.json`` with ``"trainer": "jax"``, ``history.json``). So its agents are shipped
(:func:`baselines.training.train.ship`), loaded and scored exactly as SB3's are: the evaluator
never imports JAX. What it does not have: checkpoints and ``--resume`` (a run of a minute is
rerun instead), TensorBoard logs.

Threads are the trainer's decision: XLA runs on ``threads`` threads (default 1, as the SB3
runs' torch; one run per core is how the sweeps use a machine), set before JAX starts; torch
(the evaluation's forward pass) is set to one thread, and stepping the env never changes
either (:func:`redundant_env.engine._jit.set_threads`).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_text
from redundant_env.provenance import git_commit, versions

from ..agents import CONFIG_FILE, HISTORY_FILE, POLICY_FILE, policy_settings, save_policy
from .checkpoints import BEST_RECORD
from .randomise import Recipe
from .randomise import recipe as get_recipe
from .settings import check_counts, recipe_settings, train_command, train_spec

__all__ = ["ALGOS", "TRAINERS", "compile_cache", "start_jax", "train_jax"]

#: The trainers of ``python -m baselines.training.train --trainer``.
TRAINERS = ("sb3", "jax")
#: The algorithms the jax trainer has.
ALGOS = ("ppo", "sac")


def _learner(algo: str) -> tuple[Any, Any]:
    """``(config class, learner class)`` of ``algo``: :mod:`~baselines.training.jax_ppo`'s or
    :mod:`~baselines.training.jax_sac`'s."""
    if algo == "sac":
        from .jax_sac import JaxSAC, SACConfig

        return SACConfig, JaxSAC
    from .jax_ppo import JaxPPO, PPOConfig

    return PPOConfig, JaxPPO


def start_jax(threads: int = 1) -> Any:
    """Import JAX on the CPU with XLA on ``threads`` threads (1: no intra-op thread pool) and
    512-bit vectors where the CPU has them (``--xla_cpu_prefer_vector_width=512``: the update
    ran about 5 % faster with it on the development machine's AVX-512 cores,
    ``benchmarks/jax_parts.py``; LLVM keeps to what the CPU has). XLA's flags are set before
    JAX's first import, else left as the process has them (with a warning); then JAX's
    persistent compilation cache (:func:`compile_cache`). The ``fast`` extra's message where
    JAX is not installed."""
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be an int >= 1, got {threads!r}")
    if "jax" not in sys.modules:
        flags = os.environ.get("XLA_FLAGS", "")
        if threads == 1 and "xla_cpu_multi_thread_eigen" not in flags:
            flags += " --xla_cpu_multi_thread_eigen=false"
        if "xla_cpu_prefer_vector_width" not in flags:  # the update about 5 % faster here (AVX-512)
            flags += " --xla_cpu_prefer_vector_width=512"
        os.environ["XLA_FLAGS"] = flags.strip()
        os.environ.setdefault("JAX_PLATFORMS", "cpu")
    elif threads == 1 and "xla_cpu_multi_thread_eigen=false" not in os.environ.get("XLA_FLAGS", ""):
        print(
            "warning: JAX was imported before the trainer set its threads; XLA keeps its pool",
            file=sys.stderr,
        )
    try:
        import jax
        import optax  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            'the jax trainer needs JAX and optax: pip install -e ".[fast]" (or pip install jax optax)'
        ) from exc
    cache = compile_cache()
    if cache is not None and getattr(jax.config, "jax_compilation_cache_dir", None) is None:
        jax.config.update("jax_compilation_cache_dir", str(cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return jax


def compile_cache() -> Path | None:
    """Where XLA's compiled updates are kept between runs (JAX's persistent compilation cache:
    a run's first update compiles in about 2.5 s here, a cached one loads in under 1 s):
    ``$REDUNDANT_PUMA_JAX_CACHE`` if set (``off``: none), else
    ``$XDG_CACHE_HOME/redundant-puma/jax`` (default ``~/.cache/redundant-puma/jax``)."""
    chosen = os.environ.get("REDUNDANT_PUMA_JAX_CACHE")
    if chosen is not None:
        return None if chosen.strip().lower() in ("", "off", "0", "none") else Path(chosen)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "redundant-puma" / "jax"


def train_jax(
    algo: str = "ppo",
    timesteps: int = 100_000,
    seed: int = 0,
    num_envs: int = 16,
    run_dir: Path | None = None,
    eval_freq: int = 10_000,
    env_id: str = "RedundantPuma-v1",
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
    on_eval: Callable[[dict[str, Any]], None] | None = None,
    recipe: str | Recipe | None = None,
    threads: int = 1,
) -> dict[str, Any]:
    """Train one agent with the jax learner (the arguments are
    :func:`baselines.training.train.train`'s); returns its config (also in ``run_dir``)."""
    if algo not in ALGOS:
        raise ValueError(f"the jax trainer has algo {ALGOS}, got {algo!r}")
    check_counts(timesteps=timesteps, num_envs=num_envs, eval_freq=eval_freq)
    start_jax(threads)
    import torch

    spec, chosen = train_spec(env_id), get_recipe(recipe)
    settings = {**recipe_settings(algo, env_id, chosen.name)[0], **(hyperparams or {})}
    config_class, learner = _learner(algo)
    cfg = config_class.from_sb3(settings, lr_decay=chosen.lr_decay)
    env_kwargs = dict(env_kwargs or {})
    torch.set_num_threads(1)
    run_dir = Path(run_dir or Path("runs") / spec.runs / f"{algo}-jax-seed{seed}")  # train()'s default
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    env = spec.make_env(env_id, num_envs, seed, env_kwargs, chosen)
    agent = learner(env, cfg, seed)
    score = spec.evaluator(env_id, env_kwargs, chosen)
    evaluation = _Evaluation(run_dir, min(eval_freq, timesteps), score, agent.sb3_policy, t0, on_eval)
    try:
        agent.learn(timesteps, evaluation)
    finally:
        env.close()
    final = agent.sb3_policy()
    _save(final, run_dir, evaluation, agent.num_timesteps)
    wall = time.perf_counter() - t0
    config = {
        "algo": algo, "trainer": "jax", "env_id": env_id, "env_kwargs": env_kwargs,
        "timesteps": int(agent.num_timesteps), "seed": seed, "env_seeds": [seed + i for i in range(num_envs)],
        **spec.eval_record, "num_envs": num_envs, "hyperparams": settings, "policy": policy_settings(final),
        "eval_freq": evaluation.every, "wall_time_s": wall, "train_time_s": wall - evaluation.seconds,
        "xla_threads": threads, "torch_threads": 1, "best_return": evaluation.best,
        "recipe": chosen.record(), "observation": {"frames": chosen.frames},
        "command": command or train_command(algo, timesteps, seed, num_envs, env_id, chosen.name, "jax"),
        "git_commit": git_commit(), "versions": _versions(),
    }  # fmt: skip
    atomic_write_text(run_dir / CONFIG_FILE, json.dumps(config, indent=1) + "\n")
    atomic_write_text(run_dir / HISTORY_FILE, json.dumps(evaluation.history, indent=1) + "\n")
    return config


def _save(final: Any, run_dir: Path, evaluation: _Evaluation, steps: int) -> None:
    """The final policy, and the best one where no evaluation ran (the final policy)."""
    save_policy(final, run_dir / f"final_{POLICY_FILE}")
    if evaluation.best is None:
        save_policy(final, run_dir / f"best_{POLICY_FILE}")
        atomic_write_text(run_dir / BEST_RECORD, json.dumps({"timesteps": steps, "return": None}) + "\n")


def _versions() -> dict[str, str]:
    import jax
    import optax

    return {**versions(), "jax": jax.__version__, "optax": optax.__version__}


class _Evaluation:
    """Every ``every`` env-steps: the spec's evaluation of the current policy, its row in the
    history (``timesteps``, ``wall_s``, ``train_s``: the run's seconds so far without its
    evaluations, then the evaluator's metrics), and the best policy kept by the return."""

    def __init__(
        self,
        run_dir: Path,
        every: int,
        score: Callable[[Any], dict[str, Any]],
        build: Callable[[], Any],
        t0: float,
        on_eval: Callable[[dict[str, Any]], None] | None,
    ) -> None:
        self.run_dir, self.every, self.score, self.build, self.t0 = run_dir, every, score, build, t0
        self.on_eval = on_eval
        self.next_eval, self.seconds = every, 0.0
        self.best: float | None = None
        self.history: list[dict[str, Any]] = []

    def __call__(self, num_timesteps: int) -> None:
        if num_timesteps < self.next_eval:
            return
        self.next_eval += self.every
        start = time.perf_counter()
        policy = self.build()
        metrics = self.score(policy)
        row = {
            "timesteps": int(num_timesteps),
            "wall_s": start - self.t0,
            "train_s": start - self.t0 - self.seconds,
        }
        row |= metrics
        self.history.append(row)
        if self.best is None or metrics["return"] > self.best:
            self.best = float(metrics["return"])
            save_policy(policy, self.run_dir / f"best_{POLICY_FILE}")
            best = {"timesteps": int(num_timesteps), "return": self.best}
            atomic_write_text(self.run_dir / BEST_RECORD, json.dumps(best) + "\n")
        atomic_write_text(self.run_dir / HISTORY_FILE, json.dumps(self.history, indent=1) + "\n")
        self.seconds += time.perf_counter() - start
        if self.on_eval is not None:
            self.on_eval(row)
