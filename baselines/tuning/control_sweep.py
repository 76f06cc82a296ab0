"""The sweep behind the tracking controllers' gains: ``python -m baselines.tuning.control_sweep``.

* ``pid``: the integral gain ``K_i`` ∈ :data:`INTEGRAL_GAINS` (s⁻³) × the anti-windup bound
  ∈ :data:`INTEGRAL_LIMITS` (m·s), at the computed-torque gains ``Kp = 400 s⁻²``, ``Kv = 40 s⁻¹``
  (stable for ``K_i < Kp Kv = 16000``);
* ``adaptive``: the adaptation gain ``γ`` ∈ :data:`ADAPTATION_GAINS` (1/J), at ``Λ = k_D =
  20 s⁻¹`` (the error dynamics of that computed torque, so only the model knowledge differs).

Every setting drives the ``analytic-gradient`` policy (α = 75) through the perturbed plants of
``RedundantPuma-v0``'s ``task="random-mismatch"`` at the seeds :data:`SEEDS`, disjoint from the
leaderboard's seeds 0–9, and is scored by the leaderboard's primary score, the episode return
(IQM over the episodes; a tie at the table's precision of 0.1, where a setting changes only the
outer quartiles, goes to the larger mean return). The best of each sweep is the env's default
(:data:`redundant_env.layout.INTEGRAL_GAIN`, :data:`~redundant_env.layout.INTEGRAL_LIMIT`,
:data:`~redundant_env.layout.ADAPTATION_GAIN`; a test checks they agree with the committed
``leaderboards/control-sweep.json``). The table also shows the RMS tracking error and each
joint's mean torque over that of computed torque (``controller="pinv"``) on the same episodes,
and one more reference row, ``oracle``: computed torque whose model *is* each episode's perturbed
plant (``task="random"`` with ``plant_params = model_params`` = that plant: the same circle),
the torque a right model asks for.

:func:`lap_errors` is the convergence check: the default circle three times over with a constant
payload unknown to the model; the file reports each lap's RMS error under each controller.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import redundant_env  # noqa: F401
from redundant_env.control import laws
from redundant_env.files import atomic_write_group
from redundant_env.provenance import RUN_SUFFIX, run_record
from redundant_env.tuned import write_tuned

from ..policies import AnalyticGradientPolicy
from ..scoring.leaderboard import ENV_ID
from ..scoring.metrics import iqm
from ..scoring.rows import run_episodes
from ..scoring.runtime import Progress

COMMAND = "python -m baselines.tuning.control_sweep"

__all__ = [
    "ADAPTATION_GAINS",
    "INTEGRAL_GAINS",
    "INTEGRAL_LIMITS",
    "LAP_PAYLOAD",
    "SEEDS",
    "lap_errors",
    "main",
    "run_sweep",
]

INTEGRAL_GAINS = (1000.0, 2000.0, 4000.0, 8000.0, 12000.0)
INTEGRAL_LIMITS = (0.0002, 0.0005, 0.002)
ADAPTATION_GAINS = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
#: The sweep's episodes: seeds of the random-mismatch suite that no leaderboard uses.
SEEDS = tuple(range(1000, 1032))
TASK = "random-mismatch"
#: The convergence check's payload at the flange, unknown to the model, kg.
LAP_PAYLOAD = 1.0


def lap_errors(controller: str, laps: int = 3, payload: float = LAP_PAYLOAD) -> list[float]:
    """RMS tracking error (mm) of each lap of the default circle, run ``laps`` times over
    without a reset by ``analytic-gradient`` under ``controller``, with an unknown ``payload``."""
    lap = 400  # agent steps of one 4 s lap
    env = gym.make(ENV_ID, controller=controller, payload=payload, max_episode_steps=laps * lap)
    policy = AnalyticGradientPolicy()
    obs, _ = env.reset(seed=0)
    sq = np.zeros(laps)
    for k in range(laps * lap):
        obs, _, terminated, _, info = env.step(policy(obs[None])[0])
        if terminated:
            raise RuntimeError(
                f"{controller}: the episode ended at lap {k // lap + 1}: {info['termination']}"
            )
        sq[k // lap] += info["e_sq_mean"]
    env.close()
    return [float(v) for v in np.sqrt(sq / lap) * 1e3]


def _episodes(env_kwargs: dict[str, Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
    return run_episodes(AnalyticGradientPolicy(), seeds, ENV_ID, task=TASK, **env_kwargs)[0]


def _oracle_episodes(seeds: Sequence[int]) -> list[dict[str, Any]]:
    """Computed torque with each episode's true plant as its model, on the same circles."""
    probe = gym.make(ENV_ID, task=TASK)
    policy = AnalyticGradientPolicy()
    out = []
    for seed in seeds:
        probe.reset(seed=seed)
        plant = probe.unwrapped.plant  # type: ignore[attr-defined]
        out += run_episodes(policy, [seed], ENV_ID, task="random", plant_params=plant, model_params=plant)[0]
    probe.close()
    return out


def _row(setting: dict[str, Any], eps: list[dict[str, Any]], ref: list[dict[str, Any]]) -> dict[str, Any]:
    def mean(key: str, e: list[dict[str, Any]]) -> float:
        return float(np.mean([x[key] for x in e]))

    return {
        **setting,
        "return_iqm": float(iqm(np.array([e["return"] for e in eps]))),
        "return_mean": mean("return", eps),
        "success": mean("success", eps),
        "rms_error_mm": mean("rms_error_mm", eps),
        "max_error_mm": float(max(e["max_error_mm"] for e in eps)),
        "tau_ratio": [mean(f"mean_abs_tau_{j}", eps) / mean(f"mean_abs_tau_{j}", ref) for j in (1, 2, 3)],
        "returns": [e["return"] for e in eps],
    }


def run_sweep(seeds: Sequence[int] = SEEDS, progress: bool = False) -> dict[str, Any]:
    """Every setting of both sweeps on the episodes ``seeds``, with computed torque as reference."""
    settings: list[tuple[str, dict[str, Any]]] = [("pinv", {})]
    settings += [("pid", {"ki": k, "integral_limit": m}) for k in INTEGRAL_GAINS for m in INTEGRAL_LIMITS]
    settings += [("adaptive", {"adaptation_gain": g}) for g in ADAPTATION_GAINS]
    rows: dict[str, list[dict[str, Any]]] = {"pinv": [], "oracle": [], "pid": [], "adaptive": []}
    ref: list[dict[str, Any]] = []
    bar = Progress("control sweep", (len(settings) + 1) * len(seeds), len(settings) + 1, progress)
    for law, kw in settings:
        eps = _episodes({"controller": law, **kw}, seeds)
        if laws.is_default(law):
            ref = eps
        rows[law].append(_row(kw, eps, ref))
        bar.add(len(eps))
        bar.row_done(f"{law} {kw}")
    rows["oracle"].append(_row({}, _oracle_episodes(seeds), ref))
    bar.add(len(seeds))
    bar.row_done("oracle")
    bar.close()

    def rank(r: dict[str, Any]) -> tuple[float, float]:  # IQMs within the table's 0.1 tie
        return round(r["return_iqm"], 1), r["return_mean"]

    best = {law: max(rows[law], key=rank) for law in ("pid", "adaptive")}
    laps = {law: lap_errors(law) for law in ("pinv", "pid", "adaptive")}
    return {
        "env_id": ENV_ID,
        "task": TASK,
        "seeds": list(seeds),
        "policy": "analytic-gradient",
        "rows": rows,
        "laps": laps,
        "best": {
            "ki": best["pid"]["ki"],
            "integral_limit": best["pid"]["integral_limit"],
            "adaptation_gain": best["adaptive"]["adaptation_gain"],
        },
        "command": COMMAND,
    }


def render(res: dict[str, Any]) -> str:
    """The sweep as Markdown."""
    head = (
        "| return IQM | return mean | success | RMS error (mm) | worst max error (mm) "
        "| mean abs τ / pinv (joints 1, 2, 3) |"
    )
    sep = "|---|---|---|---|---|---|"

    def cells(r: dict[str, Any]) -> str:
        ratio = ", ".join(f"{x:.3f}" for x in r["tau_ratio"])
        return (
            f"{r['return_iqm']:.1f} | {r['return_mean']:.1f} | {r['success']:.2f} | "
            f"{r['rms_error_mm']:.4f} | {r['max_error_mm']:.3f} | {ratio} |"
        )

    b, s = res["best"], res["seeds"]
    lines = [
        f"# Tracking-controller gain sweep ({ENV_ID}, task `{res['task']}`)",
        "",
        f"Generated by `{res['command']}` (the run's commit, date and versions: "
        f"`control-sweep{RUN_SUFFIX}`, not committed). Policy "
        f"`{res['policy']}` (α = 75) on {len(s)} perturbed plants (seeds {s[0]}–{s[-1]}, none of them "
        "a leaderboard's), scored by the leaderboard's primary score (IQM of the episode returns); "
        "RMS error: the mean over the episodes. Chosen: "
        f"`pid` K_i = {b['ki']:g} s⁻³ with the integral bounded at {b['integral_limit']:g} m·s; "
        f"`adaptive` γ = {b['adaptation_gain']:g} J⁻¹.",
        "",
        "## References: computed torque with the nominal model (pinv) and with the true one (oracle)",
        "",
        "| controller " + head,
        "|---" + sep,
        *[f"| {law} | " + cells(r) for law in ("pinv", "oracle") for r in res["rows"][law]],
        "",
        "## pid: K_i (s⁻³), integral bound (m·s)",
        "",
        "| K_i | bound " + head,
        "|---|---" + sep,
        *[f"| {r['ki']:g} | {r['integral_limit']:g} | " + cells(r) for r in res["rows"]["pid"]],
        "",
        "## adaptive: γ (1/J), Λ = k_D = 20 s⁻¹",
        "",
        "| γ " + head,
        "|---" + sep,
        *[f"| {r['adaptation_gain']:g} | " + cells(r) for r in res["rows"]["adaptive"]],
        "",
        f"## Convergence: three laps of the default circle with an unknown {LAP_PAYLOAD:g} kg payload",
        "",
        "| controller | RMS error, lap 1 (mm) | lap 2 | lap 3 | lap 3 / lap 1 |",
        "|---|---|---|---|---|",
        *[
            f"| {law} | {e[0]:.4f} | {e[1]:.4f} | {e[2]:.4f} | {e[2] / e[0]:.3f} |"
            for law, e in res["laps"].items()
        ],
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.tuning.control_sweep", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--out", type=Path, default=Path("leaderboards"), help="output folder")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--no-settings",
        dest="settings",
        action="store_false",
        help="leave the package's tuned settings (redundant_env/data/tuned.json) as they are",
    )
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run_sweep(progress=not args.no_progress)
    text = render(res)
    run = run_record(COMMAND, wall_seconds=time.perf_counter() - t0)
    files: dict[str, bytes | str] = {
        "control-sweep.json": json.dumps(res, indent=1) + "\n",
        "control-sweep.md": text,
        f"control-sweep{RUN_SUFFIX}": json.dumps(run, indent=1) + "\n",
    }
    atomic_write_group(args.out, "control-sweep", files)
    if args.settings:
        write_tuned("control_sweep", res["best"])  # the tracking laws' defaults
    print(text)
    print(f"wall time: {run['wall_seconds']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
