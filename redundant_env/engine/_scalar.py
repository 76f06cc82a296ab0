"""Scalar building blocks of the compiled step, inlined into the kernels of :mod:`._compiled`.

The closed forms of ``docs/dynamics.md`` written out for one arm, branch-free (masks and
selects) and without libm calls (:func:`sincos`), so that a loop over arms vectorises (SIMD).
Parameter rows arrive as tuples in the order of :data:`redundant_env.layout.PARAMS`,
:data:`~redundant_env.layout.CTRL` and :data:`~redundant_env.layout.PATH`; every index below is
a named start of those layouts (a compile-time constant for numba).
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import CTRL, PARAMS, PATH, PREVIEW_DT, PREVIEW_STEPS
from ._jit import ijit

# parameter rows, by name
_A2, _A3, _D4, _D6 = PARAMS.a2, PARAMS.a3, PARAMS.d4, PARAMS.d6
_J, _P, _R, _W = PARAMS.start("J"), PARAMS.start("p"), PARAMS.start("r"), PARAMS.start("w")
_MOT, _FRI, _GRAV = PARAMS.start("motor"), PARAMS.start("friction"), PARAMS.gravity
_TLIM = PARAMS.start("torque_limit")
_KP, _KV, _KN = CTRL.kp, CTRL.kv, CTRL.kn
_QLO, _QHI = CTRL.start("q_lo"), CTRL.start("q_hi")
_DLS_L2, _DLS_H = CTRL.dls_lambda_sq, CTRL.dls_threshold
_JPG2, _JPK = CTRL.jparse_gamma_sq, CTRL.jparse_gain
_CX, _CZ = PATH.start("center"), PATH.start("center") + 1
_OM, _PH0 = PATH.omega, PATH.phase0
_A1, _B1 = PATH.start("a1"), PATH.start("b1")
_A2P, _B2P = PATH.start("a2"), PATH.start("b2")
_A3P, _B3P = PATH.start("a3"), PATH.start("b3")
_PV = PREVIEW_DT  # s between the preview's points
assert PREVIEW_STEPS == 5  # features() writes five points

# sin/cos: Cody–Waite reduction by π/2 and the fdlibm kernel polynomials on [-π/4, π/4]
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2
_PIO2_1T = 6.07710050650619224932e-11  # π/2 - _PIO2_1
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@ijit
def sincos(x):
    """``(cos x, sin x)`` without a libm call, branch-free (vectorisable); within 1e-15 of
    ``math.cos``/``math.sin`` for ``|x| < 1e3`` (``tests/test_engine.py``)."""
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_1) - k * _PIO2_1T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    quad = k - 4.0 * np.floor(0.25 * k)  # k mod 4 in {0, 1, 2, 3}
    odd = (quad == 1.0) | (quad == 3.0)
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if quad >= 2.0 else sn
    cs = -cs if (quad == 1.0) | (quad == 2.0) else cs
    return cs, sn


@ijit
def trig(q1, q2, q3):
    """cos and sin of the absolute angles ``φ1 = q1``, ``φ2 = q1 + q2``, ``φ3 = φ2 + q3``."""
    p2 = q1 + q2
    p3 = p2 + q3
    C1, S1 = sincos(q1)
    C2, S2 = sincos(p2)
    C3, S3 = sincos(p3)
    return C1, S1, C2, S2, C3, S3


@ijit
def finite(x):
    """``True`` unless ``x`` is NaN or ±inf (a compare, no call)."""
    return abs(x) < np.inf


@ijit
def path(T, t):
    """The desired path of row ``T`` at ``t``: ``(x_d, z_d, ẋ_d, ż_d, ẍ_d, z̈_d, cos θ, sin θ)``.

    The one compiled evaluation of :func:`redundant_env.engine.paths.evaluate` (same formula, same order
    of the sums); ``cos kθ``, ``sin kθ`` by the angle-addition recurrence."""
    w = T[_OM]
    c1, s1 = sincos(T[_PH0] + w * t)
    c2, s2 = c1 * c1 - s1 * s1, 2.0 * s1 * c1
    c3, s3 = c2 * c1 - s2 * s1, s2 * c1 + c2 * s1
    w2, w3 = 2.0 * w, 3.0 * w
    xx = T[_CX] + T[_A1] * c1 + T[_B1] * s1 + T[_A2P] * c2 + T[_B2P] * s2 + T[_A3P] * c3 + T[_B3P] * s3
    xz = (
        T[_CZ] + T[_A1 + 1] * c1 + T[_B1 + 1] * s1 + T[_A2P + 1] * c2 + T[_B2P + 1] * s2
        + T[_A3P + 1] * c3 + T[_B3P + 1] * s3
    )  # fmt: skip
    va1x, vb1x, va1z, vb1z = w * T[_A1], w * T[_B1], w * T[_A1 + 1], w * T[_B1 + 1]
    va2x, vb2x, va2z, vb2z = w2 * T[_A2P], w2 * T[_B2P], w2 * T[_A2P + 1], w2 * T[_B2P + 1]
    va3x, vb3x, va3z, vb3z = w3 * T[_A3P], w3 * T[_B3P], w3 * T[_A3P + 1], w3 * T[_B3P + 1]
    vx = va1x * (-s1) + vb1x * c1 + va2x * (-s2) + vb2x * c2 + va3x * (-s3) + vb3x * c3
    vz = va1z * (-s1) + vb1z * c1 + va2z * (-s2) + vb2z * c2 + va3z * (-s3) + vb3z * c3
    ax = 0.0 - (w * va1x) * c1 - (w * vb1x) * s1 - (w2 * va2x) * c2 - (w2 * vb2x) * s2
    ax = ax - (w3 * va3x) * c3 - (w3 * vb3x) * s3
    az = 0.0 - (w * va1z) * c1 - (w * vb1z) * s1 - (w2 * va2z) * c2 - (w2 * vb2z) * s2
    az = az - (w3 * va3z) * c3 - (w3 * vb3z) * s3
    return xx, xz, vx, vz, ax, az, c1, s1


@ijit
def dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, P):
    """``A`` (6 unique entries) and the bias ``c + g + B q̇`` of one arm, from the sines and
    cosines of the absolute angles ``φ_k`` (relative angles by angle-difference identities)."""
    c2, s2 = C2 * C1 + S2 * S1, S2 * C1 - C2 * S1  # q2 = φ2 - φ1
    c3, s3 = C3 * C2 + S3 * S2, S3 * C2 - C3 * S2  # q3 = φ3 - φ2
    c23, s23 = C3 * C1 + S3 * S1, S3 * C1 - C3 * S1  # q2 + q3 = φ3 - φ1
    J1, J2, J3 = P[_J], P[_J + 1], P[_J + 2]
    m12 = P[_P] * c2 + P[_R] * s2
    m13 = P[_P + 1] * c23 + P[_R + 1] * s23
    m23 = P[_P + 2] * c3 + P[_R + 2] * s3
    a22 = J2 + J3 + 2.0 * m23 + P[_MOT + 1]
    a33 = J3 + P[_MOT + 2]
    a23 = m23 + J3
    a13 = m13 + m23 + J3
    a12 = J2 + J3 + m12 + m13 + 2.0 * m23
    a11 = J1 + J2 + J3 + 2.0 * (m12 + m13 + m23) + P[_MOT]
    d12 = P[_P] * s2 - P[_R] * c2
    d13 = P[_P + 1] * s23 - P[_R + 1] * c23
    d23 = P[_P + 2] * s3 - P[_R + 2] * c3
    w1 = v1
    w2 = v1 + v2
    w3 = w2 + v3
    f1, f2, f3 = w1 * w1, w2 * w2, w3 * w3
    cb1 = d12 * f2 + d13 * f3
    cb2 = -d12 * f1 + d23 * f3
    cb3 = -d13 * f1 - d23 * f2
    g = P[_GRAV]
    G1 = -g * (P[_W] * C1 + P[_W + 1] * S1)
    G2 = -g * (P[_W + 2] * C2 + P[_W + 3] * S2)
    G3 = -g * (P[_W + 4] * C3 + P[_W + 5] * S3)
    b3 = -cb3 + G3 + P[_FRI + 2] * v3
    b2 = -(cb2 + cb3) + G2 + G3 + P[_FRI + 1] * v2
    b1 = -(cb1 + cb2 + cb3) + G1 + G2 + G3 + P[_FRI] * v1
    return a11, a12, a13, a22, a23, a33, b1, b2, b3


@ijit
def gravity(C1, S1, C2, S2, C3, S3, P):
    """The gravity load ``g(q)`` of one arm (N·m), the gravity part of :func:`dyn`'s bias."""
    g = P[_GRAV]
    G1 = -g * (P[_W] * C1 + P[_W + 1] * S1)
    G2 = -g * (P[_W + 2] * C2 + P[_W + 3] * S2)
    G3 = -g * (P[_W + 4] * C3 + P[_W + 5] * S3)
    return G1 + G2 + G3, G2 + G3, G3


@ijit
def joint_range(q, lo, hi):
    """``(q − mid) / half`` of a joint with limits ``lo < hi`` (rad): −1 and +1 at the limits;
    0 where a limit is infinite (no limit). Branch-free."""
    has = finite(lo) & finite(hi)
    mid = 0.5 * (lo + hi) if has else 0.0
    inv = 2.0 / (hi - lo) if has else 0.0
    return (q - mid) * inv


@ijit
def barrier(u, start):
    """Joint-limit nearness ``(max(0, |u| − start) / (1 − start))²``: 0 inside ``|u| <= start``,
    1 at the limit."""
    d = max(abs(u) - start, 0.0) / (1.0 - start)
    return d * d


@ijit
def forward_dynamics(C1, S1, C2, S2, C3, S3, v1, v2, v3, t1, t2, t3, P):
    """``A⁻¹ (tau - c - g - B q̇)`` of one arm (adjugate over determinant)."""
    a11, a12, a13, a22, a23, a33, b1, b2, b3 = dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, P)
    r1, r2, r3 = t1 - b1, t2 - b2, t3 - b3
    C00 = a22 * a33 - a23 * a23
    C01 = a13 * a23 - a12 * a33
    C02 = a12 * a23 - a13 * a22
    C11 = a11 * a33 - a13 * a13
    C12 = a12 * a13 - a11 * a23
    C22 = a11 * a22 - a12 * a12
    inv = 1.0 / (a11 * C00 + a12 * C01 + a13 * C02)
    return (
        (C00 * r1 + C01 * r2 + C02 * r3) * inv,
        (C01 * r1 + C11 * r2 + C12 * r3) * inv,
        (C02 * r1 + C12 * r2 + C22 * r3) * inv,
    )


@ijit
def kin(C1, S1, C2, S2, C3, S3, v1, v2, v3, P):
    """Tool point, velocity, Jacobian rows, ``J̇ q̇``, ``c = r1 × r2`` and the tails
    ``P2 + P3``, ``P3`` of one arm, from the sines and cosines of the absolute angles."""
    a2, a3, d4, d6 = P[_A2], P[_A3], P[_D4], P[_D6]
    P1x, P1z = a2 * C1, -a2 * S1
    P2x, P2z = a3 * C2 + d4 * S2, -a3 * S2 + d4 * C2
    P3x, P3z = d6 * S3, d6 * C3
    T1x, T1z = -a2 * S1, -a2 * C1
    T2x, T2z = -a3 * S2 + d4 * C2, -a3 * C2 - d4 * S2
    T3x, T3z = d6 * C3, -d6 * S3
    j13, j23 = T3x, T3z
    j12, j22 = T2x + T3x, T2z + T3z
    j11, j21 = T1x + j12, T1z + j22
    w1 = v1
    w2 = v1 + v2
    w3 = w2 + v3
    x = P1x + P2x + P3x
    z = P1z + P2z + P3z
    xd = j11 * v1 + j12 * v2 + j13 * v3
    zd = j21 * v1 + j22 * v2 + j23 * v3
    jdx = -(P1x * w1 * w1 + P2x * w2 * w2 + P3x * w3 * w3)
    jdz = -(P1z * w1 * w1 + P2z * w2 * w2 + P3z * w3 * w3)
    cx = j12 * j23 - j13 * j22
    cy = j13 * j21 - j11 * j23
    cz = j11 * j22 - j12 * j21
    return (x, z, xd, zd, j11, j12, j13, j21, j22, j23, jdx, jdz, cx, cy, cz, P2x + P3x, P2z + P3z, P3x, P3z)


@ijit
def solve_rows(j11, j12, j13, j21, j22, j23, lam2, wx, wz):
    """``J* w`` with ``J* = Jᵀ (J Jᵀ + λ² I)⁻¹`` (``λ² = 0``: the pseudo-inverse ``J⁺``)."""
    ja = j11 * j11 + j12 * j12 + j13 * j13 + lam2
    jb = j11 * j21 + j12 * j22 + j13 * j23
    jd = j21 * j21 + j22 * j22 + j23 * j23 + lam2
    det = max(ja * jd - jb * jb, 1e-14)
    y1 = (jd * wx - jb * wz) / det
    y2 = (ja * wz - jb * wx) / det
    return j11 * y1 + j21 * y2, j12 * y1 + j22 * y2, j13 * y1 + j23 * y2


@ijit
def solve_jparse(j11, j12, j13, j21, j22, j23, g2, gain, wx, wz, y1, y2, y3):
    """``J_parse w`` (:mod:`redundant_env.control.jparse`) where ``σ2² < γ² σ1²`` (``g2 = γ²``),
    else ``(y1, y2, y3)`` (``J⁺ w``): ``Jᵀ (w / σ1² + (K / (γ² σ1²) − 1 / σ1²) P2 w)``, ``P2`` the
    projector on the near-singular direction ``(σ1² I − J Jᵀ) / (σ1² − σ2²)``."""
    ja = j11 * j11 + j12 * j12 + j13 * j13
    jb = j11 * j21 + j12 * j22 + j13 * j23
    jd = j21 * j21 + j22 * j22 + j23 * j23
    half = 0.5 * (ja - jd)
    rad = math.sqrt(half * half + jb * jb)
    s1 = 0.5 * (ja + jd) + rad
    floor = g2 * s1
    near = (g2 > 0.0) & (0.5 * (ja + jd) - rad < floor)
    safe_s1 = s1 if s1 > 0.0 else 1.0
    c = (gain / floor - 1.0 / safe_s1) if near else 0.0
    ir = 0.5 / rad if rad > 0.0 else 0.0
    p1 = ((s1 - ja) * wx - jb * wz) * ir
    p2 = ((s1 - jd) * wz - jb * wx) * ir
    u1 = wx / safe_s1 + c * p1
    u2 = wz / safe_s1 + c * p2
    r1 = j11 * u1 + j21 * u2
    r2 = j12 * u1 + j22 * u2
    r3 = j13 * u1 + j23 * u2
    return (r1 if near else y1), (r2 if near else y2), (r3 if near else y3)


@ijit
def control(C1, S1, C2, S2, C3, S3, v1, v2, v3, t, T, M, C, s, wix, wiz):
    """Computed torque with the null-space servo for one arm (trig of the absolute angles in),
    branch-free: ``(τ_cmd (3), e (2), h, x (2), x_d (2))`` with the model ``M``'s geometry;
    ``(wix, wiz)`` is added to ``w`` (the integral term ``K_i ∫e``, m/s²; 0 without one)."""
    (x, z, xd, zd, j11, j12, j13, j21, j22, j23, jdx, jdz, cx, cy, cz, _t2x, _t2z, _t3x, _t3z) = kin(
        C1, S1, C2, S2, C3, S3, v1, v2, v3, M
    )
    h = math.sqrt(cx * cx + cy * cy + cz * cz)
    xdx, xdz, vdx, vdz, adx, adz, _c, _s = path(T, t)
    ex, ez = xdx - x, xdz - z
    wx = adx + C[_KV] * (vdx - xd) + C[_KP] * ex + wix - jdx
    wz = adz + C[_KV] * (vdz - zd) + C[_KP] * ez + wiz - jdz
    # damped least squares below h_t: λ² = λ²_max (1 - h/h_t)²
    u = 1.0 - h / C[_DLS_H]
    lam2 = C[_DLS_L2] * u * u if h < C[_DLS_H] else 0.0
    y1, y2, y3 = solve_rows(j11, j12, j13, j21, j22, j23, lam2, wx, wz)
    # J-PARSE in J⁺'s place where near-singular (γ² > 0; the controller's option)
    y1, y2, y3 = solve_jparse(j11, j12, j13, j21, j22, j23, C[_JPG2], C[_JPK], wx, wz, y1, y2, y3)
    # null-space servo (off where h is 0 and n undefined)
    ih = 1.0 / h if h > 1e-12 else 0.0
    n1, n2, n3 = cx * ih, cy * ih, cz * ih
    k = C[_KN] * (s - (n1 * v1 + n2 * v2 + n3 * v3))
    a1 = y1 + n1 * k
    a2 = y2 + n2 * k
    a3 = y3 + n3 * k
    A11, A12, A13, A22, A23, A33, b1, b2, b3 = dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, M)
    tc1 = A11 * a1 + A12 * a2 + A13 * a3 + b1
    tc2 = A12 * a1 + A22 * a2 + A23 * a3 + b2
    tc3 = A13 * a1 + A23 * a2 + A33 * a3 + b3
    return tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz


@ijit
def n_dot_dc(d11, d12, d13, d21, d22, d23, j11, j12, j13, j21, j22, j23, n1, n2, n3):
    """``n · ∂(r1 × r2)`` for the Jacobian rows ``r`` and their derivative rows ``d``."""
    dcx = (d12 * j23 - d13 * j22) + (j12 * d23 - j13 * d22)
    dcy = (d13 * j21 - d11 * j23) + (j13 * d21 - j11 * d23)
    dcz = (d11 * j22 - d12 * j21) + (j11 * d22 - j12 * d21)
    return n1 * dcx + n2 * dcy + n3 * dcz


@ijit
def null_space_gradient(x, z, j11, j12, j13, j21, j22, j23, cx, cy, cz, t2x, t2z, t3x, t3z):
    """``(h, n (3), n·∇h)`` from :func:`kin`'s outputs: ``h = |r1 × r2|``, ``n = (r1 × r2) / h``
    (0 where ``h`` is 0) and ``n·∇h = Σ_i n_i (n · ∂c/∂q_i)`` with ``∂J[:, j]/∂q_i =
    −tail_max(i, j)`` (``tail_1 = x``, ``tail_2 = P2 + P3``, ``tail_3 = P3``)."""
    h = math.sqrt(cx * cx + cy * cy + cz * cz)
    ih = 1.0 / h if h > 1e-12 else 0.0
    n1, n2, n3 = cx * ih, cy * ih, cz * ih
    g1 = n_dot_dc(-x, -t2x, -t3x, -z, -t2z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
    g2 = n_dot_dc(-t2x, -t2x, -t3x, -t2z, -t2z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
    g3 = n_dot_dc(-t3x, -t3x, -t3x, -t3z, -t3z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
    return h, n1, n2, n3, n1 * g1 + n2 * g2 + n3 * g3


@ijit
def features(q1, q2, q3, v1, v2, v3, t, T, M, C):
    """The observation's SI features of one arm: ``sin q, cos q, q̇, e, ė, sin θ, cos θ, h, n,
    n·∇h, nᵀq̇``, each joint's position in its range and the path preview ``x_d(t + k Δ)``,
    ``k = 1 … 5`` (34 values, the fields of :data:`redundant_env.layout.OBS_V2` before its
    obstacle fields, which :func:`._clearance.obstacle_features` computes; the first 21 are
    :data:`~redundant_env.layout.OBS`, the first 24 :data:`~redundant_env.layout.OBS_V1`)."""
    C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
    (x, z, xd, zd, j11, j12, j13, j21, j22, j23, _jdx, _jdz, cx, cy, cz, t2x, t2z, t3x, t3z) = kin(
        C1, S1, C2, S2, C3, S3, v1, v2, v3, M
    )
    xdx, xdz, vdx, vdz, _ax, _az, cth, sth = path(T, t)
    h, n1, n2, n3, ndh = null_space_gradient(
        x, z, j11, j12, j13, j21, j22, j23, cx, cy, cz, t2x, t2z, t3x, t3z
    )
    c2, s2 = sincos(q2)
    c3, s3 = sincos(q3)
    p1 = path(T, t + _PV)
    p2 = path(T, t + 2.0 * _PV)
    p3 = path(T, t + 3.0 * _PV)
    p4 = path(T, t + 4.0 * _PV)
    p5 = path(T, t + 5.0 * _PV)
    return (
        S1, s2, s3, C1, c2, c3, v1, v2, v3,
        xdx - x, xdz - z, vdx - xd, vdz - zd, sth, cth, h, n1, n2, n3, ndh, n1 * v1 + n2 * v2 + n3 * v3,
        joint_range(q1, C[_QLO], C[_QHI]), joint_range(q2, C[_QLO + 1], C[_QHI + 1]),
        joint_range(q3, C[_QLO + 2], C[_QHI + 2]),
        p1[0], p1[1], p2[0], p2[1], p3[0], p3[1], p4[0], p4[1], p5[0], p5[1],
    )  # fmt: skip
