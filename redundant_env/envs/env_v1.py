"""`RedundantPuma-v1`: a redundancy-resolution benchmark where the policy's feedback decides.

## Description
The arm, controller and action of `RedundantPuma-v0`, on a suite of tasks
(`redundant_env.tasks.suite`) built so that a state-blind policy cannot do well. Each episode draws a
closed path of one of four families (circle, ellipse, figure-eight, a 3-harmonic Fourier curve)
that crosses the image of the interior singular family (the circle `ρ ≈ 0.809 m` around the
shoulder) at two or more points per lap, outward and inward, over 12 s (two to three laps).
The start is traced back so that without self-motion the arm meets the singular configuration
at the first crossing (`t ≈ 0.6–1.4 s`), as on v0. The joints have ranges
(`redundant_env.tasks.suite.JOINT_LIMITS`: θ2 ±π, θ3 [−45°, 225°], θ5 a wrist cable of 1¼ turns
[−45°, 405°]); leaving one ends the episode. A steady drift must be fast enough to clear the
first crossing and slow enough to stay within the wrist's range for 12 s, and it cannot follow
the arm's condition as feedback does; the score keeps separating policies once the arm is safe
(every term below is continuous, none saturates).

## Action Space
As v0: `Box(-1, 1, (1,), float32)`, the self-motion speed `s = a · max_self_motion_speed`
(8 rad/s) along the unit null-space direction `n(q)`, held for 10 ms.

## Observation Space
`Box(low, high, (24,), float32)`: v0's 21 fields at the same indices and in the same units, so
a policy written for v0 (reading `OBS` fields by name) runs unchanged, then each joint's
position in its range. The fields are named in `redundant_env.layout.OBS_V1`:

{observation_table}

## Rewards
Per agent step, from the 10 control steps inside it (`w_*` are the `reward_*` arguments, 1
each by default):

`r = w_h · min h / h_max − w_e · RMS |e| / (1 mm) − w_dyn · mean Σ_j ((τ_j − g_j(q)) / τmax_j)² / 3
− w_s · (s / s_max)² − w_lim · mean_j b(u_j)`

minus `termination_penalty` (50) on a terminating step. Each term, and why:

* **distance from the singular configurations**, `min h / h_max` ∈ [0, 1]: linear in Yoshikawa's
  measure (the quantity the paper's method climbs), with no safe level above which it stops
  counting (v0's `h_safe`): a better-conditioned arm always scores more.
* **tracking error**, RMS over the step in mm: as v0. Small (micrometres) under the nominal
  model, large near a singularity and under the perturbed plant.
* **torque beyond what the task needs**, the applied torque minus the plant's gravity load
  `g(q)` (what holding the arm still costs), normalised by the actuator limits: the dynamic
  torque of the path and of the self-motion. Gravity compensation is not charged: the load of
  holding a configuration is the task's, not the self-motion's.
* **the self-motion's own effort**, `(s / s_max)²`: the squared commanded null-space speed as a
  fraction of the largest; a drift that never stops pays it all episode, a policy that settles
  pays little.
* **nearness to the joint limits**, `b(u) = (max(0, |u| − m) / (1 − m))²` with `u` the joint's
  position in its range (`q_range`) and `m = limit_margin` (0.5): zero in the middle half of each
  range, 1 at a limit.

A termination costs the penalty and every later step's reward. The leaderboard's primary score
is the return over the 1,200 steps; it reports each term's mean per step beside it, and none of
them is the same for every classical row (`leaderboards/RedundantPuma-v1.md`).

## Starting State
The task's start `q_start` with `q̇ = J⁺ ẋ_d(0)`: on the path with zero error. At each reset the
task is that of a seed of the split (`split="train"`: seeds {train}; `"test"`: {test},
`redundant_env.tasks.suite.SPLITS`), drawn from the env's `np_random`, or the seed given as
`reset(options={"task_seed": k})` (vector env: `options={"task_seeds": [...]}`);
`info["task_seed"]` reports it. With `perturbed=True` the plant's masses and inertias are ×
U(0.9, 1.1) and it carries an unknown payload U(0, 1) kg, drawn from the same seed. The
controller's model stays nominal; `controller="adaptive"` or `"pid"` track the perturbed plant
to what the nominal one gets (`docs/control-laws.md`).

## Episode End
* **Terminated** as on v0 — a commanded torque beyond `torque_limit_factor` (5) times its limit,
  a tracking error beyond `max_tracking_error` (0.02 m), a non-finite state — and when a joint
  leaves its range. `info["termination"]` names the reason (`"joint limit"`).
* **Truncated** after `max_episode_steps = 1200` steps (12 s).

## Info
v0's keys (with `theta_hat` or `error_integral` under those controllers), and the means over
the step of the score's terms: `tau_dyn_sq`, `limit`, `effort`. `is_success`: not terminated
and the episode's min h at or above 5 % of `h_max` so far (the leaderboard's success).
"""

from __future__ import annotations

from ..layout import OBS_V1, Layout
from ..tasks.suite import SPLITS
from .config import arguments_markdown
from .env import RedundantPumaEnv
from .spec import V1
from .vector_env import RedundantPumaVectorEnv

__all__ = ["RedundantPumaV1Env", "RedundantPumaV1VectorEnv", "suite_docstring"]

_VERSIONS = (
    "## Version History\n"
    "* v1 (redundant-puma 0.4.0): the benchmark suite — four path families crossing the singular\n"
    "  image at several points, joint ranges with termination, a score of five non-saturating\n"
    "  terms, train and test splits of task seeds, a perturbed-plant variant. In 0.5.0: the\n"
    "  `controller` options `'pid'` and `'adaptive'`, as on v0; the default unchanged.\n"
    "* v0: the paper's task (see `RedundantPuma-v0`).\n"
)


def suite_docstring(
    doc: str, layout: Layout, splits: dict[str, tuple[int, int]], version: int, history: str
) -> str:
    """A suite env's class docstring: its module docstring ``doc`` with the observation table of
    ``layout`` and the ``splits``' seed ranges filled in, then the argument table of ``version``
    and its ``history``."""
    (a, b), (c, d) = splits["train"], splits["test"]
    text = (
        doc.replace("{observation_table}", layout.markdown())
        .replace("{train}", f"[{a}, {b})")
        .replace("{test}", f"[{c}, {d})")
    )
    return (
        f"{text}"
        "\n## Arguments\nKeyword arguments of `gym.make` / `gym.make_vec` and the "
        "constructors (generated from the validation in `redundant_env.envs.config`; a value out of "
        f"range raises `ValueError` naming the argument):\n\n{arguments_markdown(version)}\n\n{history}"
    )


class RedundantPumaV1Env(RedundantPumaEnv):
    __doc__ = suite_docstring(__doc__ or "", OBS_V1, SPLITS, 1, _VERSIONS)
    SPEC = V1


class RedundantPumaV1VectorEnv(RedundantPumaVectorEnv):
    """``num_envs`` arms of :class:`RedundantPumaV1Env` in one kernel call (``NEXT_STEP``
    autoreset, as the v0 vector env; ``max_episode_steps`` 1200)."""

    SPEC = V1
