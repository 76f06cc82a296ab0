"""Compiled kernels for the environment's hot loop (numba), with the same algorithm as the core.

One call advances ``K`` independent arms by ``n_sub`` control steps of ``dt``: at each step the
computed-torque controller with the null-space servo (:mod:`redundant_env.control`) computes the
torque from the state, the plant is integrated by RK4 with the torque held
(:func:`redundant_env.simulate.rk4_step`), and per-step metrics are accumulated. The formulas are
the closed forms of ``docs/dynamics.md`` written out in scalars; ``tests/test_env_kernels.py``
checks them against the numpy core to 1e-9.

The arms are advanced in blocks of :data:`BLOCK` by a loop that LLVM vectorises across arms
(SIMD: 4 arms per instruction with AVX2): the block's state and parameters sit in one scratch
array with a compile-time row stride, the loop body has no branches (per-arm masks and selects)
and no libm calls (:func:`_sincos`). An arm computes the same bits in a SIMD lane as in the scalar
remainder loop, so a vector env reproduces single envs exactly (tested).

Parameters travel as flat float64 rows (:func:`pack_params`, :func:`pack_controller`) so that
every sub-environment can have its own plant, model and task.

If numba is missing, or ``REDUNDANT_PUMA_NO_NUMBA=1`` is set, :data:`HAVE_NUMBA` is False and the
environment uses the numpy implementation in :mod:`redundant_env._batch` instead.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from .params import PumaParams

__all__ = [
    "BLOCK",
    "CTRL_SIZE",
    "HAVE_NUMBA",
    "METRIC_SIZE",
    "PARAM_SIZE",
    "STATUS_JOINT_LIMIT",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "STATUS_TORQUE",
    "STATUS_TRACKING",
    "advance",
    "advance_parallel",
    "first_call",
    "observe",
    "pack_controller",
    "pack_params",
    "resolved_rate_rk4",
    "task_row",
]

_prange: Any  # numba.prange, or range without numba
try:  # pragma: no cover - exercised through HAVE_NUMBA
    if os.environ.get("REDUNDANT_PUMA_NO_NUMBA", "") == "1":
        raise ImportError("disabled by REDUNDANT_PUMA_NO_NUMBA=1")
    import numba

    HAVE_NUMBA = True
    # fastmath without "nnan"/"ninf": the finiteness checks below must stay meaningful
    _FM = {"contract", "arcp", "reassoc", "nsz"}
    _jit = numba.njit(cache=True, nogil=True, fastmath=_FM)
    # the SIMD block kernel: no reassociation (a lane computes exactly what the scalar remainder
    # loop computes, so results do not depend on an arm's position in its block) and numpy's
    # error model (no zero-division branches in the loop body)
    _FMV = {"contract", "nsz"}
    _vjit = numba.njit(cache=True, nogil=True, fastmath=_FMV, error_model="numpy")
    _pjit = numba.njit(cache=True, nogil=True, parallel=True, fastmath=_FMV, error_model="numpy")
    # helpers inlined into their callers (compiled with the caller's flags; the flags here are
    # those of a direct call from Python, as in the tests)
    _ijit = numba.njit(cache=True, nogil=True, fastmath=_FMV, error_model="numpy", inline="always")
    _prange = numba.prange
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def _jit(f):
        return f

    _pjit = _vjit = _ijit = _jit
    _prange = range


#: Seconds a kernel's first call may take before :func:`first_call` says it is compiling.
ANNOUNCE_AFTER_S = 2.0
_WARM: set[str] = set()


@contextlib.contextmanager
def first_call(name: str) -> Iterator[None]:
    """Around a call of the kernel ``name``: the first call in a process compiles it (numba: 25 s
    for all kernels on an idle 2-core machine, up to 2 min on a loaded one) or loads it from
    numba's cache (about a second).
    If it is still running after :data:`ANNOUNCE_AFTER_S`, one line on stderr says what is
    happening, and one more when it is done. Later calls pass straight through."""
    if name in _WARM or not HAVE_NUMBA:
        yield
        return
    done = threading.Event()
    shown: list[float] = []
    t0 = time.perf_counter()

    def announce() -> None:
        if not done.wait(ANNOUNCE_AFTER_S):
            shown.append(t0)
            print(
                f"redundant_env: compiling the numba kernels ({name}) on first use; this takes 20 s to "
                "2 min, once: numba caches them for later runs ...",
                file=sys.stderr,
                flush=True,
            )

    watcher = threading.Thread(target=announce, daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()
        _WARM.add(name)
        if shown:
            print(
                f"redundant_env: {name} ready after {time.perf_counter() - t0:.0f} s",
                file=sys.stderr,
                flush=True,
            )


# ---------------------------------------------------------------- packed layouts
# params row: geometry, lumped inertia constants, motor, friction, gravity, torque limits
PARAM_SIZE = 29
# controller row: kp, kv, kn, lambda_max^2 (DLS), h_threshold (DLS), saturate, torque factor,
# max tracking error, joint limits lo/hi (6)
CTRL_SIZE = 14
# metrics row: sum|tau| (3), sum of normalised tau^2, peak |tau_cmd| (3), saturated steps,
# sum|e_x|, sum|e_z|, sum |e|^2, max |e|, min h (0 if no step ran), steps run
METRIC_SIZE = 14

STATUS_OK = 0
STATUS_TORQUE = 1
STATUS_TRACKING = 2
STATUS_NONFINITE = 3
STATUS_JOINT_LIMIT = 4


def pack_params(p: PumaParams) -> np.ndarray:
    """The flat row of a :class:`PumaParams` used by the kernels (layout in the source)."""
    k = p.constants
    row = np.concatenate(
        [
            [p.a2, p.a3, p.d4, p.d6],
            k.J,
            k.p,
            k.r,
            k.w.reshape(-1),
            k.motor,
            p.viscous_friction,
            [p.gravity],
            p.torque_limits,
        ]
    ).astype(np.float64)
    assert row.shape == (PARAM_SIZE,)
    return row


def task_row(task) -> np.ndarray:
    """``(centre x, centre z, radius, ω, phase0)`` of a :class:`~redundant_env.task.CircleTask`."""
    return np.array([task.center[0], task.center[1], task.radius, task.omega, task.phase0])


def pack_controller(
    kp: float,
    kv: float,
    kn: float,
    dls_lambda_max: float,
    dls_threshold: float,
    saturate: bool,
    torque_factor: float,
    max_error: float,
    joint_limits: tuple[tuple[float, float], ...] | None,
) -> np.ndarray:
    """The flat controller/termination row (``inf`` disables a bound)."""
    lims = [(-math.inf, math.inf)] * 3 if joint_limits is None else list(joint_limits)
    row = np.array(
        [
            kp,
            kv,
            kn,
            dls_lambda_max**2,
            dls_threshold,
            1.0 if saturate else 0.0,
            torque_factor,
            max_error,
            lims[0][0],
            lims[1][0],
            lims[2][0],
            lims[0][1],
            lims[1][1],
            lims[2][1],
        ],
        dtype=np.float64,
    )
    return row


@_ijit
def _dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, P):
    """``A`` (6 unique entries) and the bias ``c + g + B q̇`` of one arm, from the sines and
    cosines of the absolute angles ``φ_k`` (relative angles by angle-difference identities)."""
    c2, s2 = C2 * C1 + S2 * S1, S2 * C1 - C2 * S1  # q2 = φ2 - φ1
    c3, s3 = C3 * C2 + S3 * S2, S3 * C2 - C3 * S2  # q3 = φ3 - φ2
    c23, s23 = C3 * C1 + S3 * S1, S3 * C1 - C3 * S1  # q2 + q3 = φ3 - φ1
    J1, J2, J3 = P[4], P[5], P[6]
    m12 = P[7] * c2 + P[10] * s2
    m13 = P[8] * c23 + P[11] * s23
    m23 = P[9] * c3 + P[12] * s3
    a22 = J2 + J3 + 2.0 * m23 + P[20]
    a33 = J3 + P[21]
    a23 = m23 + J3
    a13 = m13 + m23 + J3
    a12 = J2 + J3 + m12 + m13 + 2.0 * m23
    a11 = J1 + J2 + J3 + 2.0 * (m12 + m13 + m23) + P[19]
    d12 = P[7] * s2 - P[10] * c2
    d13 = P[8] * s23 - P[11] * c23
    d23 = P[9] * s3 - P[12] * c3
    w1 = v1
    w2 = v1 + v2
    w3 = w2 + v3
    f1, f2, f3 = w1 * w1, w2 * w2, w3 * w3
    cb1 = d12 * f2 + d13 * f3
    cb2 = -d12 * f1 + d23 * f3
    cb3 = -d13 * f1 - d23 * f2
    g = P[25]
    G1 = -g * (P[13] * C1 + P[14] * S1)
    G2 = -g * (P[15] * C2 + P[16] * S2)
    G3 = -g * (P[17] * C3 + P[18] * S3)
    b3 = -cb3 + G3 + P[24] * v3
    b2 = -(cb2 + cb3) + G2 + G3 + P[23] * v2
    b1 = -(cb1 + cb2 + cb3) + G1 + G2 + G3 + P[22] * v1
    return a11, a12, a13, a22, a23, a33, b1, b2, b3


@_ijit
def _fd(C1, S1, C2, S2, C3, S3, v1, v2, v3, t1, t2, t3, P):
    """Forward dynamics ``A⁻¹ (tau - c - g - B q̇)`` of one arm, in scalars."""
    a11, a12, a13, a22, a23, a33, b1, b2, b3 = _dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, P)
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


@_ijit
def _trig(q1, q2, q3):
    """cos and sin of the absolute angles ``φ1 = q1``, ``φ2 = q1 + q2``, ``φ3 = φ2 + q3``."""
    p2 = q1 + q2
    p3 = p2 + q3
    return math.cos(q1), math.sin(q1), math.cos(p2), math.sin(p2), math.cos(p3), math.sin(p3)


@_ijit
def _kin(C1, S1, C2, S2, C3, S3, v1, v2, v3, P):
    """Tool point, velocity, Jacobian rows, ``J̇ q̇``, ``c = r1 × r2`` and the tails
    ``P2 + P3``, ``P3`` of one arm, from the sines and cosines of the absolute angles."""
    a2, a3, d4, d6 = P[0], P[1], P[2], P[3]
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


# ---------------------------------------------------------------- the SIMD block kernel
# The arms are advanced in blocks of ``BLOCK``: a block's state and parameters are copied into
# one flat scratch array whose row stride is the compile-time constant ``BLOCK``, and each control
# step is one branch-free loop over the block's arms. With a constant stride LLVM can prove the
# rows disjoint without runtime alias checks, and with no calls (the polynomial ``_sincos``) and
# no branches (masks and selects) in the body, it vectorises the loop across arms (SIMD).
BLOCK = 32
_RQ = 0  # q (3 rows)
_RV = 3  # q̇ (3)
_RT = 6  # t
_RS = 7  # self-motion speed s
_RM = 8  # metrics (METRIC_SIZE rows)
_RST = _RM + METRIC_SIZE  # status: 0 running, > 0 ended in this call, -1 inactive arm
_RP = _RST + 1  # plant row (PARAM_SIZE)
_RMD = _RP + PARAM_SIZE  # controller's model row (PARAM_SIZE)
_RC = _RMD + PARAM_SIZE  # controller row (CTRL_SIZE)
_RTK = _RC + CTRL_SIZE  # task row (5)
_NROWS = _RTK + 5

# sin/cos: Cody–Waite reduction by π/2 and the fdlibm kernel polynomials on [-π/4, π/4]
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2
_PIO2_1T = 6.07710050650619224932e-11  # π/2 - _PIO2_1
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@_ijit
def _sincos(x):
    """``(cos x, sin x)`` without a libm call, branch-free (vectorisable); within 1e-15 of
    ``math.cos``/``math.sin`` for ``|x| < 1e3`` (``tests/test_env_kernels.py``)."""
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


@_ijit
def _trig_v(q1, q2, q3):
    """:func:`_trig` with :func:`_sincos`."""
    p2 = q1 + q2
    p3 = p2 + q3
    C1, S1 = _sincos(q1)
    C2, S2 = _sincos(p2)
    C3, S3 = _sincos(p3)
    return C1, S1, C2, S2, C3, S3


@_ijit
def _ld_params(W, o):
    """A packed params row from block scratch column ``o`` (stride ``BLOCK``), as a tuple."""
    b = BLOCK
    return (
        W[o], W[o + b], W[o + 2 * b], W[o + 3 * b], W[o + 4 * b], W[o + 5 * b], W[o + 6 * b],
        W[o + 7 * b], W[o + 8 * b], W[o + 9 * b], W[o + 10 * b], W[o + 11 * b], W[o + 12 * b],
        W[o + 13 * b], W[o + 14 * b], W[o + 15 * b], W[o + 16 * b], W[o + 17 * b], W[o + 18 * b],
        W[o + 19 * b], W[o + 20 * b], W[o + 21 * b], W[o + 22 * b], W[o + 23 * b], W[o + 24 * b],
        W[o + 25 * b], W[o + 26 * b], W[o + 27 * b], W[o + 28 * b],
    )  # fmt: skip


@_ijit
def _ld_ctrl(W, o):
    """A packed controller row from block scratch column ``o``, as a tuple."""
    b = BLOCK
    return (
        W[o], W[o + b], W[o + 2 * b], W[o + 3 * b], W[o + 4 * b], W[o + 5 * b], W[o + 6 * b],
        W[o + 7 * b], W[o + 8 * b], W[o + 9 * b], W[o + 10 * b], W[o + 11 * b], W[o + 12 * b],
        W[o + 13 * b],
    )  # fmt: skip


@_ijit
def _ld_task(W, o):
    """A task row from block scratch column ``o``, as a tuple."""
    b = BLOCK
    return W[o], W[o + b], W[o + 2 * b], W[o + 3 * b], W[o + 4 * b]


@_ijit
def _control(C1, S1, C2, S2, C3, S3, v1, v2, v3, t, task, M, C, s):
    """Computed torque with the null-space servo for one arm (trig of the absolute angles in),
    branch-free; returns the commanded torque, the tracking error and h (model geometry)."""
    (x, z, xd, zd, j11, j12, j13, j21, j22, j23, jdx, jdz, cx, cy, cz, _t2x, _t2z, _t3x, _t3z) = _kin(
        C1, S1, C2, S2, C3, S3, v1, v2, v3, M
    )
    h = math.sqrt(cx * cx + cy * cy + cz * cz)
    th = task[4] + task[3] * t
    cth, sth = _sincos(th)
    r, om = task[2], task[3]
    xdx, xdz = task[0] + r * cth, task[1] + r * sth
    vdx, vdz = -r * om * sth, r * om * cth
    adx, adz = -r * om * om * cth, -r * om * om * sth
    ex, ez = xdx - x, xdz - z
    wx = adx + C[1] * (vdx - xd) + C[0] * ex - jdx
    wz = adz + C[1] * (vdz - zd) + C[0] * ez - jdz
    # (damped) pseudo-inverse: J* = Jᵀ (J Jᵀ + λ² I)⁻¹, λ² = λ²_max (1 - h/h_t)² below h_t
    u = 1.0 - h / C[4]
    lam2 = C[3] * u * u if h < C[4] else 0.0
    ja = j11 * j11 + j12 * j12 + j13 * j13 + lam2
    jb = j11 * j21 + j12 * j22 + j13 * j23
    jd = j21 * j21 + j22 * j22 + j23 * j23 + lam2
    det = max(ja * jd - jb * jb, 1e-14)
    y1 = (jd * wx - jb * wz) / det
    y2 = (ja * wz - jb * wx) / det
    # null-space servo (off where h is 0 and n undefined)
    ih = 1.0 / h if h > 1e-12 else 0.0
    n1, n2, n3 = cx * ih, cy * ih, cz * ih
    k = C[2] * (s - (n1 * v1 + n2 * v2 + n3 * v3))
    a1 = j11 * y1 + j21 * y2 + n1 * k
    a2 = j12 * y1 + j22 * y2 + n2 * k
    a3 = j13 * y1 + j23 * y2 + n3 * k
    A11, A12, A13, A22, A23, A33, b1, b2, b3 = _dyn(C1, S1, C2, S2, C3, S3, v1, v2, v3, M)
    tc1 = A11 * a1 + A12 * a2 + A13 * a3 + b1
    tc2 = A12 * a1 + A22 * a2 + A23 * a3 + b2
    tc3 = A13 * a1 + A23 * a2 + A33 * a3 + b3
    return tc1, tc2, tc3, ex, ez, h


@_ijit
def _finite(x):
    """``True`` unless ``x`` is NaN or ±inf (a compare, no call)."""
    return abs(x) < np.inf


@_vjit
def _block_step(W, nb, dt):
    """One control step of the arms ``0 .. nb-1`` of a block scratch (see the row layout above):
    the controller, the metrics, the termination checks and one RK4 step with the torque held,
    masked per arm by its status. The loop is branch-free so that it vectorises."""
    B = BLOCK
    hd = 0.5 * dt
    s6 = dt / 6.0
    for j in range(nb):
        st = W[_RST * B + j]
        alive = st == 0.0
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        v1, v2, v3 = W[_RV * B + j], W[(_RV + 1) * B + j], W[(_RV + 2) * B + j]
        ti = W[_RT * B + j]
        P = _ld_params(W, _RP * B + j)
        M = _ld_params(W, _RMD * B + j)
        C = _ld_ctrl(W, _RC * B + j)
        tk = _ld_task(W, _RTK * B + j)
        L1, L2, L3 = M[26], M[27], M[28]
        C1, S1, C2, S2, C3, S3 = _trig_v(q1, q2, q3)
        tc1, tc2, tc3, ex, ez, h = _control(C1, S1, C2, S2, C3, S3, v1, v2, v3, ti, tk, M, C, W[_RS * B + j])
        fin_tc = _finite(tc1) & _finite(tc2) & _finite(tc3)
        sat = C[5] > 0.5
        ta1 = min(max(tc1, -L1), L1) if sat else tc1
        ta2 = min(max(tc2, -L2), L2) if sat else tc2
        ta3 = min(max(tc3, -L3), L3) if sat else tc3
        e2 = ex * ex + ez * ez
        acc = alive & fin_tc  # this control step runs: its metrics count
        f = C[6]
        over_tau = (abs(tc1) > f * L1) | (abs(tc2) > f * L2) | (abs(tc3) > f * L3)
        over_e = e2 > C[7] * C[7]
        integ = acc & (not over_tau) & (not over_e)
        # RK4 with the torque held (computed in every lane, kept where ``integ``)
        k1a, k1b, k1c = _fd(C1, S1, C2, S2, C3, S3, v1, v2, v3, ta1, ta2, ta3, P)
        va1, va2, va3 = v1 + hd * k1a, v2 + hd * k1b, v3 + hd * k1c
        r = _trig_v(q1 + hd * v1, q2 + hd * v2, q3 + hd * v3)
        k2a, k2b, k2c = _fd(r[0], r[1], r[2], r[3], r[4], r[5], va1, va2, va3, ta1, ta2, ta3, P)
        vb1, vb2, vb3 = v1 + hd * k2a, v2 + hd * k2b, v3 + hd * k2c
        r = _trig_v(q1 + hd * va1, q2 + hd * va2, q3 + hd * va3)
        k3a, k3b, k3c = _fd(r[0], r[1], r[2], r[3], r[4], r[5], vb1, vb2, vb3, ta1, ta2, ta3, P)
        vc1, vc2, vc3 = v1 + dt * k3a, v2 + dt * k3b, v3 + dt * k3c
        r = _trig_v(q1 + dt * vb1, q2 + dt * vb2, q3 + dt * vb3)
        k4a, k4b, k4c = _fd(r[0], r[1], r[2], r[3], r[4], r[5], vc1, vc2, vc3, ta1, ta2, ta3, P)
        n1 = q1 + s6 * (v1 + 2.0 * va1 + 2.0 * vb1 + vc1)
        n2 = q2 + s6 * (v2 + 2.0 * va2 + 2.0 * vb2 + vc2)
        n3 = q3 + s6 * (v3 + 2.0 * va3 + 2.0 * vb3 + vc3)
        u1 = v1 + s6 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        u2 = v2 + s6 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
        u3 = v3 + s6 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
        fin_n = _finite(n1) & _finite(n2) & _finite(n3) & _finite(u1) & _finite(u2) & _finite(u3)
        upd = integ & fin_n
        out_lim = (n1 < C[8]) | (n2 < C[9]) | (n3 < C[10]) | (n1 > C[11]) | (n2 > C[12]) | (n3 > C[13])
        # status of this step (the first failing check wins, as in the core's order)
        new = 0.0
        new = 4.0 if out_lim else new
        new = 3.0 if not fin_n else new
        new = 2.0 if over_e else new
        new = 1.0 if over_tau else new
        new = 3.0 if not fin_tc else new
        W[_RST * B + j] = new if alive else st
        W[_RQ * B + j] = n1 if upd else q1
        W[(_RQ + 1) * B + j] = n2 if upd else q2
        W[(_RQ + 2) * B + j] = n3 if upd else q3
        W[_RV * B + j] = u1 if upd else v1
        W[(_RV + 1) * B + j] = u2 if upd else v2
        W[(_RV + 2) * B + j] = u3 if upd else v3
        W[_RT * B + j] = ti + dt if upd else ti
        # metrics of this control step (state before the step, torque during it)
        o = _RM * B + j
        one = 1.0 if acc else 0.0
        W[o] += one * abs(ta1)
        W[o + B] += one * abs(ta2)
        W[o + 2 * B] += one * abs(ta3)
        w1, w2, w3 = ta1 / L1, ta2 / L2, ta3 / L3
        W[o + 3 * B] += one * ((w1 * w1 + w2 * w2 + w3 * w3) / 3.0)
        W[o + 4 * B] = max(W[o + 4 * B], abs(tc1)) if acc else W[o + 4 * B]
        W[o + 5 * B] = max(W[o + 5 * B], abs(tc2)) if acc else W[o + 5 * B]
        W[o + 6 * B] = max(W[o + 6 * B], abs(tc3)) if acc else W[o + 6 * B]
        W[o + 7 * B] += one if (ta1 != tc1) | (ta2 != tc2) | (ta3 != tc3) else 0.0
        W[o + 8 * B] += one * abs(ex)
        W[o + 9 * B] += one * abs(ez)
        W[o + 10 * B] += one * e2
        W[o + 11 * B] = max(W[o + 11 * B], math.sqrt(e2)) if acc else W[o + 11 * B]
        W[o + 12 * B] = min(W[o + 12 * B], h) if acc else W[o + 12 * B]
        W[o + 13 * B] += one


@_vjit
def _advance_block(i0, nb, q, qd, t, s, task, plant, model, ctrl, n_sub, dt, active, metrics, status):
    """Advance arms ``i0 .. i0+nb-1`` (``nb <= BLOCK``) through a block scratch."""
    B = BLOCK
    W = np.empty(_NROWS * B)
    for j in range(nb):
        i = i0 + j
        for k in range(3):
            W[(_RQ + k) * B + j] = q[i, k]
            W[(_RV + k) * B + j] = qd[i, k]
        W[_RT * B + j] = t[i]
        W[_RS * B + j] = s[i]
        for k in range(METRIC_SIZE):
            W[(_RM + k) * B + j] = 0.0
        W[(_RM + 12) * B + j] = np.inf  # min h
        W[_RST * B + j] = 0.0 if active[i] else -1.0
        for k in range(PARAM_SIZE):
            W[(_RP + k) * B + j] = plant[i, k]
            W[(_RMD + k) * B + j] = model[i, k]
        for k in range(CTRL_SIZE):
            W[(_RC + k) * B + j] = ctrl[i, k]
        for k in range(5):
            W[(_RTK + k) * B + j] = task[i, k]
    for _ in range(n_sub):
        _block_step(W, nb, dt)
    for j in range(nb):
        i = i0 + j
        if not active[i]:
            continue
        for k in range(3):
            q[i, k] = W[(_RQ + k) * B + j]
            qd[i, k] = W[(_RV + k) * B + j]
        t[i] = W[_RT * B + j]
        for k in range(METRIC_SIZE):
            metrics[i, k] = W[(_RM + k) * B + j]
        if metrics[i, 13] == 0.0:
            metrics[i, 12] = 0.0  # no control step ran: no h to report
        status[i] = int(W[_RST * B + j])


@_vjit
def advance(q, qd, t, s, task, plant, model, ctrl, n_sub, dt, active, metrics, status):
    """Advance every active arm by up to ``n_sub`` control steps of ``dt`` in place (``q``,
    ``qd``, ``t``); fill ``metrics`` and ``status`` (an arm stops at its first failing check)."""
    n = q.shape[0]
    for b in range((n + BLOCK - 1) // BLOCK):
        i0 = b * BLOCK
        _advance_block(
            i0, min(BLOCK, n - i0), q, qd, t, s, task, plant, model, ctrl, n_sub, dt, active, metrics, status
        )


@_pjit
def advance_parallel(q, qd, t, s, task, plant, model, ctrl, n_sub, dt, active, metrics, status):
    """:func:`advance` with the blocks spread over threads (worth it from a few blocks)."""
    n = q.shape[0]
    for b in _prange((n + BLOCK - 1) // BLOCK):
        i0 = b * BLOCK
        _advance_block(
            i0, min(BLOCK, n - i0), q, qd, t, s, task, plant, model, ctrl, n_sub, dt, active, metrics, status
        )


@_jit
def observe(q, qd, t, task, model, out):
    """Fill ``out[i]`` with the 21 observation features of arm ``i`` (see ``env.py``)."""
    for i in range(q.shape[0]):
        M = model[i]
        tk = task[i]
        q1, q2, q3 = q[i, 0], q[i, 1], q[i, 2]
        v1, v2, v3 = qd[i, 0], qd[i, 1], qd[i, 2]
        C1, S1, C2, S2, C3, S3 = _trig(q1, q2, q3)
        (x, z, xd, zd, j11, j12, j13, j21, j22, j23, _jdx, _jdz, cx, cy, cz, t2x, t2z, t3x, t3z) = _kin(
            C1, S1, C2, S2, C3, S3, v1, v2, v3, M
        )
        h = math.sqrt(cx * cx + cy * cy + cz * cz)
        th = tk[4] + tk[3] * t[i]
        cth, sth = math.cos(th), math.sin(th)
        r, om = tk[2], tk[3]
        ex = tk[0] + r * cth - x
        ez = tk[1] + r * sth - z
        evx = -r * om * sth - xd
        evz = r * om * cth - zd
        n1 = n2 = n3 = 0.0
        ndh = 0.0
        if h > 1e-12:
            n1, n2, n3 = cx / h, cy / h, cz / h
            # ∂J[:, j]/∂q_i = -tail_{max(i,j)}: tail_1 = x, tail_2 = P2 + P3, tail_3 = P3
            tx = (x, t2x, t3x)
            tz = (z, t2z, t3z)
            g = 0.0
            for ii in range(3):
                # rows of ∂J/∂q_ii
                d11 = -tx[max(ii, 0)]
                d12 = -tx[max(ii, 1)]
                d13 = -tx[max(ii, 2)]
                d21 = -tz[max(ii, 0)]
                d22 = -tz[max(ii, 1)]
                d23 = -tz[max(ii, 2)]
                # dc = dr1 × r2 + r1 × dr2
                dcx = (d12 * j23 - d13 * j22) + (j12 * d23 - j13 * d22)
                dcy = (d13 * j21 - d11 * j23) + (j13 * d21 - j11 * d23)
                dcz = (d11 * j22 - d12 * j21) + (j11 * d22 - j12 * d21)
                gi = n1 * dcx + n2 * dcy + n3 * dcz
                nn = n1 if ii == 0 else (n2 if ii == 1 else n3)
                g += nn * gi
            ndh = g
        o = out[i]
        o[0], o[1], o[2] = math.sin(q1), math.sin(q2), math.sin(q3)
        o[3], o[4], o[5] = math.cos(q1), math.cos(q2), math.cos(q3)
        o[6], o[7], o[8] = v1, v2, v3
        o[9], o[10] = ex, ez
        o[11], o[12] = evx, evz
        o[13], o[14] = sth, cth
        o[15] = h
        o[16], o[17], o[18] = n1, n2, n3
        o[19] = ndh
        o[20] = n1 * v1 + n2 * v2 + n3 * v3


@_jit
def _rr_rate(q1, q2, q3, t, task, P):
    """Resolved-rate joint velocity ``J⁺ ẋ_d(t)`` of one arm."""
    C1, S1, C2, S2, C3, S3 = _trig(q1, q2, q3)
    (_x, _z, _xd, _zd, j11, j12, j13, j21, j22, j23, _jdx, _jdz, _cx, _cy, _cz, _t2x, _t2z, _t3x, _t3z) = (
        _kin(C1, S1, C2, S2, C3, S3, 0.0, 0.0, 0.0, P)
    )
    th = task[4] + task[3] * t
    r, om = task[2], task[3]
    vx, vz = -r * om * math.sin(th), r * om * math.cos(th)
    ja = j11 * j11 + j12 * j12 + j13 * j13
    jb = j11 * j21 + j12 * j22 + j13 * j23
    jd = j21 * j21 + j22 * j22 + j23 * j23
    det = ja * jd - jb * jb
    if det < 1e-14:
        det = 1e-14
    y1 = (jd * vx - jb * vz) / det
    y2 = (ja * vz - jb * vx) / det
    return j11 * y1 + j21 * y2, j12 * y1 + j22 * y2, j13 * y1 + j23 * y2


@_jit
def resolved_rate_rk4(q, t0, h, n_steps, task, P):
    """Integrate ``q̇ = J⁺ ẋ_d(t)`` from ``t0`` by ``n_steps`` RK4 steps of ``h`` (may be < 0)."""
    q1, q2, q3 = q[0], q[1], q[2]
    t = t0
    for _ in range(n_steps):
        a1, a2, a3 = _rr_rate(q1, q2, q3, t, task, P)
        b1, b2, b3 = _rr_rate(q1 + 0.5 * h * a1, q2 + 0.5 * h * a2, q3 + 0.5 * h * a3, t + 0.5 * h, task, P)
        c1, c2, c3 = _rr_rate(q1 + 0.5 * h * b1, q2 + 0.5 * h * b2, q3 + 0.5 * h * b3, t + 0.5 * h, task, P)
        d1, d2, d3 = _rr_rate(q1 + h * c1, q2 + h * c2, q3 + h * c3, t + h, task, P)
        q1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        q2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        q3 += h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        t += h
    out = np.empty(3)
    out[0], out[1], out[2] = q1, q2, q3
    return out
