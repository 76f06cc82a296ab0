"""Cost of the self-motion per control step: analytic gradient vs the paper's ANFIS.

    python benchmarks/anfis_speed.py [--repeats 2000] [--batch 1000]

Both start from the joint configuration ``q`` and end with the self-motion velocity ``q̇_n``:

* analytic: ``h``, ``∇h`` and ``n`` in closed form (``manipulability_and_gradient``), then
  ``q̇_n = α (n·∇h) n`` (paper eqs. 7-14);
* ANFIS: ``h`` and ``n`` in closed form (the Jacobian and one cross product: no gradient), the
  three SISO nets ``h -> q̇_n,j`` (PyTorch, float64), and the projection on ``n``;
* ANFIS nets only: the three nets for a given ``h`` (what the paper counts).

Single sample (one control step of one arm) and batched (``--batch`` arms at once), in one run;
the ratios compare within the run. The paper claims ANFIS is cheaper; this prints what it is.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from anfis.policy import ANFISPolicy
from baselines.policies import ANALYTIC_ALPHA
from redundant_env.robot.kinematics import jacobian, manipulability_and_gradient


def analytic(q: np.ndarray) -> np.ndarray:
    _, grad, n = manipulability_and_gradient(q)
    return (ANALYTIC_ALPHA * np.einsum("...i,...i->...", n, grad))[..., None] * n


def anfis_from_q(nets, q: np.ndarray) -> np.ndarray:
    J = jacobian(q)
    c = np.cross(J[..., 0, :], J[..., 1, :])
    h = np.linalg.norm(c, axis=-1)
    n = c / h[..., None]
    hh = np.atleast_1d(h)
    qdn = np.stack([net.predict(hh) for net in nets], axis=-1).reshape(n.shape)
    return np.einsum("...j,...j->...", n, qdn)[..., None] * n


def _time(fn, repeats: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=1000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    nets = ANFISPolicy.from_folder().nets
    rng = np.random.default_rng(0)
    q1 = np.array([0.59, 0.66, 3.2])
    qb = rng.uniform(-np.pi, np.pi, (args.batch, 3))
    hb = np.linalg.norm(np.cross(jacobian(qb)[:, 0], jacobian(qb)[:, 1]), axis=-1)
    rows = []
    for label, q, reps in (
        ("single sample", q1, args.repeats),
        (f"batch of {args.batch}", qb, max(args.repeats // 50, 20)),
    ):
        h = np.atleast_1d(hb[0]) if q.ndim == 1 else hb
        ta = _time(lambda q=q: analytic(q), reps)
        tn = _time(lambda q=q: anfis_from_q(nets, q), reps)
        to = _time(lambda h=h: [net.predict(h) for net in nets], reps)
        per = 1 if q.ndim == 1 else len(q)
        rows.append((label, ta / per * 1e6, tn / per * 1e6, to / per * 1e6))
    print(f"numpy {np.__version__}, torch {torch.__version__} (1 thread); µs per control step of one arm\n")
    print("| case | analytic (µs) | ANFIS from q (µs) | ANFIS nets only (µs) | ANFIS / analytic |")
    print("|---|---|---|---|---|")
    for label, ta, tn, to in rows:
        print(f"| {label} | {ta:.2f} | {tn:.2f} | {to:.2f} | {tn / ta:.2f} |")


if __name__ == "__main__":
    main()
