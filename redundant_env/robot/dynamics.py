"""Closed-form rigid-body dynamics of the planar PUMA 560 sub-chain, batched.

``tau = A(q) q̈ + c(q, q̇) + g(q) + B q̇`` is the torque the actuators apply (N·m); ``g`` is the
gravity load ``∂V/∂q``, ``B`` the optional viscous friction. The derivation (Lagrange's equations
in absolute body angles, then mapped to the joint angles) is in ``docs/dynamics.md``; in short,
with ``Q12 = q2``, ``Q13 = q2 + q3``, ``Q23 = q3`` and the constants of
:class:`~redundant_env.robot.params.DynamicsConstants`:

* body-angle inertia ``M_jj = J_j``, ``M_jk = p_jk cos Q_jk + r_jk sin Q_jk`` (j < k),
  ``A = Lᵀ M L + diag(Jm G²)`` with ``L`` the lower-triangular matrix of ones;
* ``D_jk = p_jk sin Q_jk - r_jk cos Q_jk`` (``= -∂M_jk/∂Q_jk``), and with ``φ̇ = L q̇``
  the body-angle velocity products are ``c_β = (D12 φ̇2² + D13 φ̇3², -D12 φ̇1² + D23 φ̇3²,
  -D13 φ̇1² - D23 φ̇2²)`` and ``c = -Lᵀ c_β``;
* ``V = g Σ_k (w_k,v cos φ_k - w_k,u sin φ_k)``, ``G_k = ∂V/∂φ_k`` and ``g = Lᵀ G``.

The reflected motor inertias (AKB 1986, ``Jm G²``) are added to the diagonal of ``A``; the
gyroscopic coupling of each rotor with the link that carries it is neglected, as is usual.
All functions take ``q``, ``qd`` of shape ``(..., 3)`` and validate them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import as_joint_array
from .params import PumaParams

__all__ = [
    "coriolis_matrix",
    "dynamics_terms",
    "forward_dynamics",
    "friction_torque",
    "gravity_torque",
    "inertia_matrix",
    "inertia_matrix_derivative",
    "inverse_dynamics",
    "kinetic_energy",
    "potential_energy",
    "solve_spd3",
    "total_energy",
    "velocity_product",
]

Array = NDArray[np.float64]
_DEFAULT = PumaParams()


def _p(params: PumaParams | None) -> PumaParams:
    return _DEFAULT if params is None else params


def _pair_trig(q: Array) -> tuple[Array, Array]:
    """cos and sin of (Q12, Q13, Q23) = (q2, q2 + q3, q3), shape (..., 3)."""
    Q = np.stack([q[..., 1], q[..., 1] + q[..., 2], q[..., 2]], axis=-1)
    return np.cos(Q), np.sin(Q)


def _assemble(m12: Array, m13: Array, m23: Array, j1, j2, j3) -> Array:
    """``Lᵀ M L`` written out entry by entry (exactly symmetric): ``A_ij = Σ_{a≥i, b≥j} M_ab``."""
    shape = np.broadcast(m12, m13, m23).shape
    A = np.empty((*shape, 3, 3))
    A[..., 2, 2] = j3
    A[..., 1, 2] = A[..., 2, 1] = m23 + j3
    A[..., 1, 1] = j2 + j3 + 2.0 * m23
    A[..., 0, 2] = A[..., 2, 0] = m13 + m23 + j3
    A[..., 0, 1] = A[..., 1, 0] = j2 + j3 + m12 + m13 + 2.0 * m23
    A[..., 0, 0] = j1 + j2 + j3 + 2.0 * (m12 + m13 + m23)
    return A


def inertia_matrix(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Joint-space inertia matrix ``A(q)``, shape ``(..., 3, 3)``, kg·m². Symmetric, positive
    definite; depends on ``q2`` and ``q3`` only."""
    q = as_joint_array(q)
    k = _p(params).constants
    cq, sq = _pair_trig(q)
    M = k.p * cq + k.r * sq  # M12, M13, M23
    J1, J2, J3 = k.J
    A = _assemble(M[..., 0], M[..., 1], M[..., 2], J1, J2, J3)
    A[..., [0, 1, 2], [0, 1, 2]] += k.motor
    return A


def inertia_matrix_derivative(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """``dA[..., i, :, :] = ∂A/∂q_i`` in closed form, shape ``(..., 3, 3, 3)``, kg·m²/rad.

    ``∂M_jk/∂Q_jk = -D_jk``; ``Q12 = q2`` and ``Q13 = q2 + q3`` depend on ``q2``, ``Q13`` and
    ``Q23 = q3`` on ``q3``, nothing on ``q1``.
    """
    q = as_joint_array(q)
    k = _p(params).constants
    cq, sq = _pair_trig(q)
    dM = k.r * cq - k.p * sq
    zero = np.zeros(q.shape[:-1])
    out = np.zeros((*q.shape[:-1], 3, 3, 3))
    out[..., 1, :, :] = _assemble(dM[..., 0], dM[..., 1], zero, 0.0, 0.0, 0.0)
    out[..., 2, :, :] = _assemble(zero, dM[..., 1], dM[..., 2], 0.0, 0.0, 0.0)
    return out


def coriolis_matrix(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Coriolis/centrifugal matrix ``C(q, q̇)`` from the Christoffel symbols of ``A``.

    ``C_kj = Σ_i Γ_ijk q̇_i`` with ``Γ_ijk = ½ (∂A_kj/∂q_i + ∂A_ki/∂q_j - ∂A_ij/∂q_k)``, so that
    ``C q̇ = c(q, q̇)`` and ``Ȧ - 2C`` is skew-symmetric (passivity). Shape ``(..., 3, 3)``.
    """
    qd = as_joint_array(qd, "qd")
    dA = inertia_matrix_derivative(q, params)  # (..., i, a, b) = ∂A_ab/∂q_i
    # Γ[i, j, k] = ½ (dA[i, k, j] + dA[j, k, i] - dA[k, i, j])
    t1 = np.einsum("...ikj->...ijk", dA)
    t2 = np.einsum("...jki->...ijk", dA)
    t3 = np.einsum("...kij->...ijk", dA)
    gamma = 0.5 * (t1 + t2 - t3)
    return np.einsum("...ijk,...i->...kj", gamma, qd)


def velocity_product(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Coriolis and centrifugal torques ``c(q, q̇)``, shape ``(..., 3)``, N·m (closed form)."""
    q = as_joint_array(q)
    qd = as_joint_array(qd, "qd")
    k = _p(params).constants
    cq, sq = _pair_trig(q)
    D = k.p * sq - k.r * cq  # D12, D13, D23
    w2 = np.cumsum(qd, axis=-1) ** 2  # φ̇_k²
    D12, D13, D23 = D[..., 0], D[..., 1], D[..., 2]
    f1, f2, f3 = w2[..., 0], w2[..., 1], w2[..., 2]
    cb1 = D12 * f2 + D13 * f3
    cb2 = -D12 * f1 + D23 * f3
    cb3 = -D13 * f1 - D23 * f2
    return -np.stack([cb1 + cb2 + cb3, cb2 + cb3, cb3], axis=-1)


def gravity_torque(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Gravity load ``g(q) = ∂V/∂q``, shape ``(..., 3)``, N·m."""
    q = as_joint_array(q)
    p = _p(params)
    k = p.constants
    phi = np.cumsum(q, axis=-1)
    G = -p.gravity * (k.w[:, 0] * np.cos(phi) + k.w[:, 1] * np.sin(phi))
    return np.cumsum(G[..., ::-1], axis=-1)[..., ::-1]


def friction_torque(qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Viscous friction ``B q̇``, shape ``(..., 3)``, N·m (zero by default)."""
    qd = as_joint_array(qd, "qd")
    return np.asarray(_p(params).viscous_friction) * qd


def potential_energy(q: ArrayLike, params: PumaParams | None = None) -> Array:
    """Gravitational potential energy ``V(q)`` relative to the shoulder height, J."""
    q = as_joint_array(q)
    p = _p(params)
    k = p.constants
    phi = np.cumsum(q, axis=-1)
    return p.gravity * np.sum(k.w[:, 1] * np.cos(phi) - k.w[:, 0] * np.sin(phi), axis=-1)


def kinetic_energy(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Kinetic energy ``½ q̇ᵀ A q̇`` (links and rotors), J."""
    qd = as_joint_array(qd, "qd")
    A = inertia_matrix(q, params)
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, A, qd)


def total_energy(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Kinetic plus potential energy, J."""
    return kinetic_energy(q, qd, params) + potential_energy(q, params)


def inverse_dynamics(q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, params: PumaParams | None = None) -> Array:
    """Torque ``A q̈ + c + g + B q̇`` for a given motion, shape ``(..., 3)``, N·m."""
    qdd = as_joint_array(qdd, "qdd")
    A, bias = dynamics_terms(q, qd, params)
    return np.einsum("...ij,...j->...i", A, qdd) + bias


def solve_spd3(A: Array, b: Array) -> Array:
    """Solve ``A x = b`` for batched symmetric 3×3 ``A`` by the explicit adjugate (Cramer).

    Cheaper than :func:`numpy.linalg.solve` for many tiny systems; ``A`` here is the inertia
    matrix, whose condition number is small (the rotor inertias dominate its diagonal).
    """
    a, bb, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 1], A[..., 1, 2], A[..., 2, 2]
    C00 = d * f - e * e
    C01 = c * e - bb * f
    C02 = bb * e - c * d
    C11 = a * f - c * c
    C12 = bb * c - a * e
    C22 = a * d - bb * bb
    det = a * C00 + bb * C01 + c * C02
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    x0 = C00 * b0 + C01 * b1 + C02 * b2
    x1 = C01 * b0 + C11 * b1 + C12 * b2
    x2 = C02 * b0 + C12 * b1 + C22 * b2
    return np.stack([x0, x1, x2], axis=-1) / det[..., None]


def dynamics_terms(q: ArrayLike, qd: ArrayLike, params: PumaParams | None = None) -> tuple[Array, Array]:
    """``(A(q), c(q, q̇) + g(q) + B q̇)``: the inertia matrix and the bias torque, N·m."""
    q = as_joint_array(q)
    qd = as_joint_array(qd, "qd")
    bias = velocity_product(q, qd, params) + gravity_torque(q, params) + friction_torque(qd, params)
    return inertia_matrix(q, params), bias


def forward_dynamics(q: ArrayLike, qd: ArrayLike, tau: ArrayLike, params: PumaParams | None = None) -> Array:
    """Joint acceleration ``q̈ = A⁻¹ (tau - c - g - B q̇)``, shape ``(..., 3)``, rad/s²."""
    tau = as_joint_array(tau, "tau")
    A, bias = dynamics_terms(q, qd, params)
    return solve_spd3(A, tau - bias)
