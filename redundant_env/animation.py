"""The paper's phenomenon as an animation: ``python -m redundant_env.animation``.

Two ``RedundantPuma-v0`` episodes side by side, from the same start on the paper's circle: on the
left no self-motion (action 0), which runs the arm into the singular configuration, where the
computed torque grows past the motors' bound and the episode ends; on the right the paper's
analytic manipulability gradient (:class:`redundant_env.control.self_motion.GradientLaw`), which
moves the arm along its self-motion and passes the singular point. Each frame is the env's
``rgb_array`` render (the time and ``h / h_max`` at its top, ``h`` as the bar) with the policy's
name; the GIF plays in real time. The documentation's front page shows
``docs/assets/phenomenon.gif``, written by this command with its defaults.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from .control.self_motion import GradientLaw
from .files import atomic_path
from .layout import ANALYTIC_ALPHA, H_MAX, MAX_SELF_MOTION_SPEED

__all__ = ["DEFAULT_OUT", "episode_frames", "main", "phenomenon_gif"]

DEFAULT_OUT = Path("docs/assets/phenomenon.gif")

Action = Callable[[NDArray[np.floating]], NDArray[np.floating]]


def episode_frames(act: Action, label: str, every: int, size: int, seed: int = 0) -> list[Image.Image]:
    """Frames of one ``RedundantPuma-v0`` episode under ``act`` (observation -> action), one per
    ``every`` control steps (the env's ``dt`` is 10 ms), ``size`` pixels square, each labelled
    with ``label``; the last frame names how the episode ended."""
    import gymnasium as gym

    from . import envs  # noqa: F401  (registers the env ids)

    env = gym.make("RedundantPuma-v0", render_mode="rgb_array")
    try:
        obs, _ = env.reset(seed=seed)
        frames = [_frame(env.render(), label, "", size)]
        step, done, ending = 0, False, ""
        while not done:
            obs, _, terminated, truncated, info = env.step(act(obs[None, :])[0])
            step += 1
            done = terminated or truncated
            if done:
                ending = f"ended: {info['termination']}" if terminated else "lap completed"
            if step % every == 0 or done:
                frames.append(_frame(env.render(), label, ending, size))
    finally:
        env.close()
    return frames


def _frame(rgb: object, label: str, ending: str, size: int) -> Image.Image:
    image = Image.fromarray(np.asarray(rgb, dtype=np.uint8)).resize((size, size), Image.Resampling.LANCZOS)
    draw = ImageDraw.Draw(image)
    draw.text((6, 16), label, fill=(0, 0, 0))
    if ending:
        draw.text((6, size - 18), ending, fill=(180, 0, 0))
    return image


def phenomenon_gif(out: Path = DEFAULT_OUT, every: int = 4, size: int = 240) -> int:
    """Write the side-by-side GIF to ``out`` (atomically); returns its frame count. ``every``:
    control steps per frame (>= 1); ``size``: pixels of each half (64 to 1024)."""
    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every must be an int >= 1, got {every!r}")
    if not (isinstance(size, int) and 64 <= size <= 1024):
        raise ValueError(f"size must be an int in [64, 1024], got {size!r}")
    gradient = GradientLaw(ANALYTIC_ALPHA, H_MAX, None, MAX_SELF_MOTION_SPEED)
    left = episode_frames(lambda o: np.zeros((o.shape[0], 1)), "no avoidance (s = 0)", every, size)
    right = episode_frames(gradient.action, "analytic gradient", every, size)
    frames = []
    for i in range(max(len(left), len(right))):
        pair = Image.new("RGB", (2 * size, size), (255, 255, 255))
        pair.paste(left[min(i, len(left) - 1)], (0, 0))  # a finished episode holds its last frame
        pair.paste(right[min(i, len(right) - 1)], (size, 0))
        frames.append(pair.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
    durations = [10 * every] * (len(frames) - 1) + [1500]  # real time, then a pause on the end
    with atomic_path(out) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0)
    return len(frames)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m redundant_env.animation", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="GIF path (default %(default)s)")
    parser.add_argument("--every", type=int, default=4, help="control steps per frame (default %(default)s)")
    parser.add_argument("--size", type=int, default=240, help="pixels of each half (default %(default)s)")
    args = parser.parse_args(argv)
    try:
        n = phenomenon_gif(args.out, args.every, args.size)
    except ValueError as err:
        parser.error(str(err))
    print(f"{args.out}: {n} frames, {args.out.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
