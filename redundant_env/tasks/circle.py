"""The circular task of the paper: a circle in the vertical plane passing near a singularity.

Construction (``docs/task.md``), all numbers are :class:`TaskConfig` defaults:

1. ``q0``: the interior singular configuration with the tool folded back on a straight arm
   (shoulder, elbow, wrist collinear, tool pointing back to the shoulder), found numerically from
   the three 2×2 minors with ``q1 = 0``. Its image ``x0 = f(q0)`` lies at radius
   ``a2 + |(a3, d4)| - d6 ≈ 0.8091 m`` on the horizontal through the shoulder. Note
   ``θ5 ≈ 177°``: outside the real PUMA's ±100°; the paper ignores joint limits.
2. The circle: radius 0.1 m, period 4 s, counter-clockwise in the ``x``-``z`` plane, tangent to
   the radius-``|x0|`` circle from the inside at ``x0``, which it reaches at ``t = 1 s``.
3. The start: ``q0 + (0, 0, δ)`` (``δ = 0.01 rad``) is projected back onto ``x0`` by Newton
   steps with ``J⁺``; from there the no-avoidance resolved-rate motion ``q̇ = J⁺ ẋ_d`` is
   integrated backwards (RK4, 1 kHz) to ``t = 0``. The arm starts there with ``q̇ = J⁺ ẋ_d(0)``,
   on the path with zero tracking error; run forward without self-motion it comes back to the
   singular neighbourhood by construction, with self-motion it can stay away.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..engine import resolved_rate
from ..engine.paths import CircleTask, Path
from ..robot.kinematics import (
    find_singular_configuration,
    forward_kinematics,
    jacobian,
    manipulability,
    pseudo_inverse,
)
from ..robot.params import PumaParams

__all__ = [
    "CircleTask",
    "TaskConfig",
    "TaskSetup",
    "folded_tool_singularity",
    "make_task",
    "project_onto",
    "trace_back",
]

Array = NDArray[np.float64]


def folded_tool_singularity(params: PumaParams | None = None, q1: float = 0.0) -> Array:
    """The interior singular configuration: tool folded back on a straight arm, at ``q1``.

    Starts from the closed-form collinearity conditions (forearm vector ``(a3, d4)`` aligned with
    the upper arm: ``q2 = atan2(d4, a3)``; tool pointing back: ``q2 + q3 = -π/2``), perturbed, and
    refines with :func:`~redundant_env.robot.kinematics.find_singular_configuration` so the result is
    what the minors say, not what the geometry argument assumes. ``q3`` is wrapped to (-π, π].
    """
    p = PumaParams() if params is None else params
    g = math.atan2(p.d4, p.a3)
    guess = np.array([q1, g + 0.02, -math.pi / 2 - g - 0.03])
    q = find_singular_configuration(guess, p)
    q[1:] = (q[1:] + math.pi) % (2 * math.pi) - math.pi
    q[1:] = np.where(q[1:] == -math.pi, math.pi, q[1:])
    return q


@dataclass(frozen=True)
class TaskConfig:
    """Numbers of the task construction (``docs/task.md``). Units: m, s, rad.

    Attributes:
        radius: circle radius.
        period: time for one lap.
        t_tangent: time at which the path touches ``x0``.
        direction: +1 counter-clockwise, -1 clockwise (in the ``x``-``z`` plane).
        offset: ``δ`` added to ``θ5`` of ``q0`` before projecting back onto ``x0``.
        q1_singular: ``q1`` of the singular configuration (rotates the whole set-up: the
            tangent point lies at polar angle ``-q1_singular`` seen from the shoulder).
        gap: the circle passes this far (m) inside ``x0`` instead of touching it, ``[0, 0.05)``.
        dt: step of the backward resolved-rate integration.
        duration: default length of a run (one lap).
    """

    radius: float = 0.1
    period: float = 4.0
    t_tangent: float = 1.0
    direction: int = 1
    offset: float = 0.01
    q1_singular: float = 0.0
    gap: float = 0.0
    dt: float = 1e-3
    duration: float = 4.0

    def __post_init__(self) -> None:
        for name, lo in (("radius", 0.0), ("period", 0.0), ("dt", 0.0), ("duration", 0.0)):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > lo):
                raise ValueError(f"{name} must be finite and > {lo}, got {v!r}")
        if not (math.isfinite(self.t_tangent) and self.t_tangent >= 0.0):
            raise ValueError(f"t_tangent must be finite and >= 0 s, got {self.t_tangent!r}")
        if not (math.isfinite(self.offset) and 0.0 < abs(self.offset) < 0.5):
            raise ValueError(f"offset must satisfy 0 < |offset| < 0.5 rad, got {self.offset!r}")
        if not math.isfinite(self.q1_singular):
            raise ValueError(f"q1_singular must be finite, got {self.q1_singular!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        if not (math.isfinite(self.gap) and 0.0 <= self.gap < 0.05):
            raise ValueError(f"gap must satisfy 0 <= gap < 0.05 m, got {self.gap!r}")
        if self.radius >= 0.4:
            raise ValueError(f"radius must be < 0.4 m to stay in the workspace, got {self.radius!r}")


@dataclass(frozen=True)
class TaskSetup:
    """A constructed task: the path, the singular point and the start state."""

    task: CircleTask
    q_singular: Array  #: q0, rad
    x_singular: Array  #: x0 = f(q0), m
    q_tangent: Array  #: the near-singular configuration at x0 the start is traced back from
    q_start: Array  #: configuration at t = 0, rad
    qd_start: Array  #: J⁺ ẋ_d(0), rad/s
    duration: float  #: s
    config: TaskConfig = field(default_factory=TaskConfig)


def project_onto(q: Array, target: Array, params: PumaParams, iters: int = 200) -> Array:
    """A configuration near ``q`` whose tool point is ``target``: damped (Levenberg-Marquardt)
    Gauss-Newton steps, each at most 0.02 rad. Near a singularity plain ``J⁺`` steps are huge
    and jump to a far-away branch; damped short steps stay on the nearby one."""
    from ..robot.kinematics import damped_pseudo_inverse

    q = q.copy()
    for _ in range(iters):
        err = target - forward_kinematics(q, params)
        e = float(np.linalg.norm(err))
        if e < 1e-13:
            return q
        J = jacobian(q, params)
        step = damped_pseudo_inverse(J, min(1e-4, 10.0 * e) ** 2) @ err
        norm = float(np.linalg.norm(step))
        q = q + (step if norm <= 0.02 else step * (0.02 / norm))
    raise RuntimeError(f"projection onto the path did not converge: |e| = {e:.3e} m")


def trace_back(
    path: Path, q_at: Array, t_at: float, dt: float, params: PumaParams, backend: str = "auto"
) -> tuple[Array, Array]:
    """The start ``(q, q̇)`` at ``t = 0`` from which the no-avoidance resolved-rate motion
    ``q̇ = J⁺ ẋ_d`` reaches ``q_at`` at ``t_at`` (s): RK4 backwards in steps of about ``dt``,
    then projected onto ``x_d(0)`` so the run starts on the path with zero error, and
    ``q̇ = J⁺ ẋ_d(0)``."""
    n_steps = round(t_at / dt)
    h = -t_at / n_steps if n_steps else 0.0
    q = resolved_rate(q_at, t_at, h, n_steps, path, params, backend)  # RK4 backwards in time
    # remove the O(dt^4) drift off the path so the run starts with zero tracking error
    q_start = project_onto(q, path.desired(0.0)[0], params)
    qd_start = pseudo_inverse(jacobian(q_start, params)) @ path.desired(0.0)[1]
    if not float(manipulability(q_start, params)) > 0.0:
        raise RuntimeError("start configuration is singular")
    return q_start, qd_start


@functools.lru_cache(maxsize=256)
def make_task(
    config: TaskConfig | None = None, params: PumaParams | None = None, backend: str = "auto"
) -> TaskSetup:
    """Build the circular task and its start state (see the module docstring).

    ``backend`` is the engine backend of the backward integration (``"numpy"`` runs without
    numba). Results are cached per ``(config, params, backend)``; the arrays of a returned setup
    are read-only.
    """
    cfg = TaskConfig() if config is None else config
    p = PumaParams() if params is None else params
    q0 = folded_tool_singularity(p, cfg.q1_singular)
    x0 = forward_kinematics(q0, p)
    radial = x0 / np.linalg.norm(x0)
    center = x0 - (cfg.radius + cfg.gap) * radial
    omega = cfg.direction * 2.0 * math.pi / cfg.period
    phase0 = math.atan2(radial[1], radial[0]) - omega * cfg.t_tangent
    task = CircleTask(tuple(center), cfg.radius, cfg.period, phase0, cfg.direction)

    q_tan = project_onto(q0 + np.array([0.0, 0.0, cfg.offset]), x0 - cfg.gap * radial, p)

    q_start, qd_start = trace_back(task, q_tan, cfg.t_tangent, cfg.dt, p, backend)
    for arr in (q0, x0, q_tan, q_start, qd_start):
        arr.setflags(write=False)
    return TaskSetup(task, q0, x0, q_tan, q_start, qd_start, cfg.duration, cfg)
