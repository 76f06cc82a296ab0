"""Score the benchmark and write its leaderboard: ``RedundantPuma-v1`` with its variants by
default, the paper's ``RedundantPuma-v0`` table with ``--env v0``.

    python -m baselines.evaluate [--variants all|none|NAME,...] [--policies NAME ...]
                                 [--agents DIR] [--anfis-models DIR] [--no-figures]   # RedundantPuma-v1
    python -m baselines.evaluate --env v0 [--policies NAME ...] [--episodes 10]
                                 [--task default|random|random-mismatch] [--out leaderboards]
                                 [--agents leaderboards/agents] [--anfis-models anfis/models]
                                 [--controller pinv|pid|adaptive] [--no-figures] [--no-progress]

Your own policy or agent: ``--policy module:Class`` or ``--agent PATH`` score it and write its
result files, :mod:`baselines.scoring.submit`.

v1 (the default) runs :mod:`baselines.scoring.benchmark` (the v1 test split, its own rows,
statistics and figures) with every flag that applies to it, every variant of the benchmark as a
robustness column unless ``--variants`` says otherwise (``none``: the nominal table alone;
``--task random-mismatch``: the perturbed-plant table, without variants); ``--episodes`` and
``--task random`` do not apply (the v1 leaderboard scores its fixed test tasks) and are refused
with a message.

v0 (``--env v0``): for each policy, episodes with seeds ``0 … N-1`` on the chosen task, run by
the one scorer (:func:`baselines.scoring.rows.run_episodes`); per episode the metrics of
:func:`baselines.scoring.metrics.episode_metrics`; per policy each column by the estimand of
:data:`baselines.scoring.metrics.ESTIMANDS` (interquartile mean with a 95 % stratified-bootstrap CI for
the scores, the plain fraction with a Wilson CI for success, the worst episode for peak torque
and min h). Written as one group (``redundant_env.files.atomic_write_group``): a crash or a kill
never leaves a half-written leaderboard, nor a new ``.json`` beside an old ``.md``:

``--controller`` picks the tracking controller under every row (default: the paper's computed
torque, ``pinv``); ``pid`` and ``adaptive`` write ``RedundantPuma-v0-<task>-<controller>.*``. The
``damped-least-squares`` row is a controller itself (it replaces ``J⁺``), so it runs only under
``pinv``.

* ``<out>/RedundantPuma-v0[-<task>][-<controller>].md`` — the ranked table;
* ``<out>/RedundantPuma-v0[-<task>][-<controller>].json`` — every episode's raw metrics, the
  command and the settings;
* ``<out>/figures/<task>/<policy>.png`` — the paper's figure set for the first episode, and
  ``<out>/figures/<task>/comparison.png`` — all policies' h(t) and ``|τ|(t)``;
* ``<out>/RedundantPuma-v0[-<task>][-<controller>].run.json`` — what depends on the machine and
  the moment: the commit, the date, the package versions, the wall time and each policy's time
  per call (also printed). Git ignores it; the other files are a pure function of the code and
  the seeds, so rerunning the command rewrites them byte for byte.

Progress lines (rows done, episodes per second, time left) go to stderr unless
``--no-progress``; a learned row's torch network runs on one thread, as in training.

**Primary score**: the episode return of the env's documented reward (default weights),
``Σ_t [min(h_min / h_safe, 1) − RMS |e|/1 mm − mean Σ_j (τ_j/τmax_j)²/3] − 50 · terminated``
with ``h_safe = 0.25 h_max`` — it rewards keeping a safe distance from the singularity and
penalises tracking error, torque effort and an episode that ends early, together.

**Faults stay in their row**: rows are listed without reading any artefact, and a row's nets or
agents are loaded only when it runs; a policy that raises, returns a non-finite action, or whose
artefact is missing or corrupt is reported as a failed row with the reason, and the others still
run. Shipped agents are read in the safe format of :mod:`baselines.agents` only (no pickle).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import redundant_env  # noqa: F401  (registers the env)
from redundant_env.control import laws
from redundant_env.layout import H_MAX
from redundant_env.provenance import run_record

from .agents import AGENTS
from .policies import classical_policies
from .scoring.leaderboard import (
    ENV_ID,
    machine_part,
    policy_time_markdown,
    read_leaderboard,
    render_figures,
    render_markdown,
    stem,
    write_leaderboard,
)
from .scoring.metrics import aggregate
from .scoring.rows import AgentTrace, Entry, available_entries, run_episodes, shown
from .scoring.runtime import Progress, one_torch_thread

__all__ = [
    "ENV_ID",
    "AgentTrace",
    "Entry",
    "available_entries",
    "evaluate",
    "main",
    "read_leaderboard",
    "render_markdown",
    "run_episodes",
    "write_leaderboard",
]


def evaluate(
    entries: Sequence[Entry],
    episodes: int = 10,
    task: str = "default",
    out: Path | None = Path("leaderboards"),
    figures: bool = True,
    progress: bool = True,
    command: str = "",
    env_kwargs: dict[str, Any] | None = None,
    controller: str = laws.DEFAULT_LAW,
) -> dict[str, Any]:
    """Run the entries under the tracking ``controller`` and (if ``out``) write the leaderboard
    files; returns the results."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    laws.get(controller)  # ValueError naming the registered laws
    t0 = time.perf_counter()
    base_kwargs = {"task": task, "controller": controller, **(env_kwargs or {})}
    seeds = list(range(episodes))
    results: dict[str, Any] = {
        "env_id": ENV_ID,
        "task": task,
        "controller": controller,
        "env_kwargs": base_kwargs,
        "episodes": episodes,
        "seeds": seeds,
        "primary_score": "return",
        "command": command,
        "h_max": H_MAX,
        "policies": {},
    }
    traces: dict[str, AgentTrace] = {}
    setups: dict[str, Any] = {}
    total = sum(len(e.strata) for e in entries) * episodes
    bar = Progress(f"{stem(task, controller)} leaderboard", total, len(entries), progress)
    for entry in entries:
        row = _run_row(entry, base_kwargs, seeds, controller, figures, (traces, setups), bar)
        skipped = len(entry.strata) * episodes - len(row["episodes"])
        bar.row_done(entry.name, row["reason"], skipped if row["status"] == "failed" else 0)
        results["policies"][entry.name] = row
    bar.close()
    pure, times = machine_part(results)
    results["run"] = run_record(command, wall_seconds=time.perf_counter() - t0, policy_us=times)
    if out is not None:
        where = f"figures/{task}{laws.suffix(controller)}"
        pngs = render_figures(traces, setups, where) if figures and traces else {}
        write_leaderboard(pure, Path(out), pngs, results["run"])
    return results


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m baselines.evaluate", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--policies",
        nargs="+",
        default=None,
        metavar="NAME",
        help="rows to evaluate (default: all): the classical baselines "
        f"({', '.join(p.name for p in classical_policies())}), anfis, anfis-miso and one row per "
        "algorithm of the shipped agents (v1: its own rows, `python -m baselines.scoring.benchmark`)",
    )
    parser.add_argument(
        "--agents",
        type=Path,
        default=None,
        help="folder of shipped SB3 agents (default: leaderboards/agents, v1: leaderboards/agents/v1); "
        "only the safe format is read",
    )
    parser.add_argument(
        "--anfis-models",
        type=Path,
        default=None,
        help="folder of the ANFIS nets (default: anfis/models, as `python -m anfis.train` writes them)",
    )
    parser.add_argument(
        "--episodes", type=int, default=None, help="v0: episodes per policy (seeds 0…N-1; default 10)"
    )
    parser.add_argument(
        "--task",
        choices=["default", "random", "random-mismatch"],
        default="default",
        help="the paper's task, or a held-out suite: random circles (with perturbed plants); "
        "v1: random-mismatch is its perturbed variant",
    )
    parser.add_argument(
        "--controller",
        choices=list(laws.LAWS),
        default=laws.DEFAULT_LAW,
        help="the tracking controller under every row (default: the paper's computed torque)",
    )
    parser.add_argument("--out", type=Path, default=Path("leaderboards"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    parser.add_argument(
        "--env",
        choices=["v0", "v1", "RedundantPuma-v0", "RedundantPuma-v1"],
        default="v1",
        help="v1 (default): the benchmark's test split, as `python -m baselines.scoring.benchmark "
        "evaluate` (--task random-mismatch: its perturbed variant); v0: the paper's task",
    )
    _v1_flags(parser)
    return parser


def _v1_flags(parser: argparse.ArgumentParser) -> None:
    """The flags of the v1 leaderboard only."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="v1: worker processes that score the rows (default 1: all in this process)",
    )
    parser.add_argument(
        "--address", default=None, help="v1: a Ray cluster to score on (local, auto, ray://…)"
    )
    parser.add_argument(
        "--variants",
        default=None,
        help="v1: the variants scored as robustness columns (default: all; none: the nominal table "
        "alone; or NAME,...)",
    )


def _run_row(
    entry: Entry,
    base_kwargs: dict[str, Any],
    seeds: list[int],
    controller: str,
    figures: bool,
    traced: tuple[dict[str, AgentTrace], dict[str, Any]],
    bar: Progress,
) -> dict[str, Any]:
    """One row's episodes (its first episode traced into ``traced`` for the figures); a row
    that raises becomes a failed row with the reason and the episodes it ran."""
    traces, setups = traced
    row: dict[str, Any] = {"status": "ok", "reason": "", "note": entry.note, "episodes": []}
    try:
        policies = entry.load()
        one_torch_thread(if_imported=True)  # a learned row's network: one thread, as in training
        for stratum, policy in zip(entry.strata, policies, strict=True):
            kwargs = {**base_kwargs, **policy.env_kwargs}
            if not laws.is_default(controller) and kwargs["controller"] != controller:
                raise ValueError(
                    f"this row runs its own controller {kwargs['controller']!r}; it has no row under "
                    f"{controller!r}"
                )
            row["env_kwargs"] = {k: v for k, v in policy.env_kwargs.items()}
            want = figures and entry.name not in traces
            eps, rec, setup = run_episodes(policy, seeds, ENV_ID, trace=want, **kwargs)
            row["episodes"] += [{**m, "stratum": stratum} for m in eps]
            if rec is not None:
                traces[entry.name], setups[entry.name] = rec, setup
            bar.add(len(seeds))
        row["aggregate"] = {k: list(v) for k, v in aggregate(row["episodes"]).items()}
    except Exception as exc:  # a failing policy becomes a failed row; the others go on
        row = {
            "status": "failed",
            "reason": f"{type(exc).__name__}: {exc}",
            "note": entry.note,
            "episodes": row["episodes"],
        }
    return row


def _command(args: argparse.Namespace) -> str:
    """The command that rewrites this leaderboard: its options that change what it holds (not
    ``--out``, ``--no-progress``), so the file is the same whichever way it was asked for."""
    cmd = ["python -m baselines.evaluate --env v0"]
    if args.task != "default":
        cmd.append(f"--task {args.task}")
    if not laws.is_default(args.controller):
        cmd.append(f"--controller {args.controller}")
    if args.episodes not in (None, 10):
        cmd.append(f"--episodes {args.episodes}")
    if args.policies:
        cmd.append("--policies " + " ".join(args.policies))
    for flag, path in (("--agents", args.agents), ("--anfis-models", args.anfis_models)):
        if path is not None:
            cmd.append(f"{flag} {shown(path)}")
    if args.no_figures:
        cmd.append("--no-figures")
    return " ".join(cmd)


def _main_v1(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """``--env v1``: the v1 leaderboard with every flag that applies to it; the others refused."""
    if args.episodes is not None:
        parser.error("--episodes applies to v0: the v1 leaderboard scores its fixed 60 test tasks")
    if args.task == "random":
        parser.error("--task random is a v0 suite; v1's variant is --task random-mismatch (perturbed plants)")
    from .scoring.benchmark import main as benchmark_main

    argv = ["evaluate", "--out", str(args.out), "--controller", args.controller]
    argv += ["--perturbed"] if args.task == "random-mismatch" else []
    argv += ["--policies", *args.policies] if args.policies else []
    argv += ["--agents", str(args.agents)] if args.agents is not None else []
    argv += ["--anfis-models", str(args.anfis_models)] if args.anfis_models is not None else []
    argv += ["--no-figures"] if args.no_figures else []
    argv += ["--no-progress"] if args.no_progress else []
    argv += ["--workers", str(args.workers)] if args.workers is not None else []
    argv += ["--address", args.address] if args.address is not None else []
    default = "" if args.task == "random-mismatch" else "all"  # the variants: columns of the nominal table
    variants = args.variants if args.variants is not None else default
    argv += ["--variants", variants] if variants not in ("", "none") else []
    return benchmark_main(argv)


#: the flags that score a user's own policy or agent (:mod:`baselines.scoring.submit`)
_SUBMIT_FLAGS = ("--policy", "--agent", "--trust-pickle")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a.split("=", 1)[0] in _SUBMIT_FLAGS for a in argv):  # a user's row: its result files
        from .scoring.submit import main as submit_main

        return submit_main(["RedundantPuma-v1" if a == "v1" else a for a in argv])
    parser = _parser()
    args = parser.parse_args(argv)
    if args.env in ("v1", "RedundantPuma-v1"):
        return _main_v1(parser, args)
    for flag, value in (
        ("--variants", args.variants),
        ("--workers", args.workers),
        ("--address", args.address),
    ):
        if value is not None:
            parser.error(f"{flag} applies to v1 (the benchmark's leaderboard)")
    episodes = 10 if args.episodes is None else args.episodes
    if episodes < 1:
        parser.error("--episodes must be >= 1")
    agents = AGENTS if args.agents is None else args.agents
    known = available_entries(agents, args.anfis_models)
    classical = {p.name for p in classical_policies()} | {"anfis", "anfis-miso"}
    if not set(known) - classical:
        print(
            f"warning: no shipped SB3 agents in {agents} (folders <algo>-seed<S>/ with "
            "policy.safetensors and config.json): the leaderboard has no SB3 rows",
            file=sys.stderr,
        )
    names = args.policies or [
        n for n in known if laws.is_default(args.controller) or n != "damped-least-squares"
    ]
    unknown = [n for n in names if n not in known]
    if unknown:
        parser.error(f"unknown policies {unknown}; known: {list(known)}")
    results = evaluate(
        [known[n] for n in names],
        episodes,
        args.task,
        args.out,
        not args.no_figures,
        not args.no_progress,
        _command(args),
        controller=args.controller,
    )
    print(render_markdown(machine_part(results)[0]))
    print("Policy time per call on this machine (µs, IQM [95 % CI]; compare rows of one run only):\n")
    print(policy_time_markdown(results))
    written = args.out / stem(args.task, args.controller)
    print(f"written: {written}.md, .json, .run.json" + ("" if args.no_figures else ", figures/"))
    print(f"wall time: {results['run']['wall_seconds']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
