"""The task distribution of ``RedundantPuma-v1``: closed paths that cross the image of the
interior singular family at several points, and the start that meets the first crossing.

The interior singular configurations (the tool folded back on a straight arm, θ5 ≈ 177°, any
θ2) map to the circle ``ρ = R_s ≈ 0.8091 m`` around the shoulder (:func:`singular_radius`).
A task of the suite, drawn from its seed (:func:`sample_task`), is:

1. a **family** and its shape, in a frame whose axes are the tangential and radial directions at
   a polar angle ``β`` (each family equally likely):

   * ``circle`` — radius U(0.06, 0.14) m (the paper's family);
   * ``ellipse`` — semi-axes U(0.08, 0.16) m (tangential) and U(0.04, 0.10) m (radial), turned
     by U(−0.5, 0.5) rad;
   * ``figure-eight`` — the 1:2 Lissajous curve, half-width U(0.08, 0.15) m, half-height
     U(0.04, 0.08) m, turned by U(−0.4, 0.4) rad: its two lobes run in opposite senses;
   * ``fourier`` — an ellipse as above plus a second and a third harmonic, each coefficient
     N(0, 0.02 m) and N(0, 0.01 m);

2. a **placement**: polar angle ``β`` U(−0.6, 0.6) rad; the shape is pushed out along the radial
   direction until it reaches ``R_s + depth``, depth U(2, 12) mm, so that it **crosses** the
   singular image at two or more points per lap (the crossings of one lap lie at different
   points and the curve crosses outward and inward: different directions);
3. the **timing**: period U(4, 6) s, either direction of travel; the path angle at ``t = 0`` is
   chosen so that an outward crossing, drawn among those of the lap, happens at ``t_first``
   = U(0.6, 1.4) s (earlier if the previous crossing is closer, by design none comes before it);
4. the **start**: the folded configuration at the crossing point, θ5 offset by ±U(0.005, 0.02)
   rad and projected back onto the point, is traced back along the no-avoidance resolved-rate
   motion to ``t = 0`` (:func:`redundant_env.tasks.circle.trace_back`): without self-motion the arm meets
   the singular configuration at ``t_first``, as in ``RedundantPuma-v0``;
5. with ``perturbed``, the plant's body masses and inertias × U(0.9, 1.1) and an unknown
   payload U(0, 1) kg (the controller keeps the nominal model).

Building a task (placement, crossings, the traced-back start) takes 10–80 ms; the envs read the
tasks of both splits from a table built once (:mod:`redundant_env.tasks.suite_table`).

A draw is rejected and redrawn (from the same generator) when the path leaves the ring
0.35 m ≤ ρ ≤ 0.90 m, when its tool speed exceeds 0.6 m/s, when its crossings of a lap span
less than 0.1 rad of polar angle (8 cm), or when the start lies outside the joint ranges
:data:`JOINT_LIMITS`. Seeds are split (:data:`SPLITS`): the train split is what
baselines are tuned and agents trained on, the test split what the leaderboard scores.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..engine.paths import FourierCurve, evaluate
from ..robot.kinematics import forward_kinematics
from ..robot.params import PumaParams
from .circle import TaskConfig, TaskSetup, folded_tool_singularity, project_onto, trace_back

__all__ = [
    "EPISODE_SECONDS",
    "FAMILIES",
    "JOINT_LIMITS",
    "SPLITS",
    "SuiteTask",
    "crossings",
    "make_suite_setup",
    "sample_task",
    "singular_radius",
]

Array = NDArray[np.float64]

#: Path families of the suite, drawn with equal probability.
FAMILIES = ("circle", "ellipse", "figure-eight", "fourier")
#: Joint ranges of v1 (rad): θ2 ±π; θ3 the real PUMA 560's [−45°, 225°]; θ5 a wrist cable of
#: 1¼ turns, [−45°, 405°], centred on the folded tool (θ5 = π): it holds the interior singular
#: family (θ5 ≈ 177°) and, on both sides, the best-conditioned wrist-straight poses (θ5 ≈ 0 and
#: 2π, one turn apart) with 45° to spare. The real ±100° would exclude the singular family.
JOINT_LIMITS: tuple[tuple[float, float], ...] = (
    (-math.pi, math.pi),
    (-math.pi / 4, 5 * math.pi / 4),
    (-math.pi / 4, 9 * math.pi / 4),
)
#: Task seeds of each split, ``[start, stop)``: disjoint ranges.
SPLITS: dict[str, tuple[int, int]] = {"train": (0, 2_000), "test": (1_000_000, 1_000_500)}
#: Length of an episode (s): two to three laps, four or more crossings.
EPISODE_SECONDS = 12.0
_RING = (0.35, 0.90)  # m
_MAX_SPEED = 0.6  # m/s
_GRID = 2048
_MIN_SPREAD = 0.1  # rad: the crossings of a lap at least this far apart in polar angle (8 cm)


@functools.lru_cache(maxsize=8)
def singular_radius(params: PumaParams | None = None) -> float:
    """``R_s``: the distance from the shoulder of the interior singular family's tool point, m."""
    p = PumaParams() if params is None else params
    return float(np.linalg.norm(forward_kinematics(folded_tool_singularity(p), p)))


@dataclass(frozen=True)
class SuiteTask:
    """One drawn task (units m, s, rad): its seed, family, path, first crossing and start offset,
    and the plant's perturbation (mass factors of the three bodies, payload kg)."""

    seed: int
    family: str
    path: FourierCurve
    polar_angle: float
    depth: float
    t_first: float
    offset: float
    mass_factors: tuple[float, float, float] = (1.0, 1.0, 1.0)
    payload: float = 0.0
    #: the turn about the shoulder that placed the path (rad; v2's placement, 0 on v1)
    rotation: float = 0.0


def _shape(family: str, rng: np.random.Generator) -> list[tuple[Array, Array]]:
    """``[(a_k, b_k)]`` of a shape in the (tangential, radial) frame, centred on 0."""
    u = rng.uniform

    def turn(psi: float, v: tuple[float, float]) -> Array:
        c, s = math.cos(psi), math.sin(psi)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

    if family == "circle":
        r = u(0.06, 0.14)
        return [(np.array([r, 0.0]), np.array([0.0, r]))]
    if family == "figure-eight":
        w, h, psi = u(0.08, 0.15), u(0.04, 0.08), u(-0.4, 0.4)
        return [(np.zeros(2), turn(psi, (w, 0.0))), (np.zeros(2), turn(psi, (0.0, h)))]
    a, b, psi = u(0.08, 0.16), u(0.04, 0.10), u(-0.5, 0.5)
    coef = [(turn(psi, (a, 0.0)), turn(psi, (0.0, b)))]
    if family == "fourier":
        coef += [
            (rng.normal(0, 0.02, 2), rng.normal(0, 0.02, 2)),
            (rng.normal(0, 0.01, 2), rng.normal(0, 0.01, 2)),
        ]
    return coef


def _curve(
    coef: list[tuple[Array, Array]], beta: float, d: float, period: float, phase0: float, direction: int
):
    er = np.array([math.cos(beta), math.sin(beta)])
    et = np.array([-math.sin(beta), math.cos(beta)])
    world = tuple((tuple(a[0] * et + a[1] * er), tuple(b[0] * et + b[1] * er)) for a, b in coef)
    return FourierCurve(tuple(d * er), world, period, phase0, direction)


def _radius_on_grid(path: FourierCurve, theta: Array) -> Array:
    x, _, _ = evaluate(path.row, (theta - path.phase0) / path.omega)
    return np.linalg.norm(x, axis=-1)


def crossings(path: FourierCurve, radius: float, t0: float = 0.0, t1: float | None = None) -> Array:
    """Times in ``[t0, t1)`` (s; default one period) at which ``path`` crosses the circle of
    ``radius`` around the shoulder (m), found on a fine grid and refined by bisection."""
    t1 = t0 + path.period if t1 is None else t1
    t = np.linspace(t0, t1, max(2, round((t1 - t0) / path.period * _GRID)) + 1)
    r = np.linalg.norm(path.desired(t)[0], axis=-1) - radius
    idx = np.flatnonzero(np.sign(r[:-1]) != np.sign(r[1:]))
    out = []
    for k in idx:
        lo, hi = t[k], t[k + 1]
        flo = r[k]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            fm = float(np.linalg.norm(path.desired(mid)[0])) - radius
            if (fm > 0) == (flo > 0):
                lo, flo = mid, fm
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return np.array(out)


def _draw(
    seed: int,
    params: PumaParams,
    perturbed: bool,
    rng: np.random.Generator,
    families: tuple[str, ...] = FAMILIES,
    shape=None,
    periods: dict[str, tuple[float, float]] | None = None,
    depths: dict[str, tuple[float, float]] | None = None,
) -> SuiteTask | None:
    """One draw of a task of the suite (``None``: rejected). ``families``, ``shape`` (``(family,
    rng) -> coefficients``, default :func:`_shape`), ``periods`` (a family's period range, s;
    default 4–6 s) and ``depths`` (how far it reaches beyond the singular circle, m; default
    2–12 mm) let another suite reuse the construction."""
    u = rng.uniform
    family = families[int(rng.integers(len(families)))]
    coef = (_shape if shape is None else shape)(family, rng)
    beta, depth = u(-0.6, 0.6), u(*((depths or {}).get(family, (0.002, 0.012))))
    period = u(*((periods or {}).get(family, (4.0, 6.0))))
    direction = 1 if rng.random() < 0.5 else -1
    offset = (1 if rng.random() < 0.5 else -1) * u(0.005, 0.02)
    t_want = u(0.6, 1.4)
    pick = rng.random()
    # drawn for every task, used only by the perturbed variant: both variants share their paths
    drawn_factors, drawn_payload = u(0.9, 1.1, 3), u(0.0, 1.0)
    factors = tuple(float(f) for f in drawn_factors) if perturbed else (1.0, 1.0, 1.0)
    payload = float(drawn_payload) if perturbed else 0.0
    R = singular_radius(params)
    theta = np.linspace(0.0, 2 * math.pi, _GRID, endpoint=False)
    lo, hi = 0.0, 1.0
    for _ in range(50):  # push the shape out until it reaches R + depth
        mid = 0.5 * (lo + hi)
        if _radius_on_grid(_curve(coef, beta, mid, period, 0.0, direction), theta).max() > R + depth:
            hi = mid
        else:
            lo = mid
    base = _curve(coef, beta, lo, period, 0.0, direction)
    rho = _radius_on_grid(base, theta)
    if rho.min() < _RING[0] or rho.max() > _RING[1]:
        return None
    _, v, _ = base.desired(theta / base.omega)
    if np.linalg.norm(v, axis=-1).max() > _MAX_SPEED:
        return None
    cr = crossings(base, R)
    if cr.size < 2:
        return None
    pts = base.desired(cr)[0]
    if np.ptp(np.arctan2(pts[:, 1], pts[:, 0])) < _MIN_SPREAD:
        return None
    outward = [k for k in range(cr.size) if float(np.linalg.norm(base.desired(cr[k] + 1e-4)[0])) > R]
    k = outward[min(int(pick * len(outward)), len(outward) - 1)]
    gap_before = (cr[k] - cr[k - 1]) % period if cr.size > 1 else period
    t_first = min(t_want, 0.8 * gap_before)
    if t_first < 0.3:
        return None
    # the same curve, timed so that crossing k happens at t_first
    phase0 = base.phase0 + base.omega * (cr[k] - t_first)
    path = _curve(coef, beta, lo, period, phase0, direction)
    return SuiteTask(seed, family, path, beta, depth, t_first, offset, factors, payload)  # type: ignore[arg-type]


@functools.lru_cache(maxsize=8192)
def sample_task(seed: int, perturbed: bool = False, params: PumaParams | None = None) -> SuiteTask:
    """The task of ``seed`` (any int >= 0; see the module docstring), reproducible bit for bit.
    Raises ``RuntimeError`` if 100 draws in a row are rejected (it does not happen for the
    suite's ranges)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    p = PumaParams() if params is None else params
    rng = np.random.default_rng([int(seed), 0x5EED])
    for _ in range(100):
        task = _draw(int(seed), p, perturbed, rng)
        if task is not None and _start(task, p, "auto") is not None:
            return task
    raise RuntimeError(f"no admissible task for seed {seed}")


def _start(task: SuiteTask, params: PumaParams, backend: str) -> tuple[Array, Array, Array, Array] | None:
    x1 = task.path.desired(task.t_first)[0]
    polar = math.atan2(x1[1], x1[0])
    q0 = folded_tool_singularity(params, -polar)
    q_tan = project_onto(q0 + np.array([0.0, 0.0, task.offset]), x1, params)
    q_start, qd_start = trace_back(task.path, q_tan, task.t_first, 1e-3, params, backend)
    lims = np.array(JOINT_LIMITS)
    if np.any((q_start < lims[:, 0]) | (q_start > lims[:, 1])):
        return None
    return q0, q_tan, q_start, qd_start


def faster(task: SuiteTask, speed: float) -> SuiteTask:
    """``task`` on its path run ``speed`` times faster: the same curve, crossings and start
    phase, the period and the time to the first crossing divided by ``speed`` (the tool's speed
    × ``speed``, its acceleration × ``speed²``); the start is traced again by
    :func:`make_suite_setup`."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a finite number > 0, got {speed!r}")
    p = task.path
    path = FourierCurve(p.center, p.coefficients, p.period / speed, p.phase0, p.direction)
    return replace(task, path=path, t_first=task.t_first / speed)


@functools.lru_cache(maxsize=8192)
def make_suite_setup(task: SuiteTask, params: PumaParams, backend: str = "auto") -> TaskSetup:
    """The :class:`~redundant_env.tasks.circle.TaskSetup` of a drawn task (start state, singular point),
    cached; arrays read-only."""
    got = _start(task, params, backend)
    if got is None:
        raise ValueError(f"the start of task {task.seed} lies outside the joint ranges")
    q0, q_tan, q_start, qd_start = got
    x0 = forward_kinematics(q0, params)
    for arr in (q0, x0, q_tan, q_start, qd_start):
        arr.setflags(write=False)
    cfg = TaskConfig(period=task.path.period, t_tangent=task.t_first, duration=EPISODE_SECONDS)
    return TaskSetup(task.path, q0, x0, q_tan, q_start, qd_start, EPISODE_SECONDS, cfg)  # type: ignore[arg-type]
