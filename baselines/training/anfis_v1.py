"""Train the ANFIS of ``RedundantPuma-v1`` on the train split and save it.

    python -m baselines.training.anfis_v1 [--out anfis/models/v1.json]

Data: the states visited by the multi-criterion law (:class:`baselines.policies.MultiCriterionPolicy`
at its swept setting, :data:`baselines.scoring.benchmark.SETTINGS`) on train tasks 0–31, and on tasks
32–63 with Gaussian noise (σ = 0.05 of the action) added to its actions so that the data also
cover states next to its path; every sixth agent step. The target at each state is the law's
null-space speed ``s`` (rad/s). Check data: train tasks 64–79 (noise σ = 0.02). The test split
is never used. The net (:class:`anfis.policy.V1Policy`): inputs ``(θ3, θ5)``, 5 × 7 generalised
bell sets, first-order consequents, 60 epochs of hybrid learning on 4,000 pairs drawn from the
data; the epoch with the lowest check error is kept.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401  (registers the env ids)
from anfis.model import ANFIS
from anfis.policy import MODELS, shape_inputs
from anfis.train import hybrid_train
from redundant_env.layout import MAX_SELF_MOTION_SPEED

from ..policies import MultiCriterionPolicy
from ..scoring.v1_scoring import SETTINGS

__all__ = ["collect", "main", "train"]

SETS = (5, 7)
EPOCHS = 60
PAIRS = 4000


def collect(
    seeds: Sequence[int], noise: float, rng: np.random.Generator, every: int = 6
) -> tuple[np.ndarray, np.ndarray]:
    """``(inputs (N, 2), targets s (N,))`` from the states the multi-criterion law visits."""
    kw = SETTINGS["multi-criterion"]
    law = MultiCriterionPolicy(alpha=kw["alpha"], k=kw["k"])
    env = gym.make_vec("RedundantPuma-v1", num_envs=len(seeds), vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=0, options={"task_seeds": list(seeds)})
    xs, ys = [], []
    for k in range(1200):
        a = law.act(obs)
        if k % every == 0:
            xs.append(shape_inputs(obs))
            ys.append(a[:, 0].astype(np.float64) * MAX_SELF_MOTION_SPEED)
        a = a + noise * rng.normal(size=a.shape)
        obs, *_ = env.step(np.clip(a, -1.0, 1.0).astype(np.float32))
    env.close()
    return np.concatenate(xs), np.concatenate(ys)


def train(seed: int = 0) -> tuple[ANFIS, dict[str, float]]:
    rng = np.random.default_rng(seed)
    x1, y1 = collect(range(0, 32), 0.0, rng)
    x2, y2 = collect(range(32, 64), 0.05, rng)
    xc, yc = collect(range(64, 80), 0.02, rng)
    x, y = np.concatenate([x1, x2]), np.concatenate([y1, y2])
    both = np.concatenate([x, xc])
    ranges = [(float(both[:, k].min()) - 1e-3, float(both[:, k].max()) + 1e-3) for k in range(2)]
    idx = rng.choice(len(y), PAIRS, replace=False)
    net = ANFIS(2, list(SETS), "gbellmf", ranges)
    t0 = time.perf_counter()
    res = hybrid_train(net, x[idx], y[idx], EPOCHS, x_check=xc, y_check=yc)
    rmse = float(np.sqrt(np.mean((net.predict(xc) - yc) ** 2)))
    info = {
        "check_rmse_rad_s": rmse,
        "check_rmse_relative": rmse / float(np.std(yc)),
        "best_epoch": float(res.best_epoch),
        "train_seconds": time.perf_counter() - t0,
        "samples": float(len(y)),
        "check_samples": float(len(yc)),
    }
    return net, info


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=MODELS / "v1.json")
    a = ap.parse_args(argv)
    net, info = train()
    net.save(
        a.out, extra={"command": "python -m baselines.training.anfis_v1", "target": "multi-criterion", **info}
    )
    rel = info["check_rmse_relative"]
    print(f"{a.out}: check RMSE {info['check_rmse_rad_s']:.3f} rad/s ({rel:.0%} of the spread)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
