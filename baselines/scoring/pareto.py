"""The Pareto figure of the v1 leaderboard: distance from the singularity against torque effort
and against tracking error, every row a point and every swept row a curve through its grid."""

from __future__ import annotations

from typing import Any

__all__ = ["draw_pareto"]

_AXES = (
    ("tau_dyn_sq", "torque beyond gravity, mean Σ((τ−g)/τmax)²/3"),
    ("rms_error_mm", "RMS tracking error (mm)"),
)


def draw_pareto(rows: dict[str, dict[str, Any]], curves: dict[str, list[dict[str, Any]]], title: str) -> Any:
    """A matplotlib figure (two panels): ``min h / h_max`` (mean over episodes, up is better)
    against each cost (log scale, left is better). ``rows``: the leaderboard's rows; ``curves``:
    per swept row its grid's summaries in grid order (``setting`` and the same keys), the chosen
    setting ringed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (key, label) in zip(axes, _AXES, strict=True):
        for k, (name, r) in enumerate(sorted(rows.items())):
            c = colours[k % len(colours)]
            x = max(float(r[key]), 1e-6)
            ax.scatter([x], [r["min_h_frac"]], s=60, color=c, edgecolor="black", zorder=3, label=name)
            grid = curves.get(name)
            if grid:
                xs = [max(float(g[key]), 1e-6) for g in grid]
                ys = [float(g["min_h_frac"]) for g in grid]
                ax.plot(xs, ys, "-", color=c, alpha=0.6, marker=".", zorder=2)
                for g, xx, yy in zip(grid, xs, ys, strict=True):
                    ax.annotate(
                        ",".join(f"{v:g}" for v in g["setting"].values()), (xx, yy), fontsize=6, alpha=0.7
                    )
        ax.set_xscale("log")
        ax.set_xlabel(label + " (log)")
        ax.set_ylabel("min h / h_max (mean over episodes)")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    return fig
