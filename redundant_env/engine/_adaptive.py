"""Scalar building blocks of the adaptive law (Slotine & Li), inlined into the compiled step.

The same formulas as :class:`redundant_env.control.adaptive.AdaptiveController` and
:func:`redundant_env.control.adaptive.regressor` (``docs/dynamics.md`` §4), written out for one arm,
branch-free. The regressor is formed column by column in body angles (``y``, three rows per
base parameter) and mapped to joint torques by ``Lᵀ``; ``Yᵀσ`` is ``Σ_m ς_m y_m`` with the
body-angle sliding variable ``ς = L σ``.
"""

from __future__ import annotations

import math

from ..layout import CTRL, PARAMS
from ._jit import ijit
from ._scalar import dyn, kin, path, solve_rows

_A2, _A3, _D4 = PARAMS.a2, PARAMS.a3, PARAMS.d4
_GRAV = PARAMS.gravity
_KN, _LAM, _KD = CTRL.kn, CTRL.lam, CTRL.kd


@ijit
def _pair(c, s, al_j, al_k, fj, fk):
    """Coefficients of ``p_jk`` and ``r_jk`` in body rows ``j`` and ``k``: ``(pj, pk, rj, rk)``."""
    return c * al_k - s * fk, c * al_j + s * fj, s * al_k + c * fk, s * al_j - c * fj


@ijit
def adaptive_control(C1, S1, C2, S2, C3, S3, v1, v2, v3, t, T, M, C, s, th, sf):
    """The adaptive law for one arm at ``(q, q̇)`` (trig of the absolute angles in) with the
    estimate ``th`` (11-tuple), the commanded self-motion ``s`` and its filtered value ``sf``
    (rad/s): ``(τ_cmd (3), e (2), h, x (2), x_d (2), Yᵀσ (11), ṡ_f)``."""
    (x, z, xd, zd, j11, j12, j13, j21, j22, j23, _jdx, _jdz, cx, cy, cz, t2x, t2z, t3x, t3z) = kin(
        C1, S1, C2, S2, C3, S3, v1, v2, v3, M
    )
    h = math.sqrt(cx * cx + cy * cy + cz * cz)
    xdx, xdz, vdx, vdz, adx, adz, _c, _s = path(T, t)
    lam = C[_LAM]
    ex, ez = xdx - x, xdz - z
    kn = C[_KN]  # the self-motion filter's rate (0: no self-motion, no null-space term)
    ss = sf if kn > 0.0 else 0.0
    sfd = kn * (s - sf) if kn > 0.0 else 0.0  # ṡ_f, exact for the filter
    ih = 1.0 / h if h > 1e-12 else 0.0
    n1, n2, n3 = cx * ih, cy * ih, cz * ih
    y1, y2, y3 = solve_rows(j11, j12, j13, j21, j22, j23, 0.0, vdx + lam * ex, vdz + lam * ez)
    r1, r2, r3 = y1 + n1 * ss, y2 + n2 * ss, y3 + n3 * ss  # q̇_r
    # J̇[:, j] = −Σ_{k≥j} P_k φ̇_k, with P3 = tail3, P2 = tail2 − tail3, P1 = x − tail2
    w1 = v1
    w2 = v1 + v2
    w3 = w2 + v3
    d13, d23 = -t3x * w3, -t3z * w3
    d12, d22 = d13 - (t2x - t3x) * w2, d23 - (t2z - t3z) * w2
    d11, d21 = d12 - (x - t2x) * w1, d22 - (z - t2z) * w1
    jrx = d11 * r1 + d12 * r2 + d13 * r3  # J̇ q̇_r
    jrz = d21 * r1 + d22 * r2 + d23 * r3
    # ċ = ṙ1 × r2 + r1 × ṙ2; ṅ·q̇_r = (ċ·q̇_r − (n·ċ) s) / h
    dcx = (d12 * j23 - d13 * j22) + (j12 * d23 - j13 * d22)
    dcy = (d13 * j21 - d11 * j23) + (j13 * d21 - j11 * d23)
    dcz = (d11 * j22 - d12 * j21) + (j11 * d22 - j12 * d21)
    ndq = ((dcx * r1 + dcy * r2 + dcz * r3) - (n1 * dcx + n2 * dcy + n3 * dcz) * ss) * ih
    b1, b2, b3 = solve_rows(
        j11, j12, j13, j21, j22, j23, 0.0, adx + lam * (vdx - xd) - jrx, adz + lam * (vdz - zd) - jrz
    )
    a1, a2, a3 = b1 + n1 * (sfd - ndq), b2 + n2 * (sfd - ndq), b3 + n3 * (sfd - ndq)  # q̈_r
    sg1, sg2, sg3 = v1 - r1, v2 - r2, v3 - r3  # σ
    # the regressor in body angles: ω = L q̇, ψ = L q̇_r, α = L q̈_r
    p1, p2, p3 = r1, r1 + r2, r1 + r2 + r3
    al1, al2, al3 = a1, a1 + a2, a1 + a2 + a3
    f1, f2, f3 = w1 * p1, w2 * p2, w3 * p3
    c12, s12 = C2 * C1 + S2 * S1, S2 * C1 - C2 * S1  # Q12 = φ2 − φ1
    c23, s23 = C3 * C2 + S3 * S2, S3 * C2 - C3 * S2  # Q23 = φ3 − φ2
    c13, s13 = C3 * C1 + S3 * S1, S3 * C1 - C3 * S1  # Q13 = φ3 − φ1
    pj12, pk12, rj12, rk12 = _pair(c12, s12, al1, al2, f1, f2)
    pj13, pk13, rj13, rk13 = _pair(c13, s13, al1, al3, f1, f3)
    pj23, pk23, rj23, rk23 = _pair(c23, s23, al2, al3, f2, f3)
    a2l, a3l, d4l, g = M[_A2], M[_A3], M[_D4], M[_GRAV]
    # body rows (y_1, y_2, y_3) of each parameter's column
    y7a, y7b = a2l * pj12, a2l * pk12 - g * C2
    y8a, y8b = a2l * rj12, a2l * rk12 - g * S2
    y9a, y9b = a2l * pj13, a3l * pj23 - d4l * rj23
    y9c = a2l * pk13 + a3l * pk23 - d4l * rk23 - g * C3
    y10a, y10b = a2l * rj13, d4l * pj23 + a3l * rj23
    y10c = a2l * rk13 + d4l * pk23 + a3l * rk23 - g * S3
    tb1 = th[0] * al1 - g * (th[5] * C1 + th[6] * S1)
    tb1 = tb1 + th[7] * y7a + th[8] * y8a + th[9] * y9a + th[10] * y10a
    tb2 = th[1] * al2 + th[7] * y7b + th[8] * y8b + th[9] * y9b + th[10] * y10b
    tb3 = th[2] * al3 + th[9] * y9c + th[10] * y10c
    A11, A12, A13, A22, A23, A33, _b1, _b2, _b3 = dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, M)
    kd = C[_KD]
    tc3 = tb3 + th[4] * a3 - kd * (A13 * sg1 + A23 * sg2 + A33 * sg3)
    tc2 = tb2 + tb3 + th[3] * a2 - kd * (A12 * sg1 + A22 * sg2 + A23 * sg3)
    tc1 = tb1 + tb2 + tb3 - kd * (A11 * sg1 + A12 * sg2 + A13 * sg3)
    # Yᵀσ = Σ_m ς_m y_m (ς = L σ), rotor columns in joint space
    q1s, q2s, q3s = sg1, sg1 + sg2, sg1 + sg2 + sg3
    u0, u1, u2 = q1s * al1, q2s * al2, q3s * al3
    u3, u4 = sg2 * a2, sg3 * a3
    u5, u6 = -g * C1 * q1s, -g * S1 * q1s
    u7 = q1s * y7a + q2s * y7b
    u8 = q1s * y8a + q2s * y8b
    u9 = q1s * y9a + q2s * y9b + q3s * y9c
    u10 = q1s * y10a + q2s * y10b + q3s * y10c
    return (
        tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz,
        u0, u1, u2, u3, u4, u5, u6, u7, u8, u9, u10, sfd,
    )  # fmt: skip
