"""The paper's experiment in one command: ``python -m redundant_env.demo``.

Runs the default circular task (:func:`redundant_env.tasks.circle.make_task`) three ways:

* ``eq. 6a``: the paper's computed-torque law with no self-motion (its Figure 1);
* ``servo, s = 0``: the torque-level null-space servo commanding zero self-motion (what the
  environment's action 0 does);
* ``gradient α``: the analytic self-motion ``q̇_n = α (I - J⁺J) ∇h`` (its Figure 2),

prints a table of mean and peak torques, tracking errors (mm) and min h, and saves a figure like
the paper's Figures 1 and 2: the path in the plane with the arm drawn at a few instants, the
commanded joint torques, the tracking errors and h over time. ``--sweep`` adds a table of α.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .control.computed_torque import ComputedTorqueController
from .control.self_motion import gradient_self_motion
from .figures import save_figure
from .layout import ANALYTIC_ALPHA, H_MAX
from .robot.kinematics import KinematicState
from .simulate import SelfMotion, SimulationRecord, simulate, summarize
from .tasks.circle import TaskSetup, make_task

#: the analytic baseline's α (``python -m baselines.tuning.sweep``)
DEFAULT_ALPHA = ANALYTIC_ALPHA
DEFAULT_FIGURE = Path("leaderboards/figures/core_demo.png")


def _no_self_motion(t: float, q: np.ndarray, qd: np.ndarray, st: KinematicState) -> float:
    return 0.0


def run_modes(
    setup: TaskSetup, alpha: float, duration: float | None = None, progress: bool = False
) -> dict[str, SimulationRecord]:
    """The three runs of the demo, keyed by label (a progress bar on stderr if asked)."""
    from tqdm.auto import tqdm

    T = setup.duration if duration is None else duration
    ctrl = ComputedTorqueController()
    args = (setup.task, setup.q_start, setup.qd_start, T, ctrl)
    modes: dict[str, SelfMotion | None] = {
        "eq. 6a (no self-motion)": None,
        "servo, s = 0": _no_self_motion,
        f"gradient, α = {alpha:g}": functools.partial(_gradient_speed, alpha=alpha),
    }
    bar = tqdm(modes.items(), desc="runs", disable=not progress, leave=False)
    return {name: simulate(*args, self_motion=fn) for name, fn in bar}


def format_table(summaries: dict[str, dict], h_max: float) -> str:
    """A Markdown table of the summaries."""
    head = (
        "| run | mean abs τ1, τ2, τ3 (N·m) | peak commanded abs τ1, τ2, τ3 (N·m) | saturated steps "
        "| mean abs e_x, e_z (mm) | RMS error (mm) | max error (mm) | min h (m²) | min h / h_max |"
    )
    sep = "|---|---|---|---|---|---|---|---|---|"
    rows = [head, sep]
    for name, s in summaries.items():
        rows.append(
            f"| {name} | {s['mean_abs_tau_1']:.2f}, {s['mean_abs_tau_2']:.2f}, "
            f"{s['mean_abs_tau_3']:.3f} | {s['peak_abs_tau_cmd_1']:.0f}, "
            f"{s['peak_abs_tau_cmd_2']:.0f}, {s['peak_abs_tau_cmd_3']:.1f} | "
            f"{s['saturated_steps']:.0f} | {s['mean_abs_ex_mm']:.4f}, {s['mean_abs_ez_mm']:.4f} | "
            f"{s['rms_error_mm']:.4f} | {s['max_error_mm']:.3f} | {s['min_h_m2']:.2e} | "
            f"{100 * s['min_h_m2'] / h_max:.2f} % |"
        )
    return "\n".join(rows)


def _gradient_speed(t: float, q: np.ndarray, qd: np.ndarray, st: KinematicState, alpha: float) -> float:
    """The analytic self-motion speed ``α n·∇h`` (rad/s) as a :func:`simulate` callback."""
    return float(gradient_self_motion(st, alpha))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m redundant_env.demo", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--alpha",
        type=float,
        default=DEFAULT_ALPHA,
        help="self-motion gain α, rad/s per m²/rad of n·∇h (default %(default)s)",
    )
    parser.add_argument("--duration", type=float, default=None, help="seconds to simulate (default: one lap)")
    parser.add_argument(
        "--figure", type=Path, default=DEFAULT_FIGURE, help="figure path (default %(default)s)"
    )
    parser.add_argument("--no-figure", action="store_true", help="skip the figure")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument(
        "--sweep",
        type=float,
        nargs="*",
        default=None,
        metavar="ALPHA",
        help="also tabulate the gradient run for these α (default list if none given)",
    )
    return parser


def _print_task(setup: TaskSetup, duration: float) -> None:
    cfg = setup.config
    c = np.round(setup.task.center, 4) + 0.0  # + 0.0 turns -0.0 into 0.0
    x0 = np.round(setup.x_singular, 4) + 0.0
    print(
        f"Task: circle r = {cfg.radius} m, period {cfg.period} s, centre ({c[0]:.4f}, {c[1]:.4f}) m, "
        f"tangent to x0 = ({x0[0]:.4f}, {x0[1]:.4f}) m at t = {cfg.t_tangent} s"
    )
    print(
        f"q0 = {np.round(setup.q_singular, 5).tolist()} rad, q_start = "
        f"{np.round(setup.q_start, 5).tolist()} rad, h_max = {H_MAX:.4f} m²"
    )
    gains = "Kp = 400 s⁻², Kv = 40 s⁻¹, K_n = 20 s⁻¹, RK4 at 1 kHz, motor inertia on"
    print(f"{gains}, {duration:.1f} s simulated\n")


def _sweep(setup: TaskSetup, alphas: list[float], duration: float | None, progress: bool) -> None:
    """The α sweep's table: the gradient run for each α."""
    from tqdm.auto import tqdm

    T = setup.duration if duration is None else duration
    rows = []
    for a in tqdm(alphas, desc="α sweep", disable=not progress, leave=False):
        rec = simulate(
            setup.task,
            setup.q_start,
            setup.qd_start,
            T,
            self_motion=functools.partial(_gradient_speed, alpha=a),
        )
        s = summarize(rec, H_MAX)
        rows.append(
            f"| {a:g} | {100 * s['min_h_frac']:.1f} % | {s['rms_error_mm']:.4f} | "
            f"{s['mean_abs_tau_1']:.2f}, {s['mean_abs_tau_2']:.2f}, {s['mean_abs_tau_3']:.3f} | "
            f"{max(s[f'peak_abs_tau_cmd_{j}'] for j in (1, 2, 3)):.1f} |"
        )
    print("\nα sweep (gradient self-motion):\n")
    print("| α | min h / h_max | RMS error (mm) | mean abs τ1, τ2, τ3 (N·m) | peak abs τ (N·m) |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not (np.isfinite(args.alpha) and args.alpha >= 0):
        parser.error(f"--alpha must be finite and >= 0, got {args.alpha}")
    if args.duration is not None and not (np.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    t0 = time.perf_counter()
    setup = make_task()
    records = run_modes(setup, args.alpha, args.duration, progress=not args.no_progress)
    summaries = {k: summarize(r, H_MAX) for k, r in records.items()}
    _print_task(setup, float(summaries[next(iter(summaries))]["duration"]))
    print(format_table(summaries, H_MAX))
    for name, s in summaries.items():
        if s["status"] != "completed":
            print(f"note: {name} stopped early: {s['status']}")
    if args.sweep is not None:
        _sweep(
            setup, args.sweep or [10.0, 25.0, 50.0, 75.0, 100.0, 200.0], args.duration, not args.no_progress
        )
    if not args.no_figure:
        save_figure(records, setup, H_MAX, args.figure)
        print(f"\nfigure: {args.figure}")
    print(f"wall time: {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
