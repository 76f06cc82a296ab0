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
from .v1_scoring import SETTINGS, V1_EVAL_SEEDS, V1_ID, learned_rows, make_row, rollout, v1_agents_folder

__all__ = ["plot_learning_curves", "plot_v1_learning_curves", "v1_learning_curves", "write_curves"]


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
    colors = {"ppo": "C0", "sac": "C1", "td3": "C2"}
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
        for name, value in data["lines"].items():
            color, ls = styles.get(name, ("0.5", "-"))
            ax.axhline(value, color=color, ls=ls, lw=1.2, label=name)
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


def v1_learning_curves(agents: Path | None = None) -> dict[str, Any]:
    """The v1 agents' learning curves: per algorithm, at each evaluation, the IQM over training
    seeds of their score (the IQM of the returns on the train tasks of
    :data:`V1_EVAL_SEEDS`) with its 95 % bootstrap CI over seeds; and the
    classical rows' and the ANFIS's score on the same train tasks (their horizontal lines)."""
    from ..agents import discover, read_json
    from .metrics import iqm

    root = Path(agents) if agents is not None else v1_agents_folder()
    one_torch_thread()
    curves: dict[str, Any] = {}
    for algo, runs in discover(root).items():
        hists = {int(s): read_json(f / "history.json", 16 * 1024 * 1024) for s, f in runs}
        steps = sorted(set.intersection(*[{h["timesteps"] for h in hist} for hist in hists.values()]))
        points = []
        for t in steps:
            vals = [next(h["return"] for h in hist if h["timesteps"] == t) for hist in hists.values()]
            mid, lo, hi = bootstrap_iqm([vals])
            points.append({"timesteps": t, "iqm": mid, "ci": [lo, hi], "seeds": vals})
        walls = [hist[-1]["wall_s"] for hist in hists.values() if hist]
        curves[algo] = {"seeds": sorted(hists), "points": points, "wall_s": walls}
    lines = {}
    for name in ("analytic-gradient", "multi-criterion"):
        eps = rollout(make_row(name, SETTINGS[name]), V1_EVAL_SEEDS, split="train")
        lines[name] = float(iqm(np.array([e["return"] for e in eps])))
    for p in learned_rows():
        lines[p.name] = float(iqm(np.array([e["return"] for e in rollout(p, V1_EVAL_SEEDS, split="train")])))
    return {"eval_task_seeds": list(V1_EVAL_SEEDS), "split": "train", "curves": curves, "lines": lines}


def write_curves(out: Path) -> dict[str, Any]:
    """``python -m baselines.scoring.benchmark curves``: the shipped v1 agents' learning curves (IQM over
    seeds, 95 % CIs) against the classical rows on the same train tasks, as JSON and a figure."""
    from .curves import plot_v1_learning_curves

    data = v1_learning_curves()
    data["command"] = "python -m baselines.scoring.benchmark curves"
    stem = f"{V1_ID}-learning-curves"
    fig = plot_v1_learning_curves(data, f"{V1_ID}: agents (train split) against the classical rows")
    atomic_write_group(
        out,
        stem,
        {
            f"{stem}.json": json.dumps(data, indent=1) + "\n",
            f"figures/v1/{stem}.png": figure_png(fig),
            f"{stem}{RUN_SUFFIX}": json.dumps(run_record(data["command"]), indent=1) + "\n",
        },
    )
    return data
