"""The actor-critic network of SB3's ``MlpPolicy`` for PPO, in JAX, and its weights in SB3's layout.

The fast trainer (:mod:`baselines.training.jax_ppo`) learns the same network as
stable-baselines3's ``ActorCriticPolicy`` with a flatten extractor and separate actor and critic
MLPs (``net_arch=[w1, w2, …]``): ``latent_pi = act(W·obs + b)`` layer by layer, the action mean
``action_net(latent_pi)``, a state-independent ``log_std``, the value ``value_net(latent_vf)``.
It is initialised as SB3 initialises it (``ortho_init``: orthogonal weights of gain √2 in the
hidden layers, 0.01 in ``action_net``, 1 in ``value_net``; zero biases; ``log_std`` at
``log_std_init``), and :func:`sb3_policy` writes the parameters into an SB3 policy with the
tensor names and shapes SB3 uses (``mlp_extractor.policy_net.0.weight`` is ``W`` of the first
actor layer, ``(out, in)``), so a trained agent is saved in the project's safe format
(:func:`baselines.agents.save_policy`) and scored by the existing evaluator without JAX.

Parameters are a dict of ``float32`` arrays keyed by those SB3 names (weights ``(out, in)``,
as torch stores them): one pytree, one mapping to SB3, nothing to translate twice.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["ACTIVATIONS", "HostNet", "Params", "forward", "init_params", "policy_kwargs", "sb3_policy"]

#: Activations SB3 policies take by name (``policy_kwargs["activation_fn"]``) that this network has.
ACTIVATIONS = ("Tanh", "ReLU")

Params = dict[str, Any]

_PI, _VF = "mlp_extractor.policy_net", "mlp_extractor.value_net"


def _orthogonal(rng: np.random.Generator, out_dim: int, in_dim: int, gain: float) -> np.ndarray:
    """An orthogonal ``(out, in)`` matrix scaled by ``gain`` (``torch.nn.init.orthogonal_``'s
    construction: QR of a Gaussian matrix, signs fixed by the diagonal of R)."""
    rows, cols = out_dim, in_dim
    a = rng.standard_normal((max(rows, cols), min(rows, cols)))
    q, r = np.linalg.qr(a)
    q *= np.sign(np.diag(r))
    if rows < cols:
        q = q.T
    return (gain * q[:rows, :cols]).astype(np.float32)


def init_params(
    seed: int, obs_dim: int, act_dim: int, net_arch: Sequence[int], log_std_init: float = 0.0
) -> Params:
    """SB3's initial ``ActorCriticPolicy`` parameters (``ortho_init``) from ``seed`` (a
    ``numpy`` generator of the seed's own; not torch's stream, so not SB3's numbers)."""
    rng = np.random.default_rng([int(seed), 7])
    params: Params = {}
    for prefix in (_PI, _VF):
        prev = obs_dim
        for k, width in enumerate(net_arch):
            params[f"{prefix}.{2 * k}.weight"] = _orthogonal(rng, width, prev, float(np.sqrt(2.0)))
            params[f"{prefix}.{2 * k}.bias"] = np.zeros(width, np.float32)
            prev = width
    last = int(net_arch[-1]) if len(net_arch) else obs_dim
    params["action_net.weight"] = _orthogonal(rng, act_dim, last, 0.01)
    params["action_net.bias"] = np.zeros(act_dim, np.float32)
    params["value_net.weight"] = _orthogonal(rng, 1, last, 1.0)
    params["value_net.bias"] = np.zeros(1, np.float32)
    params["log_std"] = np.full(act_dim, log_std_init, np.float32)
    return params


def _mlp(params: Params, prefix: str, x: Any, layers: int, activation: str) -> Any:
    import jax.numpy as jnp

    act = jnp.tanh if activation == "Tanh" else (lambda v: jnp.maximum(v, 0.0))
    for k in range(layers):
        x = act(x @ params[f"{prefix}.{2 * k}.weight"].T + params[f"{prefix}.{2 * k}.bias"])
    return x


def forward(params: Params, obs: Any, layers: int, activation: str = "Tanh") -> tuple[Any, Any]:
    """``(action mean (B, act_dim), value (B,))`` of observations ``(B, obs_dim)``."""
    mean = _mlp(params, _PI, obs, layers, activation) @ params["action_net.weight"].T
    value = _mlp(params, _VF, obs, layers, activation) @ params["value_net.weight"].T
    return mean + params["action_net.bias"], (value + params["value_net.bias"])[:, 0]


class HostNet:
    """The network on the host, in numpy ``float32``: the rollouts' per-step action mean, and the
    value of an observation where an episode reached its time limit.

    A jitted JAX forward of this size costs about 100 µs a call on the CPU here (XLA's
    per-operation dispatch), numpy's BLAS a fraction of it: the rollouts sample on the host,
    and the update, in XLA, computes the values and log-probabilities of the whole rollout at
    once. :meth:`load` takes the parameters after each update."""

    def __init__(self, layers: int, activation: str = "Tanh") -> None:
        self.layers, self.activation = layers, activation
        self._pi: list[tuple[np.ndarray, np.ndarray]] = []
        self._vf: list[tuple[np.ndarray, np.ndarray]] = []

    def load(self, params: dict[str, np.ndarray]) -> None:
        """Take ``params`` (numpy, SB3's names), the weights transposed and contiguous."""

        def net(prefix: str, head: str) -> list[tuple[np.ndarray, np.ndarray]]:
            keys = [f"{prefix}.{2 * k}" for k in range(self.layers)] + [head]
            return [
                (
                    np.ascontiguousarray(params[f"{k}.weight"].T, dtype=np.float32),
                    np.asarray(params[f"{k}.bias"], dtype=np.float32),
                )
                for k in keys
            ]

        self._pi, self._vf = net(_PI, "action_net"), net(_VF, "value_net")

    def _run(self, layers: list[tuple[np.ndarray, np.ndarray]], obs: np.ndarray) -> np.ndarray:
        h = obs
        for w, b in layers[:-1]:
            h = h @ w
            h += b
            if self.activation == "Tanh":
                np.tanh(h, out=h)
            else:
                np.maximum(h, 0.0, out=h)
        w, b = layers[-1]
        return h @ w + b

    def mean(self, obs: np.ndarray) -> np.ndarray:
        """The action mean ``(B, act_dim)`` of ``obs`` ``(B, obs_dim)`` float32."""
        return self._run(self._pi, obs)

    def value(self, obs: np.ndarray) -> np.ndarray:
        """The value ``(B,)`` of ``obs`` ``(B, obs_dim)`` float32."""
        return self._run(self._vf, obs)[:, 0]


def policy_kwargs(net_arch: Sequence[int], activation: str, log_std_init: float) -> dict[str, Any]:
    """The SB3 ``ActorCriticPolicy`` constructor settings of this network."""
    from torch import nn

    return {
        "net_arch": [int(w) for w in net_arch],
        "activation_fn": getattr(nn, activation),
        "log_std_init": float(log_std_init),
    }


def sb3_policy(
    params: Params,
    observation_space: Any,
    action_space: Any,
    net_arch: Sequence[int],
    activation: str = "Tanh",
    log_std_init: float = 0.0,
) -> Any:
    """An SB3 ``ActorCriticPolicy`` (evaluation mode) holding ``params``: what the evaluator
    rebuilds from the saved weights (every tensor checked by name and shape)."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    policy = ActorCriticPolicy(
        observation_space, action_space, lambda _: 0.0, **policy_kwargs(net_arch, activation, log_std_init)
    )
    state = {k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in params.items()}
    policy.load_state_dict(state, strict=True)
    policy.set_training_mode(False)
    return policy
