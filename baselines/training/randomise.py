"""Training for the conditions an agent will meet: domain randomisation and observation stacks.

A :class:`Recipe` says how a robust agent trains on the train split of ``RedundantPuma-v1`` or
``-v2`` (``python -m baselines.training.train --recipe robust``,
``python -m baselines.training.ray_sweep run --recipe robust``):

* **sensing noise** drawn per episode and per arm (:class:`SensingRange`): with probability
  ``p_exact`` the options' own sensing, otherwise Gaussian noise of std ``U(0, q_max)`` rad on the
  joint angles and, independently, ``U(0, qd_max)`` rad/s on the velocities
  (:meth:`~redundant_env.envs.vector_env.RedundantPumaVectorEnv.set_noise`), drawn from a generator
  of the training seed's own (never the test tasks' or the benchmark's draws);
* **perturbed plants under the adaptive controller** on a fixed share of the arms (the options
  ``perturbed=True, controller="adaptive"``: masses and inertias × U(0.9, 1.1), a payload of
  U(0, 1) kg, a new plant per episode), the others nominal under computed torque
  (:class:`MixedVecEnv`, one native vector env per group);
* **a stack of the last ``frames`` observations** as the policy's input, where a recipe asks for
  one (SB3's ``VecFrameStack`` in training; :class:`baselines.policies.SB3Policy` with ``frames``
  rebuilds it for the evaluator from the agent's ``config.json``: ``"observation": {"frames": k}``).
  ``robust`` reads the observation alone: the observation study
  (``python -m baselines.training.obs_study``, ``leaderboards/agents/obs-study.md``) found 4 and 8
  stacked observations worse on held-out train tasks, with and without noise.

The env's observation is left as it is: the stack lives in the agent's wrapper and is saved with
it. The ranges cover the benchmark's noise variants (v1: 0.0005 and 0.002 rad, 0.005 and
0.02 rad/s) and v2's sensing model (about 0.015 rad/s from differentiated encoder counts) inside
them, not at their edge, and keep a quarter of the episodes exact so that nominal skill is not
traded away.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

__all__ = ["RECIPES", "LinearDecay", "MixedVecEnv", "Recipe", "SensingRange", "recipe"]


@dataclass(frozen=True)
class SensingRange:
    """Per-episode sensing noise: exact with probability ``p_exact``, else angle noise of std
    ``U(0, q_max)`` (rad) and velocity noise of std ``U(0, qd_max)`` (rad/s), independently."""

    q_max: float = 0.004
    qd_max: float = 0.04
    p_exact: float = 0.25

    def __post_init__(self) -> None:
        for name, v, hi in (
            ("q_max", self.q_max, 0.1),
            ("qd_max", self.qd_max, 1.0),
            ("p_exact", self.p_exact, 1.0),
        ):
            if not (isinstance(v, (int, float)) and 0.0 <= v <= hi):
                raise ValueError(f"{name} must be a number in [0, {hi}], got {v!r}")

    def draw(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` arms' ``(q_std, qd_std)``."""
        exact = rng.random(n) < self.p_exact
        q = rng.uniform(0.0, self.q_max, n)
        qd = rng.uniform(0.0, self.qd_max, n)
        q[exact] = 0.0
        qd[exact] = 0.0
        return q, qd


@dataclass(frozen=True)
class Recipe:
    """How an agent trains: ``sensing`` (``None``: the options' sensing throughout), the share
    of arms on perturbed plants under the adaptive law (``perturbed_share``, rounded down to
    whole arms), the observation stack (``frames``, 1: none) and whether the training evaluation
    also scores the train tasks under encoder-level noise (``eval_noisy``: the best model is
    then the best mean of the nominal and the noisy IQM, so that selection does not pick a
    checkpoint that only works on exact sensing); ``lr_decay``: the learning rate falls linearly
    from its setting to 0 over the run (:class:`LinearDecay`) instead of staying constant."""

    name: str
    sensing: SensingRange | None = None
    perturbed_share: float = 0.0
    frames: int = 1
    eval_noisy: bool = False
    notes: str = ""
    lr_decay: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.perturbed_share < 1.0:
            raise ValueError(f"perturbed_share must be in [0, 1), got {self.perturbed_share!r}")
        if isinstance(self.frames, bool) or not isinstance(self.frames, int) or not 1 <= self.frames <= 16:
            raise ValueError(f"frames must be an int in [1, 16], got {self.frames!r}")

    def record(self) -> dict[str, Any]:
        """The recipe as plain JSON (a run's ``config.json`` and a trial's key hold it; the
        keys at their defaults that older recipes lacked are left out, so their keys stay)."""
        rec = asdict(self)
        if not self.lr_decay:
            del rec["lr_decay"]
        return rec

    def model_settings(self, settings: dict[str, Any]) -> dict[str, Any]:
        """The SB3 arguments the model is built with: ``settings`` with the learning rate as a
        schedule where the recipe decays it (the config keeps the number)."""
        if not self.lr_decay:
            return settings
        return {**settings, "learning_rate": LinearDecay(float(settings["learning_rate"]))}

    @property
    def min_envs(self) -> int:
        """The fewest arms whose perturbed share is at least one arm (1 without a share)."""
        return int(np.ceil(1.0 / self.perturbed_share - 1e-9)) if self.perturbed_share else 1

    def groups(self, num_envs: int) -> list[tuple[int, dict[str, Any]]]:
        """The arm groups ``[(arms, extra env options), ...]``: nominal first."""
        perturbed = int(self.perturbed_share * num_envs)
        if self.perturbed_share and not perturbed:
            raise ValueError(
                f"num_envs must be >= {self.min_envs} under the recipe "
                f"{self.name!r} (a perturbed share of {self.perturbed_share} of {num_envs} arms is no arm)"
            )
        out: list[tuple[int, dict[str, Any]]] = [(num_envs - perturbed, {})]
        if perturbed:
            out.append((perturbed, {"perturbed": True, "controller": "adaptive"}))
        return out


@dataclass(frozen=True)
class LinearDecay:
    """SB3's learning-rate schedule ``lr · progress_remaining`` (1 at the start, 0 at the end);
    a class, so that a checkpoint pickles it."""

    lr: float

    def __call__(self, progress_remaining: float) -> float:
        return self.lr * progress_remaining


#: The recipes by name: ``plain`` (v1's shipped agents: nominal plants, the env's sensing),
#: ``robust`` (sensing noise and perturbed plants, the observation alone) and the observation
#: study's alternatives, 4 and 8 stacked observations (``python -m baselines.training.obs_study``:
#: at 10⁶ steps on held-out train tasks the stacks scored lower under every sensing condition).
RECIPES: dict[str, Recipe] = {
    r.name: r
    for r in (
        Recipe("plain"),
        Recipe(
            "robust", SensingRange(), 0.25, 1, True, "sensing noise and perturbed plants; one observation"
        ),
        Recipe("robust-4frames", SensingRange(), 0.25, 4, True, "as robust, 4 stacked observations"),
        Recipe("robust-8frames", SensingRange(), 0.25, 8, True, "as robust, 8 stacked observations"),
        Recipe(
            "robust-lrdecay", SensingRange(), 0.25, 1, True, "as robust, the learning rate decayed to 0", True
        ),
    )
}


def recipe(name: str | Recipe | None) -> Recipe:
    """The recipe of ``name`` (``None``: ``plain``); ``ValueError`` naming the known ones."""
    if isinstance(name, Recipe):
        return name
    if name is None:
        return RECIPES["plain"]
    if name not in RECIPES:
        raise ValueError(f"recipe must be one of {sorted(RECIPES)}, got {name!r}")
    return RECIPES[name]


@dataclass
class _Noise:
    """The ``on_reset`` hook of a native vector env: new sensing levels for the arms about to start."""

    sensing: SensingRange
    rng: np.random.Generator
    draws: list[int] = field(default_factory=lambda: [0])

    def __call__(self, vec: Any, arms: np.ndarray) -> None:
        q, qd = self.sensing.draw(self.rng, len(arms))
        vec.set_noise(q, qd, arms)
        self.draws[0] += len(arms)


class MixedVecEnv(VecEnv):
    """Several vector envs as one SB3 ``VecEnv`` (their arms side by side, in order): the
    groups of a :class:`Recipe`, each a native vector env with its own options. Seeding is as
    one env's: ``seed(s)`` gives arm ``i`` of the whole the seed ``s + i``."""

    def __init__(self, envs: Sequence[VecEnv]) -> None:
        if not envs:
            raise ValueError("envs must hold at least one vector env")
        first = envs[0]
        for e in envs[1:]:
            if e.observation_space != first.observation_space or e.action_space != first.action_space:
                raise ValueError("every group must have the same observation and action spaces")
        self.envs = list(envs)
        self._bounds = np.cumsum([0, *(e.num_envs for e in envs)])
        super().__init__(int(self._bounds[-1]), first.observation_space, first.action_space)

    def reset(self) -> VecEnvObs:
        obs = [e.reset() for e in self.envs]
        self.reset_infos = [d for e in self.envs for d in e.reset_infos]
        return np.concatenate(obs)  # type: ignore[arg-type]

    def step_async(self, actions: np.ndarray) -> None:
        for k, e in enumerate(self.envs):
            e.step_async(actions[self._bounds[k] : self._bounds[k + 1]])

    def step_wait(self) -> VecEnvStepReturn:
        parts = [e.step_wait() for e in self.envs]
        self.reset_infos = [d for e in self.envs for d in e.reset_infos]
        obs = np.concatenate([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        return obs, rewards, dones, [d for p in parts for d in p[3]]

    def close(self) -> None:
        for e in self.envs:
            e.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**31 - 1))
        return [s for k, e in enumerate(self.envs) for s in e.seed(seed + int(self._bounds[k]))]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.envs[0], attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"a mixed vector env's groups share their attributes; cannot set {attr_name!r}")

    def env_method(self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kw: Any) -> list[Any]:
        raise AttributeError(f"a mixed vector env has no per-sub-env objects to call {method_name!r} on")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [im for e in self.envs for im in e.get_images()]

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return list(indices)


def make_training_env(
    env_id: str,
    num_envs: int,
    seed: int,
    env_kwargs: Mapping[str, Any],
    chosen: Recipe,
    native: Callable[..., VecEnv],
) -> VecEnv:
    """The recipe's training env on the train split: its arm groups (``native(env_id, arms,
    on_reset=..., **options)`` each), sensing randomisation, ``VecMonitor``, the frame stack;
    seeded ``seed + i`` for arm ``i`` and the randomisation from ``(seed, 1)``."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    rng = np.random.default_rng([int(seed), 1])
    hook = _Noise(chosen.sensing, rng) if chosen.sensing is not None else None
    groups = [
        native(
            env_id, arms, info_keys=("is_success",), on_reset=hook, split="train", **{**env_kwargs, **extra}
        )
        for arms, extra in chosen.groups(num_envs)
    ]
    env: VecEnv = groups[0] if len(groups) == 1 else MixedVecEnv(groups)
    env = VecMonitor(env)
    env.seed(seed)
    if chosen.frames > 1:
        env = VecFrameStack(env, chosen.frames)
    return env
