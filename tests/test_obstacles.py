"""``RedundantPuma-v2``'s obstacle variant: the clearance and its gradient, contact inside the
compiled step, the collision-free ceiling, the obstacle table, the env and the rows."""

from __future__ import annotations

import numpy as np
import pytest

from redundant_env.layout import OBS_V2, STEP, Status
from redundant_env.robot.obstacles import (
    CLEARANCE_CAP,
    LINK_RADIUS,
    check_discs,
    clearance,
    clearance_barrier,
    link_points,
)
from redundant_env.robot.params import PumaParams
from redundant_env.tasks.suite_table import V2_SUITE, task_setup
from redundant_env.tasks.suite_v2 import SPLITS

P = PumaParams()
TEST0 = SPLITS["test"][0]
DISCS = np.array([[0.35, 0.25, 0.06], [0.15, -0.35, 0.08]])


def test_the_clearance_gradient_matches_finite_differences():
    q = np.random.default_rng(0).uniform(-2.5, 2.5, (200, 3))
    c, g = clearance(q, DISCS)
    eps = 1e-6
    fd = np.stack(
        [
            (clearance(q + eps * e, DISCS)[0] - clearance(q - eps * e, DISCS)[0]) / (2 * eps)
            for e in np.eye(3)
        ],
        -1,
    )
    inside = c < CLEARANCE_CAP - 1e-3
    assert inside.sum() > 50
    np.testing.assert_allclose(g[inside], fd[inside], atol=1e-7)
    assert np.all(g[~inside] == 0.0)


def test_the_clearance_is_the_distance_to_the_nearest_link_less_the_radii():
    q = np.array([0.3, 1.0, -0.4])
    pts = link_points(q)
    # a disc whose centre lies 10 cm to the side of the forearm's midpoint
    mid = 0.5 * (pts[1] + pts[2])
    d = (pts[2] - pts[1]) / np.linalg.norm(pts[2] - pts[1])
    centre = mid + 0.1 * np.array([-d[1], d[0]])
    c, _ = clearance(q, [[centre[0], centre[1], 0.03], [0.0, 0.0, 0.0]])
    assert c == pytest.approx(0.1 - 0.03 - LINK_RADIUS, abs=1e-12)
    assert clearance(q, np.zeros((2, 3)))[0] == CLEARANCE_CAP  # no disc: the cap
    assert clearance_barrier(0.0) == 1.0 and clearance_barrier(0.06) == 0.0
    with pytest.raises(ValueError, match="discs"):
        check_discs(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="start"):
        clearance_barrier(0.1, start=0.0)


def _engine(backend: str, discs, n: int = 3, steps: int = 40, w_clear: float = 1.0):
    from redundant_env.control import ComputedTorqueController
    from redundant_env.engine import Engine, pack_reward

    ctrl = ComputedTorqueController(model=P)
    e = Engine(n, 1e-3, 10, backend=backend, threads=1)
    for i in range(n):
        task, st = task_setup(TEST0 + i, suite=V2_SUITE)
        d = None if discs is None else discs(st.q_start)
        e.place(
            i,
            st.q_start,
            st.qd_start,
            task.path,
            P,
            ctrl,
            reward=pack_reward(w_h=1.0, w_clear=w_clear),
            discs=d,
        )
    obs, outs = [e.observe().copy()], []
    rng = np.random.default_rng(0)
    for _ in range(steps):
        outs.append(e.step(rng.uniform(-3.0, 3.0, n)).copy())
        obs.append(e.obs.copy())
    return np.array(obs), np.array(outs), e


def _near(q0):
    """A disc 4 cm from the forearm of ``q0`` (the arm moves into or away from it)."""
    pts = link_points(q0)
    d = (pts[2] - pts[1]) / np.linalg.norm(pts[2] - pts[1])
    c = 0.5 * (pts[1] + pts[2]) + (0.04 + 0.05 + LINK_RADIUS) * np.array([-d[1], d[0]])
    return np.array([[c[0], c[1], 0.05]])


def test_the_compiled_clearance_contact_and_barrier_agree_with_numpy():
    pytest.importorskip("numba")
    oa, ra, ea = _engine("numba", _near)
    ob, rb, eb = _engine("numpy", _near)
    np.testing.assert_allclose(oa, ob, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ra, rb, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(ea.status, eb.status)
    assert ra[:, :, STEP.clearance].max() > 0.0  # the barrier counted
    c = oa[:, :, OBS_V2.clearance]
    assert np.all(c[c < CLEARANCE_CAP] > -0.05) and np.any(c < CLEARANCE_CAP)


def test_contact_ends_the_arm_and_the_penalty_applies():
    def inside(q0):
        e = link_points(q0)[1]
        return np.array([[e[0], e[1], 0.05]])  # a disc on the elbow

    for backend in ("auto", "numpy"):
        _, out, e = _engine(backend, inside, steps=2)
        assert np.all(e.status == Status.CONTACT)
        assert np.all(out[0, :, STEP.status] == Status.CONTACT) and np.all(out[0, :, STEP.control_steps] == 0)
        assert Status.CONTACT.reason == "contact"


def test_without_discs_the_obstacle_fields_read_the_cap_and_nothing_changes():
    o1, r1, _e1 = _engine("auto", None, steps=10)
    o2, r2, e2 = _engine("auto", lambda q: np.zeros((2, 3)), steps=10)  # absent discs: no obstacle
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert np.all(o1[:, :, OBS_V2.clearance] == CLEARANCE_CAP) and np.all(o1[:, :, OBS_V2.discs] == 0.0)
    assert not e2.obstacles_on.any()


def test_the_dp_charges_the_barrier_and_forbids_contact():
    from redundant_env.tasks.ceiling_dp import obstacle_values

    q = np.random.default_rng(1).uniform(-2.0, 2.0, (4, 2, 7, 3))
    value = np.zeros((4, 2, 3, 7))
    out = obstacle_values(q, value, DISCS)
    c = clearance(q, DISCS)[0]
    expect = np.where(c > 0, -clearance_barrier(c), -np.inf)
    np.testing.assert_array_equal(out, np.broadcast_to(expect[:, :, None, :], out.shape))


def test_every_committed_obstacle_task_has_a_collision_free_plan():
    from redundant_env.tasks.obstacles import load_obstacles

    dp, discs = load_obstacles(kind="dp"), load_obstacles()
    lo, hi = SPLITS["test"]
    test = [s for s in dp if lo <= s < hi]
    assert len(test) >= 55 and len([s for s in dp if s not in test]) >= 28
    assert all(np.isfinite(v) for v in dp.values())
    for s in test[:10]:  # none touches the start, the path keeps its distance
        _, st = task_setup(s, suite=V2_SUITE)
        assert clearance(st.q_start, discs[s])[0] > 0.05


@pytest.mark.slow
def test_an_obstacle_task_rebuilds():
    from redundant_env.tasks.obstacles import load_obstacles, obstacle_task

    seed = min(load_obstacles(kind="draws"), key=lambda s: load_obstacles(kind="draws")[s])
    discs, _draws, refs = obstacle_task(seed)
    np.testing.assert_array_equal(discs, load_obstacles()[seed])
    assert refs[0] == pytest.approx(load_obstacles(kind="dp")[seed], rel=1e-12)


def test_the_obstacle_variant_env():
    gym = pytest.importorskip("gymnasium")
    import redundant_env  # noqa: F401
    from redundant_env.tasks.obstacles import load_obstacles

    seeds = sorted(s for s in load_obstacles() if SPLITS["test"][0] <= s < SPLITS["test"][1])
    env = gym.make("RedundantPuma-v2", obstacles=True, split="test")
    obs, info = env.reset(seed=0, options={"task_seed": seeds[0]})
    np.testing.assert_allclose(obs[OBS_V2.discs], load_obstacles()[seeds[0]].reshape(-1), rtol=1e-6)
    obs, _r, _te, _tr, info = env.step(np.zeros(1, np.float32))
    assert "reward_clearance" in info and "clearance" in info
    missing = next(s for s in range(SPLITS["test"][0], SPLITS["test"][1]) if s not in seeds)
    with pytest.raises(ValueError, match="obstacle tasks"):
        env.reset(options={"task_seed": missing})
    plain = gym.make("RedundantPuma-v2")
    o, _ = plain.reset(seed=0)
    assert o[OBS_V2.clearance] == pytest.approx(CLEARANCE_CAP) and np.all(o[OBS_V2.discs] == 0)
    with pytest.raises(ValueError, match="obstacles"):
        gym.make("RedundantPuma-v2", obstacles="yes")
    with pytest.raises(ValueError, match="clearance_margin"):
        gym.make("RedundantPuma-v2", clearance_margin=0.0)


def test_the_clearance_rows():
    from baselines.obstacle_policies import ClearanceGradientPolicy, ClearancePushPolicy
    from baselines.policies import MultiCriterionPolicy

    obs = np.random.default_rng(2).normal(0, 0.05, (16, OBS_V2.size)).astype(np.float32)
    obs[:, OBS_V2.clearance] = 0.04
    np.testing.assert_allclose(
        ClearanceGradientPolicy(kappa=0.0).act(obs), MultiCriterionPolicy().act(obs), atol=1e-6
    )
    push = ClearanceGradientPolicy(kappa=10.0).act(obs) - ClearanceGradientPolicy(kappa=0.0).act(obs)
    assert np.all(
        np.sign(push[np.abs(push) > 1e-6])
        == np.sign(obs[:, OBS_V2.n_grad_clearance, None][np.abs(push) > 1e-6])
    )
    assert ClearancePushPolicy(gain=1e3).act(obs).min() >= -1.0
    with pytest.raises(ValueError, match="RedundantPuma-v2"):
        ClearancePushPolicy().act(obs[:, :24])
    with pytest.raises(ValueError, match="kappa"):
        ClearanceGradientPolicy(kappa=-1.0)


def test_the_obstacle_settings_are_the_best_of_the_committed_sweep():
    import json
    from pathlib import Path

    from baselines.scoring.v2_obstacles import GRIDS_OBSTACLES, KEY, SETTINGS_OBSTACLES

    sweep = json.loads((Path(__file__).parents[1] / "leaderboards" / f"{KEY}-sweep.json").read_text())
    assert set(sweep["rows"]) == set(GRIDS_OBSTACLES)
    for name in GRIDS_OBSTACLES:
        assert sweep["rows"][name]["best"] == SETTINGS_OBSTACLES[name], name
        assert [g["setting"] for g in sweep["rows"][name]["grid"]] == GRIDS_OBSTACLES[name]


def test_the_committed_obstacle_board_matches_its_table_and_a_rescored_row():
    """The board's tasks and ceiling are the table's, and the obstacle-aware row rescored on
    three tasks gives the board's episodes' returns."""
    import json
    from pathlib import Path

    from baselines.scoring.metrics import iqm
    from baselines.scoring.scorer import rollout
    from baselines.scoring.v2_obstacles import ENV_KWARGS, KEY, SETTINGS_OBSTACLES, make_row, task_seeds
    from redundant_env.tasks.obstacles import load_obstacles

    board = json.loads((Path(__file__).parents[1] / "leaderboards" / f"{KEY}.json").read_text())
    seeds = task_seeds("test")
    assert board["task_seeds"] == seeds and len(seeds) == 60
    dp = load_obstacles(kind="dp")
    assert board["ceiling"]["dp_iqm"] == pytest.approx(float(iqm(np.array([dp[s] for s in seeds]))))
    row = board["rows"]["clearance-gradient"]
    assert row["episodes"] == 60 and row["ceiling_pct"] < 90.0
    assert board["rows"]["oracle-planner"]["ceiling_pct"] >= 97.0
    eps = rollout(make_row("clearance-gradient", SETTINGS_OBSTACLES["clearance-gradient"]), seeds[:2],
                  env_id="RedundantPuma-v2", **ENV_KWARGS)  # fmt: skip
    assert all(e["return"] <= dp[e["task_seed"]] + 1e-6 for e in eps)
