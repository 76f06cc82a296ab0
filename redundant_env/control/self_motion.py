"""Self-motion laws: the null-space speed ``s`` (rad/s along the unit null-space direction ``n``)
computed from the arm's state, in one place for the policies, the benchmarks and the engine.

* :func:`gradient_self_motion` — the paper's analytic speed ``s = α (n · ∇h)`` (eqs. 7-10) of a
  :class:`~redundant_env.robot.kinematics.KinematicState` (the simulator, the demo, the ANFIS
  training data);
* :class:`GradientLaw` — the multi-criterion gradient projection ``s = clip(α (n·∇h − h_max Σ_j
  c_j n_j u_j), ±s_max)`` (Liégeois 1977; ``c = None``: the paper's analytic gradient), as a
  policy's action on an observation (:meth:`GradientLaw.action`) and as the engine's law at
  the state (:meth:`GradientLaw.speed`);
* :class:`AnfisLaw` — a two-input first-order TSK ANFIS with generalised-bell sets on
  ``(θ3, θ5)`` (the net of :class:`anfis.policy.V1Policy`), as the engine's law.

Both law classes are what ``Engine.step(..., law=...)`` takes: the numpy form here is the
engine's numpy backend; its compiled backend evaluates the same packed :attr:`~SelfMotionLaw.row`
with the scalar forms of :mod:`redundant_env.engine.laws` (one implementation per backend,
checked against each other in ``tests/test_suite.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..layout import OBS, OBS_V1
from ..robot.kinematics import KinematicState, kinematic_state
from ..robot.params import PumaParams

__all__ = ["AnfisLaw", "GradientLaw", "SelfMotionLaw", "gradient_self_motion", "joint_range"]

Array = NDArray[np.float64]


def gradient_self_motion(state: KinematicState, alpha: float) -> Array:
    """The analytic self-motion speed ``s = α (n · ∇h)`` (rad/s) of paper eqs. 7-10.

    ``alpha`` (rad/s per m²/rad of ``n·∇h``) must be finite and >= 0; ``s n = α (I - J⁺J) ∇h``.
    """
    if not math.isfinite(alpha) or alpha < 0.0:
        raise ValueError(f"alpha must be finite and >= 0, got {alpha!r}")
    return alpha * np.einsum("...i,...i->...", state.n, state.grad_h)


def joint_range(q: Array, lo: Array, hi: Array) -> Array:
    """``(q − mid) / half`` per joint (−1 … 1 between the limits ``lo < hi``, rad); 0 for a joint
    whose limits are infinite."""
    has = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(has, 0.5 * (np.where(has, lo, 0.0) + np.where(has, hi, 0.0)), 0.0)
    inv = np.where(has, 2.0 / np.where(has, hi - lo, 1.0), 0.0)
    return (q - mid) * inv


@dataclass(frozen=True)
class SelfMotionLaw:
    """A self-motion law the engine evaluates at every control step.

    Subclasses set :attr:`kind` (the compiled backend's law id) and fill :attr:`row` (the packed
    parameters, float64) in ``__post_init__``.
    """

    kind: ClassVar[int] = 0
    row: Array = field(init=False, repr=False, compare=False)

    def speed(self, q: ArrayLike, model: PumaParams, lo: ArrayLike, hi: ArrayLike) -> Array:
        """The null-space speed (rad/s) at the configurations ``q`` ((K, 3) rad) of an arm whose
        controller uses ``model`` and whose joints have the limits ``lo``, ``hi`` (rad)."""
        raise NotImplementedError

    def _pack(self, row: Array) -> None:
        if not np.all(np.isfinite(row)):
            raise ValueError(f"{type(self).__name__}: every parameter must be finite")
        object.__setattr__(self, "row", row)


@dataclass(frozen=True)
class GradientLaw(SelfMotionLaw):
    """``s = clip(α (n·∇h − h_max Σ_j c_j n_j u_j), ±s_max)`` rad/s, ``u_j`` each joint's
    position in its range (−1 … 1).

    Attributes:
        alpha: ``α``, rad/s per m²/rad of ``n·∇h`` (finite, >= 0).
        h_max: the manipulability scale, m² (> 0; :data:`~redundant_env.layout.H_MAX`).
        c: the joint-range weights per joint (finite, >= 0); ``None``: none, the paper's analytic
            gradient, which needs no joint ranges (it acts on v0's observation too).
        s_max: the speed of action 1, rad/s (> 0; the env's ``max_self_motion_speed``).

    Packed row: ``[α, h_max, c_1, c_2, c_3, s_max]``.
    """

    kind: ClassVar[int] = 1
    alpha: float
    h_max: float
    c: tuple[float, float, float] | None = None
    s_max: float = 8.0

    def __post_init__(self) -> None:
        cc = np.zeros(3) if self.c is None else np.asarray(self.c, dtype=float)
        if cc.shape != (3,) or not np.all(np.isfinite(cc) & (cc >= 0)):
            raise ValueError(f"c must be None or three finite numbers >= 0, got {self.c!r}")
        for name, v, low in (
            ("alpha", self.alpha, 0.0),
            ("h_max", self.h_max, None),
            ("s_max", self.s_max, None),
        ):
            if not (math.isfinite(v) and (v >= 0 if low == 0.0 else v > 0)):
                raise ValueError(f"{name} must be finite and {'>= 0' if low == 0.0 else '> 0'}, got {v!r}")
        self._pack(np.array([self.alpha, self.h_max, *cc, self.s_max], dtype=float))

    def action(self, obs: NDArray[np.floating]) -> NDArray[np.floating]:
        """The law as a policy's action (``s / s_max``, in [−1, 1], shape (K, 1)) on observations
        ``obs`` ((K, n) rows of :data:`~redundant_env.layout.OBS`, or of ``OBS_V1`` when
        :attr:`c` is set: it reads ``q_range``)."""
        k = self.alpha * self.h_max / self.s_max
        if self.c is None:
            return np.clip(k * obs[:, OBS.n_grad_h, None], -1.0, 1.0)
        if obs.shape[1] < OBS_V1.size:
            raise ValueError(
                f"a joint-range term needs the v1 observation ({OBS_V1.size} fields), got {obs.shape[1]}"
            )
        u, n = obs[:, OBS_V1.q_range], obs[:, OBS.n]
        n_grad_w = obs[:, OBS.n_grad_h] - np.sum(n * u * self.row[2:5], axis=1)
        return np.clip(k * n_grad_w[:, None], -1.0, 1.0).astype(np.float32)

    def speed(self, q: ArrayLike, model: PumaParams, lo: ArrayLike, hi: ArrayLike) -> Array:
        qq = np.asarray(q, dtype=float)
        lp = self.row
        st = kinematic_state(qq, np.zeros_like(qq), model)
        u = joint_range(qq, np.asarray(lo, float), np.asarray(hi, float))
        ndh = np.einsum("ki,ki->k", st.n, st.grad_h)
        v = lp[0] * (ndh - lp[1] * np.sum(lp[2:5] * st.n * u, axis=1))
        return np.clip(v, -lp[5], lp[5])


@dataclass(frozen=True, eq=False)
class AnfisLaw(SelfMotionLaw):
    """A two-input first-order TSK ANFIS with generalised-bell sets at ``(θ3, θ5)``, clipped to
    ``±s_max`` (rad/s): memberships ``1 / (1 + ((z − c)/a)^(2b))`` of the scaled inputs
    ``z_k = (x_k − lo_k) / (hi_k − lo_k)``, rule ``r = k_1 m_2 + k_2`` fired by the product,
    consequents ``θ_r · (1, z_1, z_2)``, normalised by the total firing.

    Attributes:
        lo, hi: the inputs' scaling ranges, rad (two each).
        premises: the ``(m_k, 3)`` arrays of ``(a, b, c)`` per input (``m_k <= 64``).
        theta: the ``(m_1 m_2, 3)`` consequents.
        s_max: the clip, rad/s (> 0).

    Packed row: ``[s_max, lo_1, hi_1, lo_2, hi_2, m_1, m_2, a_1 (m_1), b_1, c_1, a_2 (m_2), b_2,
    c_2, θ (m_1 m_2 × 3)]``.
    """

    kind: ClassVar[int] = 2
    lo: ArrayLike
    hi: ArrayLike
    premises: tuple[ArrayLike, ArrayLike]
    theta: ArrayLike
    s_max: float = 8.0

    def __post_init__(self) -> None:
        p1, p2 = (np.asarray(p, dtype=float) for p in self.premises)
        th = np.asarray(self.theta, dtype=float)
        m1, m2 = p1.shape[0], p2.shape[0]
        if p1.shape != (m1, 3) or p2.shape != (m2, 3) or th.shape != (m1 * m2, 3) or max(m1, m2) > 64:
            raise ValueError("premises must be (m, 3) arrays with m <= 64 and theta (m1 m2, 3)")
        lo, hi = np.ravel(self.lo), np.ravel(self.hi)
        if lo.shape != (2,) or hi.shape != (2,) or not np.all(hi > lo):
            raise ValueError(f"lo, hi must be two numbers each with hi > lo, got {self.lo!r}, {self.hi!r}")
        if not self.s_max > 0:
            raise ValueError(f"s_max must be > 0 rad/s, got {self.s_max!r}")
        parts = [[self.s_max], lo[:1], hi[:1], lo[1:], hi[1:], [m1, m2]]
        parts += [p1[:, 0], p1[:, 1], p1[:, 2], p2[:, 0], p2[:, 1], p2[:, 2], th.reshape(-1)]
        self._pack(np.concatenate([np.asarray(v, dtype=float) for v in parts]))

    def speed(self, q: ArrayLike, model: PumaParams, lo: ArrayLike, hi: ArrayLike) -> Array:
        qq = np.asarray(q, dtype=float)
        lp = self.row
        m1, m2 = int(lp[5]), int(lp[6])
        o1, o2 = 7, 7 + 3 * m1
        z1 = (qq[:, 1] - lp[1]) / (lp[2] - lp[1])
        z2 = (qq[:, 2] - lp[3]) / (lp[4] - lp[3])

        def bell(z: Array, o: int, m: int) -> Array:
            a, b, c = lp[o : o + m], lp[o + m : o + 2 * m], lp[o + 2 * m : o + 3 * m]
            return 1.0 / (1.0 + (((z[:, None] - c) / a) ** 2) ** b)

        w = (bell(z1, o1, m1)[:, :, None] * bell(z2, o2, m2)[:, None, :]).reshape(len(qq), -1)
        th = lp[o2 + 3 * m2 :].reshape(m1 * m2, 3)
        y = th[:, 0] + th[:, 1] * z1[:, None] + th[:, 2] * z2[:, None]
        v = np.sum(w * y, axis=1) / np.maximum(np.sum(w, axis=1), 1e-300)
        return np.clip(v, -lp[0], lp[0])
