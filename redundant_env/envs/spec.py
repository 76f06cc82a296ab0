"""Env versions as specs: what makes ``RedundantPuma-v0``, ``-v1`` and ``-v2`` different.

One :class:`EnvSpec` per version holds its id and episode length, its task source, its
observation layout, its ``info`` keys, the options only it has and its defaults where they
differ (the reward's terms and weights among them), and its success level. The env classes
(:mod:`redundant_env.envs.env`, :mod:`redundant_env.envs.vector_env`) read everything
version-specific from their spec; a new version is a new spec in :data:`SPECS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..layout import OBS, OBS_V1, OBS_V2, REWARD_TERMS, REWARD_TERMS_V1, STEP, Layout
from ..robot.params import PumaParams
from ..tasks.sources import PaperCircle, RandomCircles, SuiteTasks, TaskSource
from ..tasks.suite import JOINT_LIMITS as SUITE_JOINT_LIMITS
from ..tasks.suite_table import V2_SUITE

#: the options of an env (:class:`redundant_env.envs.config.EnvConfig`, which is built on the
#: specs: typed here by what a task source reads of it)
EnvConfig = Any

__all__ = ["INFO_FIELDS", "SPECS", "V0", "V1", "V1_INFO_FIELDS", "V2", "V2_INFO_FIELDS", "EnvSpec", "spec"]

#: ``info`` keys, each the :data:`~redundant_env.layout.STEP` field of the same name, and its
#: type (plus ``termination``, the reason's text, and ``is_success``); among them the reward's
#: weighted terms (:data:`~redundant_env.layout.REWARD_TERMS_V1`, as Reacher-v5's ``reward_dist``
#: and ``reward_ctrl``): the step's reward is their sum.
INFO_FIELDS: dict[str, type] = {
    "tau_mean_abs": float,
    "tau_cmd_peak": float,
    "tau_norm_sq": float,
    "saturated_steps": int,
    "e_mean_abs": float,
    "e_sq_mean": float,
    "e_max": float,
    "h_min": float,
    "control_steps": int,
    "self_motion": float,
    "t": float,
    **dict.fromkeys(REWARD_TERMS_V1, float),
}
#: v1's ``info`` keys: v0's and the means of the score's terms over the step.
V1_INFO_FIELDS: dict[str, type] = {**INFO_FIELDS, "tau_dyn_sq": float, "limit": float, "effort": float}
#: v2's: v1's, the mean clearance barrier and its weighted term (0 without obstacles).
V2_INFO_FIELDS: dict[str, type] = {**V1_INFO_FIELDS, "clearance": float, "reward_clearance": float}
assert all(hasattr(STEP, k) for k in V2_INFO_FIELDS)
assert set(REWARD_TERMS) - set(REWARD_TERMS_V1) == {"reward_clearance"}


@dataclass(frozen=True)
class EnvSpec:
    """One env version.

    Attributes:
        version: the number in the id.
        id: the Gymnasium id.
        max_episode_steps: agent steps per episode (the time limit).
        obs: the observation's layout (:mod:`redundant_env.layout`).
        info_fields: the ``info`` keys of a step and their types.
        only: the options no other version has.
        defaults: this version's defaults where they differ from :class:`EnvConfig`'s.
        success_min_h_fraction: ``info["is_success"]`` needs the episode's ``min h`` at or
            above this fraction of ``h_max`` (0: no bound on ``h``).
        source: the task source of a configuration: ``(config, model, plant) -> TaskSource``.
        seeded_tasks: whether its tasks have seeds (the reset option ``task_seed``, vector env
            ``task_seeds``, and ``info["task_seed"]``).
        entry_point, vector_entry_point: the classes ``gym.make`` / ``gym.make_vec`` build.
        reward_threshold: the Gymnasium spec's ``reward_threshold`` (``None``: none).
    """

    version: int
    id: str
    max_episode_steps: int
    obs: Layout
    info_fields: Mapping[str, type]
    only: tuple[str, ...]
    defaults: Mapping[str, object]
    success_min_h_fraction: float
    source: Callable[[EnvConfig, PumaParams, PumaParams], TaskSource]
    seeded_tasks: bool
    entry_point: str
    vector_entry_point: str
    reward_threshold: float | None = None
    #: keywords of :func:`gymnasium.register` beyond these (none by default)
    register_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def env_class(self) -> type:
        """The single env's class (:attr:`entry_point`, imported)."""
        module, _, name = self.entry_point.partition(":")
        return getattr(importlib.import_module(module), name)

    def register(self) -> None:
        """Register this version with Gymnasium."""
        from gymnasium.envs.registration import register

        register(
            id=self.id,
            entry_point=self.entry_point,
            vector_entry_point=self.vector_entry_point,
            max_episode_steps=self.max_episode_steps,
            reward_threshold=self.reward_threshold,
            **self.register_kwargs,
        )


def _v0_source(cfg: EnvConfig, model: PumaParams, plant: PumaParams) -> TaskSource:
    """v0's ``task`` option: the paper's circle, or a random circle each episode."""
    if cfg.task == "default":
        return PaperCircle(cfg.task_config(), model, plant, cfg.backend)
    return RandomCircles(cfg.control_dt, cfg.task == "random-mismatch", model, plant, cfg.backend)


def _v1_source(cfg: EnvConfig, model: PumaParams, plant: PumaParams) -> TaskSource:
    """v1's suite: a seed of the ``split``, the plant perturbed with ``perturbed``, the paths run
    ``path_speed`` times faster."""
    return SuiteTasks(cfg.split, cfg.perturbed, model, plant, cfg.backend, cfg.path_speed)


#: ``RedundantPuma-v0``: the paper's task (``redundant_env.envs.env``).
V0 = EnvSpec(
    version=0,
    id="RedundantPuma-v0",
    max_episode_steps=400,
    obs=OBS,
    info_fields=INFO_FIELDS,
    only=("task", "radius", "period", "start_phase", "tangent_angle", "gap", "direction", "offset"),
    defaults={},
    success_min_h_fraction=0.0,
    source=_v0_source,
    seeded_tasks=False,
    entry_point="redundant_env.envs.env:RedundantPumaEnv",
    vector_entry_point="redundant_env.envs.vector_env:RedundantPumaVectorEnv",
    # "solved": the lap completed with min h above h_safe on nearly every step (env docstring)
    reward_threshold=390.0,
)

#: ``RedundantPuma-v1``: the benchmark suite (``redundant_env.envs.env_v1``). Its defaults: the
#: joint ranges of the suite, manipulability counted up to ``h_max`` (no saturation), the torque
#: term beyond gravity compensation in place of the full torque, and unit weights on the
#: self-motion effort and the joint limits.
V1 = EnvSpec(
    version=1,
    id="RedundantPuma-v1",
    max_episode_steps=1200,
    obs=OBS_V1,
    info_fields=V1_INFO_FIELDS,
    only=(
        "split",
        "perturbed",
        "reward_dynamic_torque",
        "reward_self_motion",
        "reward_joint_limits",
        "limit_margin",
        "path_speed",
    ),
    defaults={
        "joint_limits": SUITE_JOINT_LIMITS,
        "h_safe_fraction": 1.0,
        "reward_torque": 0.0,
        "reward_dynamic_torque": 1.0,
        "reward_self_motion": 1.0,
        "reward_joint_limits": 1.0,
    },
    success_min_h_fraction=0.05,
    source=_v1_source,
    seeded_tasks=True,
    entry_point="redundant_env.envs.env_v1:RedundantPumaV1Env",
    vector_entry_point="redundant_env.envs.env_v1:RedundantPumaV1VectorEnv",
)


def _v2_source(cfg: EnvConfig, model: PumaParams, plant: PumaParams) -> TaskSource:
    """v2's suite (:mod:`redundant_env.tasks.suite_v2`), as v1's; with ``obstacles``, the
    suite's obstacle tasks (:mod:`redundant_env.tasks.obstacles`)."""
    return SuiteTasks(
        cfg.split, cfg.perturbed, model, plant, cfg.backend, cfg.path_speed, V2_SUITE, cfg.obstacles
    )


#: ``RedundantPuma-v2``: the branch suite with real sensing (``redundant_env.envs.env_v2``): v1's
#: options and defaults, the sensing options, on by default (:mod:`redundant_env.robot.sensors`),
#: the path preview and the obstacle fields in the observation, and the obstacle variant
#: (``obstacles=True``: discs, contact, the clearance barrier weighted 1).
V2 = EnvSpec(
    version=2,
    id="RedundantPuma-v2",
    max_episode_steps=1200,
    obs=OBS_V2,
    info_fields=V2_INFO_FIELDS,
    only=(
        *V1.only,
        "encoder_counts",
        "velocity_cutoff_hz",
        "sensor_latency",
        "obstacles",
        "reward_clearance",
        "clearance_margin",
    ),
    defaults={
        **V1.defaults,
        "encoder_counts": 2.0**16,
        "velocity_cutoff_hz": 50.0,
        "sensor_latency": 2,
        "reward_clearance": 1.0,
    },
    success_min_h_fraction=0.05,
    source=_v2_source,
    seeded_tasks=True,
    entry_point="redundant_env.envs.env_v2:RedundantPumaV2Env",
    vector_entry_point="redundant_env.envs.env_v2:RedundantPumaV2VectorEnv",
)

#: The env versions by number.
SPECS: dict[int, EnvSpec] = {s.version: s for s in (V0, V1, V2)}


def spec(version: object) -> EnvSpec:
    """The spec of ``version`` (its number or its Gymnasium id); ``ValueError`` naming the
    known ones otherwise."""
    by_id = {s.id: s for s in SPECS.values()}
    if isinstance(version, str) and version in by_id:
        return by_id[version]
    if isinstance(version, int) and not isinstance(version, bool) and version in SPECS:
        return SPECS[version]
    raise ValueError(f"version must be one of {list(SPECS)} or {list(by_id)}, got {version!r}")
