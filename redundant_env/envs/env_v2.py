"""`RedundantPuma-v2`: redundancy resolution where the elbow branch is a decision, under real sensing.

## Description
The arm, controller, action and score of `RedundantPuma-v1`, on tasks where holding the best
configuration near you is not enough (`redundant_env.tasks.suite_v2`). The arm's
configurations for a tool point form two elbow branches, mirror images of each other, that meet
where the elbow is straight (the fold); v1's start meets the interior singular configuration,
which has the elbow straight, so the escape from it already chooses the branch the arm goes on
with. On v1 the two branches are about equally good and the choice does not matter. v2 turns each
task about the shoulder so that the start's shoulder angle is `θ2 = σ u` (`σ` the start's elbow
side, `u` the placement, `±U(2.2, 2.8)` rad): on about half of the tasks the start branch's best
configurations lie toward the shoulder's limit (`θ2 = ±π`) and its mirror image away from it, and
passing the fold pays (the two-branch DP ceiling exceeds the start-branch one by up to 30 %); on
the others the start branch is the better one, and passing the fold only costs. A fifth family,
`drift`, carries a loop along a flat ellipse once per episode, sweeping about ±0.5 rad of polar
angle, so that which branch is better can change during the episode. The task table records,
task by task, whether and when the ceiling's plan passes the fold (`redundant_env.tasks.ceiling_table`).

## Action Space
As v1: `Box(-1, 1, (1,), float32)`, the self-motion speed `s = a · max_self_motion_speed`
(8 rad/s) along the unit null-space direction `n(q)`, held for 10 ms.

## Observation Space
`Box(low, high, (42,), float32)`: v1's 24 fields at the same indices and in the same units, then
the path preview: the desired tool point 0.1, 0.2, … 0.5 s ahead, in metres from the shoulder,
so that a feedback policy can plan ahead as the privileged rows do; then the obstacles (the
variant below; without it they read 0.3, 0 and zeros): the links' clearance `c` from the nearest
disc, `n · ∇c` (what a unit of self-motion gains in clearance, the quantity a null-space
obstacle-avoidance law of Maciejewski & Klein (1985) acts on) and the discs themselves, so that
a policy can see an obstacle before its gradient reaches it. The fields are named in
`redundant_env.layout.OBS_V2`:

{observation_table}

**Real sensing, by default.** Everything in the observation is computed from what encoders
report, not from the exact state (`redundant_env.robot.sensors`): joint angles quantised to 2¹⁶
counts per turn (9.6e-5 rad), velocities as the counts' differences over each 1 ms control step
through a first-order 50 Hz low-pass filter (about 0.015 rad/s of noise and 3 ms of lag), and the
measurement taken 2 control steps (2 ms) before the agent step ends, its path features at that
instant. The levels, and why: a joint resolution of the order of an industrial arm's; the filter
that brings the differenced counts' noise to the level at which v1's agents, trained on exact
velocities, lost half their return; one servo cycle of transport and one of computation. The
tracking controller itself runs on the exact state: it stands for the robot's own joint servo.
`encoder_counts`, `velocity_cutoff_hz` and `sensor_latency` set them (`inf`, `inf`, 0: the exact
state of v1).

## Rewards
As v1 (`RedundantPuma-v1`'s five terms and weights), computed from the true state, plus a
sixth that is zero without obstacles: `−reward_clearance · mean (max(0, 1 − c / clearance_margin))²`
(`info["reward_clearance"]`; weight 1, margin 5 cm): a barrier that starts 5 cm from a disc and
reaches 1 at contact, the clearance counterpart of v1's joint-limit barrier, so that a plan is
paid for keeping its distance and not only for avoiding contact.

## Obstacle variant
`obstacles=True`: one or two static discs in the arm's plane per task
(`redundant_env.tasks.obstacles`), each placed against the configuration the start branch
would hold at a drawn time in [2, 11] s (holding the start branch's static maximum would hit
it), at least 1.5 cm from the tool's path and clear of the start. The links are capsules of
2 cm radius about the segments shoulder–elbow, elbow–wrist and wrist–tool. Only tasks whose
placement admits a collision-free plan (checked by the DP over collision-free configurations
of both branches) are in the table built once
(`python -m redundant_env.tasks.obstacles`): the first 60 test and 32 train tasks of the
suite, in seed order, that found one; a reset draws among them (`task_seed` must be one of
them).

## Starting State
As v1, on the v2 task of a seed of the split (`split="train"`: seeds {train}; `"test"`: {test},
`redundant_env.tasks.suite_v2.SPLITS`), from the table built once
(`python -m redundant_env.tasks.suite_table --build --suite v2`); the sensors start settled (the
counts of `q_start`, the filter at `q̇_start`). `perturbed=True` as on v1.

## Episode End
As v1: terminated on a torque or tracking-error bound, a non-finite state or a joint leaving its
range (`info["termination"]`); in the obstacle variant also on contact (`"contact"`: a link's
clearance at or below 0 at the start of a control step); truncated after 1,200 steps (12 s).

## Info
As v1, plus `clearance` (the mean clearance barrier of the step) and `reward_clearance`.
"""

from __future__ import annotations

from ..layout import OBS_V2
from ..tasks.suite_v2 import SPLITS
from .env import RedundantPumaEnv
from .env_v1 import suite_docstring
from .spec import V2
from .vector_env import RedundantPumaVectorEnv

__all__ = ["RedundantPumaV2Env", "RedundantPumaV2VectorEnv"]

_VERSIONS = (
    "## Version History\n"
    "* v2 (redundant-puma 0.8.0): tasks placed so that the elbow branch is a decision, the `drift`\n"
    "  family, the path preview, real sensing by default, the obstacle variant.\n"
    "* v1: the benchmark suite (see `RedundantPuma-v1`).\n"
    "* v0: the paper's task (see `RedundantPuma-v0`).\n"
)


class RedundantPumaV2Env(RedundantPumaEnv):
    __doc__ = suite_docstring(__doc__ or "", OBS_V2, SPLITS, 2, _VERSIONS)
    SPEC = V2


class RedundantPumaV2VectorEnv(RedundantPumaVectorEnv):
    """``num_envs`` arms of :class:`RedundantPumaV2Env` in one kernel call (``NEXT_STEP``
    autoreset, as the v1 vector env; ``max_episode_steps`` 1200)."""

    SPEC = V2
