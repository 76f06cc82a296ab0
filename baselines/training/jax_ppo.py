"""PPO with stable-baselines3's semantics whose whole update is one compiled call (JAX + optax).

SB3's PPO spends most of its wall time here in eager torch: each minibatch's forward, backward
and Adam step is dozens of small operations, each mostly per-operation overhead. This learner
runs the same algorithm with

* **one jitted update per rollout**: GAE and, over ``n_epochs`` shuffles of the rollout,
  every minibatch's loss, gradient, clipping and Adam step, as one ``jax.jit`` of nested
  ``lax.scan`` loops;
* **a jitted forward pass in the rollouts** (one call per env step for all arms: the sampled
  actions, their log-probabilities and the values);
* the env as SB3 drives it (any SB3 ``VecEnv``: the native vector env of
  :class:`baselines.training.sb3_vec.NativeVecEnv`, the recipes' mixed and randomised envs).

The semantics are SB3's ``PPO`` with ``MlpPolicy`` (``stable_baselines3/ppo/ppo.py``,
``common/on_policy_algorithm.py``), setting for setting (``docs/agents.md`` has the table):
actions sampled from a diagonal Gaussian with a state-independent ``log_std``, clipped to the
action space for the env and stored unclipped; a time-limit truncation bootstraps with
``gamma · V(terminal observation)`` added to the reward; GAE(λ) with SB3's episode-start
masks; advantages normalised per minibatch (mean, unbiased std + 1e-8); the clipped surrogate,
the unclipped value loss ``vf_coef · MSE``, ``ent_coef`` times the negative entropy; gradients
clipped to a global norm of ``max_grad_norm`` as ``torch.nn.utils.clip_grad_norm_`` does;
Adam with ``eps = 1e-5`` (SB3's ``ActorCriticPolicy`` default); a last, smaller minibatch
where the rollout is not a multiple of ``batch_size`` (masked, so its means are over its own
samples); the learning rate at each update from the progress remaining, as SB3's schedules.
Random numbers differ from SB3's (JAX's generator, not torch's), so the runs are not SB3's runs,
but each is reproducible bit for bit from its seed on one machine.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .jax_nets import ACTIVATIONS, HostNet, Params, forward, init_params, sb3_policy
from .settings import check_counts

__all__ = ["JaxPPO", "PPOConfig"]

#: The SB3 ``PPO`` arguments this learner takes (their defaults: :class:`PPOConfig`'s, SB3's).
_SB3_KEYS = (
    "learning_rate",
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "clip_range",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "normalize_advantage",
)
#: ``policy_kwargs`` this learner takes (the MLP's; SB3's defaults below).
_POLICY_DEFAULTS: dict[str, Any] = {"net_arch": [64, 64], "activation_fn": "Tanh", "log_std_init": 0.0}
#: SB3 arguments with no effect on the learning, accepted and ignored.
_INERT = ("verbose", "device", "tensorboard_log", "seed", "stats_window_size")
_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class PPOConfig:
    """The settings of a run, in SB3's names and meaning (SB3's defaults); ``lr_decay``:
    the learning rate falls linearly to 0 over the run (SB3's ``lr · progress_remaining``)."""

    learning_rate: float = 3e-4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantage: bool = True
    net_arch: tuple[int, ...] = (64, 64)
    activation: str = "Tanh"
    log_std_init: float = 0.0
    lr_decay: bool = False

    @classmethod
    def from_sb3(cls, settings: Mapping[str, Any], lr_decay: bool = False) -> PPOConfig:
        """The config of SB3 ``PPO`` keyword arguments; ``ValueError`` naming a setting this
        learner does not have (``target_kl``, ``use_sde``, ``clip_range_vf``, schedules given as
        callables, ...) or a value out of range."""
        unknown = sorted(set(settings) - set(_SB3_KEYS) - {"policy_kwargs", *_INERT})
        if unknown:
            raise ValueError(
                f"the jax trainer's PPO does not take the SB3 setting(s) {unknown}; "
                f"it takes {sorted(_SB3_KEYS)} and policy_kwargs {sorted(_POLICY_DEFAULTS)}"
            )
        pk = dict(settings.get("policy_kwargs") or {})
        if pk.get("use_sde", False) is False:  # SB3 writes use_sde=False into the settings it was given
            pk.pop("use_sde", None)
        extra = sorted(set(pk) - set(_POLICY_DEFAULTS))
        if extra:
            raise ValueError(f"policy_kwargs {extra} are not settings of the jax trainer's MLP policy")
        act = pk.get("activation_fn", "Tanh")
        act = getattr(act, "__name__", act)
        if act not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs activation_fn must be one of {ACTIVATIONS}, got {act!r}")
        values = {k: v for k, v in settings.items() if k in _SB3_KEYS}
        cfg = cls(
            **values,
            net_arch=tuple(int(w) for w in pk.get("net_arch", _POLICY_DEFAULTS["net_arch"])),
            activation=act,
            log_std_init=float(pk.get("log_std_init", 0.0)),
            lr_decay=lr_decay,
        )
        cfg.check()
        return cfg

    def check(self) -> None:
        """``ValueError`` naming the first setting out of its range."""
        positive = {
            "learning_rate": self.learning_rate,
            "clip_range": self.clip_range,
            "max_grad_norm": self.max_grad_norm,
        }
        for name, v in positive.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        check_counts(n_steps=self.n_steps, batch_size=self.batch_size, n_epochs=self.n_epochs)
        for name, v in {"gamma": self.gamma, "gae_lambda": self.gae_lambda}.items():
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} must be a number in [0, 1], got {v!r}")
        for name, v in {"ent_coef": self.ent_coef, "vf_coef": self.vf_coef}.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not self.net_arch or any(not 1 <= w <= 4096 for w in self.net_arch) or len(self.net_arch) > 8:
            raise ValueError(f"net_arch must be 1 to 8 widths in [1, 4096], got {list(self.net_arch)!r}")

    def lr_at(self, progress_remaining: float) -> float:
        """The learning rate of an update at ``progress_remaining`` (1 at the start, 0 at the end)."""
        return self.learning_rate * progress_remaining if self.lr_decay else self.learning_rate


def _losses(cfg: PPOConfig, params: Params, mb: dict[str, Any], mask: Any) -> Any:
    """The minibatch's PPO loss (SB3's, over the samples where ``mask`` is 1)."""
    import jax.numpy as jnp

    mean, values = forward(params, mb["obs"], len(cfg.net_arch), cfg.activation)
    log_std = params["log_std"]
    z = (mb["actions"] - mean) * jnp.exp(-log_std)
    log_prob = jnp.sum(-0.5 * z * z - log_std - 0.5 * _LOG_2PI, axis=-1)
    entropy = jnp.sum(0.5 + 0.5 * _LOG_2PI + log_std)
    n = jnp.sum(mask)
    adv = mb["advantages"]
    if cfg.normalize_advantage:
        mu = jnp.sum(mask * adv) / n
        std = jnp.sqrt(jnp.sum(mask * (adv - mu) ** 2) / jnp.maximum(n - 1.0, 1.0))
        adv = jnp.where(n > 1, (adv - mu) / (std + 1e-8), adv)
    ratio = jnp.exp(log_prob - mb["log_prob"])
    clipped = jnp.clip(ratio, 1.0 - cfg.clip_range, 1.0 + cfg.clip_range)
    policy_loss = -jnp.sum(mask * jnp.minimum(adv * ratio, adv * clipped)) / n
    value_loss = jnp.sum(mask * (mb["returns"] - values) ** 2) / n
    return policy_loss - cfg.ent_coef * entropy + cfg.vf_coef * value_loss


def _gae(cfg: PPOConfig, roll: dict[str, Any]) -> tuple[Any, Any]:
    """``(advantages, returns)`` of a rollout ``(T, N)``: SB3's ``compute_returns_and_advantage``."""
    import jax
    import jax.numpy as jnp

    starts = roll["starts"]
    next_values = jnp.concatenate([roll["values"][1:], roll["last_values"][None]])
    next_live = 1.0 - jnp.concatenate([starts[1:], roll["last_dones"][None]])
    delta = roll["rewards"] + cfg.gamma * next_values * next_live - roll["values"]

    def back(last: Any, x: tuple[Any, Any]) -> tuple[Any, Any]:
        d, live = x
        last = d + cfg.gamma * cfg.gae_lambda * live * last
        return last, last

    _, adv = jax.lax.scan(back, jnp.zeros_like(delta[0]), (delta, next_live), reverse=True)
    return adv, adv + roll["values"]


def _rollout_values(cfg: PPOConfig, params: Params, roll: dict[str, Any]) -> dict[str, Any]:
    """What SB3 computes per step while it collects, computed here once for the whole rollout
    with the same parameters (the policy does not change during a rollout, so the numbers are
    the same): the values ``V(s_t)``, the log-probabilities of the taken actions and the value
    of the last observation."""
    import jax.numpy as jnp

    T, N = roll["rewards"].shape
    obs = jnp.concatenate([roll["obs"].reshape(T * N, -1), roll["last_obs"]])
    mean, values = forward(params, obs, len(cfg.net_arch), cfg.activation)
    log_std = params["log_std"]
    z = (roll["actions"].reshape(T * N, -1) - mean[: T * N]) * jnp.exp(-log_std)
    log_prob = jnp.sum(-0.5 * z * z - log_std - 0.5 * _LOG_2PI, axis=-1)
    return {
        **roll,
        "values": values[: T * N].reshape(T, N),
        "log_prob": log_prob.reshape(T, N),
        "last_values": values[T * N :],
    }


def make_update(cfg: PPOConfig, n_samples: int) -> tuple[Callable[..., Any], Any]:
    """The jitted update ``(params, opt_state, rollout, lr, perms) -> (params, opt_state)`` for
    rollouts of ``n_samples`` (``n_steps × num_envs``) transitions, and the Adam transform.

    ``rollout`` holds ``(T, N, …)`` arrays: ``obs`` (the observation each action was taken
    at), ``actions`` (sampled, unclipped), ``rewards`` (with SB3's timeout bootstrap),
    ``starts`` (SB3's episode starts), and ``last_obs`` and ``last_dones`` (after the last step).
    ``perms`` (``(n_epochs, n_samples)`` ints) orders each epoch's pass over the samples,
    flattened as SB3's buffer flattens them (arm-major: sample ``i · n_steps + t`` is arm
    ``i``'s step ``t``); minibatch ``b`` of an epoch is ``perm[b · batch_size : (b + 1) · batch_size]``."""
    import jax
    import jax.numpy as jnp
    import optax

    adam = optax.scale_by_adam(b1=0.9, b2=0.999, eps=1e-5)
    n_mb = -(-n_samples // cfg.batch_size)
    pad = n_mb * cfg.batch_size - n_samples
    mask = (jnp.arange(n_mb * cfg.batch_size) < n_samples).astype(jnp.float32).reshape(n_mb, cfg.batch_size)
    grad = jax.grad(lambda p, mb, m: _losses(cfg, p, mb, m))

    def update(params: Params, opt_state: Any, roll: dict[str, Any], lr: Any, perms: Any) -> Any:
        roll = _rollout_values(cfg, params, roll)
        adv, returns = _gae(cfg, roll)
        flat = lambda x: jnp.swapaxes(x, 0, 1).reshape((n_samples, *x.shape[2:]))  # noqa: E731
        data = {
            "obs": flat(roll["obs"]),
            "actions": flat(roll["actions"]),
            "log_prob": flat(roll["log_prob"]),
            "advantages": flat(adv),
            "returns": flat(returns),
        }

        def step(carry: Any, batch: tuple[Any, Any]) -> tuple[Any, None]:
            params, opt_state = carry
            idx, m = batch
            g = grad(params, {k: v[idx] for k, v in data.items()}, m)
            norm = jnp.sqrt(sum(jnp.sum(x * x) for x in jax.tree.leaves(g)))
            scale = jnp.minimum(cfg.max_grad_norm / (norm + 1e-6), 1.0)  # clip_grad_norm_
            upd, opt_state = adam.update(jax.tree.map(lambda x: x * scale, g), opt_state, params)
            return (jax.tree.map(lambda p, u: p - lr * u, params, upd), opt_state), None

        def epoch(carry: Any, perm: Any) -> tuple[Any, None]:
            idx = jnp.concatenate([perm, jnp.zeros(pad, perm.dtype)]).reshape(n_mb, cfg.batch_size)
            return jax.lax.scan(step, carry, (idx, mask))[0], None

        return jax.lax.scan(epoch, (params, opt_state), perms)[0]

    return jax.jit(update), adam


class JaxPPO:
    """PPO on an SB3 ``VecEnv`` (see the module); ``learn(total, on_step)`` as SB3's ``learn``.

    ``params`` (SB3's tensor names, :mod:`baselines.training.jax_nets`) is the current policy;
    ``num_timesteps`` counts env-steps over all arms, as SB3's.
    """

    def __init__(self, env: Any, config: PPOConfig, seed: int = 0) -> None:
        import jax

        self.env, self.cfg, self.seed = env, config, int(seed)
        self.n_envs = int(env.num_envs)
        self.obs_dim = int(np.prod(env.observation_space.shape))
        self.act_dim = int(np.prod(env.action_space.shape))
        self.low, self.high = env.action_space.low, env.action_space.high
        init = init_params(seed, self.obs_dim, self.act_dim, config.net_arch, config.log_std_init)
        self._n_samples = config.n_steps * self.n_envs
        self._update, adam = make_update(config, self._n_samples)
        self.opt_state = jax.jit(adam.init)(init)
        self.params: Params = init  # numpy until the first update, then the update's arrays
        self._net = HostNet(len(config.net_arch), config.activation)
        self._load(init)
        # the run's random streams (numpy, on the host): the actions' noise, the epochs' orders
        self._noise = np.random.default_rng([self.seed, 11])
        self._order = np.random.default_rng([self.seed, 13])
        self.num_timesteps = 0

    def _perms(self) -> np.ndarray:
        """The next update's epoch orders, ``(n_epochs, n_samples)`` (SB3's buffer draws one
        permutation per epoch)."""
        return np.stack([self._order.permutation(self._n_samples) for _ in range(self.cfg.n_epochs)]).astype(
            np.int32
        )

    def _sample(self, obs: np.ndarray) -> np.ndarray:
        """Actions of the current policy at ``obs`` (SB3's ``policy(obs)``: a diagonal Gaussian
        around the mean, ``exp(log_std)`` wide); their values and log-probabilities are the
        update's to compute (:func:`_rollout_values`)."""
        mean = self._net.mean(obs)
        eps = self._noise.standard_normal(mean.shape, dtype=np.float32)
        return mean + self._std * eps

    def numpy_params(self) -> dict[str, np.ndarray]:
        """The current parameters as ``float32`` numpy arrays (SB3's names and shapes)."""
        return {k: np.asarray(v, dtype=np.float32) for k, v in self.params.items()}

    def sb3_policy(self) -> Any:
        """The current policy as the SB3 ``ActorCriticPolicy`` it is saved as (evaluation mode)."""
        spaces = self.env.observation_space, self.env.action_space
        cfg = self.cfg
        return sb3_policy(self.numpy_params(), *spaces, cfg.net_arch, cfg.activation, cfg.log_std_init)

    def _load(self, params: dict[str, np.ndarray]) -> None:
        self._net.load(params)
        self._std = np.exp(params["log_std"]).astype(np.float32)

    def learn(self, total_timesteps: int, on_step: Callable[[int], None] | None = None) -> None:
        """Collect ``n_steps`` per arm and update, until ``total_timesteps`` env-steps have run
        (SB3's loop: whole rollouts, so the last may pass it); ``on_step(num_timesteps)`` after
        every env step (the training's evaluation)."""
        env, cfg, n, T = self.env, self.cfg, self.n_envs, self.cfg.n_steps
        obs = np.asarray(env.reset(), dtype=np.float32).reshape(n, self.obs_dim)
        starts = np.ones(n, dtype=np.float32)
        zeros = lambda *shape: np.zeros((T, n, *shape), np.float32)  # noqa: E731
        buf = {
            "obs": zeros(self.obs_dim),
            "actions": zeros(self.act_dim),
            "rewards": zeros(),
            "starts": zeros(),
        }
        while self.num_timesteps < total_timesteps:
            for t in range(T):
                actions = self._sample(obs)
                new_obs, rewards, dones, infos = env.step(np.clip(actions, self.low, self.high))
                self.num_timesteps += n
                if on_step is not None:
                    on_step(self.num_timesteps)
                buf["obs"][t], buf["actions"][t], buf["rewards"][t] = obs, actions, rewards
                buf["starts"][t] = starts
                if dones.any():
                    self._bootstrap(buf["rewards"][t], dones, infos)
                obs, starts = np.asarray(new_obs, dtype=np.float32), np.asarray(dones, dtype=np.float32)
            roll = {**buf, "last_obs": obs, "last_dones": starts}
            lr = cfg.lr_at(1.0 - self.num_timesteps / total_timesteps)
            perms = self._perms()
            self.params, self.opt_state = self._update(self.params, self.opt_state, roll, lr, perms)
            self._load(self.numpy_params())

    def _bootstrap(self, rewards: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """SB3's timeout bootstrap: ``rewards[i] += gamma · V(terminal observation)`` where arm
        ``i``'s episode ended at its time limit (the value of the current policy, on the host)."""
        for i in np.flatnonzero(dones).tolist():
            last = infos[i].get("terminal_observation")
            if infos[i].get("TimeLimit.truncated", False) and last is not None:
                value = self._net.value(np.asarray(last, dtype=np.float32).reshape(1, self.obs_dim))[0]
                rewards[i] += np.float32(self.cfg.gamma) * value
