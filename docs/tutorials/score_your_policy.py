"""Tutorial: score your own policy on ``RedundantPuma-v1`` and see it on the leaderboard.

    python docs/tutorials/score_your_policy.py [--out tutorial-score]

A policy is any :class:`redundant_env.policy.Policy` (batched ``act(obs) -> action``), an SB3
model, or a plain function. This one follows the manipulability gradient with a gain and slows
down near the joint limits. It is scored on the 60 leaderboard tasks, written as a result file,
and rendered into a board beside the shipped rows' result files.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

from baselines.agents.format import LEADERBOARDS
from baselines.scoring.board import write_rendered
from baselines.scoring.results import write_result
from baselines.scoring.score import score
from redundant_env.layout import OBS, OBS_V1
from redundant_env.policy import Policy


class GentleGradient(Policy):
    """``s = clip(gain · n·∇h) · (1 − max_j u_j²)``: the gradient, damped near a joint limit
    (``u_j``, the observation's ``q_range``: −1 and 1 at the limits)."""

    name = "gentle-gradient"

    def __init__(self, gain: float = 2.0) -> None:
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain must be finite and >= 0, got {gain!r}")
        self.gain = gain

    def act(self, obs: np.ndarray) -> np.ndarray:
        s = np.clip(self.gain * obs[:, OBS.n_grad_h], -1.0, 1.0)
        damping = 1.0 - np.max(obs[:, OBS_V1.q_range] ** 2, axis=1)
        return (s * np.clip(damping, 0.0, 1.0))[:, None]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("tutorial-score"), help="a new folder")
    ap.add_argument("--gain", type=float, default=2.0)
    args = ap.parse_args(argv)

    # 1. Score: one episode on each of the 60 test tasks, in one vector env.
    result = score(GentleGradient(args.gain), name="gentle-gradient")
    s = result.summary
    lo, hi = s["return_ci"]
    print(f"return IQM {s['return_iqm']:.1f} [{lo:.1f}, {hi:.1f}], success {s['success']:.2f}")

    # 2. The result file: what a submission is (the benchmark's id, the tasks, every episode).
    board = args.out / "results"
    path = write_result(result, board)
    print(f"result file: {path}")

    # 3. A board with the shipped rows: their nominal result files, and yours beside them.
    for f in sorted((LEADERBOARDS / "results" / "RedundantPuma-v1").glob("*.nominal.json")):
        shutil.copyfile(f, board / f.name)
    table = write_rendered(board, args.out)
    mine = next(line for line in table.read_text().splitlines() if "| gentle-gradient |" in line)
    print(f"{table}:\n{mine}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
