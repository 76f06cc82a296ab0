"""The fast trainer (``--trainer jax``): SB3's PPO update number for number, its network in
SB3's layout, runs reproducible from their seed, agents shipped and scored without JAX."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("optax")

from baselines.training import jax_nets, jax_ppo  # noqa: E402


def _sb3_ppo(settings: dict, n_envs: int):
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure

    env = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)
    model = PPO("MlpPolicy", env, seed=0, device="cpu", **settings)
    model.set_logger(configure(None, []))
    return model


def _rollout(rng: np.random.Generator, T: int, N: int, obs_dim: int) -> dict[str, np.ndarray]:
    starts = (rng.random((T, N)) < 0.2).astype(np.float32)
    starts[0] = 1.0
    return {
        "obs": rng.standard_normal((T, N, obs_dim)).astype(np.float32),
        "actions": rng.standard_normal((T, N, 1)).astype(np.float32),
        "rewards": rng.standard_normal((T, N)).astype(np.float32),
        "starts": starts,
        "last_obs": rng.standard_normal((N, obs_dim)).astype(np.float32),
        "last_dones": (rng.random(N) < 0.5).astype(np.float32),
    }


@pytest.mark.parametrize("batch_size", [4, 5])  # 16 samples: whole minibatches, and a last one of 1
def test_one_update_is_sb3_ppos_train(batch_size):
    """The same rollout, initial weights and minibatch order give SB3's weights after its
    ``train()`` (its values and log-probabilities of the rollout, GAE, normalisation, clipped
    losses, gradient clipping and Adam) to float32 rounding."""
    import torch

    settings = {
        "n_steps": 8,
        "batch_size": batch_size,
        "n_epochs": 3,
        "learning_rate": 3e-3,
        "gamma": 0.97,
        "gae_lambda": 0.9,
        "ent_coef": 0.01,
        "max_grad_norm": 0.3,
        "policy_kwargs": {"net_arch": [8, 8]},
    }
    model = _sb3_ppo(settings, n_envs=2)
    cfg = jax_ppo.PPOConfig.from_sb3(settings)
    params = jax_nets.init_params(1, 3, 1, cfg.net_arch, log_std_init=-0.3)
    model.policy.load_state_dict({k: torch.from_numpy(v) for k, v in params.items()})
    roll = _rollout(np.random.default_rng(2), 8, 2, 3)
    buf, policy = model.rollout_buffer, model.policy
    buf.reset()
    with torch.no_grad():  # what SB3's collect_rollouts stores with each step
        for t in range(8):
            obs, actions = torch.from_numpy(roll["obs"][t]), torch.from_numpy(roll["actions"][t])
            values, log_prob, _ = policy.evaluate_actions(obs, actions)
            buf.add(
                roll["obs"][t], roll["actions"][t], roll["rewards"][t], roll["starts"][t], values, log_prob
            )
        last = policy.predict_values(torch.from_numpy(roll["last_obs"]))
    buf.compute_returns_and_advantage(last, roll["last_dones"])
    full = jax_ppo._rollout_values(cfg, {k: jax.numpy.asarray(v) for k, v in params.items()}, roll)
    np.testing.assert_allclose(np.asarray(full["values"]), buf.values, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(full["log_prob"]), buf.log_probs, rtol=1e-5, atol=1e-6)
    adv, ret = jax_ppo._gae(cfg, full)
    np.testing.assert_allclose(np.asarray(adv), buf.advantages, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(ret), buf.returns, rtol=1e-5, atol=1e-5)
    np.random.seed(5)  # noqa: NPY002  (SB3's buffer draws its minibatch order from the legacy generator)
    perms = np.stack([np.random.permutation(16) for _ in range(3)])  # noqa: NPY002  (buffer.get's, per epoch)
    np.random.seed(5)  # noqa: NPY002
    model.train()
    update, adam = jax_ppo.make_update(cfg, 16)
    out, _ = update(params, adam.init(params), roll, cfg.learning_rate, perms)
    sb3 = {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}
    for k, v in out.items():
        np.testing.assert_allclose(np.asarray(v), sb3[k], rtol=2e-4, atol=2e-6, err_msg=k)
    assert any(not np.allclose(params[k], sb3[k]) for k in params)  # the update moved the weights


def test_the_network_is_sb3s_actor_critic():
    """The parameters load into SB3's ``ActorCriticPolicy`` by name and shape (strictly), and
    its deterministic action and value are the JAX forward's; the initialisation is SB3's
    (orthogonal rows of norm √2, 0.01 and 1 in the heads, zero biases)."""
    import torch

    space = gym.spaces.Box(-np.inf, np.inf, (24,), np.float32)
    act = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    params = jax_nets.init_params(0, 24, 1, (128, 128), log_std_init=0.0)
    w = params["mlp_extractor.policy_net.2.weight"]
    np.testing.assert_allclose(w @ w.T, 2.0 * np.eye(128), atol=1e-5)
    assert abs(np.linalg.norm(params["action_net.weight"]) - 0.01) < 1e-6
    policy = jax_nets.sb3_policy(params, space, act, (128, 128))
    obs = np.random.default_rng(0).standard_normal((50, 24)).astype(np.float32) * 0.5
    mean, value = jax_nets.forward({k: jax.numpy.asarray(v) for k, v in params.items()}, obs, 2)
    with torch.no_grad():
        v_sb3 = policy.predict_values(torch.from_numpy(obs)).numpy()[:, 0]
    a_sb3, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_allclose(np.clip(np.asarray(mean), -1, 1), a_sb3, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(value), v_sb3, rtol=1e-5, atol=1e-6)


def test_settings_out_of_its_reach_are_refused():
    with pytest.raises(ValueError, match="target_kl"):
        jax_ppo.PPOConfig.from_sb3({"target_kl": 0.01})
    with pytest.raises(ValueError, match="use_sde"):
        jax_ppo.PPOConfig.from_sb3({"use_sde": True})
    with pytest.raises(ValueError, match="ortho_init"):
        jax_ppo.PPOConfig.from_sb3({"policy_kwargs": {"ortho_init": False}})
    with pytest.raises(ValueError, match="batch_size"):
        jax_ppo.PPOConfig.from_sb3({"batch_size": 0})
    with pytest.raises(ValueError, match="gamma"):
        jax_ppo.PPOConfig.from_sb3({"gamma": 1.5})


def _train(tmp_path, name: str, **kw):
    from baselines.training.jax_train import train_jax

    args = {
        "timesteps": 2 * 16 * 32,
        "seed": 3,
        "num_envs": 16,
        "eval_freq": 16 * 32,
        "hyperparams": {"n_steps": 32, "batch_size": 128},
        "env_kwargs": {"max_episode_steps": 40},
    }
    return train_jax("ppo", run_dir=tmp_path / name, **{**args, **kw})


def test_a_run_is_reproducible_bit_for_bit_and_ships_as_an_sb3_agent(tmp_path):
    """Two runs of one seed write the same weights and history; the shipped agent loads with
    the safe loader (no JAX involved) and scores as any agent does."""
    from baselines.agents import load_policy
    from baselines.policies import SB3Policy
    from baselines.scoring.rows import run_episodes
    from baselines.training.train import ship

    a, _ = _train(tmp_path, "a"), _train(tmp_path, "b")
    assert a["trainer"] == "jax" and a["timesteps"] == 1024 and a["policy"]["class"] == "ActorCriticPolicy"
    wa = (tmp_path / "a" / "best_policy.safetensors").read_bytes()
    assert wa == (tmp_path / "b" / "best_policy.safetensors").read_bytes()
    ha, hb = (json.loads((tmp_path / d / "history.json").read_text()) for d in "ab")
    assert [h["return"] for h in ha] == [h["return"] for h in hb] and len(ha) == 2
    assert all(0.0 < h["train_s"] <= h["wall_s"] for h in ha)
    out = ship(tmp_path / "a", tmp_path / "agents")
    policy, cfg = load_policy(out, tmp_path / "agents")
    assert cfg["trainer"] == "jax" and out.name == "ppo-seed3"
    m = run_episodes(SB3Policy(policy, "ppo-jax"), [0], "RedundantPuma-v1", max_episode_steps=30)[0][0]
    assert m["steps"] == 30


def test_a_time_limit_end_is_bootstrapped_as_sb3_does():
    """Where an arm's episode ends at its time limit, its reward gains ``gamma · V(terminal
    observation)`` of the current policy (SB3's ``collect_rollouts``); a termination, or an end
    without a terminal observation, gains nothing."""
    from types import SimpleNamespace

    import torch

    space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    act = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    env = SimpleNamespace(num_envs=3, observation_space=space, action_space=act)
    cfg = jax_ppo.PPOConfig(net_arch=(8, 8), n_steps=4, batch_size=4, gamma=0.9)
    agent = jax_ppo.JaxPPO(env, cfg, seed=0)
    last = np.array([0.3, -0.2, 0.5], np.float32)
    infos = [
        {"TimeLimit.truncated": True, "terminal_observation": last},
        {"TimeLimit.truncated": False, "terminal_observation": last},
        {"TimeLimit.truncated": True},
    ]
    rewards = np.ones(3, np.float32)
    agent._bootstrap(rewards, np.array([True, True, True]), infos)
    policy = jax_nets.sb3_policy(agent.numpy_params(), space, act, (8, 8))
    with torch.no_grad():
        v = float(policy.predict_values(torch.from_numpy(last[None]))[0, 0])
    np.testing.assert_allclose(rewards, [1.0 + 0.9 * v, 1.0, 1.0], rtol=1e-6)


def test_one_sac_step_is_sb3s_train():
    """The same weights, minibatch and normal draws give SB3's ``SAC.train(1)``: the entropy
    coefficient, the critics, the actor and the target critics, to float32 rounding."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure

    from baselines.training import jax_sac

    settings = {
        "learning_rate": 3e-3,
        "batch_size": 8,
        "tau": 0.05,
        "gamma": 0.9,
        "learning_starts": 0,
        "policy_kwargs": {"net_arch": [8, 8]},
    }
    model = SAC("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=1, seed=0), seed=0, device="cpu", **settings)
    model.set_logger(configure(None, []))
    cfg = jax_sac.SACConfig.from_sb3(settings)
    params = jax_sac.init_params(1, 3, 1, cfg)
    model.policy.load_state_dict({k: torch.from_numpy(v) for k, v in params.items()})
    rng = np.random.default_rng(3)
    for _ in range(20):
        o, o2 = rng.standard_normal((2, 1, 3)).astype(np.float32)
        a = rng.uniform(-1, 1, (1, 1)).astype(np.float32)
        done = np.array([rng.random() < 0.3])
        info = [{"TimeLimit.truncated": bool(rng.random() < 0.5)}]
        model.replay_buffer.add(o, o2, a, rng.standard_normal(1).astype(np.float32), done, info)
    buf = model.replay_buffer
    np.random.seed(5)  # noqa: NPY002  (SB3's buffer draws its minibatch from the legacy generator)
    rows, arms = np.random.randint(0, 20, 8), np.random.randint(0, 1, 8)  # noqa: NPY002
    batch = {
        "obs": buf.observations[rows, arms],
        "actions": buf.actions[rows, arms],
        "rewards": buf.rewards[rows, arms],
        "next_obs": buf.next_observations[rows, arms],
        "dones": buf.dones[rows, arms] * (1 - buf.timeouts[rows, arms]),
    }
    torch.manual_seed(7)
    normal = torch.distributions.Normal(torch.zeros(8, 1), torch.ones(8, 1))
    eps = np.stack([normal.rsample().numpy(), normal.rsample().numpy()])  # the actor's two draws
    np.random.seed(5)  # noqa: NPY002
    torch.manual_seed(7)
    model.train(gradient_steps=1, batch_size=8)
    step, init = jax_sac.make_step(cfg, 1)
    out = step(init(params), batch, eps, cfg.learning_rate, 1.0)
    sb3 = {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}
    for k, v in out["params"].items():
        np.testing.assert_allclose(np.asarray(v), sb3[k], rtol=2e-4, atol=2e-6, err_msg=k)
    np.testing.assert_allclose(float(out["log_alpha"]), float(model.log_ent_coef.detach()[0]), atol=1e-7)
    assert not np.allclose(params["actor.mu.weight"], sb3["actor.mu.weight"])  # the step moved the actor


def test_a_sac_run_is_reproducible_and_ships_as_an_sb3_agent(tmp_path):
    """SAC through the same entry: two runs of one seed write the same weights; the shipped
    agent is an SB3 ``SACPolicy`` that the safe loader rebuilds and the scorer plays."""
    from baselines.agents import load_policy
    from baselines.policies import SB3Policy
    from baselines.scoring.rows import run_episodes
    from baselines.training.train import ship, train

    kw = {
        "timesteps": 400,
        "seed": 2,
        "num_envs": 2,
        "eval_freq": 200,
        "trainer": "jax",
        "progress": False,
        "hyperparams": {"learning_starts": 100, "batch_size": 32},
        "env_kwargs": {"max_episode_steps": 40},
        "env_id": "RedundantPuma-v1",
    }
    a = train("sac", run_dir=tmp_path / "a", **kw)
    train("sac", run_dir=tmp_path / "b", **kw)
    assert a["trainer"] == "jax" and a["policy"]["class"] == "SACPolicy" and a["timesteps"] == 400
    assert (tmp_path / "a" / "best_policy.safetensors").read_bytes() == (
        tmp_path / "b" / "best_policy.safetensors"
    ).read_bytes()
    out = ship(tmp_path / "a", tmp_path / "agents")
    policy, _ = load_policy(out, tmp_path / "agents")
    m = run_episodes(SB3Policy(policy, "sac-jax"), [0], "RedundantPuma-v1", max_episode_steps=30)[0][0]
    assert m["steps"] == 30
