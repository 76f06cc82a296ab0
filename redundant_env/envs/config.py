"""Validated options of the env versions (shared by the single and the vector envs).
``version`` picks the spec (:mod:`redundant_env.envs.spec`), and the spec the option set: the
options only another version has do not exist (v0's circle options ``task``, ``radius``, … on
v1; v1's suite and score options ``split``, ``perturbed``, … on v0), and the spec's defaults
replace :class:`EnvConfig`'s. The tracking law's own options come from the law registry
(:mod:`redundant_env.control.laws`).

Every keyword of :class:`EnvConfig` is a constructor keyword of
:class:`~redundant_env.envs.env.RedundantPumaEnv` and
:class:`~redundant_env.envs.env.RedundantPumaVectorEnv`; a value out of range raises
:class:`ValueError` naming the keyword and the allowed range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from ..control import laws
from ..control.base import TrackingLaw
from ..engine.threads import check_threads
from ..layout import MAX_SELF_MOTION_SPEED
from ..options import Interval, Option
from ..robot.obstacles import CLEARANCE_START
from ..robot.params import PUMA560_JOINT_LIMITS, PumaParams
from ..robot.sensors import Encoders
from ..tasks.circle import TaskConfig
from .option_docs import BACKENDS, DOCS, FRAME_SKIP, OFFSET_MAX, RANGES, SPLIT_NAMES, TASKS, choices
from .spec import SPECS, EnvSpec, spec

__all__ = [
    "DOCS",
    "RANGES",
    "EnvConfig",
    "Interval",
    "arguments_markdown",
    "option_names",
]


@dataclass(frozen=True)
class EnvConfig:
    """Options of the environment (SI units). See the env pages' argument tables (`docs/envs/`)."""

    task: str = "default"
    radius: float = 0.1
    period: float = 4.0
    start_phase: float = math.pi / 2
    tangent_angle: float = 0.0
    gap: float = 0.0
    direction: int = 1
    offset: float = 0.01
    motor_inertia: bool = True
    joint_limits: bool | Sequence[Sequence[float]] = False
    payload: float = 0.0
    plant_params: PumaParams | None = None
    model_params: PumaParams | None = None
    obs_noise_q: float = 0.0
    obs_noise_qd: float = 0.0
    controller: str = laws.DEFAULT_LAW
    kp: float = 400.0
    kv: float = 40.0
    null_space_gain: float = 20.0
    max_self_motion_speed: float = MAX_SELF_MOTION_SPEED
    control_dt: float = 1e-3
    frame_skip: int = 10
    reward_manipulability: float = 1.0
    h_safe_fraction: float = 0.25
    reward_error: float = 1.0
    reward_torque: float = 1.0
    termination_penalty: float = 50.0
    torque_limit_factor: float = 5.0
    max_tracking_error: float = 0.02
    backend: str = "auto"
    threads: int | str = "auto"
    split: str = "train"
    perturbed: bool = False
    reward_dynamic_torque: float = 0.0
    reward_self_motion: float = 0.0
    reward_joint_limits: float = 0.0
    limit_margin: float = 0.5
    path_speed: float = 1.0
    encoder_counts: float = math.inf
    velocity_cutoff_hz: float = math.inf
    sensor_latency: int = 0
    obstacles: bool = False
    reward_clearance: float = 0.0
    clearance_margin: float = CLEARANCE_START
    version: int = 0
    #: the registered laws' own options (:func:`redundant_env.control.laws.law_options`) as
    #: ``(name, value)`` pairs; read them as attributes (``config.ki``) or by :meth:`option_values`
    law_options: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        spec(self.version)  # ValueError naming the known versions
        if not isinstance(self.split, str) or self.split not in SPLIT_NAMES:
            raise ValueError(f"split must be one of {list(SPLIT_NAMES)}, got {self.split!r}")
        if not isinstance(self.perturbed, (bool, np.bool_)):
            raise ValueError(f"perturbed must be a bool, got {self.perturbed!r}")
        set_(self, "perturbed", bool(self.perturbed))
        if not isinstance(self.obstacles, (bool, np.bool_)):
            raise ValueError(f"obstacles must be a bool, got {self.obstacles!r}")
        set_(self, "obstacles", bool(self.obstacles))
        law = laws.get(self.controller)  # ValueError naming the registered laws
        for name, allowed in (("task", TASKS), ("backend", BACKENDS)):
            v = getattr(self, name)
            if not isinstance(v, str) or v not in allowed:
                raise ValueError(f"{name} must be one of {list(allowed)}, got {v!r}")
        if (
            isinstance(self.direction, bool)
            or not isinstance(self.direction, (int, np.integer))
            or self.direction not in (1, -1)
        ):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        set_(self, "direction", int(self.direction))
        if not isinstance(self.motor_inertia, (bool, np.bool_)):
            raise ValueError(f"motor_inertia must be a bool, got {self.motor_inertia!r}")
        lo, hi = FRAME_SKIP
        if (
            isinstance(self.frame_skip, bool)
            or not isinstance(self.frame_skip, (int, np.integer))
            or not lo <= self.frame_skip <= hi
        ):
            raise ValueError(f"frame_skip must be an int in [{lo}, {hi}], got {self.frame_skip!r}")
        for name, interval in RANGES.items():
            set_(self, name, interval.check(name, getattr(self, name)))
        if (
            isinstance(self.offset, bool)
            or not isinstance(self.offset, (int, float, np.integer, np.floating))
            or not math.isfinite(self.offset)
            or not 0.0 < abs(self.offset) < OFFSET_MAX
        ):
            raise ValueError(
                f"offset must be a number with 0 < |offset| < {OFFSET_MAX:g} rad, got {self.offset!r}"
            )
        set_(self, "offset", float(self.offset))
        lat = self.sensor_latency
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or not 0 <= lat < self.frame_skip:
            raise ValueError(
                f"sensor_latency must be an int in [0, frame_skip = {self.frame_skip}), got {lat!r}"
            )
        set_(self, "sensor_latency", int(lat))
        for name in ("plant_params", "model_params"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, PumaParams):
                raise ValueError(f"{name} must be a PumaParams or None, got {type(v).__name__}")
        set_(self, "joint_limits", self._limits())
        set_(self, "threads", check_threads(self.threads))
        set_(self, "law_options", self._law_options())
        law.check_options(self.option_values())

    def _law_options(self) -> tuple[tuple[str, float], ...]:
        """Every registered law's options, given or default, each checked against its range."""
        declared = laws.law_options()
        given = dict(self.law_options)
        unknown = sorted(set(given) - set(declared))
        if unknown:
            raise ValueError(f"unknown option(s) {unknown}; the tracking laws' options: {sorted(declared)}")
        return tuple((k, opt.check(k, given.get(k, opt.default))) for k, opt in declared.items())

    def __getattr__(self, name: str) -> float:
        """A tracking law's option (``config.ki``) read as an attribute."""
        if not name.startswith("_") and name != "law_options":
            for key, value in self.__dict__.get("law_options", ()):
                if key == name:
                    return value
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def option_values(self) -> dict[str, object]:
        """Every option by name: the fields and the tracking laws' own options."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "law_options"}
        out.update(self.law_options)
        return out

    def _limits(self) -> tuple[tuple[float, float], ...] | bool:
        jl = self.joint_limits
        if isinstance(jl, (bool, np.bool_)):
            return bool(jl)
        try:
            pairs = tuple((float(lo), float(hi)) for lo, hi in jl)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"joint_limits must be a bool or 3 (lo, hi) pairs in rad, got {jl!r}") from exc
        if len(pairs) != 3 or any(not (math.isfinite(a) and math.isfinite(b) and a < b) for a, b in pairs):
            raise ValueError(f"joint_limits must be a bool or 3 finite (lo < hi) pairs in rad, got {jl!r}")
        return pairs

    # ---------------------------------------------------------------- derived objects
    @property
    def spec(self) -> EnvSpec:
        """The env version's spec (:mod:`redundant_env.envs.spec`)."""
        return spec(self.version)

    @property
    def agent_dt(self) -> float:
        """Seconds between agent actions (``frame_skip * control_dt``)."""
        return self.frame_skip * self.control_dt

    def model(self) -> PumaParams:
        """The controller's model of the robot (nominal: no payload)."""
        p = PumaParams() if self.model_params is None else self.model_params
        return replace(p, include_motor_inertia=bool(self.motor_inertia))

    def plant(self, model: PumaParams | None = None) -> PumaParams:
        """The simulated robot: ``plant_params`` (or the model) with the payload and limits."""
        base = (self.model() if model is None else model) if self.plant_params is None else self.plant_params
        limits = self.joint_limits  # a bool or the validated pairs (__post_init__)
        jl = (
            PUMA560_JOINT_LIMITS
            if limits is True
            else (None if limits is False else tuple((float(lo), float(hi)) for lo, hi in limits))
        )
        return replace(
            base,
            include_motor_inertia=bool(self.motor_inertia),
            payload=base.payload + self.payload,
            joint_limits=jl,
        )

    def sensors(self) -> Encoders | None:
        """The sensors the observation is measured through (``None``: the exact state)."""
        if (
            math.isinf(self.encoder_counts)
            and math.isinf(self.velocity_cutoff_hz)
            and self.sensor_latency == 0
        ):
            return None
        return Encoders(self.encoder_counts, self.velocity_cutoff_hz, self.sensor_latency)

    def make_controller(self, model: PumaParams) -> TrackingLaw:
        """The tracking law ``controller`` (:mod:`redundant_env.control.laws`) with these
        options, on the controller's ``model``."""
        return laws.get(self.controller).from_options(model, self.option_values())

    def task_config(self) -> TaskConfig:
        """The :class:`TaskConfig` of the default (non-random) task from these options."""
        omega = 2.0 * math.pi / self.period
        return TaskConfig(
            radius=self.radius,
            period=self.period,
            t_tangent=self.start_phase / omega,
            direction=self.direction,
            offset=self.offset,
            q1_singular=-self.tangent_angle,
            gap=self.gap,
            dt=self.control_dt,
            duration=self.period,
        )

    @classmethod
    def from_kwargs(cls, version: int = 0, **kwargs: object) -> EnvConfig:
        """The options of env version ``version`` from keyword arguments (``TypeError`` for a
        name that version does not have; the spec's defaults replace the class's)."""
        s = spec(version)
        names = set(option_names(version))
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise TypeError(f"unknown option(s) {unknown} of {s.id}; valid: {sorted(names)}")
        merged = {**s.defaults, **kwargs}
        declared = laws.law_options()
        law_options = tuple((k, merged.pop(k)) for k in list(merged) if k in declared)
        return cls(version=version, law_options=law_options, **merged)  # type: ignore[arg-type]


def option_names(version: int = 0) -> list[str]:
    """The keyword arguments of ``RedundantPuma-v{version}``, in table order."""
    own = spec(version).only
    others = {name for s in SPECS.values() for name in s.only if name not in own}
    skip = others | {"version", "law_options"}
    names = [f.name for f in fields(EnvConfig) if f.name not in skip]
    at = names.index("null_space_gain") + 1  # the laws' own options after the shared gains
    return names[:at] + list(laws.law_options()) + names[at:]


def _default_text(name: str, default: object, version: int = 0) -> str:
    v = spec(version).defaults.get(name, default)
    if name == "joint_limits" and isinstance(v, tuple):
        return "`suite.JOINT_LIMITS`"
    if isinstance(v, str):
        return f"`{v!r}`"
    if isinstance(v, float) and v == math.pi / 2:
        return "π/2"
    return f"{v}" if isinstance(v, (bool, int, type(None))) else f"{v:g}"


def _doc_row(name: str, version: int) -> tuple[object, str, str, str]:
    """``(default, range, unit, meaning)`` of the option ``name`` of the docs' table."""
    law_opts = laws.law_options()
    if name in law_opts:
        o: Option = law_opts[name]
        return o.default, o.interval.text(), o.unit, o.meaning
    f = {f.name: f for f in fields(EnvConfig)}[name]
    unit, rng, meaning = DOCS[name]
    if name in RANGES:
        rng = RANGES[name].text()
    if name == "controller":
        rng = choices(tuple(laws.LAWS))
    return f.default, rng, unit, meaning


def arguments_markdown(version: int = 0) -> str:
    """The argument table of the docs (the env pages, from the env docstring): one row per option, with its
    default (from :class:`EnvConfig` or the tracking law's :class:`~redundant_env.options.Option`),
    its range (from :data:`RANGES`, the laws' options and the checks above) and its meaning
    (:data:`DOCS`)."""
    rows = ["| argument | default | range | unit | meaning |", "|---|---|---|---|---|"]
    for name in option_names(version):
        default, rng, unit, meaning = _doc_row(name, version)
        rows.append(f"| `{name}` | {_default_text(name, default, version)} | {rng} | {unit} | {meaning} |")
    return "\n".join(rows)
