"""Jang's hybrid learning (1993) for :class:`anfis.model.ANFIS`, and the paper's nets.

One epoch:

1. **forward pass** — with the premises fixed, the consequents ``θ`` solve the linear least
   squares ``min ‖Φ(x) θ - y‖²`` over the whole training set (not per mini-batch);
2. **backward pass** — with ``θ`` fixed, the premise parameters move against the gradient of
   the squared error ``E = Σ (y - ŷ)²`` by a step of fixed Euclidean length ``η`` (the step
   size): ``Δ = -η ∇E / ‖∇E‖``;
3. **step-size rule** (MATLAB ``anfis``): after four error reductions in a row ``η ← 1.1 η``;
   after two up-down alternations in a row ``η ← 0.9 η``; the pattern is then looked for anew.
   The initial ``η = 0.01`` acts on inputs scaled to [0, 1].

After each step, widths stay positive (bell ``a``, Gaussian ``σ`` >= 1e-3, bell ``b`` >= 0.1)
and ``pimf`` corners stay ordered. With checking data the parameters of the epoch with the
lowest checking error are kept, else those with the lowest training error. ``history`` holds,
per epoch, the training and checking RMSE (after the least-squares pass) and ``η``.

``python -m anfis.train`` trains the paper's Table 1 nets on :func:`anfis.data.make_dataset`
and a MISO variant, writes them to ``anfis/models/`` and prints the table and the time.
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .membership import GaussMF, GBellMF, PiMF
from .model import ANFIS

__all__ = ["PAPER_NETS", "TrainResult", "fit_consequents", "hybrid_train", "main"]

#: Paper Table 1: (name, membership type, sets, epochs). "Π-sig" is read as ``psigmf``, the
#: product of two sigmoids ("Π" as in product, "sig" as in sigmoid); ``pimf`` is MATLAB's
#: Π-shaped spline and carries no sigmoid (both are implemented).
PAPER_NETS: tuple[tuple[str, str, int, int], ...] = (
    ("net1", "psigmf", 7, 400),
    ("net2", "gbellmf", 3, 700),
    ("net3", "gbellmf", 9, 400),
)


@dataclass
class TrainResult:
    """Outcome of :func:`hybrid_train`."""

    history: list[dict[str, float]] = field(default_factory=list)
    best_epoch: int = 0
    seconds: float = 0.0

    @property
    def train_rmse(self) -> float:
        return self.history[self.best_epoch]["train_rmse"]


def _as_xy(net: ANFIS, x: Any, y: Any) -> tuple[torch.Tensor, torch.Tensor]:
    xt = torch.as_tensor(np.asarray(x, dtype=np.float64))
    if xt.ndim == 1:
        xt = xt[:, None]
    yt = torch.as_tensor(np.asarray(y, dtype=np.float64)).reshape(-1)
    if xt.shape[0] != yt.shape[0] or xt.shape[1] != net.n_inputs:
        raise ValueError(
            f"x must be ({yt.shape[0]}, {net.n_inputs}) for y of length {yt.shape[0]}, got {tuple(xt.shape)}"
        )
    if not (torch.all(torch.isfinite(xt)) and torch.all(torch.isfinite(yt))):
        raise ValueError("training data must be finite")
    return xt, yt


def fit_consequents(net: ANFIS, x: Any, y: Any) -> float:
    """Least-squares consequents for the current premises (in place); returns the RMSE."""
    xt, yt = _as_xy(net, x, y)
    with torch.no_grad():
        phi = net.design_matrix(xt)
        theta = torch.linalg.lstsq(phi, yt[:, None], driver="gelsd").solution[:, 0]
        net.consequents.copy_(theta.reshape(net.consequents.shape))
        return float(torch.sqrt(torch.mean((phi @ theta - yt) ** 2)))


def _grad(p: torch.Tensor) -> torch.Tensor:
    """``p.grad``, which the backward pass has just filled."""
    assert p.grad is not None
    return p.grad


def _constrain(net: ANFIS) -> None:
    with torch.no_grad():
        for mf in net.memberships:
            p = mf.params
            if isinstance(mf, GBellMF):
                p[:, 0].clamp_(min=1e-3)
                p[:, 1].clamp_(min=0.1)
            elif isinstance(mf, GaussMF):
                p[:, 0].clamp_(min=1e-3)
            elif isinstance(mf, PiMF):
                p.copy_(torch.sort(p, dim=1).values)


def _rmse(net: ANFIS, x: torch.Tensor, y: torch.Tensor) -> float:
    with torch.no_grad():
        return float(torch.sqrt(torch.mean((net(x) - y) ** 2)))


def hybrid_train(
    net: ANFIS,
    x: Any,
    y: Any,
    epochs: int,
    step: float = 0.01,
    x_check: Any = None,
    y_check: Any = None,
    progress: bool = False,
    inc: float = 1.1,
    dec: float = 0.9,
) -> TrainResult:
    """Train ``net`` in place by hybrid learning (module docstring); returns the history."""
    if not isinstance(epochs, int) or epochs < 1:
        raise ValueError(f"epochs must be an int >= 1, got {epochs!r}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be finite and > 0, got {step!r}")
    torch.set_num_threads(1)  # small problems: threads cost more than they give
    xt, yt = _as_xy(net, x, y)
    check = None
    if x_check is not None:
        check = _as_xy(net, x_check, y_check)
    premises = [mf.params for mf in net.memberships]
    result = TrainResult()
    best, best_state = np.inf, copy.deepcopy(net.state_dict())
    errors: list[float] = []
    t0 = time.perf_counter()
    from tqdm.auto import tqdm

    for epoch in tqdm(range(epochs), disable=not progress, desc="anfis", leave=False):
        rmse = fit_consequents(net, xt, yt)
        c_rmse = _rmse(net, *check) if check is not None else float("nan")
        result.history.append({"epoch": epoch, "train_rmse": rmse, "check_rmse": c_rmse, "step": step})
        score = c_rmse if check is not None else rmse
        if score < best:
            best, result.best_epoch = score, epoch
            best_state = copy.deepcopy(net.state_dict())
        errors.append(rmse)
        step, errors = _adapt_step(step, errors, inc, dec)
        if epoch == epochs - 1 or not _premise_step(net, premises, xt, yt, step):
            break
    net.load_state_dict(best_state)
    result.seconds = time.perf_counter() - t0
    return result


def _adapt_step(step: float, errors: list[float], inc: float, dec: float) -> tuple[float, list[float]]:
    """Jang's step-size rule on the training error sequence: ``× inc`` after four decreases in a
    row, ``× dec`` after two alternations (up, down, up, down); the sequence restarts then."""
    if len(errors) >= 5:
        d = np.sign(np.diff(errors[-5:]))
        if np.all(d < 0):
            return step * inc, errors[-1:]
        if list(d) in ([1, -1, 1, -1], [-1, 1, -1, 1]):
            return step * dec, errors[-1:]
    return step, errors


def _premise_step(net: ANFIS, premises: list[Any], xt: Any, yt: Any, step: float) -> bool:
    """The backward pass: a step of length ``step`` along the gradient of ``E`` in the premise
    parameters, the consequents fixed (then the sets constrained); ``False`` when the gradient
    is zero or not finite (no step taken)."""
    for p in premises:
        p.grad = None
    theta = net.consequents.detach().reshape(-1)
    err = ((net.design_matrix(xt) @ theta - yt) ** 2).sum()
    err.backward()
    g = torch.cat([_grad(p).reshape(-1) for p in premises])
    norm = torch.linalg.vector_norm(g)
    if not torch.isfinite(norm) or norm == 0:
        return False
    with torch.no_grad():
        for p in premises:
            p.sub_(step * _grad(p) / norm)
    _constrain(net)
    return True


# ------------------------------------------------------------------------------ the paper's nets
def train_paper_nets(
    data: dict[str, np.ndarray], progress: bool = False
) -> dict[str, tuple[ANFIS, TrainResult]]:
    """Net_j maps h (m²) to the self-motion velocity of joint j (rad/s), Table 1 settings;
    plus ``miso``: (h, n·∇h) -> the null-space speed s (rad/s), 3 × 3 bell sets, 400 epochs."""
    h, qdn = data["h"], data["qd_n"]
    hc, qdnc = data["h_check"], data["qd_n_check"]
    lo, hi = float(min(h.min(), hc.min())), float(max(h.max(), hc.max()))
    out = {}
    for j, (name, kind, sets, epochs) in enumerate(PAPER_NETS):
        net = ANFIS(1, sets, kind, [(lo, hi)])
        res = hybrid_train(net, h, qdn[:, j], epochs, x_check=hc, y_check=qdnc[:, j], progress=progress)
        out[name] = (net, res)
    x = np.stack([data["h"], data["ndh"]], axis=1)
    xc = np.stack([data["h_check"], data["ndh_check"]], axis=1)
    both = np.concatenate([x, xc])
    ranges = [(float(both[:, k].min()), float(both[:, k].max())) for k in range(2)]
    net = ANFIS(2, [3, 3], "gbellmf", ranges)
    res = hybrid_train(net, x, data["s"], 400, x_check=xc, y_check=data["s_check"], progress=progress)
    out["miso"] = (net, res)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from .data import DEFAULT_DATA, make_dataset, save_dataset

    ap = argparse.ArgumentParser(prog="python -m anfis.train", description=__doc__.split("\n")[0])
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("anfis") / "models",
        help="model folder, relative to the working directory (default %(default)s: the package's own "
        "in a checkout; evaluate nets written elsewhere with `baselines.evaluate --anfis-models DIR`)",
    )
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    data = make_dataset()
    save_dataset(data, args.out / DEFAULT_DATA)
    t1 = time.perf_counter()
    nets = train_paper_nets(data, progress=not args.no_progress)
    t2 = time.perf_counter()
    print(
        "| net | N | shape | sets | epochs | training RMSE (rad/s) | training SSE (rad²/s²) "
        "| checking RMSE | best epoch | seconds |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, (net, res) in nets.items():
        n = len(data["h"])
        h = res.history[res.best_epoch]
        epochs = len(res.history)
        shape = net.mf_type + ("" if net.n_inputs == 1 else f" ({net.n_inputs} inputs)")
        sets = "×".join(map(str, net.mfs_per_input))
        net.save(
            args.out / f"{name}.json",
            extra={
                "trained_by": "python -m anfis.train",
                "output": "qd_n of joint " + name[-1] if name != "miso" else "s",
                "inputs": ["h (m^2)"] if name != "miso" else ["h (m^2)", "n.grad h (m^2/rad)"],
                "epochs": epochs,
                "best_epoch": res.best_epoch,
                "train_rmse": h["train_rmse"],
                "check_rmse": h["check_rmse"],
                "n_pairs": n,
            },
        )
        print(
            f"| {name} | {n} | {shape} | {sets} | {epochs} | {h['train_rmse']:.4f} | "
            f"{h['train_rmse'] ** 2 * n:.3f} | {h['check_rmse']:.4f} | {res.best_epoch} | {res.seconds:.2f} |"
        )
    print(f"\ndata: {t1 - t0:.1f} s; training all nets: {t2 - t1:.1f} s; written to {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
