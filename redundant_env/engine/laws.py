"""Self-motion laws compiled like the engine's step, over a batch of arms (numba; importing this
module imports numba).

The paper claims that its ANFIS is cheaper than computing the manipulability gradient online.
Measured through Python (a policy's ``act`` on an observation) that claim compares numpy against
PyTorch overhead, not the two computations. Here both are written the way the engine's kernel
is, per arm, from the state, at the control rate, with the same compiler flags:

* :func:`gradient_law` — the multi-criterion gradient projection of
  :class:`baselines.policies.MultiCriterionPolicy` (``k = 0``: the paper's analytic gradient):
  trig, kinematics, ``n``, ``n·∇h`` in closed form (the observation's formulas) and the
  joint-range term, ``s = α (n·∇h − h_max Σ_j c_j n_j u_j)``;
* :func:`anfis_law` — a two-input first-order TSK ANFIS with generalised-bell sets
  (:class:`anfis.policy.V1Policy`'s net): memberships, grid-partition strengths, normalisation,
  consequents.

``benchmarks/self_motion_cost.py`` times them on the same states; ``tests/test_suite.py``
checks both against the Python policies.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import vjit
from ._scalar import joint_range, kin, n_dot_dc, trig

__all__ = ["anfis_law", "gradient_law"]


@vjit
def gradient_law(q, M, alpha, h_max, c, lo, hi, s_max, out):
    """``out[i] = clip(α (n·∇h − h_max Σ_j c_j n_j u_j), ±s_max)`` (rad/s) for the
    configurations ``q`` (K, 3) of a robot row ``M``; ``c`` (3,) the joint-range weights,
    ``lo``, ``hi`` (3,) the joint limits (rad)."""
    for i in range(q.shape[0]):
        q1, q2, q3 = q[i, 0], q[i, 1], q[i, 2]
        C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
        (x, z, _xd, _zd, j11, j12, j13, j21, j22, j23, _jx, _jz, cx, cy, cz, t2x, t2z, t3x, t3z) = kin(
            C1, S1, C2, S2, C3, S3, 0.0, 0.0, 0.0, M
        )
        h = math.sqrt(cx * cx + cy * cy + cz * cz)
        ih = 1.0 / h if h > 1e-12 else 0.0
        n1, n2, n3 = cx * ih, cy * ih, cz * ih
        g1 = n_dot_dc(-x, -t2x, -t3x, -z, -t2z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
        g2 = n_dot_dc(-t2x, -t2x, -t3x, -t2z, -t2z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
        g3 = n_dot_dc(-t3x, -t3x, -t3x, -t3z, -t3z, -t3z, j11, j12, j13, j21, j22, j23, n1, n2, n3)
        ndh = n1 * g1 + n2 * g2 + n3 * g3
        lim = (
            c[0] * n1 * joint_range(q1, lo[0], hi[0])
            + c[1] * n2 * joint_range(q2, lo[1], hi[1])
            + c[2] * n3 * joint_range(q3, lo[2], hi[2])
        )
        s = alpha * (ndh - h_max * lim)
        out[i] = min(max(s, -s_max), s_max)


@vjit
def anfis_law(x, lo, hi, a1, b1, c1, a2, b2, c2, theta, s_max, out):
    """``out[i]`` = the net's output (rad/s, clipped to ±s_max) at ``x[i] = (x1, x2)``: inputs
    scaled by ``(x − lo) / (hi − lo)``, bell sets ``1 / (1 + ((z − c)/a)^(2b))`` (``a1, b1,
    c1`` of input 1, ``a2, b2, c2`` of input 2), rule ``r = k1 · m2 + k2`` with consequents
    ``theta[r] = (p0, p1, p2)``."""
    m1, m2 = a1.shape[0], a2.shape[0]
    mu1 = np.empty(m1)
    mu2 = np.empty(m2)
    for i in range(x.shape[0]):
        z1 = (x[i, 0] - lo[0]) / (hi[0] - lo[0])
        z2 = (x[i, 1] - lo[1]) / (hi[1] - lo[1])
        for k in range(m1):
            u = (z1 - c1[k]) / a1[k]
            mu1[k] = 1.0 / (1.0 + (u * u) ** b1[k])
        for k in range(m2):
            u = (z2 - c2[k]) / a2[k]
            mu2[k] = 1.0 / (1.0 + (u * u) ** b2[k])
        num = 0.0
        den = 0.0
        for k1 in range(m1):
            for k2 in range(m2):
                w = mu1[k1] * mu2[k2]
                r = k1 * m2 + k2
                num += w * (theta[r, 0] + theta[r, 1] * z1 + theta[r, 2] * z2)
                den += w
        s = num / max(den, 1e-300)
        out[i] = min(max(s, -s_max), s_max)
