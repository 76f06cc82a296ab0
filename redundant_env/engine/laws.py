"""The self-motion laws of :mod:`redundant_env.control.self_motion`, compiled (numba; importing
this module imports numba): the compiled backend's one implementation of each.

* :func:`gradient_speed`, :func:`anfis_speed` — the scalar forms at one arm's state; the engine's
  step inlines them (``Engine.step(..., law=...)``: the law evaluated at every control step);
* :func:`gradient_law`, :func:`anfis_law` — the same forms over a batch of states, with the same
  compiler flags. The paper claims that its ANFIS is cheaper than computing the manipulability
  gradient online; measured through Python (a policy's ``act``) that claim compares numpy
  against PyTorch overhead, not the two computations. ``benchmarks/self_motion_cost.py`` times
  these kernels on the same states; ``tests/test_suite.py`` checks them against the numpy forms
  (:meth:`~redundant_env.control.self_motion.SelfMotionLaw.speed`) and the Python policies.
"""

from __future__ import annotations

import numpy as np

from ..layout import CTRL
from ._jit import ijit, vjit
from ._scalar import joint_range, kin, null_space_gradient, trig

__all__ = ["anfis_law", "anfis_speed", "gradient_law", "gradient_speed"]

_QLO, _QHI = CTRL.start("q_lo"), CTRL.start("q_hi")

# A law's parameter row ``LP``: ``GradientLaw.row``, ``AnfisLaw.row``
# (:mod:`redundant_env.control.self_motion`, which documents the slots).


@ijit
def gradient_speed(q1, q2, q3, C1, S1, C2, S2, C3, S3, M, C, LP):
    """The multi-criterion gradient law ``clip(α (n·∇h − h_max Σ_j c_j n_j u_j), ±s_max)``
    (rad/s) at the configuration ``q`` (``c = 0``: the paper's analytic gradient)."""
    (x, z, _xd, _zd, j11, j12, j13, j21, j22, j23, _jx, _jz, cx, cy, cz, t2x, t2z, t3x, t3z) = kin(
        C1, S1, C2, S2, C3, S3, 0.0, 0.0, 0.0, M
    )
    _h, n1, n2, n3, ndh = null_space_gradient(
        x, z, j11, j12, j13, j21, j22, j23, cx, cy, cz, t2x, t2z, t3x, t3z
    )
    lim = (
        LP[2] * n1 * joint_range(q1, C[_QLO], C[_QHI])
        + LP[3] * n2 * joint_range(q2, C[_QLO + 1], C[_QHI + 1])
        + LP[4] * n3 * joint_range(q3, C[_QLO + 2], C[_QHI + 2])
    )
    v = LP[0] * (ndh - LP[1] * lim)
    return min(max(v, -LP[5]), LP[5])


@ijit
def anfis_speed(x1, x2, LP, S, j, stride):
    """A two-input first-order TSK ANFIS with generalised-bell sets at ``(x1, x2)``, clipped to
    ``±s_max`` (rad/s): memberships ``1 / (1 + ((z − c)/a)^(2b))`` of the scaled inputs, rule
    ``r = k_1 m_2 + k_2`` fired by the product, consequents ``θ_r · (1, z_1, z_2)``. ``S`` is
    scratch for the second input's memberships, at ``S[k stride + j]``."""
    z1 = (x1 - LP[1]) / (LP[2] - LP[1])
    z2 = (x2 - LP[3]) / (LP[4] - LP[3])
    m1, m2 = int(LP[5]), int(LP[6])
    o1 = 7
    o2 = o1 + 3 * m1
    ot = o2 + 3 * m2
    for k2 in range(m2):
        w = (z2 - LP[o2 + 2 * m2 + k2]) / LP[o2 + k2]
        S[k2 * stride + j] = 1.0 / (1.0 + (w * w) ** LP[o2 + m2 + k2])
    num = 0.0
    den = 0.0
    for k1 in range(m1):
        u = (z1 - LP[o1 + 2 * m1 + k1]) / LP[o1 + k1]
        mu1 = 1.0 / (1.0 + (u * u) ** LP[o1 + m1 + k1])
        for k2 in range(m2):
            mu = mu1 * S[k2 * stride + j]
            r = ot + 3 * (k1 * m2 + k2)
            num += mu * (LP[r] + LP[r + 1] * z1 + LP[r + 2] * z2)
            den += mu
    v = num / max(den, 1e-300)
    return min(max(v, -LP[0]), LP[0])


@vjit
def gradient_law(q, M, C, LP, out):
    """``out[i]``: the gradient law of the row ``LP`` (``GradientLaw.row``) at the
    configurations ``q`` (K, 3), robot row ``M``, controller row ``C`` (its joint limits)."""
    for i in range(q.shape[0]):
        C1, S1, C2, S2, C3, S3 = trig(q[i, 0], q[i, 1], q[i, 2])
        out[i] = gradient_speed(q[i, 0], q[i, 1], q[i, 2], C1, S1, C2, S2, C3, S3, M, C, LP)


@vjit
def anfis_law(x, LP, out):
    """``out[i]``: the ANFIS law of the row ``LP`` (``AnfisLaw.row``) at the inputs ``x[i] = (θ3, θ5)``."""
    S = np.empty(64)
    for i in range(x.shape[0]):
        out[i] = anfis_speed(x[i, 0], x[i, 1], LP, S, 0, 1)
