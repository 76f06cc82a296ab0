"""What the single and the vector env share: the engine of their arms, the episode set-up, the
action checks and the one construction of ``info`` from the engine's results."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces

from ..engine import Engine, pack_reward
from ..layout import CSTATE, H_MAX, METRICS, OBS, OBS_V1, REASONS, STEP, SUCCESS_MIN_H_FRACTION, Layout
from ..robot.kinematics import as_real_array
from ..robot.params import PumaParams
from ..tasks.circle import TaskConfig, TaskSetup, make_task
from ..tasks.suite import SPLITS, perturbed_plant
from ..tasks.suite_table import task_setup
from .config import EnvConfig

__all__ = [
    "INFO_FIELDS",
    "V1_INFO_FIELDS",
    "CopyableEnv",
    "EpisodeCore",
    "infos",
    "obs_space",
    "sample_variant",
    "scalar_action",
    "vector_actions",
]

#: ``info`` keys, the :data:`~redundant_env.layout.STEP` field each reads, and its type (plus
#: ``termination``, the reason's text).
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
}
#: v1's ``info`` keys: v0's and the means of the score's terms over the step.
V1_INFO_FIELDS: dict[str, type] = {**INFO_FIELDS, "tau_dyn_sq": float, "limit": float, "effort": float}
_REASON_TABLE = np.array([REASONS[k] for k in sorted(REASONS)], dtype=object)


def _fields(names: dict[str, type]) -> list[tuple[str, Any, type]]:
    return [(k, getattr(STEP, k), typ) for k, typ in names.items()]


_INFO = {id(INFO_FIELDS): _fields(INFO_FIELDS), id(V1_INFO_FIELDS): _fields(V1_INFO_FIELDS)}


def infos(out: np.ndarray, names: dict[str, type] = INFO_FIELDS) -> dict[str, Any]:
    """The vector env's ``info`` values (arrays over the arms) from the engine's ``STEP`` rows
    (views of ``out``, which the engine allocates afresh at every step; counts as ints)."""
    d: dict[str, Any] = {
        k: out[:, f].astype(np.int64) if typ is int else out[:, f] for k, f, typ in _INFO[id(names)]
    }
    d["termination"] = _REASON_TABLE[out[:, STEP.status].astype(np.int64)]
    return d


def info(row: list[float], names: dict[str, type] = INFO_FIELDS) -> dict[str, Any]:
    """The single env's ``info`` (floats, ints, small arrays) from one ``STEP`` row as a list."""
    d: dict[str, Any] = {}
    for k, f, typ in _INFO[id(names)]:
        d[k] = np.array(row[f]) if isinstance(f, slice) else typ(row[f])
    d["termination"] = REASONS[int(row[STEP.status])]
    return d


def obs_space(layout: Layout = OBS) -> spaces.Box:
    """The observation space of ``layout`` (:data:`OBS` or :data:`OBS_V1`): exact bounds where a
    feature is bounded, else infinite (``q_range`` is ±1 at the limits but passes them on the
    step that ends an episode there)."""
    high = np.full(layout.size, np.inf, dtype=np.float32)
    for f in (OBS.sin_q, OBS.cos_q, OBS.sin_phase, OBS.cos_phase, OBS.h, OBS.n):
        high[f] = 1.0
    low = -high
    low[OBS.h] = 0.0
    return spaces.Box(low, high, dtype=np.float32)


def sample_variant(
    rng: np.random.Generator, cfg: EnvConfig, model: PumaParams, mismatch: bool
) -> tuple[TaskConfig, PumaParams]:
    """A held-out variant: another circle near the singular family (and a perturbed plant).

    Tangent point at polar angle U(-0.6, 0.6) rad; radius U(0.06, 0.12) m; period U(3, 4) s
    (one lap fits the 400-step episode); start phase U(π/3, 2π/3); either direction; offset
    ±U(0.005, 0.02) rad; gap U(0, 0.5) mm (h at the tangent point below 6 % of h_max). With
    ``mismatch``, the plant's body masses and inertias are scaled by U(0.9, 1.1) and it carries
    an unknown payload U(0, 1) kg; the controller keeps the nominal model either way.
    """
    u = rng.uniform
    period = u(3.0, 4.0)
    omega = 2 * math.pi / period
    tc = TaskConfig(
        radius=u(0.06, 0.12),
        period=period,
        t_tangent=u(math.pi / 3, 2 * math.pi / 3) / omega,
        direction=1 if rng.random() < 0.5 else -1,
        offset=(1 if rng.random() < 0.5 else -1) * u(0.005, 0.02),
        q1_singular=-u(-0.6, 0.6),
        gap=u(0.0, 0.0005),
        dt=cfg.control_dt,
        duration=period,
    )
    if not mismatch:
        return tc, cfg.plant(model)
    f = u(0.9, 1.1, size=3)
    plant = cfg.plant(
        replace(
            model,
            masses=tuple(np.array(model.masses) * f),
            inertias=tuple(np.array(model.inertias) * f),
            payload=model.payload + u(0.0, 1.0),
        )
    )
    return tc, plant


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
        self.version = cfg.version
        self.obs_layout = OBS_V1 if cfg.version == 1 else OBS
        self.n_obs = self.obs_layout.size
        self.task_seeds = np.full(n, -1, dtype=np.int64)
        self.model = cfg.model()
        self.plant = cfg.plant(self.model)
        self.controller = cfg.make_controller(self.model)
        #: the ``info`` key and :data:`CSTATE` field of the controller's own state, if it has one
        self.state_info: tuple[str, slice] | None = {
            "pid": ("error_integral", CSTATE.integral),
            "adaptive": ("theta_hat", CSTATE.theta),
        }.get(cfg.controller)
        self.engine = Engine(n, cfg.control_dt, cfg.frame_skip, cfg.backend, cfg.threads)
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
        )
        self.noisy = cfg.obs_noise_q > 0.0 or cfg.obs_noise_qd > 0.0
        #: the episode's ``min h`` (m²) that success needs (:data:`SUCCESS_MIN_H_FRACTION`)
        self.success_h = SUCCESS_MIN_H_FRACTION[cfg.version] * H_MAX
        self.default_setup: TaskSetup | None = None
        if cfg.version == 0 and cfg.task == "default":
            self.default_setup = make_task(cfg.task_config(), self.model, cfg.backend)
            self._check_limits(self.default_setup, self.plant)

    @staticmethod
    def _check_limits(setup: TaskSetup, plant: PumaParams) -> None:
        if plant.joint_limits is None:
            return
        lims = np.array(plant.joint_limits)
        q = setup.q_start
        if np.any((q < lims[:, 0]) | (q > lims[:, 1])):
            raise ValueError(
                f"joint_limits: the task's start q = {np.round(q, 3).tolist()} rad lies outside "
                f"{np.round(lims, 3).tolist()}; the interior singular family needs |θ5| ≈ 177°, "
                "beyond the real PUMA's ±100° (the paper ignores joint limits)"
            )

    def draw_seed(self, rng: np.random.Generator, task_seed: int | None = None) -> int:
        """A v1 task seed of the split: ``task_seed`` (checked) or one drawn from ``rng``."""
        if task_seed is None:
            lo, hi = SPLITS[self.cfg.split]
            return int(lo + rng.integers(hi - lo))
        return self.check_task_seed(task_seed)

    def check_task_seed(self, task_seed: object, name: str = "task_seed") -> int:
        """``task_seed`` as an int of the split's range; ``ValueError`` naming ``name`` if not."""
        lo, hi = SPLITS[self.cfg.split]
        if (
            isinstance(task_seed, (bool, np.bool_))
            or not isinstance(task_seed, (int, np.integer))
            or not lo <= task_seed < hi
        ):
            raise ValueError(
                f"{name} must be an int in [{lo}, {hi}) for split={self.cfg.split!r}, got {task_seed!r}"
            )
        return int(task_seed)

    def reset_options(self, options: object, vector: int | None = None) -> int | list[int] | None:
        """The task seed(s) a reset's ``options`` ask for, all checked before anything changes.

        Single env (``vector=None``): ``{"task_seed": k}`` on v1; vector env of ``vector`` arms:
        ``{"task_seeds": [k, ...]}`` (one per arm). ``None`` or ``{}``: tasks drawn as usual. A
        non-dict, an unknown key or a value of the wrong type is a ``ValueError`` naming it."""
        if options is None:
            return None
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        key = "task_seed" if vector is None else "task_seeds"
        allowed = (key,) if self.version == 1 else ()
        unknown = [k for k in options if k not in allowed]
        if unknown:
            takes = f"the one option is {key!r}" if allowed else "it takes no options"
            raise ValueError(f"options: unknown key(s) {unknown!r} of RedundantPuma-v{self.version}; {takes}")
        value = options.get(key)
        if value is None:
            return None
        if vector is None:
            return self.check_task_seed(value)
        if isinstance(value, np.ndarray):
            value = value.tolist() if value.ndim == 1 else value
        if not isinstance(value, (list, tuple)) or len(value) != vector:
            raise ValueError(
                f"options['task_seeds'] must be a list of {vector} task seeds (one per sub-env), "
                f"got {value!r}"
            )
        return [self.check_task_seed(v, f"options['task_seeds'][{i}]") for i, v in enumerate(value)]

    def place(self, i: int, rng: np.random.Generator, task_seed: int | None = None) -> TaskSetup:
        """Start the episode of arm ``i`` (samples the task in the random suites; v1: the task of
        ``task_seed``, or of a seed of the split drawn from ``rng``)."""
        if self.version == 1:
            seed = self.draw_seed(rng, task_seed)
            task, setup = task_setup(seed, self.cfg.perturbed, self.model, self.cfg.backend)
            plant = perturbed_plant(task, self.plant)
            self.task_seeds[i] = seed
        elif self.default_setup is not None:
            setup, plant = self.default_setup, self.plant
        else:
            tc, plant = sample_variant(rng, self.cfg, self.model, self.cfg.task == "random-mismatch")
            setup = make_task(tc, self.model, self.cfg.backend)
            self._check_limits(setup, plant)
        c = self.cfg
        self.engine.place(
            i, setup.q_start, setup.qd_start, setup.task, plant, self.controller,
            c.torque_limit_factor, c.max_tracking_error, self.reward,
        )  # fmt: skip
        return setup

    def success(self, terminated: np.ndarray) -> np.ndarray:
        """``info["is_success"]`` of every arm, the leaderboards' success so far: not
        ``terminated`` and the episode's ``min h`` at or above :attr:`success_h` (at the end of an
        episode, whether it counts as a success; SB3 logs it as the success rate)."""
        return ~terminated & (self.engine.totals[:, METRICS.h_min] >= self.success_h)

    def controller_state(self, info_: dict[str, Any], arm: int | None = None) -> None:
        """Add the controller's own state to ``info_``: ``theta_hat`` (the adaptive law's
        estimate of the base parameters, :data:`redundant_env.control.adaptive.BASE_PARAMETERS`) or
        ``error_integral`` (the integral law's ``∫e``, m·s); copies, of ``arm`` or of all arms."""
        if self.state_info is not None:
            key, f = self.state_info
            cs = self.engine.cstate
            info_[key] = cs[arm, f].copy() if arm is not None else cs[:, f].copy()

    def noise(self, rngs: list[np.random.Generator]) -> np.ndarray | None:
        """Measurement noise ``(n, 6)`` (rad, rad/s) drawn from each arm's generator, or ``None``."""
        if not self.noisy:
            return None
        nq, nqd = self.cfg.obs_noise_q, self.cfg.obs_noise_qd
        return np.stack(
            [
                np.concatenate(
                    [
                        r.normal(0.0, nq, 3) if nq > 0 else np.zeros(3),
                        r.normal(0.0, nqd, 3) if nqd > 0 else np.zeros(3),
                    ]
                )
                for r in rngs
            ]
        )

    def render(self, renderer, human: bool, fps: int, x_singular: np.ndarray):
        """Draw arm 0 (creating the renderer on first use); returns ``(renderer, frame)``."""
        from .render import ArmRenderer

        if renderer is None:
            renderer = ArmRenderer(human=human, fps=fps)
        e = self.engine
        return renderer, renderer.draw(e.q[0], e.t[0], e.paths[0], x_singular, self.model, H_MAX)
