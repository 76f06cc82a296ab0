"""The vector env of ``RedundantPuma-v0``: ``num_envs`` arms stepped together in one engine call
(see :mod:`redundant_env.envs.env` for the spec)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..engine import Engine
from ..layout import STEP
from ..options import Interval
from ..tasks.circle import TaskSetup
from .config import EnvConfig
from .episode import CopyableEnv, EpisodeCore, infos, obs_space, vector_actions
from .option_docs import RANGES
from .spec import V0, EnvSpec

__all__ = ["RedundantPumaVectorEnv"]


class RedundantPumaVectorEnv(CopyableEnv, VectorEnv):
    """``num_envs`` copies of :class:`RedundantPumaEnv` stepped together in one kernel call.

    Autoreset follows Gymnasium's ``NEXT_STEP`` mode (as ``CartPoleVectorEnv``): the step after a
    sub-env ends returns its reset observation with reward 0 and both flags False. Sub-env ``i``
    draws from its own generator (seeded ``seed + i``), so it reproduces a single env seeded the
    same way step for step. Info values are arrays over the sub-envs, each with a ``_key`` mask
    (False where the sub-env was reset in this step).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}
    #: The env version whose options, task and score this class runs (:mod:`~redundant_env.envs.spec`).
    SPEC: EnvSpec = V0

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if max_episode_steps is None:
            max_episode_steps = self.SPEC.max_episode_steps
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or not 1 <= num_envs <= 1_000_000
        ):
            raise ValueError(f"num_envs must be an int in [1, 1e6], got {num_envs!r}")
        if (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.config = EnvConfig.from_kwargs(self.SPEC.version, **kwargs)
        self._core = EpisodeCore(self.config, self.num_envs)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = obs_space(self._core.obs_layout)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.dt = self.config.agent_dt
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self._rngs: list[np.random.Generator] | None = None
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.prev_done = np.zeros(self.num_envs, dtype=bool)
        self._setups: list[TaskSetup | None] = [None] * self.num_envs
        self._renderer = None
        extra = () if self._core.state_info is None else (self._core.state_info[0],)
        self._mask_keys = tuple(
            f"_{k}" for k in (*self.SPEC.info_fields, "termination", "is_success", *extra)
        )

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        from gymnasium.utils import seeding

        # every argument is checked before any state changes: a refused reset changes nothing
        seeds = self._seeds(seed)
        seeds_ = self._core.reset_options(options, self.num_envs)
        assert seeds_ is None or isinstance(seeds_, list)
        if seeds is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        elif self._rngs is None:
            self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._np_random = self._rngs[0]
        for i in range(self.num_envs):
            self._setups[i] = self._core.place(i, self._rngs[i], None if seeds_ is None else seeds_[i])
        self.steps[:] = 0
        self.prev_done[:] = False
        core = self._core
        obs = core.engine.observe(core.noise(self._rngs))[:, : core.n_obs].astype(np.float32)
        info_: dict[str, Any] = {"t": np.zeros(self.num_envs), "_t": np.ones(self.num_envs, dtype=bool)}
        core.reset_info(info_)
        if "task_seed" in info_:
            info_["_task_seed"] = info_["_t"]
        if core.state_info is not None:
            core.controller_state(info_)
            info_[f"_{core.state_info[0]}"] = info_["_t"]
        return obs, info_

    def _seeds(self, seed: object) -> list[int] | None:
        """``seed`` (an int ``s``: ``s + i`` for sub-env ``i``, or one int per sub-env) as a list
        of non-negative ints; ``ValueError`` otherwise."""
        if seed is None:
            return None

        def ok(s: object) -> bool:
            return bool(not isinstance(s, (bool, np.bool_)) and isinstance(s, (int, np.integer)) and s >= 0)

        if ok(seed):
            return [int(seed) + i for i in range(self.num_envs)]  # type: ignore[call-overload]
        if isinstance(seed, np.ndarray) and seed.ndim == 1:
            seed = seed.tolist()
        if isinstance(seed, (list, tuple)) and len(seed) == self.num_envs and all(ok(s) for s in seed):
            return [int(s) for s in seed]
        raise ValueError(
            f"seed must be None, an int >= 0 or a list of {self.num_envs} ints >= 0, got {seed!r}"
        )

    def step(self, actions: Any):
        if self._rngs is None:
            raise ResetNeeded("call reset() before step()")
        core = self._core
        speed = vector_actions(actions, self.num_envs) * core.s_max
        done_before = self.prev_done
        any_done = bool(done_before.any())
        if any_done:
            for i in np.flatnonzero(done_before).tolist():
                self._setups[i] = core.place(i, self._rngs[i])
        run = ~done_before
        out = core.engine.step(speed, run, core.noise(self._rngs))
        obs = core.engine.obs[:, : core.n_obs].astype(np.float32)
        terminated = out[:, STEP.status] != 0.0
        rewards = out[:, STEP.reward].copy()
        self.steps += 1
        if any_done:  # the sub-envs reset in this step report their reset observation only
            self.steps[done_before] = 0
            rewards[done_before] = 0.0
            terminated[done_before] = False
        truncated = self.steps >= self.max_episode_steps  # as TimeLimit: may coincide with terminated
        self.prev_done = terminated | truncated
        info_ = infos(out, self.SPEC.info_fields)
        info_["is_success"] = core.success(terminated)
        core.controller_state(info_)
        run.flags.writeable = False  # one mask, shared by every key
        info_.update(dict.fromkeys(self._mask_keys, run))
        return obs, rewards, terminated, truncated, info_

    def reset_ended(self) -> tuple[np.ndarray, dict[str, Any]]:
        """Start, now, the next episode of every sub-env whose episode ended in the last step
        (the same-step autoreset of stable-baselines3's ``VecEnv``, where Gymnasium's
        ``NEXT_STEP`` mode would wait for the next call). Returns the first observations of the
        new episodes, ``(n_ended, obs_dim)`` in sub-env order, and their reset infos (arrays over
        the ended sub-envs); the next :meth:`step` runs every sub-env as usual. A sub-env draws
        from its own generator exactly as on an autoreset, so the episodes are the same."""
        if self._rngs is None:
            raise ResetNeeded("call reset() before reset_ended()")
        core = self._core
        idx = np.flatnonzero(self.prev_done)
        for i in idx.tolist():
            self._setups[i] = core.place(i, self._rngs[i])
        self.steps[idx] = 0
        self.prev_done[idx] = False
        noise = np.zeros((self.num_envs, 6))
        if core.noisy and idx.size:
            noise[idx] = core.noise([self._rngs[i] for i in idx.tolist()], idx)
        obs = core.engine.observe(noise)[idx, : core.n_obs].astype(np.float32)
        info_: dict[str, Any] = {"t": np.zeros(idx.size)}
        core.reset_info(info_, idx)
        if core.state_info is not None:
            key, f = core.state_info
            info_[key] = core.engine.cstate[idx, f].copy()
        return obs, info_

    def set_noise(self, q_std: Any, qd_std: Any, arms: Any = None) -> None:
        """Set the measurement noise of ``arms`` (an index array; ``None``: every arm) from the
        next observation on: Gaussian, std ``q_std`` (rad) on the angles and ``qd_std`` (rad/s)
        on the velocities, each a number or one per arm of ``arms``, within the options'
        ranges (``obs_noise_q`` in [0, 0.1], ``obs_noise_qd`` in [0, 1]). Domain randomisation
        sets it per episode (:mod:`baselines.training.randomise`); the options' levels hold
        until it is first called. Once called, each arm draws six normals per observation."""
        core = self._core
        idx = np.arange(self.num_envs) if arms is None else np.asarray(arms, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_envs):
            raise ValueError(f"arms must be indices in [0, {self.num_envs}), got {arms!r}")
        levels = [
            _levels(name, v, RANGES[option], idx.shape)
            for name, v, option in (("q_std", q_std, "obs_noise_q"), ("qd_std", qd_std, "obs_noise_qd"))
        ]
        if core.noise_std is None:
            core.noise_std = np.tile([self.config.obs_noise_q, self.config.obs_noise_qd], (self.num_envs, 1))
            core.noisy = True
        core.noise_std[idx, 0], core.noise_std[idx, 1] = levels

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        s = self._setups[0]
        if s is None:
            raise ResetNeeded("call reset() before render(): there is no episode to draw yet")
        self._renderer, frame = self._core.render(
            self._renderer, False, self.metadata["render_fps"], s.x_singular
        )
        return frame

    @property
    def controller(self):
        """The torque law every arm runs (its nominal ``model`` included), as the single env's."""
        return self._core.controller

    @property
    def kernel_threads(self):
        """The compiled step's choice of kernel (:class:`redundant_env.engine.threads.KernelThreads`:
        ``choice``, ``threads``, ``counts``), set by the ``threads`` option."""
        return self._core.engine.kernel_threads

    @property
    def engine(self) -> Engine:
        """The simulation engine of the env's arms (:class:`redundant_env.engine.Engine`): for
        tools that read its rows or step it with an engine-side law (``benchmarks/``). Writing
        its state changes the episode; :meth:`reset` places the arms afresh."""
        return self._core.engine

    @property
    def setups(self) -> list[TaskSetup | None]:
        """Each arm's current episode task (:class:`redundant_env.tasks.TaskSetup`; ``None``
        before the first reset), as the single env's ``setup``: a new list, the same objects."""
        return list(self._setups)

    @property
    def episode_totals(self) -> np.ndarray:
        """A copy of every arm's totals of its episode so far, ``(num_envs, METRICS.size)``
        (:data:`redundant_env.layout.METRICS`; :func:`redundant_env.engine.episode_scores`)."""
        return self._core.engine.totals.copy()

    def close(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _levels(name: str, v: Any, allowed: Interval, shape: tuple[int, ...]) -> np.ndarray:
    """``v`` (a number or one per arm) as floats of ``shape``, each within ``allowed`` (the
    option's range); ``ValueError`` naming ``name`` and the range otherwise."""
    values = [v] * shape[0] if np.ndim(v) == 0 else v
    try:
        out = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        out = np.full(0, np.nan)
    if out.shape != shape:
        raise ValueError(f"{name} must be a number or {shape[0]} numbers in {allowed.text()}, got {v!r}")
    return np.array([allowed.check(name, float(x)) for x in out])
