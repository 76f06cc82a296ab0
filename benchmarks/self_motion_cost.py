"""The cost of a self-motion law per arm and control step: analytic gradient against ANFIS.

    python benchmarks/self_motion_cost.py [--arms 256] [--seconds 6] [--rounds 5]

States: the configurations visited by the multi-criterion law on ``--arms`` train tasks of
``RedundantPuma-v1``. Timed, interleaved over ``--rounds`` (the machine's speed drifts):

* compiled, as the engine's kernel (:mod:`redundant_env.engine.laws`): the multi-criterion
  gradient law (``k = 0`` is the paper's analytic gradient) and the v1 ANFIS
  (``anfis/models/v1.json``), one call over all arms — ns per arm;
* through Python, as the env's policies run: ``MultiCriterionPolicy.act`` (numpy) and
  ``V1Policy.act`` (PyTorch) on the observations — µs per call of all arms, and ns per arm.

The env's step itself (controller, RK4 and metrics of 10 control steps) is timed alongside for
scale.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401  (registers the env ids)
from anfis.policy import MODELS, V1Policy, shape_inputs
from baselines.benchmark import SETTINGS
from baselines.policies import AnalyticGradientPolicy, MultiCriterionPolicy
from redundant_env.engine import pack_params
from redundant_env.engine.laws import anfis_law, gradient_law
from redundant_env.layout import H_MAX, MAX_SELF_MOTION_SPEED
from redundant_env.params import PumaParams
from redundant_env.suite import JOINT_LIMITS


def _per_call(fn, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arms", type=int, default=256)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    K = a.arms
    env = gym.make_vec("RedundantPuma-v1", num_envs=K, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=0, options={"task_seeds": list(range(K))})
    law = MultiCriterionPolicy(**SETTINGS["multi-criterion"])
    for _ in range(150):  # past the first crossing: typical states
        obs, *_ = env.step(law.act(obs))
    q = env.unwrapped._core.engine.q.copy()  # type: ignore[attr-defined]
    net = V1Policy.from_folder(MODELS)
    ann = net.net
    prem = [mf.params.detach().numpy().astype(np.float64) for mf in ann.memberships]
    theta = ann.consequents.detach().numpy().reshape(ann.n_rules, 3).copy()
    lo, hi = ann.lo.numpy().copy(), ann.hi.numpy().copy()
    x = shape_inputs(obs)
    M = pack_params(PumaParams())
    lims = np.array(JOINT_LIMITS)
    half = 0.5 * (lims[:, 1] - lims[:, 0])
    alpha, k = SETTINGS["multi-criterion"]["alpha"], SETTINGS["multi-criterion"]["k"]
    c_mc, c_an = (2.0 / 3.0) * k / half, np.zeros(3)
    out = np.empty(K)
    lo_q, hi_q, s_max = lims[:, 0], lims[:, 1], MAX_SELF_MOTION_SPEED
    grad_mc = partial(gradient_law, q, M, alpha, H_MAX, c_mc, lo_q, hi_q, s_max, out)
    grad_an = partial(gradient_law, q, M, alpha, H_MAX, c_an, lo_q, hi_q, s_max, out)
    (a1, b1, c1), (a2, b2, c2) = ([p[:, i].copy() for i in range(3)] for p in prem)
    anf = partial(anfis_law, x, lo, hi, a1, b1, c1, a2, b2, c2, theta, s_max, out)
    analytic = AnalyticGradientPolicy(alpha)
    act = np.zeros((K, 1), dtype=np.float32)
    cases = {
        "compiled multi-criterion gradient": grad_mc,
        "compiled analytic gradient (k = 0)": grad_an,
        "compiled ANFIS (5 x 7 bell sets)": anf,
        "python MultiCriterionPolicy.act": lambda: law.act(obs),
        "python AnalyticGradientPolicy.act": lambda: analytic.act(obs),
        "python V1Policy.act (ANFIS, torch)": lambda: net.act(obs),
        "env step (10 control steps, for scale)": lambda: env.step(act),
    }
    for fn in cases.values():
        fn()  # compile and warm
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(a.rounds):
        for name, fn in cases.items():
            times[name].append(_per_call(fn, a.seconds / a.rounds / len(cases)))
    print(f"{K} arms; medians of {a.rounds} interleaved rounds")
    for name, ts in times.items():
        t = statistics.median(ts)
        print(f"  {name:40s} {t * 1e6:10.1f} µs per call   {t / K * 1e9:9.1f} ns per arm")
    ratio = [
        x / y
        for x, y in zip(
            times["compiled ANFIS (5 x 7 bell sets)"],
            times["compiled analytic gradient (k = 0)"],
            strict=True,
        )
    ]
    print(f"  compiled ANFIS / compiled analytic gradient: {statistics.median(ratio):.2f}")


if __name__ == "__main__":
    main()
