"""RedundantPuma-v1: the task suite, joint ranges, score terms and splits."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import redundant_env  # noqa: F401  (registers the env ids)
from redundant_env.envs.env_v1 import RedundantPumaV1Env
from redundant_env.layout import H_MAX, OBS, OBS_V1
from redundant_env.robot.kinematics import forward_kinematics
from redundant_env.robot.params import PumaParams
from redundant_env.tasks.suite import (
    FAMILIES,
    JOINT_LIMITS,
    SPLITS,
    crossings,
    make_suite_setup,
    sample_task,
    singular_radius,
)

P = PumaParams()
TRAIN = list(range(SPLITS["train"][0], SPLITS["train"][0] + 60))
TEST = list(range(SPLITS["test"][0], SPLITS["test"][0] + 30))


def _polar(x):
    return math.atan2(x[1], x[0])


def test_every_family_is_drawn_and_its_derivatives_are_those_of_the_position():
    seen = set()
    h = 1e-5
    t = np.linspace(0.0, 12.0, 97)
    for s in TRAIN[:40]:
        task = sample_task(s)
        seen.add(task.family)
        _x, v, a = task.path.desired(t)
        xp, vp, _ = task.path.desired(t + h)
        xm, vm, _ = task.path.desired(t - h)
        np.testing.assert_allclose(v, (xp - xm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-7)
    assert seen == set(FAMILIES)


@pytest.mark.parametrize("seeds", [TRAIN, TEST], ids=["train", "test"])
def test_every_task_crosses_the_singular_image_at_two_points_per_lap(seeds):
    """The documented distance is zero: the path crosses the circle rho = R_s (the image of the
    interior singular family) at two or more points per lap, spanning at least 0.1 rad of polar
    angle (8 cm), outward and inward; the first outward crossing is at t_first."""
    R = singular_radius()
    for s in seeds:
        task = sample_task(s)
        cr = crossings(task.path, R, 0.0, task.path.period)
        assert cr.size >= 2, (s, cr)
        pts = task.path.desired(cr)[0]
        angles = np.array([_polar(p) for p in pts])
        assert np.ptp(angles) >= 0.1, (s, angles)
        np.testing.assert_allclose(np.linalg.norm(pts, axis=-1), R, atol=1e-9)
        first = crossings(task.path, R, 0.0, task.t_first + 1e-6)
        assert first.size >= 1 and abs(first[0] - task.t_first) < 1e-6, (s, first, task.t_first)
        rho_after = np.linalg.norm(task.path.desired(task.t_first + 1e-3)[0])
        assert rho_after > R  # outward


def test_the_start_is_on_the_path_within_the_joint_ranges_and_seeds_reproduce():
    lims = np.array(JOINT_LIMITS)
    for s in TRAIN[:20] + TEST[:10]:
        task = sample_task(s)
        st = make_suite_setup(task, P)
        np.testing.assert_allclose(forward_kinematics(st.q_start, P), task.path.desired(0.0)[0], atol=1e-12)
        assert np.all((st.q_start > lims[:, 0]) & (st.q_start < lims[:, 1]))
        again = sample_task.__wrapped__(s)
        np.testing.assert_array_equal(again.path.row, task.path.row)
    assert SPLITS["train"][1] <= SPLITS["test"][0]


def _rollout(policy, seeds, **kwargs):
    env = gym.make_vec(
        "RedundantPuma-v1", num_envs=len(seeds), vectorization_mode="vector_entry_point", **kwargs
    )
    obs, info = env.reset(seed=0, options={"task_seeds": list(seeds)})
    n = len(seeds)
    done = np.zeros(n, bool)
    term = np.zeros(n, bool)
    reasons = np.full(n, "", dtype=object)
    h_min = np.full(n, np.inf)
    for _ in range(1200):
        obs, _r, te, tr, info = env.step(policy(obs).astype(np.float32).reshape(n, 1))
        live = ~done
        h_min[live] = np.minimum(h_min[live], info["h_min"][live])
        reasons[live & te] = info["termination"][live & te]
        term |= live & te
        done |= te | tr
        if done.all():
            break
    return term, reasons, h_min / H_MAX


def test_without_self_motion_the_arm_meets_the_singularity():
    """No avoidance fails on nearly every task: it terminates or its h falls below 5 % of h_max."""
    term, _, h = _rollout(lambda o: np.zeros(o.shape[0]), TRAIN[:32], split="train")
    assert np.mean(term | (h < 0.05)) >= 0.9


def test_a_steady_drift_ends_at_the_wrist_limit():
    term, reasons, _ = _rollout(lambda o: np.full(o.shape[0], 0.2), TRAIN[:8], split="train")
    assert term.all() and set(reasons) == {"joint limit"}


def test_task_seed_option_and_split_checks():
    env = RedundantPumaV1Env(split="test")
    _, info = env.reset(seed=3)
    lo, hi = SPLITS["test"]
    assert lo <= info["task_seed"] < hi
    _, info = env.reset(options={"task_seed": lo + 7})
    assert info["task_seed"] == lo + 7
    with pytest.raises(ValueError, match="task_seed"):
        env.reset(options={"task_seed": 5})  # a train seed on the test split
    with pytest.raises(ValueError, match="task_seed"):
        RedundantPumaEnv0().reset(options={"task_seed": 5})


def RedundantPumaEnv0():
    from redundant_env.envs.env import RedundantPumaEnv

    return RedundantPumaEnv()


def test_the_observation_keeps_v0_fields_and_adds_the_joint_ranges():
    env = RedundantPumaV1Env()
    obs, _ = env.reset(seed=0)
    assert obs.shape == (OBS_V1.size,) and OBS_V1.size == OBS.size + 3
    assert [n for n, _ in OBS_V1.fields[: len(OBS.fields)]] == list(OBS.names)
    q, _ = env.unwrapped.state
    lims = np.array(JOINT_LIMITS)
    u = (q - lims.mean(axis=1)) / (0.5 * (lims[:, 1] - lims[:, 0]))
    np.testing.assert_allclose(obs[OBS_V1.q_range], u, rtol=1e-6)
    np.testing.assert_allclose(obs[OBS.sin_q], np.sin(q), atol=1e-6)


def test_the_reward_is_the_documented_sum_of_its_terms():
    env = RedundantPumaV1Env(reward_joint_limits=2.0, reward_self_motion=3.0, limit_margin=0.2)
    env.reset(seed=1)
    for a in (0.5, -0.3, 0.1):
        _, r, term, _, info = env.step(np.array([a], dtype=np.float32))
        expect = (
            info["h_min"] / H_MAX
            - math.sqrt(info["e_sq_mean"]) * 1e3
            - info["tau_dyn_sq"]
            - 3.0 * info["effort"]
            - 2.0 * info["limit"]
            - 50.0 * term
        )
        assert r == pytest.approx(expect, rel=1e-12, abs=1e-12)
        assert info["effort"] == pytest.approx(a * a, rel=1e-6)


def test_the_joint_limit_barrier():
    from redundant_env.engine._numpy import barrier, joint_range

    u = joint_range(np.array([0.0, 1.0, 3.0]), np.array([-1.0, 0.0, -np.inf]), np.array([1.0, 4.0, np.inf]))
    np.testing.assert_allclose(u, [0.0, -0.5, 0.0])
    np.testing.assert_allclose(barrier(np.array([0.2, -0.75, 1.0, 1.2]), 0.5), [0.0, 0.25, 1.0, 1.96])


def test_the_task_table_holds_both_splits_and_equals_a_fresh_construction():
    """The committed table (``python -m redundant_env.tasks.suite_table --build``) covers every seed of both
    splits for the nominal model, and a sample of its rows, nominal and perturbed, equals the
    tasks built afresh: the same path row bit for bit, the same start state."""
    from redundant_env.engine import HAVE_NUMBA, pack_params
    from redundant_env.tasks.suite_table import _table_row, load_table, task_setup

    table = load_table()
    assert table is not None, "redundant_env/data/v1_tasks.npz is missing"
    index, rows, model = table
    assert set(index) == {s for lo, hi in SPLITS.values() for s in range(lo, hi)}
    np.testing.assert_array_equal(model, pack_params(P))
    rng = np.random.default_rng(0)
    for seed in [0, SPLITS["test"][0], *rng.choice(sorted(index), 4, replace=False).tolist()]:
        for perturbed in (False, True):
            task, setup = task_setup(seed, perturbed, P)
            fresh = sample_task.__wrapped__(seed, perturbed, P)
            built = make_suite_setup.__wrapped__(fresh, P)
            np.testing.assert_array_equal(task.path.row, fresh.path.row)
            assert (task.family, task.t_first, task.offset) == (fresh.family, fresh.t_first, fresh.offset)
            assert (task.mass_factors, task.payload) == (fresh.mass_factors, fresh.payload)
            for name in ("q_singular", "q_tangent", "q_start", "qd_start"):
                got, want = getattr(setup, name), getattr(built, name)
                if HAVE_NUMBA:  # the table is built with the compiled backend
                    np.testing.assert_array_equal(got, want, err_msg=name)
                else:
                    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=name)
        if HAVE_NUMBA and seed == 0:
            np.testing.assert_array_equal(_table_row(seed), rows[index[seed]])


def test_tasks_outside_the_table_are_built():
    from redundant_env.tasks.suite_table import task_setup

    task, setup = task_setup(SPLITS["test"][1] + 3)  # past the test split: not in the table
    np.testing.assert_allclose(forward_kinematics(setup.q_start, P), task.path.desired(0.0)[0], atol=1e-12)


_NEEDS_NUMBA = pytest.mark.skipif(
    not __import__("redundant_env.engine", fromlist=["HAVE_NUMBA"]).HAVE_NUMBA, reason="numba not available"
)


def _law_states():
    from baselines.policies import MultiCriterionPolicy

    env = gym.make_vec("RedundantPuma-v1", num_envs=8, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=0, options={"task_seeds": TRAIN[:8]})
    law = MultiCriterionPolicy(150.0, 1.0)
    for _ in range(120):
        obs, *_ = env.step(law.act(obs))
    return env.unwrapped._core.engine, obs, law


@_NEEDS_NUMBA
def test_the_compiled_laws_equal_the_policies_and_the_numpy_reference():
    """``engine.laws`` (the cost benchmark's kernels), the engine's numpy reference of the laws
    and the Python policies compute the same speeds."""
    from anfis.policy import MODELS, V1Policy, shape_inputs
    from redundant_env.engine import pack_params
    from redundant_env.engine.laws import anfis_law, gradient_law
    from redundant_env.layout import CTRL
    from redundant_env.layout import MAX_SELF_MOTION_SPEED as S

    eng, obs, law = _law_states()
    q, ctrl = eng.q.copy(), eng.ctrl[0]
    lo, hi = ctrl[CTRL.q_lo], ctrl[CTRL.q_hi]
    out = np.empty(8)
    gl = law.engine_law()
    gradient_law(q, pack_params(P), ctrl, gl.row, out)
    np.testing.assert_allclose(out, law.act(obs)[:, 0] * S, rtol=1e-4, atol=1e-5)  # obs are float32
    np.testing.assert_allclose(out, gl.speed(q, P, lo, hi), rtol=1e-9, atol=1e-10)
    net = V1Policy.from_folder(MODELS)
    al = net.engine_law()
    anfis_law(q[:, 1:], al.row, out)
    np.testing.assert_allclose(out, np.clip(net.net.predict(shape_inputs(obs)), -S, S), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(out, al.speed(q, P, lo, hi), rtol=1e-9, atol=1e-10)


@_NEEDS_NUMBA
@pytest.mark.parametrize("which", ["gradient", "anfis"])
def test_a_law_inside_the_step_runs_at_the_control_rate_in_both_backends(which):
    """``Engine.step(..., law=...)``: the two backends agree field by field, and the law keeps
    the arm off the singularity through the first crossing, as the policy does at 100 Hz."""
    from dataclasses import replace

    from anfis.policy import MODELS, V1Policy
    from baselines.policies import MultiCriterionPolicy
    from redundant_env.control.computed_torque import ComputedTorqueController
    from redundant_env.engine import Engine, pack_reward
    from redundant_env.layout import METRICS, STEP
    from redundant_env.tasks.suite_table import task_setup

    policy = MultiCriterionPolicy(150.0, 1.0) if which == "gradient" else V1Policy.from_folder(MODELS)
    law = policy.engine_law()
    plant = replace(P, joint_limits=JOINT_LIMITS)
    ctrl = ComputedTorqueController(model=P)
    reward = pack_reward(1.0, H_MAX, 1.0, 0.0, 50.0, 1.0, 1.0, 8.0, 1.0, 0.5)
    engines = [Engine(3, 1e-3, 10, b) for b in ("numba", "numpy")]
    for e in engines:
        for i, seed in enumerate(TRAIN[:3]):
            _, st = task_setup(seed)
            e.place(i, st.q_start, st.qd_start, st.task, plant, ctrl, 5.0, 0.02, reward)
    for k in range(200):  # 2 s: through the first crossing
        outs = [e.step(np.zeros(3), None, None, law) for e in engines]
        for name, f in STEP:
            np.testing.assert_allclose(
                outs[0][:, f], outs[1][:, f], rtol=1e-7, atol=1e-9, err_msg=f"{k} {name}"
            )
    assert np.all(engines[0].status == 0)
    assert np.all(engines[0].totals[:, METRICS.h_min] > 0.3 * H_MAX)


@pytest.mark.parametrize(
    "board, task",
    [("RedundantPuma-v0.json", "default"), ("RedundantPuma-v0-random-mismatch.json", "random-mismatch")],
)
def test_v0_leaderboards_regenerate_unchanged(board, task):
    """The v1 work leaves v0 alone: classical rows of the committed v0 leaderboards, rerun with
    this code, give the committed episodes (returns and metrics to 1e-9 relative)."""
    import json
    from pathlib import Path

    from baselines.policies import classical_policies
    from baselines.scoring.rows import run_episodes

    data = json.loads((Path(__file__).resolve().parents[1] / "leaderboards" / board).read_text())
    for policy in classical_policies():
        committed = data["policies"][policy.name]["episodes"]
        runs = run_episodes(policy, [ep["seed"] for ep in committed[:2]], task=task)[0]
        for ep, got in zip(committed[:2], runs, strict=True):
            for key in ("return", "mean_abs_tau_1", "rms_error_mm", "min_h_m2", "steps", "termination"):
                if isinstance(ep[key], str):
                    assert got[key] == ep[key], (policy.name, key)
                else:
                    assert got[key] == pytest.approx(ep[key], rel=1e-9, abs=1e-12), (
                        policy.name,
                        ep["seed"],
                        key,
                    )


def test_every_task_of_both_splits_crosses_the_singular_image_twice():
    """All 2,500 tasks of the table, not a sample: two or more crossings of rho = R_s per lap,
    spanning at least 0.1 rad of polar angle."""
    from redundant_env.engine.paths import evaluate
    from redundant_env.layout import PATH
    from redundant_env.tasks.suite_table import task_setup

    R = singular_radius()
    theta = np.linspace(0.0, 2 * np.pi, 2048, endpoint=False)
    for lo, hi in SPLITS.values():
        rows = np.array([task_setup(s)[0].path.row for s in range(lo, hi)])
        omega, phase0 = rows[:, PATH.omega, None], rows[:, PATH.phase0, None]
        t = (theta[None, :] - phase0) / omega
        x, _, _ = evaluate(rows[:, None, :], t)
        rho = np.linalg.norm(x, axis=-1) - R
        flips = np.sign(rho) != np.sign(np.roll(rho, -1, axis=1))
        assert np.all(flips.sum(axis=1) >= 2)
        polar = np.arctan2(x[..., 1], x[..., 0])
        spread = np.array([np.ptp(p[f]) for p, f in zip(polar, flips, strict=True)])
        assert np.all(spread >= 0.1 - 2 * np.pi / 2048), spread.min()


def test_faster_paths_run_the_same_curve_faster():
    """``path_speed``: the same curve and first crossing, the period ÷ speed, speeds × speed."""
    from redundant_env.tasks.suite import faster, sample_task

    task = sample_task(1_000_003)
    fast = faster(task, 2.0)
    assert fast.path.period == task.path.period / 2 and fast.t_first == task.t_first / 2
    for t in (0.0, 0.7, 3.1):
        x, v, a = task.path.desired(t)
        xf, vf, af = fast.path.desired(t / 2)
        np.testing.assert_allclose(xf, x, atol=1e-12)
        np.testing.assert_allclose(vf, 2 * v, atol=1e-12)
        np.testing.assert_allclose(af, 4 * a, atol=1e-10)
    env = gym.make("RedundantPuma-v1", split="test", path_speed=2.0)
    env.reset(seed=0, options={"task_seed": 1_000_003})
    setup = env.unwrapped.setup
    assert setup.task.period == fast.path.period  # the start traced back along the fast path:
    x0 = forward_kinematics(setup.q_start, PumaParams())
    np.testing.assert_allclose(x0, fast.path.desired(0.0)[0], atol=1e-3)  # on it at t = 0
    with pytest.raises(ValueError, match="speed"):
        faster(task, 0.0)
