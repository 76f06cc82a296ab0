"""What the single and the vector env share: the engine of their arms, the episode set-up, the
action checks and the one construction of ``info`` from the engine's results."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from ..control.base import NO_KERNEL
from ..engine import Engine, pack_reward
from ..layout import H_MAX, METRICS, OBS, REASONS, STEP, Layout
from ..robot.kinematics import as_real_array
from ..robot.obstacles import CLEARANCE_CAP
from ..tasks.circle import TaskSetup
from .config import EnvConfig
from .spec import INFO_FIELDS, V1_INFO_FIELDS

__all__ = [
    "INFO_FIELDS",
    "V1_INFO_FIELDS",
    "CopyableEnv",
    "EpisodeCore",
    "info_plan",
    "infos",
    "obs_space",
    "scalar_action",
    "vector_actions",
]

_REASON_TABLE = np.array([REASONS[k] for k in sorted(REASONS)], dtype=object)


class _Plan(NamedTuple):
    """How to read one spec's ``info`` keys from a ``STEP`` row."""

    fields: list[tuple[str, Any, type, bool]]  # (key, STEP field, type, is a slice) per key
    floats: tuple[str, ...]  # the keys of scalar float fields, in order ...
    get_floats: Callable[[list[float]], tuple[float, ...]]  # ... and their values from a row
    others: list[tuple[str, Any, type, bool]]  # the int and the wide fields


def _plan(names: Mapping[str, type]) -> _Plan:
    fields = [(k, getattr(STEP, k), typ, isinstance(getattr(STEP, k), slice)) for k, typ in names.items()]
    floats = [(k, f) for k, f, typ, wide in fields if typ is float and not wide]
    getter = operator.itemgetter(*(f for _, f in floats))
    others = [x for x in fields if not (x[2] is float and not x[3])]
    return _Plan(fields, tuple(k for k, _ in floats), getter, others)


#: the :class:`_Plan` of each spec's ``info`` keys, by the id of the keys' mapping (kept alive here)
_INFO: dict[int, tuple[Mapping[str, type], _Plan]] = {}


def _info_plan(names: Mapping[str, type]) -> _Plan:
    hit = _INFO.get(id(names))
    if hit is None or hit[0] is not names:
        hit = _INFO[id(names)] = (names, _plan(names))
    return hit[1]


def infos(out: np.ndarray, names: Mapping[str, type] = INFO_FIELDS) -> dict[str, Any]:
    """The vector env's ``info`` values (arrays over the arms) from the engine's ``STEP`` rows
    (views of ``out``, which the engine allocates afresh at every step; counts as ints)."""
    fields = _info_plan(names).fields
    d: dict[str, Any] = {k: out[:, f].astype(np.int64) if t is int else out[:, f] for k, f, t, _ in fields}
    d["termination"] = _REASON_TABLE[out[:, STEP.status].astype(np.int64)]
    return d


def info_plan(names: Mapping[str, type]) -> _Plan:
    """How :func:`info` reads the keys ``names`` (an env keeps its spec's: one lookup less per step)."""
    return _info_plan(names)


def info(
    row: list[float], names: Mapping[str, type] | _Plan = INFO_FIELDS, array: np.ndarray | None = None
) -> dict[str, Any]:
    """The single env's ``info`` (floats, ints, small arrays) from one ``STEP`` row as a list
    (``names``: the keys, or their :func:`info_plan`; ``array``: the same row as an array that
    nothing writes to again, whose slices then are the small arrays, else copies of ``row``)."""
    plan = names if type(names) is _Plan else _info_plan(names)  # type: ignore[arg-type]
    d: dict[str, Any] = dict(zip(plan.floats, plan.get_floats(row), strict=True))  # floats already
    for k, f, typ, wide in plan.others:
        if wide:
            d[k] = np.array(row[f]) if array is None else array[f]
        else:
            d[k] = typ(row[f])
    d["termination"] = REASONS[int(row[STEP.status])]
    return d


def obs_space(layout: Layout = OBS) -> spaces.Box:
    """The observation space of ``layout`` (:data:`OBS`, ``OBS_V1``, ``OBS_V2``): exact bounds where a
    feature is bounded, else infinite (``q_range`` is ±1 at the limits but passes them on the
    step that ends an episode there)."""
    high = np.full(layout.size, np.inf, dtype=np.float32)  # the preview (m) too: any path
    for f in (OBS.sin_q, OBS.cos_q, OBS.sin_phase, OBS.cos_phase, OBS.h, OBS.n):
        high[f] = 1.0
    low = -high
    low[OBS.h] = 0.0
    if "clearance" in layout.names:  # v2: at most the cap (below 0 only on the step of a contact)
        high[layout.clearance] = CLEARANCE_CAP
    return spaces.Box(low, high, dtype=np.float32)


def scalar_action(action: Any) -> float:
    """The single env's action as a float in [-1, 1]; ``ValueError`` if malformed."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        a = float(action[0])
        if not math.isfinite(a):
            raise ValueError(f"action must be finite, got {action!r}")
    else:
        arr = as_real_array(action, "action")  # real numbers (not complex or objects), finite
        if arr.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        a = float(arr[0])
    return -1.0 if a < -1.0 else (1.0 if a > 1.0 else a)


def vector_actions(actions: Any, n: int) -> np.ndarray:
    """The vector env's actions as ``(n,)`` floats in [-1, 1]; ``ValueError`` if malformed."""
    if type(actions) is np.ndarray and actions.shape == (n, 1) and actions.dtype.kind == "f":
        a = actions.reshape(n).astype(np.float64)
        if not math.isfinite(a.sum()):  # a NaN or an infinity makes the sum non-finite
            raise ValueError(f"actions must be finite, got {actions!r}")
        np.minimum(a, 1.0, out=a)
        return np.maximum(a, -1.0, out=a)
    else:
        a = as_real_array(actions, "actions", (n, 1))  # real numbers (not complex or objects), finite
        if a.shape != (n, 1):
            raise ValueError(f"actions must have shape ({n}, 1), got shape {a.shape}")
        a = a[:, 0]
    return np.minimum(np.maximum(a, -1.0), 1.0)


class CopyableEnv:
    """Pickling and ``copy.deepcopy`` of an env carry its episode (state, random streams, totals;
    the engine's own ``__getstate__`` drops its compiled module) but not its renderer (fonts and
    windows do not pickle): a copy draws with a new one and steps exactly as the original would."""

    _renderer: Any

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


class EpisodeCore:
    """Options, model, controller and engine of ``n`` arms, and their episodes' set-up."""

    def __init__(self, cfg: EnvConfig, n: int) -> None:
        self.cfg = cfg
        #: the env version's spec (observation layout, info keys, task source, success level)
        self.spec = cfg.spec
        self.obs_layout = self.spec.obs
        self.n_obs = self.obs_layout.size
        self.task_seeds = np.full(n, -1, dtype=np.int64)
        self.model = cfg.model()
        self.plant = cfg.plant(self.model)
        self.controller = cfg.make_controller(self.model)
        #: the ``info`` key and :data:`CSTATE` field of the controller's own state, if it has one
        self.state_info: tuple[str, slice] | None = type(self.controller).state_info
        self.engine = Engine(n, cfg.control_dt, cfg.frame_skip, self._backend(), cfg.threads)
        self.s_max = cfg.max_self_motion_speed
        self.reward = pack_reward(
            cfg.reward_manipulability,
            cfg.h_safe_fraction * H_MAX,
            cfg.reward_error,
            cfg.reward_torque,
            cfg.termination_penalty,
            cfg.reward_dynamic_torque,
            cfg.reward_self_motion,
            cfg.max_self_motion_speed,
            cfg.reward_joint_limits,
            cfg.limit_margin,
            cfg.reward_clearance,
            cfg.clearance_margin,
        )
        self.noisy = cfg.obs_noise_q > 0.0 or cfg.obs_noise_qd > 0.0
        #: each arm's noise stds ``(n, 2)`` (rad, rad/s) where set per arm
        #: (:meth:`~redundant_env.envs.vector_env.RedundantPumaVectorEnv.set_noise`), else ``None``
        #: (every arm at the options' ``obs_noise_q``, ``obs_noise_qd``)
        self.noise_std: np.ndarray | None = None
        #: the sensors the observation is measured through (``None``: the exact state)
        self.sensors = cfg.sensors()
        #: the episode's ``min h`` (m²) that success needs (the spec's ``success_min_h_fraction``)
        self.success_h = self.spec.success_min_h_fraction * H_MAX
        #: where the episodes' tasks come from (:mod:`redundant_env.tasks.sources`)
        self.source = self.spec.source(cfg, self.model, self.plant)

    def _backend(self) -> str:
        """The engine's backend: the option's, or numpy for a law the compiled engine has no
        loop for (``ValueError`` if ``backend="numba"`` was asked for such a law)."""
        if self.controller.kernel_mode != NO_KERNEL:
            return self.cfg.backend
        if self.cfg.backend == "numba":
            raise ValueError(
                f"backend='numba' cannot run controller={self.cfg.controller!r}: the compiled engine "
                "has no loop for it; use backend='auto' or 'numpy'"
            )
        return "numpy"

    def reset_options(self, options: object, vector: int | None = None) -> int | list[int] | None:
        """The task seed(s) a reset's ``options`` ask for, all checked before anything changes.

        Single env (``vector=None``): ``{"task_seed": k}`` where the task source has seeds (v1);
        vector env of ``vector`` arms: ``{"task_seeds": [k, ...]}`` (one per arm). ``None`` or
        ``{}``: tasks drawn as usual. A non-dict, an unknown key or a value of the wrong type is a
        ``ValueError`` naming it."""
        if options is None:
            return None
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        key = "task_seed" if vector is None else "task_seeds"
        allowed = (key,) if self.spec.seeded_tasks else ()
        unknown = [k for k in options if k not in allowed]
        if unknown:
            takes = f"the one option is {key!r}" if allowed else "it takes no options"
            raise ValueError(f"options: unknown key(s) {unknown!r} of {self.spec.id}; {takes}")
        value = options.get(key)
        if value is None:
            return None
        if vector is None:
            return self.source.check_seed(value)
        if isinstance(value, np.ndarray):
            value = value.tolist() if value.ndim == 1 else value
        if not isinstance(value, (list, tuple)) or len(value) != vector:
            raise ValueError(
                f"options['task_seeds'] must be a list of {vector} task seeds (one per sub-env), "
                f"got {value!r}"
            )
        return [self.source.check_seed(v, f"options['task_seeds'][{i}]") for i, v in enumerate(value)]

    def place(self, i: int, rng: np.random.Generator, task_seed: int | None = None) -> TaskSetup:
        """Start the episode of arm ``i`` on the next task of the source, drawn from ``rng``
        (``task_seed``: that task, where the source has seeds)."""
        drawn = self.source.draw(rng, task_seed)
        self.task_seeds[i] = drawn.seed
        c, setup = self.cfg, drawn.setup
        self.engine.place(
            i, setup.q_start, setup.qd_start, setup.task, drawn.plant, self.controller,
            c.torque_limit_factor, c.max_tracking_error, self.reward, sensing=self.sensors,
            discs=drawn.discs,
        )  # fmt: skip
        return setup

    def reset_info(self, info_: dict[str, Any], arms: Any = None) -> None:
        """Add ``task_seed`` to a reset's ``info`` where the source has seeds (of ``arms``: an
        index, an index array, or ``None`` for all arms)."""
        if self.spec.seeded_tasks:
            seeds = self.task_seeds if arms is None else self.task_seeds[arms]
            info_["task_seed"] = int(seeds) if np.ndim(seeds) == 0 else seeds.copy()

    def success(self, terminated: np.ndarray) -> np.ndarray:
        """``info["is_success"]`` of every arm, the leaderboards' success so far: not
        ``terminated`` and the episode's ``min h`` at or above :attr:`success_h` (at the end of an
        episode, whether it counts as a success; SB3 logs it as the success rate)."""
        return ~terminated & (self.engine.totals[:, METRICS.h_min] >= self.success_h)

    def arm_success(self, arm: int, terminated: bool) -> bool:
        """:meth:`success` of one arm, as a bool (the single env's ``info["is_success"]``)."""
        return not terminated and bool(self.engine.totals[arm, METRICS.h_min] >= self.success_h)

    def controller_state(self, info_: dict[str, Any], arm: int | None = None) -> None:
        """Add the controller's own state to ``info_``: ``theta_hat`` (the adaptive law's
        estimate of the base parameters, :data:`redundant_env.control.adaptive.BASE_PARAMETERS`) or
        ``error_integral`` (the integral law's ``∫e``, m·s); copies, of ``arm`` or of all arms."""
        if self.state_info is not None:
            key, f = self.state_info
            cs = self.engine.cstate
            info_[key] = cs[arm, f].copy() if arm is not None else cs[:, f].copy()

    def noise(self, rngs: list[np.random.Generator], arms: Any = None) -> np.ndarray | None:
        """Measurement noise ``(n, 6)`` (rad, rad/s) drawn from each arm's generator, or ``None``
        (``arms``: the arms of ``rngs``, where they are not all of them in order)."""
        if not self.noisy:
            return None
        if self.noise_std is not None:  # per-arm levels: both blocks drawn for every arm
            z = np.zeros((len(rngs), 6))
            for i, r in enumerate(rngs):
                r.standard_normal(out=z[i])
            std = self.noise_std if arms is None else self.noise_std[arms]
            z[:, :3] *= std[:, :1]
            z[:, 3:] *= std[:, 1:]
            return z
        nq, nqd = self.cfg.obs_noise_q, self.cfg.obs_noise_qd
        # each arm's standard normals, in the order its generator would give r.normal(0, σ, 3)
        # for the angles then the velocities (normal(0, σ) is σ · standard_normal()), scaled after
        z = np.zeros((len(rngs), 6))
        cols = [c for c, s in ((slice(0, 3), nq), (slice(3, 6), nqd)) if s > 0]
        for i, r in enumerate(rngs):
            for c in cols:
                r.standard_normal(out=z[i, c])
        z[:, :3] *= nq
        z[:, 3:] *= nqd
        return z

    def render(self, renderer, human: bool, fps: int, x_singular: np.ndarray):
        """Draw arm 0 (creating the renderer on first use); returns ``(renderer, frame)``."""
        from .render import ArmRenderer

        if renderer is None:
            renderer = ArmRenderer(human=human, fps=fps)
        e = self.engine
        return renderer, renderer.draw(e.q[0], e.t[0], e.paths[0], x_singular, self.model, H_MAX)
