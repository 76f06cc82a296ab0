"""Tutorial: train a PPO agent on ``RedundantPuma-v1``'s train split and put it on the leaderboard.

    python docs/tutorials/train_an_agent.py [--timesteps 300000] [--seeds 0] [--out tutorial-agent]

Each seed trains in the compiled vector env (16 arms, tasks drawn from the train split at every
reset), is evaluated on 16 train tasks as it goes and keeps its best model; that model is
shipped in the safe format (weights and settings, no pickle), loaded back as a leaderboard
policy, scored on the 60 test tasks (an agent of several seeds is one row whose CI resamples the
seeds too) and rendered beside the shipped rows. The shipped PPO rows train for 2 × 10⁶ steps
per seed (``python -m baselines.training.ray_sweep run``); a few 10⁵ steps already pass the
paper's analytic gradient.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from baselines.agents.format import LEADERBOARDS
from baselines.agents.store import load_agent
from baselines.scoring.board import write_rendered
from baselines.scoring.results import write_result
from baselines.scoring.score import score
from baselines.training.settings import V1_NUM_ENVS
from baselines.training.train import ship, train

ENV = "RedundantPuma-v1"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--timesteps", type=int, default=300_000, help="env-steps per seed")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--out", type=Path, default=Path("tutorial-agent"), help="a new folder")
    args = ap.parse_args(argv)

    # 1. Train each seed and ship its best model in the safe format.
    agents = {}
    for seed in args.seeds:
        run = args.out / "runs" / f"ppo-seed{seed}"
        config = train(
            "ppo", args.timesteps, seed, num_envs=V1_NUM_ENVS["ppo"], run_dir=run, env_id=ENV,
            eval_freq=max(args.timesteps // 4, 1), checkpoint_freq=args.timesteps, progress=False,
        )  # fmt: skip
        folder = ship(run, args.out / "agents")
        print(f"seed {seed}: {config['timesteps']} steps, best train-task return {config['best_return']:.1f}")
        agents[seed] = load_agent(folder, None, ENV, "my-ppo")

    # 2. Score the row ({seed: policy}) on the 60 test tasks and write its result file.
    result = score(agents, name="my-ppo")
    board = args.out / "results"
    write_result(result, board)
    print(f"my-ppo: return IQM {result.summary['return_iqm']:.1f}, success {result.summary['success']:.2f}")

    # 3. The board: the shipped rows' nominal result files and yours.
    for f in sorted((LEADERBOARDS / "results" / ENV).glob("*.nominal.json")):
        shutil.copyfile(f, board / f.name)
    table = write_rendered(board, args.out)
    print(next(line for line in table.read_text().splitlines() if "| my-ppo |" in line))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
