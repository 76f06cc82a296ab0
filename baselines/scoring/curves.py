"""The learning curves of the shipped agents, against the classical rows of the leaderboard: the
v0 figure (``python -m baselines.training.train --plot``) and the v1 curves with their data
(``python -m baselines.scoring.benchmark curves``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from redundant_env.files import atomic_savefig, atomic_write_group, figure_png, read_consistent
from redundant_env.provenance import RUN_SUFFIX, run_record

from ..agents import AGENTS, LEADERBOARDS
from .leaderboard import ENV_ID
from .metrics import bootstrap_iqm
from .runtime import one_torch_thread
from .v1_scoring import SETTINGS, V1_EVAL_SEEDS, V1_ID, learned_rows, make_row, rollout

__all__ = [
    "learning_curves",
    "plot_learning_curves",
    "plot_v1_learning_curves",
    "v1_learning_curves",
    "write_curves",
]


def plot_learning_curves(
    folder: Path = AGENTS,
    out: Path = Path("leaderboards") / "figures" / "learning_curve.png",
    leaderboard: Path = LEADERBOARDS / "RedundantPuma-v0.json",
) -> Path:
    """The primary score of each shipped agent over training, with the analytic-gradient and
    ANFIS rows of the leaderboard as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    rows = json.loads(read_consistent(leaderboard))["policies"]
    lines = [
        ("analytic-gradient", "k", "--"),
        ("anfis", "r", ":"),
        ("constant-drift", "g", "-."),
        ("no-avoidance", "0.5", "-"),
    ]
    for ax in axes:
        for hist_path in sorted(Path(folder).glob("*/history.json")):
            hist = json.loads(hist_path.read_text())
            if hist:
                ax.plot(
                    [h["timesteps"] for h in hist],
                    [h["return"] for h in hist],
                    "-o",
                    ms=2.5,
                    lw=1,
                    label=hist_path.parent.name,
                )
        for name, color, ls in lines:
            if name in rows and rows[name]["status"] == "ok":
                ax.axhline(
                    rows[name]["aggregate"]["return"][0],
                    color=color,
                    ls=ls,
                    lw=1.2,
                    label=f"{name} (leaderboard)",
                )
        ax.set_xlabel("training steps")
    axes[0].set_ylabel("episode return on the default task (primary score)")
    axes[0].set_title(f"{ENV_ID}: SB3 agents against the baselines", fontsize=10)
    axes[1].set_ylim(385, 395)
    axes[1].set_title("the same, zoomed on the top 2.5 %", fontsize=10)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    atomic_savefig(fig, out)
    return out


def plot_v1_learning_curves(data: dict[str, Any], title: str):
    """The figure of :func:`v1_learning_curves`: IQM over seeds with its 95 % CI band per
    algorithm, the classical rows as horizontal lines; a full and a zoomed panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    colors = {
        "ppo": "C0",
        "sac": "C1",
        "td3": "C2",
        "ppo-robust": "C3",
        "sac-robust": "C4",
        "td3-robust": "C5",
    }
    styles = {"analytic-gradient": ("k", "--"), "multi-criterion": ("m", "-."), "anfis-v1": ("r", ":")}
    for ax in axes:
        for algo, c in data["curves"].items():
            t = np.array([p["timesteps"] for p in c["points"]])
            mid = np.array([p["iqm"] for p in c["points"]])
            lo = np.array([p["ci"][0] for p in c["points"]])
            hi = np.array([p["ci"][1] for p in c["points"]])
            color = colors.get(algo, None)
            label = f"{algo} (IQM of {len(c['seeds'])} seeds)"
            ax.plot(t, mid, "-o", ms=2.5, lw=1.2, color=color, label=label)
            ax.fill_between(t, lo, hi, color=color, alpha=0.2, lw=0)
            if "noisy" in c:
                tn = [p["timesteps"] for p in c["noisy"]]
                ax.plot(tn, [p["iqm"] for p in c["noisy"]], ":", lw=1.2, color=color, label=f"{algo}, noisy")
        for name, value in data["lines"].items():
            color, ls = styles.get(name, ("0.5", "-"))
            ax.axhline(value, color=color, ls=ls, lw=1.2, label=name)
        for name, value in data.get("lines_noisy", {}).items():
            ax.axhline(value, color="m", ls=":", lw=1.0, label=f"{name}, noisy")
        ax.set_xscale("log")
        ax.set_xlabel("training env-steps")
    axes[0].set_ylabel("IQM of the returns on 16 train tasks")
    axes[0].set_title(title, fontsize=10)
    top = max(data["lines"].values())
    axes[1].set_ylim(top - 150, top + 50)
    axes[1].set_title("the same, zoomed on the top rows", fontsize=10)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def _points(hists: dict[int, list[dict[str, Any]]], key: str) -> list[dict[str, Any]]:
    """At each evaluation every seed made, the IQM over seeds of ``key`` with its 95 % CI."""
    steps = sorted(set.intersection(*[{h["timesteps"] for h in hist} for hist in hists.values()]))
    points = []
    for t in steps:
        vals = [next(h[key] for h in hist if h["timesteps"] == t) for hist in hists.values()]
        mid, lo, hi = bootstrap_iqm([vals])
        walls = [next(h["wall_s"] for h in hist if h["timesteps"] == t) for hist in hists.values()]
        points.append(
            {"timesteps": t, "iqm": mid, "ci": [lo, hi], "seeds": vals, "wall_s": float(np.median(walls))}
        )
    return points


def _passes(points: list[dict[str, Any]], line: float) -> dict[str, Any] | None:
    """The first evaluation whose IQM over seeds is above ``line``: its steps and median wall time."""
    for p in points:
        if p["iqm"] > line:
            return {"timesteps": p["timesteps"], "wall_s": p["wall_s"]}
    return None


def _v1_lines() -> tuple[str, tuple[int, ...], dict[str, Any]]:
    lines = {n: make_row(n, SETTINGS[n]) for n in ("analytic-gradient", "multi-criterion")}
    return V1_ID, V1_EVAL_SEEDS, {**lines, **{p.name: p for p in learned_rows()}}


def _v2_lines() -> tuple[str, tuple[int, ...], dict[str, Any]]:
    from .v2_scoring import SETTINGS_V2, V2_EVAL_SEEDS, V2_ID
    from .v2_scoring import make_row as make_v2

    rows = {n: make_v2(n, kw) for n, kw in SETTINGS_V2.items()}
    return V2_ID, V2_EVAL_SEEDS, {n: p for n, p in rows.items() if p.information == "feedback"}


#: Per version: the env id, the training evaluation's train tasks and the rows drawn as lines.
_LINES = {"v1": _v1_lines, "v2": _v2_lines}
#: Per version: the option of ``python -m baselines.scoring.benchmark curves`` that writes its curves.
_CURVES_FLAG = {"v1": "", "v2": " --version v2"}


def learning_curves(version: str = "v1", agents: Path | None = None) -> dict[str, Any]:
    """The agents' learning curves on ``version`` (``"v1"``, ``"v2"``): per agent row
    (:func:`~.v1_scoring.agent_folders`), at each evaluation, the IQM over training seeds of its
    score on the training evaluation's train tasks with its 95 % bootstrap CI over seeds (a robust
    recipe's rows: the nominal score, and under the evaluation's encoder-level noise as
    ``noisy``); the feedback rows' scores on the same tasks (their lines; ``lines_noisy``: the
    multi-criterion row under that noise); and, per row, the steps and wall time at which it
    first passes the multi-criterion line."""
    from ..agents import read_json
    from .metrics import iqm
    from .v1_scoring import EVAL_NOISE, agent_folders

    lines_of = _LINES.get(version)
    if lines_of is None:
        raise ValueError(f"version must be one of {sorted(_LINES)}, got {version!r}")
    env_id, seeds, line_rows = lines_of()
    one_torch_thread()
    curves: dict[str, Any] = {}
    for name, runs in agent_folders(version, agents).items():
        hists = {int(s): read_json(f / "history.json", 16 * 1024 * 1024) for s, f in runs}
        robust = all("return_nominal" in h for hist in hists.values() for h in hist)
        c: dict[str, Any] = {
            "seeds": sorted(hists),
            "points": _points(hists, "return_nominal" if robust else "return"),
        }
        if robust:
            c["noisy"] = _points(hists, "return_noisy")
        c["wall_s"] = [hist[-1]["wall_s"] for hist in hists.values() if hist]
        curves[name] = c

    def score(p: Any, **kw: Any) -> float:
        return float(iqm(np.array([e["return"] for e in rollout(p, seeds, "train", None, env_id, **kw)])))

    lines = {name: score(p) for name, p in line_rows.items()}
    noisy = {"multi-criterion": score(line_rows["multi-criterion"], **EVAL_NOISE)}
    for c in curves.values():
        c["passes_multi_criterion"] = _passes(c["points"], lines["multi-criterion"])
        if "noisy" in c:
            c["passes_multi_criterion_noisy"] = _passes(c["noisy"], noisy["multi-criterion"])
    return {
        "env": env_id, "eval_task_seeds": list(seeds), "split": "train", "eval_noise": EVAL_NOISE,
        "curves": curves, "lines": lines, "lines_noisy": noisy,
    }  # fmt: skip


def v1_learning_curves(agents: Path | None = None) -> dict[str, Any]:
    """:func:`learning_curves` of v1."""
    return learning_curves("v1", agents)


def write_curves(out: Path, version: str = "v1") -> dict[str, Any]:
    """``python -m baselines.scoring.benchmark curves [--version v2]``: the shipped agents' learning
    curves (IQM over seeds, 95 % CIs) against the feedback rows on the same train tasks, as JSON
    and a figure."""
    data = learning_curves(version)
    data["command"] = "python -m baselines.scoring.benchmark curves" + _CURVES_FLAG[version]
    stem = f"{data['env']}-learning-curves"
    fig = plot_v1_learning_curves(data, f"{data['env']}: agents (train split) against the feedback rows")
    atomic_write_group(
        out,
        stem,
        {
            f"{stem}.json": json.dumps(data, indent=1) + "\n",
            f"figures/{version}/{stem}.png": figure_png(fig),
            f"{stem}{RUN_SUFFIX}": json.dumps(run_record(data["command"]), indent=1) + "\n",
        },
    )
    return data
