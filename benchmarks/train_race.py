"""The training race: stable-baselines3's PPO against the jax trainer's, interleaved in one run.

    python benchmarks/train_race.py [--env RedundantPuma-v1] [--seeds 0 1 2 3 4] [--timesteps 500000]
                                    [--eval-freq 10240] [--out race.json]
    python benchmarks/train_race.py --algo sac --seeds 0 1 2 --timesteps 10000 --eval-freq 5000
    python benchmarks/train_race.py --threads-check [--num-envs 64] [--timesteps 200000] [--rounds 3]

Both sides train PPO with the env's shipped settings (:func:`baselines.training.settings.recipe_settings`:
16 arms, ``n_steps`` 128, ``batch_size`` 256, 5 epochs, ``[128, 128]`` on v1) on the train split
as a user runs them, :func:`baselines.training.train.train` with ``trainer="sb3"`` or ``"jax"``
in a fresh process each, one after the other with nothing else running: seed 0 SB3 then jax,
seed 1 jax then SB3, and so on, so a drift of the machine's speed meets both. Every
``--eval-freq`` env-steps each run scores its current policy with the training's own evaluation
(the IQM of the returns on the 16 evaluation tasks of the train split; the test split is never
used) and records ``train_s``, the run's seconds without its evaluations. Per run the script
prints

* **env-steps/s**: the run's env-steps over its training seconds (``train_time_s`` of its
  ``config.json``: the run's clock without its evaluations; the env's creation, JIT compilation
  and torch's first Adam step included, the imports before the clock starts not: the whole
  command's seconds are printed beside);
* **seconds to the line**: the ``train_s`` of the first evaluation at or above the line, the
  multi-criterion row's IQM on the same evaluation tasks (scored here, by the same scorer); a run
  that never reaches it counts as its whole ``train_s``;

and the medians per side with their ratios. ``--algo sac`` races SAC the same way (its shipped
settings: one arm, one gradient step per env-step). ``--threads-check``: the jax trainer at ``--num-envs``
arms with the env option ``threads="auto"`` (the default) against ``threads=1``, ``--rounds``
times alternating after a run that is not counted (it compiles the update for this shape into
XLA's cache), env-steps/s and their ratio (the env's threaded kernel must not slow the learner:
``redundant_env/engine/_jit.py``'s ``set_threads``). Needs the ``fast`` extra.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def line(env_id: str) -> float:
    """The multi-criterion row's IQM on the env's training-evaluation tasks (train split)."""
    from baselines.scoring.metrics import iqm
    from baselines.scoring.v1_scoring import rollout
    from baselines.training.settings import train_spec

    spec = train_spec(env_id)
    rows = _rows(env_id)
    seeds = spec.eval_record["eval_task_seeds"]
    eps = rollout(rows["multi-criterion"], seeds, split="train", env_id=env_id)
    return float(iqm(np.array([e["return"] for e in eps])))


def _rows(env_id: str) -> dict[str, Any]:
    from baselines.scoring.v1_scoring import SETTINGS, V1_ID, make_row
    from baselines.scoring.v2_scoring import SETTINGS_V2, V2_ID

    settings = {V1_ID: SETTINGS, V2_ID: SETTINGS_V2}[env_id]
    return {"multi-criterion": make_row("multi-criterion", settings["multi-criterion"])}


def run_one(
    trainer: str,
    seed: int,
    env_id: str,
    timesteps: int,
    eval_freq: int,
    target: float,
    num_envs: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    algo: str = "ppo",
) -> dict[str, Any]:
    """One training run in a fresh process, as ``python -m baselines.training.train`` runs it
    (:func:`baselines.training.train.train`): its env-steps/s and its seconds to the line."""
    from baselines.training.settings import recipe_settings

    n = num_envs or recipe_settings(algo, env_id)[1]
    with tempfile.TemporaryDirectory() as d:
        code = (
            "from baselines.training.train import train\n"
            f"train({algo!r}, {timesteps}, {seed}, {n}, {d!r}, {eval_freq}, checkpoint_freq={timesteps}, "
            f"progress=False, env_id={env_id!r}, env_kwargs={env_kwargs or {}!r}, trainer={trainer!r})"
        )
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        cfg = json.loads((Path(d) / "config.json").read_text())
        history = json.loads((Path(d) / "history.json").read_text())
    train_s = cfg["train_time_s"]
    passed = [h for h in history if h["return"] >= target]
    return {
        "trainer": trainer,
        "seed": seed,
        "steps": cfg["timesteps"],
        "train_s": train_s,
        "command_s": wall,
        "steps_per_s": cfg["timesteps"] / train_s,
        "best": max(h["return"] for h in history),
        "passed_at_steps": passed[0]["timesteps"] if passed else None,
        "to_line_s": passed[0]["train_s"] if passed else train_s,
    }


def race(env_id: str, seeds: list[int], timesteps: int, eval_freq: int, algo: str = "ppo") -> dict[str, Any]:
    target = line(env_id)
    print(f"{env_id}: the multi-criterion line on the evaluation tasks is {target:.1f}", flush=True)
    runs = []
    for k, seed in enumerate(seeds):
        for trainer in ("sb3", "jax") if k % 2 == 0 else ("jax", "sb3"):
            r = run_one(trainer, seed, env_id, timesteps, eval_freq, target, algo=algo)
            runs.append(r)
            at = f"{r['to_line_s']:.1f} s ({r['passed_at_steps']} steps)" if r["passed_at_steps"] else "never"
            print(
                f"  {trainer} seed {seed}: {r['steps_per_s']:,.0f} env-steps/s, best {r['best']:.1f}, "
                f"the line at {at}; {r['train_s']:.1f} s training, {r['command_s']:.1f} s the command",
                flush=True,
            )
    out: dict[str, Any] = {
        "algo": algo,
        "env": env_id,
        "line": target,
        "timesteps": timesteps,
        "eval_freq": eval_freq,
        "runs": runs,
    }
    for trainer in ("sb3", "jax"):
        mine = [r for r in runs if r["trainer"] == trainer]
        out[trainer] = {
            "median_steps_per_s": statistics.median(r["steps_per_s"] for r in mine),
            "median_to_line_s": statistics.median(r["to_line_s"] for r in mine),
            "passed": sum(r["passed_at_steps"] is not None for r in mine),
            "runs": len(mine),
        }
    out["speed_ratio"] = out["jax"]["median_steps_per_s"] / out["sb3"]["median_steps_per_s"]
    out["to_line_ratio"] = out["jax"]["median_to_line_s"] / out["sb3"]["median_to_line_s"]
    return out


def _print_race(r: dict[str, Any]) -> None:
    print("\n| trainer | median env-steps/s | median seconds to the line | passed |")
    print("|---|---|---|---|")
    for t in ("sb3", "jax"):
        s = r[t]
        rate, to_line = f"{s['median_steps_per_s']:,.0f}", f"{s['median_to_line_s']:.1f}"
        print(f"| {t} | {rate} | {to_line} | {s['passed']} of {s['runs']} |")
    ratios = f"{r['speed_ratio']:.2f}× the env-steps/s, {r['to_line_ratio']:.2f}× the seconds to the line"
    print(f"\njax / sb3: {ratios}")


def threads_check(num_envs: int, timesteps: int, rounds: int) -> dict[str, Any]:
    """The jax trainer at ``num_envs`` arms under ``threads="auto"`` against ``threads=1``."""
    from baselines.scoring.v1_scoring import V1_ID

    rates: dict[str, list[float]] = {"auto": [], "1": []}
    run_one("jax", 99, V1_ID, timesteps, timesteps, np.inf, num_envs, {"threads": 1})  # warm XLA's cache
    for k in range(rounds):
        for threads in ("auto", 1) if k % 2 == 0 else (1, "auto"):
            r = run_one("jax", k, V1_ID, timesteps, timesteps, np.inf, num_envs, {"threads": threads})
            rates[str(threads)].append(r["steps_per_s"])
            print(f"  threads={threads!r} round {k}: {r['steps_per_s']:,.0f} env-steps/s", flush=True)
    ratios = [a / b for a, b in zip(rates["auto"], rates["1"], strict=True)]
    print(
        f"\n{num_envs} arms: auto / serial per round {', '.join(f'{x:.2f}' for x in ratios)}; "
        f"median {statistics.median(ratios):.2f}"
    )
    return {"num_envs": num_envs, "timesteps": timesteps, "rates": rates, "ratios": ratios}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="RedundantPuma-v1")
    ap.add_argument("--algo", default="ppo", choices=["ppo", "sac"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument(
        "--timesteps", type=int, default=None, help="per run (default 500000; --threads-check 200000)"
    )
    ap.add_argument("--eval-freq", type=int, default=10_240)
    ap.add_argument("--threads-check", action="store_true")
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None, help="write the measurements as JSON")
    a = ap.parse_args(argv)
    if a.threads_check:
        result = threads_check(a.num_envs, a.timesteps or 200_000, a.rounds)
    else:
        result = race(a.env, a.seeds, a.timesteps or 500_000, a.eval_freq, a.algo)
        _print_race(result)
    if a.out is not None:
        a.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
