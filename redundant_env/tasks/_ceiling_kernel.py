"""The ceiling's loops, compiled (numba): :func:`.ceiling.static_values`'s grid and golden-section
search per tool point and :func:`.ceiling_dp.dp_ceiling`'s Viterbi recursion, the same arithmetic
as their numpy forms (tests check each against it)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def configuration(xx, xz, sphi, cphi, phi, elbow, geo, out):  # pragma: no cover - compiled
    """The configuration at the tool point ``(xx, xz)`` (m) with the tool angle ``phi``
    (``sphi``, ``cphi`` its sine and cosine) on the elbow branch ``elbow`` (±1), ``θ5`` in
    ``[0, 2π)``, into ``out[:3]``, and the Jacobian's minors ``(m12, m13, m23)`` into ``out[3:]``;
    ``False`` where the point is out of reach. ``geo`` = ``(a2, r, β, d6, a3, d4, cos β, sin β)``
    (m, rad).
    Without trigonometry but one ``acos`` and one ``atan2``: ``ψ = q2 − β`` from its cosine, and
    ``q1`` from ``w = a2 e(q1) + r e(q1 + ψ)``."""
    a2, r, beta, d6, a3, d4 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5]
    wx = xx - d6 * sphi
    wz = xz - d6 * cphi
    w2 = wx * wx + wz * wz
    c = (w2 - a2 * a2 - r * r) / (2 * a2 * r)
    if abs(c) > 1.0:
        return False
    sp = elbow * math.sqrt(max(1.0 - c * c, 0.0))
    a, b = a2 + r * c, r * sp  # a² + b² = |w|²
    cq1, sq1 = (wx * a - wz * b) / w2, (-wz * a - wx * b) / w2
    two_pi = 2 * math.pi
    q1 = math.atan2(sq1, cq1)
    q2 = beta + elbow * math.acos(c)
    out[0], out[1], out[2] = q1, q2, (phi - q1 - q2) % two_pi
    cb, sb = geo[6], geo[7]
    c2, s2 = cb * c - sb * sp, sb * c + cb * sp
    c3, s3 = cphi * cq1 + sphi * sq1, sphi * cq1 - cphi * sq1  # of q2 + q3 = φ − q1
    t2x, t2z = -a3 * s2 + d4 * c2, -a3 * c2 - d4 * s2
    t3x, t3z = d6 * c3, -d6 * s3
    out[3] = a2 * (t2x + t3x)  # t1 = (0, −a2)
    out[4] = t2x * t3z - (t2z - a2) * t3x
    out[5] = t2x * t3z - t2z * t3x
    return True


@numba.njit(cache=True, error_model="numpy")
def value_of(q1, q2, q3, h, margin, lo, hi, h_max):  # pragma: no cover - compiled
    """``h / h_max − barrier`` (``−inf`` outside the ranges ``lo``, ``hi``)."""
    barrier = 0.0
    for j in range(3):
        qj = q1 if j == 0 else (q2 if j == 1 else q3)
        if qj < lo[j] or qj > hi[j]:
            return -np.inf
        u = (qj - 0.5 * (lo[j] + hi[j])) * (2.0 / (hi[j] - lo[j]))
        d = max(abs(u) - margin, 0.0) / (1.0 - margin)
        barrier += d * d
    return h / h_max - barrier / 3.0


@numba.njit(cache=True, error_model="numpy")
def branch_value(xx, xz, phi, elbow, wrap, margin, geo, lo, hi, h_max, out):  # pragma: no cover
    """``h / h_max − barrier`` of the configuration at ``(xx, xz)`` with the tool angle ``phi``
    on the branch ``(elbow, wrap)`` (``−inf`` where none lies in the ranges); ``out`` a buffer
    of 6."""
    if not configuration(xx, xz, math.sin(phi), math.cos(phi), phi, elbow, geo, out):
        return -np.inf
    h = math.sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5])
    return value_of(out[0], out[1], out[2] + wrap, h, margin, lo, hi, h_max)


@numba.njit(cache=True, error_model="numpy")
def layers(x, phi, margin, wraps, geo, lo, hi, h_max):  # pragma: no cover - compiled
    """:func:`.ceiling_dp._layers` without its last output: ``q``, ``n`` ``(T, 2, G, 3)`` and
    ``value`` ``(T, 2, 3, G)`` (NaN configurations and ``−inf`` values out of reach)."""
    t_n, g_n = x.shape[0], phi.shape[0]
    q = np.full((t_n, 2, g_n, 3), np.nan)
    n = np.full((t_n, 2, g_n, 3), np.nan)
    value = np.full((t_n, 2, 3, g_n), -np.inf)
    sphi, cphi = np.sin(phi), np.cos(phi)
    out = np.empty(6)
    for t in range(t_n):
        for e in range(2):
            for g in range(g_n):
                if not configuration(x[t, 0], x[t, 1], sphi[g], cphi[g], phi[g], 1.0 - 2 * e, geo, out):
                    continue
                h = math.sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5])
                q[t, e, g, 0], q[t, e, g, 1], q[t, e, g, 2] = out[0], out[1], out[2]
                n[t, e, g, 0], n[t, e, g, 1], n[t, e, g, 2] = out[5] / h, -out[4] / h, out[3] / h
                for w in range(3):
                    value[t, e, w, g] = value_of(out[0], out[1], out[2] + wraps[w], h, margin, lo, hi, h_max)
    return q, n, value


@numba.njit(cache=True, error_model="numpy")
def static_values(x, grid, every, iters, margin, branches, geo, lo, hi, h_max):  # pragma: no cover
    """``S`` at each tool point of ``x`` ``(N, 2)``: :func:`.ceiling.static_values`'s search
    (the grid at every ``every``-th point, golden section from each branch's best cell)."""
    n, nb = x.shape[0], branches.shape[0]
    cell = 2 * math.pi / grid
    g = (math.sqrt(5.0) - 1.0) / 2.0
    out = np.full(n, -np.inf)
    kbest = np.zeros(nb, np.int64)
    vbest = np.full(nb, -np.inf)
    phis = -math.pi + np.arange(grid) * cell
    sphi, cphi = np.sin(phis), np.cos(phis)
    buf = np.empty(6)
    for i0 in range(0, n, every):
        kbest[:], vbest[:] = 0, -np.inf
        for k in range(grid):
            for b in range(nb):
                e, w = branches[b, 0], branches[b, 1]
                if not configuration(x[i0, 0], x[i0, 1], sphi[k], cphi[k], phis[k], e, geo, buf):
                    continue
                h = math.sqrt(buf[3] * buf[3] + buf[4] * buf[4] + buf[5] * buf[5])
                v = value_of(buf[0], buf[1], buf[2] + w, h, margin, lo, hi, h_max)
                if v > vbest[b]:
                    kbest[b], vbest[b] = k, v
        for i in range(i0, min(i0 + every, n)):
            for b in range(nb):
                e, w = branches[b, 0], branches[b, 1]
                mid = -math.pi + kbest[b] * cell
                a, bb = mid - 2 * cell, mid + 2 * cell
                c, d = bb - g * (bb - a), a + g * (bb - a)
                fc = branch_value(x[i, 0], x[i, 1], c, e, w, margin, geo, lo, hi, h_max, buf)
                fd = branch_value(x[i, 0], x[i, 1], d, e, w, margin, geo, lo, hi, h_max, buf)
                for _ in range(iters):
                    if fc > fd:
                        bb, d, fd = d, c, fc
                        c = bb - g * (bb - a)
                        fc = branch_value(x[i, 0], x[i, 1], c, e, w, margin, geo, lo, hi, h_max, buf)
                    else:
                        a, c, fc = c, d, fd
                        d = a + g * (bb - a)
                        fd = branch_value(x[i, 0], x[i, 1], d, e, w, margin, geo, lo, hi, h_max, buf)
                found = max(fc, fd) if vbest[b] > -np.inf else -np.inf
                if i == i0:
                    found = max(found, vbest[b])
                out[i] = max(out[i], found)
    return out


@numba.njit(cache=True, error_model="numpy")
def _edge(q, t, g, grid):  # pragma: no cover - compiled
    """Whether cell ``g`` of instant ``t`` is reached and a neighbour is not: the fold, where the
    two elbows meet (reach depends on ``φ`` alone, not on the elbow)."""
    if q[t, 0, g, 0] != q[t, 0, g, 0]:
        return False
    a, b = q[t, 0, (g - 1) % grid, 0], q[t, 0, (g + 1) % grid, 0]
    return a != a or b != b


@numba.njit(cache=True, error_model="numpy")
def _moves(q, n, value, best, new, back, t, e, gs, et, reach, dt, s_max, cross):  # pragma: no cover
    """Relax the moves from source ``(e, gs)`` at ``t`` to the cells of elbow ``et`` at ``t + 1``
    within ``reach`` cells (``cross``: only to the fold's cells, see :func:`viterbi`)."""
    two_pi = 2.0 * math.pi
    grid = q.shape[2]
    keep = back.shape[0] > 0
    b0, b1, b2 = best[e, 0, gs], best[e, 1, gs], best[e, 2, gs]
    n0, n1, n2 = n[t, e, gs, 0] / dt, n[t, e, gs, 1] / dt, n[t, e, gs, 2] / dt
    s0, s1, s2 = q[t, e, gs, 0], q[t, e, gs, 1], q[t, e, gs, 2]
    for k in range(-reach, reach + 1):
        gt = (gs + k) % grid
        if cross and not _edge(q, t + 1, gt, grid):
            continue
        raw = q[t + 1, et, gt, 2] - s2
        shift = 0  # θ5 moves continuously: a wrap moves its representative
        if raw >= math.pi:
            raw -= two_pi
            shift = -1
        elif raw < -math.pi:
            raw += two_pi
            shift = 1
        speed = n0 * (q[t + 1, et, gt, 0] - s0) + n1 * (q[t + 1, et, gt, 1] - s1) + n2 * raw
        if abs(speed) > s_max:
            continue
        cost = (speed / s_max) ** 2
        for w in range(3):
            tw = w + shift
            bw = b0 if w == 0 else (b1 if w == 1 else b2)
            if tw < 0 or tw > 2 or bw == -np.inf:
                continue
            c = bw - cost + value[t + 1, et, tw, gt]
            if c > new[et, tw, gt]:
                new[et, tw, gt] = c
                if keep:
                    back[t, et, tw, gt] = (2 * gs + e) * 3 + w


@numba.njit(cache=True, error_model="numpy")
def viterbi(q, n, value, e0, w0, g0, band, scale, dt, s_max, back, folds=False):  # pragma: no cover
    """The best return of each final state ``(2, 3, G)`` (see :mod:`.ceiling_dp`): ``q``, ``n``
    ``(T+1, 2, G, 3)``, ``value`` ``(T+1, 2, 3, G)``, the start cell ``(e0, w0, g0)``, the moves
    of at most ``band`` cells (and from each source of ``|Σn| · scale`` plus two, ``scale =
    s_max dt`` in cells), the agent step ``dt`` (s) and the speed limit ``s_max`` (rad/s);
    ``back`` ``(T, 2, 3, G)`` int32, if not empty (``(0, 0, 0, 0)``), receives each state's best
    predecessor ``3 (2 g + e) + w``. ``folds``: a move may also change the elbow, from a cell
    at the fold (:func:`_edge`) to one at the next instant's fold, at the same speed limit (the
    elbow straight: the two branches are one curve there)."""
    steps, elbows, grid = q.shape[0] - 1, q.shape[1], q.shape[2]
    best = np.full((elbows, 3, grid), -np.inf)
    best[e0, w0, g0] = 0.0
    new = np.empty_like(best)
    for t in range(steps):
        new[:] = -np.inf
        for e in range(elbows):
            for gs in range(grid):
                if best[e, 0, gs] == -np.inf and best[e, 1, gs] == -np.inf and best[e, 2, gs] == -np.inf:
                    continue
                span = abs(n[t, e, gs, 0] + n[t, e, gs, 1] + n[t, e, gs, 2]) * scale
                reach = min(band, int(math.ceil(span)) + 2)  # noqa: RUF046 (numba's ceil)
                _moves(q, n, value, best, new, back, t, e, gs, e, reach, dt, s_max, False)
                if folds and _edge(q, t, gs, grid):
                    _moves(q, n, value, best, new, back, t, e, gs, 1 - e, reach, dt, s_max, True)
        best, new = new, best
    return best
