"""Agent sweeps on Ray: trials of (algorithm × seed × setting) on ``RedundantPuma-v1``.

    python -m baselines.training.ray_sweep run    [--algos sac td3 ppo] [--seeds 0 1 2 3 4] [--timesteps N]
                                         [--grid KEY=V1,V2 ...] [--address ADDR] [--out DIR]
    python -m baselines.training.ray_sweep search --algo ppo [--samples 8] [--timesteps N]
                                         [--searcher optuna|random] [--scheduler asha|fifo]

Needs the ``tune`` extra (``pip install "redundant-puma[tune]"``: ``ray[tune]`` and Optuna).

**run** trains every trial as :func:`baselines.training.train.train` does, on the v1 train split, one CPU
per trial, as Ray tasks: on a local Ray instance (``ray.init()``, one trial per core) by default,
on a cluster with ``--address`` (``auto`` or ``ray://host:10001``). A trial's setting is the
algorithm's shipped one for the env and the recipe (:func:`baselines.training.settings.recipe_settings`:
:data:`~baselines.training.settings.HYPERPARAMS_V1` unless the recipe's own search chose others)
or, with ``--grid``, each point of the grid over it. Each finished trial returns its artefacts to
the driver (the best policy in the safe format, ``config.json``, ``history.json``: the files of
:mod:`baselines.agents`, so no file system is shared with the workers), which writes them, one
folder at a time (a temporary folder, then a rename), to ``<out>/<algo>-seed<S>/`` (``--grid``:
``<out>/<algo>-<setting>/<algo>-seed<S>/``); ``<out>`` defaults to ``leaderboards/agents/v1``,
where ``python -m baselines.scoring.benchmark evaluate`` finds them. ``sweep.json`` in ``<out>`` records
every trial's status.

* **Rerunning skips finished trials**: a trial is finished when its folder holds a
  ``config.json`` whose ``trial`` key (algorithm, seed, steps, envs, all its settings, env
  options) is the trial's; a folder holding another trial (one trained with other settings,
  e.g. before a new search changed the shipped ones) is never taken for finished nor
  overwritten: the command stops first.
* **Failed trials are retried**: Ray retries a trial that raised or whose worker died
  (``--retries``, 1 by default); a retry resumes from the trial's newest checkpoint when it
  runs where the first attempt ran (``<runs>/<folder>.<trial key>/``, the trial's own); a
  trial that still fails is recorded as failed, and the next run of the command trains it again.

**search** tunes one algorithm with Ray Tune (:mod:`baselines.training.ray_search`).
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import itertools
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..agents import AGENTS, CONFIG_FILE, HISTORY_FILE, POLICY_FILE
from ..scoring.v1_scoring import V1_ID
from ..scoring.v2_scoring import V2_ID
from .randomise import RECIPES, recipe
from .ray_search import SEARCHES, SPACES, _ray, search, split_setting, tuned
from .settings import agents_folder
from .sweep_files import merge_record, write_folder

__all__ = [
    "SPACES",
    "V1_AGENTS",
    "Trial",
    "agents_folder",
    "main",
    "plan",
    "run_trials",
    "search",
    "trial_key",
    "tuned",
]

#: Where the v1 agents are shipped (``python -m baselines.scoring.benchmark evaluate`` reads them).
V1_AGENTS = AGENTS / "v1"
#: A trial's keys that count in its key only where they differ from these (so that the keys of
#: v1's plain trials, made before the keys existed, stay theirs).
_KEY_DEFAULTS = {"env_id": V1_ID, "recipe": "plain", "trainer": "sb3"}


class Trial(dict):
    """One trial: ``algo``, ``seed``, ``timesteps``, ``num_envs``, ``hyperparams`` (all its SB3
    arguments: the shipped ones with the grid point's over them), ``env_kwargs``, ``eval_freq``,
    ``folder`` (relative to the output folder), ``env_id``, ``recipe`` and ``trainer`` (``sb3``
    or ``jax``). A ``dict``, so that it travels to a Ray worker as plain data."""


def trial_key(trial: dict[str, Any]) -> str:
    """A hash of what decides a trial's result (not where it is written); ``env_id``,
    ``recipe`` and ``trainer`` count where they are not v1, the plain recipe and SB3 (v1's
    shipped trials' keys)."""
    keys = ("algo", "seed", "timesteps", "num_envs", "hyperparams", "env_kwargs", "eval_freq")
    picked = {k: trial[k] for k in keys}
    picked.update({k: trial[k] for k, default in _KEY_DEFAULTS.items() if trial.get(k, default) != default})
    if "recipe" in picked:  # the recipe's content, not its name or notes
        rec = recipe(picked["recipe"]).record()
        picked["recipe"] = {k: v for k, v in rec.items() if k not in ("name", "notes")}
    text = json.dumps(picked, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _parse_grid(items: Sequence[str]) -> list[dict[str, Any]]:
    """``["learning_rate=1e-4,3e-4", "num_envs=1,4"]`` -> the grid's points (JSON values)."""
    axes: list[tuple[str, list[Any]]] = []
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ValueError(f"--grid takes KEY=V1,V2,...; got {item!r}")
        try:
            axes.append((key, [json.loads(v) for v in values.split(",")]))
        except json.JSONDecodeError as exc:
            raise ValueError(f"--grid {item!r}: each value must be JSON (numbers, true/false)") from exc
    return [
        dict(zip([k for k, _ in axes], point, strict=True))
        for point in itertools.product(*[v for _, v in axes])
    ]


def _slug(setting: dict[str, Any]) -> str:
    text = ",".join(f"{k}={json.dumps(v, separators=(',', ''))}" for k, v in sorted(setting.items()))
    return "".join(c if c.isalnum() or c in "=.,-_" else "_" for c in text)


def plan(
    algos: Sequence[str],
    seeds: Sequence[int],
    timesteps: dict[str, int],
    grid: Sequence[dict[str, Any]] = (),
    env_kwargs: dict[str, Any] | None = None,
    eval_freq: dict[str, int] | None = None,
    env_id: str = V1_ID,
    recipe_name: str = "plain",
    trainer: str = "sb3",
) -> list[Trial]:
    """The trials of a run: every algorithm × grid point (or the shipped setting) × seed, on
    ``env_id`` (v1 or v2) with the recipe ``recipe_name`` (:mod:`baselines.training.randomise`),
    trained by ``trainer`` (``sb3``, or ``jax``: PPO and SAC)."""
    from .jax_train import ALGOS, TRAINERS
    from .settings import recipe_settings, train_spec

    train_spec(env_id)
    chosen = recipe(recipe_name)
    if trainer not in TRAINERS:
        raise ValueError(f"trainer must be one of {TRAINERS}, got {trainer!r}")
    if trainer == "jax" and set(algos) - set(ALGOS):
        raise ValueError(f"the jax trainer has algos {ALGOS}, got {sorted(set(algos) - set(ALGOS))}")

    out: list[Trial] = []
    for algo in algos:
        base, base_envs = recipe_settings(algo, env_id, recipe_name)
        steps = int(timesteps[algo])
        if steps < 1:
            raise ValueError(f"timesteps of {algo} must be >= 1, got {steps}")
        for point in grid or [{}]:
            over, num_envs = split_setting(point, algo, base_envs)
            chosen.groups(num_envs)  # a ValueError now, not on a worker, where no arm is perturbed
            # the settings in full (the recipe's with the point over them), so that the trial
            # key changes when they do
            hyper = {**copy.deepcopy(base), **over}
            for seed in seeds:
                folder = f"{algo}-seed{seed}" if not point else f"{algo}-{_slug(point)}/{algo}-seed{seed}"
                out.append(
                    Trial(
                        algo=algo,
                        seed=int(seed),
                        timesteps=steps,
                        num_envs=num_envs,
                        hyperparams=hyper,
                        env_kwargs=dict(env_kwargs or {}),
                        eval_freq=int((eval_freq or {}).get(algo, max(steps // 20, 1))),  # 20 points
                        folder=folder,
                        env_id=env_id,
                        recipe=recipe_name,
                        trainer=trainer,
                    )
                )
    return out


def _train_trial(trial: dict[str, Any], runs: str, command: str) -> dict[str, Any]:
    """Run one trial (on a Ray worker): train, then return the shipped files' contents."""
    from .checkpoints import Checkpoints
    from .train import train

    # the run folder is the trial's own (its key in the name): a retry on the same node resumes
    # from its checkpoints, and another trial aimed at the same output folder never does
    run_dir = Path(runs) / f"{trial['folder']}.{trial_key(trial)}"
    trainer = trial.get("trainer", "sb3")  # the jax trainer writes no checkpoints: a retry reruns
    resume = trainer == "sb3" and bool(Checkpoints(run_dir / "checkpoints").newest_first())
    cfg = train(
        trial["algo"],
        trial["timesteps"],
        trial["seed"],
        trial["num_envs"],
        run_dir,
        trial["eval_freq"],
        checkpoint_freq=max(trial["timesteps"] // 5, 1),
        resume=resume,
        progress=False,
        env_id=trial["env_id"],
        hyperparams=trial["hyperparams"],
        env_kwargs=trial["env_kwargs"],
        command=command,
        recipe=trial["recipe"],
        trainer=trainer,
    )
    cfg["trial"] = trial_key(trial)
    cfg["sweep_setting"] = trial["hyperparams"]
    cfg["host"] = os.uname().nodename
    return {
        CONFIG_FILE: json.dumps(cfg, indent=1) + "\n",
        HISTORY_FILE: (run_dir / HISTORY_FILE).read_text(),
        POLICY_FILE: (run_dir / f"best_{POLICY_FILE}").read_bytes(),
    }


def _finished(out: Path, trial: dict[str, Any]) -> bool:
    """Whether ``out/<folder>`` holds this trial's result; raises if it holds another trial's."""
    cfg_path = out / trial["folder"] / CONFIG_FILE
    if not cfg_path.is_file():
        return False
    try:
        key = json.loads(cfg_path.read_text()).get("trial")
    except (OSError, json.JSONDecodeError, AttributeError):
        key = None
    if key != trial_key(trial):
        raise ValueError(
            f"{cfg_path.parent} holds another trial (trial key {key!r}, this run's {trial_key(trial)!r}); "
            "choose another --out or remove the folder"
        )
    return (out / trial["folder"] / POLICY_FILE).is_file()


def run_trials(
    trials: Sequence[Trial],
    out: Path = V1_AGENTS,
    runs: Path = Path("runs") / "ray",
    address: str | None = None,
    retries: int = 1,
    command: str = "python -m baselines.training.ray_sweep run",
    num_cpus: int | None = None,
) -> dict[str, Any]:
    """Run the trials that ``out`` does not hold yet on Ray; gather each finished one into
    ``out`` as it ends; record every trial's status in ``out/sweep.json``; return that record."""
    ray = _ray()
    out = Path(out)
    todo = [t for t in trials if not _finished(out, t)]
    status: dict[str, dict[str, Any]] = {
        t["folder"]: {"trial": trial_key(t), "status": "skipped (finished)"} for t in trials if t not in todo
    }
    print(f"{len(trials)} trials: {len(trials) - len(todo)} finished, {len(todo)} to run", flush=True)
    t0 = time.perf_counter()
    if todo:
        if not ray.is_initialized():
            ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=True)(_train_trial)
        runs_abs = str(Path(runs).resolve())
        pending = {remote.remote(dict(t), runs_abs, command): t for t in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            trial = pending.pop(ready[0])
            try:
                files = ray.get(ready[0])
            except Exception as exc:  # the trial failed after its retries: recorded, rerun next time
                status[trial["folder"]] = {
                    "trial": trial_key(trial),
                    "status": "failed",
                    "error": repr(exc)[:2000],
                }
                print(f"failed: {trial['folder']}: {exc!r}"[:500], file=sys.stderr, flush=True)
                continue
            dest = write_folder(out, trial["folder"], files)
            cfg = json.loads(files[CONFIG_FILE])
            status[trial["folder"]] = {
                "trial": trial_key(trial),
                "status": "finished",
                "wall_time_s": cfg["wall_time_s"],
                "best_return": cfg["best_return"],
            }
            print(
                f"finished: {dest} ({cfg['timesteps']} steps, {cfg['wall_time_s']:.0f} s, "
                f"best train-task IQM {cfg['best_return']:.1f})",
                flush=True,
            )
    record = merge_record(out, status, time.perf_counter() - t0, command)
    return record


def _parser() -> argparse.ArgumentParser:
    from .settings import HYPERPARAMS_V1

    ap = argparse.ArgumentParser(
        prog="python -m baselines.training.ray_sweep", description=__doc__.split("\n")[0]
    )
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="train algorithm × seed × setting trials and gather them")
    r.add_argument("--algos", nargs="+", default=sorted(HYPERPARAMS_V1), choices=sorted(HYPERPARAMS_V1))
    r.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    r.add_argument(
        "--timesteps",
        nargs="+",
        default=None,
        metavar="[ALGO=]N",
        help="env-steps per trial, for all (N) or per algorithm (ppo=500000 sac=30000); "
        "default: each algorithm's V1_TIMESTEPS",
    )
    r.add_argument("--grid", nargs="*", default=[], metavar="KEY=V1,V2", help="settings over the shipped one")
    r.add_argument("--env", default=V1_ID, choices=[V1_ID, V2_ID], help="the env id to train on")
    r.add_argument(
        "--recipe", default="plain", choices=sorted(RECIPES), help="baselines/training/randomise.py"
    )
    r.add_argument("--trainer", default="sb3", choices=["sb3", "jax"], help="jax: PPO, SAC; the fast extra")
    r.add_argument("--out", type=Path, default=None, help="default: agents_folder(env, recipe, trainer)")
    r.add_argument("--runs", type=Path, default=Path("runs") / "ray", help="training runs (on the workers)")
    r.add_argument("--retries", type=int, default=1)
    s = sub.add_parser("search", help="tune one algorithm on the train split (Ray Tune)")
    s.add_argument("--algo", required=True, choices=sorted(SPACES))
    s.add_argument("--samples", type=int, default=8)
    s.add_argument("--timesteps", type=int, required=True)
    s.add_argument("--searcher", choices=["optuna", "random"], default="optuna")
    s.add_argument("--scheduler", choices=["asha", "fifo"], default="asha")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--eval-freq", type=int, default=None)
    s.add_argument("--env", default=V1_ID, choices=[V1_ID, V2_ID], help="the env id to tune on")
    s.add_argument("--recipe", default="plain", choices=sorted(RECIPES), help="the training recipe")
    s.add_argument("--out", type=Path, default=None, help=f"default: {SEARCHES}[/<v1|v2>-<recipe>]")
    s.add_argument("--storage", type=Path, default=Path("runs") / "tune")
    for p in (r, s):
        p.add_argument("--address", default=None, help="Ray cluster (auto, ray://host:10001); default: local")
        p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance")
    return ap


def _steps(ap: argparse.ArgumentParser, items: Sequence[str], recipe_name: str = "plain") -> dict[str, int]:
    """Env-steps per algorithm from ``--timesteps`` (``N`` for all, ``ALGO=N`` for one) over
    each algorithm's default (:data:`baselines.training.settings.V1_TIMESTEPS`, or
    :data:`~baselines.training.settings.ROBUST_TIMESTEPS` under a robust recipe)."""
    from .settings import ROBUST_TIMESTEPS, V1_TIMESTEPS

    steps = dict(V1_TIMESTEPS if recipe_name == "plain" else ROBUST_TIMESTEPS)
    for item in items:
        algo, sep, n = item.rpartition("=")
        try:
            value = int(float(n))
        except ValueError:
            ap.error(f"--timesteps takes N or ALGO=N, got {item!r}")
        if sep:
            if algo not in steps:
                ap.error(f"--timesteps: unknown algorithm {algo!r}")
            steps[algo] = value
        else:
            steps = dict.fromkeys(steps, value)
    return steps


def main(argv: Sequence[str] | None = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    command = "python -m baselines.training.ray_sweep " + " ".join(argv if argv is not None else sys.argv[1:])
    if a.command == "search":
        rec = search(
            a.algo,
            a.samples,
            a.timesteps,
            a.out,
            a.storage,
            a.searcher,
            a.scheduler,
            a.seed,
            a.address,
            a.num_cpus,
            a.eval_freq,
            command,
            a.env,
            a.recipe,
        )
        print(f"best setting: {rec['best']}")
        return 0
    steps = _steps(ap, a.timesteps or [], a.recipe)
    try:
        trials = plan(
            a.algos,
            a.seeds,
            steps,
            _parse_grid(a.grid),
            env_id=a.env,
            recipe_name=a.recipe,
            trainer=a.trainer,
        )
        out = a.out if a.out is not None else agents_folder(a.env, a.recipe, a.trainer)
        rec = run_trials(trials, out, a.runs, a.address, a.retries, command, a.num_cpus)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    failed = [k for k, v in rec["trials"].items() if v["status"] == "failed"]
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
