"""Privileged rows of ``RedundantPuma-v1``: methods that know more than the observation (the
whole path ahead, or the plant), ranked apart from the feedback rows.

* ``oracle-planner`` — plays the DP ceiling's plan (:func:`redundant_env.tasks.ceiling_dp.dp_plan`:
  the best sequence of configurations on the self-motion manifold of each agent step's tool
  point, from the task's start) through the env: each agent step it asks for the null-space
  speed of the plan's own move plus a fraction ``gain`` of the arm's distance from the plan,
  ``s = n · (q_plan(t+1) − q_plan(t) + gain (q_plan(t) − q)) / Δt``, capped at the speed limit,
  and the env's null-space servo and tracking law do the rest. It measures how much of the plan
  the dynamics let through: the plan charges neither the tracking error, nor the torque, nor
  the servo's lag. Feeding the plan's move forward and little of the distance back (``gain``
  from the train sweep: 0) spares the effort that chasing the servo's lag would cost.
* ``mppi`` — sampling-based model-predictive control on the compiled engine
  (:class:`MPPIPolicy`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from redundant_env.layout import OBS_V1

from .policies import S_MAX, Policy

__all__ = ["MPPIPolicy", "OraclePlannerPolicy"]

#: The plans made in this process, by task start, path, agent step and length (a sweep's
#: settings share them).
_PLANS: dict[tuple[Any, ...], np.ndarray] = {}


class OraclePlannerPolicy(Policy):
    """The DP plan through a capped null-space servo (see the module): the plan's own move each
    step plus ``gain`` (in ``[0, 1]``) times the arm's distance from the plan, ``s_max``
    (rad/s) the env's ``max_self_motion_speed``; ``folds``: the plan may pass between the elbow
    branches (the two-branch DP of ``RedundantPuma-v2``'s ceiling, on its finer grid). With
    obstacles (v2's variant) the plan is the DP's over collision-free configurations (it reads
    the discs from the env's engine). Plans are cached per task start, path and discs."""

    name = "oracle-planner"
    information = "privileged"

    def __init__(self, gain: float = 1.0, s_max: float = S_MAX, folds: bool = False) -> None:
        if not (np.isfinite(gain) and 0.0 <= gain <= 1.0):
            raise ValueError(f"gain must be in [0, 1], got {gain!r}")
        if not (np.isfinite(s_max) and s_max > 0):
            raise ValueError(f"s_max must be finite and > 0, got {s_max!r}")
        if not isinstance(folds, (bool, np.bool_)):
            raise ValueError(f"folds must be a bool, got {folds!r}")
        self.gain, self.s_max, self.folds = float(gain), float(s_max), bool(folds)
        self._plans = np.zeros((0, 1, 3))
        self._t, self._dt = 0, 0.01

    def plan(self, setup: Any, dt: float, steps: int, discs: np.ndarray | None = None) -> np.ndarray:
        """The plan ``(steps + 1, 3)`` (rad) of a task's setup (its path ``task`` and ``q_start``)
        and obstacles (``discs``, ``(2, 3)`` m; ``None``: none)."""
        from redundant_env.tasks.ceiling_dp import FOLD_GRID, dp_plan

        dk = None if discs is None else np.asarray(discs, float).tobytes()
        key = (setup.q_start.tobytes(), repr(setup.task), dt, steps, self.s_max, self.folds, dk)
        if key not in _PLANS:
            x = setup.task.desired(np.arange(steps + 1) * dt)[0]
            grid = FOLD_GRID if self.folds else 720
            with np.errstate(invalid="ignore"):
                _PLANS[key] = dp_plan(
                    x, setup.q_start, dt, grid=grid, s_max=self.s_max, folds=self.folds, discs=discs
                )[1]
        return _PLANS[key]

    def attach(self, env: Any, arms: slice) -> None:
        self._dt = float(env.dt)
        steps = int(env.max_episode_steps)
        eng = env.engine
        self._plans = np.stack(
            [
                self.plan(
                    env.setups[i], self._dt, steps,
                    eng.obstacle_rows[i].reshape(-1, 3) if eng.obstacles_on[i] else None,
                )
                for i in range(arms.start, arms.stop)
            ]
        )  # fmt: skip
        self._t = 0

    def reset(self, seed: int | None = None) -> None:
        self._t = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        if len(self._plans) != obs.shape[0]:
            raise ValueError(
                f"oracle-planner was attached to {len(self._plans)} arms, got {obs.shape[0]} observations"
            )
        last = self._plans.shape[1] - 1
        t, nxt = min(self._t, last), min(self._t + 1, last)
        self._t += 1
        q = np.arctan2(obs[:, OBS_V1.sin_q], obs[:, OBS_V1.cos_q]).astype(float)
        step = self._plans[:, nxt] - self._plans[:, t]  # the plan's own move, then its error
        miss = (self._plans[:, t] - q + np.pi) % (2 * np.pi) - np.pi
        s = np.sum(obs[:, OBS_V1.n].astype(float) * (step + self.gain * miss), axis=1) / self._dt
        return np.clip(s / self.s_max, -1.0, 1.0).reshape(-1, 1).astype(np.float32)


class MPPIPolicy(Policy):
    """Model-predictive path integral control (Williams et al. 2017) on the compiled engine.

    Every agent step, for each arm it drives: ``samples`` sequences of ``horizon`` actions,
    the current plan plus Gaussian noise (standard deviation ``sigma``, in action units,
    correlated from one step to the next by ``smoothing``; one sample is the plan itself), each
    rolled out from a copy of the arm's true state (``q``, ``q̇``, time, controller state) in a
    simulation of the true plant, path and controller (an :class:`~redundant_env.engine.Engine`
    of ``samples`` arms per arm, placed at :meth:`attach`). The plan becomes the average of the
    sequences weighted by ``exp((R − max R) / (λ ΔR))`` (``R`` the sequence's sum of the env's
    own rewards, the termination penalty included; ``ΔR`` the spread of the samples' ``R``: the
    temperature ``λ`` is relative to it); its first action is played and the plan shifts by a
    step. Privileged: it knows the path ahead and the plant. ``seed`` seeds its noise per
    episode.
    """

    name = "mppi"
    information = "privileged"

    def __init__(
        self,
        horizon: int = 20,
        samples: int = 32,
        sigma: float = 0.3,
        temperature: float = 0.1,
        smoothing: float = 0.0,
        seed: int = 0,
    ) -> None:
        for nm, v, lo in (("horizon", horizon, 1), ("samples", samples, 2)):
            if not (isinstance(v, (int, np.integer)) and v >= lo):
                raise ValueError(f"{nm} must be an int >= {lo}, got {v!r}")
        for nm, x in (("sigma", sigma), ("temperature", temperature)):
            if not (np.isfinite(x) and x > 0):
                raise ValueError(f"{nm} must be finite and > 0, got {x!r}")
        if not (np.isfinite(smoothing) and 0.0 <= smoothing < 1.0):
            raise ValueError(f"smoothing must be in [0, 1), got {smoothing!r}")
        self.horizon, self.samples, self.smoothing = int(horizon), int(samples), float(smoothing)
        self.sigma, self.temperature, self.seed = float(sigma), float(temperature), int(seed)
        self._env: Any = None
        self._arms = slice(0, 0)
        self._sim: Any = None
        self._plan = np.zeros((0, self.horizon))
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(self.seed if seed is None else seed)

    def attach(self, env: Any, arms: slice) -> None:
        """Place ``samples`` simulated copies of each of the ``arms`` of ``env``'s engine (its
        plant, path, controller, bounds and reward row)."""
        from redundant_env.engine import Engine
        from redundant_env.layout import CTRL

        e = env.engine
        idx = range(arms.start, arms.stop)
        k = self.samples
        if self._sim is None or self._sim.n != len(idx) * k or self._sim.n_sub != e.n_sub:
            self._sim = Engine(len(idx) * k, e.dt, e.n_sub, backend=e.backend)
        sim = self._sim
        for b, i in enumerate(idx):
            row = e.ctrl[i]
            for j in range(b * k, (b + 1) * k):
                sim.place(
                    j, e.q[i], e.qd[i], e.paths[i], e.plants[i], e.controllers[i],
                    float(row[CTRL.torque_factor]), float(row[CTRL.max_error]), e.reward[i].copy(),
                    servo=bool(row[CTRL.kn] > 0.0),
                )  # fmt: skip
        self._env, self._arms = env, arms
        self._plan = np.zeros((len(idx), self.horizon))
        self._s_max = float(env.config.max_self_motion_speed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        from redundant_env.layout import STEP, Status

        e, sim, k, h = self._env.engine, self._sim, self.samples, self.horizon
        a = self._arms
        b = a.stop - a.start
        if obs.shape[0] != b:
            raise ValueError(f"mppi was attached to {b} arms, got {obs.shape[0]} observations")
        noise = self._rng.normal(0.0, self.sigma, (b, k, h))
        c = self.smoothing  # first-order correlated in time, the same standard deviation
        for j in range(1, h if c > 0.0 else 0):
            noise[..., j] = c * noise[..., j - 1] + math.sqrt(1.0 - c * c) * noise[..., j]
        noise[:, 0] = 0.0  # the plan itself is a sample
        seq = np.clip(self._plan[:, None, :] + noise, -1.0, 1.0).reshape(b * k, h)
        sim.q[:], sim.qd[:] = np.repeat(e.q[a], k, 0), np.repeat(e.qd[a], k, 0)
        sim.t[:], sim.s[:] = np.repeat(e.t[a], k), np.repeat(e.s[a], k)
        sim.cstate[:] = np.repeat(e.cstate[a], k, 0)
        sim.status[:] = Status.OK
        ret = np.zeros(b * k)
        live = np.ones(b * k, bool)
        for j in range(h):
            out = sim.step(seq[:, j] * self._s_max, active=live)
            ret[live] += out[live, STEP.reward]
            live &= out[:, STEP.status] == Status.OK
            if not live.any():
                break
        r = ret.reshape(b, k)
        spread = r.max(axis=1, keepdims=True) - r.min(axis=1, keepdims=True)
        w = np.exp((r - r.max(axis=1, keepdims=True)) / (self.temperature * spread + 1e-12))
        w /= w.sum(axis=1, keepdims=True)
        plan = np.einsum("bk,bkh->bh", w, seq.reshape(b, k, h))
        act = plan[:, 0].copy()
        self._plan = np.concatenate([plan[:, 1:], plan[:, -1:]], axis=1)
        return act.reshape(-1, 1).astype(np.float32)
