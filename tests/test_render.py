"""Rendering: frames drawn where the kinematics put the arm, real-time videos, headless human mode."""

from __future__ import annotations

import importlib.util
import itertools
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import redundant_env
import redundant_env.envs.env
from redundant_env.envs.render import COLORS, ArmRenderer
from redundant_env.layout import H_MAX, OBS
from redundant_env.robot.kinematics import joint_positions, manipulability


def _frame_and_renderer(q, t=0.5):
    env = gym.make("RedundantPuma-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    r = ArmRenderer()
    frame = r.draw(q, t, env.setup.task, env.setup.x_singular, env.controller.model, H_MAX)
    return frame, r, env


@pytest.mark.parametrize(
    "q", [np.array([0.59, 0.66, 3.20]), np.array([-0.4, 1.9, -1.0]), np.array([0.3, -0.5, 0.8])]
)
def test_joints_are_drawn_where_the_kinematics_put_them(q):
    frame, r, env = _frame_and_renderer(q)
    pts = joint_positions(q, env.controller.model)
    px = np.rint(r.to_pixel(pts)).astype(int)
    for k, (c, row) in enumerate(px):
        want = COLORS["tool"] if k == len(px) - 1 else COLORS["joint"]
        assert tuple(frame[row, c]) == want, (k, pts[k])
    mid = np.rint(r.to_pixel((pts[1] + pts[2]) / 2)).astype(int)  # half-way along the upper arm
    assert tuple(frame[mid[1], mid[0]]) == COLORS["link"]
    # the same arm moved elsewhere leaves this spot
    other, _, _ = _frame_and_renderer(q + np.array([0.8, 0.0, 0.0]))
    assert tuple(other[px[1][1], px[1][0]]) != COLORS["joint"]


def test_gauge_shows_the_manipulability():
    q = np.array([0.59, 0.66, 3.20])
    frame, r, env = _frame_and_renderer(q)
    frac = float(manipulability(q, env.controller.model)) / H_MAX
    gx0, gy0, gx1, gy1 = r._gauge
    column = frame[int(gy0) + 1 : int(gy1), (int(gx0) + int(gx1)) // 2]
    color = COLORS["gauge_low" if frac < 0.1 else "gauge"]
    filled = np.all(column == color, axis=1).sum()
    assert filled == pytest.approx(frac * (gy1 - gy0), abs=2.0)


def test_render_fps_is_the_agent_rate():
    assert gym.make("RedundantPuma-v0").metadata["render_fps"] == 100
    assert gym.make("RedundantPuma-v0", frame_skip=5).metadata["render_fps"] == 200
    assert gym.make_vec("RedundantPuma-v0", num_envs=2, control_dt=2e-3).metadata["render_fps"] == 50
    assert redundant_env.envs.env.RedundantPumaEnv.metadata["render_fps"] == 100  # the class is not mutated


def test_human_mode_without_a_display_warns_once(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    env = gym.make("RedundantPuma-v0", render_mode="human")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(1, np.float32))
    msgs = [str(w.message) for w in caught if "no display" in str(w.message)]
    assert len(msgs) == 1 and "rgb_array" in msgs[0]
    env.close()


@pytest.mark.skipif(
    importlib.util.find_spec("moviepy") is None, reason="the video extra (moviepy) is not installed"
)
def test_recorded_video_plays_in_real_time(tmp_path):
    """RecordVideo of one episode: the video lasts as long as the simulated episode."""
    import imageio_ffmpeg
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("RedundantPuma-v0", render_mode="rgb_array", max_episode_steps=150),
        str(tmp_path / "videos"),
        episode_trigger=lambda e: e == 0,
        disable_logger=True,
    )
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        a = np.clip([75.0 * H_MAX * obs[OBS.n_grad_h] / 8.0], -1, 1).astype(np.float32)
        obs, _, te, tr, info = env.step(a)
        done = te or tr
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert info["t"] == pytest.approx(1.5)
    # one frame per 10 ms step, plus the reset frame (moviepy may drop the last one when n / fps
    # rounds down): the duration is the episode's, to one frame
    assert frames in (150, 151) and seconds == pytest.approx(info["t"], abs=0.0101)


@pytest.mark.skipif(
    importlib.util.find_spec("moviepy") is None, reason="the video extra (moviepy) is not installed"
)
def test_the_documented_video_recipe(tmp_path, monkeypatch):
    """The env docstring's recipe (also the README's), run as written: the video it writes lasts
    as long as the simulated episode."""
    import re

    import imageio_ffmpeg

    doc = redundant_env.envs.env.RedundantPumaEnv.__doc__
    section = doc[doc.index("## Rendering") :]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)[:1]
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, "<docstring recipe>", "exec"), scope)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(
        str(tmp_path / "videos" / "rl-video-episode-0.mp4")
    )
    t = scope["info"]["t"]
    # the recipe's actions are random: an episode that terminates ends inside its last 10 ms
    # step, which still makes a frame
    steps = math.ceil(t / 0.01 - 1e-6)
    assert frames in (steps, steps + 1) and seconds == pytest.approx(steps * 0.01, abs=0.0101)


# ------------------------------------------------------------------ frames of any finite state
def _limits(env_id: str) -> np.ndarray:
    from redundant_env.robot.params import PUMA560_JOINT_LIMITS
    from redundant_env.tasks.suite import JOINT_LIMITS

    return np.array(JOINT_LIMITS if env_id.endswith("v1") else PUMA560_JOINT_LIMITS)


@pytest.mark.parametrize("env_id", ["RedundantPuma-v0", "RedundantPuma-v1"])
def test_a_frame_is_drawn_for_every_finite_state(env_id):
    """Singular (h = 0 exactly, and the singular family found by the minors), at each joint
    limit, and the last state of a terminated no-avoidance episode (Fig. 1 of the paper)."""
    from redundant_env.robot.kinematics import find_singular_configuration

    env = gym.make(env_id, render_mode="rgb_array")
    options = {"task_seed": 0} if env_id.endswith("v1") else None
    env.reset(seed=0, options=options)
    # the paper's failure: no self-motion runs into the singular configuration and terminates
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(1, np.float32))
    assert terminated, info
    last = env.render()
    assert last.shape == (480, 480, 3) and np.any(last != 255)
    env.reset(seed=0, options=options)
    u = env.unwrapped
    q_sing = find_singular_configuration(np.array([0.0, 1.6, 3.1]))
    assert manipulability(q_sing) < 1e-12
    states = [q_sing]
    for j, side in itertools.product(range(3), (0, 1)):  # each joint at each end of its range
        q = q_sing.copy()
        q[j] = _limits(env_id)[j, side]
        states.append(q)
    for q in states:
        u.set_state(q, np.zeros(3))
        frame = env.render()
        assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    # h = 0 exactly (the gauge's empty end) and h just above 0 (its one-pixel sliver)
    r = ArmRenderer()
    for h in (0.0, 1e-300, 5e-4 * H_MAX, 2.0 * H_MAX):
        frame = r.draw(q_sing, 1.0, u.setup.task, u.setup.x_singular, u.controller.model, H_MAX, h=h)
        assert frame.shape == (480, 480, 3)
    env.close()


def test_a_nearly_singular_arm_shows_a_red_sliver():
    """The gauge of h/h_max ≈ 5e-4 (the state that raised ``y1 must be greater than or equal to
    y0`` in Pillow) fills its bottom pixel row in the low colour."""
    frame, r, env = _frame_and_renderer(np.array([0.59, 0.66, 3.20]))
    frame = r.draw(
        np.array([0.59, 0.66, 3.20]), 1.0, env.setup.task, env.setup.x_singular, env.controller.model,
        H_MAX, h=5e-4 * H_MAX,
    )  # fmt: skip
    gx0, _, gx1, gy1 = r._gauge
    assert tuple(frame[int(gy1) - 1, (int(gx0) + int(gx1)) // 2]) == COLORS["gauge_low"]


def test_set_state_refuses_a_malformed_state():
    env = gym.make("RedundantPuma-v0").unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        env.set_state(np.zeros(3), np.zeros(3))
    env.reset(seed=0)
    for q, qd in ((np.zeros(2), np.zeros(3)), (np.full(3, np.nan), np.zeros(3)), (np.zeros(3), "x")):
        with pytest.raises(ValueError):
            env.set_state(q, qd)


def test_the_phenomenon_animation(tmp_path):
    """``python -m redundant_env.animation``: no avoidance ends at the torque bound before the
    lap is over, the gradient law completes it; the GIF holds both side by side."""
    from PIL import Image

    from redundant_env.animation import episode_frames, phenomenon_gif

    n = phenomenon_gif(tmp_path / "a.gif", every=50, size=64)
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == n and gif.size == (128, 64)
    stop = episode_frames(lambda o: 0.0 * o[:, :1], "none", 50, 64)
    assert 1 < len(stop) < n  # ended early (the GIF's length is the gradient law's lap)
    for bad in ({"every": 0}, {"size": 10}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            phenomenon_gif(tmp_path / "b.gif", **bad)
    assert not (tmp_path / "b.gif").exists()
