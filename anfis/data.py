"""Training data from the analytic self-motion, as the paper takes it (§4.1).

:func:`make_dataset` simulates the default task with the analytic-gradient self-motion
``q̇_n = α (I - J⁺J) ∇h`` (α of the analytic baseline, :data:`redundant_env.layout.ANALYTIC_ALPHA`)
by the core simulator at 1 kHz, and samples ``N`` pairs (400 by default, the paper's ``N_j``)
evenly over the run for training and ``N`` more half-way between them for checking.

The ``.npz`` file (:func:`save_dataset`; plain named float arrays, loaded without pickle):

| key | shape | meaning |
|---|---|---|
| ``t`` | (N,) | time of the sample, s |
| ``h`` | (N,) | manipulability h(q), m² — the nets' input |
| ``qd_n`` | (N, 3) | self-motion joint velocities ``s n``, rad/s — the nets' outputs |
| ``n`` | (N, 3) | unit null-space direction |
| ``ndh`` | (N,) | ``n · ∇h``, m²/rad (the MISO net's second input) |
| ``s`` | (N,) | null-space speed ``α n·∇h``, rad/s |
| ``*_check`` | | the same at the checking instants |
| ``alpha`` | () | α used, rad/s per m²/rad |
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from redundant_env.control.self_motion import gradient_self_motion
from redundant_env.files import atomic_path
from redundant_env.robot.kinematics import manipulability_and_gradient
from redundant_env.simulate import simulate
from redundant_env.tasks.circle import make_task

__all__ = ["DEFAULT_DATA", "load_dataset", "make_dataset", "save_dataset"]

DEFAULT_DATA = "training_data.npz"
_KEYS = ("t", "h", "qd_n", "n", "ndh", "s")


def make_dataset(n_pairs: int = 400, alpha: float | None = None) -> dict[str, np.ndarray]:
    """Run the analytic self-motion on the default task and sample the pairs (module doc)."""
    if alpha is None:
        from redundant_env.layout import ANALYTIC_ALPHA

        alpha = ANALYTIC_ALPHA
    if not isinstance(n_pairs, int) or n_pairs < 10:
        raise ValueError(f"n_pairs must be an int >= 10, got {n_pairs!r}")
    setup = make_task()
    rec = simulate(
        setup.task,
        setup.q_start,
        setup.qd_start,
        setup.duration,
        self_motion=lambda t, q, qd, st: float(gradient_self_motion(st, alpha)),
    )
    if rec.status != "completed":
        raise RuntimeError(f"the analytic run stopped early: {rec.status}")
    m = len(rec.t)
    step = (m - 1) / n_pairs
    train = np.round(np.arange(n_pairs) * step).astype(int)
    check = np.round((np.arange(n_pairs) + 0.5) * step).astype(int)
    out: dict[str, np.ndarray] = {"alpha": np.array(float(alpha))}
    for suffix, idx in (("", train), ("_check", check)):
        h, grad, n = manipulability_and_gradient(rec.q[idx])
        ndh = np.einsum("ki,ki->k", n, grad)
        s = alpha * ndh
        out |= {
            f"t{suffix}": rec.t[idx],
            f"h{suffix}": h,
            f"qd_n{suffix}": s[:, None] * n,
            f"n{suffix}": n,
            f"ndh{suffix}": ndh,
            f"s{suffix}": s,
        }
    return out


def save_dataset(data: dict[str, np.ndarray], path: str | Path) -> None:
    """Write ``data`` as ``.npz`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **data)  # type: ignore[arg-type]  # numpy's stub types the kwargs too narrowly


def load_dataset(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file of :func:`save_dataset` (no pickle) and check its keys and shapes."""
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    for suffix in ("", "_check"):
        for k in _KEYS:
            if f"{k}{suffix}" not in data:
                raise ValueError(f"{path}: missing array {k}{suffix}")
        n = data[f"h{suffix}"].shape[0]
        if data[f"qd_n{suffix}"].shape != (n, 3) or data[f"n{suffix}"].shape != (n, 3):
            raise ValueError(f"{path}: inconsistent shapes")
    return data
