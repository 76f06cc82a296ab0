"""Control: the paper's law exactly, the null-space servo, saturation and validation."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import joints, rates
from hypothesis import given
from hypothesis import strategies as st

from redundant_env.control.computed_torque import ComputedTorqueController
from redundant_env.control.self_motion import gradient_self_motion
from redundant_env.robot.dynamics import gravity_torque, inertia_matrix, velocity_product
from redundant_env.robot.kinematics import (
    forward_kinematics,
    jacobian,
    jacobian_dot_qd,
    kinematic_state,
    manipulability,
    manipulability_gradient,
)
from redundant_env.robot.params import PumaParams

X_D, XD_D, XDD_D = np.array([0.7, 0.05]), np.array([0.1, -0.05]), np.array([-0.2, 0.3])
UNSAT = ComputedTorqueController(saturate=False)


@given(joints, rates)
def test_no_self_motion_is_exactly_paper_eq_6a(q, qd):
    if manipulability(q) < 1e-3:
        return
    J = jacobian(q)
    w = XDD_D + 40.0 * (XD_D - J @ qd) + 400.0 * (X_D - forward_kinematics(q))
    tau = inertia_matrix(q) @ np.linalg.pinv(J) @ (w - jacobian_dot_qd(q, qd))
    tau += velocity_product(q, qd) + gravity_torque(q)
    out = UNSAT.command(q, qd, X_D, XD_D, XDD_D)
    np.testing.assert_allclose(out.tau, tau, rtol=1e-9, atol=1e-9)


@given(joints, rates, st.floats(-5, 5))
def test_self_motion_leaves_task_acceleration_untouched(q, qd, s):
    if manipulability(q) < 1e-3:
        return
    J = jacobian(q)
    a0 = UNSAT.command(q, qd, X_D, XD_D, XDD_D).qdd_cmd
    a1 = UNSAT.command(q, qd, X_D, XD_D, XDD_D, self_motion=s).qdd_cmd
    np.testing.assert_allclose(J @ a1, J @ a0, atol=1e-9)
    n = kinematic_state(q, qd).n
    # the difference is the servo term n K_n (s - nᵀ q̇)
    np.testing.assert_allclose(a1 - a0, n * 20.0 * (s - n @ qd), atol=1e-9)


def test_servo_drives_null_space_speed():
    """With the plant equal to the model, the null-space speed obeys σ̇ = K_n (s − σ) + ṅᵀq̇."""
    from redundant_env.engine import rk4_step

    q, qd = np.array([0.3, 1.2, -0.8]), np.zeros(3)
    ctrl = ComputedTorqueController(saturate=False)
    x0 = forward_kinematics(q)
    for _ in range(300):  # 0.3 s = 6 time constants
        out = ctrl.command(q, qd, x0, np.zeros(2), np.zeros(2), self_motion=0.2)
        q, qd = rk4_step(q, qd, out.tau, 1e-3, ctrl.model)
    sigma = kinematic_state(q, qd).n @ qd
    assert sigma == pytest.approx(0.2, abs=0.02)
    assert np.linalg.norm(forward_kinematics(q) - x0) < 1e-4  # the tool stayed put


def test_gradient_self_motion_is_projected_gradient():
    q = np.array([0.3, 1.2, -0.8])
    st = kinematic_state(q, np.zeros(3))
    s = gradient_self_motion(st, 50.0)
    J = st.J
    proj = (np.eye(3) - np.linalg.pinv(J) @ J) @ manipulability_gradient(q)
    np.testing.assert_allclose(s * st.n, 50.0 * proj, atol=1e-12)
    assert s > 0  # moving along it increases h
    with pytest.raises(ValueError, match="alpha"):
        gradient_self_motion(st, -1.0)
    with pytest.raises(ValueError, match="alpha"):
        gradient_self_motion(st, float("nan"))


def test_saturation_clips_at_model_limits():
    p = PumaParams(torque_limits=(1.0, 1.0, 1.0))
    ctrl = ComputedTorqueController(model=p)
    out = ctrl.command(np.array([0.3, 1.2, -0.8]), np.zeros(3), X_D, XD_D, XDD_D)
    assert np.all(np.abs(out.tau) <= 1.0)
    assert np.abs(out.tau_cmd).max() > 1.0
    np.testing.assert_array_equal(out.tau, np.clip(out.tau_cmd, -1.0, 1.0))


def test_command_is_batched():
    rng = np.random.default_rng(0)
    q, qd = rng.uniform(-2, 2, (6, 3)), rng.uniform(-1, 1, (6, 3))
    s = rng.uniform(-1, 1, 6)
    ctrl = ComputedTorqueController()
    out = ctrl.command(q, qd, X_D, XD_D, XDD_D, s)
    for i in range(6):
        one = ctrl.command(q[i], qd[i], X_D, XD_D, XDD_D, s[i])
        np.testing.assert_allclose(out.tau[i], one.tau, rtol=1e-12)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"kp": 0.0}, "kp"),
        ({"kv": -1.0}, "kv"),
        ({"kp": float("inf")}, "kp"),
        ({"null_space_gain": -1.0}, "null_space_gain"),
        ({"model": "puma"}, "model"),
    ],
)
def test_invalid_controller_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        ComputedTorqueController(**kw)


@pytest.mark.parametrize("which", [2, 3, 4])
@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e-3j])
def test_non_finite_or_complex_targets_raise(which, bad):
    """A NaN, infinite or complex target would become a NaN (or truncated) torque."""
    args = [np.array([0.3, 1.2, 2.0]), np.zeros(3), X_D.copy(), XD_D.copy(), XDD_D.copy()]
    args[which] = args[which] + np.array([bad, 0.0])
    name = {2: "x_d", 3: "xd_d", 4: "xdd_d"}[which]
    with pytest.raises(ValueError, match=name):
        ComputedTorqueController().command(*args)


def test_non_finite_self_motion_raises():
    with pytest.raises(ValueError, match="self_motion"):
        ComputedTorqueController().command(np.zeros(3), np.zeros(3), X_D, XD_D, XDD_D, np.nan)


def test_damped_least_squares():
    from redundant_env.robot.kinematics import damped_pseudo_inverse, pseudo_inverse

    ctrl = ComputedTorqueController(dls_lambda_max=0.05, dls_threshold=0.02)
    assert ctrl.damping_sq(0.03) == 0.0  # above the threshold: plain pseudo-inverse
    assert ctrl.damping_sq(0.0) == pytest.approx(0.05**2)
    assert ctrl.damping_sq(0.01) == pytest.approx(0.05**2 * 0.25)
    J = jacobian(np.array([0.3, 1.2, -0.8]))
    lam2 = 0.01
    np.testing.assert_allclose(
        damped_pseudo_inverse(J, lam2), J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(2))
    )
    np.testing.assert_allclose(damped_pseudo_inverse(J, 0.0), pseudo_inverse(J))
    with pytest.raises(ValueError, match="damping_sq"):
        damped_pseudo_inverse(J, -1.0)
    # far from the singularity DLS changes nothing
    q, qd = np.array([0.3, 1.2, -0.8]), np.zeros(3)
    a = ComputedTorqueController().command(q, qd, X_D, XD_D, XDD_D)
    b = ctrl.command(q, qd, X_D, XD_D, XDD_D)
    if manipulability(q) > 0.02:
        np.testing.assert_allclose(a.tau_cmd, b.tau_cmd)
    # near the singularity (the task's tangent configuration, h = 0.25 % of h_max) it bounds
    # the command that the pseudo-inverse blows up
    from redundant_env.tasks.circle import make_task

    q_near = make_task().q_tangent
    x_near = forward_kinematics(q_near) + np.array([-1e-3, 0.0])  # a radial error of 1 mm
    a = UNSAT.command(q_near, qd, x_near, np.zeros(2), np.zeros(2))
    dls = ComputedTorqueController(saturate=False, dls_lambda_max=0.05, dls_threshold=0.02)
    b = dls.command(q_near, qd, x_near, np.zeros(2), np.zeros(2))
    assert np.abs(a.tau_cmd).max() > 1000.0
    assert np.abs(b.tau_cmd).max() < 100.0


def test_dls_needs_threshold():
    with pytest.raises(ValueError, match="dls_threshold"):
        ComputedTorqueController(dls_lambda_max=0.05)
    with pytest.raises(ValueError, match="dls_lambda_max"):
        ComputedTorqueController(dls_lambda_max=-1.0, dls_threshold=0.02)
