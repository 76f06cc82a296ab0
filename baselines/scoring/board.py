"""The v1 leaderboard as a folder of result files, and the board rendered from one.

``python -m baselines.scoring.benchmark evaluate`` writes, beside the board, one result file per
shipped row and variant (:mod:`baselines.scoring.results`, without the machine's commit and
versions, so the files are a pure function of the code) to ``results/RedundantPuma-v1/``. A
board is a function of such a folder: :func:`render` reads every result file (shipped or a
user's) and computes the same tables, claims and robustness columns as a direct run, without
running anything (``python -m baselines.scoring.benchmark render --results DIR``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .results import load_results, result_record
from .score import Score
from .spec import V1_BENCHMARK
from .stats import claims_of
from .v1_scoring import SETTINGS, TEST_SETS, V1_ID, ceiling_for, summarize_row

__all__ = ["RESULTS_DIR", "render", "shipped_results", "summarize_sets", "write_rendered"]

#: Where a board's result files go, under its output folder.
RESULTS_DIR = f"results/{V1_ID}"


def summarize_sets(result: dict[str, Any], sets: dict[str, dict[str, list[dict[str, Any]]]]) -> None:
    """Each seed set's rows and episodes, and the rows over both sets, into ``result`` (each
    row's statistics against the analytic gradient's on the same tasks), and the claims."""
    ref_name = V1_BENCHMARK.reference
    top = ceiling_for({})  # the table's paths are the tasks' (perturbed plant, any controller)
    for set_name, eps in sets.items():
        ref = eps.get(ref_name)
        summary = {name: summarize_row(e, ref, top) for name, e in eps.items()}
        result["sets"][set_name] = {"task_seeds": TEST_SETS[set_name], "rows": summary, "episodes": eps}
    all_eps = {name: sets["A"][name] + sets["B"][name] for name in sets["A"]}
    result["rows"] = {name: summarize_row(e, all_eps.get(ref_name), top) for name, e in all_eps.items()}
    result["claims"] = claims_of(all_eps, result["rows"], ref_name)


def shipped_results(result: dict[str, Any]) -> dict[str, str]:
    """The result files of a nominal board's own rows (not the ones it read from result files),
    nominal and under each variant: ``{relative path: text}``."""
    own = [r for r in result["rows"] if r not in result.get("submitted", [])]
    files: dict[str, str] = {}

    def add(
        row: str, variant: str, episodes: list[dict[str, Any]], summary: dict[str, Any], kw: dict
    ) -> None:
        s = Score(
            V1_BENCHMARK, row, variant, V1_BENCHMARK.seeds, episodes, summary, kw, SETTINGS.get(row, {})
        )
        files[f"{RESULTS_DIR}/{row}.{variant}.json"] = (
            json.dumps(result_record(s, commit=False), indent=1) + "\n"
        )

    for row in own:
        eps = [e for s in result["sets"].values() for e in s["episodes"][row]]
        add(row, "nominal", eps, result["rows"][row], {})
    for name, v in result.get("variants", {}).items():
        for row in own:
            if row in v["rows"]:
                add(row, name, v["episodes"][row], v["rows"][row], v["env_kwargs"])
    return files


def render(folder: Path) -> dict[str, Any]:
    """The nominal board (rows, sets, claims, robustness columns) from the result files of
    ``folder``, as :func:`baselines.scoring.benchmark.evaluate` computes it from a run."""
    recs = load_results(folder, V1_BENCHMARK)
    sets: dict[str, dict[str, list[dict[str, Any]]]] = {name: {} for name in TEST_SETS}
    seeds_of: dict[str, list[int]] = {}
    for row, by_variant in recs.items():
        rec = by_variant.get("nominal")
        if rec is None:
            continue
        for set_name, seeds in TEST_SETS.items():
            inside = set(seeds)
            sets[set_name][row] = [e for e in rec["episodes"] if e["task_seed"] in inside]
        if rec.get("train_seeds"):
            seeds_of[row] = [int(s) for s in rec["train_seeds"]]
    result: dict[str, Any] = {"env": V1_ID, "split": "test", "sets": {}, "agents": seeds_of, "failed": {}}
    summarize_sets(result, sets)
    variants: dict[str, dict[str, Any]] = {}
    for name, var in V1_BENCHMARK.variants.items():
        eps = {row: bv[name]["episodes"] for row, bv in recs.items() if name != "nominal" and name in bv}
        if eps:
            ref = eps.get(V1_BENCHMARK.reference)
            rows = {r: summarize_row(e, ref, ceiling_for(var.env_kwargs)) for r, e in eps.items()}
            variants[name] = {"title": var.title, "env_kwargs": var.env_kwargs, "rows": rows, "episodes": eps}
    if variants:
        result["variants"] = variants
    return result


def write_rendered(folder: Path, out: Path) -> Path:
    """Render the board of ``folder`` and write ``<out>/RedundantPuma-v1-rendered.{md,json}``
    (one group; no figures: the Pareto figure's grid curves are a run's, not result files)."""
    from redundant_env.control import laws
    from redundant_env.files import atomic_write_group

    from .v1_tables import markdown

    result = render(folder)
    stem = f"{V1_ID}-rendered"
    result |= {"perturbed": False, "controller": laws.DEFAULT_LAW, "settings": SETTINGS,
               "command": f"python -m baselines.scoring.benchmark render --results {folder}"}  # fmt: skip
    files = {
        f"{stem}.json": json.dumps(result, indent=1),
        f"{stem}.md": "\n".join(markdown(result, stem, False)) + "\n",
    }
    atomic_write_group(out, stem, files)
    return out / f"{stem}.md"
