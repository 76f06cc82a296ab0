"""Score any policy on a benchmark, from Python: the notebook API.

    >>> from baselines.scoring.score import score
    >>> result = score(lambda obs: 0.0 * obs[:, :1], name="still", tasks=2)
    >>> result.summary["episodes"], result.seeds
    (2, [1000000, 1000001])

:func:`score` runs one episode on each task of the benchmark (by default all of its leaderboard's
task seeds) in one vector env, under a named variant, and returns a :class:`Score`: the
per-episode records and the row's summary (IQM of the returns with its bootstrap CI, success,
the means of the score's terms, and, against a ``reference`` score, the probability of
improvement). :func:`baselines.scoring.results.write_result` turns it into a result file that
the leaderboard renders beside the shipped rows.

What is a policy: anything :func:`as_policy` accepts —

* a :class:`redundant_env.policy.Policy` (``reset(seed)``, ``act(obs) -> action``, batched);
* a stable-baselines3 model or policy (anything with SB3's ``predict``), played
  deterministically;
* a plain callable ``obs (B, n) -> actions (B, 1)`` in [-1, 1];
* a mapping ``{training seed: policy}``: an agent trained with several seeds, one row whose
  episodes are tagged with their seed (the statistics resample seeds, then tasks).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..policies import CallablePolicy, Policy, SB3Policy
from .spec import V1_BENCHMARK, BenchmarkSpec, benchmark
from .v1_scoring import ceiling_for, rollout, summarize_row

__all__ = ["Score", "as_policy", "score"]


def as_policy(obj: Any, name: str | None = None) -> Policy:
    """``obj`` as a :class:`Policy` (see the module's list); ``TypeError`` for anything else."""
    if isinstance(obj, Policy):
        if name is not None:
            obj.name = name
        return obj
    if hasattr(obj, "predict"):
        return SB3Policy(obj, name or type(obj).__name__)
    if callable(obj):
        return CallablePolicy(obj, str(name or getattr(obj, "__name__", "policy")))
    raise TypeError(
        f"a policy must be a redundant_env.policy.Policy, an SB3 model or policy (with predict), or a "
        f"callable obs -> action; got {type(obj).__name__}"
    )


@dataclass
class Score:
    """A row scored on a benchmark.

    Attributes:
        benchmark: the benchmark's spec.
        row: the row's name.
        variant: the variant's name.
        seeds: the task seeds, in order.
        episodes: one record per episode (per training seed and task for an agent row):
            ``task_seed``, ``return``, ``terminated``, ``termination``, ``success``, the score's
            terms (``min_h_frac``, ``mean_h_frac``, ``rms_error_mm``, …), ``steps`` and, for an
            agent row, ``train_seed``.
        summary: :func:`~baselines.scoring.v1_scoring.summarize_row` of the episodes.
        env_kwargs: the env options the row ran with (the variant's and the policy's).
        settings: what the caller says the row is (free-form; recorded in its result file).
    """

    benchmark: BenchmarkSpec
    row: str
    variant: str
    seeds: list[int]
    episodes: list[dict[str, Any]]
    summary: dict[str, Any]
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def train_seeds(self) -> list[int] | None:
        """The training seeds of an agent row (``None`` for a single policy)."""
        seeds = sorted({e["train_seed"] for e in self.episodes if e.get("train_seed") is not None})
        return seeds or None


def _check_seeds(spec: BenchmarkSpec, seeds: Sequence[int] | None, tasks: int | None) -> list[int]:
    out = spec.seeds if seeds is None else [int(s) for s in seeds]
    if tasks is not None:
        if not 1 <= tasks <= len(out):
            raise ValueError(f"tasks must be in [1, {len(out)}], got {tasks!r}")
        out = out[:tasks]
    if not out:
        raise ValueError("seeds must name at least one task")
    return out


def score(
    policy: Any,
    env: str | BenchmarkSpec = V1_BENCHMARK,
    *,
    variant: str = "nominal",
    seeds: Sequence[int] | None = None,
    tasks: int | None = None,
    split: str | None = None,
    name: str | None = None,
    reference: Score | list[dict[str, Any]] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    settings: Mapping[str, Any] | None = None,
) -> Score:
    """Score ``policy`` on the benchmark ``env`` (its spec, id or env id).

    Args:
        policy: what :func:`as_policy` accepts, or ``{training seed: policy}``.
        env: the benchmark (default ``RedundantPuma-v1``'s).
        variant: the variant's name (:attr:`BenchmarkSpec.variants`).
        seeds: the task seeds (default: the leaderboard's, every set).
        tasks: only the first ``tasks`` of them (a quick look).
        split: the task split (default: the benchmark's; ``"train"`` for tuning).
        name: the row's name (default: the policy's).
        reference: the reference row's score or episodes on the same tasks, for the probability
            of improvement (``None``: none).
        env_kwargs: more env options (after the variant's and the policy's own).
        settings: recorded in the result file as the row's settings.
    """
    spec = env if isinstance(env, BenchmarkSpec) else benchmark(env)
    var = spec.variant(variant)
    task_seeds = _check_seeds(spec, seeds, tasks)
    agents: list[tuple[int | None, Policy]]
    if isinstance(policy, Mapping):
        if not policy:
            raise ValueError("an agent row needs at least one training seed's policy")
        agents = [(int(s), as_policy(p, name)) for s, p in sorted(policy.items())]
    else:
        agents = [(None, as_policy(policy, name))]
    row = name or agents[0][1].name
    kwargs = {**var.env_kwargs, **dict(env_kwargs or {})}
    episodes: list[dict[str, Any]] = []
    for train_seed, p in agents:
        eps = rollout(p, task_seeds, split=split or spec.split, env_id=spec.env_id, **kwargs)
        episodes += [e if train_seed is None else {**e, "train_seed": train_seed} for e in eps]
    ref = reference.episodes if isinstance(reference, Score) else reference
    top = ceiling_for(kwargs) if spec.env_id == V1_BENCHMARK.env_id else None
    summary = summarize_row(episodes, ref, top)
    ran_with = {**getattr(agents[0][1], "env_kwargs", {}), **kwargs}
    return Score(spec, row, variant, task_seeds, episodes, summary, ran_with, dict(settings or {}))
