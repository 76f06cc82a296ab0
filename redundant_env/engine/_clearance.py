"""The clearance of one arm from its discs, inlined into the compiled step (:mod:`._compiled`):
the arithmetic of :func:`redundant_env.robot.obstacles.clearance` written out for one arm,
branch-free (a test compares the two)."""

from __future__ import annotations

import math

from ..layout import PARAMS
from ..robot.obstacles import CLEARANCE_CAP, LINK_RADIUS, MAX_DISCS
from ._jit import ijit
from ._scalar import trig

_A2, _A3, _D4, _D6 = PARAMS.a2, PARAMS.a3, PARAMS.d4, PARAMS.d6
assert MAX_DISCS == 2  # clearance() reads two discs
_CAP, _LR = CLEARANCE_CAP, LINK_RADIUS


@ijit
def _link(cx, cz, rho, ax, az, bx, bz, a1x, a2x, a1z, a2z, b1x, b2x, b3x, b1z, b2z, b3z, best):
    """One disc ``(cx, cz, ρ)`` against the link from ``a`` to ``b`` (point Jacobian columns
    ``a·``, ``b·``; ``a``'s third column is zero): ``best`` (``(c, ∂c/∂q1, ∂c/∂q2, ∂c/∂q3)``)
    replaced where this pair is nearer. An absent disc (``ρ <= 0``) changes nothing."""
    ux, uz = bx - ax, bz - az
    L2 = ux * ux + uz * uz
    s = ((cx - ax) * ux + (cz - az) * uz) / (L2 if L2 > 0.0 else 1.0)
    s = min(max(s, 0.0), 1.0)
    dx, dz = cx - (ax + s * ux), cz - (az + s * uz)
    d = math.sqrt(dx * dx + dz * dz)
    c = d - rho - _LR
    ir = 1.0 / d if d > 0.0 else 0.0
    ex, ez = dx * ir, dz * ir
    r = 1.0 - s
    g1 = -(ex * (r * a1x + s * b1x) + ez * (r * a1z + s * b1z))
    g2 = -(ex * (r * a2x + s * b2x) + ez * (r * a2z + s * b2z))
    g3 = -(ex * (s * b3x) + ez * (s * b3z))
    take = (rho > 0.0) & (c < best[0])
    c = c if take else best[0]
    return c, (g1 if take else best[1]), (g2 if take else best[2]), (g3 if take else best[3])


@ijit
def clearance(C1, S1, C2, S2, C3, S3, P, D):
    """The clearance of one arm from its discs ``D`` (6 values: two ``(x, z, ρ)``), m, and its
    gradient (m/rad): :func:`redundant_env.robot.obstacles.clearance` (the cap and 0 where no
    disc is nearer than :data:`~redundant_env.robot.obstacles.CLEARANCE_CAP`). Branch-free."""
    a2, a3, d4, d6 = P[_A2], P[_A3], P[_D4], P[_D6]
    ex_, ez_ = a2 * C1, -a2 * S1
    wx, wz = ex_ + a3 * C2 + d4 * S2, ez_ - a3 * S2 + d4 * C2
    tx, tz = wx + d6 * S3, wz + d6 * C3
    t1x, t1z = -a2 * S1, -a2 * C1
    t2x, t2z = -a3 * S2 + d4 * C2, -a3 * C2 - d4 * S2
    t3x, t3z = d6 * C3, -d6 * S3
    best = (_CAP, 0.0, 0.0, 0.0)
    for k in range(2):
        cx, cz, rho = D[3 * k], D[3 * k + 1], D[3 * k + 2]
        best = _link(cx, cz, rho, 0.0, 0.0, ex_, ez_, 0.0, 0.0, 0.0, 0.0, t1x, 0.0, 0.0, t1z, 0.0, 0.0, best)
        best = _link(
            cx, cz, rho, ex_, ez_, wx, wz, t1x, 0.0, t1z, 0.0, t1x + t2x, t2x, 0.0, t1z + t2z, t2z, 0.0, best
        )
        best = _link(
            cx, cz, rho, wx, wz, tx, tz, t1x + t2x, t2x, t1z + t2z, t2z, t1x + t2x + t3x, t2x + t3x, t3x,
            t1z + t2z + t3z, t2z + t3z, t3z, best,
        )  # fmt: skip
    return best


@ijit
def obstacle_features(q1, q2, q3, n1, n2, n3, M, D):
    """The observation's obstacle features of one arm at ``q`` with the null-space direction
    ``n``: the clearance from the discs ``D`` (m), ``n · ∇c`` (m/rad) and the discs (6 values;
    the last 8 fields of :data:`redundant_env.layout.OBS_V2`)."""
    C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
    cl, g1, g2, g3 = clearance(C1, S1, C2, S2, C3, S3, M, D)
    return cl, n1 * g1 + n2 * g2 + n3 * g3, D[0], D[1], D[2], D[3], D[4], D[5]
