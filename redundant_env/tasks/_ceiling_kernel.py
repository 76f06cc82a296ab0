"""The DP ceiling's Viterbi recursion, compiled (numba): :func:`.ceiling_dp.dp_ceiling`'s loop,
the same arithmetic per transition (a test checks it against the numpy form)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def viterbi(q, n, value, e0, w0, g0, band, dt, s_max):  # pragma: no cover - compiled
    """The best return over the grid (see :mod:`.ceiling_dp`): ``q``, ``n`` ``(T+1, 2, G, 3)``,
    ``value`` ``(T+1, 2, 3, G)``, the start cell ``(e0, w0, g0)``, the band of cells a step
    may cross, the agent step ``dt`` (s) and the speed limit ``s_max`` (rad/s)."""
    steps, elbows, grid = q.shape[0] - 1, q.shape[1], q.shape[2]
    two_pi = 2.0 * math.pi
    best = np.full((elbows, 3, grid), -np.inf)
    best[e0, w0, g0] = 0.0
    new = np.empty_like(best)
    for t in range(steps):
        new[:] = -np.inf
        for e in range(elbows):
            for gt in range(grid):
                for k in range(-band, band + 1):
                    gs = (gt - k) % grid
                    dq0 = q[t + 1, e, gt, 0] - q[t, e, gs, 0]
                    dq1 = q[t + 1, e, gt, 1] - q[t, e, gs, 1]
                    dq2 = (q[t + 1, e, gt, 2] - q[t, e, gs, 2] + math.pi) % two_pi - math.pi
                    speed = (n[t, e, gs, 0] * dq0 + n[t, e, gs, 1] * dq1 + n[t, e, gs, 2] * dq2) / dt
                    if abs(speed) > s_max:
                        continue
                    cost = (speed / s_max) ** 2
                    shift = int(np.rint((q[t, e, gs, 2] + dq2 - q[t + 1, e, gt, 2]) / two_pi))
                    for w in range(3):
                        tw = w + shift
                        if tw < 0 or tw > 2 or best[e, w, gs] == -np.inf:
                            continue
                        c = best[e, w, gs] - cost + value[t + 1, e, tw, gt]
                        if c > new[e, tw, gt]:
                            new[e, tw, gt] = c
        best, new = new, best
    return best.max()
