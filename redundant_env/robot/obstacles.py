"""Static discs in the arm's plane and the arm's clearance from them (numpy, batched).

The arm is three capsules of radius :data:`LINK_RADIUS` about the segments shoulder → elbow,
elbow → wrist centre and wrist centre → tool point (the frames of
:mod:`redundant_env.robot.kinematics`: ``x`` horizontal, ``z`` up, from the shoulder). A disc is
``(x, z, ρ)`` (m); a row of :data:`MAX_DISCS` discs ``(…, MAX_DISCS, 3)`` marks an absent disc
with ``ρ <= 0``. The clearance of a configuration is

``c(q) = min over discs d and links k of (|c_d − p*_dk(q)| − ρ_d − LINK_RADIUS)``,

``p*_dk`` the point of link ``k`` nearest the disc's centre; ``c <= 0`` is contact. Its gradient
follows Maciejewski & Klein (1985): the nearest point moves with the link's point Jacobian,
``∇c = −uᵀ ∂p*/∂q`` with ``u`` the unit vector from ``p*`` to the centre (the motion of ``p*``
along the link does not change the distance to first order). Where no disc is present or the
clearance exceeds :data:`CLEARANCE_CAP` the clearance reads the cap and its gradient zero (the
observation's range). The compiled step computes the same (``redundant_env.engine._scalar``;
a test compares the two).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import PumaParams

__all__ = [
    "CLEARANCE_CAP",
    "CLEARANCE_START",
    "LINK_RADIUS",
    "MAX_DISCS",
    "check_discs",
    "clearance",
    "clearance_barrier",
    "link_points",
]

Array = NDArray[np.float64]
#: Discs per task (a row holds this many; absent ones have ``ρ <= 0``).
MAX_DISCS = 2
#: Half the thickness of each link, m (the capsules' radius).
LINK_RADIUS = 0.02
#: The largest clearance the observation reports, m: beyond it (or without a disc) it reads
#: this and its gradient zero.
CLEARANCE_CAP = 0.3
#: Default start of the clearance barrier, m (the env's ``clearance_margin``).
CLEARANCE_START = 0.05


def link_points(q: ArrayLike, p: PumaParams | None = None) -> Array:
    """Shoulder, elbow, wrist centre and tool point of ``q`` (``(…, 3)`` rad): ``(…, 4, 2)`` m."""
    p = PumaParams() if p is None else p
    q = np.asarray(q, dtype=float)
    f1 = q[..., 0]
    f2 = f1 + q[..., 1]
    f3 = f2 + q[..., 2]
    e = np.stack([p.a2 * np.cos(f1), -p.a2 * np.sin(f1)], axis=-1)
    w = e + np.stack([p.a3 * np.cos(f2) + p.d4 * np.sin(f2), -p.a3 * np.sin(f2) + p.d4 * np.cos(f2)], axis=-1)
    t = w + np.stack([p.d6 * np.sin(f3), p.d6 * np.cos(f3)], axis=-1)
    return np.stack([np.zeros_like(e), e, w, t], axis=-2)


def _point_jacobians(q: Array, p: PumaParams) -> Array:
    """``∂(point)/∂q`` of the four points of :func:`link_points`: ``(…, 4, 2, 3)``."""
    f1 = q[..., 0]
    f2 = f1 + q[..., 1]
    f3 = f2 + q[..., 2]
    t1 = np.stack([-p.a2 * np.sin(f1), -p.a2 * np.cos(f1)], axis=-1)
    t2 = np.stack([-p.a3 * np.sin(f2) + p.d4 * np.cos(f2), -p.a3 * np.cos(f2) - p.d4 * np.sin(f2)], axis=-1)
    t3 = np.stack([p.d6 * np.cos(f3), -p.d6 * np.sin(f3)], axis=-1)
    z = np.zeros_like(t1)
    cols = [
        [z, z, z],
        [t1, z, z],
        [t1 + t2, t2, z],
        [t1 + t2 + t3, t2 + t3, t3],
    ]
    return np.stack([np.stack(c, axis=-1) for c in cols], axis=-3)


def check_discs(discs: ArrayLike, name: str = "discs") -> Array:
    """``discs`` as a ``(MAX_DISCS, 3)`` array (``(x, z, ρ)`` m; fewer rows are padded with
    absent discs); ``ValueError`` naming ``name`` for a wrong shape or a non-finite value."""
    d = np.asarray(discs, dtype=float)
    if d.ndim != 2 or d.shape[1] != 3 or d.shape[0] > MAX_DISCS:
        raise ValueError(
            f"{name} must have shape (k, 3), k <= {MAX_DISCS}, of (x, z, radius) in m, got {d.shape}"
        )
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{name} must be finite, got {d.tolist()}")
    out = np.zeros((MAX_DISCS, 3))
    out[: len(d)] = d
    return out


def clearance(q: ArrayLike, discs: ArrayLike, p: PumaParams | None = None) -> tuple[Array, Array]:
    """The clearance ``c`` (m, ``(…)``) of ``q`` (``(…, 3)`` rad) from ``discs``
    (``(…, MAX_DISCS, 3)``, broadcast against ``q``'s leading axes) and its gradient
    ``∂c/∂q`` (``(…, 3)`` m/rad); see the module."""
    p = PumaParams() if p is None else p
    q = np.asarray(q, dtype=float)
    d = np.asarray(discs, dtype=float)
    pts = link_points(q, p)  # (…, 4, 2)
    jac = _point_jacobians(q, p)  # (…, 4, 2, 3)
    a, b = pts[..., :-1, :], pts[..., 1:, :]  # (…, 3, 2) the links' ends
    ja, jb = jac[..., :-1, :, :], jac[..., 1:, :, :]
    ctr = d[..., :, None, :2]  # (…, D, 1, 2)
    ab = (b - a)[..., None, :, :]  # (…, 1, 3, 2)
    s = np.clip(
        np.sum((ctr - a[..., None, :, :]) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-300), 0.0, 1.0
    )
    near = a[..., None, :, :] + s[..., None] * ab  # (…, D, 3, 2)
    diff = ctr - near
    dist = np.sqrt(np.sum(diff * diff, -1))
    raw = dist - d[..., :, None, 2] - LINK_RADIUS
    raw = np.where(d[..., :, None, 2] > 0.0, raw, np.inf)
    flat = raw.reshape(*raw.shape[:-2], -1)
    k = np.argmin(flat, axis=-1)
    c = np.take_along_axis(flat, k[..., None], -1)[..., 0]
    li = k % 3  # the link of the nearest pair
    u = diff / np.maximum(dist, 1e-300)[..., None]  # (…, D, 3, 2)
    uf = u.reshape(*u.shape[:-3], -1, 2)
    sf = np.broadcast_to(s, raw.shape).reshape(*raw.shape[:-2], -1)
    u_k = np.take_along_axis(uf, k[..., None, None], -2)[..., 0, :]  # (…, 2)
    s_k = np.take_along_axis(sf, k[..., None], -1)[..., 0]
    ja_k = np.take_along_axis(ja, li[..., None, None, None], -3)[..., 0, :, :]  # (…, 2, 3)
    jb_k = np.take_along_axis(jb, li[..., None, None, None], -3)[..., 0, :, :]
    jp = (1.0 - s_k)[..., None, None] * ja_k + s_k[..., None, None] * jb_k
    grad = -np.einsum("...i,...ij->...j", u_k, jp)
    capped = ~(c < CLEARANCE_CAP)
    c = np.where(capped, CLEARANCE_CAP, c)
    grad = np.where(capped[..., None], 0.0, grad)
    return c, grad


def clearance_barrier(c: ArrayLike, start: float = CLEARANCE_START) -> Array:
    """The clearance barrier ``(max(0, 1 − c / start))²``: 0 at ``start`` m and beyond, 1 at
    contact, above 1 inside an obstacle."""
    if not start > 0.0:
        raise ValueError(f"start must be > 0 m, got {start!r}")
    u = np.maximum(1.0 - np.asarray(c, dtype=float) / start, 0.0)
    return u * u
