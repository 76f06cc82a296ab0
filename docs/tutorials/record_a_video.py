"""Tutorial: record a video of an episode of ``RedundantPuma-v1`` under the multi-criterion law.

    pip install -e ".[video]"        # moviepy, which RecordVideo writes with
    python docs/tutorials/record_a_video.py [--task-seed 1000000] [--out tutorial-video]

The env renders ``rgb_array`` frames (the arm, the path, the target, the singular point and a
gauge of ``h / h_max``); Gymnasium's ``RecordVideo`` writes them at the env's
``metadata["render_fps"]``, one frame per 10 ms step, so the video plays in real time. The
episode is one of the leaderboard's test tasks (``task_seed``); a shipped agent plays the same
way through :func:`baselines.agents.store.load_agent`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from gymnasium.wrappers import RecordVideo

import redundant_env  # noqa: F401  (registers the env ids)
from baselines.policies import MultiCriterionPolicy


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task-seed", type=int, default=1_000_000, help="the first test task")
    ap.add_argument("--steps", type=int, default=1200, help="episode length (1200: the benchmark's 12 s)")
    ap.add_argument("--out", type=Path, default=Path("tutorial-video"))
    args = ap.parse_args(argv)

    env = gym.make("RedundantPuma-v1", split="test", render_mode="rgb_array", max_episode_steps=args.steps)
    env = RecordVideo(env, str(args.out), name_prefix="multi-criterion", disable_logger=True)
    policy = MultiCriterionPolicy()
    obs, info = env.reset(seed=0, options={"task_seed": args.task_seed})
    policy.reset(0)
    done, steps, total = False, 0, 0.0
    while not done:
        action = policy.act(obs[None, :])[0]
        obs, reward, terminated, truncated, info = env.step(action)
        done, steps, total = terminated or truncated, steps + 1, total + float(reward)
    env.close()  # writes the video
    video = next(args.out.glob("*.mp4"))
    print(f"{steps} steps, return {total:.1f}, ended: {info['termination'] or 'time limit'}; video: {video}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
