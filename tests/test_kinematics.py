"""Kinematics: closed forms against the paper's formulas, finite differences and identities."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import joints, rates
from hypothesis import given
from reference_rnea import tool_point_3d

from redundant_env.robot.kinematics import (
    DEFAULT_PARAMS as P,
)
from redundant_env.robot.kinematics import (
    find_singular_configuration,
    forward_kinematics,
    jacobian,
    jacobian_derivative,
    jacobian_dot_qd,
    joint_positions,
    kinematic_state,
    manipulability,
    manipulability_and_gradient,
    manipulability_gradient,
    max_manipulability,
    minors,
    null_space_direction,
    pseudo_inverse,
)
from redundant_env.tasks.circle import folded_tool_singularity

EPS = 1e-6
a2, a3, d4, d6 = P.a2, P.a3, P.d4, P.d6


def fd(f, q, eps=EPS):
    """Central finite differences of f along each joint, stacked on a new last axis."""
    return np.stack([(f(q + eps * e) - f(q - eps * e)) / (2 * eps) for e in np.eye(3)], axis=-1)


def paper_fk(q):
    q1, q2, q3 = q
    x = a2 * np.cos(q1) + a3 * np.cos(q1 + q2) + d4 * np.sin(q1 + q2) + d6 * np.sin(q1 + q2 + q3)
    z = -a2 * np.sin(q1) - a3 * np.sin(q1 + q2) + d4 * np.cos(q1 + q2) + d6 * np.cos(q1 + q2 + q3)
    return np.array([x, z])


@given(joints)
def test_forward_kinematics_is_paper_eqs_2_3(q):
    np.testing.assert_allclose(forward_kinematics(q), paper_fk(q), atol=1e-15)


@given(joints)
def test_forward_kinematics_matches_3d_dh_chain(q):
    p3 = tool_point_3d(q)
    np.testing.assert_allclose(forward_kinematics(q), p3[[0, 2]], atol=1e-14)
    assert p3[1] == pytest.approx(0.2435 - 0.0934)  # the plane's offset along the shoulder axis


@given(joints)
def test_jacobian_equals_finite_differences(q):
    np.testing.assert_allclose(jacobian(q), fd(forward_kinematics, q), atol=1e-8)


@given(joints)
def test_jacobian_derivative_equals_finite_differences(q):
    dJ = jacobian_derivative(q)  # (i, row, col)
    num = np.moveaxis(fd(jacobian, q), -1, 0)
    np.testing.assert_allclose(dJ, num, atol=1e-8)


@given(joints, rates)
def test_jdot_qd_equals_finite_differences(q, qd):
    eps = 1e-6
    Jdot = (jacobian(q + eps * qd) - jacobian(q - eps * qd)) / (2 * eps)
    np.testing.assert_allclose(jacobian_dot_qd(q, qd), Jdot @ qd, atol=1e-7)


@given(joints)
def test_gradient_equals_finite_differences(q):
    if manipulability(q) < 1e-3:  # h is not differentiable at h = 0
        return
    np.testing.assert_allclose(manipulability_gradient(q), fd(manipulability, q), atol=1e-8)


@given(joints)
def test_gradient_trace_identity(q):
    """∂h/∂q_i = h tr(∂J/∂q_i J⁺) (docs/dynamics.md §2)."""
    h = manipulability(q)
    if h < 1e-3:
        return
    dJ = jacobian_derivative(q)
    Jp = pseudo_inverse(jacobian(q))
    expected = h * np.einsum("irc,cr->i", dJ, Jp)
    np.testing.assert_allclose(manipulability_gradient(q), expected, atol=1e-12)


@given(joints)
def test_null_space_identities(q):
    J = jacobian(q)
    h = manipulability(q)
    n = null_space_direction(q)
    c = np.cross(J[0], J[1])
    assert np.linalg.norm(c) == pytest.approx(h, abs=1e-15)
    assert h**2 == pytest.approx(np.linalg.det(J @ J.T), abs=1e-12)
    if h < 1e-6:
        return
    np.testing.assert_allclose(J @ n, 0.0, atol=1e-14)
    assert np.linalg.norm(n) == pytest.approx(1.0)
    Jp = pseudo_inverse(J)
    np.testing.assert_allclose(J @ Jp, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(np.eye(3) - Jp @ J, np.outer(n, n), atol=1e-9)
    np.testing.assert_allclose(Jp, np.linalg.pinv(J), atol=1e-9)


@given(joints)
def test_paper_eq_11_typo_det_JtJ_vanishes(q):
    """Eq. 11 writes det(JᵀJ): for a 2×3 J that 3×3 matrix has rank 2, so it is always 0."""
    J = jacobian(q)
    assert abs(np.linalg.det(J.T @ J)) < 1e-12


def paper_me(q):
    """Paper eq. 12: Me11 and Me22 as printed; Me12 as printed and corrected."""
    q1, q2, q3 = q
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    s123, c123 = np.sin(q1 + q2 + q3), np.cos(q1 + q2 + q3)
    me11 = (
        3 * d6**2 * c123**2
        + 2 * a3**2 * s12**2
        + a2**2 * s1**2
        + 2 * d4**2 * c12**2
        + 4 * d6 * d4 * c12 * c123
        - 4 * d6 * a3 * s12 * c123
        - 2 * a2 * d6 * s1 * c123
        - 4 * d4 * a3 * c12 * s12
        - 2 * d4 * a2 * c12 * s1
        + 2 * a2 * a3 * s1 * s12
    )
    me22 = (
        3 * d6**2 * s123**2
        + 2 * a3**2 * c12**2
        + 2 * d4**2 * s12**2
        + 4 * d6 * d4 * s12 * s123
        + 4 * d6 * a3 * c12 * s123
        + 2 * a2 * d6 * c1 * s123
        + 4 * d4 * a3 * s12 * c12
        + 2 * d4 * a2 * s12 * c1
        + 2 * a2 * a3 * c1 * c12
        + a2**2 * c1**2
    )
    common = (
        -3 * d6**2 * c123 * s123
        - 2 * d6 * d4 * np.sin(2 * (q1 + q2) + q3)
        - 2 * d6 * a3 * np.cos(2 * (q1 + q2) + q3)
        - a2 * d6 * np.cos(2 * q1 + q2 + q3)
        - d4**2 * np.sin(2 * (q1 + q2))
        - 2 * a3 * d4 * np.cos(2 * (q1 + q2))
        + a2 * a3 * np.sin(2 * q1 + q2)
        + a2**2 * c1 * s1
    )
    me12_printed = common - 2 * a2 * d4 * np.cos(2 * q1 + q2) + a2**2 * np.sin(2 * (q1 + q2))
    me12_fixed = common - a2 * d4 * np.cos(2 * q1 + q2) + a3**2 * np.sin(2 * (q1 + q2))
    return me11, me22, me12_printed, me12_fixed


@given(joints)
def test_paper_eq_12_entries_are_J_Jt(q):
    """Me11, Me22 as printed are (J Jᵀ)11, (J Jᵀ)22. Me12 carries two typos: `a2² sin 2(q1+q2)`
    should be `a3² sin 2(q1+q2)` and `-2 a2 d4 cos(2q1+q2)` should be `-a2 d4 cos(2q1+q2)`."""
    JJt = jacobian(q) @ jacobian(q).T
    me11, me22, _, me12 = paper_me(q)
    np.testing.assert_allclose([me11, me22, me12], [JJt[0, 0], JJt[1, 1], JJt[0, 1]], atol=1e-14)


def test_paper_eq_12_printed_me12_is_wrong():
    q = np.array([0.3, 1.1, -0.4])
    JJt = jacobian(q) @ jacobian(q).T
    _, _, printed, _ = paper_me(q)
    assert abs(printed - JJt[0, 1]) > 1e-2


@given(joints)
def test_paper_eq_14_reading(q):
    """∂h/∂q_i = (∂Me11 Me22 + Me11 ∂Me22 - 2 Me12 ∂Me12) / (2h): eq. 14 with ∂_i on the first
    factor of each product."""
    h = manipulability(q)
    if h < 1e-3:
        return
    J, dJ = jacobian(q), jacobian_derivative(q)
    Me = J @ J.T
    dMe = dJ @ J.T + J @ np.swapaxes(dJ, -1, -2)
    num = dMe[:, 0, 0] * Me[1, 1] + Me[0, 0] * dMe[:, 1, 1] - 2 * Me[0, 1] * dMe[:, 0, 1]
    np.testing.assert_allclose(manipulability_gradient(q), num / (2 * h), atol=1e-12)


def test_q0_makes_all_minors_vanish_and_is_tool_folded_back():
    q0 = folded_tool_singularity()
    np.testing.assert_allclose(minors(q0), 0.0, atol=1e-12)
    assert manipulability(q0) < 1e-12
    pts = joint_positions(q0)
    # shoulder, elbow, wrist and tool on the x axis; the tool points back towards the shoulder
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-12)
    assert pts[3, 0] < pts[2, 0]
    assert pts[3, 0] == pytest.approx(a2 + np.hypot(a3, d4) - d6, abs=1e-12)
    assert abs(np.degrees(q0[2])) == pytest.approx(177.3, abs=0.1)  # outside the real ±100°


@pytest.mark.parametrize("q1", [-1.0, 0.0, 0.7])
def test_singular_finder_converges_along_the_family(q1):
    g = np.arctan2(d4, a3)
    q = find_singular_configuration(np.array([q1, g + 0.1, -np.pi / 2 - g - 0.1]))
    assert q[0] == q1
    assert manipulability(q) < 1e-12


def test_singular_finder_finds_stretched_arm():
    q = find_singular_configuration(np.array([0.0, 1.5, 0.1]))
    assert manipulability(q) < 1e-12
    pts = joint_positions(q)
    radius = np.linalg.norm(pts[3])
    assert radius == pytest.approx(a2 + np.hypot(a3, d4) + d6, abs=1e-9)  # workspace boundary


def test_pseudo_inverse_is_finite_at_singularity():
    Jp = pseudo_inverse(jacobian(folded_tool_singularity()))
    assert np.all(np.isfinite(Jp))
    _h, g, n = manipulability_and_gradient(folded_tool_singularity())
    assert np.all(np.isfinite(g)) and np.all(np.isfinite(n))


def test_max_manipulability():
    hmax, q_star = max_manipulability()
    assert manipulability(q_star) == pytest.approx(hmax)
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (20000, 3))
    assert manipulability(qs).max() <= hmax + 1e-12
    np.testing.assert_allclose(manipulability_gradient(q_star), 0.0, atol=1e-8)


def test_batched_equals_per_sample():
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (4, 5, 3))
    qd = rng.uniform(-2, 2, (4, 5, 3))
    st = kinematic_state(q, qd)
    for i in range(4):
        for j in range(5):
            one = kinematic_state(q[i, j], qd[i, j])
            for a, b in zip(st, one, strict=True):
                np.testing.assert_allclose(a[i, j], b, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(minors(q)[i, j], minors(q[i, j]))
            np.testing.assert_allclose(jacobian_derivative(q)[i, j], jacobian_derivative(q[i, j]))
            np.testing.assert_allclose(joint_positions(q)[i, j], joint_positions(q[i, j]))


def test_kinematic_state_agrees_with_separate_functions():
    q, qd = np.array([0.2, 0.9, -1.3]), np.array([0.5, -0.2, 1.0])
    st = kinematic_state(q, qd)
    np.testing.assert_allclose(st.x, forward_kinematics(q))
    np.testing.assert_allclose(st.J, jacobian(q))
    np.testing.assert_allclose(st.xd, jacobian(q) @ qd)
    np.testing.assert_allclose(st.Jdot_qd, jacobian_dot_qd(q, qd))
    np.testing.assert_allclose(st.h, manipulability(q))
    np.testing.assert_allclose(st.n, null_space_direction(q))
    np.testing.assert_allclose(st.grad_h, manipulability_gradient(q))


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(2),
        np.zeros((4, 2)),
        1.0,
        [0.0, np.nan, 0.0],
        [np.inf, 0.0, 0.0],
        np.array([0.1 + 1e-3j, 0.0, 0.0]),
        ["0.1", "0", "0"],
        np.array([0.1, 0.0, 0.0], dtype=object),
        [[0.0, 0.0, 0.0], [0.0, 0.0]],
    ],
    ids=repr,
)
def test_invalid_q_raises(bad):
    with pytest.raises(ValueError, match="q"):
        forward_kinematics(bad)
    with pytest.raises(ValueError, match="q"):
        manipulability_gradient(bad)


def test_invalid_qd_raises():
    with pytest.raises(ValueError, match="qd"):
        jacobian_dot_qd(np.zeros(3), [0.0, np.nan, 0.0])


def test_pseudo_inverse_rejects_wrong_shape():
    with pytest.raises(ValueError, match="J"):
        pseudo_inverse(np.zeros((3, 3)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e-3j])
def test_pseudo_inverses_reject_non_finite_or_complex_jacobians(bad):
    from redundant_env.robot.kinematics import damped_pseudo_inverse

    J = np.tile(jacobian(np.array([0.3, 1.2, 2.0])), (4, 1, 1)).astype(np.result_type(bad, float))
    J[2, 1, 0] += bad
    with pytest.raises(ValueError, match="J"):
        pseudo_inverse(J)
    with pytest.raises(ValueError, match="J"):
        damped_pseudo_inverse(J, 1e-4)
    with pytest.raises(ValueError, match="damping_sq"):
        damped_pseudo_inverse(jacobian(np.array([0.3, 1.2, 2.0])), bad)
