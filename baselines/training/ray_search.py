"""Hyperparameter search on Ray Tune (``python -m baselines.training.ray_sweep search``) and what the
sweep's runs share with it: the search spaces, a setting's split into SB3 arguments and the
number of envs, and the best setting of a search record.

**search** tunes one algorithm on the train split with Ray Tune: Optuna's TPE sampler
(``--searcher optuna``; ``random`` samples the same space uniformly) over :data:`SPACES`, with
ASHA early stopping (``--scheduler asha``) on the primary score of the evaluation callback (IQM
of the returns on train tasks :data:`baselines.scoring.v1_scoring.V1_EVAL_SEEDS`). The test split is never
used. Results go to ``<out>/<algo>.json`` and ``.md`` (every trial's setting, score and curve,
and the best setting); rerunning the command resumes an interrupted search
(``Tuner.restore``, errored trials rerun). The shipped settings are the best of the committed
search (a test checks that :data:`baselines.training.settings.HYPERPARAMS_V1` agrees).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_group
from redundant_env.provenance import git_commit, versions

from ..agents import AGENTS
from ..scoring.v1_scoring import EVAL_NOISE, V1_ID

__all__ = ["SEARCHES", "SPACES", "search", "searches_folder", "split_setting", "tuned"]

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
        raise SystemExit(
            'baselines.training.ray_sweep needs Ray Tune: pip install "redundant-puma[tune]"'
        ) from exc
    return ray


def tuned(record: dict[str, Any]) -> tuple[dict[str, Any], int]:
    """``(SB3 settings, num_envs)`` that a search record's best setting makes: the best over the
    search's starting point (:data:`baselines.training.settings.SEARCH_BASE_V1`)."""
    from .settings import SEARCH_BASE_V1

    hyper, num_envs = split_setting(record["best"], record["algo"])
    return {**SEARCH_BASE_V1[record["algo"]], **hyper}, num_envs


def split_setting(
    setting: dict[str, Any], algo: str, default_envs: int | None = None
) -> tuple[dict[str, Any], int]:
    """``(SB3 keyword arguments, num_envs)`` of a sweep setting (``net_arch`` into
    ``policy_kwargs``, ``num_envs`` apart, ``default_envs`` or v1's where it has none; the rest
    as SB3 arguments)."""
    from .settings import V1_NUM_ENVS

    kw = {k: v for k, v in setting.items() if k not in _NOT_SB3}
    if "net_arch" in setting:
        kw["policy_kwargs"] = {"net_arch": list(setting["net_arch"])}
    return kw, int(setting.get("num_envs", V1_NUM_ENVS[algo] if default_envs is None else default_envs))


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

    from .settings import SEARCH_BASE_V1
    from .train import train

    algo = config["algo"]
    hyper, num_envs = split_setting(_decode(algo, config), algo)
    hyper = {**SEARCH_BASE_V1[algo], **hyper}  # the search's own starting point, not the shipped one
    run_dir = Path(tune.get_context().get_trial_dir()) / "run"
    env_id = config.get("env_id", V1_ID)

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
        env_id=env_id,
        hyperparams=hyper,
        on_eval=report,
        recipe=config.get("recipe", "plain"),
    )


def searches_folder(env_id: str = V1_ID, recipe_name: str = "plain") -> Path:
    """Where a search's record goes: ``leaderboards/searches`` (v1, the plain recipe: the
    shipped settings' searches), else ``leaderboards/searches/<v1|v2>-<recipe>``."""
    from .settings import train_spec

    spec = train_spec(env_id)
    return SEARCHES / (spec.searches if recipe_name == "plain" else f"{spec.runs}-{recipe_name}")


def search(
    algo: str,
    samples: int,
    timesteps: int,
    out: Path | None = None,
    storage: Path = Path("runs") / "tune",
    searcher: str = "optuna",
    scheduler: str = "asha",
    seed: int = 0,
    address: str | None = None,
    num_cpus: int | None = None,
    eval_freq: int | None = None,
    command: str = "python -m baselines.training.ray_sweep search",
    env_id: str = V1_ID,
    recipe_name: str = "plain",
) -> dict[str, Any]:
    """Tune ``algo`` on the train split of ``env_id`` under the recipe ``recipe_name``
    (:mod:`baselines.training.randomise`: its training env and its evaluation, the mean of the
    nominal and the noisy IQM where it has ``eval_noisy``); write ``out/<algo>.json`` and ``.md``
    (``out``: :func:`searches_folder`); return the record."""
    from .randomise import recipe
    from .settings import train_spec

    ray = _ray()
    chosen, _ = recipe(recipe_name), train_spec(env_id)  # a ValueError naming the known ones
    _check_search(algo, samples, timesteps, searcher, scheduler, chosen.min_envs)
    out, eval_freq = out or searches_folder(env_id, recipe_name), int(eval_freq or max(timesteps // 10, 1))
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    space = {**_tune_space(algo, searcher), "algo": algo, "seed": seed, "timesteps": timesteps}
    space.update({"eval_freq": eval_freq, "env_id": env_id, "recipe": recipe_name})
    where = searches_folder(env_id, recipe_name).relative_to(SEARCHES)
    prefix = f"{str(where).replace('/', '-')}-" if str(where) != "." else ""
    name = f"{prefix}{algo}-{searcher}-{scheduler}-{samples}x{timesteps}-seed{seed}"
    t0 = time.perf_counter()
    tuner = _tuner(Path(storage).resolve(), name, space, samples, timesteps, searcher, scheduler, seed)
    trials = _trials_of(algo, tuner.fit())
    done = [t for t in trials if t["score_last"] is not None and int(t["timesteps"]) >= timesteps]
    best = max(done, key=lambda t: float(t["score_last"])) if done else None
    record = {
        "env": env_id,
        "split": "train",
        **({} if recipe_name == "plain" else {"recipe": chosen.record()}),
        "algo": algo,
        "searcher": searcher,
        "scheduler": scheduler,
        "samples": samples,
        "timesteps": timesteps,
        "seed": seed,
        "space": {k: list(v) for k, v in SPACES[algo].items()},
        "metric": _metric(env_id, chosen.eval_noisy),
        "best": None if best is None else best["setting"],
        "trials": trials,
        "wall_seconds": time.perf_counter() - t0,
        "command": command,
        "commit": git_commit(),
        "versions": versions(),
    }
    _write_search(out, algo, record)
    return record


def _metric(env_id: str, noisy: bool) -> str:
    """What a search's trials are scored on."""
    from .settings import train_spec

    seeds = train_spec(env_id).eval_record["eval_task_seeds"]
    metric = f"IQM of the returns on the train tasks {seeds[0]}–{seeds[-1]} (the env's training evaluation)"
    if noisy:
        metric = f"mean of the nominal and the noisy ({EVAL_NOISE}) {metric}"
    return metric + ", last evaluation"


def _check_search(
    algo: str, samples: int, timesteps: int, searcher: str, scheduler: str, min_envs: int = 1
) -> None:
    if algo not in SPACES:
        raise ValueError(f"algo must be one of {sorted(SPACES)}, got {algo!r}")
    few = [n for n in SPACES[algo].get("num_envs", ("choice", []))[1] if n < min_envs]
    if few:  # a trial with them would have no perturbed arm (Recipe.groups refuses it)
        raise ValueError(f"the {algo} space samples num_envs {few}, fewer than the recipe's {min_envs} arms")
    if searcher not in ("optuna", "random"):
        raise ValueError(f"searcher must be 'optuna' or 'random', got {searcher!r}")
    if scheduler not in ("asha", "fifo"):
        raise ValueError(f"scheduler must be 'asha' or 'fifo', got {scheduler!r}")
    if samples < 1 or timesteps < 1:
        raise ValueError(f"samples and timesteps must be >= 1, got {samples} and {timesteps}")


def _tuner(
    storage: Path,
    name: str,
    space: dict[str, Any],
    samples: int,
    timesteps: int,
    searcher: str,
    scheduler: str,
    seed: int,
) -> Any:
    """The Tuner of the search ``name`` under ``storage``: restored (errored trials rerun) when
    an interrupted one is there, else a new one with the sampler and the scheduler."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    trainable = tune.with_resources(_search_trainable, {"cpu": 1})
    if tune.Tuner.can_restore(storage / name):
        print(f"resuming the search in {storage / name}", flush=True)
        return tune.Tuner.restore(str(storage / name), trainable, resume_errored=True)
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
    return tune.Tuner(
        trainable,
        param_space=space,
        tune_config=tune.TuneConfig(
            metric="score", mode="max", search_alg=search_alg, scheduler=sched, num_samples=samples
        ),
        run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=0),
    )


def _trials_of(algo: str, grid: Any) -> list[dict[str, Any]]:
    """Every trial of a finished Tune grid: its setting, last and best score, steps, error, curve."""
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
    return trials


def _write_search(out: Path, algo: str, record: dict[str, Any]) -> None:
    md = [
        f"# {record['env']}: {algo.upper()} hyperparameter search on the train split"
        + (f" (recipe {record['recipe']['name']})" if "recipe" in record else ""),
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
