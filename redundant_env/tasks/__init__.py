"""Tasks: what the arm is asked to track, and from where it starts.

:mod:`~.circle` (the paper's circle near the singular configuration, and random circles),
:mod:`~.suite` (the ``RedundantPuma-v1`` suite of closed paths crossing the singular image) and
:mod:`~.suite_table` (the suite's committed table of tasks). The path families themselves are
:mod:`redundant_env.engine.paths` (the step evaluates them).
"""

from .circle import CircleTask, TaskConfig, TaskSetup, make_task
from .suite import SPLITS, SuiteTask

__all__ = ["SPLITS", "CircleTask", "SuiteTask", "TaskConfig", "TaskSetup", "make_task"]
