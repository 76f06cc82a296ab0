"""Upper references of a v1 task's return: the self-motion manifold and the static bound.

The self-motion manifold. For a tool point ``x`` the arm's configurations form a curve: with the
tool angle ``φ = q1 + q2 + q3`` (rad) given, the wrist point is ``w = x − P3(φ)`` and the first
two joints follow in closed form (two-link inverse kinematics, ``docs/dynamics.md``'s
``x = P1(φ1) + P2(φ2) + P3(φ3)``; ``P2`` is the link of length ``r = √(a3² + d4²)`` at the angle
``β = atan2(d4, a3)`` from ``q2``): ``cos(q2 − β) = (|w|² − a2² − r²) / (2 a2 r)``, both signs
of ``q2 − β`` (the elbow branches), ``q1`` from the direction of ``w``, ``q3 = φ − q1 − q2``. A
configuration counts if every joint lies in the suite's ranges (:data:`~.suite.JOINT_LIMITS`);
``θ5``'s range is wider than a turn, so both of its representatives are tried.

The static bound. Per control step the score's non-cost terms are ``h / h_max`` (the step's
smallest ``h``: at most the ``h`` of any of its control steps) minus the joint-limit barrier
(the mean over the three joints of ``(max(0, |u| − m) / (1 − m))²``, ``u`` the joint's place in
its range, ``m`` the margin); every other term is a cost (≤ 0). So if the tool follows the path
exactly, an episode's return is at most ``Σ_j S(t_j) / frame_skip`` over its control instants
``t_j``, where ``S(t)`` is the largest ``h / h_max − barrier`` on the manifold of ``x_d(t)``:
the bound holds for every policy, with or without a model, and a committed episode above its
task's bound is a bug (a test checks every one). ``S`` is found on a grid of ``φ`` refined by
golden-section search around each instant's best cell.

The table of both references per task (:mod:`.ceiling_table`, ``python -m
redundant_env.tasks.ceiling_table``) holds it beside the DP ceiling (:mod:`.ceiling_dp`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.backend import HAVE_NUMBA
from ..layout import H_MAX
from ..robot.params import PumaParams
from .suite import JOINT_LIMITS, sample_task

__all__ = ["manifold", "null_direction", "path_static_bound", "static_bound", "static_values"]

Array = NDArray[np.float64]
_LO = np.array([lo for lo, _ in JOINT_LIMITS])
_HI = np.array([hi for _, hi in JOINT_LIMITS])
_WRAPS = np.array([-2 * math.pi, 0.0, 2 * math.pi])  # θ5's representatives
_NOMINAL = PumaParams()
_BETA = math.atan2(_NOMINAL.d4, _NOMINAL.a3)
#: the geometry the compiled search takes: ``(a2, r, β, d6, a3, d4, cos β, sin β)`` (m, rad)
_R = math.hypot(_NOMINAL.a3, _NOMINAL.d4)
_GEO = np.array(
    [_NOMINAL.a2, _R, _BETA, _NOMINAL.d6, _NOMINAL.a3, _NOMINAL.d4, math.cos(_BETA), math.sin(_BETA)]
)
_CHUNK = 2000  # tool points per batch (memory; a multiple of every)


def _wrist(x: Array, phi: Array, p: PumaParams) -> tuple[Array, Array, Array]:
    """The wrist point ``w = x − P3(φ)`` (``x`` ``(..., 2)``, ``phi`` ``(..., G)``) and the
    cosine of ``q2 − β`` that reaches it."""
    r = math.hypot(p.a3, p.d4)
    wx = x[..., None, 0] - p.d6 * np.sin(phi)  # P3 = d6 (sin φ, cos φ)
    wz = x[..., None, 1] - p.d6 * np.cos(phi)
    return wx, wz, (wx * wx + wz * wz - p.a2**2 - r * r) / (2 * p.a2 * r)


def _joints(wx: Array, wz: Array, c: Array, phi: Array, elbow: Array, p: PumaParams) -> Array:
    """``q`` (``(..., 3)``, θ5 in ``[0, 2π)``) of the elbow branch ``elbow`` (±1)."""
    r, beta = math.hypot(p.a3, p.d4), math.atan2(p.d4, p.a3)
    psi = elbow * np.arccos(np.clip(c, -1.0, 1.0))  # q2 − β
    # w = a2 e(φ1) + r e(φ1 + ψ) in the plane ζ = x − i z: φ1 = arg(ζ_w) − arg(a2 + r e^{iψ})
    q1 = np.arctan2(-wz, wx) - np.arctan2(r * np.sin(psi), p.a2 + r * np.cos(psi))
    q1 = (q1 + math.pi) % (2 * math.pi) - math.pi
    q2 = beta + psi
    return np.stack([q1, q2, (phi - q1 - q2) % (2 * math.pi)], axis=-1)


def manifold(x: Array, phi: Array, params: PumaParams | None = None) -> tuple[Array, NDArray[np.bool_]]:
    """The configurations at tool point ``x`` (m, ``(..., 2)``) with tool angle ``phi`` (rad,
    ``(..., G)``): ``q`` of shape ``(..., G, 2 elbows, 3 representatives of θ5, 3)`` and whether
    each exists within the joint ranges."""
    p = PumaParams() if params is None else params
    wx, wz, c = _wrist(x, phi, p)
    q = np.stack([_joints(wx, wz, c, phi, np.full(phi.shape, e), p) for e in (1.0, -1.0)], axis=-2)
    q = np.broadcast_to(q[..., None, :], (*q.shape[:-1], 3, 3)) + np.stack(
        [np.zeros(3), np.zeros(3), _WRAPS], axis=-1
    )
    ok = np.all((q >= _LO) & (q <= _HI), axis=-1) & (np.abs(c) <= 1.0)[..., None, None]
    return q, ok


#: each configuration branch (elbow, representative of θ5), in :func:`manifold`'s order
_BRANCHES = [(e, w) for e in (1.0, -1.0) for w in _WRAPS]


def _minors(q2: Array, q3: Array, p: PumaParams = _NOMINAL) -> tuple[Array, Array, Array]:
    """The Jacobian's 2×2 minors ``(m12, m13, m23)`` (columns 1-2, 1-3, 2-3) from ``θ3, θ5``
    alone (rotating the arm by ``θ2`` leaves them): with ``θ2 = 0`` its columns are
    ``T1 + T2 + T3``, ``T2 + T3``, ``T3`` (``T_k = dP_k/dφ_k``, ``docs/dynamics.md``)."""
    c2, s2, c3, s3 = np.cos(q2), np.sin(q2), np.cos(q2 + q3), np.sin(q2 + q3)
    t1x, t1z = 0.0, -p.a2
    t2x, t2z = -p.a3 * s2 + p.d4 * c2, -p.a3 * c2 - p.d4 * s2
    t3x, t3z = p.d6 * c3, -p.d6 * s3
    m12 = t1x * (t2z + t3z) - t1z * (t2x + t3x)
    m13 = (t1x + t2x) * t3z - (t1z + t2z) * t3x
    m23 = t2x * t3z - t2z * t3x
    return m12, m13, m23


def _h(q2: Array, q3: Array) -> Array:
    """Manipulability (m²): ``h² `` is the sum of the squared minors (Cauchy–Binet, as
    ``robot.kinematics.manipulability``)."""
    m12, m13, m23 = _minors(q2, q3)
    return np.sqrt(m12 * m12 + m13 * m13 + m23 * m23)


def null_direction(q2: Array, q3: Array) -> Array:
    """The unit null-space direction ``(m23, −m13, m12) / h`` (the rows' cross product; as
    ``robot.kinematics.null_space_direction``, up to its sign), ``(..., 3)``."""
    m12, m13, m23 = _minors(q2, q3)
    h = np.sqrt(m12 * m12 + m13 * m13 + m23 * m23)
    return np.stack([m23, -m13, m12], axis=-1) / h[..., None]


def _value(q: Array, ok: NDArray[np.bool_], margin: float) -> Array:
    """``h / h_max − barrier`` of each configuration (``−inf`` where it does not exist)."""
    u = (q - 0.5 * (_LO + _HI)) * (2.0 / (_HI - _LO))
    d = np.maximum(np.abs(u) - margin, 0.0) / (1.0 - margin)
    v = _h(q[..., 1], q[..., 2]) / H_MAX - np.mean(d * d, axis=-1)
    return np.where(ok, v, -np.inf)


def _branch_values(x: Array, phi: Array, margin: float) -> Array:
    """``h / h_max − barrier`` at ``x`` (``(N, 2)``) and ``phi`` (``(N, 6)``), branch ``j`` of
    :data:`_BRANCHES` for ``phi[:, j]`` (``−inf`` where it does not exist)."""
    p = PumaParams()
    wx, wz, c = _wrist(x, phi, p)
    elbow = np.array([e for e, _ in _BRANCHES])
    q = _joints(wx, wz, c, phi, np.broadcast_to(elbow, phi.shape), p)
    q[..., 2] += np.array([w for _, w in _BRANCHES])
    ok = np.all((q >= _LO) & (q <= _HI), axis=-1) & (np.abs(c) <= 1.0)
    return _value(q, ok, margin)


def static_values(
    x: Array,
    margin: float = 0.5,
    grid: int = 360,
    every: int = 10,
    iters: int = 14,
    compiled: bool = HAVE_NUMBA,
) -> Array:
    """``S`` at each tool point of ``x`` (``(N, 2)``, m, along a path): the largest
    ``h / h_max − barrier`` on its manifold (``−inf`` where no configuration exists). Each
    branch's best cell of a ``grid`` of ``φ``, at every ``every``-th point, brackets the search
    at it and at the points after it (two cells each side), refined by ``iters`` golden-section
    steps. ``compiled``: the search compiled (numba, where installed) or in numpy (the same
    arithmetic)."""
    if compiled:
        from ._ceiling_kernel import static_values as kernel

        xs = np.ascontiguousarray(x, dtype=np.float64)
        return kernel(xs, grid, every, iters, margin, np.array(_BRANCHES), _GEO, _LO, _HI, H_MAX)
    phi = np.linspace(-math.pi, math.pi, grid, endpoint=False)
    cell = 2 * math.pi / grid
    coarse = x[::every]
    v = _value(*manifold(coarse, np.broadcast_to(phi, (len(coarse), grid))), margin)
    v = v.reshape(len(coarse), grid, -1)
    k = np.repeat(np.argmax(v, axis=1), every, axis=0)[: len(x)]  # (N, branches)
    a, b = phi[k] - 2 * cell, phi[k] + 2 * cell
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = _branch_values(x, c, margin), _branch_values(x, d, margin)
    for _ in range(iters):  # golden section on [a, b], keeping the larger side
        left = fc > fd
        a, b = np.where(left, a, c), np.where(left, d, b)
        c, d = np.where(left, b - g * (b - a), d), np.where(left, c, a + g * (b - a))
        probe = _branch_values(x, np.where(left, c, d), margin)
        fc, fd = np.where(left, probe, fd), np.where(left, fc, probe)
    grid_best = np.repeat(v.max(axis=1), every, axis=0)[: len(x)]
    exact = np.zeros(len(x), bool)
    exact[::every] = True  # where the grid itself was evaluated, its value is a candidate too
    found = np.where(
        np.isfinite(np.repeat(v.max(axis=1), every, axis=0)[: len(x)]), np.maximum(fc, fd), -np.inf
    )
    return np.where(exact[:, None], np.maximum(found, grid_best), found).max(axis=1)


def static_bound(seed: int, steps: int = 1200, frame_skip: int = 10, dt: float = 1e-3) -> float:
    """The static bound of v1 task ``seed``'s nominal episode (see the module)."""
    return path_static_bound(sample_task(int(seed)).path, steps, frame_skip, dt)


def path_static_bound(path: Any, steps: int = 1200, frame_skip: int = 10, dt: float = 1e-3) -> float:
    """The static bound of an episode of ``steps`` agent steps on ``path`` (any task's)."""
    x = path.desired(np.arange(steps * frame_skip) * dt)[0]
    if HAVE_NUMBA:
        return float(np.sum(static_values(x)) / frame_skip)
    s = np.concatenate([static_values(x[i : i + _CHUNK]) for i in range(0, len(x), _CHUNK)])
    return float(np.sum(s) / frame_skip)
