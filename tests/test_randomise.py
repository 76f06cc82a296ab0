"""Domain randomisation and observation stacks (baselines/training/randomise.py): per-arm sensing
noise, the on-reset hook, arm groups as one VecEnv, the frame stack rebuilt for the evaluator."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import VecFrameStack

from baselines.agents import load_agent
from baselines.policies import SB3Policy
from baselines.training import train as tr
from baselines.training.randomise import RECIPES, MixedVecEnv, Recipe, SensingRange, make_training_env
from baselines.training.sb3_vec import NativeVecEnv
from redundant_env.layout import OBS_V1


def _vec(n=4, **kw):
    return gym.make_vec("RedundantPuma-v1", num_envs=n, vectorization_mode="vector_entry_point", **kw)


def test_per_arm_noise_levels_reach_only_their_arms():
    """set_noise: an arm at level 0 observes what an exact env observes; an arm with velocity
    noise differs in the velocity fields and agrees in the angle-only ones."""
    exact, noisy = _vec(), _vec()
    noisy.unwrapped.set_noise([0.0, 0.0, 0.0, 0.0], [0.0, 0.05, 0.0, 0.0])
    o1, _ = exact.reset(seed=3)
    o2, _ = noisy.reset(seed=3)
    a = np.zeros((4, 1), np.float32)
    for _ in range(3):
        o1, *_ = exact.step(a)
        o2, *_ = noisy.step(a)
    np.testing.assert_array_equal(o1[[0, 2, 3]], o2[[0, 2, 3]])
    assert np.abs(o1[1, OBS_V1.qd] - o2[1, OBS_V1.qd]).max() > 1e-3
    np.testing.assert_array_equal(o1[1, OBS_V1.sin_q], o2[1, OBS_V1.sin_q])


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.2, 0.0), "q_std"),
        ((0.0, -1.0), "qd_std"),
        (([0.0] * 3, 0.0), "q_std"),
        ((0.0, float("nan")), "qd_std"),
    ],
)
def test_bad_noise_levels_are_refused(args, match):
    with pytest.raises(ValueError, match=match):
        _vec().unwrapped.set_noise(*args)
    with pytest.raises(ValueError, match="arms"):
        _vec().unwrapped.set_noise(0.0, 0.0, [7])


def test_the_hook_sees_every_arm_that_starts_an_episode():
    seen: list[list[int]] = []
    env = NativeVecEnv("RedundantPuma-v1", 3, on_reset=lambda vec, arms: seen.append(arms.tolist()),
                       max_episode_steps=4 + 0)  # fmt: skip
    env.seed(0)
    env.reset()
    for _ in range(4):
        env.step(np.zeros((3, 1), np.float32))
    assert seen == [[0, 1, 2], [0, 1, 2]]


def test_groups_side_by_side_are_one_env_seeded_as_one():
    """Two nominal groups of 2 arms: the same transitions as one native env of 4 arms."""
    one = NativeVecEnv("RedundantPuma-v1", 4, max_episode_steps=6)
    two = MixedVecEnv([NativeVecEnv("RedundantPuma-v1", 2, max_episode_steps=6) for _ in range(2)])
    one.seed(5)
    two.seed(5)
    np.testing.assert_array_equal(one.reset(), two.reset())
    rng = np.random.default_rng(0)
    for _ in range(8):
        a = rng.uniform(-1, 1, (4, 1)).astype(np.float32)
        r1, r2 = one.step(a), two.step(a)
        for x, y in zip(r1[:3], r2[:3], strict=True):
            np.testing.assert_array_equal(x, y)
        assert [d.get("TimeLimit.truncated") for d in r1[3]] == [d.get("TimeLimit.truncated") for d in r2[3]]


def test_the_robust_training_env_mixes_plants_randomises_sensing_and_stacks():
    chosen = RECIPES["robust-4frames"]
    env = make_training_env("RedundantPuma-v1", 8, 0, {"max_episode_steps": 5}, chosen, NativeVecEnv)
    assert isinstance(env, VecFrameStack) and env.observation_space.shape == (4 * OBS_V1.size,)
    mixed = env.venv.venv
    assert [e.num_envs for e in mixed.envs] == [6, 2]
    assert mixed.envs[1].venv.unwrapped.config.controller == "adaptive"
    env.reset()
    for _ in range(6):
        env.step(np.zeros((8, 1), np.float32))
    std = mixed.envs[0].venv.unwrapped._core.noise_std
    assert std.shape == (6, 2) and (std[:, 0] <= 0.004).all() and (std[:, 1] <= 0.04).all()
    with pytest.raises(ValueError, match="frames"):
        Recipe("x", frames=0)
    with pytest.raises(ValueError, match="qd_max"):
        SensingRange(qd_max=2.0)
    with pytest.raises(ValueError, match="num_envs must be >= 4"):
        RECIPES["robust"].groups(3)  # a quarter of 3 arms is no arm


def test_recipe_settings_are_their_searches_best_and_give_every_recipe_its_perturbed_arms():
    """Every entry of RECIPE_SETTINGS that a search chose is that search's best; every
    (env, recipe, algorithm) trains with arms enough for the recipe's perturbed share."""
    from baselines.training.randomise import recipe
    from baselines.training.ray_search import SPACES, searches_folder, tuned
    from baselines.training.settings import HYPERPARAMS_V1, RECIPE_SETTINGS, recipe_settings

    for (env_id, name, algo), (hyper, num_envs) in RECIPE_SETTINGS.items():
        path = searches_folder(env_id, name) / f"{algo}.json"
        if path.is_file():
            record = json.loads(path.read_text())
            assert record["env"] == env_id and record["recipe"]["name"] == name
            assert record["space"] == {k: list(v) for k, v in SPACES[algo].items()}
            assert tuned(record) == (hyper, num_envs), f"{env_id} {name} {algo}: not its search's best"
        else:  # an env without a search of its own takes v1's
            assert RECIPE_SETTINGS[("RedundantPuma-v1", name, algo)] == (hyper, num_envs)
    for env_id in ("RedundantPuma-v1", "RedundantPuma-v2"):
        for name in RECIPES:
            for algo in HYPERPARAMS_V1:
                recipe(name).groups(recipe_settings(algo, env_id, name)[1])  # raises on no perturbed arm


def test_the_evaluators_stack_is_the_training_stack():
    """SB3Policy(frames=3) hands the model what VecFrameStack(3) gives SB3 over an episode."""
    seen: list[np.ndarray] = []

    class Model:
        def predict(self, obs, deterministic=True):
            seen.append(obs.copy())
            return np.zeros((obs.shape[0], 1), np.float32), None

    venv = VecFrameStack(NativeVecEnv("RedundantPuma-v1", 2, max_episode_steps=50), 3)
    venv.seed(1)
    stacked = [venv.reset()]
    raw = NativeVecEnv("RedundantPuma-v1", 2, max_episode_steps=50)
    raw.seed(1)
    policy = SB3Policy(Model(), "m", frames=3)
    policy.reset(0)
    policy.act(raw.reset())
    for _ in range(4):
        stacked.append(venv.step(np.zeros((2, 1), np.float32))[0])
        policy.act(raw.step(np.zeros((2, 1), np.float32))[0])
    for a, b in zip(stacked, seen, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_robust_agent_ships_with_its_stack_and_the_evaluator_rebuilds_it(tmp_path):
    d = tmp_path / "run"
    tr.main([
        "--env", "RedundantPuma-v1", "--algo", "ppo", "--recipe", "robust-4frames", "--timesteps", "256",
        "--num-envs", "4", "--eval-freq", "256", "--run-dir", str(d), "--no-progress",
        "--ship", str(tmp_path / "a"),
    ])  # fmt: skip
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["observation"] == {"frames": 4} and cfg["recipe"]["name"] == "robust-4frames"
    h = json.loads((d / "history.json").read_text())[-1]
    assert {"return_nominal", "return_noisy"} <= set(h)
    assert h["return"] == pytest.approx(0.5 * (h["return_nominal"] + h["return_noisy"]))
    policy = load_agent(tmp_path / "a" / "ppo-seed0", tmp_path / "a", "RedundantPuma-v1", "ppo")
    assert policy.frames == 4
    assert policy(np.zeros((3, OBS_V1.size), np.float32)).shape == (3, 1)
    cfg["observation"] = {"frames": 99}
    (tmp_path / "a" / "ppo-seed0" / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="observation"):
        load_agent(tmp_path / "a" / "ppo-seed0", tmp_path / "a", "RedundantPuma-v1", "ppo")


def test_a_decaying_rate_is_a_schedule_and_older_recipes_keep_their_keys():
    import pickle

    decayed = RECIPES["robust-lrdecay"].model_settings({"learning_rate": 1e-3, "gamma": 0.99})
    schedule = pickle.loads(pickle.dumps(decayed["learning_rate"]))  # a checkpoint pickles it
    assert schedule(1.0) == 1e-3 and schedule(0.5) == 5e-4 and decayed["gamma"] == 0.99
    assert RECIPES["robust"].model_settings({"learning_rate": 1e-3}) == {"learning_rate": 1e-3}
    assert "lr_decay" not in RECIPES["robust"].record() and RECIPES["robust-lrdecay"].record()["lr_decay"]


def test_the_committed_v2_board_s_agent_claims_follow_from_its_rows():
    from pathlib import Path

    from baselines.scoring.v2_benchmark import agent_claims

    data = json.loads(
        (Path(__file__).resolve().parents[1] / "leaderboards" / "RedundantPuma-v2.json").read_text()
    )
    assert agent_claims(data["rows"]) == data["agent_claims"]
    robust = data["rows"]["ppo-robust"]
    assert len(robust["seed_iqms"]) == 5 and robust["episodes"] == 300


@pytest.mark.parametrize("env_id", ["RedundantPuma-v1", "RedundantPuma-v2"])
def test_the_shipped_robust_agents_are_the_trials_the_documented_command_plans(env_id):
    """``python -m baselines.training.ray_sweep run --env E --recipe robust`` finds every shipped
    robust agent finished: its folder holds the trial that the current settings plan."""
    from baselines.training.ray_sweep import _finished, plan
    from baselines.training.settings import ROBUST_TIMESTEPS, agents_folder

    out = agents_folder(env_id, "robust")
    algos = sorted({p.name.split("-seed")[0] for p in out.glob("*-seed*")})
    assert "ppo" in algos
    trials = plan(algos, [0, 1, 2, 3, 4], ROBUST_TIMESTEPS, env_id=env_id, recipe_name="robust")
    assert all(_finished(out, t) for t in trials)


def test_the_robust_search_s_best_was_run_at_five_seeds_as_its_folder_says():
    """The robust search's best is not shipped as a row (it did worse over five seeds on the
    train tasks): its five agents are the trials of the grid command its ``sweep.json`` names."""
    import shlex

    from baselines.agents import AGENTS
    from baselines.training.ray_search import searches_folder, tuned
    from baselines.training.ray_sweep import _finished, _parse_grid, plan
    from baselines.training.settings import HYPERPARAMS_V1, ROBUST_TIMESTEPS

    record = json.loads((searches_folder("RedundantPuma-v1", "robust") / "ppo.json").read_text())
    out = AGENTS / "v1-robust-searched"
    argv = shlex.split(json.loads((out / "sweep.json").read_text())["command"])
    grid = _parse_grid(argv[argv.index("--grid") + 1 : argv.index("--out")])
    trials = plan(["ppo"], [0, 1, 2, 3, 4], ROBUST_TIMESTEPS, grid=grid, recipe_name="robust")
    assert all(_finished(out, t) for t in trials)
    assert {**HYPERPARAMS_V1["ppo"], **grid[0]} == tuned(record)[0]  # the point is the search's best
