"""The robot: the PUMA 560's planar arm as data and closed forms.

:mod:`~.params` (the Armstrong–Khatib–Burdick 1986 parameters, :class:`PumaParams`),
:mod:`~.kinematics` (``fk``, ``J``, ``J̇q̇``, ``J⁺``, the null-space direction ``n``, Yoshikawa's
``h`` and ``∇h``) and :mod:`~.dynamics` (``A``, ``C``, ``g``, inverse and forward dynamics,
energies). Every function takes arrays with any leading batch shape; SI units.
"""

from .dynamics import forward_dynamics, inverse_dynamics
from .kinematics import KinematicState, kinematic_state, manipulability, manipulability_gradient
from .params import PumaParams

__all__ = [
    "KinematicState",
    "PumaParams",
    "forward_dynamics",
    "inverse_dynamics",
    "kinematic_state",
    "manipulability",
    "manipulability_gradient",
]
