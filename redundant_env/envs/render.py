"""Frames of the arm for ``render_mode="rgb_array"`` and ``"human"``, drawn with Pillow.

A frame (``uint8``, ``(H, W, 3)``, 480 × 480 by default) shows the arm in its vertical plane
(links as thick lines, joints as dots, the tool point), the desired circle, the current target,
the singular point ``x0`` (a cross) and a gauge of ``h / h_max`` (red below 10 %), with the time.
The static part (background, axes, circle, ``x0``) is drawn once per task and copied for every
frame, so a frame costs a handful of line and ellipse fills: no plotting library is involved
(matplotlib stays for the paper's figures). ``human`` shows the frames in a matplotlib window at
the env's ``render_fps``; without a display it warns once and draws nowhere.

:meth:`ArmRenderer.to_pixel` is the world-to-pixel map (m → px), public so that tests can check
that the arm is drawn where the kinematics put it.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from ..engine.paths import Path
from ..robot.kinematics import joint_positions, manipulability
from ..robot.params import PumaParams

__all__ = ["COLORS", "ArmRenderer", "has_display"]

#: RGB colours of the frame's elements.
COLORS: dict[str, tuple[int, int, int]] = {
    "background": (255, 255, 255),
    "grid": (228, 228, 228),
    "path": (150, 150, 150),
    "target": (44, 160, 44),
    "singular": (214, 39, 40),
    "link": (31, 119, 180),
    "joint": (20, 20, 20),
    "tool": (255, 127, 14),
    "gauge": (31, 119, 180),
    "gauge_low": (214, 39, 40),
    "text": (0, 0, 0),
}

#: The plane's window shown (m): x from the shoulder axis, z up.
WINDOW = ((-0.3, 1.0), (-0.65, 0.65))


def has_display() -> bool:
    """Whether a window can be shown: always on Windows and macOS, else with X11 or Wayland."""
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class ArmRenderer:
    """Draws one arm; keeps the static background of the current task between frames.

    Args:
        human: show the frames in a window (matplotlib) as well as returning them.
        fps: frames per second of the window (the env's ``render_fps``).
        size_px: ``(width, height)`` of a frame, px (each at least 120).
    """

    def __init__(self, human: bool = False, fps: int = 100, size_px: tuple[int, int] = (480, 480)) -> None:
        w, h = (int(v) for v in size_px)
        if w < 120 or h < 120:
            raise ValueError(f"size_px must be at least (120, 120), got {size_px!r}")
        if not fps > 0:
            raise ValueError(f"fps must be > 0, got {fps!r}")
        self.size = (w, h)
        self.human = human
        self.fps = fps
        # the plot area: a square on the left, the gauge in the right margin
        margin = max(8, h // 30)
        side = min(w - 4 * margin - max(16, w // 24), h - 2 * margin - 14)
        (x_lo, x_hi), (z_lo, z_hi) = WINDOW
        self._scale = side / max(x_hi - x_lo, z_hi - z_lo)  # px per m
        self._origin = (margin - x_lo * self._scale, margin + 14 + z_hi * self._scale)
        self._plot = (margin, margin + 14, margin + side, margin + 14 + side)
        gx = margin + side + 2 * margin
        self._gauge = (gx, margin + 14, gx + max(16, w // 24), margin + 14 + side)
        self._background: Image.Image | None = None
        self._background_key: tuple | None = None
        self._window: tuple[Any, Any] | None = None  # (figure, image) of the human-mode window
        self._warned = False
        # Pillow's bitmap font: no FreeType rendering per frame
        load = getattr(ImageFont, "load_default_imagefont", ImageFont.load_default)
        self._font = load()

    def to_pixel(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Plane points ``(..., 2)`` (m) to pixel coordinates ``(..., 2)`` (column, row)."""
        x = np.asarray(x, dtype=float)
        ox, oz = self._origin
        return np.stack([ox + self._scale * x[..., 0], oz - self._scale * x[..., 1]], axis=-1)

    def _static(self, task: Path, x0: NDArray[np.float64]) -> Image.Image:
        key = (task, tuple(np.round(np.asarray(x0, dtype=float), 12)))
        if self._background is not None and self._background_key == key:
            return self._background
        img = Image.new("RGB", self.size, COLORS["background"])
        d = ImageDraw.Draw(img)
        x0p, y0p, x1p, y1p = self._plot
        for v in np.arange(-0.2, 1.01, 0.2):  # a 0.2 m grid
            c = self.to_pixel(np.array([v, 0.0]))[0]
            if x0p <= c <= x1p:
                d.line([(c, y0p), (c, y1p)], fill=COLORS["grid"])
        for v in np.arange(-0.6, 0.61, 0.2):
            r = self.to_pixel(np.array([0.0, v]))[1]
            if y0p <= r <= y1p:
                d.line([(x0p, r), (x1p, r)], fill=COLORS["grid"])
        d.rectangle(self._plot, outline=COLORS["path"])
        path = self.to_pixel(task.desired(np.linspace(0.0, task.period, 241))[0])
        d.line([tuple(p) for p in path], fill=COLORS["path"], width=1)
        cx, cy = self.to_pixel(np.asarray(x0, dtype=float))
        k = 6
        d.line([(cx - k, cy - k), (cx + k, cy + k)], fill=COLORS["singular"], width=2)
        d.line([(cx - k, cy + k), (cx + k, cy - k)], fill=COLORS["singular"], width=2)
        d.rectangle(self._gauge, outline=COLORS["joint"])
        d.text((self._gauge[0] - 2, self._gauge[1] - 14), "h", fill=COLORS["text"], font=self._font)
        self._background, self._background_key = img, key
        return img

    def draw(
        self,
        q: NDArray[np.float64],
        t: float,
        task: Path,
        x0: NDArray[np.float64],
        params: PumaParams,
        h_max: float,
        h: float | None = None,
    ) -> NDArray[np.uint8]:
        """Draw the state ``q`` (rad) at time ``t`` (s) and return the frame ``uint8 (H, W, 3)``.

        Any finite state is drawn: a singular one (``h = 0``), one at or beyond a joint limit,
        the last state of an episode that terminated. ``h`` (m²) is the manipulability the gauge
        shows (default: computed from ``q``); the gauge is clipped to ``[0, h_max]``.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (3,) or not np.all(np.isfinite(q)) or not math.isfinite(t):
            raise ValueError(f"draw needs a finite q of shape (3,) and a finite t, got q={q!r}, t={t!r}")
        img = self._static(task, x0).copy()
        d = ImageDraw.Draw(img)
        w = self.size[0]
        link_w = max(3, w // 80)
        joint_r = max(3, w // 110)
        xd = self.to_pixel(task.desired(t)[0])
        r = joint_r + 1
        d.ellipse([xd[0] - r, xd[1] - r, xd[0] + r, xd[1] + r], fill=COLORS["target"])
        pts = self.to_pixel(joint_positions(q, params))
        d.line([tuple(p) for p in pts], fill=COLORS["link"], width=link_w, joint="curve")
        for k, p in enumerate(pts):
            color = COLORS["tool"] if k == len(pts) - 1 else COLORS["joint"]
            d.ellipse([p[0] - joint_r, p[1] - joint_r, p[0] + joint_r, p[1] + joint_r], fill=color)
        h_now = float(manipulability(q, params)) if h is None else float(h)
        frac = float(np.clip(h_now / h_max, 0.0, 1.0)) if math.isfinite(h_now) else 0.0
        gx0, gy0, gx1, gy1 = self._gauge
        if frac > 0.0:  # at least one pixel row: a nearly singular arm shows a red sliver
            top = min(gy1 - frac * (gy1 - gy0), gy1 - 1)
            d.rectangle((gx0 + 2, top, gx1 - 2, gy1 - 1), fill=COLORS["gauge_low" if frac < 0.1 else "gauge"])
        d.text(
            (self._plot[0], 2), f"t = {t:5.2f} s   h/h_max = {frac:.3f}", fill=COLORS["text"], font=self._font
        )
        frame = np.asarray(img, dtype=np.uint8)
        if self.human:
            self._show(frame)
        return frame

    def _show(self, frame: NDArray[np.uint8]) -> None:
        if not has_display():
            if not self._warned:
                import gymnasium as gym

                gym.logger.warn(
                    "render_mode='human' but no display is available (DISPLAY / WAYLAND_DISPLAY unset): "
                    "frames are drawn but not shown; use render_mode='rgb_array' (e.g. with RecordVideo)"
                )
                self._warned = True
            return
        import matplotlib.pyplot as plt

        if self._window is None:
            dpi = 100
            fig = plt.figure(figsize=(self.size[0] / dpi, self.size[1] / dpi), dpi=dpi)
            ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
