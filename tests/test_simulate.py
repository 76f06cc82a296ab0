"""Simulation: integrator accuracy, energy conservation, early stops and the paper's phenomenon."""

from __future__ import annotations

import numpy as np
import pytest

from redundant_env.control.computed_torque import ComputedTorqueController
from redundant_env.control.self_motion import gradient_self_motion
from redundant_env.engine import rk4_step
from redundant_env.robot.dynamics import total_energy
from redundant_env.robot.kinematics import forward_kinematics, max_manipulability
from redundant_env.robot.params import PumaParams
from redundant_env.simulate import simulate
from redundant_env.tasks.circle import CircleTask, make_task


def _free_run(q, qd, dt, T, p):
    for _ in range(round(T / dt)):
        q, qd = rk4_step(q, qd, np.zeros(3), dt, p)
    return q, qd


@pytest.mark.parametrize("motor", [True, False])
def test_unforced_arm_conserves_energy(motor):
    """tau = 0, no friction, RK4 at 1 kHz for 5 s of free swinging: |ΔE| < 1e-7 J
    (measured: 7e-12 J with rotor inertia, 3e-9 J without)."""
    p = PumaParams(include_motor_inertia=motor)
    q, qd = np.array([0.3, 1.0, -0.5]), np.array([1.0, -2.0, 3.0])
    E0 = total_energy(q, qd, p)
    energies = []
    for _ in range(5000):
        q, qd = rk4_step(q, qd, np.zeros(3), 1e-3, p)
        energies.append(total_energy(q, qd, p))
    assert np.abs(np.array(energies) - E0).max() < 1e-7
    assert np.abs(qd).max() > 1.0  # it really moved


def test_rk4_is_fourth_order():
    p = PumaParams(include_motor_inertia=False)
    q0, qd0 = np.array([0.3, 1.0, -0.5]), np.array([1.0, -2.0, 3.0])
    ref = _free_run(q0, qd0, 1e-4, 0.4, p)[0]
    e1 = np.linalg.norm(_free_run(q0, qd0, 0.02, 0.4, p)[0] - ref)
    e2 = np.linalg.norm(_free_run(q0, qd0, 0.01, 0.4, p)[0] - ref)
    assert 10.0 < e1 / e2 < 24.0  # 2^4 = 16


def test_rk4_step_is_batched():
    rng = np.random.default_rng(0)
    q, qd, tau = (rng.uniform(-1, 1, (5, 3)) for _ in range(3))
    qn, qdn = rk4_step(q, qd, tau, 1e-3, PumaParams())
    for i in range(5):
        a, b = rk4_step(q[i], qd[i], tau[i], 1e-3, PumaParams())
        np.testing.assert_allclose(qn[i], a, rtol=1e-13)
        np.testing.assert_allclose(qdn[i], b, rtol=1e-13)


@pytest.fixture(scope="module")
def setup():
    return make_task()


@pytest.fixture(scope="module")
def hmax():
    return max_manipulability()[0]


def test_record_shapes_and_tracking_away_from_singularity(setup):
    rec = simulate(setup.task, setup.q_start, setup.qd_start, 0.5)
    assert rec.status == "completed"
    assert rec.q.shape == (500, 3) and rec.x.shape == (500, 2) and rec.h.shape == (500,)
    np.testing.assert_allclose(rec.t[1] - rec.t[0], 1e-3)
    assert np.abs(rec.error).max() < 1e-5  # 10 µm before the singular neighbourhood


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_non_finite_state_stops_with_reason(setup):
    def explode(t, q, qd, st):
        return 1e308 if t > 0.05 else 0.0

    rec = simulate(setup.task, setup.q_start, setup.qd_start, 0.2, self_motion=explode)
    assert rec.status == "non-finite"
    assert 0 < len(rec.t) < 200
    for arr in (rec.q, rec.qd, rec.tau, rec.tau_cmd, rec.x, rec.h):
        assert np.all(np.isfinite(arr))


def test_joint_limit_stops_with_reason():
    p = PumaParams().with_real_joint_limits()
    q0 = np.array([-0.3, 1.0, 1.6])  # θ5 at 91.7°, 8° from its limit
    task = CircleTask(tuple(forward_kinematics(q0)), 1e-9, 4.0)  # hold the tool still
    rec = simulate(
        task,
        q0,
        np.zeros(3),
        2.0,
        ComputedTorqueController(model=p),
        self_motion=lambda t, q, qd, st: 2.0 * np.sign(st.n[2]),
    )
    assert rec.status == "joint limit"
    assert len(rec.t) < 2000


def test_start_outside_joint_limits_raises(setup):
    ctrl = ComputedTorqueController(model=PumaParams().with_real_joint_limits())
    with pytest.raises(ValueError, match="joint limits"):
        simulate(setup.task, setup.q_start, setup.qd_start, 0.1, ctrl)


@pytest.mark.parametrize("kw,match", [({"dt": 0.0}, "dt"), ({"duration": -1.0}, "duration")])
def test_invalid_arguments_raise(setup, kw, match):
    args = {"duration": 0.1} | kw
    with pytest.raises(ValueError, match=match):
        simulate(setup.task, setup.q_start, setup.qd_start, **args)


def test_paper_phenomenon(setup, hmax):
    """Without self-motion the arm reaches the singular neighbourhood and the commanded torque
    blows past the actuator limits; with the analytic self-motion (α = 75, the baseline's) min h stays above
    25 % of the workspace maximum and the RMS tracking error below 1 mm."""
    T = setup.duration
    plain = simulate(setup.task, setup.q_start, setup.qd_start, T)
    assert plain.status == "completed"
    assert plain.h.min() < 0.02 * hmax
    limits = np.array(PumaParams().torque_limits)
    assert np.any(np.abs(plain.tau_cmd).max(axis=0) > limits)
    i = int(np.argmax(np.abs(plain.tau_cmd).max(axis=1) / limits.max()))
    assert abs(plain.t[i] - setup.config.t_tangent) < 0.05  # the blow-up happens at x0

    grad = simulate(
        setup.task,
        setup.q_start,
        setup.qd_start,
        T,
        self_motion=lambda t, q, qd, st: float(gradient_self_motion(st, 75.0)),
    )
    assert grad.status == "completed"
    assert grad.h.min() > 0.25 * hmax
    rms = np.sqrt(np.mean(np.sum(grad.error**2, axis=1)))
    assert rms < 1e-3
    assert np.all(np.abs(grad.tau_cmd) <= limits)


@pytest.mark.slow
def test_halving_the_step_changes_the_analytic_run_little(setup):
    """The claim in simulate.py's docstring: with the analytic self-motion, halving dt changes
    the mean torques by at most 0.05 % and min h by 0.02 % (measured 0.045 % for τ3; run with
    ``-m slow``)."""
    from redundant_env.simulate import summarize

    def run(dt):
        rec = simulate(
            setup.task,
            setup.q_start,
            setup.qd_start,
            setup.duration,
            dt=dt,
            self_motion=lambda t, q, qd, st: float(gradient_self_motion(st, 75.0)),
        )
        return summarize(rec)

    a, b = run(1e-3), run(5e-4)
    for k, tol in (
        ("mean_abs_tau_1", 5e-4),
        ("mean_abs_tau_2", 5e-4),
        ("mean_abs_tau_3", 5e-4),
        ("min_h_m2", 3e-4),
    ):
        assert abs(a[k] - b[k]) < tol * abs(b[k]), k
    assert b["rms_error_mm"] == pytest.approx(a["rms_error_mm"] / 2, rel=0.1)  # the ZOH error halves


def test_a_non_finite_self_motion_is_a_clear_error():
    from redundant_env.tasks.circle import make_task

    s = make_task()
    with pytest.raises(ValueError, match="self_motion returned nan"):
        simulate(s.task, s.q_start, s.qd_start, 0.01, self_motion=lambda t, q, qd, st: float("nan"))
