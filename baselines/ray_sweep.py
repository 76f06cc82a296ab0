"""Agent sweeps on Ray: trials of (algorithm × seed × setting) on ``RedundantPuma-v1``.

    python -m baselines.ray_sweep run    [--algos sac td3 ppo] [--seeds 0 1 2 3 4] [--timesteps N]
                                         [--grid KEY=V1,V2 ...] [--address ADDR] [--out DIR]
    python -m baselines.ray_sweep search --algo ppo [--samples 8] [--timesteps N]
                                         [--searcher optuna|random] [--scheduler asha|fifo]

Needs the ``tune`` extra (``pip install "redundant-puma[tune]"``: ``ray[tune]`` and Optuna).

**run** trains every trial as :func:`baselines.train.train` does, on the v1 train split, one CPU
per trial, as Ray tasks: on a local Ray instance (``ray.init()``, one trial per core) by default,
on a cluster with ``--address`` (``auto`` or ``ray://host:10001``). A trial's setting is the
algorithm's shipped one (:data:`baselines.train_settings.HYPERPARAMS_V1`) or, with ``--grid``, each point
of the grid over it. Each finished trial returns its artefacts to the driver (the best policy in
the safe format, ``config.json``, ``history.json``: the files of :mod:`baselines.agents`, so no
file system is shared with the workers), which writes them, one folder at a time (a temporary
folder, then a rename), to ``<out>/<algo>-seed<S>/`` (``--grid``:
``<out>/<algo>-<setting>/<algo>-seed<S>/``); ``<out>`` defaults to ``leaderboards/agents/v1``,
where ``python -m baselines.benchmark evaluate`` finds them. ``sweep.json`` in ``<out>`` records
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

**search** tunes one algorithm on the train split with Ray Tune: Optuna's TPE sampler
(``--searcher optuna``; ``random`` samples the same space uniformly) over :data:`SPACES`, with
ASHA early stopping (``--scheduler asha``) on the primary score of the evaluation callback (IQM
of the returns on train tasks :data:`baselines.train.V1_EVAL_SEEDS`). The test split is never
used. Results go to ``<out>/<algo>.json`` and ``.md`` (every trial's setting, score and curve,
and the best setting); rerunning the command resumes an interrupted search
(``Tuner.restore``, errored trials rerun). The shipped settings are the best of the committed
search (a test checks that :data:`baselines.train_settings.HYPERPARAMS_V1` agrees).
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import itertools
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_group, atomic_write_text, folder_mode
from redundant_env.provenance import git_commit, versions

from .agents import AGENTS, CONFIG_FILE, HISTORY_FILE, POLICY_FILE
from .v1_scoring import V1_ID

__all__ = ["SPACES", "V1_AGENTS", "Trial", "main", "plan", "run_trials", "search", "trial_key", "tuned"]

#: Where the v1 agents are shipped (``python -m baselines.benchmark evaluate`` reads them).
V1_AGENTS = AGENTS / "v1"
#: Where the search results go.
SEARCHES = AGENTS.parent / "searches"
#: The off-policy algorithms' space (SAC and TD3 search the same one).
_OFF_POLICY_SPACE: dict[str, tuple[Any, ...]] = {
    "learning_rate": ("loguniform", 1e-4, 1e-3),
    "batch_size": ("choice", [128, 256]),
    "gamma": ("choice", [0.98, 0.99]),
    "tau": ("choice", [0.005, 0.02]),
    "num_envs": ("choice", [1, 4]),
}
#: The Tune search space of each algorithm: ``name -> ("loguniform", lo, hi)`` or
#: ``("choice", [values])``; ``net_arch`` and ``num_envs`` are not SB3 arguments of the
#: algorithm (they go to ``policy_kwargs`` and to the vector env).
SPACES: dict[str, dict[str, tuple[Any, ...]]] = {
    "ppo": {
        "learning_rate": ("loguniform", 1e-4, 1e-3),
        "n_steps": ("choice", [128, 256, 512]),
        "batch_size": ("choice", [128, 256, 512]),
        "n_epochs": ("choice", [5, 10]),
        "gamma": ("choice", [0.98, 0.99, 0.995]),
        "gae_lambda": ("choice", [0.9, 0.95]),
        "ent_coef": ("choice", [0.0, 0.001]),
        "net_arch": ("choice", [[64, 64], [128, 128]]),
        "num_envs": ("choice", [16, 32]),
    },
    "sac": dict(_OFF_POLICY_SPACE),
    "td3": dict(_OFF_POLICY_SPACE),
}
#: Keys of a setting that are not SB3 arguments of the algorithm.
_NOT_SB3 = ("net_arch", "num_envs")


def _ray():
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - exercised without the extra
        raise SystemExit('baselines.ray_sweep needs Ray Tune: pip install "redundant-puma[tune]"') from exc
    return ray


def tuned(record: dict[str, Any]) -> tuple[dict[str, Any], int]:
    """``(SB3 settings, num_envs)`` that a search record's best setting makes: the best over the
    search's starting point (:data:`baselines.train_settings.SEARCH_BASE_V1`)."""
    from .train_settings import SEARCH_BASE_V1

    hyper, num_envs = split_setting(record["best"], record["algo"])
    return {**SEARCH_BASE_V1[record["algo"]], **hyper}, num_envs


def split_setting(setting: dict[str, Any], algo: str) -> tuple[dict[str, Any], int]:
    """``(SB3 keyword arguments, num_envs)`` of a sweep setting (``net_arch`` into
    ``policy_kwargs``, ``num_envs`` apart; the rest as SB3 arguments)."""
    from .train_settings import V1_NUM_ENVS

    kw = {k: v for k, v in setting.items() if k not in _NOT_SB3}
    if "net_arch" in setting:
        kw["policy_kwargs"] = {"net_arch": list(setting["net_arch"])}
    return kw, int(setting.get("num_envs", V1_NUM_ENVS[algo]))


class Trial(dict):
    """One trial: ``algo``, ``seed``, ``timesteps``, ``num_envs``, ``hyperparams`` (all its SB3
    arguments: the shipped ones with the grid point's over them), ``env_kwargs``, ``eval_freq``
    and ``folder`` (relative to the output folder). A ``dict``, so that it travels to a Ray
    worker as plain data."""


def trial_key(trial: dict[str, Any]) -> str:
    """A hash of what decides a trial's result (not where it is written)."""
    keys = ("algo", "seed", "timesteps", "num_envs", "hyperparams", "env_kwargs", "eval_freq")
    text = json.dumps({k: trial[k] for k in keys}, sort_keys=True)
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
) -> list[Trial]:
    """The trials of a run: every algorithm × grid point (or the shipped setting) × seed."""
    from .train_settings import HYPERPARAMS_V1

    out: list[Trial] = []
    for algo in algos:
        if algo not in HYPERPARAMS_V1:
            raise ValueError(f"algo must be one of {sorted(HYPERPARAMS_V1)}, got {algo!r}")
        steps = int(timesteps[algo])
        if steps < 1:
            raise ValueError(f"timesteps of {algo} must be >= 1, got {steps}")
        for point in grid or [{}]:
            over, num_envs = split_setting(point, algo)
            # the settings in full (the shipped ones with the point over them), so that the trial
            # key changes when the shipped settings do
            hyper = {**copy.deepcopy(HYPERPARAMS_V1[algo]), **over}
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
    resume = bool(Checkpoints(run_dir / "checkpoints").newest_first())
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
        env_id=V1_ID,
        hyperparams=trial["hyperparams"],
        env_kwargs=trial["env_kwargs"],
        command=command,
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


def _write_folder(out: Path, folder: str, files: dict[str, str | bytes]) -> Path:
    """Write a trial's files into a temporary folder beside ``out/folder``, then rename it in."""
    dest = out / folder
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    os.chmod(tmp, folder_mode())  # mkdtemp makes 0700: other users of the machine could not read it
    try:
        for name, content in files.items():
            data = content.encode() if isinstance(content, str) else content
            (tmp / name).write_bytes(data)
        if dest.exists():
            shutil.rmtree(dest)
        os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def run_trials(
    trials: Sequence[Trial],
    out: Path = V1_AGENTS,
    runs: Path = Path("runs") / "ray",
    address: str | None = None,
    retries: int = 1,
    command: str = "python -m baselines.ray_sweep run",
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
            dest = _write_folder(out, trial["folder"], files)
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
    record = _merge_record(out, status, time.perf_counter() - t0, command)
    return record


def _merge_record(
    out: Path, status: dict[str, dict[str, Any]], seconds: float, command: str
) -> dict[str, Any]:
    path = out / "sweep.json"
    old: dict[str, Any] = {}
    if path.is_file():
        try:
            old = json.loads(path.read_text()).get("trials", {})
        except (OSError, json.JSONDecodeError):
            old = {}
    for folder, s in status.items():
        if s["status"].startswith("skipped") and folder in old and old[folder].get("trial") == s["trial"]:
            continue  # keep the record of the run that made it
        old[folder] = s
    record = {
        "command": command,
        "last_run_seconds": seconds,
        "trials": dict(sorted(old.items())),
        "commit": git_commit(),
        "versions": versions(),
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")
    return record


# --------------------------------------------------------------------------------------- search


def _tune_space(algo: str, searcher: str) -> dict[str, Any]:
    from ray import tune

    space: dict[str, Any] = {}
    for name, spec in SPACES[algo].items():
        if spec[0] == "loguniform":
            space[name] = tune.loguniform(spec[1], spec[2])
        else:
            # Optuna's categorical sampler takes plain values: lists are passed by their index
            space[name] = (
                tune.choice(list(range(len(spec[1])))) if name == "net_arch" else tune.choice(spec[1])
            )
    return space


def _decode(algo: str, config: dict[str, Any]) -> dict[str, Any]:
    """A Tune config back to a sweep setting (``net_arch`` from its index)."""
    out = {k: v for k, v in config.items() if k in SPACES[algo]}
    if "net_arch" in out:
        out["net_arch"] = list(SPACES[algo]["net_arch"][1][int(out["net_arch"])])
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in out.items()}


def _search_trainable(config: dict[str, Any]) -> None:
    """A Tune trial: train with the sampled setting, reporting each evaluation."""
    from ray import tune

    from .train import train
    from .train_settings import SEARCH_BASE_V1

    algo = config["algo"]
    hyper, num_envs = split_setting(_decode(algo, config), algo)
    hyper = {**SEARCH_BASE_V1[algo], **hyper}  # the search's own starting point, not the shipped one
    run_dir = Path(tune.get_context().get_trial_dir()) / "run"

    def report(row: dict[str, Any]) -> None:
        tune.report({"score": row["return"], "timesteps": row["timesteps"], **row})

    train(
        algo,
        config["timesteps"],
        config["seed"],
        num_envs,
        run_dir,
        config["eval_freq"],
        checkpoint_freq=config["timesteps"],
        progress=False,
        env_id=V1_ID,
        hyperparams=hyper,
        on_eval=report,
    )


def search(
    algo: str,
    samples: int,
    timesteps: int,
    out: Path = SEARCHES,
    storage: Path = Path("runs") / "tune",
    searcher: str = "optuna",
    scheduler: str = "asha",
    seed: int = 0,
    address: str | None = None,
    num_cpus: int | None = None,
    eval_freq: int | None = None,
    command: str = "python -m baselines.ray_sweep search",
) -> dict[str, Any]:
    """Tune ``algo`` on the v1 train split; write ``out/<algo>.json`` and ``.md``; return the record."""
    ray = _ray()
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    if algo not in SPACES:
        raise ValueError(f"algo must be one of {sorted(SPACES)}, got {algo!r}")
    if searcher not in ("optuna", "random"):
        raise ValueError(f"searcher must be 'optuna' or 'random', got {searcher!r}")
    if scheduler not in ("asha", "fifo"):
        raise ValueError(f"scheduler must be 'asha' or 'fifo', got {scheduler!r}")
    if samples < 1 or timesteps < 1:
        raise ValueError(f"samples and timesteps must be >= 1, got {samples} and {timesteps}")
    eval_freq = int(eval_freq or max(timesteps // 10, 1))
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    space = {
        **_tune_space(algo, searcher),
        "algo": algo,
        "seed": seed,
        "timesteps": timesteps,
        "eval_freq": eval_freq,
    }
    search_alg = None
    if searcher == "optuna":
        from ray.tune.search.optuna import OptunaSearch

        search_alg = OptunaSearch(metric="score", mode="max", seed=seed)
    sched = (
        ASHAScheduler(
            time_attr="timesteps",
            max_t=timesteps,
            grace_period=max(timesteps // 4, 1),
            reduction_factor=2,
        )
        if scheduler == "asha"
        else FIFOScheduler()
    )
    trainable = tune.with_resources(_search_trainable, {"cpu": 1})
    storage = Path(storage).resolve()
    name = f"{algo}-{searcher}-{scheduler}-{samples}x{timesteps}-seed{seed}"
    t0 = time.perf_counter()
    if tune.Tuner.can_restore(storage / name):
        print(f"resuming the search in {storage / name}", flush=True)
        tuner = tune.Tuner.restore(str(storage / name), trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space=space,
            tune_config=tune.TuneConfig(
                metric="score", mode="max", search_alg=search_alg, scheduler=sched, num_samples=samples
            ),
            run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=0),
        )
    grid = tuner.fit()
    trials: list[dict[str, Any]] = []
    for i in range(len(grid)):
        res = grid[i]
        frame = res.metrics_dataframe
        curve: list[dict[str, float]] = []
        if frame is not None and len(frame):
            curve = [
                {"timesteps": int(t), "score": float(s)}
                for t, s in zip(frame["timesteps"], frame["score"], strict=True)
            ]
        trials.append(
            {
                "setting": _decode(algo, res.config or {}),
                "score_last": curve[-1]["score"] if curve else None,
                "score_best": max((c["score"] for c in curve), default=None),
                "timesteps": int(curve[-1]["timesteps"]) if curve else 0,
                "error": None if res.error is None else repr(res.error)[:500],
                "curve": curve,
            }
        )
    done = [t for t in trials if t["score_last"] is not None and int(t["timesteps"]) >= timesteps]
    best = max(done, key=lambda t: float(t["score_last"])) if done else None
    record = {
        "env": V1_ID,
        "split": "train",
        "algo": algo,
        "searcher": searcher,
        "scheduler": scheduler,
        "samples": samples,
        "timesteps": timesteps,
        "seed": seed,
        "space": {k: list(v) for k, v in SPACES[algo].items()},
        "metric": "IQM of the returns on the train tasks of baselines.train.V1_EVAL_SEEDS, last evaluation",
        "best": None if best is None else best["setting"],
        "trials": trials,
        "wall_seconds": time.perf_counter() - t0,
        "command": command,
        "commit": git_commit(),
        "versions": versions(),
    }
    _write_search(out, algo, record)
    return record


def _write_search(out: Path, algo: str, record: dict[str, Any]) -> None:
    md = [
        f"# {V1_ID}: {algo.upper()} hyperparameter search on the train split",
        "",
        f"Generated by `{record['command']}`: {record['samples']} trials of up to "
        f"{record['timesteps']} steps, "
        f"{record['searcher']} sampler, {record['scheduler']} scheduler, model seed {record['seed']}; "
        f"score: {record['metric']}. Wall time {record['wall_seconds']:.0f} s.",
        "",
        "| trial | setting | steps run | last score | best score |",
        "|---|---|---|---|---|",
    ]
    order = sorted(range(len(record["trials"])), key=lambda i: -(record["trials"][i]["score_last"] or -1e9))
    for i in order:
        t = record["trials"][i]
        mark = " **(best)**" if t["setting"] == record["best"] else ""
        last = "—" if t["score_last"] is None else f"{t['score_last']:.1f}"
        top = "—" if t["score_best"] is None else f"{t['score_best']:.1f}"
        md.append(f"| {i} | `{json.dumps(t['setting'])}`{mark} | {t['timesteps']} | {last} | {top} |")
    atomic_write_group(
        out,
        f"search-{algo}",
        {f"{algo}.json": json.dumps(record, indent=1) + "\n", f"{algo}.md": "\n".join(md) + "\n"},
    )


def main(argv: Sequence[str] | None = None) -> int:
    from .train_settings import HYPERPARAMS_V1

    ap = argparse.ArgumentParser(prog="python -m baselines.ray_sweep", description=__doc__.split("\n")[0])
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
    r.add_argument("--out", type=Path, default=V1_AGENTS)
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
    s.add_argument("--out", type=Path, default=SEARCHES)
    s.add_argument("--storage", type=Path, default=Path("runs") / "tune")
    for p in (r, s):
        p.add_argument("--address", default=None, help="Ray cluster (auto, ray://host:10001); default: local")
        p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance")
    a = ap.parse_args(argv)
    command = "python -m baselines.ray_sweep " + " ".join(argv if argv is not None else sys.argv[1:])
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
        )
        print(f"best setting: {rec['best']}")
        return 0
    from .train_settings import V1_TIMESTEPS

    steps = dict(V1_TIMESTEPS)
    for item in a.timesteps or []:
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
    try:
        trials = plan(a.algos, a.seeds, steps, _parse_grid(a.grid))
        rec = run_trials(trials, a.out, a.runs, a.address, a.retries, command, a.num_cpus)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    failed = [k for k, v in rec["trials"].items() if v["status"] == "failed"]
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
