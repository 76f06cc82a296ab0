"""The compiled kernels against the numpy fallback built on the core functions."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from redundant_env import _kernels as K
from redundant_env._batch import ArmBatch
from redundant_env.control import ComputedTorqueController
from redundant_env.params import PumaParams
from redundant_env.simulate import simulate, summarize
from redundant_env.task import TaskConfig, make_task

pytestmark = pytest.mark.skipif(not K.HAVE_NUMBA, reason="numba not available")

MODEL = PumaParams()
SETUP = make_task()


def _pair(n, plant=MODEL, ctrl=None, factor=5.0, max_e=0.02, tasks=None):
    ctrl = ComputedTorqueController(model=MODEL) if ctrl is None else ctrl
    batches = [ArmBatch(n, "numba"), ArmBatch(n, "numpy")]
    for b in batches:
        for i in range(n):
            s = SETUP if tasks is None else tasks[i]
            b.set_arm(i, s.q_start, s.qd_start, s.task, plant, ctrl, factor, max_e)
    return batches


def _run_both(batches, actions):
    for step, a in enumerate(actions):
        for b in batches:
            b.s[:] = a
            b.advance(10, 1e-3, b.status == 0)
        kb, nb = batches
        np.testing.assert_array_equal(kb.status, nb.status, err_msg=f"step {step}")
        np.testing.assert_allclose(kb.q, nb.q, rtol=1e-9, atol=1e-11, err_msg=f"step {step}")
        np.testing.assert_allclose(kb.qd, nb.qd, rtol=1e-9, atol=1e-9, err_msg=f"step {step}")
        np.testing.assert_allclose(kb.metrics, nb.metrics, rtol=1e-7, atol=1e-9, err_msg=f"step {step}")
        np.testing.assert_allclose(kb.observe(), nb.observe(), rtol=1e-8, atol=1e-10)
        if np.all(kb.status != 0):
            break
    return batches


def test_kernel_equals_numpy_nominal_and_terminates_at_singularity():
    """Action 0 on the default task: both backends reach the torque termination together."""
    kb, _ = _run_both(_pair(2), [np.zeros(2)] * 150)
    assert np.all(kb.status == K.STATUS_TORQUE)
    assert np.allclose(kb.t, 1.0, atol=0.02)


def test_kernel_equals_numpy_with_mismatch_dls_and_varying_actions():
    rng = np.random.default_rng(0)
    plant = replace(MODEL, payload=1.5, viscous_friction=(1.0, 0.5, 0.05))
    ctrl = ComputedTorqueController(model=MODEL, dls_lambda_max=0.05, dls_threshold=0.02)
    tasks = [SETUP, make_task(TaskConfig(radius=0.08, direction=-1, q1_singular=0.3, gap=0.002))]
    actions = [rng.uniform(-4, 4, 3) for _ in range(60)]
    _run_both(_pair(3, plant, ctrl, tasks=[*tasks, SETUP]), actions)


def test_tracking_termination_and_joint_limit_status():
    kb, _ = _run_both(_pair(2, max_e=1e-9), [np.array([8.0, 8.0])] * 3)
    assert np.all(kb.status == K.STATUS_TRACKING)
    wide = replace(MODEL, joint_limits=((-10, 10), (-10, 10), (-10, 3.2)))  # θ5 starts at 3.197
    kb, _ = _run_both(_pair(2, wide), [np.array([8.0, -8.0])] * 20)
    assert K.STATUS_JOINT_LIMIT in kb.status


def test_kernel_matches_core_simulate_for_constant_self_motion():
    (kb,) = [_pair(1, factor=np.inf, max_e=np.inf)[0]]
    acc = np.zeros(K.METRIC_SIZE)
    for _ in range(50):
        kb.s[:] = 0.7
        kb.advance(10, 1e-3, np.ones(1, bool))
        m = kb.metrics[0]
        acc[[0, 1, 2, 8, 9, 10, 13]] += m[[0, 1, 2, 8, 9, 10, 13]]
        acc[4:7] = np.maximum(acc[4:7], m[4:7])
    rec = simulate(SETUP.task, SETUP.q_start, SETUP.qd_start, 0.5, self_motion=lambda t, q, qd, st: 0.7)
    s = summarize(rec)
    n = acc[13]
    assert n == 500
    np.testing.assert_allclose(acc[0:3] / n, [s[f"mean_abs_tau_{j}"] for j in (1, 2, 3)], rtol=1e-10)
    np.testing.assert_allclose(acc[4:7], [s[f"peak_abs_tau_cmd_{j}"] for j in (1, 2, 3)], rtol=1e-10)
    np.testing.assert_allclose(acc[8] / n * 1e3, s["mean_abs_ex_mm"], rtol=1e-8)
    np.testing.assert_allclose(np.sqrt(acc[10] / n) * 1e3, s["rms_error_mm"], rtol=1e-8)


def test_compiled_task_construction_equals_numpy(monkeypatch):
    cfg = TaskConfig(radius=0.07, period=3.5, q1_singular=-0.2, offset=-0.015)
    fast = make_task.__wrapped__(cfg, MODEL)
    monkeypatch.setattr(K, "HAVE_NUMBA", False)
    slow = make_task.__wrapped__(cfg, MODEL)
    np.testing.assert_allclose(fast.q_start, slow.q_start, atol=1e-12)
    np.testing.assert_allclose(fast.qd_start, slow.qd_start, atol=1e-12)


def test_branch_free_sincos_matches_libm():
    """The kernel's polynomial sin/cos against libm: within 1.2e-16 (an ulp of the result) up to
    |x| = 1e3, quadrant boundaries included; NaN for non-finite input."""
    rng = np.random.default_rng(3)
    xs = np.concatenate(
        [
            rng.uniform(-4 * np.pi, 4 * np.pi, 20000),
            np.arange(-16, 17) * (np.pi / 4),  # quadrant boundaries
            rng.uniform(-1e3, 1e3, 2000),
            [0.0, -0.0, 1e-300, -1e-12],
        ]
    )
    got = np.array([K._sincos(x) for x in xs])
    assert np.all(np.abs(got[:, 0] - [math.cos(x) for x in xs]) <= 1.2e-16)
    assert np.all(np.abs(got[:, 1] - [math.sin(x) for x in xs]) <= 1.2e-16)
    for bad in (np.inf, -np.inf, np.nan):
        assert np.all(np.isnan(K._sincos(bad)))


def _random_arms(n, seed):
    """``n`` arms with varied tasks, plants (payload, friction), controllers and self-motion."""
    rng = np.random.default_rng(seed)
    tasks = [SETUP, make_task(TaskConfig(radius=0.08, direction=-1, q1_singular=0.3, gap=0.002))]
    plants = [MODEL, replace(MODEL, payload=1.5, viscous_friction=(1.0, 0.5, 0.05))]
    ctrls = [
        ComputedTorqueController(model=MODEL),
        ComputedTorqueController(model=MODEL, dls_lambda_max=0.05, dls_threshold=0.02),
    ]
    arms = []
    for _ in range(n):
        arms.append(
            (
                tasks[rng.integers(2)],
                plants[rng.integers(2)],
                ctrls[rng.integers(2)],
                float(rng.choice([5.0, 0.3])),  # 0.3 × the torque limits ends some episodes early
                float(rng.uniform(-3, 3)),
            )
        )
    return arms


@pytest.mark.parametrize("parallel", [False, True])
def test_an_arm_computes_the_same_bits_in_any_lane_and_block(parallel):
    """70 arms span three blocks, SIMD lanes and the scalar remainder loop; each must equal the
    same arm advanced alone, bit for bit (status, state, metrics), inactive arms untouched."""
    n = 70
    arms = _random_arms(n, 0)
    big = ArmBatch(n, "numba", parallel_threshold=1 if parallel else 10**9)
    for i, (s, p, c, f, _) in enumerate(arms):
        big.set_arm(i, s.q_start, s.qd_start, s.task, p, c, f, 0.02)
    big.s[:] = [a[4] for a in arms]
    active = np.ones(n, bool)
    active[[5, 40, 66]] = False
    big.qd[12] = np.nan  # a non-finite state ends arm 12 at once
    frozen = big.q[active == 0].copy(), big.metrics[active == 0].copy()
    alone = []
    for i, (s, p, c, f, sm) in enumerate(arms):
        b = ArmBatch(1, "numba")
        b.set_arm(0, s.q_start, s.qd_start, s.task, p, c, f, 0.02)
        b.qd[0] = big.qd[i]
        b.s[:] = sm
        alone.append(b)
    for _ in range(40):
        run = active & (big.status == 0)
        big.advance(10, 1e-3, run)
        for i, b in enumerate(alone):
            if run[i]:
                b.advance(10, 1e-3, np.ones(1, bool))
                assert big.status[i] == b.status[0]
                np.testing.assert_array_equal(big.q[i], b.q[0])
                np.testing.assert_array_equal(big.qd[i], b.qd[0])
                np.testing.assert_array_equal(big.metrics[i], b.metrics[0])
    np.testing.assert_array_equal(big.q[active == 0], frozen[0])
    np.testing.assert_array_equal(big.metrics[active == 0], frozen[1])
    ended = set(big.status[active].tolist())
    assert {K.STATUS_OK, K.STATUS_TORQUE, K.STATUS_NONFINITE} <= ended


def test_a_slow_first_call_is_announced_once(monkeypatch, capsys):
    import time

    monkeypatch.setattr(K, "ANNOUNCE_AFTER_S", 0.01)
    monkeypatch.setattr(K, "HAVE_NUMBA", True)
    monkeypatch.setattr(K, "_WARM", set())
    with K.first_call("test kernel"):
        time.sleep(0.2)  # as a compilation would
    err = capsys.readouterr().err
    assert "compiling the numba kernels (test kernel) on first use" in err and "ready after" in err
    with K.first_call("test kernel"):
        time.sleep(0.05)
    assert capsys.readouterr().err == ""  # once per process
    with K.first_call("fast kernel"):
        pass  # a cache hit: nothing to say
    assert capsys.readouterr().err == ""
