"""The off-policy learners' replay buffer, in numpy: SB3's ``ReplayBuffer`` semantics
(``stable_baselines3/common/buffers.py``) for the jax trainer's SAC (:mod:`baselines.training.jax_sac`)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["ReplayBuffer"]


class ReplayBuffer:
    """SB3's ``ReplayBuffer`` in numpy: ``buffer_size // n_envs`` slots of ``n_envs`` arms, the
    oldest overwritten; ``done`` stored with its time-limit mask (``handle_timeout_termination``)."""

    def __init__(self, size: int, n: int, obs_dim: int, act_dim: int, rng: np.random.Generator) -> None:
        self.size, self.n, self.rng = max(size // n, 1), n, rng
        self.obs = np.zeros((self.size, n, obs_dim), np.float32)
        self.next_obs = np.zeros_like(self.obs)
        self.actions = np.zeros((self.size, n, act_dim), np.float32)
        self.rewards = np.zeros((self.size, n), np.float32)
        self.dones = np.zeros((self.size, n), np.float32)
        self.pos, self.full = 0, False

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        actions: np.ndarray,
        rewards: Any,
        dones: np.ndarray,
        timeouts: np.ndarray,
    ) -> None:
        i = self.pos
        self.obs[i], self.next_obs[i], self.actions[i], self.rewards[i] = obs, next_obs, actions, rewards
        self.dones[i] = dones * (1.0 - timeouts)
        self.pos = (i + 1) % self.size
        self.full = self.full or self.pos == 0

    def sample(self, batch: int) -> dict[str, np.ndarray]:
        """A minibatch drawn uniformly with replacement (slots, then arms, as SB3 draws them)."""
        rows = self.rng.integers(0, self.size if self.full else self.pos, batch)
        arms = self.rng.integers(0, self.n, batch)
        return {
            "obs": self.obs[rows, arms],
            "actions": self.actions[rows, arms],
            "rewards": self.rewards[rows, arms],
            "next_obs": self.next_obs[rows, arms],
            "dones": self.dones[rows, arms],
        }
