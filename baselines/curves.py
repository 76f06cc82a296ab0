"""The learning-curve figure of the shipped agents, against the classical rows of the leaderboard."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from redundant_env.files import atomic_savefig, read_consistent

from .agents import AGENTS, LEADERBOARDS
from .leaderboard import ENV_ID

__all__ = ["plot_learning_curves", "plot_v1_learning_curves"]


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
    """The figure of :func:`baselines.benchmark.v1_learning_curves`: IQM over seeds with its 95 % CI band per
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
