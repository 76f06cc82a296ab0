"""SAC with stable-baselines3's semantics whose gradient step is one compiled call (JAX + optax).

SB3's SAC takes one gradient step per env step (the shipped settings: ``train_freq`` 1,
``gradient_steps`` 1), each a dozen small eager torch operations per network; here the whole
step — the entropy coefficient's, the critics' and the actor's losses, their three Adam steps
and the target networks' Polyak update — is one ``jax.jit`` call, the rollouts sample on the
host in numpy, and the replay buffer lives in numpy. The semantics are SB3's ``SAC`` with
``MlpPolicy`` (``stable_baselines3/sac/sac.py``, ``common/off_policy_algorithm.py``,
``common/buffers.py``):

* the squashed diagonal Gaussian actor (``latent_pi`` MLP, ``mu`` and ``log_std`` heads,
  ``log_std`` clamped to [-20, 2], ``tanh`` with the log-probability's ``log(1 - a² + 1e-6)``
  correction) and ``n_critics`` Q networks on ``(obs, action)``, with their target copies;
* uniform random actions before ``learning_starts`` env-steps, then the actor's samples;
* the replay buffer's transitions with the terminal observation as the next one where an
  episode ended, and ``done`` masked out where it ended at its time limit
  (``handle_timeout_termination``); minibatches drawn uniformly with replacement;
* per gradient step, in SB3's order: the entropy coefficient's loss and Adam step
  (``ent_coef="auto"``: ``log α`` from ``log(init)``, target entropy ``-dim(A)``), the critics'
  TD target from the target critics at the actor's next actions, their loss
  ``0.5 Σ MSE`` and Adam step, the actor's loss ``mean(α log π − min Q)`` with the critics just
  updated and its Adam step, then the Polyak update ``θ' ← (1 − τ) θ' + τ θ``;
* Adam with torch's defaults (``eps`` 1e-8), the weights initialised as torch's ``nn.Linear``
  (uniform in ``±1/√fan_in``; not torch's numbers).

The random streams are numpy's (the actions' noise, the minibatch draws), so a run is not SB3's
run of the same seed; it is reproducible bit for bit from its seed on one machine.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .replay import ReplayBuffer
from .settings import check_counts

__all__ = ["JaxSAC", "SACConfig"]

#: The SB3 ``SAC`` arguments this learner takes (their defaults: :class:`SACConfig`'s, SB3's).
_SB3_KEYS = (
    "learning_rate",
    "buffer_size",
    "learning_starts",
    "batch_size",
    "tau",
    "gamma",
    "train_freq",
    "gradient_steps",
    "ent_coef",
    "target_update_interval",
    "target_entropy",
)
_INERT = ("verbose", "device", "tensorboard_log", "seed", "stats_window_size")
_LOG_STD = (-20.0, 2.0)
_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class SACConfig:
    """A run's settings, in SB3's names and meaning (``train_freq``: env steps, an int)."""

    learning_rate: float = 3e-4
    buffer_size: int = 1_000_000
    learning_starts: int = 100
    batch_size: int = 256
    tau: float = 0.005
    gamma: float = 0.99
    train_freq: int = 1
    gradient_steps: int = 1
    ent_coef: str | float = "auto"
    target_update_interval: int = 1
    target_entropy: str | float = "auto"
    net_arch: tuple[int, ...] = (256, 256)
    n_critics: int = 2

    @classmethod
    def from_sb3(cls, settings: Mapping[str, Any], lr_decay: bool = False) -> SACConfig:
        """The config of SB3 ``SAC`` keyword arguments; ``ValueError`` naming a setting this
        learner does not have (``use_sde``, ``action_noise``, n-step replay, a decaying learning
        rate, …) or a bad value."""
        if lr_decay:
            raise ValueError("the jax trainer's SAC keeps its learning rate constant (no lr_decay recipe)")
        unknown = sorted(set(settings) - set(_SB3_KEYS) - {"policy_kwargs", *_INERT})
        if unknown:
            raise ValueError(f"the jax trainer's SAC does not take the SB3 setting(s) {unknown}")
        pk = dict(settings.get("policy_kwargs") or {})
        if pk.get("use_sde", False) is False:  # SB3 writes use_sde=False into the settings it was given
            pk.pop("use_sde", None)
        extra = sorted(set(pk) - {"net_arch", "n_critics"})
        if extra:
            raise ValueError(f"policy_kwargs {extra} are not settings of the jax trainer's SAC policy")
        values = {k: v for k, v in settings.items() if k in _SB3_KEYS}
        cfg = cls(
            **values,
            net_arch=tuple(int(w) for w in pk.get("net_arch", (256, 256))),
            n_critics=int(pk.get("n_critics", 2)),
        )
        cfg.check()
        return cfg

    def check(self) -> None:
        """``ValueError`` naming the first setting out of its range."""
        names = ("buffer_size", "batch_size", "train_freq", "gradient_steps", "target_update_interval")
        check_counts(**{name: getattr(self, name) for name in names})
        if not (isinstance(self.learning_starts, int) and self.learning_starts >= 0):
            raise ValueError(f"learning_starts must be an int >= 0, got {self.learning_starts!r}")
        for name, top in (("learning_rate", 10.0), ("tau", 1.0), ("gamma", 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and 0.0 < v <= top):
                raise ValueError(f"{name} must be a number in (0, {top:g}], got {v!r}")
        self.alpha0()  # the entropy coefficient's form
        if not 1 <= self.n_critics <= 10 or not self.net_arch:
            raise ValueError(
                f"n_critics must be in [1, 10] and net_arch non-empty, got {self.n_critics}, {self.net_arch}"
            )

    def alpha0(self) -> tuple[float, bool]:
        """``(initial α, learned?)`` of ``ent_coef`` (``"auto"``, ``"auto_<init>"`` or a number > 0)."""
        v = self.ent_coef
        if isinstance(v, str) and v.startswith("auto"):
            init = float(v.split("_", 1)[1]) if "_" in v else 1.0
            if not init > 0:
                raise ValueError(f"ent_coef's initial value must be > 0, got {v!r}")
            return init, True
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ValueError(f"ent_coef must be 'auto', 'auto_<init>' or a number > 0, got {v!r}")
        return float(v), False


def _linear_init(rng: np.random.Generator, out_dim: int, in_dim: int) -> tuple[np.ndarray, np.ndarray]:
    bound = 1.0 / math.sqrt(in_dim)  # torch.nn.Linear's reset_parameters
    w = rng.uniform(-bound, bound, (out_dim, in_dim)).astype(np.float32)
    return w, rng.uniform(-bound, bound, out_dim).astype(np.float32)


def init_params(seed: int, obs_dim: int, act_dim: int, cfg: SACConfig) -> dict[str, np.ndarray]:
    """SB3's ``SACPolicy`` parameters (its tensor names; the target critics a copy of the critics)."""
    rng = np.random.default_rng([int(seed), 17])
    params: dict[str, np.ndarray] = {}
    prev = obs_dim
    for k, w in enumerate(cfg.net_arch):
        params[f"actor.latent_pi.{2 * k}.weight"], params[f"actor.latent_pi.{2 * k}.bias"] = _linear_init(
            rng, w, prev
        )
        prev = w
    for head in ("mu", "log_std"):
        params[f"actor.{head}.weight"], params[f"actor.{head}.bias"] = _linear_init(rng, act_dim, prev)
    for q in range(cfg.n_critics):
        widths, prev = [*cfg.net_arch, 1], obs_dim + act_dim
        for k, w in enumerate(widths):
            params[f"critic.qf{q}.{2 * k}.weight"], params[f"critic.qf{q}.{2 * k}.bias"] = _linear_init(
                rng, w, prev
            )
            prev = w
    params.update(
        {
            "critic_target." + k[len("critic.") :]: v.copy()
            for k, v in params.items()
            if k.startswith("critic.")
        }
    )
    return params


def _mlp(p: Mapping[str, Any], prefix: str, x: Any, layers: int, last_relu: bool) -> Any:
    import jax.numpy as jnp

    for k in range(layers):
        x = x @ p[f"{prefix}.{2 * k}.weight"].T + p[f"{prefix}.{2 * k}.bias"]
        if k < layers - 1 or last_relu:
            x = jnp.maximum(x, 0.0)
    return x


def actor_sample(cfg: SACConfig, p: Mapping[str, Any], obs: Any, eps: Any) -> tuple[Any, Any]:
    """``(squashed actions, their log-probabilities)`` at ``obs`` with the normal draws ``eps``."""
    import jax.numpy as jnp

    latent = _mlp(p, "actor.latent_pi", obs, len(cfg.net_arch), True)
    mean = latent @ p["actor.mu.weight"].T + p["actor.mu.bias"]
    log_std = jnp.clip(latent @ p["actor.log_std.weight"].T + p["actor.log_std.bias"], *_LOG_STD)
    u = mean + jnp.exp(log_std) * eps
    a = jnp.tanh(u)
    log_prob = jnp.sum(-0.5 * eps * eps - log_std - 0.5 * _LOG_2PI, axis=-1)
    return a, log_prob - jnp.sum(jnp.log(1.0 - a * a + 1e-6), axis=-1)


def q_values(cfg: SACConfig, p: Mapping[str, Any], prefix: str, obs: Any, act: Any) -> Any:
    """Every critic's ``Q(obs, act)``, ``(n_critics, B)``."""
    import jax.numpy as jnp

    x = jnp.concatenate([obs, act], axis=-1)
    return jnp.stack(
        [_mlp(p, f"{prefix}.qf{k}", x, len(cfg.net_arch) + 1, False)[:, 0] for k in range(cfg.n_critics)]
    )


def _split(params: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    actor = {k: v for k, v in params.items() if k.startswith("actor.")}
    critic = {k: v for k, v in params.items() if k.startswith("critic.")}
    target = {k: v for k, v in params.items() if k.startswith("critic_target.")}
    return actor, critic, target


def _td_target(cfg: SACConfig, actor: Any, target: Any, batch: dict[str, Any], eps: Any, alpha: Any) -> Any:
    """The critics' TD target: ``r + (1 − done) γ (min Q'(s', a') − α log π(a'|s'))``, ``a'`` the
    actor's sample at the next observation (no gradient)."""
    import jax
    import jax.numpy as jnp

    next_a, next_lp = actor_sample(cfg, actor, batch["next_obs"], eps)
    next_q = (
        jnp.min(q_values(cfg, target, "critic_target", batch["next_obs"], next_a), axis=0) - alpha * next_lp
    )
    return jax.lax.stop_gradient(batch["rewards"] + (1.0 - batch["dones"]) * cfg.gamma * next_q)


def _polyak(target: dict[str, Any], critic: dict[str, Any], tau: Any) -> dict[str, Any]:
    """SB3's ``polyak_update``: ``θ' ← (1 − τ) θ' + τ θ`` for every target critic tensor."""
    return {
        k: (1.0 - tau) * v + tau * critic["critic." + k[len("critic_target.") :]] for k, v in target.items()
    }


def make_step(cfg: SACConfig, act_dim: int) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """The jitted gradient step ``(state, batch, eps, lr, polyak) -> state`` (``state``: the
    parameters, the three Adam states and ``log α``; ``batch``: ``obs``, ``actions``,
    ``rewards``, ``next_obs``, ``dones``; ``eps``: the two ``(B, act_dim)`` normal draws, of the
    current and the next observations) and the jitted ``params -> state``."""
    import jax
    import jax.numpy as jnp
    import optax

    adam = optax.scale_by_adam(b1=0.9, b2=0.999, eps=1e-8)
    alpha0, learned = cfg.alpha0()
    target_entropy = -float(act_dim) if cfg.target_entropy == "auto" else float(cfg.target_entropy)

    def init(params: dict[str, Any]) -> dict[str, Any]:
        actor, critic, _ = _split(params)
        log_alpha = jnp.log(jnp.float32(alpha0))
        return {
            "params": params,
            "log_alpha": log_alpha,
            "actor_opt": adam.init(actor),
            "critic_opt": adam.init(critic),
            "alpha_opt": adam.init(log_alpha),
        }

    def step(state: dict[str, Any], batch: dict[str, Any], eps: Any, lr: Any, polyak: Any) -> dict[str, Any]:
        actor, critic, target = _split(state["params"])
        log_alpha, alpha_opt = state["log_alpha"], state["alpha_opt"]
        _, log_prob = actor_sample(cfg, actor, batch["obs"], eps[0])
        alpha = jnp.exp(log_alpha)
        if learned:  # d/d log α of -(log α · (log π + H̄)).mean()
            g = -jnp.mean(jax.lax.stop_gradient(log_prob) + target_entropy)
            upd, alpha_opt = adam.update(g, alpha_opt, log_alpha)
            log_alpha = log_alpha - lr * upd
        y = _td_target(cfg, actor, target, batch, eps[1], alpha)

        def critic_loss(c: dict[str, Any]) -> Any:
            q = q_values(cfg, c, "critic", batch["obs"], batch["actions"])
            return 0.5 * jnp.sum(jnp.mean((q - y[None]) ** 2, axis=1))

        upd, critic_opt = adam.update(jax.grad(critic_loss)(critic), state["critic_opt"], critic)
        critic = jax.tree.map(lambda p, u: p - lr * u, critic, upd)

        def actor_loss(a: dict[str, Any]) -> Any:
            a_pi, lp = actor_sample(cfg, a, batch["obs"], eps[0])
            return jnp.mean(alpha * lp - jnp.min(q_values(cfg, critic, "critic", batch["obs"], a_pi), axis=0))

        upd, actor_opt = adam.update(jax.grad(actor_loss)(actor), state["actor_opt"], actor)
        actor = jax.tree.map(lambda p, u: p - lr * u, actor, upd)
        target = _polyak(target, critic, cfg.tau * polyak)  # polyak 0: not at this step
        return {
            "params": {**actor, **critic, **target},
            "log_alpha": log_alpha,
            "actor_opt": actor_opt,
            "critic_opt": critic_opt,
            "alpha_opt": alpha_opt,
        }

    return jax.jit(step), jax.jit(init)


class JaxSAC:
    """SAC on an SB3 ``VecEnv`` (see the module); ``learn(total, on_step)`` as SB3's ``learn``."""

    def __init__(self, env: Any, config: SACConfig, seed: int = 0) -> None:
        self.env, self.cfg, self.seed = env, config, int(seed)
        self.n_envs = int(env.num_envs)
        self.obs_dim = int(np.prod(env.observation_space.shape))
        self.act_dim = int(np.prod(env.action_space.shape))
        if not (np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)):
            raise ValueError("the jax trainer's SAC needs actions in [-1, 1] (SB3 rescales others)")
        self._step, init = make_step(config, self.act_dim)
        self.params: dict[str, Any] = init_params(seed, self.obs_dim, self.act_dim, config)
        self.state = init(self.params)
        self._rng = np.random.default_rng([self.seed, 19])  # exploration, noise, minibatches
        self.buffer = ReplayBuffer(config.buffer_size, self.n_envs, self.obs_dim, self.act_dim, self._rng)
        self._host = {k: np.asarray(v) for k, v in self.params.items() if k.startswith("actor.")}
        self.num_timesteps = 0

    def numpy_params(self) -> dict[str, np.ndarray]:
        """The current parameters as ``float32`` numpy arrays (SB3's names and shapes)."""
        return {k: np.asarray(v, dtype=np.float32) for k, v in self.state["params"].items()}

    def sb3_policy(self) -> Any:
        """The current policy as the SB3 ``SACPolicy`` it is saved as (evaluation mode)."""
        import torch
        from stable_baselines3.sac.policies import SACPolicy

        policy = SACPolicy(
            self.env.observation_space,
            self.env.action_space,
            lambda _: 0.0,
            net_arch=list(self.cfg.net_arch),
            n_critics=self.cfg.n_critics,
        )
        policy.load_state_dict({k: torch.from_numpy(v) for k, v in self.numpy_params().items()}, strict=True)
        policy.set_training_mode(False)
        return policy

    def _act(self, obs: np.ndarray) -> np.ndarray:
        """The actor's sampled, squashed actions on the host (uniform before ``learning_starts``)."""
        shape = (self.n_envs, self.act_dim)
        if self.num_timesteps < self.cfg.learning_starts:
            return self._rng.uniform(-1.0, 1.0, shape).astype(np.float32)
        h, p = obs, self._host
        for k in range(len(self.cfg.net_arch)):
            h = np.maximum(
                h @ p[f"actor.latent_pi.{2 * k}.weight"].T + p[f"actor.latent_pi.{2 * k}.bias"], 0.0
            )
        mean = h @ p["actor.mu.weight"].T + p["actor.mu.bias"]
        log_std = np.clip(h @ p["actor.log_std.weight"].T + p["actor.log_std.bias"], *_LOG_STD)
        return np.tanh(mean + np.exp(log_std) * self._rng.standard_normal(shape, dtype=np.float32))

    def learn(self, total_timesteps: int, on_step: Callable[[int], None] | None = None) -> None:
        """Step, store and train as SB3's off-policy loop does, until ``total_timesteps``
        env-steps have run; ``on_step(num_timesteps)`` after every env step."""
        cfg, obs = self.cfg, np.asarray(self.env.reset(), dtype=np.float32)
        while self.num_timesteps < total_timesteps:
            for _ in range(cfg.train_freq):
                actions = self._act(obs)
                new_obs, rewards, dones, infos = self.env.step(actions)
                self.num_timesteps += self.n_envs
                if on_step is not None:
                    on_step(self.num_timesteps)
                next_obs = np.array(new_obs, dtype=np.float32, copy=True)
                timeouts = np.zeros(self.n_envs, np.float32)
                for i in np.flatnonzero(dones).tolist():
                    if infos[i].get("terminal_observation") is not None:
                        next_obs[i] = infos[i]["terminal_observation"]
                    timeouts[i] = float(infos[i].get("TimeLimit.truncated", False))
                self.buffer.add(obs, next_obs, actions, rewards, np.asarray(dones, np.float32), timeouts)
                obs = np.asarray(new_obs, dtype=np.float32)
            if self.num_timesteps > cfg.learning_starts:
                self._train()

    def _train(self) -> None:
        cfg = self.cfg
        for g in range(cfg.gradient_steps):
            batch = self.buffer.sample(cfg.batch_size)
            eps = self._rng.standard_normal((2, cfg.batch_size, self.act_dim), dtype=np.float32)
            polyak = 1.0 if g % cfg.target_update_interval == 0 else 0.0
            self.state = self._step(self.state, batch, eps, cfg.learning_rate, polyak)
        self._host = {k: np.asarray(v) for k, v in self.state["params"].items() if k.startswith("actor.")}
