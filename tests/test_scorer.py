"""The one scorer: policies side by side in one vector env give each policy's own episodes, a
failing policy fails alone, and the shipped agents' fast deterministic forward is ``predict``."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.policies import AnalyticGradientPolicy, CallablePolicy, RandomPolicy
from baselines.scoring.scorer import rollout, rollout_many, score_rows
from baselines.scoring.v1_scoring import agent_rows

SEEDS = [1_000_000, 1_000_001, 1_000_017]


class _Late:
    """Raises on its 40th call (mid-episode)."""

    name = "late"
    env_kwargs: dict = {}

    def __init__(self) -> None:
        self.calls = 0

    def reset(self, seed: int | None = None) -> None:
        self.calls = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        self.calls += 1
        if self.calls == 40:
            raise RuntimeError("late failure")
        return np.zeros((obs.shape[0], 1))


@pytest.mark.parametrize("noise", [{}, {"obs_noise_qd": 0.02}])
def test_policies_side_by_side_score_as_alone(noise):
    ppo = agent_rows()["ppo"][0][1]
    policies = [AnalyticGradientPolicy(alpha=300.0), RandomPolicy(), _Late(), ppo]
    together = rollout_many(policies, SEEDS, **noise)
    assert isinstance(together[2], RuntimeError) and "late failure" in str(together[2])
    for k in (0, 1, 3):
        assert together[k] == rollout(policies[k], SEEDS, **noise), policies[k].name


def test_score_rows_groups_by_env_options_and_fails_a_row_alone():
    nan = CallablePolicy(lambda obs: np.full((obs.shape[0], 1), np.nan), "nan")
    runs = {
        "ag": [(None, AnalyticGradientPolicy(alpha=300.0))],
        "nan": [(None, nan)],
        "dls": [(None, CallablePolicy(lambda o: np.zeros((o.shape[0], 1)), "dls", {"controller": "dls"}))],
    }
    sets, failed, times = score_rows(runs, {"A": SEEDS[:2], "B": SEEDS[2:]})
    assert set(failed) == {"nan"} and "non-finite" in failed["nan"]
    assert set(sets["A"]) == set(sets["B"]) == {"ag", "dls"} and set(times) == {"ag", "dls"}
    assert [e["task_seed"] for e in sets["A"]["ag"] + sets["B"]["ag"]] == SEEDS
    assert sets["A"]["dls"] == rollout(runs["dls"][0][1], SEEDS[:2])


def test_the_fast_deterministic_forward_is_predict():
    rng = np.random.default_rng(3)
    for algo, runs in agent_rows().items():
        for seed, p in runs:
            obs = (3.0 * rng.standard_normal((30, p.model.observation_space.shape[0]))).astype(np.float32)
            assert p._forward is not None, algo
            want, _ = p.model.predict(obs, deterministic=True)
            assert np.array_equal(p.act(obs), want.reshape(30, 1).astype(np.float32)), (algo, seed)
