"""Closed-form kinematics of the planar PUMA 560 sub-chain, batched over leading dimensions.

Conventions (``docs/dynamics.md``): ``q = [θ2, θ3, θ5]`` (rad), ``x = [x, z]`` (m) in the arm's
vertical plane measured from the shoulder axis, ``z`` up. With ``φ1 = q1``, ``φ2 = q1 + q2``,
``φ3 = q1 + q2 + q3`` the tool point is ``x = P1(φ1) + P2(φ2) + P3(φ3)`` (paper eqs. 2-3) with

    P1 = a2 (cos φ1, -sin φ1)
    P2 = (a3 cos φ2 + d4 sin φ2, -a3 sin φ2 + d4 cos φ2)
    P3 = d6 (sin φ3, cos φ3)

Each ``P_k`` is a constant vector rotated by ``-φ_k``, so ``d²P_k/dφ_k² = -P_k``. Hence, in closed
form, column ``j`` of the Jacobian is ``Σ_{k≥j} dP_k/dφ_k``, ``∂J[:, j]/∂q_i = -Σ_{k≥max(i,j)} P_k``
and ``J̇ q̇ = -Σ_k P_k φ̇_k²``.

Manipulability (Yoshikawa, paper eq. 10): ``h = sqrt(det(J Jᵀ))``. For the 2×3 Jacobian with rows
``r1, r2`` the cross product ``c = r1 × r2`` spans the null space and ``|c| = h`` (Cauchy-Binet:
``det(J Jᵀ)`` is the sum of the squared 2×2 minors), so ``n = c / h`` is the unit null-space
direction and ``I - J⁺J = n nᵀ``. The gradient is ``∂h/∂q_i = n · ∂c/∂q_i`` with
``∂c/∂q_i = ∂r1/∂q_i × r2 + r1 × ∂r2/∂q_i`` — closed form, no finite differences.

Every function accepts ``q`` of shape ``(..., 3)`` and returns arrays with the same leading shape.
Inputs are validated: a wrong shape or a non-finite entry raises :class:`ValueError`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import PumaParams

__all__ = [
    "DEFAULT_PARAMS",
    "DET_FLOOR",
    "KinematicState",
    "as_joint_array",
    "as_real_array",
    "damped_pseudo_inverse",
    "find_singular_configuration",
    "forward_kinematics",
    "jacobian",
    "jacobian_derivative",
    "jacobian_dot_qd",
    "joint_positions",
    "kinematic_state",
    "link_terms",
    "manipulability",
    "manipulability_and_gradient",
    "manipulability_gradient",
    "max_manipulability",
    "minors",
    "null_space_direction",
    "pseudo_inverse",
]

DEFAULT_PARAMS = PumaParams()

#: ``det(J Jᵀ)`` is floored here (m⁴) inside :func:`pseudo_inverse`, so ``J⁺`` stays finite (if
#: huge) at an exact singularity; the torques it produces then saturate at the actuator limits.
DET_FLOOR = 1e-14

#: Below this manipulability (m²) the null-space direction is undefined and returned as zero.
H_FLOOR = 1e-12

Array = NDArray[np.float64]
_MAX_IJ = np.maximum.outer(np.arange(3), np.arange(3))  # max(i, j) for ∂J[:, j]/∂q_i


def as_real_array(x: ArrayLike, name: str, tail: tuple[int, ...] | None = None) -> Array:
    """``x`` as a finite float64 array; :class:`ValueError` naming ``name`` otherwise.

    Only real numbers are accepted: integers and floats (of any width). Complex values (which a
    float cast would truncate to their real part), booleans, strings and objects are refused,
    as is any NaN or infinity. ``tail`` is the required trailing shape (e.g. ``(3,)`` for
    joint vectors, ``(2, 3)`` for a Jacobian), any leading batch shape allowed.
    """
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise ValueError(f"{name} must be an array of real numbers, got {x!r}") from exc
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be real numbers (int or float), got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if tail is not None and (arr.ndim < len(tail) or arr.shape[arr.ndim - len(tail) :] != tail):
        want = ", ".join(["..."] + [str(k) for k in tail])
        raise ValueError(f"{name} must have shape ({want}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


def as_joint_array(q: ArrayLike, name: str = "q") -> Array:
    """``q`` as a float64 array of shape ``(..., 3)``; :class:`ValueError` if not, if
    non-finite or if not real (see :func:`as_real_array`)."""
    if type(q) is np.ndarray and q.dtype == np.float64 and q.ndim > 0 and q.shape[-1] == 3:
        if not np.all(np.isfinite(q)):  # the common case, without a copy or a dtype check
            raise ValueError(f"{name} must be finite, got {q!r}")
        return q
    return as_real_array(q, name, (3,))


def _p(params: PumaParams | None) -> PumaParams:
    return DEFAULT_PARAMS if params is None else params


def link_terms(q: ArrayLike, params: PumaParams | None = None) -> tuple[Array, Array]:
    """The per-body position terms ``P_k`` and their derivatives ``T_k = dP_k/dφ_k``.

    Returns two arrays of shape ``(..., 3, 2)``: index ``k`` (body) then ``(x, z)``, in m.
    """
    q = as_joint_array(q)
    p = _p(params)
    phi = np.cumsum(q, axis=-1)
    c, s = np.cos(phi), np.sin(phi)
    c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2]
    s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2]
    P = np.empty((*q.shape[:-1], 3, 2))
    T = np.empty((*q.shape[:-1], 3, 2))
    P[..., 0, 0] = p.a2 * c1
    P[..., 0, 1] = -p.a2 * s1
    P[..., 1, 0] = p.a3 * c2 + p.d4 * s2
    P[..., 1, 1] = -p.a3 * s2 + p.d4 * c2
    P[..., 2, 0] = p.d6 * s3
    P[..., 2, 1] = p.d6 * c3
    T[..., 0, 0] = -p.a2 * s1
    T[..., 0, 1] = -p.a2 * c1
    T[..., 1, 0] = -p.a3 * s2 + p.d4 * c2
    T[..., 1, 1] = -p.a3 * c2 - p.d4 * s2
    T[..., 2, 0] = p.d6 * c3
    T[..., 2, 1] = -p.d6 * s3
    return P, T


def joint_positions(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Shoulder, elbow, wrist and tool points, shape ``(..., 4, 2)``, m."""
    P, _ = link_terms(q, params)
    out = np.zeros((*P.shape[:-2], 4, 2))
    out[..., 1:, :] = np.cumsum(P, axis=-2)
    return out


def forward_kinematics(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Tool-point position ``x = [x, z]`` (paper eqs. 2-3), shape ``(..., 2)``, m."""
    P, _ = link_terms(q, params)
    return P.sum(axis=-2)


def _jacobian_from_T(T: Array) -> Array:
    # J[..., :, j] = sum_{k>=j} T_k ; reverse cumulative sum over the body index
    cols = np.cumsum(T[..., ::-1, :], axis=-2)[..., ::-1, :]  # (..., 3 cols, 2 rows)
    return np.swapaxes(cols, -1, -2)


def jacobian(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Jacobian ``J = ∂x/∂q``, shape ``(..., 2, 3)``, m/rad."""
    _, T = link_terms(q, params)
    return _jacobian_from_T(T)


def jacobian_derivative(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """``dJ[..., i, :, :] = ∂J/∂q_i``, shape ``(..., 3, 2, 3)``, m/rad².

    Closed form: ``∂J[:, j]/∂q_i = -Σ_{k ≥ max(i, j)} P_k``.
    """
    P, _ = link_terms(q, params)
    tail = np.cumsum(P[..., ::-1, :], axis=-2)[..., ::-1, :]  # tail[k] = sum_{m>=k} P_m
    dJ = -tail[..., _MAX_IJ, :]  # (..., i, j, row)
    return np.swapaxes(dJ, -1, -2)


def jacobian_dot_qd(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """``J̇(q, q̇) q̇`` in closed form, ``-Σ_k P_k φ̇_k²``, shape ``(..., 2)``, m/s²."""
    P, _ = link_terms(q, params)
    qd = as_joint_array(qd, "qd")
    phid = np.cumsum(qd, axis=-1)
    return -np.einsum("...kc,...k->...c", P, phid**2)


def pseudo_inverse(J: ArrayLike) -> Array:
    """Right pseudo-inverse ``J⁺ = Jᵀ (J Jᵀ)⁻¹`` (paper eq. 6) of a ``(..., 2, 3)`` Jacobian.

    The 2×2 inverse is explicit; ``det(J Jᵀ)`` is floored at :data:`DET_FLOOR` so the result is
    finite at an exact singularity. A non-finite or non-real ``J`` raises :class:`ValueError`.
    """
    return damped_pseudo_inverse(J, 0.0)


def damped_pseudo_inverse(J: ArrayLike, damping_sq: ArrayLike) -> Array:
    """Singularity-robust inverse ``J* = Jᵀ (J Jᵀ + λ² I)⁻¹`` (Nakamura & Hanafusa 1986;
    Wampler 1986) with ``damping_sq = λ²`` (m², >= 0, broadcast over the batch). ``λ = 0`` is
    :func:`pseudo_inverse`. The determinant is floored at :data:`DET_FLOOR`."""
    J = as_real_array(J, "J", (2, 3))
    lam2 = as_real_array(damping_sq, "damping_sq")
    if np.any(lam2 < 0):
        raise ValueError(f"damping_sq must be finite and >= 0, got {lam2!r}")
    r1, r2 = J[..., 0, :], J[..., 1, :]
    a = np.einsum("...i,...i->...", r1, r1) + lam2
    b = np.einsum("...i,...i->...", r1, r2)
    d = np.einsum("...i,...i->...", r2, r2) + lam2
    det = np.maximum(a * d - b * b, DET_FLOOR)
    # (J Jᵀ + λ² I)⁻¹ = [[d, -b], [-b, a]] / det ;  J* columns: Jᵀ times that
    col1 = (d[..., None] * r1 - b[..., None] * r2) / det[..., None]
    col2 = (a[..., None] * r2 - b[..., None] * r1) / det[..., None]
    return np.stack([col1, col2], axis=-1)


def minors(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """The three 2×2 minors of ``J``: ``Mn_i`` is the determinant with column ``i`` deleted.

    Shape ``(..., 3)``, m². ``r1 × r2 = (Mn_1, -Mn_2, Mn_3)`` and ``h² = Σ Mn_i²``; a singular
    configuration makes all three vanish (paper §3).
    """
    J = jacobian(q, params)
    c = np.cross(J[..., 0, :], J[..., 1, :])
    return c * np.array([1.0, -1.0, 1.0])


def manipulability(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Yoshikawa's manipulability ``h = sqrt(det(J Jᵀ))`` (paper eq. 10), shape ``(...)``, m²."""
    J = jacobian(q, params)
    return np.linalg.norm(np.cross(J[..., 0, :], J[..., 1, :]), axis=-1)


def manipulability_and_gradient(q: ArrayLike, params: PumaParams | None = None) -> tuple[Array, Array, Array]:
    """``(h, ∇h, n)``: manipulability (m²), its gradient (m²/rad, shape ``(..., 3)``) and the
    unit null-space direction ``n`` (shape ``(..., 3)``), in one pass of closed-form algebra.

    Paper eqs. 13-14 (read as ``∂h/∂q_i = ∂det(J Jᵀ)/∂q_i / (2h)``). Where ``h`` is below
    :data:`H_FLOOR` the gradient and ``n`` are undefined and returned as zeros.
    """
    P, T = link_terms(q, params)
    return _h_grad_n(P, _jacobian_from_T(T))


def _h_grad_n(P: Array, J: Array) -> tuple[Array, Array, Array]:
    r1, r2 = J[..., 0, :], J[..., 1, :]
    c = np.cross(r1, r2)
    h = np.linalg.norm(c, axis=-1)
    safe = h > H_FLOOR
    inv_h = np.where(safe, 1.0 / np.where(safe, h, 1.0), 0.0)
    n = c * inv_h[..., None]
    tail = np.cumsum(P[..., ::-1, :], axis=-2)[..., ::-1, :]
    dJ = np.swapaxes(-tail[..., _MAX_IJ, :], -1, -2)  # (..., i, row, col)
    dc = np.cross(dJ[..., 0, :], r2[..., None, :]) + np.cross(r1[..., None, :], dJ[..., 1, :])
    grad = np.einsum("...ik,...k->...i", dc, n)
    return h, grad, n


def manipulability_gradient(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Closed-form ``∇h`` (paper eqs. 13-14), shape ``(..., 3)``, m²/rad."""
    return manipulability_and_gradient(q, params)[1]


def null_space_direction(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Unit null-space direction ``n = (r1 × r2) / h``, ``J n = 0``, shape ``(..., 3)``.

    Its sign is fixed by the cross product; zero where ``h`` < :data:`H_FLOOR`.
    """
    return manipulability_and_gradient(q, params)[2]


def find_singular_configuration(
    q_guess: ArrayLike,
    params: PumaParams | None = None,
    tol: float = 1e-12,
    max_iter: int = 100,
) -> Array:
    """A configuration near ``q_guess`` where all three minors vanish, with ``q1`` held fixed.

    Gauss-Newton on the residual ``c(q) = r1 × r2`` over ``(q2, q3)`` with its closed-form
    Jacobian (``q1`` only rotates the arm, so singular configurations come in families along
    it). Raises :class:`RuntimeError` if ``h`` does not fall below ``tol`` (m²).
    """
    q = as_joint_array(q_guess, "q_guess").copy()
    if q.shape != (3,):
        raise ValueError(f"q_guess must have shape (3,), got {q.shape}")
    for _ in range(max_iter):
        J = jacobian(q, params)
        dJ = jacobian_derivative(q, params)
        c = np.cross(J[0], J[1])
        if np.linalg.norm(c) < tol:
            return q
        dc = np.cross(dJ[:, 0, :], J[1][None, :]) + np.cross(J[0][None, :], dJ[:, 1, :])  # (i, k)
        G = dc[1:].T  # (3 residuals, 2 unknowns)
        step, *_ = np.linalg.lstsq(G, -c, rcond=None)
        q[1:] += step
    h = float(manipulability(q, params))
    raise RuntimeError(f"singular-point search did not converge: h = {h:.3e} m² after {max_iter} steps")


def max_manipulability(params: PumaParams | None = None, grid: int = 73) -> tuple[float, Array]:
    """The workspace maximum of ``h`` and a configuration attaining it (``q1 = 0``).

    ``h`` does not depend on ``q1``; a grid over ``(q2, q3)`` is refined by gradient ascent with
    the closed-form gradient. Returns ``(h_max in m², q_star)``.
    """
    from scipy.optimize import minimize

    g = np.linspace(-np.pi, np.pi, grid)
    q2, q3 = np.meshgrid(g, g, indexing="ij")
    qs = np.stack([np.zeros_like(q2), q2, q3], axis=-1)
    hs = manipulability(qs, params)
    i = np.unravel_index(np.argmax(hs), hs.shape)
    x0 = qs[i][1:]

    def neg(v: Array) -> tuple[float, Array]:
        h, grad, _ = manipulability_and_gradient(np.array([0.0, v[0], v[1]]), params)
        return -float(h), -grad[1:]

    res = minimize(neg, x0, jac=True, method="BFGS", options={"gtol": 1e-12})
    q_star = np.array([0.0, res.x[0], res.x[1]])
    return float(manipulability(q_star, params)), q_star


class KinematicState(NamedTuple):
    """Everything the controller needs from one evaluation of the link terms.

    ``x`` (..., 2) m; ``xd`` (..., 2) m/s; ``J`` (..., 2, 3); ``J_pinv`` (..., 3, 2);
    ``Jdot_qd`` (..., 2) m/s²; ``h`` (...) m²; ``n`` (..., 3); ``grad_h`` (..., 3) m²/rad.
    """

    x: Array
    xd: Array
    J: Array
    J_pinv: Array
    Jdot_qd: Array
    h: Array
    n: Array
    grad_h: Array


def kinematic_state(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> KinematicState:
    """Tool position and velocity, ``J``, ``J⁺``, ``J̇ q̇``, ``h``, ``n`` and ``∇h`` in one pass."""
    q = as_joint_array(q)
    qd = as_joint_array(qd, "qd")
    P, T = link_terms(q, params)
    J = _jacobian_from_T(T)
    h, grad, n = _h_grad_n(P, J)
    phid = np.cumsum(qd, axis=-1)
    return KinematicState(
        x=P.sum(axis=-2),
        xd=np.einsum("...rj,...j->...r", J, qd),
        J=J,
        J_pinv=pseudo_inverse(J),
        Jdot_qd=-np.einsum("...kc,...k->...c", P, phid**2),
        h=h,
        n=n,
        grad_h=grad,
    )
