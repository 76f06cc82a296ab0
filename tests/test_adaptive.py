"""The adaptive and integral laws: the regressor, the admissible box, the reference velocity,
the projection, anti-windup, convergence and robustness under perturbed plants."""

from __future__ import annotations

import itertools
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from conftest import accels, joints, rates
from hypothesis import given

import redundant_env  # noqa: F401
from baselines.tuning.robustness import CASES, random_action_episodes
from redundant_env.control.adaptive import (
    BASE_PARAMETERS,
    AdaptiveController,
    base_parameters,
    parameter_bounds,
    payload_direction,
    regressor,
)
from redundant_env.control.computed_torque import ComputedTorqueController
from redundant_env.control.self_motion import GradientLaw
from redundant_env.engine import Engine, episode_scores
from redundant_env.engine.paths import evaluate
from redundant_env.layout import CSTATE, H_MAX, N_BASE
from redundant_env.robot.dynamics import coriolis_matrix, gravity_torque, inertia_matrix
from redundant_env.robot.kinematics import jacobian
from redundant_env.robot.params import PumaParams
from redundant_env.tasks.circle import make_task

MODEL = PumaParams()
PLANTS = {
    "nominal": MODEL,
    "payload": replace(MODEL, payload=0.8),
    "no motor inertia": replace(MODEL, include_motor_inertia=False),
    "perturbed, payload, no motor": replace(
        MODEL,
        masses=tuple(np.array(MODEL.masses) * (1.07, 0.93, 1.1)),
        inertias=tuple(np.array(MODEL.inertias) * (1.07, 0.93, 1.1)),
        payload=0.4,
        include_motor_inertia=False,
    ),
}


@pytest.mark.parametrize("name", list(PLANTS))
@given(joints, rates, rates, accels)
def test_regressor_times_true_parameters_is_a_a_plus_c_v_plus_g(name, q, qd, v, a):
    p = PLANTS[name]
    lhs = regressor(q, qd, v, a, p) @ base_parameters(p)
    rhs = inertia_matrix(q, p) @ a + coriolis_matrix(q, qd, p) @ v + gravity_torque(q, p)
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-9)


def test_regressor_check_can_fail_and_depends_on_every_parameter():
    rng = np.random.default_rng(1)
    q, qd, v, a = (rng.normal(size=(64, 3)) for _ in range(4))
    Y = regressor(q, qd, v, a, MODEL)
    th = base_parameters(MODEL)
    truth = np.einsum("nij,nj->ni", inertia_matrix(q), a) + np.einsum("nij,nj->ni", coriolis_matrix(q, qd), v)
    truth += gravity_torque(q)
    for k, name in enumerate(BASE_PARAMETERS):
        bumped = th.copy()
        bumped[k] += 0.1
        err = np.abs(np.einsum("nik,k->ni", Y, bumped) - truth).max()
        assert err > 1e-3, f"{name} has no effect on the torque"


def test_regressor_is_batched_and_validates():
    q = np.zeros((4, 5, 3))
    assert regressor(q, q, q, q, MODEL).shape == (4, 5, 3, N_BASE)
    with pytest.raises(ValueError, match="qd"):
        regressor(np.zeros(3), np.array([np.nan, 0, 0]), np.zeros(3), np.zeros(3), MODEL)


def test_a_payload_moves_the_parameters_along_its_direction():
    d = base_parameters(replace(MODEL, payload=1.3)) - base_parameters(MODEL)
    np.testing.assert_allclose(d, 1.3 * payload_direction(MODEL), atol=1e-12)


def test_the_box_holds_every_admissible_plant_and_has_positive_definite_inertia():
    lo, hi = parameter_bounds(MODEL)
    rng = np.random.default_rng(2)
    for _ in range(200):  # the suites' perturbations (×0.9–1.1, payload 0–1 kg) and beyond
        f = rng.uniform(0.5, 1.5, 3)
        p = replace(
            MODEL,
            masses=tuple(np.array(MODEL.masses) * f),
            inertias=tuple(np.array(MODEL.inertias) * f),
            payload=rng.uniform(0.0, 2.0),
        )
        th = base_parameters(p)
        assert np.all(th >= lo - 1e-12) and np.all(th <= hi + 1e-12)
    assert np.all(lo[:5] > 0.0)  # inertias and rotors
    # A(q) is linear in θ: positive definite at every corner ⇒ in the whole box (λ_min concave)
    q2, q3 = np.meshgrid(np.linspace(-np.pi, np.pi, 25), np.linspace(-np.pi, np.pi, 25))
    q = np.stack([np.zeros(q2.size), q2.ravel(), q3.ravel()], -1)
    basis = np.stack([_inertia_of_unit(k, q) for k in range(N_BASE)], -1)  # (n, 3, 3, 11)
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))  # (2048, 11)
    assert len(corners) == 2**N_BASE
    for chunk in np.array_split(corners, 8):
        A = np.einsum("nijk,ck->cnij", basis, chunk)
        assert np.linalg.eigvalsh(A).min() > 1e-3


def _inertia_of_unit(k: int, q: np.ndarray) -> np.ndarray:
    """``A(q)`` of the unit parameter vector ``e_k``: the regressor's columns at unit accelerations."""
    z = np.zeros_like(q)
    cols = [
        regressor(q, z, z, np.broadcast_to(e, q.shape), replace(MODEL, gravity=0.0))[..., k]
        for e in np.eye(3)
    ]
    return np.stack(cols, -1)


def test_unit_inertias_reassemble_the_inertia_matrix():
    q = np.random.default_rng(3).uniform(-3, 3, (20, 3))
    A = sum(_inertia_of_unit(k, q) * t for k, t in enumerate(base_parameters(MODEL)))
    np.testing.assert_allclose(A, inertia_matrix(q), atol=1e-12)


def test_bad_bounds_raise():
    for kw in ({"mass_range": (1.2, 1.5)}, {"motor_range": (0.0, 1.5)}, {"payload_max": -1.0}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            AdaptiveController(model=MODEL, **kw)
    with pytest.raises(ValueError, match="gamma"):
        AdaptiveController(model=MODEL, gamma=-1.0)
    with pytest.raises(ValueError, match="lam"):
        AdaptiveController(model=MODEL, lam=0.0)


def test_reference_velocity_and_its_derivative():
    """``J q̇_r = ẋ_d + Λ e``, ``nᵀ q̇_r = s_f``, and ``q̈_r`` is the time derivative of ``q̇_r``
    along the motion (central differences of ``q(t ± δ) = q ± δ q̇``, ``s_f ± δ ṡ_f``)."""
    c = AdaptiveController(model=MODEL)
    task = make_task().task
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = np.array([0.0, 0.4, 2.0]) + rng.normal(0, 0.3, 3)
        qd = rng.normal(0, 1.0, 3)
        t, s_f, s_dot = rng.uniform(0, 4), rng.normal(), rng.normal()

        def ref(q_, t_, sf_, qd=qd, s_dot=s_dot):
            x_d, v_d, a_d = evaluate(task.row, t_)
            return c.reference(q_, qd, x_d, v_d, a_d, np.asarray(sf_), np.asarray(s_dot))

        qd_r, qdd_r, st = ref(q, t, s_f)
        x_d, v_d, _ = evaluate(task.row, t)
        np.testing.assert_allclose(jacobian(q) @ qd_r, v_d + c.lam * (x_d - st.x), atol=1e-12)
        assert st.n @ qd_r == pytest.approx(s_f, abs=1e-12)
        d = 1e-6
        fd = (ref(q + d * qd, t + d, s_f + d * s_dot)[0] - ref(q - d * qd, t - d, s_f - d * s_dot)[0]) / (
            2 * d
        )
        np.testing.assert_allclose(qdd_r, fd, atol=1e-6)


def test_the_estimate_never_leaves_its_box():
    c = AdaptiveController(model=MODEL, gamma=1e6)
    lo, hi = c.bounds
    cs = c.initial_state()
    np.testing.assert_array_equal(cs[CSTATE.theta], base_parameters(MODEL))
    x_d = np.array([0.7, 0.1])
    for k in range(50):  # a far target and huge gain: the raw update would run away
        q = np.array([0.0, 0.3, 2.0]) + 0.01 * k
        out = c.command(q, np.full(3, 3.0), x_d, np.zeros(2), np.zeros(2), 2.0, cs, 1e-3)
        cs = out.cstate
        assert np.all(cs[CSTATE.theta] >= lo) and np.all(cs[CSTATE.theta] <= hi)
    assert np.any(cs[CSTATE.theta] == lo) or np.any(cs[CSTATE.theta] == hi)


def test_with_the_true_model_and_no_adaptation_the_adaptive_law_tracks_like_computed_torque():
    """γ = 0, true model: ``σ`` dynamics ``σ̇ = −k_D σ``, the same error poles as Kp = 400, Kv = 40."""
    s = make_task()
    rms = {}
    for name, ctrl in (("ct", ComputedTorqueController()), ("ad", AdaptiveController(gamma=0.0))):
        e = Engine(1, 1e-3, 10)
        e.place(0, s.q_start, s.qd_start, s.task, MODEL, ctrl)
        for _ in range(400):
            e.step(np.zeros(1), law=GradientLaw(75.0, H_MAX))
        rms[name] = episode_scores(e.totals[0])["rms_error_mm"]
    assert rms["ad"] < 0.01 and rms["ct"] < 0.01  # micrometres, as the paper's law


def test_integral_is_held_while_saturated_and_clipped():
    c = ComputedTorqueController(model=MODEL, integral_gain=8000.0, integral_limit=1e-4)
    st = make_task()
    x_d, v_d, a_d = evaluate(st.task.row, 0.0)
    q, qd = st.q_start, st.qd_start
    cs = c.initial_state()
    cs[CSTATE.integral] = [5e-5, -5e-5]
    far = x_d + np.array([0.003, -0.002])  # a 3 mm error, no saturation
    out = c.command(q, qd, far, v_d, a_d, 0.0, cstate=cs, dt=1e-2)
    np.testing.assert_allclose(out.cstate[CSTATE.integral], [8e-5, -7e-5])
    out = c.command(q, qd, far + 0.05, v_d, a_d, 0.0, cstate=out.cstate, dt=1e-2)
    assert np.any(out.tau != out.tau_cmd)  # saturated: the integral holds
    np.testing.assert_allclose(out.cstate[CSTATE.integral], [8e-5, -7e-5])
    for _ in range(5):
        out = c.command(q, qd, far, v_d, a_d, 0.0, cstate=out.cstate, dt=1e-2)
    np.testing.assert_allclose(out.cstate[CSTATE.integral], [1e-4, -1e-4])  # clipped


def test_three_laps_with_an_unknown_payload_converge():
    """A constant 1 kg payload unknown to the model, three laps of the default circle with the
    analytic self-motion: under the adaptive law the last lap's RMS error is below 10 % of the
    first lap's; under computed torque it does not shrink."""
    from baselines.tuning.control_sweep import lap_errors

    adaptive = lap_errors("adaptive")
    assert adaptive[2] < 0.1 * adaptive[0], adaptive
    pinv = lap_errors("pinv")
    assert pinv[2] > 0.5 * pinv[0] and pinv[2] > 100 * adaptive[2], (pinv, adaptive)


@pytest.mark.parametrize("name, env_id, perturbed", [(c[0], c[1], c[2]) for c in CASES])
def test_random_actions_on_perturbed_plants_stay_finite_and_bounded(name, env_id, perturbed):
    """500 perturbed episodes of random actions per env (1,000 in all): no non-finite value, no
    estimate outside its box, and every episode that ends under the adaptive or the integral law
    but not under computed torque ends at a singular configuration or a joint limit."""
    n = 500
    ref = random_action_episodes(env_id, "pinv", n, **perturbed)
    assert ref["nonfinite"] == 0
    for law in ("adaptive", "pid"):
        r = random_action_episodes(env_id, law, n, **perturbed)
        assert r["nonfinite"] == 0 and r["excursion"] == 0.0
        assert "non-finite" not in r["reason"]
        for why, h, was in zip(r["reason"], r["h_end"], ref["reason"], strict=True):
            if why and not was:
                assert why == "joint limit" or h < 0.2, (law, why, h)
    # the projection holds where the true plant lies outside the box (no payload allowed, up to 1 kg)
    bad = random_action_episodes(env_id, "adaptive", 20, adaptation_gain=1e3, payload_bound=0.0, **perturbed)
    assert bad["nonfinite"] == 0 and bad["excursion"] == 0.0


def test_theta_hat_is_reset_each_episode_and_reported():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make("RedundantPuma-v0", task="random-mismatch", controller="adaptive")
    _, info = env.reset(seed=0)
    th0 = base_parameters(MODEL)
    np.testing.assert_array_equal(info["theta_hat"], th0)
    for _ in range(50):
        _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert np.abs(info["theta_hat"] - th0).max() > 1e-3  # it adapted
    _, info = env.reset(seed=1)
    np.testing.assert_array_equal(info["theta_hat"], th0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pid = gym.make("RedundantPuma-v0", controller="pid")
    _, info = pid.reset(seed=0)
    assert info["error_integral"].shape == (2,) and "theta_hat" not in info


def test_the_gains_are_the_best_of_the_committed_sweep():
    import json
    from pathlib import Path

    from redundant_env.layout import ADAPTATION_GAIN, INTEGRAL_GAIN, INTEGRAL_LIMIT

    res = json.loads((Path(__file__).parents[1] / "leaderboards" / "control-sweep.json").read_text())
    assert res["best"] == {
        "ki": INTEGRAL_GAIN,
        "integral_limit": INTEGRAL_LIMIT,
        "adaptation_gain": ADAPTATION_GAIN,
    }

    def rank(r):  # the sweep's documented rule: IQM at 0.1, then the mean return
        return round(r["return_iqm"], 1), r["return_mean"]

    pid = max(res["rows"]["pid"], key=rank)
    assert (pid["ki"], pid["integral_limit"]) == (INTEGRAL_GAIN, INTEGRAL_LIMIT)
    assert max(res["rows"]["adaptive"], key=rank)["adaptation_gain"] == ADAPTATION_GAIN
    assert INTEGRAL_GAIN < 400.0 * 40.0  # Routh–Hurwitz at the default Kp, Kv
