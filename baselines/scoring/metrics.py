"""Episode metrics from the engine's episode totals, and robust aggregation.

Per episode (:func:`episode_metrics`), from the engine's totals of the episode
(:data:`redundant_env.layout.METRICS`, read with ``env.unwrapped.episode_totals``: sums over
every 1 kHz control step, turned into means once by :func:`redundant_env.engine.episode_scores`),
the rewards and how the episode ended:

* ``return``: the sum of the env's rewards (the leaderboard's primary score);
* ``mean_abs_tau_{1,2,3}`` (N·m): mean applied ``|τ_j|`` — the paper's "average torques";
* ``peak_abs_tau_cmd`` (N·m): the largest commanded ``|τ|`` of any joint, before saturation;
* ``mean_abs_ex_mm``, ``mean_abs_ez_mm``, ``rms_error_mm``, ``max_error_mm`` (mm);
* ``min_h_m2`` (m²) and ``min_h_frac`` (min h / h_max);
* ``success`` (1 if the episode ran to its time limit without terminating), ``termination``;
* ``steps``, ``duration`` (s), ``policy_us`` (mean wall time of one policy call, µs).

Across episodes (:func:`aggregate`), each column by the estimand that does not hide failures
(:data:`ESTIMANDS`):

* the scores (return, mean torques, errors, min h, policy time): the interquartile mean (IQM)
  and its 95 % confidence interval from a stratified percentile bootstrap (Agarwal et al. 2021,
  "Deep RL at the edge of the statistical precipice"), with :func:`scipy.stats.bootstrap`
  resampling within each stratum independently: for a row of several training runs the strata
  are the evaluation episodes and the runs are resampled; for a single run its episodes are
  resampled. The IQM drops the best and the worst quarter of the episodes, which is what makes
  it robust, and also what makes it blind to rare failures; hence:
* ``success``: the plain fraction of episodes that ran to the time limit, with the 95 % Wilson
  score interval (episodes as independent trials);
* ``peak_abs_tau_cmd``: the largest commanded torque of any episode (the worst case);
* ``min_h_frac_worst``: the smallest ``min h / h_max`` of any episode (the closest passage to
  the singularity over the whole evaluation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from redundant_env.engine import episode_scores

__all__ = [
    "ESTIMANDS",
    "SCORE_KEYS",
    "aggregate",
    "bootstrap_iqm",
    "episode_metrics",
    "iqm",
    "wilson_interval",
]

#: How :func:`aggregate` summarises each metric over a row's episodes: ``"iqm"`` (with a
#: stratified-bootstrap CI), ``"fraction"`` (with a Wilson CI), ``"max"`` or ``"min"`` (the worst
#: episode); a pair ``(estimand, source)`` aggregates another per-episode metric.
ESTIMANDS: dict[str, str | tuple[str, str]] = {
    "return": "iqm",
    "success": "fraction",
    "mean_abs_tau_1": "iqm",
    "mean_abs_tau_2": "iqm",
    "mean_abs_tau_3": "iqm",
    "peak_abs_tau_cmd": "max",
    "mean_abs_ex_mm": "iqm",
    "mean_abs_ez_mm": "iqm",
    "rms_error_mm": "iqm",
    "min_h_frac": "iqm",
    "min_h_frac_worst": ("min", "min_h_frac"),
    "policy_us": "iqm",
}
#: The aggregated metrics of the leaderboard, in table order.
SCORE_KEYS = tuple(ESTIMANDS)


def episode_metrics(
    totals: np.ndarray,
    ret: float,
    steps: int,
    terminated: bool,
    termination: str,
    duration: float,
    h_max: float,
    policy_seconds: float = 0.0,
) -> dict[str, Any]:
    """Scores of one episode from the engine's episode ``totals``, its return ``ret`` over its
    ``steps`` agent steps, how it ended and its simulated ``duration`` (s) (see module doc)."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1 (an episode of at least one step), got {steps!r}")
    scores = episode_scores(totals)  # ValueError when no control step ran
    out: dict[str, Any] = {
        "return": float(ret),
        **{k: scores[k] for k in ("mean_abs_tau_1", "mean_abs_tau_2", "mean_abs_tau_3", "peak_abs_tau_cmd")},
        **{
            k: scores[k]
            for k in ("mean_abs_ex_mm", "mean_abs_ez_mm", "rms_error_mm", "max_error_mm", "min_h_m2")
        },
        "saturated_steps": scores["saturated_steps"],
        "steps": int(steps),
        "duration": float(duration),
        "terminated": bool(terminated),
        "termination": str(termination) if terminated else "",
        "success": 0.0 if terminated else 1.0,
        "policy_us": float(policy_seconds / steps * 1e6),
    }
    out["min_h_frac"] = out["min_h_m2"] / h_max
    return out


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean(x, 0.25)``)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_iqm(
    strata: Sequence[Sequence[float]],
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(IQM, low, high)`` of the pooled values, with a stratified percentile bootstrap CI.

    ``strata`` is one sequence of values per stratum (e.g. per training seed; a single stratum
    for one deterministic evaluation): each bootstrap replicate resamples every stratum with
    replacement on its own, pools them and takes the IQM. Identical values give a zero-width
    interval.
    """
    groups = [np.asarray(s, dtype=float) for s in strata if len(s) > 0]
    if not groups:
        raise ValueError("bootstrap_iqm needs at least one non-empty stratum")
    pooled = np.concatenate(groups)
    if not np.all(np.isfinite(pooled)):
        raise ValueError("bootstrap_iqm: values must be finite")
    point = float(iqm(pooled))
    if np.ptp(pooled) == 0.0 or len(pooled) < 2:
        return point, point, point

    # a stratum of one value cannot be resampled (scipy needs two): it enters every replicate as is
    resampled = [g for g in groups if len(g) >= 2]
    fixed = np.concatenate([g for g in groups if len(g) < 2] or [np.empty(0)])
    if not resampled:
        return point, point, point

    def statistic(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        parts = list(samples)
        if fixed.size:
            parts.append(np.broadcast_to(fixed, samples[0].shape[:-1] + fixed.shape))
        return iqm(np.concatenate(parts, axis=-1), axis=-1)

    res = stats.bootstrap(
        tuple(resampled),
        statistic,
        confidence_level=confidence,
        n_resamples=n_resamples,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """``(k/n, low, high)``: the fraction and its Wilson score interval (``scipy.stats.binomtest``)."""
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1, got {successes}, {n}")
    ci = stats.binomtest(successes, n).proportion_ci(confidence_level=confidence, method="wilson")
    return successes / n, float(ci.low), float(ci.high)


def aggregate(
    episodes: Sequence[Mapping[str, Any]], keys: Sequence[str] = SCORE_KEYS
) -> dict[str, tuple[float, float, float]]:
    """``(point, low, high)`` of each key over a row's episodes, by its :data:`ESTIMANDS` entry
    (keys not listed there: the IQM).

    IQM: for a row of several training runs (``episode["stratum"]``, e.g. seeds) the evaluation
    episodes (``episode["seed"]``: the tasks) are the strata and the runs are resampled within
    each, as Agarwal et al. do, so the interval reflects run-to-run variation; for a single run,
    a percentile bootstrap over its episodes. A worst case (``max``/``min``) is a single number.
    """
    if not episodes:
        raise ValueError("aggregate needs at least one episode")
    runs = {ep.get("stratum", "0") for ep in episodes}
    by: dict[Any, list[Mapping[str, Any]]] = {}
    for ep in episodes:
        by.setdefault(ep.get("seed", 0) if len(runs) > 1 else 0, []).append(ep)
    out: dict[str, tuple[float, float, float]] = {}
    for k in keys:
        spec = ESTIMANDS.get(k, "iqm")
        how, source = spec if isinstance(spec, tuple) else (spec, k)
        values = [float(e[source]) for e in episodes]
        if how == "iqm":
            out[k] = bootstrap_iqm([[float(e[source]) for e in g] for g in by.values()])
        elif how == "fraction":
            out[k] = wilson_interval(int(sum(v == 1.0 for v in values)), len(values))
        elif how in ("max", "min"):
            v = max(values) if how == "max" else min(values)
            out[k] = (v, v, v)
        else:
            raise ValueError(f"unknown estimand {how!r} for {k!r}")
    return out
