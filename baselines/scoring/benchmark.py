"""``RedundantPuma-v1``: the sweep of the classical baselines on the train split, the
leaderboard of the test split and the agents' learning curves.

    python -m baselines.scoring.benchmark sweep      [--episodes 32]   # train seeds 0 … N-1
    python -m baselines.scoring.benchmark evaluate   [--perturbed] [--controller pinv|pid|adaptive]
                                             [--policies NAME ...] [--agents DIR] [--anfis-models DIR]
                                             [--variants all|NAME,...] [--results DIR]
                                             [--workers N] [--address ADDR]
                                             [--no-figures] [--no-progress]
    python -m baselines.scoring.benchmark curves [--version v2]       # the agents' learning curves
    python -m baselines.scoring.benchmark render --results DIR        # a board from result files

The rows and the scorer are :mod:`baselines.scoring.v1_scoring`'s. ``evaluate`` runs every row (or the
``--policies`` asked for) on both test sets; a row whose artefact is missing or corrupt (a
truncated ``policy.safetensors``, NaN weights, a bad ``anfis/models/v1.json``), or whose policy
raises or returns a non-finite action, is listed as failed with its reason, and every other row
is computed and written. ``--controller`` picks the tracking controller under every row (default:
computed torque, ``pinv``); a table under another controller is
``RedundantPuma-v1[-perturbed]-<controller>`` and has no ``damped-least-squares`` row (that row is
a controller of its own: it replaces ``J⁺``).

The parameters of each classical row (:data:`SETTINGS`) are the best of the sweep on the train
split, ``leaderboards/RedundantPuma-v1-sweep.json`` (a test checks that they agree); the test
split is never used to choose anything. Every written file is a pure function of the code and the
seeds; wall times, policy times, the commit and the versions go to ``<stem>.run.json`` beside it
(ignored by git). Progress goes to stderr (``--no-progress``: none).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from redundant_env.control import laws
from redundant_env.files import atomic_write_group, figure_png
from redundant_env.provenance import RUN_SUFFIX, run_record

from .board import shipped_results, summarize_sets, write_rendered
from .cluster import ProcessRunner, ray_runner
from .pareto import draw_pareto
from .results import join_results
from .runtime import Progress, one_torch_thread
from .scorer import Runner, Runs, load_rows, score_rows
from .v1_scoring import (
    GRIDS,
    SETTINGS,
    SINGULAR_FRACTION,
    TEST_SETS,
    V1_EVAL_SEEDS,
    V1_ID,
    agent_folders,
    agent_rows,
    classical_rows,
    learned_rows,
    make_row,
    rollout,
    rollout_agents,
    summarize_row,
    v1_rows,
)
from .v1_tables import markdown
from .variants import draw_robustness, run_variants, variant_names, variant_of

#: The ``controller`` options a table can run under.

__all__ = [
    "GRIDS",
    "SETTINGS",
    "SINGULAR_FRACTION",
    "TEST_SETS",
    "V1_EVAL_SEEDS",
    "V1_ID",
    "agent_rows",
    "classical_rows",
    "evaluate",
    "learned_rows",
    "main",
    "rollout",
    "rollout_agents",
    "summarize_row",
    "v1_rows",
]


def _command(perturbed: bool, controller: str, rows: Sequence[str] | None, agents: Path | None,
             models: Path | None, figures: bool, results: Path | None = None) -> str:  # fmt: skip
    """The command that rewrites this table: its options that change what it holds."""
    cmd = "python -m baselines.scoring.benchmark evaluate" + (" --perturbed" if perturbed else "")
    cmd += f" --results {results}" if results is not None else ""
    cmd += "" if laws.is_default(controller) else f" --controller {controller}"
    cmd += f" --policies {' '.join(rows)}" if rows is not None else ""
    cmd += f" --agents {agents}" if agents is not None else ""
    cmd += f" --anfis-models {models}" if models is not None else ""
    return cmd + ("" if figures else " --no-figures")


Episodes = list[dict[str, Any]]


def _run_rows(
    loaders: dict[str, Any],
    kw: dict[str, Any],
    progress: Progress,
    planned: dict[str, int],
    runner: Runner | None = None,
) -> tuple[dict[str, dict[str, Episodes]], dict[str, str], dict[str, Runs], dict[str, float]]:
    """Every row on both test sets: ``(episodes by set and row, failed rows' reasons, the rows
    that ran, each row's policy time per step in µs)``. A row that cannot load, raises
    or acts non-finitely fails alone (``planned``: each row's episodes, for the progress line)."""
    loaded, failed = load_rows(loaders)
    for name, reason in failed.items():
        progress.row_done(name, reason, skipped=planned[name])
    sets, failed_runs, times = score_rows(
        loaded, TEST_SETS, lambda what, n: progress.add(n, what), runner, **kw
    )
    for name in loaded:
        progress.row_done(name, failed_runs.get(name, ""))
    failed.update(failed_runs)
    return sets, failed, {n: r for n, r in loaded.items() if n not in failed}, times


def evaluate(
    out: Path,
    perturbed: bool = False,
    controller: str = laws.DEFAULT_LAW,
    rows: Sequence[str] | None = None,
    agents: Path | None = None,
    models: Path | None = None,
    figures: bool = True,
    progress: bool = True,
    results: Path | None = None,
    variants: Sequence[str] = (),
    address: str | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """The test-split leaderboard (both seed sets) under the tracking ``controller``, written to
    ``out`` as one group with its Pareto figure (unless ``figures`` is false) and the run's
    record; returns the results. ``rows``: the names to run (default: every row of
    :func:`~.v1_scoring.v1_rows`); ``agents``, ``models``: the agents and the v1 ANFIS (default: the
    shipped ones); ``results``: result files (:mod:`.results`) whose rows join the table;
    ``variants``: the variants to score every row under too (robustness columns, :mod:`.variants`);
    ``address``: a Ray cluster to spread the scoring over, else ``workers`` processes here
    (:mod:`.cluster`; the same files)."""
    kw = _table_options(perturbed, controller, variants)
    loaders = _selected(v1_rows(controller, agents, models), rows)
    one_torch_thread()
    t0 = time.perf_counter()
    planned = _planned(loaders, agents)
    bar = Progress(f"{V1_ID} leaderboard", sum(planned.values()), len(loaders), progress)
    command = _command(perturbed, controller, rows, agents, models, figures, results)
    command += f" --variants {','.join(variants)}" if variants else ""
    head = {"env": V1_ID, "split": "test", "perturbed": perturbed, "controller": controller}
    head["command"] = command
    pool = ProcessRunner(workers) if address is None and workers > 1 else None
    try:
        runner = ray_runner(address) if address is not None else pool
        result, seconds, policy_us = _score(
            head, loaders, kw, (bar, progress), planned, runner, variants, results
        )
        result["curves"] = _grid_curves(result["rows"], kw, runner) if figures else {}
        t1 = time.perf_counter()
        if variants:
            result["variants"] = run_variants(result.pop("ran"), variants, planned, progress, runner)
    finally:
        if pool is not None:
            pool.close()
    stem = f"{V1_ID}{'-perturbed' if perturbed else ''}{laws.suffix(controller)}"
    run = run_record(
        command, wall_seconds=seconds, curves_seconds=t1 - t0 - seconds,
        variants_seconds=time.perf_counter() - t1, policy_us_per_step=policy_us,
    )  # fmt: skip
    result.pop("ran", None)
    _write(out, stem, result, run, figures)
    result["run"] = run
    return result


def _table_options(perturbed: bool, controller: str, variants: Sequence[str]) -> dict[str, Any]:
    """The env options of the table; ``ValueError`` for an unknown law or variants of a table
    other than the nominal one."""
    laws.get(controller)  # ValueError naming the registered laws
    kw: dict[str, Any] = {"perturbed": perturbed}
    if not laws.is_default(controller):  # under pinv the damped-least-squares row keeps its own law
        kw["controller"] = controller
    if variants and variant_of(kw) != "nominal":
        raise ValueError(
            "--variants are columns of the nominal table (no --perturbed, the default controller)"
        )
    return kw


def _score(
    head: dict[str, Any], loaders: dict[str, Any], kw: dict[str, Any], bar: tuple[Progress, bool],
    planned: dict[str, int], runner: Runner | None, variants: Sequence[str], results: Path | None,
) -> tuple[dict[str, Any], float, dict[str, float]]:  # fmt: skip
    """The nominal table's rows (see :func:`evaluate`): ``(result, seconds, policy µs per step)``;
    the rows that ran under ``result["ran"]``, for the variants."""
    t0 = time.perf_counter()
    sets, failed, ran, policy_us = _run_rows(loaders, kw, bar[0], planned, runner)
    seeds_of = {n: [int(s) for s, _ in rs if s is not None] for n, rs in ran.items() if rs[0][0] is not None}
    submitted = [] if results is None else join_results(results, variant_of(kw), sets, seeds_of)
    result: dict[str, Any] = {**head, "sets": {}, "settings": SETTINGS, "agents": seeds_of, "failed": failed}
    result.update({"submitted": submitted} if submitted else {})
    summarize_sets(result, sets)
    bar[0].close()
    result["ran"] = ran
    return result, time.perf_counter() - t0, policy_us


def _planned(loaders: dict[str, Any], agents: Path | None) -> dict[str, int]:
    """Each row's episodes: the test tasks times its training seeds (agents found by name)."""
    n_tasks = sum(len(s) for s in TEST_SETS.values())
    strata = {n: len(runs) for n, runs in _agent_folders(agents).items()}
    return {n: n_tasks * strata.get(n, 1) for n in loaders}


def _grid_curves(
    rows: dict[str, Any], kw: dict[str, Any], runner: Runner | None = None
) -> dict[str, list[dict[str, Any]]]:
    """The swept rows' grids on the same test tasks, for the figure only (chosen on train)."""
    grids = {
        name: [(g, make_row(name, g)) for g in grid]
        for name, grid in GRIDS.items()
        if name in rows and rows[name].get("information") != "privileged"  # the figure's are feedback rows
    }
    runs: dict[str, Runs] = {
        f"{name} {i}": [(None, p)] for name, grid in grids.items() for i, (_, p) in enumerate(grid)
    }
    sets, failed, _ = score_rows(runs, {"all": TEST_SETS["A"] + TEST_SETS["B"]}, None, runner, **kw)
    if failed:
        raise RuntimeError(f"the grid curves failed: {failed}")
    return {
        name: [
            {"setting": g, **summarize_row(sets["all"][f"{name} {i}"], None)} for i, (g, _) in enumerate(grid)
        ]
        for name, grid in grids.items()
    }


def _selected(loaders: dict[str, Any], rows: Sequence[str] | None) -> dict[str, Any]:
    """The loaders of ``rows`` (all when ``None``); ``ValueError`` naming unknown rows."""
    if rows is None:
        return loaders
    unknown = [r for r in rows if r not in loaders]
    if unknown:
        raise ValueError(f"unknown v1 rows {unknown}; known: {list(loaders)}")
    return {r: loaders[r] for r in rows}


def _write(out: Path, stem: str, result: dict[str, Any], run: dict[str, Any], figures: bool) -> None:
    """The leaderboard's files as one group: the results, the table, the run record, the figure."""
    files: dict[str, bytes | str] = {
        f"{stem}.json": json.dumps(result, indent=1),
        f"{stem}.md": "\n".join(markdown(result, stem, figures)) + "\n",
        f"{stem}{RUN_SUFFIX}": json.dumps(run, indent=1) + "\n",
    }
    if figures:
        title = f"{stem}: 60 test tasks; curves through the swept settings (chosen on the train split)"
        files[f"figures/v1/{stem}-pareto.png"] = figure_png(
            draw_pareto(result["rows"], result["curves"], title)
        )
    if not result["perturbed"] and laws.is_default(result["controller"]):  # the nominal table
        files.update(shipped_results(result))  # the rows as result files: a board renders from them
    if figures and result.get("variants"):
        title = f"{stem}: every row under each variant of the benchmark (60 test tasks)"
        files[f"figures/v1/{stem}-robustness.png"] = figure_png(
            draw_robustness(result["rows"], result["variants"], title)
        )
    atomic_write_group(out, stem, files)


def _agent_folders(agents: Path | None) -> dict[str, list[tuple[str, Path]]]:
    return agent_folders("v1", agents)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.scoring.benchmark", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("command", choices=["sweep", "evaluate", "curves", "render"])
    ap.add_argument("--episodes", type=int, default=32, help="sweep: train tasks per setting")
    ap.add_argument("--perturbed", action="store_true", help="evaluate on the perturbed-plant variant")
    ap.add_argument(
        "--controller",
        choices=list(laws.LAWS),
        default=laws.DEFAULT_LAW,
        help="the tracking controller under every row",
    )
    ap.add_argument("--policies", nargs="+", default=None, metavar="NAME", help="evaluate: the rows to run")
    ap.add_argument("--agents", type=Path, default=None, help="evaluate: the v1 agents (default: shipped)")
    ap.add_argument("--anfis-models", type=Path, default=None, help="evaluate: folder of anfis v1.json")
    ap.add_argument("--no-figures", action="store_true", help="evaluate: no Pareto figure, no grid curves")
    ap.add_argument(
        "--results",
        type=Path,
        default=None,
        help="evaluate: a folder of result files whose rows join the table; render: the folder to render",
    )
    ap.add_argument(
        "--variants", default="", help="evaluate: variants to add as columns (comma-separated, or all)"
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=None,
        help="evaluate: worker processes that score the jobs (default 1: all in this process; on a "
        "machine of many cores, up to its cores)",
    )
    ap.add_argument(
        "--address",
        default=None,
        help="evaluate: spread the scoring over Ray (local, auto, ray://host:10001)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    ap.add_argument("--version", choices=["v1", "v2"], default="v1", help="curves: the agents of v1 or of v2")
    ap.add_argument("--out", type=Path, default=Path("leaderboards"))
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    if a.command != "evaluate":
        given = [f for f, v in (("--policies", a.policies), ("--agents", a.agents),
                 ("--anfis-models", a.anfis_models), ("--perturbed", a.perturbed or None),
                 ("--no-figures", a.no_figures or None)) if v is not None]  # fmt: skip
        if given:
            ap.error(f"{', '.join(given)} apply to evaluate only")
    if a.command == "sweep":
        from .v1_sweep import sweep

        sweep(a.episodes, a.out)
    elif a.command == "curves":
        from .curves import write_curves

        write_curves(a.out, a.version)
    elif a.command == "render":
        if a.results is None:
            ap.error("render needs --results DIR (a folder of result files)")
        write_rendered(a.results, a.out)
    else:
        try:
            r = evaluate(
                a.out, a.perturbed, a.controller, a.policies, a.agents, a.anfis_models,
                not a.no_figures, not a.no_progress, a.results, variant_names(a.variants), a.address,
                1 if a.workers is None else a.workers,
            )  # fmt: skip
        except ValueError as exc:
            ap.error(str(exc))
        run = r["run"]
        print(
            f"v1 rows evaluated in {run['wall_seconds']:.1f} s (the figure's grid curves "
            f"{run['curves_seconds']:.1f} s more, the variants {run['variants_seconds']:.1f} s); "
            f"failed rows: {', '.join(r['failed']) or 'none'}",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
