"""Tracking laws: the torque that follows the desired path, with the policy's self-motion in the
Jacobian's null space.

:mod:`~.computed_torque` (paper eqs. 6a–6c: the pseudo-inverse, damped least squares, integral
action) and :mod:`~.adaptive` (Slotine–Li adaptive computed torque) hold the numpy laws.
"""

from .adaptive import AdaptiveController, Controller
from .computed_torque import ComputedTorqueController, ControlOutput, gradient_self_motion

__all__ = [
    "AdaptiveController",
    "ComputedTorqueController",
    "ControlOutput",
    "Controller",
    "gradient_self_motion",
]
