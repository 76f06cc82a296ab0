"""Dynamics: inertia properties, passivity, Christoffel consistency and an independent 3-D RNEA."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import accels, joints, rates
from hypothesis import given
from reference_rnea import rnea_3d

from redundant_env.robot.dynamics import (
    coriolis_matrix,
    dynamics_terms,
    forward_dynamics,
    gravity_torque,
    inertia_matrix,
    inertia_matrix_derivative,
    inverse_dynamics,
    kinetic_energy,
    potential_energy,
    solve_spd3,
    total_energy,
    velocity_product,
)
from redundant_env.robot.params import PumaParams

NO_MOTOR = PumaParams(include_motor_inertia=False)


def fd(f, q, eps=1e-6):
    return np.stack([(f(q + eps * e) - f(q - eps * e)) / (2 * eps) for e in np.eye(3)], axis=-1)


@given(joints)
def test_inertia_symmetric_positive_definite(q):
    for p in (PumaParams(), NO_MOTOR):
        A = inertia_matrix(q, p)
        np.testing.assert_array_equal(A, A.T)
        assert np.linalg.eigvalsh(A).min() > 1e-4


@given(joints)
def test_inertia_derivative_equals_finite_differences(q):
    num = np.moveaxis(fd(inertia_matrix, q), -1, 0)
    np.testing.assert_allclose(inertia_matrix_derivative(q), num, atol=1e-8)


@given(joints, rates)
def test_christoffel_matrix_reproduces_velocity_product(q, qd):
    np.testing.assert_allclose(coriolis_matrix(q, qd) @ qd, velocity_product(q, qd), atol=1e-13)


@given(joints, rates)
def test_passivity_adot_minus_2c_is_skew(q, qd):
    Adot = np.einsum("iab,i->ab", inertia_matrix_derivative(q), qd)
    S = Adot - 2 * coriolis_matrix(q, qd)
    np.testing.assert_allclose(S + S.T, 0.0, atol=1e-13)


def test_passivity_check_can_fail():
    """Another factorisation with the same C q̇ (here C' = C + K, K q̇ = 0) is not skew: the
    identity singles out the Christoffel C, so the test above has teeth."""
    q, qd = np.array([0.2, 1.1, -0.6]), np.array([0.5, -1.0, 0.8])
    C = coriolis_matrix(q, qd)
    K = np.outer(np.array([1.0, 2.0, 3.0]), np.cross(qd, [0.0, 0.0, 1.0]))
    np.testing.assert_allclose(K @ qd, 0.0, atol=1e-15)
    Adot = np.einsum("iab,i->ab", inertia_matrix_derivative(q), qd)
    S = Adot - 2 * (C + K)
    assert np.abs(S + S.T).max() > 0.1


@given(joints, rates, accels)
def test_power_balance(q, qd, tau):
    """dE/dt = q̇ᵀ tau for the frictionless arm (the passivity identity along the flow)."""
    qdd = forward_dynamics(q, qd, tau)
    A = inertia_matrix(q)
    Adot = np.einsum("iab,i->ab", inertia_matrix_derivative(q), qd)
    dE = qd @ A @ qdd + 0.5 * qd @ Adot @ qd + gravity_torque(q) @ qd
    assert dE == pytest.approx(qd @ tau, abs=1e-10)


@given(joints)
def test_gravity_is_gradient_of_potential(q):
    np.testing.assert_allclose(gravity_torque(q), fd(potential_energy, q), atol=1e-7)


@given(joints, rates, accels)
def test_inverse_then_forward_dynamics_is_identity(q, qd, qdd):
    p = PumaParams(viscous_friction=(2.0, 1.0, 0.1), payload=1.5)
    tau = inverse_dynamics(q, qd, qdd, p)
    np.testing.assert_allclose(forward_dynamics(q, qd, tau, p), qdd, atol=1e-10)


@given(joints, rates, accels)
def test_closed_form_matches_3d_newton_euler(q, qd, qdd):
    """An independent derivation: RNEA on the full AKB link table, θ1, θ4, θ6 locked."""
    np.testing.assert_allclose(inverse_dynamics(q, qd, qdd, NO_MOTOR), rnea_3d(q, qd, qdd), atol=1e-9)


@given(joints, rates, accels)
def test_payload_matches_3d_newton_euler(q, qd, qdd):
    p = PumaParams(include_motor_inertia=False, payload=2.5)
    np.testing.assert_allclose(inverse_dynamics(q, qd, qdd, p), rnea_3d(q, qd, qdd, payload=2.5), atol=1e-9)


@given(joints, rates, accels)
def test_motor_inertia_adds_reflected_rotor_torque(q, qd, qdd):
    p = PumaParams()
    diff = inverse_dynamics(q, qd, qdd, p) - inverse_dynamics(q, qd, qdd, NO_MOTOR)
    np.testing.assert_allclose(diff, np.array(p.motor_inertias) * qdd, atol=1e-10)


def test_motor_inertias_are_jm_g_squared():
    p = PumaParams()
    np.testing.assert_allclose(
        p.motor_inertias,
        [409e-6 * 107.815**2, 299e-6 * 53.7063**2, 35e-6 * 71.923**2],
    )


def test_gravity_load_magnitude_at_horizontal_arm():
    """Arm stretched horizontally: tens of N·m on the shoulder, holding it up (negative)."""
    g = gravity_torque(np.array([0.0, np.pi / 2 + np.arctan2(0.0203, 0.4331), 0.0]))
    assert -60.0 < g[0] < -20.0


def test_friction_dissipates():
    p = PumaParams(viscous_friction=(1.0, 1.0, 0.1))
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 2.0])
    qdd = forward_dynamics(q, qd, np.zeros(3), p)
    A = inertia_matrix(q, p)
    Adot = np.einsum("iab,i->ab", inertia_matrix_derivative(q, p), qd)
    dE = qd @ A @ qdd + 0.5 * qd @ Adot @ qd + gravity_torque(q, p) @ qd
    assert dE == pytest.approx(-qd @ (np.array(p.viscous_friction) * qd))


def test_energy_split():
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 2.0])
    assert total_energy(q, qd) == pytest.approx(kinetic_energy(q, qd) + potential_energy(q))
    assert kinetic_energy(q, qd) > 0


def test_solve_spd3_matches_numpy():
    rng = np.random.default_rng(0)
    A = inertia_matrix(rng.uniform(-3, 3, (10, 3)))
    b = rng.normal(size=(10, 3))
    np.testing.assert_allclose(solve_spd3(A, b), np.linalg.solve(A, b[..., None])[..., 0])


def test_batched_equals_per_sample():
    rng = np.random.default_rng(2)
    q, qd, qdd = (rng.uniform(-3, 3, (3, 4, 3)) for _ in range(3))
    A, bias = dynamics_terms(q, qd)
    tau = inverse_dynamics(q, qd, qdd)
    C = coriolis_matrix(q, qd)
    for i in range(3):
        for j in range(4):
            a1, b1 = dynamics_terms(q[i, j], qd[i, j])
            np.testing.assert_allclose(A[i, j], a1)
            np.testing.assert_allclose(bias[i, j], b1)
            np.testing.assert_allclose(tau[i, j], inverse_dynamics(q[i, j], qd[i, j], qdd[i, j]))
            np.testing.assert_allclose(C[i, j], coriolis_matrix(q[i, j], qd[i, j]))


@pytest.mark.parametrize("name", ["q", "qd", "tau"])
def test_non_finite_inputs_raise(name):
    args = {"q": np.zeros(3), "qd": np.zeros(3), "tau": np.zeros(3)}
    args[name] = np.array([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=name):
        forward_dynamics(args["q"], args["qd"], args["tau"])
