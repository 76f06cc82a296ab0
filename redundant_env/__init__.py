"""redundant-puma: a redundant PUMA 560-derived planar arm for singularity-avoidance benchmarks.

The sub-packages, each built on the ones before it: :mod:`~redundant_env.robot` (the AKB 1986
parameters, kinematics, manipulability and dynamics), :mod:`~.control` (the tracking laws:
computed torque with null-space self-motion, damped least squares, integral action, adaptive),
:mod:`~.engine` (the per-arm step, compiled and numpy backends, and the path families it
evaluates), :mod:`~.tasks` (the paper's circle, random circles, the v1 suite) and :mod:`~.envs`
(the Gymnasium envs). Beside them: :mod:`~.simulate` (a recorder over the engine),
:mod:`~.layout` (constants and named data layouts), :mod:`~.files`, :mod:`~.provenance`.
"""

from .control.computed_torque import ComputedTorqueController, gradient_self_motion
from .robot.kinematics import kinematic_state, manipulability, manipulability_gradient
from .robot.params import PumaParams
from .simulate import SimulationRecord, simulate, summarize
from .tasks.circle import CircleTask, TaskConfig, make_task

__version__ = "0.5.0"

#: The spec's ``reward_threshold`` of ``RedundantPuma-v0`` (see the env's Rewards section).
REWARD_THRESHOLD = 390.0


def _register() -> None:
    """Register the env ids with Gymnasium (skipped where Gymnasium is absent: the core and
    :mod:`redundant_env.layout` work without it)."""
    try:
        from gymnasium.envs.registration import register
    except ImportError:  # pragma: no cover - gymnasium is a dependency of the env only
        return
    register(
        id="RedundantPuma-v0",
        entry_point="redundant_env.envs.env:RedundantPumaEnv",
        vector_entry_point="redundant_env.envs.vector_env:RedundantPumaVectorEnv",
        max_episode_steps=400,
        # "solved": the lap completed with min h above h_safe on nearly every step (env docstring)
        reward_threshold=REWARD_THRESHOLD,
    )
    register(
        id="RedundantPuma-v1",
        entry_point="redundant_env.envs.env_v1:RedundantPumaV1Env",
        vector_entry_point="redundant_env.envs.env_v1:RedundantPumaV1VectorEnv",
        max_episode_steps=1200,
    )


_register()

__all__ = [
    "CircleTask",
    "ComputedTorqueController",
    "PumaParams",
    "SimulationRecord",
    "TaskConfig",
    "gradient_self_motion",
    "kinematic_state",
    "make_task",
    "manipulability",
    "manipulability_gradient",
    "simulate",
    "summarize",
]
