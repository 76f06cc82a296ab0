"""Tracking laws: the torque that follows the desired path, with the policy's self-motion in the
Jacobian's null space.

:mod:`~.computed_torque` (paper eqs. 6a–6c: the pseudo-inverse, damped least squares, integral
action) and :mod:`~.adaptive` (Slotine–Li adaptive computed torque) hold the numpy laws;
:mod:`~.self_motion` the self-motion laws (the analytic gradient, multi-criterion, ANFIS).
"""

from .adaptive import AdaptiveController, Controller
from .computed_torque import ComputedTorqueController, ControlOutput
from .self_motion import AnfisLaw, GradientLaw, SelfMotionLaw, gradient_self_motion

__all__ = [
    "AdaptiveController",
    "AnfisLaw",
    "ComputedTorqueController",
    "ControlOutput",
    "Controller",
    "GradientLaw",
    "SelfMotionLaw",
    "gradient_self_motion",
]
