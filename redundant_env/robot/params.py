"""Physical parameters of the planar 3-DOF arm derived from the PUMA 560.

Sources
-------
* Geometry: B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and inertial
  parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986 (AKB), modified Denavit-Hartenberg
  table; it matches the Fu-Gonzalez-Lee position formula used by the paper (its eqs. 2-3) with
  ``a2 = 0.4318``, ``a3 = -0.0203``, ``d4 = 0.4331`` and ``d6 = 0.05625`` m (wrist centre to
  flange). With ``a3 = +0.0203`` the same formula describes the mirror-image arm.
* Inertial data: AKB 1986 link masses, centre-of-mass offsets and principal inertias (about the
  centre of mass, in the modified-DH link frames), motor rotor inertias ``Jm`` and gear ratios
  ``G``; the reflected motor inertia at a joint is ``Jm * G**2``.
* Torque limits: AKB 1986 Table 7 "Maximum torque": 186.4, 89.4 and 20.1 N·m for joints 2, 3, 5.
* Joint ranges (optional): Fu, Gonzalez & Lee, *Robotics: Control, Sensing, Vision and
  Intelligence* (1987), PUMA 560 joint ranges in the same sign convention as the paper's
  formula: θ2 ∈ [-225°, 45°], θ3 ∈ [-45°, 225°], θ5 ∈ [-100°, 100°].

The planar reduction
--------------------
With θ1 = θ4 = θ6 = 0 the axes of joints 2, 3 and 5 are all parallel to the base ``y`` axis, so
the sub-chain is exactly planar in the base ``x``-``z`` plane. Links 3 and 4 move as one body
(body 2), links 5 and 6 as another (body 3); link 2 is body 1. For body ``j`` we use an in-plane
frame ``(u_j, v_j)`` attached at joint ``j`` with ``u_j = (cos φ_j, -sin φ_j)`` and
``v_j = (sin φ_j, cos φ_j)`` in ``(x, z)``, where ``φ_1 = q1``, ``φ_2 = q1 + q2`` and
``φ_3 = q1 + q2 + q3``. Working through the modified-DH transforms with θ1 = θ4 = θ6 = 0 gives
(see ``docs/dynamics.md`` for the full derivation)::

    link 2 frame:  x2 = u1,  y2 = -v1, z2 = +y           (origin: shoulder)
    link 3 frame:  x3 = u2,  y3 = -v2, z3 = +y           (origin: elbow, a2 along u1)
    link 4 frame:  x4 = u2,  y4 = +y,  z4 = v2           (origin: wrist, a3 u2 + d4 v2 from elbow)
    link 5 frame:  x5 = u3,  y5 = -v3, z5 = +y           (origin: wrist)
    link 6 frame:  x6 = u3,  y6 = +y,  z6 = v3           (origin: wrist; flange at d6 v3)

so a link-frame offset ``r = (rx, ry, rz)`` appears in its body's in-plane frame as ``(rx, -ry)``
(links 2, 3, 5) or ``(rx, rz)`` (links 4, 6), and the inertia about the axis normal to the plane
is ``Izz`` (links 2, 3, 5) or ``Iyy`` (links 4, 6). Out-of-plane offsets do not enter the planar
dynamics: the angular velocity is always along ``y``. :func:`planar_bodies_from_links` performs
this reduction; the tests check it against a 3-D recursive Newton-Euler on the link table.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

__all__ = [
    "AKB_LINKS",
    "AKB_MOTORS",
    "PUMA560_JOINT_LIMITS",
    "PUMA560_TORQUE_LIMITS",
    "DynamicsConstants",
    "LinkRow",
    "PumaParams",
    "planar_bodies_from_links",
]


class LinkRow(NamedTuple):
    """One row of the AKB 1986 table (modified DH, SI units)."""

    d: float  #: joint offset d_i, m
    a: float  #: link length a_{i-1}, m
    alpha: float  #: link twist α_{i-1}, rad
    mass: float  #: kg
    com: tuple[float, float, float]  #: centre of mass in link frame i, m
    inertia: tuple[float, float, float]  #: principal Ixx, Iyy, Izz about the COM, kg·m²


#: Armstrong-Khatib-Burdick 1986 rows for links 2..6 (link 1 does not move here).
AKB_LINKS: dict[int, LinkRow] = {
    2: LinkRow(0.2435, 0.0, -math.pi / 2, 17.4, (0.068, 0.006, -0.016), (0.13, 0.524, 0.539)),
    3: LinkRow(-0.0934, 0.4318, 0.0, 4.8, (0.0, -0.070, 0.014), (0.066, 0.0125, 0.066)),
    4: LinkRow(0.4331, -0.0203, math.pi / 2, 0.82, (0.0, 0.0, -0.019), (1.8e-3, 1.8e-3, 1.3e-3)),
    5: LinkRow(0.0, 0.0, -math.pi / 2, 0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.3e-3, 0.4e-3)),
    6: LinkRow(0.0, 0.0, math.pi / 2, 0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3)),
}

#: Motor rotor inertia Jm (kg·m²) and gear ratio G of the free joints 2, 3, 5 (AKB 1986).
AKB_MOTORS: dict[int, tuple[float, float]] = {
    2: (409e-6, 107.815),
    3: (299e-6, -53.7063),
    5: (35e-6, 71.923),
}

#: AKB 1986 Table 7 maximum torques of joints 2, 3, 5, N·m.
PUMA560_TORQUE_LIMITS: tuple[float, float, float] = (186.4, 89.4, 20.1)

#: Real PUMA 560 joint ranges of θ2, θ3, θ5 (rad), Fu-Gonzalez-Lee sign convention.
PUMA560_JOINT_LIMITS: tuple[tuple[float, float], ...] = (
    (math.radians(-225.0), math.radians(45.0)),
    (math.radians(-45.0), math.radians(225.0)),
    (math.radians(-100.0), math.radians(100.0)),
)

#: Flange distance from the wrist centre, m (the tool point of the paper's eqs. 2-3).
D6 = 0.05625


def planar_bodies_from_links(
    links: dict[int, LinkRow] = AKB_LINKS,
) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...], tuple[float, ...]]:
    """Reduce the 3-D link table to the three planar bodies (θ1 = θ4 = θ6 = 0).

    Returns ``(masses, com, inertias)``: body masses (kg), centre-of-mass offsets ``(along u_j,
    along v_j)`` from joint ``j`` in the body's in-plane frame (m), and inertias about the centre
    of mass, about the axis normal to the plane (kg·m²). The mapping of link frames to body frames
    is derived in the module docstring.
    """
    l2, l3, l4, l5, l6 = (links[i] for i in (2, 3, 4, 5, 6))
    a3, d4 = l4.a, l4.d

    def in_plane_minus_y(r: tuple[float, float, float]) -> np.ndarray:
        return np.array([r[0], -r[1]])

    def in_plane_z(r: tuple[float, float, float]) -> np.ndarray:
        return np.array([r[0], r[2]])

    # (mass, offset from the body's joint in (u, v), inertia about the in-plane normal)
    parts = {
        1: [(l2.mass, in_plane_minus_y(l2.com), l2.inertia[2])],
        2: [
            (l3.mass, in_plane_minus_y(l3.com), l3.inertia[2]),
            (l4.mass, np.array([a3, d4]) + in_plane_z(l4.com), l4.inertia[1]),
        ],
        3: [
            (l5.mass, in_plane_minus_y(l5.com), l5.inertia[2]),
            (l6.mass, in_plane_z(l6.com), l6.inertia[1]),
        ],
    }
    masses, coms, inertias = [], [], []
    for j in (1, 2, 3):
        m = sum(p[0] for p in parts[j])
        c: np.ndarray = np.sum([p[0] * p[1] for p in parts[j]], axis=0) / m
        # parallel-axis theorem: each part's inertia moved to the combined centre of mass
        inertia = sum(p[2] + p[0] * float(np.sum((p[1] - c) ** 2)) for p in parts[j])
        masses.append(float(m))
        coms.append((float(c[0]), float(c[1])))
        inertias.append(float(inertia))
    return tuple(masses), tuple(coms), tuple(inertias)


_MASSES, _COMS, _INERTIAS = planar_bodies_from_links()
_MOTOR = tuple(jm * g**2 for jm, g in (AKB_MOTORS[i] for i in (2, 3, 5)))


class DynamicsConstants(NamedTuple):
    """Lumped constants of the closed-form planar model (see ``docs/dynamics.md``).

    ``J[j]`` is body ``j``'s inertia about its joint plus the mass carried beyond it as a point
    mass at the next joint; ``w[j]`` is the first moment (kg·m, in body ``j``'s frame) of
    everything beyond joint ``j``; ``p[jk] = l_j · w_k`` and ``r[jk] = l_j × w_k`` for the pairs
    (1,2), (1,3), (2,3); ``motor`` is the reflected motor inertia added to ``A``'s diagonal.
    """

    J: np.ndarray  # (3,)
    w: np.ndarray  # (3, 2)
    p: np.ndarray  # (3,) pairs 12, 13, 23
    r: np.ndarray  # (3,)
    motor: np.ndarray  # (3,)


def _check_finite(name: str, values: tuple[float, ...]) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {values!r}")


def _floats(name: str, value: object, n: int) -> tuple[float, ...]:
    if not isinstance(value, Iterable) or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of {n} numbers, got {value!r}")
    items = list(value)
    if any(isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) for v in items):
        raise ValueError(f"{name} must be a sequence of {n} real numbers, got {value!r}")
    try:
        out = tuple(float(v) for v in items)
    except TypeError as exc:
        raise ValueError(f"{name} must be a sequence of {n} numbers, got {value!r}") from exc
    if len(out) != n:
        raise ValueError(f"{name} must have {n} entries, got {len(out)}")
    _check_finite(name, out)
    return out


@dataclass(frozen=True)
class PumaParams:
    """Parameters of the planar PUMA 560 sub-chain (joints θ2, θ3, θ5), SI units.

    Defaults are the AKB 1986 values reduced to the plane by :func:`planar_bodies_from_links`.
    Use :func:`dataclasses.replace` to derive variants (e.g. a payload for model mismatch).

    Attributes:
        a2, a3, d4, d6: geometry of paper eqs. 2-3, m. ``d6`` is the wrist-to-flange length.
        masses: body masses (link 2; links 3+4; links 5+6), kg, each > 0.
        com: centre-of-mass offsets ``(along u_j, along v_j)`` from joint ``j``, m.
        inertias: inertias about each body's centre of mass, normal to the plane, kg·m², > 0.
        motor_inertias: reflected motor inertias ``Jm G²`` at the joints, kg·m², >= 0.
        include_motor_inertia: add ``motor_inertias`` to the inertia matrix (the real robot).
        payload: point mass at the flange (tool point), kg, >= 0.
        viscous_friction: viscous joint friction coefficients, N·m·s/rad, >= 0.
        joint_limits: ``((lo, hi),) * 3`` in rad, or ``None`` (the paper ignores limits).
        torque_limits: actuator torque limits, N·m, > 0.
        gravity: gravitational acceleration along ``-z``, m/s², >= 0.
    """

    a2: float = 0.4318
    a3: float = -0.0203
    d4: float = 0.4331
    d6: float = D6
    masses: tuple[float, float, float] = _MASSES  # type: ignore[assignment]
    com: tuple[tuple[float, float], ...] = _COMS
    inertias: tuple[float, float, float] = _INERTIAS  # type: ignore[assignment]
    motor_inertias: tuple[float, float, float] = _MOTOR  # type: ignore[assignment]
    include_motor_inertia: bool = True
    payload: float = 0.0
    viscous_friction: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joint_limits: tuple[tuple[float, float], ...] | None = None
    torque_limits: tuple[float, float, float] = PUMA560_TORQUE_LIMITS
    gravity: float = 9.81

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("a2", "a3", "d4", "d6", "payload", "gravity"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"{name} must be a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ValueError(f"{name} must be finite, got {v!r}")
            set_(self, name, float(v))
        for name in ("a2", "d4", "d6"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0 m, got {getattr(self, name)!r}")
        if self.payload < 0.0:
            raise ValueError(f"payload must be >= 0 kg, got {self.payload!r}")
        if self.gravity < 0.0:
            raise ValueError(f"gravity must be >= 0 m/s^2, got {self.gravity!r}")
        set_(self, "masses", _floats("masses", self.masses, 3))
        set_(self, "inertias", _floats("inertias", self.inertias, 3))
        set_(self, "motor_inertias", _floats("motor_inertias", self.motor_inertias, 3))
        set_(self, "viscous_friction", _floats("viscous_friction", self.viscous_friction, 3))
        set_(self, "torque_limits", _floats("torque_limits", self.torque_limits, 3))
        if len(self.com) != 3:
            raise ValueError(f"com must have 3 entries of (u, v) offsets, got {self.com!r}")
        set_(self, "com", tuple(_floats(f"com[{i}]", c, 2) for i, c in enumerate(self.com)))
        for name, lo_ok in (
            ("masses", False),
            ("inertias", False),
            ("torque_limits", False),
            ("motor_inertias", True),
            ("viscous_friction", True),
        ):
            vals = getattr(self, name)
            bad = [v for v in vals if (v < 0.0 if lo_ok else v <= 0.0)]
            if bad:
                rel = ">= 0" if lo_ok else "> 0"
                raise ValueError(f"every entry of {name} must be {rel}, got {vals!r}")
        if not isinstance(self.include_motor_inertia, (bool, np.bool_)):
            raise ValueError(f"include_motor_inertia must be a bool, got {self.include_motor_inertia!r}")
        if self.joint_limits is not None:
            if len(self.joint_limits) != 3:
                raise ValueError(f"joint_limits must be 3 (lo, hi) pairs, got {self.joint_limits!r}")
            lims = tuple(_floats(f"joint_limits[{i}]", p, 2) for i, p in enumerate(self.joint_limits))
            for i, (lo, hi) in enumerate(lims):
                if not lo < hi:
                    raise ValueError(f"joint_limits[{i}] must satisfy lo < hi, got {(lo, hi)!r}")
            set_(self, "joint_limits", lims)

    # ------------------------------------------------------------------ derived quantities
    @cached_property
    def constants(self) -> DynamicsConstants:
        """The lumped constants of the closed-form dynamics (computed once per instance)."""
        m = np.array(self.masses, dtype=float)
        s = np.array(self.com, dtype=float)
        inertia = np.array(self.inertias, dtype=float)
        lvec = np.array([[self.a2, 0.0], [self.a3, self.d4], [0.0, self.d6]])
        # the payload is a point mass at the flange: part of body 3
        mp = self.payload
        first3 = m[2] * s[2] + mp * lvec[2]
        m3 = m[2] + mp
        i3 = inertia[2] + m[2] * float(s[2] @ s[2]) + mp * float(lvec[2] @ lvec[2])  # about joint
        beyond = np.array([m[1] + m3, m3, 0.0])
        J = np.array(
            [
                inertia[0] + m[0] * float(s[0] @ s[0]) + beyond[0] * float(lvec[0] @ lvec[0]),
                inertia[1] + m[1] * float(s[1] @ s[1]) + beyond[1] * float(lvec[1] @ lvec[1]),
                i3,
            ]
        )
        w = np.array(
            [
                m[0] * s[0] + beyond[0] * lvec[0],
                m[1] * s[1] + beyond[1] * lvec[1],
                first3,
            ]
        )
        pairs = ((0, 1), (0, 2), (1, 2))
        p = np.array([lvec[j] @ w[k] for j, k in pairs])
        r = np.array([lvec[j][0] * w[k][1] - lvec[j][1] * w[k][0] for j, k in pairs])
        motor = np.array(self.motor_inertias) if self.include_motor_inertia else np.zeros(3)
        for arr in (J, w, p, r, motor):
            arr.setflags(write=False)
        return DynamicsConstants(J=J, w=w, p=p, r=r, motor=motor)

    @property
    def torque_limit_array(self) -> np.ndarray:
        """Torque limits as an array, N·m."""
        return np.array(self.torque_limits)

    def with_real_joint_limits(self) -> PumaParams:
        """A copy with the real PUMA 560 joint ranges of :data:`PUMA560_JOINT_LIMITS`."""
        return replace(self, joint_limits=PUMA560_JOINT_LIMITS)
