"""redundant-puma: a redundant PUMA 560-derived planar arm for singularity-avoidance benchmarks.

The sub-packages, each built on the ones before it: :mod:`~redundant_env.robot` (the AKB 1986
parameters, kinematics, manipulability and dynamics), :mod:`~.control` (the tracking laws:
computed torque with null-space self-motion, damped least squares, integral action, adaptive),
:mod:`~.engine` (the per-arm step, compiled and numpy backends, and the path families it
evaluates), :mod:`~.tasks` (the paper's circle, random circles, the v1 suite) and :mod:`~.envs`
(the Gymnasium envs). Beside them: :mod:`~.simulate` (a recorder over the engine),
:mod:`~.layout` (constants and named data layouts), :mod:`~.files`, :mod:`~.provenance`.
"""

from .control.computed_torque import ComputedTorqueController
from .control.self_motion import gradient_self_motion
from .robot.kinematics import kinematic_state, manipulability, manipulability_gradient
from .robot.params import PumaParams
from .simulate import SimulationRecord, simulate, summarize
from .tasks.circle import CircleTask, TaskConfig, make_task

__version__ = "0.5.0"


def _register() -> None:
    """Register every env version (:data:`redundant_env.envs.spec.SPECS`) with Gymnasium
    (skipped where Gymnasium is absent: the core and :mod:`redundant_env.layout` work without it)."""
    try:
        import gymnasium.envs.registration  # noqa: F401
    except ImportError:  # pragma: no cover - gymnasium is a dependency of the env only
        return
    import warnings

    from .envs.spec import SPECS

    for s in SPECS.values():
        s.register()
    # Gymnasium calls an id "out of date" when a higher version of its name is registered; here
    # the versions are different tasks, all maintained (v0 the paper's, v1 the benchmark, v2
    # the one with headroom), so that advice would mislead. Only this warning is filtered.
    names = "|".join(str(s.version) for s in SPECS.values())
    warnings.filterwarnings(
        "ignore",
        message=rf".*The environment RedundantPuma-v({names}) is out of date",
        category=DeprecationWarning,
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
