"""A benchmark as data: what is scored, on which tasks, under which variants.

A :class:`BenchmarkSpec` names the env, the split and the leaderboard's task seeds, the score
and its terms, the reference row of the statistics, and the named :class:`Variant` s (the same
seeds for every row; each variant only adds env options). :data:`V1_BENCHMARK` is
``RedundantPuma-v1``'s; :func:`benchmark` finds one by id or env id. A result file records the
benchmark's ``id`` and ``version`` (:mod:`baselines.scoring.results`): a result scored under
another version is refused, since its numbers are not comparable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from redundant_env.envs.spec import V1, V2
from redundant_env.tasks import suite_v2
from redundant_env.tasks.suite import SPLITS

__all__ = ["BENCHMARKS", "V1_BENCHMARK", "V2_BENCHMARK", "BenchmarkSpec", "Variant", "benchmark"]


@dataclass(frozen=True)
class Variant:
    """A named change of the benchmark's conditions.

    Attributes:
        name: the column's key (``nominal``, ``noise-q``, …).
        title: what it changes, for the table's header note.
        env_kwargs: env options added to the nominal ones (and to a policy's own).
    """

    name: str
    title: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BenchmarkSpec:
    """One benchmark.

    Attributes:
        id: the benchmark's id (result files name it).
        version: bumped whenever a score under it stops being comparable with the last version's.
        env_id: the Gymnasium id every row runs on.
        split: the task split of the leaderboard (``"test"``).
        task_sets: the leaderboard's task seeds, in named disjoint sets (the ranking must agree on
            each).
        score: the per-episode score (the episode's return).
        terms: the per-episode means of the score's terms that the table reports.
        reference: the row that the statistics compare every other row with.
        variants: the variants by name; ``nominal`` first.
    """

    id: str
    version: int
    env_id: str
    split: str
    task_sets: dict[str, tuple[int, ...]]
    score: str = "return"
    terms: tuple[str, ...] = ()
    reference: str = "analytic-gradient"
    variants: dict[str, Variant] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if "nominal" not in self.variants:
            raise ValueError(f"benchmark {self.id}: the variants must include 'nominal'")
        seeds = [s for v in self.task_sets.values() for s in v]
        if len(seeds) != len(set(seeds)):
            raise ValueError(f"benchmark {self.id}: the task sets must be disjoint")

    @property
    def seeds(self) -> list[int]:
        """Every task seed of the leaderboard, the sets in order."""
        return [s for v in self.task_sets.values() for s in v]

    def variant(self, name: str) -> Variant:
        """The variant ``name``; ``ValueError`` naming the known ones."""
        if name not in self.variants:
            raise ValueError(f"unknown variant {name!r} of {self.id}; known: {', '.join(self.variants)}")
        return self.variants[name]

    def key(self) -> dict[str, Any]:
        """What a result file records of the benchmark."""
        return {"id": self.id, "version": self.version, "env_id": self.env_id, "split": self.split}


_TEST0 = SPLITS["test"][0]

#: ``RedundantPuma-v1``'s benchmark: 60 test tasks in two sets of 30, the return as the score.
#: The variants: encoder-level sensing noise on the angles and on the velocities, each at two
#: levels; the perturbed plant (masses and inertias × U(0.9, 1.1), payload U(0, 1) kg) under
#: the Slotine–Li adaptive controller; the same paths run 1.5 times faster; episodes twice as
#: long (their returns are sums over twice the steps: compare rows within the column).
V1_BENCHMARK = BenchmarkSpec(
    id="redundant-puma-v1",
    version=1,
    env_id=V1.id,
    split="test",
    task_sets={"A": tuple(range(_TEST0, _TEST0 + 30)), "B": tuple(range(_TEST0 + 30, _TEST0 + 60))},
    terms=("min_h_frac", "mean_h_frac", "rms_error_mm", "tau_dyn_sq", "effort", "limit"),
    variants={
        v.name: v
        for v in (
            Variant("nominal", "the nominal plant, exact sensing"),
            Variant("noise-q-low", "joint-angle noise σ = 0.0005 rad", {"obs_noise_q": 0.0005}),
            Variant("noise-q", "joint-angle noise σ = 0.002 rad (encoder level)", {"obs_noise_q": 0.002}),
            Variant("noise-qd-low", "joint-velocity noise σ = 0.005 rad/s", {"obs_noise_qd": 0.005}),
            Variant(
                "noise-qd", "joint-velocity noise σ = 0.02 rad/s (encoder level)", {"obs_noise_qd": 0.02}
            ),
            Variant(
                "perturbed-adaptive",
                "perturbed plant under the adaptive controller",
                {"perturbed": True, "controller": "adaptive"},
            ),
            Variant(
                "faster-paths",
                "every path run 1.5 times faster (tool speed up to 0.9 m/s)",
                {"path_speed": 1.5},
            ),
            Variant(
                "longer-episodes",
                "episodes of 24 s (2,400 steps) instead of 12 s: a return over twice as many steps",
                {"max_episode_steps": 2400},
            ),
        )
    },
)

_TEST2 = suite_v2.SPLITS["test"][0]

#: ``RedundantPuma-v2``'s benchmark: 60 test tasks in two sets of 30, the return as the score,
#: every row under the env's real sensing. The variants: the exact state (v1's sensing), and
#: the perturbed plant under the adaptive controller.
V2_BENCHMARK = BenchmarkSpec(
    id="redundant-puma-v2",
    version=1,
    env_id=V2.id,
    split="test",
    task_sets={"A": tuple(range(_TEST2, _TEST2 + 30)), "B": tuple(range(_TEST2 + 30, _TEST2 + 60))},
    terms=("min_h_frac", "mean_h_frac", "rms_error_mm", "tau_dyn_sq", "effort", "limit"),
    reference="multi-criterion",
    variants={
        v.name: v
        for v in (
            Variant("nominal", "the nominal plant, real sensing (the env's default)"),
            Variant(
                "exact-sensing",
                "the exact state in the observation (v1's sensing)",
                {"encoder_counts": float("inf"), "velocity_cutoff_hz": float("inf"), "sensor_latency": 0},
            ),
            Variant(
                "perturbed-adaptive",
                "perturbed plant under the adaptive controller",
                {"perturbed": True, "controller": "adaptive"},
            ),
        )
    },
)

#: Every benchmark by id.
BENCHMARKS: dict[str, BenchmarkSpec] = {b.id: b for b in (V1_BENCHMARK, V2_BENCHMARK)}


def benchmark(name: str) -> BenchmarkSpec:
    """The benchmark of id or env id ``name``; ``ValueError`` naming the known ones."""
    for b in BENCHMARKS.values():
        if name in (b.id, b.env_id):
            return b
    known = ", ".join(f"{b.id} ({b.env_id})" for b in BENCHMARKS.values())
    raise ValueError(f"no benchmark {name!r}; known: {known}")
