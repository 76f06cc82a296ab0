"""The tracking controllers under random actions on perturbed plants
(``python -m baselines.tuning.robustness``).

A stress test, not a score: every episode runs uniform random actions (the same sequence for
every controller), through the vector env of the one scorer, on the perturbed plants of ``RedundantPuma-v1``
(``perturbed=True``, task seeds ``0 … N-1`` of the train split) and of ``RedundantPuma-v0``
(``task="random-mismatch"``, seeds ``0 … N-1``), and, for comparison, on the same tasks with the
nominal plant. Per controller and env it reports the terminations by reason, the non-finite
observations or rewards (there must be none), the worst excursion of the adaptive law's estimate
beyond its box (there must be none), and the episodes that end under a controller but not under
computed torque (``pinv``), with the largest ``h / h_max`` of their last step.

Random self-motion commands of ±8 rad/s every 10 ms drive the arm through singular
configurations at moments that depend chaotically on small differences: computed torque itself
ends different episodes on the nominal and on the perturbed plants. Which episodes end is
therefore compared by reason and by count, and each episode that ends under a controller only is
checked to end at a singular configuration or a joint limit, where the random commands took it.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import redundant_env  # noqa: F401
from redundant_env.control import laws
from redundant_env.control.adaptive import AdaptiveController
from redundant_env.envs.spec import spec
from redundant_env.files import atomic_write_group
from redundant_env.layout import H_MAX
from redundant_env.provenance import RUN_SUFFIX, run_record

from ..policies import CallablePolicy
from ..scoring.runtime import Progress
from ..scoring.scorer import drive, make_arms

__all__ = ["CASES", "LAWS", "compare", "main", "random_action_episodes"]

LAWS = ("pinv", "pid", "adaptive")
#: ``(name, env id, perturbed-plant options, nominal-plant options)``
CASES = (
    ("v1 perturbed", "RedundantPuma-v1", {"perturbed": True}, {"perturbed": False}),
    ("v0 random-mismatch", "RedundantPuma-v0", {"task": "random-mismatch"}, {"task": "random"}),
)


def random_action_episodes(
    env_id: str, controller: str, n: int, seed: int = 7, **env_kwargs: Any
) -> dict[str, Any]:
    """``n`` episodes of uniform random actions (from ``seed``; the same for every controller)
    in one vector env, run by the one scorer (:func:`baselines.scoring.scorer.drive`). Returns
    per episode the termination reason (``""``: none) and the ``h / h_max`` of its last step,
    the count of non-finite observations or rewards, and the largest excursion of
    ``theta_hat`` beyond its box (adaptive law; 0 otherwise)."""
    rng = np.random.default_rng(seed)
    policy = CallablePolicy(
        lambda obs: rng.uniform(-1.0, 1.0, (obs.shape[0], 1)).astype(np.float32), "random"
    )
    env = make_arms(env_id, n, [policy], controller=controller, **env_kwargs)
    law = env.unwrapped.controller
    box = law.bounds if isinstance(law, AdaptiveController) else None  # the adaptive law's box
    h_end = np.zeros(n)
    seen = {"nonfinite": 0, "excursion": 0.0}

    def observe(obs: Any, r: Any, te: Any, tr: Any, info: dict[str, Any], live: np.ndarray) -> None:
        seen["nonfinite"] += int(np.sum(~np.isfinite(obs[live]))) + int(np.sum(~np.isfinite(r[live])))
        if box is not None:
            th = info["theta_hat"][live]
            seen["nonfinite"] += int(np.sum(~np.isfinite(th)))
            worst = max(float(np.max(box[0] - th)), float(np.max(th - box[1])), 0.0)
            seen["excursion"] = max(seen["excursion"], worst)
        end = live & (te | tr)
        h_end[end] = info["h_min"][end] / H_MAX

    options = {"task_seeds": list(range(n))} if spec(env_id).seeded_tasks else None
    a = drive(env, [policy], list(range(n)), options, observe=observe)
    env.close()
    return {
        "reason": a.reason.tolist(),
        "h_end": h_end.tolist(),
        "nonfinite": int(seen["nonfinite"]),
        "excursion": float(seen["excursion"]),
    }


def compare(law: dict[str, Any], ref: dict[str, Any]) -> dict[str, Any]:
    """The episodes that end under ``law`` but not under ``ref``: count, reasons, largest h."""
    extra = [i for i, (a, b) in enumerate(zip(law["reason"], ref["reason"], strict=True)) if a and not b]
    return {
        "count": len(extra),
        "reasons": dict(Counter(law["reason"][i] for i in extra)),
        "max_h_end": max((law["h_end"][i] for i in extra if law["reason"][i] != "joint limit"), default=0.0),
    }


def run(n: int = 500, progress: bool = False) -> dict[str, Any]:
    """Every case and controller, on perturbed and on nominal plants."""
    out: dict[str, Any] = {"episodes": n, "cases": {}}
    bar = Progress("controller robustness", 2 * n * len(CASES) * len(LAWS), len(CASES) * len(LAWS), progress)
    for name, env_id, perturbed, nominal in CASES:
        case: dict[str, Any] = {}
        for law in LAWS:
            case[law] = {
                "perturbed": random_action_episodes(env_id, law, n, **perturbed),
                "nominal": random_action_episodes(env_id, law, n, **nominal),
            }
            bar.add(2 * n)
            bar.row_done(f"{name} {law}")
        for law in LAWS:
            case[law]["extra_vs_pinv"] = compare(case[law]["perturbed"], case["pinv"]["perturbed"])
            case[law]["perturbed_only"] = compare(case[law]["perturbed"], case[law]["nominal"])
        out["cases"][name] = case
    bar.close()
    return out


def render(res: dict[str, Any]) -> str:
    """The stress test as Markdown."""
    n = res["episodes"]
    lines = [
        "# The tracking controllers under random actions",
        "",
        f"Generated by `{res['command']}` (the run's commit, date and versions: "
        f"`controller-robustness{RUN_SUFFIX}`, not committed): {n} episodes per "
        "controller and plant, uniform random actions (the same for every controller), through the "
        "vector env. Terminations by reason; 'non-finite': observations, rewards or estimates that were "
        "not finite; 'box': the adaptive estimate's largest excursion beyond its bounds; 'ends, pinv "
        "does not': episodes that end under the controller but not under computed torque on the same "
        "perturbed plants, by reason, with the largest h / h_max in the last step of those that did not "
        "end at a joint limit; "
        "'perturbed only': episodes that end on the perturbed plant but not on the nominal one.",
    ]
    for name, case in res["cases"].items():
        lines += [
            "",
            f"## {name}",
            "",
            "| controller | plant | terminations | by reason | non-finite | box | ends, pinv does not "
            "| perturbed only |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for law, r in case.items():
            for plant in ("perturbed", "nominal"):
                d = r[plant]
                c = Counter(x for x in d["reason"] if x)
                why = ", ".join(f"{k} {v}" for k, v in sorted(c.items())) or "—"
                ex, po = r["extra_vs_pinv"], r["perturbed_only"]
                kinds = ", ".join(f"{k} {v}" for k, v in sorted(ex["reasons"].items()))
                extra = f"{ex['count']}" + (f": {kinds}; max h {ex['max_h_end']:.3f}" if kinds else "")
                extra = extra if plant == "perturbed" and not laws.is_default(law) else ""
                box = f"{d['excursion']:.1e}" if issubclass(laws.get(law), AdaptiveController) else "—"
                only = str(po["count"]) if plant == "perturbed" else ""
                lines.append(
                    f"| {law} | {plant} | {sum(c.values())} | {why} | {d['nonfinite']} "
                    f"| {box} | {extra} | {only} |"
                )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m baselines.tuning.robustness", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--episodes", type=int, default=500, help="episodes per controller, plant and env")
    ap.add_argument("--out", type=Path, default=Path("leaderboards"), help="output folder")
    ap.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes must be >= 1")
    t0 = time.perf_counter()
    res = run(args.episodes, progress=not args.no_progress)
    command = "python -m baselines.tuning.robustness"
    command += "" if args.episodes == 500 else f" --episodes {args.episodes}"
    res["command"] = command
    text = render(res)
    run_ = run_record(command, wall_seconds=time.perf_counter() - t0)
    files: dict[str, bytes | str] = {
        "controller-robustness.json": json.dumps(res, indent=1) + "\n",
        "controller-robustness.md": text,
        f"controller-robustness{RUN_SUFFIX}": json.dumps(run_, indent=1) + "\n",
    }
    atomic_write_group(args.out, "controller-robustness", files)
    print(text)
    print(f"wall time: {run_['wall_seconds']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
