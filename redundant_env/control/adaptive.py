"""Adaptive computed torque (Slotine & Li 1987) for the redundant planar arm, numpy reference.

The planar dynamics are linear in eleven base parameters (``docs/dynamics.md`` §4), so for any
``(q, q̇)`` and any pair of vectors ``v`` (rad/s) and ``a`` (rad/s²)::

    Y(q, q̇, v, a) θ = A(q) a + C(q, q̇) v + g(q)        (C: the Christoffel matrix)

with the regressor ``Y`` (3 × 11) in closed form. The law, in its redundant-arm form::

    ṡ_f = K_n (s − s_f)                         the policy's self-motion s, filtered
    q̇_r = J⁺ (ẋ_d + Λ (x_d − x)) + n s_f       reference velocity
    q̈_r = J⁺ (v̇_r − J̇ q̇_r) + n (ṡ_f − ṅ · q̇_r)  its exact derivative
    σ   = q̇ − q̇_r                               sliding variable
    τ   = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D σ,        K_D = k_D A₀(q)
    θ̂̇  = −Γ Yᵀ σ,   θ̂ kept in the box [θ_lo, θ_hi] (projection)

``A₀`` is the nominal model's inertia matrix (positive definite), so with a right model ``σ``
decays at the rate ``k_D`` in every direction. The filter makes ``q̈_r`` the exact derivative
of ``q̇_r`` although the policy's ``s`` jumps between agent steps and the gradient law's ``s``
changes fast near a singular passage: with ``ṡ`` left out, that part of ``q̈_r`` would act as
an unmodelled disturbance, and the estimate would adapt to it and leave the true parameters
even with a right model.
``J σ = −(ė + Λ e)`` with ``e = x_d − x``, so ``σ → 0`` makes the task error decay at ``Λ``;
``nᵀσ = nᵀq̇ − s_f`` is the self-motion's servo. With ``V = ½ σᵀAσ + ½ θ̃ᵀΓ⁻¹θ̃`` the closed
loop gives ``V̇ = −σᵀ K_D σ ≤ 0`` (``Ȧ − 2C`` is skew); the projection only makes ``V̇``
smaller. ``Γ = γ diag(h_i²)`` with ``h_i`` the half-width of parameter ``i``'s box, so ``γ``
(1/J) acts on every parameter in units of its own uncertainty. The estimate keeps adapting
while a torque saturates (holding it there, as the integral law holds its integral, left it at
a wrong value when recovery needed it: more episodes ended by tracking error under random
actions); the projection bounds it either way.

The box is the interval hull of the physically admissible parameters: every body's mass and
inertia scaled by a factor in ``mass_range``, every rotor inertia by one in ``motor_range``, and
an unknown payload in ``[0, payload_max]`` kg at the flange. The base parameters are linear in
each factor, so the hull is spanned by the factors' corners. Every point of the box has
positive inertias and a positive-definite ``A(q)`` (``tests/test_adaptive.py`` checks all
2048 corners; ``A`` is linear in ``θ``, so its smallest eigenvalue is concave in ``θ``).

References: J.-J. E. Slotine and W. Li, "On the adaptive control of robot manipulators",
Int. J. Robotics Research 6(3), 1987; for redundant arms the reference velocity with a
null-space term, e.g. Niemeyer & Slotine 1991, "Performance in adaptive manipulator control".
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..layout import (
    ADAPT,
    ADAPTATION_GAIN,
    ADAPTIVE_KD,
    ADAPTIVE_LAMBDA,
    CSTATE,
    CTRL,
    N_BASE,
    PAYLOAD_BOUND,
    ControlMode,
)
from ..robot.dynamics import inertia_matrix
from ..robot.kinematics import (
    KinematicState,
    as_joint_array,
    as_real_array,
    jacobian_derivative,
    kinematic_state,
)
from ..robot.params import PumaParams
from .base import ControlOutput, TrackingLaw, as_self_motion
from .base import gain as _gain

__all__ = [
    "BASE_PARAMETERS",
    "AdaptiveController",
    "Controller",
    "base_parameters",
    "parameter_bounds",
    "payload_direction",
    "regressor",
]

Array = NDArray[np.float64]

#: Names of the base parameters, in order: ``J1 + Jm1``, ``J2``, ``J3`` (kg·m², body inertias
#: about their joints with the mass beyond as a point at the next joint; ``Jm1`` is joint 1's
#: rotor, which enters only with ``J1``), the rotor inertias ``Jm2``, ``Jm3`` (kg·m²) and the
#: first moments ``w_k`` (kg·m, in body ``k``'s frame ``(u, v)``) of everything beyond joint ``k``.
BASE_PARAMETERS: tuple[str, ...] = (
    "J1+Jm1", "J2", "J3", "Jm2", "Jm3", "w1u", "w1v", "w2u", "w2v", "w3u", "w3v",
)  # fmt: skip
assert len(BASE_PARAMETERS) == N_BASE


def base_parameters(params: PumaParams) -> Array:
    """The base parameter vector ``θ`` (11,) of a robot (its payload and rotors included)."""
    k = params.constants
    return np.array([k.J[0] + k.motor[0], k.J[1], k.J[2], k.motor[1], k.motor[2], *np.ravel(k.w)])


def payload_direction(params: PumaParams) -> Array:
    """``∂θ/∂m_p``: how a point mass at the flange moves the base parameters (per kg)."""
    a2, a3, d4, d6 = params.a2, params.a3, params.d4, params.d6
    return np.array([a2 * a2, a3 * a3 + d4 * d4, d6 * d6, 0.0, 0.0, a2, 0.0, a3, d4, 0.0, d6])


def regressor(q: ArrayLike, qd: ArrayLike, v: ArrayLike, a: ArrayLike, params: PumaParams) -> Array:
    """``Y(q, q̇, v, a)``, shape ``(..., 3, 11)``: ``Y θ = A a + C(q, q̇) v + g`` (N·m).

    Only the geometry (``a2, a3, d4, d6``) and gravity of ``params`` enter. In the absolute
    angles ``φ = L q`` (``L`` lower-triangular ones), with ``ω = L q̇``, ``ψ = L v``,
    ``α = L a``: the body-angle torque is ``M(φ) α + F (ω ∘ ψ) + G`` with ``F_jk = ∂M_jk/∂Q_jk``
    for ``j < k`` and ``F_kj = −F_jk``, and ``τ = Lᵀ (·) + diag(Jm) a`` (``docs/dynamics.md``).
    """
    q = as_joint_array(q)
    om = np.cumsum(as_joint_array(qd, "qd"), axis=-1)
    ps = np.cumsum(as_joint_array(v, "v"), axis=-1)
    al = np.cumsum(as_joint_array(a, "a"), axis=-1)
    a_j = as_joint_array(a, "a")
    phi = np.cumsum(q, axis=-1)
    C, S = np.cos(phi), np.sin(phi)
    g = params.gravity
    shape = np.broadcast_shapes(q.shape, om.shape, ps.shape, al.shape)[:-1]
    y = np.zeros((*shape, 3, N_BASE))  # body-angle torques of each parameter, then mapped by Lᵀ
    y[..., 0, 0] = al[..., 0]
    y[..., 1, 1] = al[..., 1]
    y[..., 2, 2] = al[..., 2]
    y[..., 0, 5], y[..., 0, 6] = -g * C[..., 0], -g * S[..., 0]
    y[..., 1, 7], y[..., 1, 8] = -g * C[..., 1], -g * S[..., 1]
    y[..., 2, 9], y[..., 2, 10] = -g * C[..., 2], -g * S[..., 2]
    lvec = ((params.a2, 0.0), (params.a3, params.d4))
    for j, k in ((0, 1), (0, 2), (1, 2)):
        Q = phi[..., k] - phi[..., j]
        c, s = np.cos(Q), np.sin(Q)
        fk, fj = om[..., k] * ps[..., k], om[..., j] * ps[..., j]
        # coefficients of p_jk = l_j · w_k and r_jk = l_j × w_k in rows j and k
        pj, pk = c * al[..., k] - s * fk, c * al[..., j] + s * fj
        rj, rk = s * al[..., k] + c * fk, s * al[..., j] - c * fj
        lu, lv = lvec[j]
        cu, cv = 5 + 2 * k, 6 + 2 * k  # columns of w_ku, w_kv
        y[..., j, cu] += lu * pj - lv * rj
        y[..., k, cu] += lu * pk - lv * rk
        y[..., j, cv] += lv * pj + lu * rj
        y[..., k, cv] += lv * pk + lu * rk
    Y = np.cumsum(y[..., ::-1, :], axis=-2)[..., ::-1, :]  # τ_i = Σ_{k ≥ i} y_k
    Y[..., 1, 3] += a_j[..., 1]
    Y[..., 2, 4] += a_j[..., 2]
    return Y


def parameter_bounds(
    model: PumaParams,
    mass_range: tuple[float, float] = (0.5, 1.5),
    motor_range: tuple[float, float] = (0.5, 1.5),
    payload_max: float = 2.0,
) -> tuple[Array, Array]:
    """``(θ_lo, θ_hi)``: the interval hull of the base parameters of every robot whose body
    masses and inertias are ``model``'s scaled per body by a factor in ``mass_range``, whose
    rotor inertias are scaled per joint by one in ``motor_range``, and which carries ``model``'s
    payload plus ``[0, payload_max]`` kg. ``θ`` is linear in each factor: the corners span it."""
    for name, (lo, hi) in (("mass_range", mass_range), ("motor_range", motor_range)):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= 1.0 <= hi):
            raise ValueError(f"{name} must satisfy 0 < lo <= 1 <= hi (finite), got {(lo, hi)!r}")
    if not (math.isfinite(payload_max) and payload_max >= 0.0):
        raise ValueError(f"payload_max must be finite and >= 0 kg, got {payload_max!r}")
    m, inertia, mot = (np.array(v, dtype=float) for v in (model.masses, model.inertias, model.motor_inertias))
    corners = []
    for f in itertools.product(mass_range, repeat=3):
        for fm in itertools.product(motor_range, repeat=3):
            for mp in (0.0, payload_max):
                p = replace(
                    model,
                    masses=tuple(m * f),
                    inertias=tuple(inertia * f),
                    motor_inertias=tuple(mot * fm),
                    payload=model.payload + mp,
                )
                corners.append(base_parameters(p))
    c = np.array(corners)
    return c.min(axis=0), c.max(axis=0)


@dataclass(frozen=True, kw_only=True)
class AdaptiveController(TrackingLaw):
    """Slotine–Li adaptive computed torque with the self-motion in the reference velocity.

    Attributes:
        model: the nominal model: ``θ̂``'s start (each episode), ``A₀`` of ``K_D`` and the box.
        lam: ``Λ``, the task-error rate of the reference velocity, s⁻¹ (> 0).
        kd: ``k_D`` of ``K_D = k_D A₀(q)``, s⁻¹ (> 0).
        gamma: ``γ`` of ``Γ = γ diag(h_i²)``, 1/J (>= 0; 0: fixed estimate, no adaptation).
        null_space_gain: ``K_n``, the rate of the self-motion's filter, s⁻¹ (>= 0; 0: the
            self-motion command has no effect, as ``K_n = 0`` in computed torque).
        mass_range, motor_range, payload_max: the admissible set (:func:`parameter_bounds`).
        saturate: clip the torque at ``model.torque_limits``.
    """

    lam: float = ADAPTIVE_LAMBDA
    kd: float = ADAPTIVE_KD
    gamma: float = ADAPTATION_GAIN
    mass_range: tuple[float, float] = (0.5, 1.5)
    motor_range: tuple[float, float] = (0.5, 1.5)
    payload_max: float = PAYLOAD_BOUND

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "lam", _gain("lam", self.lam))
        object.__setattr__(self, "kd", _gain("kd", self.kd))
        object.__setattr__(self, "gamma", _gain("gamma", self.gamma, True))
        parameter_bounds(self.model, self.mass_range, self.motor_range, self.payload_max)  # validates

    @cached_property
    def bounds(self) -> tuple[Array, Array]:
        """``(θ_lo, θ_hi)`` of the projection (:func:`parameter_bounds`)."""
        lo, hi = parameter_bounds(self.model, self.mass_range, self.motor_range, self.payload_max)
        lo.setflags(write=False)
        hi.setflags(write=False)
        return lo, hi

    @cached_property
    def adaptation_gains(self) -> Array:
        """The diagonal of ``Γ``: ``γ h_i²`` with ``h_i`` the box's half-widths."""
        lo, hi = self.bounds
        g = self.gamma * (0.5 * (hi - lo)) ** 2
        g.setflags(write=False)
        return g

    @property
    def kernel_mode(self) -> int:
        """The compiled loop of the adaptive law."""
        return ControlMode.ADAPTIVE

    def pack(self, ctrl: Array, adapt: Array) -> None:
        """``Λ``, ``k_D`` in the :data:`~redundant_env.layout.CTRL` row (``K_n``: the rate of the
        self-motion's filter) and the box and ``Γ`` in the :data:`~redundant_env.layout.ADAPT` row."""
        super().pack(ctrl, adapt)
        ctrl[CTRL.lam], ctrl[CTRL.kd] = self.lam, self.kd
        adapt[ADAPT.lo], adapt[ADAPT.hi] = self.bounds
        adapt[ADAPT.gamma] = self.adaptation_gains

    def initial_state(self) -> Array:
        """The controller state at an episode's start (:data:`~redundant_env.layout.CSTATE`):
        no integral, ``θ̂`` = the nominal model's base parameters, no self-motion."""
        cs = np.zeros(CSTATE.size)
        cs[CSTATE.theta] = base_parameters(self.model)
        return cs

    def reference(
        self, q: Array, qd: Array, x_d: Array, xd_d: Array, xdd_d: Array, s: Array, s_dot: Array
    ) -> tuple[Array, Array, KinematicState]:
        """``(q̇_r, q̈_r, kinematic state)`` at ``(q, q̇)`` (rad/s, rad/s²) for the null-space
        speed ``s`` of the reference and its rate ``s_dot`` (rad/s, rad/s²)."""
        st = kinematic_state(q, qd, self.model)
        e = x_d - st.x
        vr = xd_d + self.lam * e
        vr_dot = xdd_d + self.lam * (xd_d - st.xd)
        qd_r = np.einsum("...ij,...j->...i", st.J_pinv, vr) + st.n * s[..., None]
        dJ = jacobian_derivative(q, self.model)  # (..., i, 2, 3)
        J_dot = np.einsum("...irc,...i->...rc", dJ, qd)
        r1, r2 = st.J[..., 0, :], st.J[..., 1, :]
        c_dot = np.cross(J_dot[..., 0, :], r2) + np.cross(r1, J_dot[..., 1, :])
        ih = np.where(st.h > 1e-12, 1.0 / np.maximum(st.h, 1e-12), 0.0)
        dot = np.einsum
        n_dot_qr = (dot("...i,...i->...", c_dot, qd_r) - dot("...i,...i->...", st.n, c_dot) * s) * ih
        rhs = vr_dot - np.einsum("...rc,...c->...r", J_dot, qd_r)
        qdd_r = np.einsum("...ij,...j->...i", st.J_pinv, rhs) + st.n * (s_dot - n_dot_qr)[..., None]
        return qd_r, qdd_r, st

    def command(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        x_d: ArrayLike,
        xd_d: ArrayLike,
        xdd_d: ArrayLike,
        self_motion: ArrayLike | None = None,
        cstate: ArrayLike | None = None,
        dt: float = 1e-3,
    ) -> ControlOutput:
        """Torque for ``(q, q̇)`` tracking ``(x_d, ẋ_d, ẍ_d)`` with the estimate in ``cstate``
        (:data:`CSTATE` rows; ``None``: the nominal start) and the self-motion ``self_motion``
        (rad/s; ``None``: none, the reference has no null-space term). ``ControlOutput.cstate``
        holds ``θ̂`` and ``s_f`` after one Euler step of ``dt`` s (``θ̂`` projected)."""
        q = as_joint_array(q)
        qd = as_joint_array(qd, "qd")
        x_d = as_real_array(x_d, "x_d", (2,))
        xd_d = as_real_array(xd_d, "xd_d", (2,))
        xdd_d = as_real_array(xdd_d, "xdd_d", (2,))
        cs0 = self.initial_state() if cstate is None else as_real_array(cstate, "cstate")
        cs = np.broadcast_to(cs0, (*q.shape[:-1], CSTATE.size))
        theta, s_f = cs[..., CSTATE.theta], cs[..., CSTATE.s_ref]
        kn = 0.0 if self_motion is None else self.null_space_gain
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
        s = np.zeros(q.shape[:-1]) if self_motion is None else as_self_motion(self_motion)
        s_ref = s_f if kn > 0.0 else np.zeros_like(s_f)
        qd_r, qdd_r, st = self.reference(q, qd, x_d, xd_d, xdd_d, s_ref, kn * (s - s_f))
        sigma = qd - qd_r
        Y = regressor(q, qd, qd_r, qdd_r, self.model)
        A0 = inertia_matrix(q, self.model)
        tau_cmd = np.einsum("...ik,...k->...i", Y, theta) - self.kd * np.einsum("...ij,...j->...i", A0, sigma)
        lo, hi = self.bounds
        nxt = np.array(cs, dtype=float, copy=True)
        step = self.adaptation_gains * np.einsum("...ik,...i->...k", Y, sigma)
        nxt[..., CSTATE.theta] = np.clip(theta - dt * step, lo, hi)
        nxt[..., CSTATE.s_ref] = s_f + min(dt * kn, 1.0) * (s - s_f)
        tau = self.clip(tau_cmd)
        return ControlOutput(tau=tau, tau_cmd=tau_cmd, state=st, qdd_cmd=qdd_r, cstate=nxt)


#: Any of the engine's torque laws (the base of computed torque, adaptive and the registered laws).
Controller = TrackingLaw
