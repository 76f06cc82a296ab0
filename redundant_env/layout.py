"""Constants and data layouts of the simulator, by name: light (numpy and the kinematics only).

Policies and analysis code import this module, not the env: it needs neither Gymnasium nor
numba. Every packed row the engine passes between Python and its compiled kernel, and the env's
observation, is a :class:`Layout` defined once here; code reads fields by name::

    from redundant_env.layout import H_MAX, OBS
    h = obs[:, OBS.h] * H_MAX          # manipulability, m²
    n = obs[:, OBS.n]                  # unit null-space direction (a slice of 3)

A field of size 1 is an ``int`` index, a larger one a ``slice``; :meth:`Layout.start` gives the
first index of any field (the compiled kernel uses those as compile-time constants).

Defaults that must agree in several places (the env's options, the baselines' settings, the
demo) are the constants at the end of this module.
"""

from __future__ import annotations

import enum
from collections.abc import Iterator, Sequence
from typing import Any

from .robot.kinematics import max_manipulability
from .robot.obstacles import MAX_DISCS
from .tuned import TUNED

__all__ = [
    "ADAPT",
    "ADAPTATION_GAIN",
    "ADAPTIVE_KD",
    "ADAPTIVE_LAMBDA",
    "ANALYTIC_ALPHA",
    "CSTATE",
    "CTRL",
    "DLS_LAMBDA_MAX",
    "DLS_THRESHOLD",
    "H_MAX",
    "INTEGRAL_GAIN",
    "INTEGRAL_LIMIT",
    "MAX_SELF_MOTION_SPEED",
    "METRICS",
    "METRIC_MAXES",
    "METRIC_SUMS",
    "N_BASE",
    "OBS",
    "OBSTACLES",
    "OBS_V1",
    "OBS_V2",
    "PARAMS",
    "PATH",
    "PATH_HARMONICS",
    "PAYLOAD_BOUND",
    "PREVIEW_DT",
    "PREVIEW_STEPS",
    "REASONS",
    "REWARD",
    "REWARD_TERMS",
    "REWARD_TERMS_V1",
    "SENSE",
    "SENSOR",
    "STEP",
    "ControlMode",
    "Layout",
    "Status",
    "indices",
]


class Layout:
    """Named fields of a flat float64 row: ``layout.name`` is an index (size 1) or a slice.

    Args:
        title: what the row is (for messages).
        fields: ``(name, size)`` pairs in row order.
        units: optional unit of each field (docs only).
        docs: optional meaning of each field (docs only).
    """

    def __init__(
        self,
        title: str,
        fields: Sequence[tuple[str, int]],
        units: dict[str, str] | None = None,
        docs: dict[str, str] | None = None,
    ) -> None:
        self.title = title
        self.fields: tuple[tuple[str, int], ...] = tuple(fields)
        self.units = dict(units or {})
        self.docs = dict(docs or {})
        self._start: dict[str, int] = {}
        pos = 0
        for name, size in self.fields:
            if size < 1 or name in self._start or name.startswith("_") or hasattr(Layout, name):
                raise ValueError(f"{title}: bad field {name!r} of size {size}")
            self._start[name] = pos
            object.__setattr__(self, name, pos if size == 1 else slice(pos, pos + size))
            pos += size
        self.size = pos

    def __setattr__(self, name: str, value: object) -> None:
        if "_start" in self.__dict__ and name in self._start:
            raise AttributeError(f"{self.title}: field {name!r} is read-only")
        object.__setattr__(self, name, value)

    def __getattr__(self, name: str) -> Any:  # only for names that are not fields
        if name.startswith("__") or "_start" not in self.__dict__:
            raise AttributeError(name)
        raise AttributeError(f"{self.title} has no field {name!r}; fields: {', '.join(self.names)}")

    def markdown(self) -> str:
        """The layout as a Markdown table: index (range), field name, meaning, unit."""
        rows = ["| index | field | meaning | unit |", "|---|---|---|---|"]
        for name, size in self.fields:
            i = self._start[name]
            idx = f"{i}" if size == 1 else f"{i}–{i + size - 1}"
            rows.append(f"| {idx} | `{name}` | {self.docs.get(name, '')} | {self.units.get(name, '')} |")
        return "\n".join(rows)

    def start(self, name: str) -> int:
        """The first index of field ``name``."""
        return self._start[name]

    def width(self, name: str) -> int:
        """The number of slots of field ``name``."""
        return dict(self.fields)[name]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.fields)

    def __iter__(self) -> Iterator[tuple[str, int | slice]]:
        for name, _ in self.fields:
            yield name, getattr(self, name)

    def __len__(self) -> int:
        return self.size

    def __repr__(self) -> str:
        return f"Layout({self.title!r}, size={self.size}, fields={list(self.names)})"


# ------------------------------------------------------------------------------ status
class Status(enum.IntEnum):
    """Why an arm stopped; the engine checks in this order within a control step."""

    OK = 0  #: running (or completed)
    TORQUE = 1  #: a commanded torque beyond ``torque_factor`` times its limit
    TRACKING = 2  #: a tracking error beyond ``max_error``
    NONFINITE = 3  #: a non-finite command or state
    JOINT_LIMIT = 4  #: a joint outside the plant's limits
    CONTACT = 5  #: a link touching an obstacle (clearance <= 0; ``RedundantPuma-v2``'s obstacle variant)

    @property
    def reason(self) -> str:
        """The name used in ``info["termination"]`` and in records ("" while running)."""
        return REASONS[self]


#: ``info["termination"]`` text of each status.
REASONS: dict[int, str] = {0: "", 1: "torque", 2: "tracking", 3: "non-finite", 4: "joint limit", 5: "contact"}


# ------------------------------------------------------------------------------ engine rows
#: The robot (plant or model) as the kernel reads it: geometry (m), the lumped inertia constants
#: of ``docs/dynamics.md`` (``J``, ``p``, ``r``: kg·m²; ``w``: kg·m, 3 × 2), reflected motor
#: inertia (kg·m²), viscous friction (N·m·s/rad), gravity (m/s²) and torque limits (N·m).
PARAMS = Layout(
    "robot parameters",
    [
        ("a2", 1), ("a3", 1), ("d4", 1), ("d6", 1), ("J", 3), ("p", 3), ("r", 3), ("w", 6),
        ("motor", 3), ("friction", 3), ("gravity", 1), ("torque_limit", 3),
    ],
)  # fmt: skip

#: The controller and the termination rules of one arm: gains ``kp`` (s⁻²), ``kv``, ``kn``
#: (s⁻¹), damped least squares ``λ²_max`` (m²) below ``h_t`` (m²), saturation (1/0), the torque
#: factor and tracking error (m) that end an episode, the joint limits (rad; ±inf: none), the
#: law (``mode``: :class:`ControlMode`), the integral gain ``ki`` (s⁻³) and the bound of each
#: axis's error integral ``i_max`` (m·s), the adaptive law's ``Λ`` and ``k_D`` (s⁻¹), and
#: J-PARSE's ``γ²`` (0: off) and feedback gain ``K`` (:mod:`redundant_env.control.jparse`).
CTRL = Layout(
    "controller",
    [
        ("kp", 1), ("kv", 1), ("kn", 1), ("dls_lambda_sq", 1), ("dls_threshold", 1), ("saturate", 1),
        ("torque_factor", 1), ("max_error", 1), ("q_lo", 3), ("q_hi", 3),
        ("mode", 1), ("ki", 1), ("i_max", 1), ("lam", 1), ("kd", 1), ("jparse_gamma_sq", 1),
        ("jparse_gain", 1),
    ],
)  # fmt: skip


class ControlMode(enum.IntEnum):
    """The torque law of an arm (``CTRL.mode``)."""

    COMPUTED_TORQUE = 0  #: computed torque, pseudo-inverse or damped least squares (paper eqs. 6a-6c)
    INTEGRAL = 1  #: computed torque with an integral term on the task error
    ADAPTIVE = 2  #: Slotine–Li adaptive computed torque


#: Base parameters of the planar dynamics (:mod:`redundant_env.control.adaptive`).
N_BASE = 11
#: The controller's own state of one arm, reset each episode: the task-error integral
#: ``∫e`` (m·s, integral law), the base-parameter estimate ``θ̂`` and the filtered self-motion
#: ``s_f`` of the reference velocity (rad/s; adaptive law).
CSTATE = Layout(
    "controller state",
    [("integral", 2), ("theta", N_BASE), ("s_ref", 1)],
    units={"integral": "m·s", "s_ref": "rad/s"},
)
#: The adaptive law's box and gains of one arm: ``θ_lo``, ``θ_hi`` and the diagonal of ``Γ``.
ADAPT = Layout("adaptation", [("lo", N_BASE), ("hi", N_BASE), ("gamma", N_BASE)])

#: An arm's sensing (:class:`redundant_env.robot.sensors.Encoders`): on (1/0), the encoder
#: resolution (rad; 0: none), the velocity filter's gain per control step and the latency
#: (control steps).
SENSE = Layout("sensing", [("on", 1), ("resolution", 1), ("alpha", 1), ("latency", 1)])
#: The sensors' state of one arm, kept across engine calls: the last counts (rad), the filtered
#: velocity (rad/s) and the measurement the observation is computed at (``q``, ``q̇``, its time s).
SENSOR = Layout(
    "sensor state",
    [("count", 3), ("v", 3), ("q_meas", 3), ("v_meas", 3), ("t_meas", 1)],
    units={"count": "rad", "v": "rad/s", "q_meas": "rad", "v_meas": "rad/s", "t_meas": "s"},
)

#: An arm's obstacles (:mod:`redundant_env.robot.obstacles`): :data:`MAX_DISCS` discs
#: ``(x, z, ρ)`` (m) in the arm's plane, an absent one with ``ρ = 0``.
OBSTACLES = Layout("obstacles", [("discs", 3 * MAX_DISCS)], units={"discs": "m"})

#: Harmonics of the desired path's Fourier series (see :mod:`redundant_env.engine.paths`).
PATH_HARMONICS = 3
#: A desired path ``x_d(t) = c + Σ_k (a_k cos kθ + b_k sin kθ)``, ``θ = phase0 + ω t``: the
#: centre ``c`` (m), the rate ``ω`` (rad/s), ``phase0`` (rad) and per harmonic ``a_k``, ``b_k``
#: (2 each, m).
PATH = Layout(
    "desired path",
    [("center", 2), ("omega", 1), ("phase0", 1)]
    + [(f"{ab}{k}", 2) for k in range(1, PATH_HARMONICS + 1) for ab in ("a", "b")],
)

#: Reward weights: ``w_h``, ``h_safe`` (m²), ``w_e`` (per mm RMS), ``w_tau``, the termination
#: penalty, and the terms ``RedundantPuma-v0`` leaves at zero: ``w_dyn`` (torque beyond gravity
#: compensation), ``w_s`` (self-motion effort ``(s / s_max)²``, ``s_max`` in rad/s), ``w_lim``
#: (joint-limit nearness, a barrier that starts at ``lim_start`` of each half-range) and
#: ``w_clear`` (the clearance barrier of the obstacles, from ``clear_start`` m).
REWARD = Layout(
    "reward",
    [
        ("w_h", 1), ("h_safe", 1), ("w_e", 1), ("w_tau", 1), ("penalty", 1),
        ("w_dyn", 1), ("w_s", 1), ("s_max", 1), ("w_lim", 1), ("lim_start", 1),
        ("w_clear", 1), ("clear_start", 1),
    ],
)  # fmt: skip

#: Sums over the control steps of one engine call (the kernel's accumulators); an episode's
#: totals are the same row summed over its calls (maxima and minima kept).
METRICS = Layout(
    "metric sums",
    [
        ("abs_tau", 3), ("tau_norm_sq", 1), ("tau_cmd_peak", 3), ("saturated_steps", 1),
        ("abs_e", 2), ("e_sq", 1), ("e_max", 1), ("h_min", 1), ("steps", 1),
        ("tau_dyn_sq", 1), ("limit", 1), ("effort", 1), ("clearance", 1),
    ],
)  # fmt: skip

#: How each metric combines over control steps, engine calls and an episode.
METRIC_SUMS = (
    "abs_tau", "tau_norm_sq", "saturated_steps", "abs_e", "e_sq", "steps", "tau_dyn_sq", "limit", "effort",
    "clearance",
)  # fmt: skip
METRIC_MAXES = ("tau_cmd_peak", "e_max")


def indices(layout: Layout, names: Sequence[str]) -> tuple[int, ...]:
    """Every slot index of the fields ``names`` of ``layout``."""
    return tuple(layout.start(n) + k for n in names for k in range(layout.width(n)))


#: What one engine call reports per arm: the means over its control steps (SI units), the
#: reward, the last control step's signed torques, tool point, target and h, and the means of
#: the v1 score's terms: ``tau_dyn_sq`` (``Σ_j ((τ_j − g_j(q)) / τmax_j)² / 3``, the torque
#: beyond the plant's gravity load), ``limit`` (the joint-limit barrier, mean over the joints)
#: and ``effort`` (``(s / s_max)²``), ``clearance`` (the clearance barrier of the obstacles,
#: :func:`redundant_env.robot.obstacles.clearance_barrier`, mean over the control steps; 0
#: without obstacles), then the reward's weighted terms (:data:`REWARD_TERMS`).
STEP = Layout(
    "step result",
    [
        ("tau_mean_abs", 3), ("tau_cmd_peak", 3), ("tau_norm_sq", 1), ("saturated_steps", 1),
        ("e_mean_abs", 2), ("e_sq_mean", 1), ("e_max", 1), ("h_min", 1), ("control_steps", 1),
        ("reward", 1), ("status", 1), ("t", 1), ("self_motion", 1),
        ("tau", 3), ("tau_cmd", 3), ("x", 2), ("x_d", 2), ("h", 1),
        ("tau_dyn_sq", 1), ("limit", 1), ("effort", 1), ("clearance", 1),
    ]
    + [(name, 1) for name in ("reward_manipulability", "reward_error", "reward_torque", "reward_termination",
                              "reward_dynamic_torque", "reward_self_motion", "reward_joint_limits",
                              "reward_clearance")],
)  # fmt: skip
#: The reward's weighted terms (the :data:`STEP` fields, and ``info`` keys, of those names): the
#: reward is their sum, in this order. Each is its weight times its term, with the sign it adds
#: with: ``w_h min(h_min / h_safe, 1)``, ``−w_e RMS|e| / 1 mm``, ``−w_τ mean Σ(τ/τmax)²/3``,
#: ``−penalty · ended``, ``−w_dyn mean Σ((τ − g)/τmax)²/3``, ``−w_s (s / s_max)²``,
#: ``−w_lim mean barrier``, ``−w_clear mean clearance barrier``.
REWARD_TERMS: tuple[str, ...] = tuple(STEP.names[STEP.names.index("reward_manipulability") :])
#: The terms of ``RedundantPuma-v0`` and ``-v1`` (all but the clearance's, which they do not have).
REWARD_TERMS_V1: tuple[str, ...] = REWARD_TERMS[:-1]

#: The observation of ``RedundantPuma-v0``, in its documented units (mm for errors, ``h`` and
#: ``n·∇h`` over :data:`H_MAX`).
OBS = Layout(
    "observation",
    [
        ("sin_q", 3), ("cos_q", 3), ("qd", 3), ("e", 2), ("e_dot", 2), ("sin_phase", 1),
        ("cos_phase", 1), ("h", 1), ("n", 3), ("n_grad_h", 1), ("n_qd", 1),
    ],
    units={"qd": "rad/s", "e": "mm", "e_dot": "mm/s", "n_grad_h": "1/rad", "n_qd": "rad/s"},
    docs={
        "sin_q": "sin θ2, sin θ3, sin θ5",
        "cos_q": "cos θ2, cos θ3, cos θ5",
        "qd": "joint velocities `q̇`",
        "e": "tracking error `x_d − x` (x, z)",
        "e_dot": "tracking-error rate `ẋ_d − ẋ`",
        "sin_phase": "sin of the path angle `θ(t)` (the task phase)",
        "cos_phase": "cos of the path angle `θ(t)`",
        "h": "manipulability `h / h_max`",
        "n": "unit null-space direction `n = (r1 × r2) / h`",
        "n_grad_h": "`(n · ∇h) / h_max`",
        "n_qd": "null-space speed `nᵀ q̇`",
    },
)  # fmt: skip

#: The observation of ``RedundantPuma-v1``: every field of :data:`OBS` at the same index and
#: in the same units, then each joint's position in its range.
OBS_V1 = Layout(
    "observation (v1)",
    [*OBS.fields, ("q_range", 3)],
    units=OBS.units,
    docs={
        **OBS.docs,
        "q_range": "`(q_j − mid_j) / half_j`: −1 and +1 at the joint's limits (0 for a joint without limits)",
    },
)

#: The path preview of ``RedundantPuma-v2``'s observation: this many points of the desired path,
#: :data:`PREVIEW_DT` s apart (0.1 … 0.5 s ahead).
PREVIEW_STEPS = 5
PREVIEW_DT = 0.1
#: The observation of ``RedundantPuma-v2``: every field of :data:`OBS_V1` at the same index and
#: in the same units, then the path preview and the obstacles (the clearance, its gradient
#: along ``n`` and the discs; the cap, 0 and zeros where there are none). The engine computes
#: this row for every version; a version's observation is its first ``obs.size`` fields.
OBS_V2 = Layout(
    "observation (v2)",
    [
        *OBS_V1.fields, ("preview", 2 * PREVIEW_STEPS), ("clearance", 1), ("n_grad_clearance", 1),
        ("discs", 3 * MAX_DISCS),
    ],
    units={**OBS_V1.units, "preview": "m", "clearance": "m", "n_grad_clearance": "m/rad", "discs": "m"},
    docs={
        **OBS_V1.docs,
        "preview": "the desired tool point `x_d(t + k·0.1 s)`, k = 1 … 5, as (x, z) pairs from the shoulder",
        "clearance": "the links' clearance `c` from the nearest disc, capped at 0.3 m (0.3: none nearer)",
        "n_grad_clearance": "`n · ∇c`: the clearance gained per rad of self-motion (0 at the cap)",
        "discs": "the obstacle discs `(x, z, ρ)`, two of them (zeros: no disc)",
    },
)  # fmt: skip

# ------------------------------------------------------------------------------ constants
#: Workspace maximum of ``h`` for the PUMA geometry, m² (the observation's scale).
H_MAX: float = float(max_manipulability()[0])
#: Null-space speed of action 1 (rad/s), the env's default ``max_self_motion_speed``.
MAX_SELF_MOTION_SPEED = 8.0
#: α of the analytic gradient (rad/s per m²/rad of n·∇h), the best primary score of the sweep
#: in ``leaderboards/sweeps.md`` (``python -m baselines.tuning.sweep``, :mod:`redundant_env.tuned`); the
#: demo's default too.
ANALYTIC_ALPHA = TUNED["sweep"]["alpha"]
#: λ_max (m) and h_t (m²) of damped least squares, the best of the same sweep.
DLS_LAMBDA_MAX = TUNED["sweep"]["lambda_max"]
DLS_THRESHOLD = TUNED["sweep"]["threshold"]
#: The integral law's ``K_i`` (s⁻³) and anti-windup bound (m·s), and the adaptive law's ``γ``
#: (1/J): the best of ``python -m baselines.tuning.control_sweep`` (``leaderboards/control-sweep.md``).
INTEGRAL_GAIN = TUNED["control_sweep"]["ki"]
INTEGRAL_LIMIT = TUNED["control_sweep"]["integral_limit"]
ADAPTATION_GAIN = TUNED["control_sweep"]["adaptation_gain"]
#: The adaptive law's ``Λ`` and ``k_D`` (s⁻¹): the error dynamics ``(s + Λ)(s + k_D)`` equal
#: those of computed torque with ``Kp = Λ k_D = 400 s⁻²`` and ``Kv = Λ + k_D = 40 s⁻¹``.
ADAPTIVE_LAMBDA = 20.0
ADAPTIVE_KD = 20.0
#: The largest unknown payload the adaptive law's estimate may assume, kg.
PAYLOAD_BOUND = 2.0
