"""An independent reference: 3-D recursive Newton-Euler on the AKB 1986 modified-DH table.

Written separately from the closed-form planar model (no shared code beyond the raw table): the
full 6-link PUMA chain with θ1 = θ4 = θ6 = 0 locked, following Craig, *Introduction to Robotics*,
§6.5 (outward velocity/acceleration recursion, inward force/moment recursion) in modified DH.
Gravity enters as an upward acceleration of the base. Returns the torques on joints 2, 3, 5.
"""

from __future__ import annotations

import numpy as np

from redundant_env.robot.params import AKB_LINKS


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rnea_3d(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    gravity: float = 9.81,
    payload: float = 0.0,
    d6: float = 0.05625,
) -> np.ndarray:
    """Link torques (no rotor inertia) of joints 2, 3, 5 for planar motion ``q = [θ2, θ3, θ5]``."""
    theta = {1: 0.0, 2: q[0], 3: q[1], 4: 0.0, 5: q[2], 6: 0.0}
    thd = {1: 0.0, 2: qd[0], 3: qd[1], 4: 0.0, 5: qd[2], 6: 0.0}
    thdd = {1: 0.0, 2: qdd[0], 3: qdd[1], 4: 0.0, 5: qdd[2], 6: 0.0}
    z = np.array([0.0, 0.0, 1.0])
    R, P = {}, {}
    # link 1 frame coincides with the base (α0 = a0 = d1 = 0)
    R[1] = _rot_z(theta[1])
    P[1] = np.zeros(3)
    for i in range(2, 7):
        row = AKB_LINKS[i]
        R[i] = _rot_x(row.alpha) @ _rot_z(theta[i])  # orientation of frame i in frame i-1
        P[i] = np.array([row.a, -np.sin(row.alpha) * row.d, np.cos(row.alpha) * row.d])
    w = {0: np.zeros(3)}
    wd = {0: np.zeros(3)}
    vd = {0: np.array([0.0, 0.0, gravity])}
    F, N = {}, {}
    for i in range(1, 7):
        Rt = R[i].T
        p = P[i]
        w[i] = Rt @ w[i - 1] + thd[i] * z
        wd[i] = Rt @ wd[i - 1] + np.cross(Rt @ w[i - 1], thd[i] * z) + thdd[i] * z
        vd[i] = Rt @ (np.cross(wd[i - 1], p) + np.cross(w[i - 1], np.cross(w[i - 1], p)) + vd[i - 1])
        if i == 1:
            F[i], N[i] = np.zeros(3), np.zeros(3)
            continue
        row = AKB_LINKS[i]
        m = row.mass
        pc = np.array(row.com)
        Ic = np.diag(row.inertia)
        if i == 6 and payload > 0.0:
            # a point mass at the flange, d6 along z6
            pf = np.array([0.0, 0.0, d6])
            mt = m + payload
            pct = (m * pc + payload * pf) / mt
            Ic = (
                Ic
                + m * ((pc - pct) @ (pc - pct) * np.eye(3) - np.outer(pc - pct, pc - pct))
                + payload * ((pf - pct) @ (pf - pct) * np.eye(3) - np.outer(pf - pct, pf - pct))
            )
            m, pc = mt, pct
        vdc = np.cross(wd[i], pc) + np.cross(w[i], np.cross(w[i], pc)) + vd[i]
        F[i] = m * vdc
        N[i] = Ic @ wd[i] + np.cross(w[i], Ic @ w[i])
        F[i] = (F[i], pc)
    f = {7: np.zeros(3)}
    n = {7: np.zeros(3)}
    tau = {}
    for i in range(6, 1, -1):
        Fi, pc = F[i]
        Rn = R[i + 1] if i < 6 else np.eye(3)
        Pn = P[i + 1] if i < 6 else np.zeros(3)
        f[i] = Rn @ f[i + 1] + Fi
        n[i] = N[i] + Rn @ n[i + 1] + np.cross(pc, Fi) + np.cross(Pn, Rn @ f[i + 1])
        tau[i] = n[i] @ z
    return np.array([tau[2], tau[3], tau[5]])


def tool_point_3d(q: np.ndarray, d6: float = 0.05625) -> np.ndarray:
    """Flange position in the base frame (x, y, z) from the same modified-DH chain."""
    theta = {1: 0.0, 2: q[0], 3: q[1], 4: 0.0, 5: q[2], 6: 0.0}
    T = np.eye(4)
    for i in range(2, 7):
        row = AKB_LINKS[i]
        Ti = np.eye(4)
        Ti[:3, :3] = _rot_x(row.alpha) @ _rot_z(theta[i])
        Ti[:3, 3] = [row.a, -np.sin(row.alpha) * row.d, np.cos(row.alpha) * row.d]
        T = T @ Ti
    return (T @ np.array([0.0, 0.0, d6, 1.0]))[:3]
