"""The native vector env inside stable-baselines3: one compiled call for all ``K`` arms.

SB3 trains on its own ``VecEnv`` interface; its ``DummyVecEnv`` steps ``K`` Python env objects
one after the other. :class:`NativeVecEnv` puts the project's Gymnasium vector env
(``gym.make_vec(env_id, num_envs=K)``, one engine call per step) behind that interface::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from baselines.training.sb3_vec import NativeVecEnv

    env = VecMonitor(NativeVecEnv("RedundantPuma-v1", num_envs=64))
    PPO("MlpPolicy", env, seed=0).learn(100_000)

The semantics are SB3's, as ``DummyVecEnv`` of ``K`` single envs has them
(``tests/test_sb3_vec.py`` compares the two, transition by transition):

* **autoreset in the same step**: when sub-env ``i`` ends, the step returns the first
  observation of its next episode, with the last one in ``infos[i]["terminal_observation"]``,
  and ``infos[i]["TimeLimit.truncated"]`` is true when the time limit, not a termination, ended
  it (the Gymnasium vector env's own ``NEXT_STEP`` autoreset would wait a step:
  :meth:`~redundant_env.envs.vector_env.RedundantPumaVectorEnv.reset_ended` starts the episode now);
* **seeding**: :meth:`seed` (or SB3's ``set_random_seed``) sets ``seed + i`` for sub-env ``i``,
  used at the next :meth:`reset`, as ``DummyVecEnv`` seeds its envs; ``reset_infos`` hold the
  reset infos (v1: ``task_seed``);
* **infos**: one dict per sub-env with the env's info values, or, with ``info_keys``, only those
  keys: SB3's algorithms read nothing but ``terminal_observation``, ``TimeLimit.truncated`` and
  ``episode`` (``VecMonitor``'s), and at K = 64 the full dicts cost more than the engine's step
  (``benchmarks/sb3_vec_speed.py`` measures both).

Episode statistics (``infos[i]["episode"]``, SB3's logging) come from wrapping it in
``VecMonitor``, as above.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

import redundant_env  # noqa: F401  (registers the env ids)
from redundant_env.envs.vector_env import RedundantPumaVectorEnv

__all__ = ["NativeVecEnv"]


class NativeVecEnv(VecEnv):
    """SB3 ``VecEnv`` over ``gym.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point",
    **env_kwargs)`` (any option of the env, e.g. ``perturbed=True`` or ``controller="adaptive"``).

    Args:
        env_id: ``"RedundantPuma-v0"`` or ``"RedundantPuma-v1"``.
        num_envs: the number of arms ``K`` (>= 1).
        info_keys: the env's info keys each sub-env's dict carries (``None``: all of them, as
            ``DummyVecEnv``; ``()``: none beyond SB3's own).
        on_reset: called with the vector env and the indices of the sub-envs about to start an
            episode, before they do (domain randomisation, :mod:`baselines.training.randomise`).
        env_kwargs: the env's options (and ``max_episode_steps``).
    """

    def __init__(
        self,
        env_id: str = "RedundantPuma-v1",
        num_envs: int = 1,
        info_keys: Sequence[str] | None = None,
        on_reset: Callable[[RedundantPumaVectorEnv, np.ndarray], None] | None = None,
        **env_kwargs: Any,
    ) -> None:
        if not isinstance(env_id, str) or not env_id.startswith("RedundantPuma-"):
            raise ValueError(f"env_id must be a RedundantPuma env id, got {env_id!r}")
        if info_keys is not None and (
            isinstance(info_keys, str) or not all(isinstance(k, str) for k in info_keys)
        ):
            raise ValueError(f"info_keys must be None or a sequence of info key names, got {info_keys!r}")
        self.info_keys = None if info_keys is None else tuple(info_keys)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # v0's "out of date" notice
            self.venv = gym.make_vec(
                env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs
            )
        self.env_id = env_id
        u = self.venv.unwrapped
        if not isinstance(u, RedundantPumaVectorEnv):
            raise ValueError(f"{env_id} did not make a native vector env (got {type(u).__name__})")
        self._vec: RedundantPumaVectorEnv = u
        self.on_reset = on_reset
        self._actions: np.ndarray | None = None
        self._started = False
        super().__init__(num_envs, u.single_observation_space, u.single_action_space)

    # ------------------------------------------------------------------ the VecEnv interface
    def reset(self) -> VecEnvObs:
        """Reset every sub-env (with the seeds of :meth:`seed`, if set since the last reset)."""
        seeds = (
            None if all(s is None for s in self._seeds) else [0 if s is None else int(s) for s in self._seeds]
        )
        options = None
        if any(self._options):  # per sub-env {"task_seed": k} (v1), as the single env takes it
            for o in self._options:
                extra = sorted(set(o) - {"task_seed"})
                if extra:
                    raise ValueError(f"reset options: unknown key(s) {extra}; the one option is 'task_seed'")
            if not all("task_seed" in o for o in self._options):
                raise ValueError("reset options: every sub-env needs a 'task_seed' (the only option)")
            options = {"task_seeds": [o["task_seed"] for o in self._options]}
        if self.on_reset is not None:
            self.on_reset(self._vec, np.arange(self.num_envs))
        obs, info = self._vec.reset(seed=seeds, options=options)
        self.reset_infos = self._split(info)
        self._reset_seeds()
        self._reset_options()
        self._started = True
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep ``actions`` as given: the vector env checks them (shape ``(num_envs, 1)``, real
        and finite) and refuses, with its own message, what a single env would refuse; no cast
        here drops an imaginary part, turns a string into a number or ``1e300`` into ``inf``."""
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, terminated, truncated, info = self._vec.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos = self._split(info)
        for i, d in enumerate(infos):
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if dones.any():
            ended = np.flatnonzero(dones)
            for i in ended.tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
            if self.on_reset is not None:
                self.on_reset(self._vec, ended)
            first, rinfo = self._vec.reset_ended()
            obs = obs.copy()
            obs[ended] = first
            for k, i in enumerate(ended.tolist()):
                self.reset_infos[i] = {key: _scalar(v[k]) for key, v in rinfo.items()}
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seeds for the next :meth:`reset`: ``seed + i`` for sub-env ``i`` (as ``DummyVecEnv``)."""
        if seed is None:  # as SB3: a fresh seed from the OS entropy
            seed = int(np.random.default_rng().integers(0, 2**31 - 1))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of the vector env (the same for every sub-env)."""
        value = getattr(self._vec, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"the sub-envs of a native vector env share their attributes; cannot set {attr_name!r}"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kw: Any
    ) -> list[Any]:
        raise AttributeError(
            f"a native vector env has no per-sub-env objects to call {method_name!r} on; "
            "use the vector env (NativeVecEnv.venv) itself"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The first sub-env's frame (the vector env draws arm 0), ``None`` for the others."""
        frame = self._vec.render()
        return [frame if i == 0 else None for i in range(self.num_envs)]

    # ------------------------------------------------------------------ helpers
    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return indices

    def _split(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        """The vector env's info (arrays over sub-envs, ``_key`` masks) as one dict per sub-env:
        Python scalars, and rows of the multi-valued fields as arrays (each step's info arrays are
        new, so the rows are never overwritten). Built column by column (``tolist``): at K = 64
        this is a tenth of the cost of converting each value."""
        keys = [k for k in info if not k.startswith("_") and (self.info_keys is None or k in self.info_keys)]
        if not keys:
            return [{} for _ in range(self.num_envs)]
        cols = [info[k].tolist() if np.ndim(info[k]) == 1 else list(np.asarray(info[k])) for k in keys]
        return [dict(zip(keys, vals, strict=True)) for vals in zip(*cols, strict=True)]


def _scalar(v: Any) -> Any:
    """One info value as a Python scalar (or a copied array for array fields)."""
    if isinstance(v, np.ndarray):
        return v.copy()
    if isinstance(v, np.generic):
        return v.item()
    return v
