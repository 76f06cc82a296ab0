"""``RedundantPuma-v2``: its tasks (``redundant_env.tasks.suite_v2`` and the table), the
two-branch ceiling, the sensors inside the step, the path preview and the env's options."""

from __future__ import annotations

import math

import numpy as np
import pytest

from redundant_env.layout import OBS_V1, OBS_V2, PREVIEW_DT, PREVIEW_STEPS, SENSOR
from redundant_env.robot.kinematics import forward_kinematics
from redundant_env.robot.params import PumaParams
from redundant_env.robot.sensors import Encoders
from redundant_env.tasks import suite_v2
from redundant_env.tasks.ceiling_dp import FOLD_GRID, _recursion, branch_switches, dp_plan
from redundant_env.tasks.suite import JOINT_LIMITS
from redundant_env.tasks.suite_table import V2_SUITE, _table_row, load_table, task_setup

P = PumaParams()
TEST0 = suite_v2.SPLITS["test"][0]


def test_a_v2_task_is_placed_with_its_start_toward_its_branch_side():
    for seed in range(TEST0, TEST0 + 6):
        task, setup = task_setup(seed, suite=V2_SUITE)
        q = np.asarray(setup.q_start)
        u = suite_v2.elbow_sign(q) * q[0]
        assert suite_v2.PLACEMENT[0] - 1e-9 <= abs(u) <= suite_v2.PLACEMENT[1] + 1e-9
        np.testing.assert_allclose(forward_kinematics(q, P), task.path.desired(0.0)[0], atol=1e-6)
        lo, hi = np.array(JOINT_LIMITS).T
        assert np.all((q >= lo) & (q <= hi))
    assert suite_v2.sample_task(TEST0) == suite_v2.sample_task(TEST0)  # reproducible


def test_the_committed_v2_table_covers_both_splits_and_rebuilds():
    table = load_table(None, V2_SUITE)
    assert table is not None
    index, rows, _ = table
    for lo, hi in suite_v2.SPLITS.values():
        assert all(s in index for s in range(lo, hi))
    for seed in (TEST0, TEST0 + 17, suite_v2.SPLITS["train"][0] + 5):
        np.testing.assert_array_equal(_table_row(seed, V2_SUITE), rows[index[seed]])


def test_the_families_are_balanced():
    _, rows, _ = load_table(None, V2_SUITE)
    counts = np.bincount(rows[:, 0].astype(int), minlength=len(suite_v2.FAMILIES_V2))
    assert counts.min() > 0.15 * len(rows)  # five families, each near a fifth


def test_moves_between_branches_only_add_to_the_dp_and_the_plan_stays_on_the_path():
    from redundant_env.tasks.ceiling_table import load_ceiling

    first = load_ceiling(kind="first_switch", suite="v2")
    seed = min(s for s, t in first.items() if t < 2.5)  # a task whose plan passes the fold early
    task, setup = task_setup(seed, suite=V2_SUITE)
    x = task.path.desired(np.arange(601) * 0.01)[0]
    one, plan_one = dp_plan(x, setup.q_start, grid=FOLD_GRID, folds=False)
    value, plan = dp_plan(x, setup.q_start, grid=FOLD_GRID, folds=True)
    assert value > one + 1.0 and branch_switches(plan).size >= 1 and branch_switches(plan_one).size == 0
    np.testing.assert_allclose(forward_kinematics(plan, P), x, atol=1e-9)
    speed = np.abs(np.diff(plan, axis=0)).max(axis=1) / 0.01  # a joint's speed, even across the fold
    assert speed.max() < 2.0 * 8.0
    assert _recursion(x, np.asarray(setup.q_start), 0.01, grid=FOLD_GRID)[0] == pytest.approx(one, rel=1e-12)


def test_encoders_quantise_and_check_their_options():
    e = Encoders(counts_per_turn=1024, velocity_cutoff_hz=50.0, latency_steps=1)
    r = 2 * math.pi / 1024
    q = np.array([0.1234, -2.0, 3.9])
    np.testing.assert_allclose(e.quantise(q) / r, np.round(q / r), atol=1e-9)
    assert e.alpha(1e-3) == pytest.approx(1 - math.exp(-2 * math.pi * 50 * 1e-3))
    assert Encoders(math.inf, math.inf, 0).resolution == 0.0
    for bad in ({"counts_per_turn": 0}, {"velocity_cutoff_hz": -1.0}, {"latency_steps": -1}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            Encoders(**bad)


def _engine(backend: str, sensing: Encoders | None, n: int = 3, steps: int = 30):
    from redundant_env.control import ComputedTorqueController
    from redundant_env.engine import Engine

    ctrl = ComputedTorqueController(model=P)
    e = Engine(n, 1e-3, 10, backend=backend, threads=1)
    for i in range(n):
        task, st = task_setup(TEST0 + i, suite=V2_SUITE)
        e.place(i, st.q_start, st.qd_start, task.path, P, ctrl, sensing=sensing)
    obs = [e.observe().copy()]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        e.step(rng.uniform(-2.0, 2.0, n))
        obs.append(e.obs.copy())
    return np.array(obs), e


@pytest.mark.parametrize("sensing", [None, Encoders()])
def test_the_compiled_sensors_and_preview_agree_with_numpy(sensing):
    pytest.importorskip("numba")
    a, ea = _engine("numba", sensing)
    b, eb = _engine("numpy", sensing)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ea.sensor, eb.sensor, rtol=1e-12, atol=1e-12)


def test_sensing_changes_the_observation_only_and_the_measurement_is_quantised():
    exact, e0 = _engine("auto", None)
    sensed, e1 = _engine("auto", Encoders(latency_steps=2))
    np.testing.assert_array_equal(e0.q, e1.q)  # the dynamics do not see the sensors
    assert not np.array_equal(exact[:, :, OBS_V1.qd], sensed[:, :, OBS_V1.qd])
    r = Encoders().resolution
    counts = e1.sensor[:, SENSOR.q_meas] / r
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_allclose(e1.sensor[:, SENSOR.t_meas], e1.t - 2e-3, atol=1e-12)
    fine, _ = _engine("auto", Encoders(math.inf, math.inf, 0))  # exact angles, differenced velocities
    np.testing.assert_array_equal(fine[:, :, OBS_V1.sin_q], exact[:, :, OBS_V1.sin_q])
    np.testing.assert_allclose(fine[:, :, OBS_V1.qd], exact[:, :, OBS_V1.qd], atol=0.05)


def test_the_preview_is_the_path_ahead_in_the_arm_frame():
    obs, e = _engine("auto", None, steps=5)
    for i in range(e.n):
        ahead = e.paths[i].desired(e.t[i] + PREVIEW_DT * np.arange(1, PREVIEW_STEPS + 1))[0]
        np.testing.assert_allclose(obs[-1, i, OBS_V2.preview].reshape(-1, 2), ahead, atol=1e-12)


def test_the_v2_env_observes_42_fields_with_sensing_by_default():
    gym = pytest.importorskip("gymnasium")
    import redundant_env  # noqa: F401

    env = gym.make("RedundantPuma-v2", split="test")
    obs, info = env.reset(options={"task_seed": TEST0})
    assert obs.shape == (OBS_V2.size,) and info["task_seed"] == TEST0
    assert env.unwrapped.config.sensors() == Encoders()
    v1 = gym.make("RedundantPuma-v1")
    assert v1.observation_space.shape == (OBS_V1.size,) and v1.unwrapped.config.sensors() is None
    with pytest.raises(ValueError, match="sensor_latency"):
        gym.make("RedundantPuma-v2", sensor_latency=10)
    with pytest.raises(TypeError, match="encoder_counts"):
        gym.make("RedundantPuma-v1", encoder_counts=4096)


def test_the_v2_docs_name_the_new_fields_and_options():
    from redundant_env.envs.config import arguments_markdown
    from redundant_env.envs.env_v2 import RedundantPumaV2Env

    doc = RedundantPumaV2Env.__doc__
    assert "`preview`" in doc and "sensor_latency" in doc and "2¹⁶" in doc
    assert "encoder_counts" not in arguments_markdown(1)


def test_the_fold_push_rule_pushes_toward_the_straight_elbow():
    from baselines.rules import BETA, FoldPushPolicy

    obs = np.zeros((2, OBS_V2.size), np.float32)
    q3 = np.array([BETA + 0.3, BETA - 0.3])
    obs[:, OBS_V1.sin_q][:, 1], obs[:, OBS_V1.cos_q][:, 1] = np.sin(q3), np.cos(q3)
    obs[:, OBS_V1.n] = [0.0, 1.0, 0.0]  # n along θ3
    rule = FoldPushPolicy(t0=0.0, duration=0.05, value=0.5)
    a = rule(obs)
    assert a[0, 0] == -0.5 and a[1, 0] == 0.5
    for _ in range(5):
        rule(obs)
    assert np.all(rule(obs) == 0.0)  # after the window


def test_the_v2_settings_are_the_best_of_the_committed_sweep():
    import json
    from pathlib import Path

    from baselines.scoring.v2_scoring import GRIDS_V2, SETTINGS_V2, V2_ID

    sweep = json.loads((Path(__file__).parents[1] / "leaderboards" / f"{V2_ID}-sweep.json").read_text())
    assert set(sweep["rows"]) == set(GRIDS_V2) == set(SETTINGS_V2)
    for name, kw in SETTINGS_V2.items():
        assert sweep["rows"][name]["best"] == kw, name
        assert [g["setting"] for g in sweep["rows"][name]["grid"]] == GRIDS_V2[name]


def test_the_committed_v2_board_matches_its_ceiling_and_a_rescored_row():
    """The board's ceiling figures are the table's, no row is above its tasks' static bounds,
    and the multi-criterion row rescored on three tasks gives the board's episodes."""
    import json
    from pathlib import Path

    from baselines.scoring.scorer import rollout
    from baselines.scoring.spec import V2_BENCHMARK
    from baselines.scoring.v2_scoring import SETTINGS_V2, V2_ID, make_row
    from redundant_env.tasks.ceiling_table import load_ceiling

    board = json.loads((Path(__file__).parents[1] / "leaderboards" / f"{V2_ID}.json").read_text())
    switches = load_ceiling(kind="switches", suite="v2")
    assert board["ceiling"]["switching_tasks"] == sorted(s for s in V2_BENCHMARK.seeds if switches[s] > 0)
    static = load_ceiling(kind="static", suite="v2")
    assert max(r["return_ci"][1] for r in board["rows"].values()) < max(static[s] for s in V2_BENCHMARK.seeds)
    eps = rollout(
        make_row("multi-criterion", SETTINGS_V2["multi-criterion"]), V2_BENCHMARK.seeds[:3], env_id=V2_ID
    )
    assert all(e["return"] <= static[e["task_seed"]] for e in eps)
    assert board["rows"]["multi-criterion"]["episodes"] == 60
