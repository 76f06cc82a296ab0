"""Where the jax trainer's time goes: the parts of one PPO rollout and update, timed apart.

    python benchmarks/jax_parts.py [--env RedundantPuma-v1] [--rounds 5] [--calls 2000]

At the env's shipped PPO settings (16 arms on v1, ``n_steps`` 128, batch 256, 5 epochs,
``[128, 128]``), one process, one thread each for XLA and torch. Printed, each the best of
``--rounds`` rounds (the machine is shared: the best round is the least disturbed one):

* the training env's step (the native vector env behind SB3's ``VecEnv`` and ``VecMonitor``);
* the rollouts' sampling on the host (:class:`baselines.training.jax_nets.HostNet`: numpy);
* the same actor and critic as a jitted JAX forward, with JAX's random numbers (the design
  the host sampling replaced), and the JAX forward alone;
* one update (:func:`baselines.training.jax_ppo.make_update`): at the settings, and with the
  same work in minibatches of the whole rollout (what the minibatch size costs);
* one whole rollout and update of :class:`~baselines.training.jax_ppo.JaxPPO`, and the env-steps/s
  it makes.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def best(fn: Callable[[], Any], calls: int, rounds: int) -> float:
    """The best of ``rounds`` rounds of ``calls`` calls: seconds per call."""
    fn()
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return min(times)


def _jax_forward(cfg: Any, params: dict[str, np.ndarray]) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """The rollout forward as one jitted JAX call (actions, values and log-probabilities, with
    JAX's random numbers), and the jitted forward alone."""
    import jax
    import jax.numpy as jnp

    from baselines.training.jax_nets import forward

    layers = len(cfg.net_arch)

    def act(p: Any, obs: Any, key: Any, step: Any) -> Any:
        mean, value = forward(p, obs, layers, cfg.activation)
        eps = jax.random.normal(jax.random.fold_in(key, step), mean.shape)
        log_prob = jnp.sum(-0.5 * eps * eps - p["log_std"], axis=-1)
        return jnp.concatenate(
            [mean + jnp.exp(p["log_std"]) * eps, value[:, None], log_prob[:, None]], axis=1
        )

    def both(p: Any, obs: Any) -> Any:  # the mean and the value, one array to fetch
        mean, value = forward(p, obs, layers, cfg.activation)
        return jnp.concatenate([mean, value[:, None]], axis=1)

    return jax.jit(act), jax.jit(both)


def _updates(jax: Any, agent: Any, cfg: Any, n: int) -> dict[str, float]:
    """One update at the settings, and with the same work in one minibatch (seconds each)."""
    from baselines.training.jax_ppo import PPOConfig, make_update

    T, samples = cfg.n_steps, cfg.n_steps * n
    rng = np.random.default_rng(0)
    roll = {
        "obs": rng.standard_normal((T, n, agent.obs_dim)).astype(np.float32),
        "actions": rng.standard_normal((T, n, 1)).astype(np.float32),
        "rewards": rng.standard_normal((T, n)).astype(np.float32),
        "starts": np.zeros((T, n), np.float32),
        "last_obs": np.zeros((n, agent.obs_dim), np.float32),
        "last_dones": np.zeros(n, np.float32),
    }
    out = {}
    for batch in (cfg.batch_size, samples):
        update, adam = make_update(PPOConfig(**{**cfg.__dict__, "batch_size": batch}), samples)
        state, perms = jax.jit(adam.init)(agent.params), agent._perms()
        run = lambda u=update, s=state, o=perms: jax.block_until_ready(u(agent.params, s, roll, 1e-3, o))  # noqa: E731
        out[f"update, minibatches of {batch}"] = best(run, 10, 5)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="RedundantPuma-v1")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=2000)
    a = ap.parse_args(argv)
    from baselines.training.jax_train import start_jax

    jax = start_jax(1)
    import torch

    from baselines.training.jax_ppo import JaxPPO, PPOConfig
    from baselines.training.randomise import recipe
    from baselines.training.settings import recipe_settings, train_spec

    torch.set_num_threads(1)
    settings, n = recipe_settings("ppo", a.env)
    cfg = PPOConfig.from_sb3(settings)
    env = train_spec(a.env).make_env(a.env, n, 0, {}, recipe(None))
    agent = JaxPPO(env, cfg, 0)
    obs = np.asarray(env.reset(), dtype=np.float32)
    zero = np.zeros((n, 1), np.float32)
    rows = {
        "env step (VecMonitor over the native vector env)": best(lambda: env.step(zero), a.calls, a.rounds)
    }
    rows["host sampling (numpy actor)"] = best(lambda: agent._sample(obs), a.calls, a.rounds)
    act, fwd = _jax_forward(cfg, agent.params)
    key = jax.random.key(0)
    rows["jitted JAX forward with sampling"] = best(
        lambda: np.asarray(act(agent.params, obs, key, 3)), a.calls, a.rounds
    )
    rows["jitted JAX forward alone"] = best(lambda: np.asarray(fwd(agent.params, obs)), a.calls, a.rounds)
    rows.update(_updates(jax, agent, cfg, n))
    T, samples = cfg.n_steps, cfg.n_steps * n
    agent.learn(3 * samples)
    rollout = best(lambda: agent.learn(agent.num_timesteps + samples), 5, a.rounds)
    rows[f"a rollout of {T} steps × {n} arms and its update"] = rollout
    print(
        f"{a.env}, PPO at its shipped settings: {n} arms, n_steps {T}, batch {cfg.batch_size}, "
        f"{cfg.n_epochs} epochs, {list(cfg.net_arch)}; the best of {a.rounds} rounds\n"
    )
    print("| part | time per call |\n|---|---|")
    for name, seconds in rows.items():
        print(
            f"| {name} | {seconds * 1e6:,.1f} µs |"
            if seconds < 1e-3
            else f"| {name} | {seconds * 1e3:.1f} ms |"
        )
    print(f"\nsteady rate: {samples / rollout:,.0f} env-steps/s (no evaluation, no start-up)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
