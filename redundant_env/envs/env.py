"""`RedundantPuma-v0`: singularity avoidance with a redundant planar PUMA 560 arm.

## Description
The planar 3-DOF arm derived from the PUMA 560 (joints θ2, θ3, θ5; AKB 1986 parameters, motor
inertia on) tracks a circle in its vertical plane under computed-torque control with the
Jacobian pseudo-inverse (paper eqs. 6a–6c; `controller` picks another tracking law). The circle
touches, from the inside, the image of an interior singular configuration (the tool folded back
on a straight arm), and the arm starts on the resolved-rate path that leads into it. The agent
owns the one degree of redundancy: it commands the self-motion speed along the Jacobian's null
space. Doing nothing (action 0) drives the arm into the singular configuration, where the
commanded torques blow up and the episode terminates at `t ≈ 1 s`; a good policy keeps `h` away
from 0 at little torque and without disturbing the tracking. The analytic gradient policy
`a = α h_max obs[OBS.n_grad_h] / 8` with `α = 75` runs the whole lap with min h at 29 % of
`h_max`.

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
`h / h_max` (`h_max = {h_max:.4f} m²`), infinite elsewhere. Everything is computable on a real
robot from joint encoders, the robot's kinematic model and the desired path. The fields are
named in `redundant_env.layout.OBS` (light: no Gymnasium, no numba), so a policy reads
`obs[..., OBS.h]` rather than an index:

{observation_table}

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
`self_motion` (rad/s), `t` (s), the reward's weighted terms as Reacher-v5 reports them
(`reward_manipulability`, `reward_error`, `reward_torque`, `reward_termination`, and v1's
`reward_dynamic_torque`, `reward_self_motion`, `reward_joint_limits`, 0 on v0 by default: each
its weight times its term with the sign it adds with; the reward is their sum), `termination`
("" or the reason), `is_success` (the episode is
a success so far: not terminated; at its last step, the leaderboard's success, which SB3 logs as
the success rate); under `controller="adaptive"`
also `theta_hat` (11, the estimate of the base parameters of `redundant_env.control.adaptive`, reset to
the nominal model at each reset and reported by `reset` too), under `controller="pid"`
`error_integral` (2, m·s). Means are over the step's control steps; aggregated over an episode
they equal what `simulate.summarize` reports for the same run (tested). `env.unwrapped` also
exposes `state` (true `q, q̇`), `controller`, `plant`, `setup` (the episode's task: circle,
`q0`, `x0`, start), `episode_totals` (the engine's sums over the episode,
`redundant_env.layout.METRICS`, which the leaderboard scores) and `last_step` (the engine's
result row, `redundant_env.layout.STEP`, with the last control step's signed torques, tool
point and target); `set_state(q, qd)` sets the true joint state, as MuJoCo envs' does. The env
pickles and deep-copies (`copy.deepcopy(env)`): the copy continues bit for bit as the original
would, for planners and rollouts from a saved state.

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

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from ..engine import Engine
from ..layout import H_MAX, OBS, REASONS, STEP
from ..robot.kinematics import as_joint_array
from ..robot.params import PumaParams
from ..tasks.circle import TaskSetup
from .config import EnvConfig, arguments_markdown
from .episode import CopyableEnv, EpisodeCore, info, info_plan, obs_space, scalar_action
from .spec import V0, EnvSpec
from .vector_env import RedundantPumaVectorEnv

__all__ = ["H_MAX", "TERMINATION_REASONS", "RedundantPumaEnv", "RedundantPumaVectorEnv"]

#: ``info["termination"]`` of each engine status (:class:`redundant_env.layout.Status`).
TERMINATION_REASONS = REASONS


class RedundantPumaEnv(CopyableEnv, gym.Env[np.ndarray, np.ndarray]):
    __doc__ = (
        f"{__doc__.replace('{observation_table}', OBS.markdown()).replace('{h_max:.4f}', f'{H_MAX:.4f}')}"
        "\n## Arguments\nKeyword arguments of `gym.make` / `gym.make_vec` and the "
        "constructors (generated from the validation in `redundant_env.envs.config`; a value out of "
        f"range raises `ValueError` naming the argument):\n\n{arguments_markdown()}\n\n"
        "## Version History\n"
        "* v0: the paper's task (a circle touching the image of an interior singular configuration).\n"
        "  Dynamics, reward, spaces and tasks unchanged since redundant-puma 0.1.0. In 0.2.0: frames\n"
        "  drawn with Pillow and `render_fps` equal to the agent rate (was 25); actions of complex or\n"
        "  object dtype raise `ValueError` (were a `TypeError` or silently truncated).\n"
        "  In 0.3.0: computed by the engine (`redundant_env.engine`); dynamics, reward, observation and\n"
        "  info unchanged (every leaderboard equal at its printed precision); `unwrapped.episode_totals`\n"
        "  and `unwrapped.last_step` added.\n"
        "  In 0.4.0: unchanged (the engine's new v1 score terms are zero here); `RedundantPuma-v1`\n"
        "  registered beside it, so Gymnasium's `make` warns that v0 is out of date.\n"
        "  In 0.5.0: `controller` gains `'pid'` and `'adaptive'` (options `ki`, `integral_limit`,\n"
        "  `adaptive_lambda`, `adaptive_kd`, `adaptation_gain`, `payload_bound`; `info` keys\n"
        "  `error_integral`, `theta_hat`); with the default `'pinv'` nothing changed.\n"
    )

    #: ``render_fps`` is the agent rate, ``round(1 / (frame_skip · control_dt))`` (100 by default),
    #: set per instance so that a video of one frame per step plays in real time.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}
    #: The env version whose options, task and score this class runs (:mod:`~redundant_env.envs.spec`).
    SPEC: EnvSpec = V0

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.config = EnvConfig.from_kwargs(self.SPEC.version, **kwargs)
        self._core = EpisodeCore(self.config, 1)
        self._info_plan = info_plan(self.SPEC.info_fields)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.observation_space = obs_space(self._core.obs_layout)
        self.dt = self.config.agent_dt
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.setup: TaskSetup | None = None
        self._speed = np.zeros(1)
        self._renderer = None

    # --------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        task_seed = self._core.reset_options(options)  # checked before anything changes
        super().reset(seed=seed)
        self.setup = self._core.place(0, self.np_random, task_seed)  # type: ignore[arg-type]
        core = self._core
        obs = core.engine.observe(core.noise([self.np_random]))[0, : core.n_obs].astype(np.float32)
        if self.render_mode == "human":
            self.render()
        info_: dict[str, Any] = {"t": 0.0, "termination": ""}
        core.reset_info(info_, 0)
        core.controller_state(info_, 0)
        return obs, info_

    def step(self, action: Any):
        if self.setup is None:
            raise ResetNeeded("call reset() before step()")
        core = self._core
        self._speed[0] = scalar_action(action) * core.s_max
        out = core.engine.step(self._speed, None, core.noise([self.np_random]))[0]  # a fresh array per step
        row = out.tolist()
        terminated = row[STEP.status] != 0.0
        obs = core.engine.obs[0, : core.n_obs].astype(np.float32)
        reward = row[STEP.reward]
        info_ = info(row, self._info_plan, out)
        info_["is_success"] = core.arm_success(0, terminated)
        core.controller_state(info_, 0)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info_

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
        e = self._core.engine
        return e.q[0].copy(), e.qd[0].copy()

    def set_state(self, q: Any, qd: Any) -> None:
        """Set the true joint state ``(q, q̇)`` (rad, rad/s, shape ``(3,)``, finite) of the current
        episode, as MuJoCo envs' ``set_state`` does; time, totals and the controller's state are
        kept. The next :meth:`step` starts from it and :meth:`render` draws it. ``ValueError``
        for a malformed state, :class:`~gymnasium.error.ResetNeeded` before :meth:`reset`."""
        if self.setup is None:
            raise ResetNeeded("call reset() before set_state()")
        q_, qd_ = as_joint_array(q, "q"), as_joint_array(qd, "qd")
        if q_.shape != (3,) or qd_.shape != (3,):
            raise ValueError(f"q and qd must have shape (3,), got {q_.shape} and {qd_.shape}")
        e = self._core.engine
        e.q[0], e.qd[0] = q_, qd_

    @property
    def last_step(self) -> np.ndarray:
        """A copy of the engine's result row of the last step (:data:`redundant_env.layout.STEP`:
        the means, the reward, and the last control step's signed torques, tool point and h)."""
        return self._core.engine.out[0].copy()

    @property
    def engine(self) -> Engine:
        """The simulation engine of the env's arms (:class:`redundant_env.engine.Engine`): for
        tools that read its rows or step it with an engine-side law (``benchmarks/``). Writing
        its state changes the episode; :meth:`reset` places the arms afresh."""
        return self._core.engine

    @property
    def episode_totals(self) -> np.ndarray:
        """A copy of the engine's totals of the episode so far (:data:`redundant_env.layout.METRICS`,
        sums over every control step; :func:`redundant_env.engine.episode_scores` makes scores)."""
        return self._core.engine.totals[0].copy()

    @property
    def controller(self):
        """The torque law (:class:`~redundant_env.control.computed_torque.ComputedTorqueController` or
        :class:`~redundant_env.control.adaptive.AdaptiveController`, its nominal ``model`` included)."""
        return self._core.controller

    @property
    def plant(self) -> PumaParams:
        """The simulated robot of the current episode."""
        p = self._core.engine.plants[0]
        return self._core.plant if p is None else p
