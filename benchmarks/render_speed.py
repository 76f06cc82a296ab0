"""``rgb_array`` frames per second: the Pillow renderer against the matplotlib one it replaced.

    python benchmarks/render_speed.py [--seconds 3] [--size 480]

Both draw the same states (one episode of the analytic policy on the default task, recorded
first) into ``size × size`` frames, one after the other in this run, on the same machine. The
peer is the previous ``redundant_env.envs.render.ArmRenderer`` (matplotlib's Agg canvas, as shipped up
to commit ``48a7f18``), kept here as :class:`MatplotlibRenderer` only to be measured against.
Prints frames/s of each and their ratio; the goal is at least 300 frames/s and 20× the peer.
A third row times ``env.render()`` itself while the analytic policy steps the env (480 px only).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401
from redundant_env.envs.render import ArmRenderer
from redundant_env.layout import ANALYTIC_ALPHA, H_MAX, MAX_SELF_MOTION_SPEED, OBS
from redundant_env.robot.kinematics import joint_positions, manipulability


class MatplotlibRenderer:
    """The matplotlib renderer of ``48a7f18`` (off-screen Agg canvas), for comparison only."""

    def __init__(self, size_px: tuple[int, int] = (480, 480)) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        dpi = 80
        self.fig = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0.1, 0.08, 0.75, 0.85))
        self.hax = self.fig.add_axes((0.9, 0.08, 0.04, 0.85))

    def draw(self, q, t, task, x0, params, h_max) -> np.ndarray:
        ax = self.ax
        ax.clear()
        path = task.desired(np.linspace(0.0, task.period, 200))[0]
        ax.plot(path[:, 0], path[:, 1], ":", color="0.4", lw=1)
        xd = task.desired(t)[0]
        ax.plot(xd[0], xd[1], "o", color="C2", ms=5)
        ax.plot(x0[0], x0[1], "x", color="C3", ms=10, mew=2)
        pts = joint_positions(q, params)
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="C0", lw=3, ms=5)
        ax.set_xlim(-0.3, 1.0)
        ax.set_ylim(-0.65, 0.65)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:.2f} s", fontsize=10)
        h = float(manipulability(q, params)) / h_max
        self.hax.clear()
        self.hax.bar([0], [h], color="C3" if h < 0.1 else "C0")
        self.hax.set_ylim(0, 1)
        self.hax.set_xticks([])
        self.hax.set_title("h", fontsize=9)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def _states() -> tuple[list[tuple[np.ndarray, float]], object, np.ndarray, object]:
    env = gym.make("RedundantPuma-v0")
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    states = []
    done = False
    while not done:
        a = np.clip([ANALYTIC_ALPHA * H_MAX * obs[OBS.n_grad_h] / MAX_SELF_MOTION_SPEED], -1, 1).astype(
            np.float32
        )
        obs, _, te, tr, info = env.step(a)
        states.append((u.state[0], float(info["t"])))
        done = te or tr
    return states, u.setup.task, u.setup.x_singular, u.controller.model


def _rate(renderer, states, task, x0, model, seconds: float) -> float:
    renderer.draw(states[0][0], states[0][1], task, x0, model, H_MAX)  # warm-up
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        q, t = states[n % len(states)]
        renderer.draw(q, t, task, x0, model, H_MAX)
        n += 1
    return n / (time.perf_counter() - t0)


def _rate_env(seconds: float) -> float:
    """Frames/s of ``env.render()`` itself (``rgb_array``), the env stepped between frames by
    the analytic policy on the default task (the step's time not counted), resets included."""
    env = gym.make("RedundantPuma-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    env.render()  # warm-up: the static background
    n, spent, t0 = 0, 0.0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        a = np.clip([ANALYTIC_ALPHA * H_MAX * obs[OBS.n_grad_h] / MAX_SELF_MOTION_SPEED], -1, 1)
        obs, _, te, tr, _ = env.step(a.astype(np.float32))
        if te or tr:
            obs, _ = env.reset()
        t1 = time.perf_counter()
        env.render()
        spent += time.perf_counter() - t1
        n += 1
    env.close()
    return n / spent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--size", type=int, default=480)
    args = ap.parse_args()
    states, task, x0, model = _states()
    size = (args.size, args.size)
    new = _rate(ArmRenderer(size_px=size), states, task, x0, model, args.seconds)
    old = _rate(MatplotlibRenderer(size), states, task, x0, model, args.seconds)
    through_env = _rate_env(args.seconds) if args.size == 480 else float("nan")
    print(
        f"frames of {args.size} x {args.size} px, {len(states)} states of one episode, "
        f"{args.seconds:g} s each"
    )
    print("| renderer | frames/s |")
    print("|---|---|")
    print(f"| Pillow (redundant_env.envs.render.ArmRenderer) | {new:,.0f} |")
    print(f"| matplotlib Agg (the previous renderer) | {old:,.1f} |")
    print(f"| `env.render()` (rgb_array; analytic policy, default task) | {through_env:,.0f} |")
    print(f"ratio Pillow / matplotlib: {new / old:.1f}  (goal: >= 300 frames/s and >= 20x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
