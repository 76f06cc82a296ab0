"""Self-motion laws compiled like the engine's step, over a batch of arms (numba; importing this
module imports numba).

The paper claims that its ANFIS is cheaper than computing the manipulability gradient online.
Measured through Python (a policy's ``act`` on an observation) that claim compares numpy against
PyTorch overhead, not the two computations. The engine evaluates either inside its step, at
every control step (``Engine.step(..., law=...)``), with the scalar forms of
:mod:`._scalar`; these batch kernels call the same forms for a batch of states, with the same
compiler flags:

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

import numpy as np

from ._jit import vjit
from ._scalar import anfis_speed, gradient_speed, trig

__all__ = ["anfis_law", "gradient_law"]


@vjit
def gradient_law(q, M, C, LP, out):
    """``out[i]``: the gradient law of the row ``LP`` (:func:`~redundant_env.engine.pack_gradient_law`)
    at the configurations ``q`` (K, 3), robot row ``M``, controller row ``C`` (its joint limits)."""
    for i in range(q.shape[0]):
        C1, S1, C2, S2, C3, S3 = trig(q[i, 0], q[i, 1], q[i, 2])
        out[i] = gradient_speed(q[i, 0], q[i, 1], q[i, 2], C1, S1, C2, S2, C3, S3, M, C, LP)


@vjit
def anfis_law(x, LP, out):
    """``out[i]``: the ANFIS law of the row ``LP`` (:func:`~redundant_env.engine.pack_anfis_law`)
    at the inputs ``x[i] = (θ3, θ5)``."""
    S = np.empty(64)
    for i in range(x.shape[0]):
        out[i] = anfis_speed(x[i, 0], x[i, 1], LP, S, 0, 1)
