"""redundant-puma: a redundant PUMA 560-derived planar arm for singularity-avoidance benchmarks.

The simulator core: :mod:`~redundant_env.params` (AKB 1986 parameters), :mod:`~.kinematics`,
:mod:`~.dynamics`, :mod:`~.control` (computed torque with null-space self-motion),
:mod:`~.task` (the circle near the singularity) and :mod:`~.simulate` (RK4 at 1 kHz).
"""

from gymnasium.envs.registration import register

from .control import ComputedTorqueController, gradient_self_motion
from .kinematics import kinematic_state, manipulability, manipulability_gradient
from .params import PumaParams
from .simulate import SimulationRecord, simulate, summarize
from .task import CircleTask, TaskConfig, make_task

__version__ = "0.2.0"

#: The spec's ``reward_threshold`` of ``RedundantPuma-v0`` (see the env's Rewards section).
REWARD_THRESHOLD = 390.0

register(
    id="RedundantPuma-v0",
    entry_point="redundant_env.env:RedundantPumaEnv",
    vector_entry_point="redundant_env.env:RedundantPumaVectorEnv",
    max_episode_steps=400,
    # "solved": the lap completed with min h above h_safe on nearly every step (env docstring)
    reward_threshold=REWARD_THRESHOLD,
)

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
