"""Training throughput through the native-vector adapter against SB3's DummyVecEnv.

    python benchmarks/sb3_vec_speed.py [--seconds 60] [--rounds 3] [--envs 64] [--info-keys all|minimal]
                                       [--algo ppo|sac] [--settings light|tuned|v0]

PPO (or SAC, ``--algo sac``) on
``RedundantPuma-v1`` with ``K = --envs`` sub-envs, once through
:class:`baselines.training.sb3_vec.NativeVecEnv` (one engine call for all ``K`` arms) and once through
``DummyVecEnv`` of ``K`` single envs (``K`` Python env objects), both in ``VecMonitor``, the
same PPO settings and seed. Three rates per side, env-steps per second:

* **training**: ``learn`` called repeatedly (whole rollouts and updates);
* **rollout**: sampling only, ``model.predict`` and ``env.step`` (what the adapter changes);
* **env**: ``env.step`` with random actions (the env alone);
* **updates** (PPO): ``model.train()`` on the last rollout alone (the same work on both sides),
  and from it the most the training ratio could be if the native side's rollouts cost nothing
  (Amdahl's bound: ``(1/rollout_dummy + 1/updates) / (1/updates)``).

A round measures each rate of each side for ``seconds / rounds / (2 × rates)`` s; a rate is the median
over rounds, a ratio the median of the per-round ratios (both sides measured within the same
minute on this shared machine). ``torch`` uses one thread. Settings (``--settings``):

* ``tuned``: the v1 agents' settings (:data:`baselines.training.settings.HYPERPARAMS_V1`, the best of the
  search on the train split);
* ``light`` (PPO only): ``n_steps=64``, ``batch_size=1024``, ``n_epochs=4``, little update work
  per env-step;
* ``v0``: the v0 agents' settings (:data:`baselines.training.settings.HYPERPARAMS`).

SAC starts learning at once (``learning_starts=0``). With more update work per env-step the
training ratio falls towards 1, since the updates cost the same on both sides.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import redundant_env  # noqa: F401

#: ``--info-keys minimal``: the adapter's per-sub-env info dicts carry only SB3's own keys
INFO_KEYS: tuple[str, ...] | None = None


#: ``--algo``
ALGO = "ppo"
#: ``--settings``
SETTINGS = "tuned"


def _model(env, envs: int):
    import copy

    from stable_baselines3 import PPO, SAC

    from baselines.training.settings import HYPERPARAMS, HYPERPARAMS_V1

    table = HYPERPARAMS_V1 if SETTINGS == "tuned" else HYPERPARAMS
    if ALGO == "sac":
        kw = {**copy.deepcopy(table["sac"]), "learning_starts": 0}
        return SAC("MlpPolicy", env, seed=0, device="cpu", verbose=0, **kw)
    if SETTINGS == "light":  # a rollout of 64 steps per sub-env, minibatches of 1024, 4 epochs
        kw = {"n_steps": 64, "batch_size": 1024, "n_epochs": 4}
    else:
        kw = copy.deepcopy(table["ppo"])
    return PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0, **kw)


def _native(envs: int):
    from stable_baselines3.common.vec_env import VecMonitor

    from baselines.training.sb3_vec import NativeVecEnv

    return VecMonitor(NativeVecEnv("RedundantPuma-v1", envs, info_keys=INFO_KEYS))


def _dummy(envs: int):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    def make():
        return gym.make("RedundantPuma-v1")

    return VecMonitor(DummyVecEnv([make] * envs))


def _chunk(model) -> int:
    return getattr(model, "n_steps", 64) * model.env.num_envs


def _rate(model, seconds: float) -> float:
    steps = 0
    chunk = _chunk(model)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        model.learn(chunk, reset_num_timesteps=False)
        steps += chunk
    return steps / (time.perf_counter() - t0)


def _rollout_rate(model, seconds: float) -> float:
    env = model.env
    obs = env.reset()
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(16):
            actions, _ = model.predict(obs, deterministic=False)
            obs, _, _, _ = env.step(actions)
            n += env.num_envs
    return n / (time.perf_counter() - t0)


def _update_rate(model, seconds: float) -> float:
    """PPO's updates alone (``model.train()`` on the last rollout), in env-steps of rollout per s."""
    chunk = _chunk(model)
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        model.train()
        n += chunk
    return n / (time.perf_counter() - t0)


def _env_rate(model, seconds: float) -> float:
    env = model.env
    env.reset()
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, (env.num_envs, 1)).astype(np.float32) for _ in range(16)]
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in acts:
            env.step(a)
            n += env.num_envs
    return n / (time.perf_counter() - t0)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall time over all rounds and both sides")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    ap.add_argument(
        "--info-keys",
        choices=["all", "minimal"],
        default="all",
        help="the adapter's info dicts: every env key (as DummyVecEnv) or SB3's own only",
    )
    ap.add_argument(
        "--settings",
        choices=["tuned", "light", "v0"],
        default="tuned",
        help="the algorithm's settings: the v1 agents' (tuned), light PPO updates, or v0's",
    )
    return ap


def _report(
    algo: str, envs: int, rounds: int, kinds: dict[str, Any], per: dict[tuple[str, str], list[float]]
) -> None:
    print(
        f"\n| {algo.upper()}, K = {envs}, env-steps/s (median of {rounds} rounds) "
        "| NativeVecEnv | DummyVecEnv | ratio (median of rounds) |"
    )
    print("|---|---|---|---|")
    for kind in kinds:
        a, b = np.array(per[kind, "native"]), np.array(per[kind, "dummy"])
        r = a / b
        rounds = ", ".join(f"{x:.2f}" for x in r)
        print(f"| {kind} | {np.median(a):,.0f} | {np.median(b):,.0f} | {np.median(r):.2f} ({rounds}) |")
    if "updates" in kinds:
        # Amdahl: a training env-step costs a rollout step plus its share of the updates; with the
        # native side's rollout free, the ratio could be no more than this
        u = np.median(per["updates", "native"])
        d = np.median(per["rollout", "dummy"])
        bound = (1 / d + 1 / u) / (1 / u)
        share_u = (1 / u) / (1 / u + 1 / np.median(per["rollout", "native"]))
        print(
            f"\nupdates are {share_u:.0%} of a native training step (rollout + updates); the training "
            f"ratio with a free native rollout would be at most {bound:.2f}"
        )


def main() -> None:
    ap = _parser()
    args = ap.parse_args()
    if args.settings == "light" and args.algo != "ppo":
        ap.error("--settings light is a PPO setting")
    global INFO_KEYS, ALGO, SETTINGS
    SETTINGS = args.settings
    INFO_KEYS = None if args.info_keys == "all" else ()
    ALGO = args.algo
    torch.set_num_threads(1)
    warnings.simplefilter("ignore", DeprecationWarning)
    import stable_baselines3

    print(
        f"python {platform.python_version()}, torch {torch.__version__}, stable-baselines3 "
        f"{stable_baselines3.__version__}, {args.algo.upper()}, K = {args.envs}, "
        f"adapter infos: {args.info_keys}, settings: {args.settings}"
    )
    models = {"native": _model(_native(args.envs), args.envs), "dummy": _model(_dummy(args.envs), args.envs)}
    for m in models.values():  # warm-up: compilation, first rollout
        m.learn(_chunk(m))
    kinds = {"training": _rate, "rollout": _rollout_rate, "env": _env_rate}
    if args.algo == "ppo":
        kinds["updates"] = _update_rate
    share = args.seconds / max(1, args.rounds) / (2 * len(kinds))
    per: dict[tuple[str, str], list[float]] = {(k, s): [] for k in kinds for s in models}
    for _ in range(args.rounds):
        for kind, fn in kinds.items():
            for side, m in models.items():
                per[kind, side].append(fn(m, share))
    _report(args.algo, args.envs, args.rounds, kinds, per)


if __name__ == "__main__":
    main()
