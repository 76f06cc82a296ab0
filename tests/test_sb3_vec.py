"""The native vector env behind SB3's VecEnv interface, against SB3's DummyVecEnv of single envs."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from baselines.training.sb3_vec import NativeVecEnv


def _dummy(env_id, n, **kw):
    def make():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return gym.make(env_id, **kw)

    return DummyVecEnv([make] * n)


@pytest.mark.parametrize(
    "env_id, kw",
    [
        ("RedundantPuma-v1", {"max_episode_steps": 25}),
        ("RedundantPuma-v1", {"max_episode_steps": 40, "perturbed": True, "controller": "adaptive"}),
        ("RedundantPuma-v0", {"task": "random", "max_episode_steps": 30, "obs_noise_q": 1e-3}),
    ],
    ids=["v1", "v1-perturbed-adaptive", "v0-random-noisy"],
)
def test_same_seeds_give_the_same_transitions_as_dummy_vec_env(env_id, kw):
    """K = 4, random actions over several episodes (time limits and terminations, autoresets):
    observations, rewards, dones, terminal observations, truncation flags and the info values
    equal those of DummyVecEnv of four single envs seeded alike."""
    n = 4
    native, dummy = NativeVecEnv(env_id, n, **kw), _dummy(env_id, n, **kw)
    for v in (native, dummy):
        v.seed(3)
    o1, o2 = native.reset(), dummy.reset()
    np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
    if env_id.endswith("v1"):
        assert [d["task_seed"] for d in native.reset_infos] == [d["task_seed"] for d in dummy.reset_infos]
    rng = np.random.default_rng(0)
    ends = 0
    for step in range(120):
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        if step % 7 == 0:
            a[:] = 0.0  # action 0 drives v1's arms into the singular crossing: terminations
        r1, r2 = native.step(a), dummy.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-6, atol=1e-6, err_msg=f"obs, step {step}")
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-6, atol=1e-6, err_msg=f"reward, step {step}")
        np.testing.assert_array_equal(r1[2], r2[2], err_msg=f"done, step {step}")
        for i1, i2 in zip(r1[3], r2[3], strict=True):
            assert i1["TimeLimit.truncated"] == i2["TimeLimit.truncated"]
            assert i1["termination"] == i2["termination"]
            np.testing.assert_allclose(i1["e_sq_mean"], i2["e_sq_mean"], rtol=1e-6, atol=1e-15)
            assert ("terminal_observation" in i1) == ("terminal_observation" in i2)
            if "terminal_observation" in i1:
                np.testing.assert_allclose(i1["terminal_observation"], i2["terminal_observation"], atol=1e-6)
                ends += 1
            if "theta_hat" in i2:
                np.testing.assert_allclose(i1["theta_hat"], i2["theta_hat"], rtol=1e-9)
        if env_id.endswith("v1"):
            seeds = [d.get("task_seed") for d in native.reset_infos]
            assert seeds == [d.get("task_seed") for d in dummy.reset_infos]
    assert ends >= n  # every sub-env ended and restarted at least once
    native.close()
    dummy.close()


def test_the_adapter_trains_with_sb3_and_logs_episodes():
    from stable_baselines3 import PPO

    env = VecMonitor(NativeVecEnv("RedundantPuma-v1", 8, max_episode_steps=20))
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert len(model.ep_info_buffer) >= 8 and all(np.isfinite(e["r"]) for e in model.ep_info_buffer)
    assert env.get_attr("render_mode") == [None] * 8
    with pytest.raises(AttributeError, match="share"):
        env.set_attr("x", 1)
    with pytest.raises(ValueError, match="env id"):
        NativeVecEnv("CartPole-v1", 2)


def test_minimal_infos_keep_what_sb3_reads():
    n = 4
    full = NativeVecEnv("RedundantPuma-v1", n, max_episode_steps=5)
    lean = NativeVecEnv("RedundantPuma-v1", n, info_keys=(), max_episode_steps=5)
    for v in (full, lean):
        v.seed(0)
        v.reset()
    a = np.zeros((n, 1), np.float32)
    for _ in range(5):
        f, m = full.step(a), lean.step(a)
        np.testing.assert_array_equal(f[0], m[0])
    assert set(m[3][0]) == {"TimeLimit.truncated", "terminal_observation"}
    np.testing.assert_array_equal(f[3][0]["terminal_observation"], m[3][0]["terminal_observation"])
    assert "e_sq_mean" in f[3][0]
    with pytest.raises(ValueError, match="info_keys"):
        NativeVecEnv("RedundantPuma-v1", 2, info_keys="termination")
