"""Redundancy-resolution policies for ``RedundantPuma-v0``, behind the interface
:class:`redundant_env.policy.Policy` (re-exported here).

Everything the classical methods need is in the observation: ``obs[:, OBS.n_grad_h]`` is
``(n·∇h)/h_max`` (:data:`redundant_env.layout.OBS`), so the analytic gradient is a function of it.

Rows of the leaderboard:

* ``no-avoidance`` — coefficient 0: the paper's Figure 1.
* ``analytic-gradient`` — ``q̇_n = α (n·∇h) n`` (paper eqs. 7-10), ``α`` from the sweep of
  ``python -m baselines.tuning.sweep`` (``leaderboards/sweeps.md``): :data:`ANALYTIC_ALPHA`.
* ``damped-least-squares`` — the singularity-robust inverse ``J* = Jᵀ(J Jᵀ + λ² I)⁻¹``
  (Nakamura & Hanafusa 1986; Wampler 1986) with ``λ² = λ²_max (1 - h/h_t)²`` below ``h_t``,
  in place of ``J⁺``, and no self-motion; ``λ_max``, ``h_t`` from the same sweep
  (:data:`DLS_LAMBDA_MAX`, :data:`DLS_THRESHOLD`).
* ``random`` — uniform coefficients, a sanity floor.
* ``multi-criterion`` (``RedundantPuma-v1``) — gradient projection of a weighted criterion
  (Liégeois 1977): ``q̇_n = α (I − J⁺J) ∇w`` with ``w = h / h_max − k · (1/3) Σ_j u_j²``,
  manipulability against Liégeois's joint-range availability (``u_j`` the joint's position in
  its range, ``obs[:, OBS_V1.q_range]``); ``k = 0`` is the analytic gradient.
* ``constant-drift`` — a constant coefficient (:data:`CONSTANT_DRIFT`, from the sweep): a steady
  self-motion that ignores the state. A sanity ceiling: the arm meets the singularity only on
  one path, and any steady null-space drift leaves that path, so this row shows how much of a
  score needs no feedback at all.
* An SB3 model plugs in through :class:`SB3Policy`; the ANFIS policy lives in ``anfis``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from redundant_env.control.self_motion import GradientLaw
from redundant_env.layout import (
    ANALYTIC_ALPHA,
    DLS_LAMBDA_MAX,
    DLS_THRESHOLD,
    H_MAX,
    MAX_SELF_MOTION_SPEED,
)
from redundant_env.policy import Policy
from redundant_env.tuned import TUNED

__all__ = [
    "ANALYTIC_ALPHA",
    "CONSTANT_DRIFT",
    "DLS_LAMBDA_MAX",
    "DLS_THRESHOLD",
    "AnalyticGradientPolicy",
    "ConstantPolicy",
    "DampedLeastSquaresPolicy",
    "MultiCriterionPolicy",
    "NoAvoidancePolicy",
    "Policy",
    "RandomPolicy",
    "SB3Policy",
    "classical_policies",
    "deterministic_forward",
]

# ANALYTIC_ALPHA, DLS_LAMBDA_MAX and DLS_THRESHOLD (the best of ``python -m baselines.tuning.sweep``;
# the DLS score is flat over the swept grid: every setting is within 1.2 % of the best) are the
# constants of :mod:`redundant_env.layout`, shared with the env's defaults and the demo.
#: Coefficient of ``constant-drift`` (times ``max_self_motion_speed`` rad/s), the best of the sweep.
CONSTANT_DRIFT = TUNED["sweep"]["constant"]
#: The env's default ``max_self_motion_speed`` (rad/s): action 1.
S_MAX = MAX_SELF_MOTION_SPEED


class NoAvoidancePolicy(Policy):
    """Coefficient 0: no self-motion (the null-space servo holds the null-space speed at 0)."""

    name = "no-avoidance"

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 1), dtype=np.float32)


class AnalyticGradientPolicy(Policy):
    """``s = α (n·∇h)`` rad/s along ``n``, i.e. ``q̇_n = α (I - J⁺J) ∇h`` (paper eqs. 7-10).

    ``alpha`` in rad/s per m²/rad; ``s_max`` must equal the env's ``max_self_motion_speed``.
    """

    name = "analytic-gradient"

    def __init__(self, alpha: float = ANALYTIC_ALPHA, s_max: float = S_MAX) -> None:
        if not (np.isfinite(alpha) and alpha >= 0):
            raise ValueError(f"alpha must be finite and >= 0, got {alpha!r}")
        if not (np.isfinite(s_max) and s_max > 0):
            raise ValueError(f"s_max must be finite and > 0, got {s_max!r}")
        self.alpha = float(alpha)
        self.s_max = float(s_max)
        self.law = GradientLaw(self.alpha, H_MAX, None, self.s_max)

    def engine_law(self) -> GradientLaw:
        """This law as the engine's gradient law (``Engine.step(..., law=...)``: evaluated from
        the state at every control step)."""
        return self.law

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.law.action(obs)


class MultiCriterionPolicy(Policy):
    """Gradient projection of manipulability and joint-range availability (Liégeois 1977):
    ``s = α h_max (n · ∇w)``, ``w = h / h_max − k (1/3) Σ_j u_j²``, on ``RedundantPuma-v1``'s
    observation (it reads ``q_range``).

    ``alpha`` in rad/s per m²/rad (the analytic gradient's unit: ``k = 0`` is that policy);
    ``k`` dimensionless, >= 0; ``half_ranges`` the joints' half-ranges (rad, ``inf``: no limit),
    by default those of :data:`redundant_env.tasks.suite.JOINT_LIMITS`.
    """

    name = "multi-criterion"

    def __init__(
        self,
        alpha: float = ANALYTIC_ALPHA,
        k: float = 1.0,
        half_ranges: tuple[float, float, float] | None = None,
        s_max: float = S_MAX,
    ) -> None:
        from redundant_env.tasks.suite import JOINT_LIMITS

        for nm, v in (("alpha", alpha), ("k", k)):
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{nm} must be finite and >= 0, got {v!r}")
        if not (np.isfinite(s_max) and s_max > 0):
            raise ValueError(f"s_max must be finite and > 0, got {s_max!r}")
        default = [0.5 * (b - a) for a, b in JOINT_LIMITS]
        half = np.array(default if half_ranges is None else half_ranges, float)
        if half.shape != (3,) or not np.all(half > 0):
            raise ValueError(f"half_ranges must be 3 numbers > 0 rad (inf: no limit), got {half_ranges!r}")
        self.alpha, self.k, self.s_max = float(alpha), float(k), float(s_max)
        c = (2.0 / 3.0) * self.k / half  # ∂/∂q_j of k (1/3) Σ u² is (2/3) k u_j / half_j
        self.law = GradientLaw(self.alpha, H_MAX, (float(c[0]), float(c[1]), float(c[2])), self.s_max)

    def engine_law(self) -> GradientLaw:
        """This law as the engine's gradient law (``Engine.step(..., law=...)``: evaluated from
        the state at every control step)."""
        return self.law

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.law.action(obs)


class DampedLeastSquaresPolicy(NoAvoidancePolicy):
    """No self-motion, with the controller's ``J⁺`` replaced by the damped least squares."""

    name = "damped-least-squares"

    def __init__(self, lambda_max: float = DLS_LAMBDA_MAX, threshold: float = DLS_THRESHOLD) -> None:
        self.env_kwargs = {
            "controller": "dls",
            "dls_lambda_max": float(lambda_max),
            "dls_threshold": float(threshold),
        }


class RandomPolicy(Policy):
    """Uniform coefficients in [-1, 1], seeded per episode."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, (obs.shape[0], 1)).astype(np.float32)


class ConstantPolicy(Policy):
    """The same coefficient in every state: a steady null-space drift."""

    name = "constant-drift"

    def __init__(self, value: float = CONSTANT_DRIFT) -> None:
        if not (np.isfinite(value) and -1.0 <= value <= 1.0):
            raise ValueError(f"value must be in [-1, 1], got {value!r}")
        self.value = float(value)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.full((obs.shape[0], 1), self.value, dtype=np.float32)


class SB3Policy(Policy):
    """Adapter for a stable-baselines3 model or policy (anything with SB3's ``predict``): the
    deterministic action, ``model.predict(obs, deterministic=True)``, computed without its
    per-call overhead where :func:`deterministic_forward` applies (the same result). Shipped
    agents come as SB3 policies rebuilt by :func:`baselines.agents.load_policy`. ``fields``: the
    model reads only the observation's first ``fields`` values (a v1 agent on v2, whose
    observation begins with v1's at the same indices); ``None``: all of them. ``frames``: the
    model reads the last ``frames`` observations side by side, oldest first, as SB3's
    ``VecFrameStack`` gave them in training (zeros before an episode's first observation);
    :meth:`reset` starts a new stack, so the scorer's episodes of one batch start together."""

    def __init__(self, model: Any, name: str, fields: int | None = None, frames: int = 1) -> None:
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise ValueError(f"frames must be an int >= 1, got {frames!r}")
        self.model = model
        self.name = name
        self.fields = fields
        self.frames = frames
        self._stack: np.ndarray | None = None
        self._forward = deterministic_forward(model)

    def reset(self, seed: int | None = None) -> None:
        self._stack = None

    def _stacked(self, obs: np.ndarray) -> np.ndarray:
        n = obs.shape[1]
        if self._stack is None or self._stack.shape != (obs.shape[0], n * self.frames):
            self._stack = np.zeros((obs.shape[0], n * self.frames), dtype=np.float32)
        else:
            self._stack[:, :-n] = self._stack[:, n:].copy()
        self._stack[:, -n:] = obs
        return self._stack.copy()

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.fields is not None:
            obs = np.ascontiguousarray(obs[:, : self.fields])
        if self.frames > 1:
            obs = self._stacked(obs)
        if self._forward is not None:
            action = self._forward(obs)
        else:
            action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32).reshape(obs.shape[0], 1)


class CallablePolicy(Policy):
    """Wrap a function ``obs (B, 21) -> actions (B, 1)`` (tests, quick experiments)."""

    def __init__(
        self, fn: Callable[[np.ndarray], np.ndarray], name: str, env_kwargs: dict[str, Any] | None = None
    ) -> None:
        self.fn = fn
        self.name = name
        self.env_kwargs = dict(env_kwargs or {})

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.fn(obs)


def classical_policies() -> list[Policy]:
    """The classical rows of the leaderboard."""
    return [
        NoAvoidancePolicy(),
        AnalyticGradientPolicy(),
        DampedLeastSquaresPolicy(),
        RandomPolicy(),
        ConstantPolicy(),
    ]


def timed(policy: Policy, obs: np.ndarray) -> tuple[np.ndarray, float]:
    """``(action, seconds)`` of one call."""
    t0 = time.perf_counter()
    a = policy(obs)
    return a, time.perf_counter() - t0


# --------------------------------------------------------------------------- SB3's deterministic action
# The deterministic action of an SB3 policy without ``predict``'s per-call overhead.
#
# ``BasePolicy.predict(obs, deterministic=True)`` checks and converts the observation, builds the
# action distribution and takes its mode; on the leaderboard's batches (30 observations) that
# overhead is most of a call (PPO: about 340 µs of which the network is about 130 µs). For the
# policies the leaderboard ships, the deterministic action is a plain function of the network's
# output, so :func:`deterministic_forward` computes it with the same modules and the same
# post-processing as ``predict`` — the same operations on the same tensors, so the same bits (a
# test checks it against ``predict``):
#
# * ``ActorCriticPolicy`` (PPO, A2C) with a diagonal Gaussian: ``action_net(latent_pi)``, clipped
#   to the action space, as ``predict`` does;
# * SAC's actor (squashed Gaussian, no gSDE): ``tanh(mu(latent_pi))``, unscaled to the space;
# * TD3's actor: ``mu(features)``, unscaled;
# * any other policy with a Box observation and action space: its ``_predict``, post-processed as
#   ``predict`` (DDPG and the rest);
#
# the MLPs (``Sequential`` of ``Linear`` and activations) called as the functional ops their
# modules' forwards call (:func:`_plain`), without the modules' per-call overhead;
# * anything else (dict observations, recurrent policies, a non-SB3 object): ``None``, and the
#   caller keeps ``predict``.


def _plain(module: Any) -> Callable[[Any], Any]:
    """``module``'s forward as the functional calls its forward makes (the same kernels on the
    same tensors, without ``nn.Module.__call__``'s overhead) for ``Sequential``, ``Linear``,
    ``Tanh``, ``ReLU``, ``Flatten`` and ``Identity``; the module itself for anything else."""
    import torch as th
    from torch import nn
    from torch.nn import functional as F

    kind = type(module)
    if kind is nn.Sequential:
        parts = [_plain(m) for m in module]

        def sequence(x: Any) -> Any:
            for part in parts:
                x = part(x)
            return x

        return sequence
    if kind is nn.Linear:
        w, b = module.weight, module.bias
        return lambda x: F.linear(x, w, b)
    if kind is nn.Tanh:
        return th.tanh
    if kind is nn.ReLU:
        inplace = module.inplace
        return lambda x: F.relu(x, inplace=inplace)
    if kind is nn.Flatten:
        start, end = module.start_dim, module.end_dim
        return lambda x: x.flatten(start, end)
    if kind is nn.Identity:
        return lambda x: x
    return module


def _core(policy: Any) -> Callable[[Any], Any]:
    """The network part: observation tensor -> the action before ``predict``'s post-processing."""
    import torch as th
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import MlpExtractor
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    if isinstance(policy, ActorCriticPolicy) and isinstance(policy.action_dist, DiagGaussianDistribution):
        extractor = policy.mlp_extractor
        pi: Callable[[Any], Any] = (
            _plain(extractor.policy_net) if type(extractor) is MlpExtractor else extractor.forward_actor
        )
        head = _plain(policy.action_net)

        def actor_critic(obs: Any) -> Any:
            return head(pi(policy.extract_features(obs, policy.pi_features_extractor)))

        return actor_critic
    if isinstance(policy, SACPolicy) and not policy.actor.use_sde:
        actor = policy.actor
        latent, mu = _plain(actor.latent_pi), _plain(actor.mu)

        def sac(obs: Any) -> Any:
            return th.tanh(mu(latent(actor.extract_features(obs, actor.features_extractor))))

        return sac
    if isinstance(policy, TD3Policy):
        td3 = policy.actor
        net = _plain(td3.mu)
        return lambda obs: net(td3.extract_features(obs, td3.features_extractor))
    return lambda obs: policy._predict(obs, deterministic=True)


def deterministic_forward(model: Any) -> Callable[[np.ndarray], np.ndarray] | None:
    """``obs (B, n) float32 -> actions (B, *action shape)``, equal to
    ``model.predict(obs, deterministic=True)[0]`` for a batch; ``None`` where it does not apply
    (see the module)."""
    try:
        from gymnasium import spaces
        from stable_baselines3.common.policies import BasePolicy
    except ImportError:  # SB3 not installed: nothing to speed up
        return None
    policy = getattr(model, "policy", model)
    if not isinstance(policy, BasePolicy) or type(policy).__name__.startswith("Recurrent"):
        return None
    obs_space, act_space = policy.observation_space, policy.action_space
    if not (isinstance(obs_space, spaces.Box) and isinstance(act_space, spaces.Box)):
        return None
    import torch as th

    core, shape = _core(policy), act_space.shape
    low, high = act_space.low, act_space.high

    def forward(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs).reshape((-1, *obs_space.shape))
        if policy.training:
            policy.set_training_mode(False)
        with th.no_grad():
            out = core(th.as_tensor(x, device=policy.device)).cpu().numpy().reshape((-1, *shape))
        return policy.unscale_action(out) if policy.squash_output else np.clip(out, low, high)

    return forward
