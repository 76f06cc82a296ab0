"""The cost of a self-motion law per arm and control step: analytic gradient against ANFIS.

    python benchmarks/self_motion_cost.py [--arms 256] [--seconds 6] [--rounds 5]

States: the configurations visited by the multi-criterion law on ``--arms`` train tasks of
``RedundantPuma-v1``. Timed, interleaved over ``--rounds`` (the machine's speed drifts):

* inside the engine's step, at the control rate: ``Engine.step(..., law=...)`` with the
  analytic gradient law and with the v1 ANFIS (``anfis/models/v1.json``) evaluated by the kernel
  at every one of the 10 control steps, against the same step with commanded speeds; the
  difference is the law's cost per arm and control step;
* the same laws as batch kernels over the states (:mod:`redundant_env.engine.laws`, the same
  scalar code): ns per arm;
* through Python, as the env's policies run: ``MultiCriterionPolicy.act`` (numpy) and
  ``V1Policy.act`` (PyTorch) on the observations.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401  (registers the env ids)
from anfis.policy import MODELS, V1Policy
from baselines.policies import MultiCriterionPolicy
from baselines.scoring.benchmark import SETTINGS
from redundant_env.engine import pack_params
from redundant_env.engine.laws import anfis_law, gradient_law
from redundant_env.robot.params import PumaParams


def _per_call(fn, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n


def _engine(K: int):
    env = gym.make_vec("RedundantPuma-v1", num_envs=K, vectorization_mode="vector_entry_point")
    env.reset(seed=0, options={"task_seeds": list(range(K))})
    return env, env.unwrapped.engine  # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arms", type=int, default=256)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    K = a.arms
    env, _ = _engine(K)
    obs, _ = env.reset(seed=0, options={"task_seeds": list(range(K))})
    law = MultiCriterionPolicy(**SETTINGS["multi-criterion"])
    for _ in range(150):  # past the first crossing: typical states
        obs, *_ = env.step(law.act(obs))
    eng0 = env.unwrapped.engine  # type: ignore[attr-defined]
    q, ctrl = eng0.q.copy(), eng0.ctrl[0].copy()
    net = V1Policy.from_folder(MODELS)
    analytic = MultiCriterionPolicy(SETTINGS["multi-criterion"]["alpha"], 0.0)
    grad_law, an_law, mc_law = analytic.engine_law(), net.engine_law(), law.engine_law()
    x = np.ascontiguousarray(q[:, 1:])
    M = pack_params(PumaParams())
    out = np.empty(K)
    # three engines on the same tasks: the commanded speeds (here 0), the gradient law, the ANFIS
    # law, each evaluated by the kernel at every control step (10 per call)
    engines = {name: _engine(K)[1] for name in ("none", "gradient", "anfis")}
    laws = {"none": None, "gradient": grad_law, "anfis": an_law}
    zero = np.zeros(K)
    cases = {
        "batch: analytic gradient (k = 0)": partial(gradient_law, q, M, ctrl, grad_law.row, out),
        "batch: multi-criterion gradient": partial(gradient_law, q, M, ctrl, mc_law.row, out),
        "batch: ANFIS (5 x 7 bell sets)": partial(anfis_law, x, an_law.row, out),
        "python: MultiCriterionPolicy.act (numpy)": partial(law.act, obs),
        "python: V1Policy.act (ANFIS, torch)": partial(net.act, obs),
        **{f"engine step, law: {n}": partial(e.step, zero, None, None, laws[n]) for n, e in engines.items()},
    }
    for fn in cases.values():
        fn()  # compile and warm
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(a.rounds):
        for name, fn in cases.items():
            times[name].append(_per_call(fn, a.seconds / a.rounds / len(cases)))
    med = {name: statistics.median(ts) for name, ts in times.items()}
    print(f"{K} arms; medians of {a.rounds} interleaved rounds")
    for name, t in med.items():
        print(f"  {name:42s} {t * 1e6:10.1f} µs per call   {t / K * 1e9:9.1f} ns per arm")
    base = med["engine step, law: none"]
    for n in ("gradient", "anfis"):
        extra = (med[f"engine step, law: {n}"] - base) / (K * 10)
        print(f"  inside the step, {n} law: {extra * 1e9:.1f} ns per arm and control step")

    def ratio(num: list[float], den: list[float]) -> float:
        return statistics.median([x / max(y, 1e-12) for x, y in zip(num, den, strict=True)])

    def minus(name: str) -> list[float]:
        return [x - y for x, y in zip(times[name], times["engine step, law: none"], strict=True)]

    batch = ratio(times["batch: ANFIS (5 x 7 bell sets)"], times["batch: analytic gradient (k = 0)"])
    print(f"  batch ANFIS / batch analytic gradient: {batch:.2f}")
    inside = ratio(minus("engine step, law: anfis"), minus("engine step, law: gradient"))
    print(f"  in-step ANFIS / in-step analytic gradient (extra cost over the step): {inside:.2f}")


if __name__ == "__main__":
    main()
