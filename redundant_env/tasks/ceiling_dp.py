"""The DP ceiling of a v1 task: the best return a self-motion plan can reach (``ceiling.py``'s table).

The static bound lets the arm jump along its manifold from one instant to the next; the arm
cannot. This dynamic programme (Viterbi) moves it along the manifold of the path's tool point at
each agent step (``Δt`` = 10 ms) on a grid of the tool angle ``φ`` (:func:`.ceiling.manifold`),
from ``q_start`` on its branch (its elbow; the representative of ``θ5`` is followed as ``θ5``
moves), with the score's terms as the reward defines them for a tool on the path:

* per step ``h / h_max − barrier`` of the configuration at the step's end;
* the self-motion it took, ``s = n · Δq / Δt`` (``n`` the unit null-space direction: with exact
  tracking the null-space speed is ``n · q̇``), at most ``s_max`` (8 rad/s), charged the effort
  term ``(s / s_max)²``;
* the configurations within the joint ranges (the env ends an episode at a limit);
* with obstacles (``discs``, v2's obstacle variant), the collision-free configurations only
  (clearance ``> 0``, :mod:`redundant_env.robot.obstacles`), each charged the score's
  clearance barrier.

The tracking and torque terms are costs the plan does not charge, and the step's value is taken
at its end rather than its smallest ``h``: the ceiling is a reference of what the kinematics
allow, not a bound (the static bound is). ``dp_ceiling`` returns its value; rows are reported as
a percentage of it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.backend import HAVE_NUMBA
from ..layout import H_MAX, MAX_SELF_MOTION_SPEED
from ..robot.obstacles import CLEARANCE_START, MAX_DISCS, clearance, clearance_barrier
from ..robot.params import PumaParams
from .ceiling import _GEO, _HI, _LO, _WRAPS, _h, _joints, _wrist, null_direction
from .suite import make_suite_setup, sample_task

__all__ = ["FOLD_GRID", "branch_switches", "dp_ceiling", "dp_plan", "obstacle_values"]

Array = NDArray[np.float64]
#: The grid of ``φ`` of the two-branch DP (``folds=True``): near the fold ``θ3 − β`` changes
#: as the square root of the distance in ``φ``, so the cells next to the fold on the two
#: branches lie one agent step's self-motion apart only on a grid this fine (twice v1's 720).
FOLD_GRID = 1440


def _layers(x: Array, phi: Array, margin: float) -> tuple[Array, Array, Array, NDArray[np.bool_]]:
    """For each instant of ``x`` (``(T, 2)``), elbow (2) and cell of ``phi`` (``G``): ``q`` with
    ``θ5`` in ``[0, 2π)`` ``(T, 2, G, 3)``, ``n`` ``(T, 2, G, 3)``, the value
    ``h / h_max − barrier`` of each representative of ``θ5`` ``(T, 2, 3, G)`` and where the
    point is reached ``(T, 2, G)``."""
    p = PumaParams()
    wx, wz, c = _wrist(x, np.broadcast_to(phi, (len(x), len(phi))), p)
    q = np.stack([_joints(wx, wz, c, phi, np.full(c.shape, e), p) for e in (1.0, -1.0)], axis=1)
    reach = np.broadcast_to((np.abs(c) <= 1.0)[:, None], q.shape[:-1])
    n = null_direction(q[..., 1], q[..., 2])
    h = _h(q[..., 1], q[..., 2]) / H_MAX
    qw = q[:, :, None] + np.stack([np.zeros(3), np.zeros(3), _WRAPS], axis=-1)[None, None, :, None]
    u = (qw - 0.5 * (_LO + _HI)) * (2.0 / (_HI - _LO))
    d = np.maximum(np.abs(u) - margin, 0.0) / (1.0 - margin)
    ok = np.all((qw >= _LO) & (qw <= _HI), axis=-1) & reach[:, :, None]
    value = np.where(ok, h[:, :, None] - np.mean(d * d, axis=-1), -np.inf)
    return q, n, value, reach


def obstacle_values(
    q: Array, value: Array, discs: Array, start: float = CLEARANCE_START, weight: float = 1.0, chunk: int = 64
) -> Array:
    """``value`` (``(T, 2, 3, G)``) of the configurations ``q`` (``(T, 2, G, 3)``) less ``weight``
    times the clearance barrier from ``discs`` (``(MAX_DISCS, 3)``), ``-inf`` where a link
    touches one (clearance ``<= 0``); computed ``chunk`` instants at a time."""
    out = np.array(value, dtype=float)
    d = np.asarray(discs, dtype=float).reshape(MAX_DISCS, 3)
    for a in range(0, len(q), chunk):
        c = clearance(q[a : a + chunk], d)[0]  # (t, 2, G)
        pen = np.where(c > 0.0, weight * clearance_barrier(c, start), np.inf)
        out[a : a + chunk] -= pen[:, :, None, :]
    return out


def dp_ceiling(
    seed: int,
    steps: int = 1200,
    agent_dt: float = 0.01,
    grid: int = 720,
    s_max: float = MAX_SELF_MOTION_SPEED,
    margin: float = 0.5,
    compiled: bool = HAVE_NUMBA,
    band_factor: float = 1.0,
) -> float:
    """The DP ceiling of task ``seed``'s nominal episode (see the module); ``compiled``: the
    recursion compiled (numba, where installed) or in numpy (the same arithmetic). From each
    cell the moves tried span ``band_factor`` times the cells a self-motion at ``s_max`` crosses
    along ``|Σn|`` in a step, plus two (a test checks that twice as many change nothing)."""
    task = sample_task(int(seed))
    q0 = make_suite_setup(task, PumaParams()).q_start
    x = task.path.desired(np.arange(steps + 1) * agent_dt)[0]
    return _recursion(x, q0, agent_dt, grid, s_max, margin, compiled, band_factor)[0]


def dp_plan(
    x: Array,
    q_start: Array,
    agent_dt: float = 0.01,
    grid: int = 720,
    s_max: float = MAX_SELF_MOTION_SPEED,
    folds: bool = False,
    discs: Array | None = None,
) -> tuple[float, Array]:
    """The DP's best plan along the tool points ``x`` (``(T + 1, 2)``, m, one an agent step of
    ``agent_dt`` s apart) from ``q_start``: its value and its configurations ``(T + 1, 3)``
    (rad, ``θ5`` in its range), the first ``q_start``'s cell (compiled; numba needed).
    ``folds``: the plan may change elbow branch where the branches meet (the fold, elbow
    straight; ``_ceiling_kernel.viterbi``); otherwise it keeps ``q_start``'s. ``discs``:
    obstacles (:func:`obstacle_values`); the value is ``-inf`` where no collision-free plan
    exists (the plan is then meaningless)."""
    q0 = np.asarray(q_start, float)
    value, back, (q, e, w_last, g_last) = _recursion(
        x, q0, agent_dt, grid=grid, s_max=s_max, plan=True, folds=folds, discs=discs
    )
    plan = np.empty((len(x), 3))
    g, w = g_last, w_last
    for t in range(len(x) - 1, -1, -1):
        plan[t] = q[t, e, g]
        plan[t, 2] += _WRAPS[w]
        if t > 0:
            code, w = divmod(int(back[t - 1, e, w, g]), 3)
            g, e = divmod(code, 2)
    return value, plan


def branch_switches(plan: Array, agent_dt: float = 0.01) -> Array:
    """The times (s) at which the configurations ``plan`` (``(T + 1, 3)``) change elbow branch
    (the sign of ``θ3 − β``, ``β = atan2(d4, a3)``, the straight elbow)."""
    p = PumaParams()
    side = np.sign(plan[:, 1] - math.atan2(p.d4, p.a3))
    return (np.flatnonzero(side[1:] != side[:-1]) + 1).astype(np.float64) * agent_dt


def _recursion(
    x: Array,
    q0: Array,
    agent_dt: float,
    grid: int = 720,
    s_max: float = MAX_SELF_MOTION_SPEED,
    margin: float = 0.5,
    compiled: bool = HAVE_NUMBA,
    band_factor: float = 1.0,
    plan: bool = False,
    folds: bool = False,
    discs: Array | None = None,
) -> Any:
    """The recursion over the tool points ``x`` from ``q0``: its best value, and with ``plan``
    the back-pointers and ``(q, elbow, representative, cell)`` of the best end; ``folds``: moves
    between the elbow branches at the folds (compiled only)."""
    phi = np.linspace(-math.pi, math.pi, grid, endpoint=False)
    if compiled:
        from ._ceiling_kernel import layers

        q, n, value = layers(np.ascontiguousarray(x), phi, margin, _WRAPS, _GEO, _LO, _HI, H_MAX)
    else:
        q, n, value, _ = _layers(x, phi, margin)
    if discs is not None:
        value = obstacle_values(q, value, discs)
    steps = len(x) - 1
    # the start: its cell, elbow and representative of θ5
    g0 = int(np.argmin(np.abs((phi - q0.sum() + math.pi) % (2 * math.pi) - math.pi)))
    e0 = int(np.nanargmin([np.abs(q[0, e, g0, :2] - q0[:2]).max() for e in (0, 1)]))
    w0 = int(np.argmin(np.abs(q[0, e0, g0, 2] + _WRAPS - q0[2])))
    best = np.full((2, 3, grid), -np.inf)  # (elbow, representative, cell)
    best[e0, w0, g0] = 0.0
    cell = 2 * math.pi / grid
    scale = band_factor * s_max * agent_dt / cell  # the cells crossed at s_max along |Σn| = 1
    band = math.ceil(math.sqrt(3.0) * scale) + 2  # |Δφ| ≤ |Σn| s_max Δt, |Σn| ≤ √3
    if compiled:
        from ._ceiling_kernel import viterbi

        back = np.full((steps, 2, 3, grid) if plan else (0, 0, 0, 0), -1, np.int32)
        final = viterbi(q, n, value, e0, w0, g0, band, scale, agent_dt, s_max, back, folds)
        if not plan:
            return float(final.max()), None
        e, w, g = np.unravel_index(int(np.argmax(final)), final.shape)
        return float(final.max()), back, (q, int(e), int(w), int(g))
    if plan or folds:
        raise ValueError("a plan and moves between branches need the compiled recursion (numba)")
    return _numpy_recursion(q, n, value, best, band, scale, agent_dt, s_max), None


def _numpy_recursion(
    q: Array, n: Array, value: Array, best: Array, band: int, scale: float, agent_dt: float, s_max: float
) -> float:
    """The compiled recursion's arithmetic in numpy (its best value; a test checks the two)."""
    grid, steps = q.shape[2], len(q) - 1
    offsets = np.arange(-band, band + 1)
    src = (np.arange(grid)[None, :] - offsets[:, None]) % grid  # (K, G): the source of target g by k
    two_pi = 2 * math.pi
    for t in range(steps):
        qs, qt = q[t][:, src], q[t + 1][:, None]  # (2, K, G, 3), (2, 1, G, 3)
        dq = qt - qs
        dq[..., 2] = (dq[..., 2] + math.pi) % two_pi - math.pi  # θ5 moves continuously
        ns = n[t][:, src]
        speed = np.sum(ns * dq, axis=-1) / agent_dt  # (2, K, G)
        # from each source, moves of at most |Σn| s_max Δt and two cells
        near = np.minimum(band, np.ceil(np.abs(ns.sum(-1)) * scale) + 2)
        ok = (np.abs(speed) <= s_max) & (np.abs(offsets)[None, :, None] <= near)
        cost = np.where(ok, (speed / s_max) ** 2, np.inf)
        # the representative after the move: θ5 + Δθ5 against the target's raw value
        shift = np.rint((qs[..., 2] + dq[..., 2] - qt[..., 2]) / two_pi)
        new = np.full_like(best, -np.inf)
        for w in range(3):
            cand = best[:, w][:, src] - cost  # (2, K, G) by target cell
            for dw in (-1, 0, 1):
                if 0 <= w + dw < 3:
                    reach = np.where(shift == dw, cand, -np.inf).max(axis=1)
                    new[:, w + dw] = np.maximum(new[:, w + dw], reach + value[t + 1][:, w + dw])
        best = new
    return float(best.max())
