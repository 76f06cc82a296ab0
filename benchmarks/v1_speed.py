"""Throughput of the ``RedundantPuma-v1`` vector env against ``RedundantPuma-v0``'s, same run
(``--versions v1 v2``: v2's, with its sensing and preview, against v1's; ``v2-obstacles``: v2's
obstacle variant, its clearance, contact check and barrier inside the compiled step).

    python benchmarks/v1_speed.py [--num-envs 256] [--seconds 10] [--rounds 5] [--versions v0 v1]

Both vector envs (``gym.make_vec(..., vectorization_mode="vector_entry_point")``) step random
actions with autoreset; the rounds interleave the two (the machine's speed drifts), a rate is
the median over the rounds and the ratio the median of the per-round ratios. v1 reads its tasks
from the table of :mod:`redundant_env.tasks.suite_table` (about 0.2 ms on a seed's first use in a
process, then a cache hit): the first pass of 1,201 steps, in which every arm resets at least
once, is timed apart.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401  (registers the env ids)


def _rate(env: gym.vector.VectorEnv, seconds: float, rng: np.random.Generator) -> float:
    n, k, t0 = env.num_envs, 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
        k += 1
    return k * n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--versions", nargs=2, default=["v0", "v1"], metavar=("BASE", "NEW"))
    a = ap.parse_args()
    base, new = a.versions
    rng = np.random.default_rng(0)
    envs = {}
    for v in (base, new):
        t0 = time.perf_counter()
        version, _, variant = v.partition("-")
        kwargs = {"obstacles": True} if variant == "obstacles" else {}
        env = gym.make_vec(
            f"RedundantPuma-{version}", num_envs=a.num_envs, vectorization_mode="vector_entry_point", **kwargs
        )
        env.reset(seed=0)
        _rate(env, 0.5, rng)  # compile and warm
        print(f"{v}: built, reset and warmed in {time.perf_counter() - t0:.1f} s", flush=True)
        envs[v] = env
    # every suite episode is 1200 steps; one pass makes every arm reset at least once
    t0 = time.perf_counter()
    for _ in range(1201):
        envs[new].step(rng.uniform(-1, 1, (a.num_envs, 1)).astype(np.float32))
    cold = 1201 * a.num_envs / (time.perf_counter() - t0)
    rates: dict[str, list[float]] = {base: [], new: []}
    for _ in range(a.rounds):
        for v in (base, new):
            rates[v].append(_rate(envs[v], a.seconds / a.rounds / 2, rng))
    ratios = [b / c for b, c in zip(rates[new], rates[base], strict=True)]
    print(f"K = {a.num_envs}, {a.rounds} interleaved rounds of {a.seconds / a.rounds / 2:.1f} s each")
    for v in (base, new):
        per_round = [round(r) for r in rates[v]]
        print(f"  {v}: {statistics.median(rates[v]):,.0f} env-steps/s (median; rounds {per_round})")
    per_ratio = [round(r, 2) for r in ratios]
    print(f"  {new} / {base}: {statistics.median(ratios):.2f} (median of per-round ratios {per_ratio})")
    print(f"  {new} first pass (every arm's task read on first use): {cold:,.0f} env-steps/s")


if __name__ == "__main__":
    main()
