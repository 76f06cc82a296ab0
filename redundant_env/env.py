"""`RedundantPuma-v0`: singularity avoidance with a redundant planar PUMA 560 arm.

## Description
The planar 3-DOF arm derived from the PUMA 560 (joints θ2, θ3, θ5; AKB 1986 parameters, motor
inertia on) tracks a circle in its vertical plane under computed-torque control with the
Jacobian pseudo-inverse (paper eqs. 6a–6c). The circle touches, from the inside, the image of an
interior singular configuration (the tool folded back on a straight arm), and the arm starts on
the resolved-rate path that leads into it. The agent owns the one degree of redundancy: it
commands the self-motion speed along the Jacobian's null space. Doing nothing (action 0) drives
the arm into the singular configuration, where the commanded torques blow up and the episode
terminates at `t ≈ 1 s`; a good policy keeps `h` away from 0 at little torque and without
disturbing the tracking. The analytic gradient policy `a = α h_max obs[19] / 8` with `α = 75`
runs the whole lap with min h at 29 % of `h_max`.

## Action Space
`Box(-1, 1, (1,), float32)`: the self-motion speed `s = a · max_self_motion_speed` (default
8 rad/s; the analytic policy with α = 75 peaks at 5.7 rad/s) along the unit null-space
direction `n(q)`. It is held for one agent step of `frame_skip · control_dt` = 10 ms (100 Hz);
the controller and the RK4 integrator run at 1 kHz inside the step. A null-space velocity servo
realises it without touching the commanded task acceleration. Actions outside [−1, 1] are
clipped; a non-finite or wrongly shaped action, or one that is not real numbers (complex,
object, boolean or string arrays), raises `ValueError`. `step()` or `render()` before `reset()`
raise Gymnasium's `ResetNeeded`.

## Observation Space
`Box(low, high, (21,), float32)` — bounds ±1 for sines, cosines and `n`, [0, 1] for
`h / h_max`, infinite elsewhere. Everything is computable on a real robot from joint encoders,
the robot's kinematic model and the desired path:

| index | observation | unit |
|---|---|---|
| 0–2 | sin θ2, sin θ3, sin θ5 | |
| 3–5 | cos θ2, cos θ3, cos θ5 | |
| 6–8 | joint velocities `q̇` | rad/s |
| 9–10 | tracking error `x_d − x` (x, z) | mm |
| 11–12 | tracking-error rate `ẋ_d − ẋ` | mm/s |
| 13–14 | sin, cos of the path angle `θ(t)` (the task phase) | |
| 15 | manipulability `h / h_max` (`h_max = 0.2131 m²`) | |
| 16–18 | unit null-space direction `n = (r1 × r2) / h` | |
| 19 | `(n · ∇h) / h_max` | 1/rad |
| 20 | null-space speed `nᵀ q̇` | rad/s |

With `obs_noise_q`, `obs_noise_qd` the joint measurements are corrupted by Gaussian noise before
the features are computed; the controller uses the true state.

## Rewards
Per agent step, from the 10 control steps inside it:

`r = w_h · min(min h / h_safe, 1) − w_e · RMS |e| / (1 mm) − w_τ · mean Σ_j (τ_j / τmax_j)² / 3`

minus `termination_penalty` (50) on a terminating step; `w_h`, `w_e`, `w_τ` are
`reward_manipulability`, `reward_error`, `reward_torque` (1 each) and `h_safe` is
`h_safe_fraction · h_max` (0.25 · h_max): manipulability counts up to a safe level, beyond which
torque effort and tracking error decide. The leaderboard's primary score is this return.

The spec's `reward_threshold` is **390** (of at most 400 for the 400-step lap): a lap completed
(a termination costs 50 and ends the sum) with min h above `h_safe` on nearly every step; the
gravity load alone costs about 6 through the torque term. The analytic gradient (392.6) and the
ANFIS (393.2) pass it on the default task, damped least squares (360.0) and no avoidance (30.4)
do not — and so does a constant drift (393.3), which is why v0 cannot rank good policies.

## Starting State
The task's start configuration `q_start` with `q̇ = J⁺ ẋ_d(0)`: on the path with zero error.
`task="default"` is deterministic. Two held-out suites draw a variant at each reset from the
env's seeded `np_random`: `task="random"` — a tangent point at polar angle U(−0.6, 0.6) rad,
radius U(0.06, 0.12) m, period U(3, 4) s, start phase U(π/3, 2π/3), either direction, offset
±U(0.005, 0.02) rad, gap U(0, 0.5) mm (every variant passes within 6 % of `h_max` of the
singular family; tested); `task="random-mismatch"` — the same circles and a perturbed plant
(each body's mass and inertia × U(0.9, 1.1), an unknown payload U(0, 1) kg) under the nominal
controller model.

## Episode End
* **Terminated** when the state is no longer physically meaningful: a commanded torque beyond
  `torque_limit_factor` (5) times its actuator limit, a tracking error beyond
  `max_tracking_error` (0.02 m), a non-finite state, or a joint outside its limits (with
  `joint_limits` on). `info["termination"]` names the reason.
* **Truncated** after `max_episode_steps = 400` steps (4 s, one lap of the default circle) by
  Gymnasium's `TimeLimit` (the vector env counts itself). With a longer `period`, pass a larger
  `max_episode_steps` to `gym.make`.

## Info
Raw per-step metrics, the ones the leaderboard aggregates: `tau_mean_abs` (3, N·m, applied),
`tau_cmd_peak` (3, N·m, commanded before saturation), `tau_norm_sq`, `saturated_steps`,
`e_mean_abs` (2, m), `e_sq_mean` (m²), `e_max` (m), `h_min` (m²), `control_steps`,
`self_motion` (rad/s), `t` (s), `termination` ("" or the reason). Means are over the step's
control steps; aggregated over an episode they equal what `simulate.summarize` reports for the
same run (tested). `env.unwrapped` also exposes `state` (true `q, q̇`), `controller`, `plant`
and `setup` (the episode's task: circle, `q0`, `x0`, start).

## Rendering
`render_mode="rgb_array"` returns `uint8` frames of 480 × 480 px drawn with Pillow (about 1,000
frames/s: `python benchmarks/render_speed.py`): the arm, the desired circle, the current target,
the singular point `x0` and a gauge of `h / h_max` (red below 10 %). `metadata["render_fps"]` is
the agent rate, `round(1 / (frame_skip · control_dt))` = 100, so a video of one frame per step
plays in real time. `render_mode="human"` shows the frames in a matplotlib window; without a
display it warns once and draws nowhere. To record a video (`pip install "redundant-puma[video]"`
for moviepy):

```python
import gymnasium as gym
import redundant_env
from gymnasium.wrappers import RecordVideo

env = RecordVideo(gym.make("RedundantPuma-v0", render_mode="rgb_array"), "videos")
obs, _ = env.reset(seed=0)
done = False
while not done:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    done = terminated or truncated
env.close()  # videos/rl-video-episode-0.mp4: 4 s, one frame per 10 ms step
```
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _kernels as K
from ._batch import OBS_SIZE, ArmBatch
from .config import EnvConfig, arguments_markdown
from .kinematics import as_real_array, max_manipulability
from .params import PumaParams
from .task import TaskConfig, TaskSetup, make_task

__all__ = ["H_MAX", "TERMINATION_REASONS", "RedundantPumaEnv", "RedundantPumaVectorEnv"]

#: Workspace maximum of h for the PUMA geometry, m² (observation scale).
H_MAX: float = max_manipulability()[0]

TERMINATION_REASONS = {
    K.STATUS_OK: "",
    K.STATUS_TORQUE: "torque",
    K.STATUS_TRACKING: "tracking",
    K.STATUS_NONFINITE: "non-finite",
    K.STATUS_JOINT_LIMIT: "joint limit",
}

_REASON_TABLE = np.array([TERMINATION_REASONS[k] for k in range(5)], dtype=object)

# observation scaling: SI features -> the documented units
_OBS_SCALE = np.ones(OBS_SIZE)
_OBS_SCALE[9:13] = 1e3
_OBS_SCALE[15] = 1.0 / H_MAX
_OBS_SCALE[19] = 1.0 / H_MAX

# observation bounds: exact where the feature is bounded (sin, cos, n, h / h_max), else infinite
_OBS_HIGH = np.full(OBS_SIZE, np.inf, dtype=np.float32)
_OBS_HIGH[[0, 1, 2, 3, 4, 5, 13, 14, 15, 16, 17, 18]] = 1.0
_OBS_LOW = -_OBS_HIGH
_OBS_LOW[15] = 0.0


def _obs_space() -> spaces.Box:
    return spaces.Box(_OBS_LOW, _OBS_HIGH, dtype=np.float32)


def _sample_random(
    rng: np.random.Generator, cfg: EnvConfig, model: PumaParams, mismatch: bool
) -> tuple[TaskConfig, PumaParams]:
    """A held-out variant: another circle near the singular family (and a perturbed plant).

    Tangent point at polar angle U(-0.6, 0.6) rad; radius U(0.06, 0.12) m; period U(3, 4) s
    (one lap fits the 400-step episode); start phase U(π/3, 2π/3); either direction; offset
    ±U(0.005, 0.02) rad; gap U(0, 0.5) mm (h at the tangent point below 6 % of h_max). With
    ``mismatch``, the plant's body masses and inertias are scaled by U(0.9, 1.1) and it carries
    an unknown payload U(0, 1) kg; the controller keeps the nominal model either way.
    """
    u = rng.uniform
    period = u(3.0, 4.0)
    omega = 2 * math.pi / period
    tc = TaskConfig(
        radius=u(0.06, 0.12),
        period=period,
        t_tangent=u(math.pi / 3, 2 * math.pi / 3) / omega,
        direction=1 if rng.random() < 0.5 else -1,
        offset=(1 if rng.random() < 0.5 else -1) * u(0.005, 0.02),
        q1_singular=-u(-0.6, 0.6),
        gap=u(0.0, 0.0005),
        dt=cfg.control_dt,
        duration=period,
    )
    if not mismatch:
        return tc, cfg.plant(model)
    f = u(0.9, 1.1, size=3)
    plant = cfg.plant(
        replace(
            model,
            masses=tuple(np.array(model.masses) * f),
            inertias=tuple(np.array(model.inertias) * f),
            payload=model.payload + u(0.0, 1.0),
        )
    )
    return tc, plant


class _Core:
    """What the single and the vector env share: options, model, controller, episode set-up."""

    def __init__(self, cfg: EnvConfig, n: int) -> None:
        self.cfg = cfg
        self.model = cfg.model()
        self.plant = cfg.plant(self.model)
        self.controller = cfg.make_controller(self.model)
        self.batch = ArmBatch(n, cfg.backend)
        self.s_max = cfg.max_self_motion_speed
        self.default_setup: TaskSetup | None = None
        if cfg.task == "default":
            self.default_setup = make_task(cfg.task_config(), self.model)
            self._check_limits(self.default_setup, self.plant)

    @staticmethod
    def _check_limits(setup: TaskSetup, plant: PumaParams) -> None:
        if plant.joint_limits is None:
            return
        lims = np.array(plant.joint_limits)
        q = setup.q_start
        if np.any((q < lims[:, 0]) | (q > lims[:, 1])):
            raise ValueError(
                f"joint_limits: the task's start q = {np.round(q, 3).tolist()} rad lies outside "
                f"{np.round(lims, 3).tolist()}; the interior singular family needs |θ5| ≈ 177°, "
                "beyond the real PUMA's ±100° (the paper ignores joint limits)"
            )

    def place(self, i: int, rng: np.random.Generator) -> TaskSetup:
        """Start episode of arm ``i`` (samples the task in random mode)."""
        if self.default_setup is not None:
            setup, plant = self.default_setup, self.plant
        else:
            tc, plant = _sample_random(rng, self.cfg, self.model, self.cfg.task == "random-mismatch")
            setup = make_task(tc, self.model)
            self._check_limits(setup, plant)
        self.batch.set_arm(
            i,
            setup.q_start,
            setup.qd_start,
            setup.task,
            plant,
            self.controller,
            self.cfg.torque_limit_factor,
            self.cfg.max_tracking_error,
        )
        return setup

    def observations(self, rngs: list[np.random.Generator] | None) -> np.ndarray:
        b = self.batch
        nq, nqd = self.cfg.obs_noise_q, self.cfg.obs_noise_qd
        if rngs is not None and (nq > 0.0 or nqd > 0.0):
            noise = np.stack(
                [
                    np.concatenate(
                        [
                            r.normal(0.0, nq, 3) if nq > 0 else np.zeros(3),
                            r.normal(0.0, nqd, 3) if nqd > 0 else np.zeros(3),
                        ]
                    )
                    for r in rngs
                ]
            )
            feats = b.observe(b.q + noise[:, :3], b.qd + noise[:, 3:])
        else:
            feats = b.observe()
        return (feats * _OBS_SCALE).astype(np.float32)

    def reward(self, m: Any, terminated: Any) -> Any:
        """The documented reward from metric values ``m`` (a row or the ``(K, 14)`` array
        transposed: ``m[k]`` is metric ``k``); plain arithmetic, so floats and arrays both work."""
        c = self.cfg
        n = m[13] + (m[13] == 0)  # control steps run (1 if none, to keep the means finite)
        rms_mm = (m[10] / n) ** 0.5 * 1e3
        return (
            c.reward_manipulability * np.minimum(m[12] / (c.h_safe_fraction * H_MAX), 1.0)
            - c.reward_error * rms_mm
            - c.reward_torque * m[3] / n
            - c.termination_penalty * terminated
        )

    def render(self, renderer, human: bool, fps: int, x_singular: np.ndarray):
        """Draw arm 0 (creating the renderer on first use); returns ``(renderer, frame)``."""
        from .render import ArmRenderer

        if renderer is None:
            renderer = ArmRenderer(human=human, fps=fps)
        b = self.batch
        return renderer, renderer.draw(b.q[0], b.t[0], b.tasks[0], x_singular, self.model, H_MAX)

    def infos(self) -> dict[str, np.ndarray]:
        b = self.batch
        m = b.metrics
        n = np.maximum(m[:, 13], 1.0)
        return {
            "tau_mean_abs": m[:, 0:3] / n[:, None],
            "tau_cmd_peak": m[:, 4:7].copy(),
            "tau_norm_sq": m[:, 3] / n,
            "saturated_steps": m[:, 7].astype(np.int64),
            "e_mean_abs": m[:, 8:10] / n[:, None],
            "e_sq_mean": m[:, 10] / n,
            "e_max": m[:, 11].copy(),
            "h_min": m[:, 12].copy(),
            "control_steps": m[:, 13].astype(np.int64),
            "self_motion": b.s.copy(),
            "t": b.t.copy(),
            "termination": _REASON_TABLE[b.status],
        }


def _scalar_action(action: Any) -> float:
    """The single env's action as a float in [-1, 1]; ``ValueError`` if malformed."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        a = float(action[0])
        if not math.isfinite(a):
            raise ValueError(f"action must be finite, got {action!r}")
    else:
        arr = as_real_array(action, "action")  # real numbers (not complex or objects), finite
        if arr.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        a = float(arr[0])
    return -1.0 if a < -1.0 else (1.0 if a > 1.0 else a)


def _vector_actions(actions: Any, n: int) -> np.ndarray:
    """The vector env's actions as ``(n,)`` floats in [-1, 1]; ``ValueError`` if malformed."""
    a = as_real_array(actions, "actions", (n, 1))  # real numbers (not complex or objects), finite
    if a.shape != (n, 1):
        raise ValueError(f"actions must have shape ({n}, 1), got shape {a.shape}")
    return np.clip(a[:, 0], -1.0, 1.0)


class RedundantPumaEnv(gym.Env[np.ndarray, np.ndarray]):
    __doc__ = (
        f"{__doc__}\n## Arguments\nKeyword arguments of `gym.make` / `gym.make_vec` and the "
        "constructors (generated from the validation in `redundant_env.config`; a value out of "
        f"range raises `ValueError` naming the argument):\n\n{arguments_markdown()}\n\n"
        "## Version History\n"
        "* v0: the paper's task (a circle touching the image of an interior singular configuration).\n"
        "  Dynamics, reward, spaces and tasks unchanged since redundant-puma 0.1.0. In 0.2.0: frames\n"
        "  drawn with Pillow and `render_fps` equal to the agent rate (was 25); actions of complex or\n"
        "  object dtype raise `ValueError` (were a `TypeError` or silently truncated).\n"
    )

    #: ``render_fps`` is the agent rate, ``round(1 / (frame_skip · control_dt))`` (100 by default),
    #: set per instance so that a video of one frame per step plays in real time.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.config = EnvConfig.from_kwargs(**kwargs)
        self._core = _Core(self.config, 1)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.observation_space = _obs_space()
        self.dt = self.config.agent_dt
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.setup: TaskSetup | None = None
        self._active = np.ones(1, dtype=bool)
        self._renderer = None

    # --------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.setup = self._core.place(0, self.np_random)
        obs = self._core.observations([self.np_random])[0]
        if self.render_mode == "human":
            self.render()
        return obs, {"t": 0.0, "termination": ""}

    def step(self, action: Any):
        if self.setup is None:
            raise ResetNeeded("call reset() before step()")
        core = self._core
        b = core.batch
        b.s[0] = _scalar_action(action) * core.s_max
        b.advance(self.config.frame_skip, self.config.control_dt, self._active)
        code = int(b.status[0])
        terminated = code != K.STATUS_OK
        obs = core.observations([self.np_random])[0]
        m = b.metrics[0].tolist()
        reward = float(core.reward(m, terminated))
        n = m[13] + (m[13] == 0)
        info = {
            "tau_mean_abs": np.array(m[0:3]) / n,
            "tau_cmd_peak": np.array(m[4:7]),
            "tau_norm_sq": m[3] / n,
            "saturated_steps": int(m[7]),
            "e_mean_abs": np.array(m[8:10]) / n,
            "e_sq_mean": m[10] / n,
            "e_max": m[11],
            "h_min": m[12],
            "control_steps": int(m[13]),
            "self_motion": float(b.s[0]),
            "t": float(b.t[0]),
            "termination": TERMINATION_REASONS[code],
        }
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.setup is None:
            raise ResetNeeded("call reset() before render(): there is no episode to draw yet")
        self._renderer, frame = self._core.render(
            self._renderer, self.render_mode == "human", self.metadata["render_fps"], self.setup.x_singular
        )
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --------------------------------------------------------------------- extras
    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the true joint state ``(q, q̇)`` (rad, rad/s)."""
        b = self._core.batch
        return b.q[0].copy(), b.qd[0].copy()

    @property
    def controller(self):
        """The :class:`~redundant_env.control.ComputedTorqueController` (its ``model`` included)."""
        return self._core.controller

    @property
    def plant(self) -> PumaParams:
        """The simulated robot of the current episode."""
        p = self._core.batch.plants[0]
        return self._core.plant if p is None else p


class RedundantPumaVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`RedundantPumaEnv` stepped together in one kernel call.

    Autoreset follows Gymnasium's ``NEXT_STEP`` mode (as ``CartPoleVectorEnv``): the step after a
    sub-env ends returns its reset observation with reward 0 and both flags False. Sub-env ``i``
    draws from its own generator (seeded ``seed + i``), so it reproduces a single env seeded the
    same way step for step. Info values are arrays over the sub-envs, each with a ``_key`` mask
    (False where the sub-env was reset in this step).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int = 400, render_mode: str | None = None, **kwargs: Any
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or not 1 <= num_envs <= 1_000_000
        ):
            raise ValueError(f"num_envs must be an int in [1, 1e6], got {num_envs!r}")
        if (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.config = EnvConfig.from_kwargs(**kwargs)
        self._core = _Core(self.config, self.num_envs)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = _obs_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.dt = self.config.agent_dt
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self._rngs: list[np.random.Generator] | None = None
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.prev_done = np.zeros(self.num_envs, dtype=bool)
        self._setups: list[TaskSetup | None] = [None] * self.num_envs
        self._renderer = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        from gymnasium.utils import seeding

        if seed is None:
            if self._rngs is None:
                self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        else:
            seeds = (
                [seed + i for i in range(self.num_envs)]
                if isinstance(seed, (int, np.integer))
                else list(seed)
            )
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or {self.num_envs} ints, got {len(seeds)}")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        self._np_random = self._rngs[0]
        for i in range(self.num_envs):
            self._setups[i] = self._core.place(i, self._rngs[i])
        self.steps[:] = 0
        self.prev_done[:] = False
        obs = self._core.observations(self._rngs)
        return obs, {"t": np.zeros(self.num_envs), "_t": np.ones(self.num_envs, dtype=bool)}

    def step(self, actions: Any):
        if self._rngs is None:
            raise ResetNeeded("call reset() before step()")
        core = self._core
        b = core.batch
        b.s[:] = _vector_actions(actions, self.num_envs) * core.s_max
        done_before = self.prev_done.copy()
        for i in np.flatnonzero(done_before).tolist():
            self._setups[i] = core.place(i, self._rngs[i])
        run = ~done_before
        b.status[done_before] = K.STATUS_OK
        b.metrics[done_before] = 0.0
        b.advance(self.config.frame_skip, self.config.control_dt, run)
        status = b.status.copy()
        obs = core.observations(self._rngs)
        terminated = status != K.STATUS_OK
        rewards = core.reward(b.metrics.T, terminated)
        self.steps[run] += 1
        self.steps[done_before] = 0
        truncated = self.steps >= self.max_episode_steps  # as TimeLimit: may coincide with terminated
        rewards[done_before] = 0.0
        terminated[done_before] = False
        truncated[done_before] = False
        self.prev_done = terminated | truncated
        info: dict[str, Any] = {}
        for k, v in core.infos().items():
            info[k] = v
            info[f"_{k}"] = run.copy()
        return obs, rewards, terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        s = self._setups[0]
        if s is None:
            raise ResetNeeded("call reset() before render(): there is no episode to draw yet")
        self._renderer, frame = self._core.render(
            self._renderer, False, self.metadata["render_fps"], s.x_singular
        )
        return frame

    def close(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
