"""What every tracking law shares: :class:`TrackingLaw`, the base of the numpy laws
(:class:`~redundant_env.control.computed_torque.ComputedTorqueController`,
:class:`~redundant_env.control.adaptive.AdaptiveController`, and the registered laws of
:mod:`redundant_env.control.laws`).

A law tracks a desired path ``(x_d, ẋ_d, ẍ_d)`` (m, m/s, m/s²) with a torque (N·m) and moves the
arm along the unit null-space direction ``n(q)`` at the policy's speed ``s`` (rad/s). It holds
the controller's model of the robot, the rate ``K_n`` (s⁻¹) at which the self-motion follows
``s``, and whether the torque is clipped at the actuator limits. As an env option it also has a
name, its own options with their ranges, and, where the compiled engine has a loop for it, that
loop's id (:attr:`TrackingLaw.kernel_mode`; ``None``: the numpy backend runs it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..layout import CSTATE, CTRL
from ..options import Option
from ..robot.kinematics import KinematicState, as_real_array
from ..robot.params import PumaParams

__all__ = ["NO_KERNEL", "SELF_MOTION_LIMIT", "ControlOutput", "TrackingLaw", "as_self_motion", "gain"]

Array = NDArray[np.float64]

#: The largest null-space speed a law takes, rad/s: far beyond any arm (the env's action tops
#: out at ``max_self_motion_speed`` ≤ 100 rad/s); much beyond it the servo's torque overflows
#: to ``inf`` and the law to NaN.
SELF_MOTION_LIMIT = 1e6
#: ``CTRL.mode`` of a law the compiled engine has no loop for (the numpy backend runs it).
NO_KERNEL = -1


def as_self_motion(self_motion: ArrayLike) -> Array:
    """A null-space speed ``s`` (rad/s) as a float array; ``ValueError`` naming ``self_motion``
    unless real, finite and within ±:data:`SELF_MOTION_LIMIT`."""
    s = as_real_array(self_motion, "self_motion")
    if np.any(np.abs(s) > SELF_MOTION_LIMIT):
        raise ValueError(f"self_motion must be within ±{SELF_MOTION_LIMIT:g} rad/s, got {self_motion!r}")
    return s


def gain(name: str, value: float, allow_zero: bool = False) -> float:
    """A gain as a float: ``ValueError`` naming ``name`` unless real, finite and ``> 0``
    (``>= 0`` with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {rel}, got {value!r}")
    return v


class ControlOutput(NamedTuple):
    """One controller evaluation. ``tau`` is applied (clipped); ``tau_cmd`` is unclipped (N·m);
    ``cstate`` is the controller's state after the step (:data:`~redundant_env.layout.CSTATE`)."""

    tau: Array
    tau_cmd: Array
    state: KinematicState
    qdd_cmd: Array
    cstate: Array | None = None


@dataclass(frozen=True, kw_only=True)
class TrackingLaw:
    """The base of the tracking laws (frozen dataclasses, keyword-only).

    Attributes:
        model: the controller's model of the robot (may differ from the simulated plant).
        null_space_gain: ``K_n``, the rate at which the self-motion follows the policy's speed,
            s⁻¹ (>= 0; 0: the self-motion command has no effect).
        saturate: clip the torque at ``model.torque_limits``.

    A registered law (:func:`redundant_env.control.laws.register`) also sets the class
    attributes :attr:`name`, :attr:`summary`, :attr:`options` and :attr:`state_info`, and builds
    itself from the env's option values with :meth:`from_options`.
    """

    #: The law's name as the env's ``controller`` option (registered laws only).
    name: ClassVar[str] = ""
    #: One line on what the law is (the docs and the leaderboards).
    summary: ClassVar[str] = ""
    #: Its own env options (beyond ``kp``, ``kv``, ``null_space_gain``): name -> :class:`Option`.
    options: ClassVar[Mapping[str, Option]] = {}
    #: The ``info`` key and :data:`CSTATE` field of the law's own state, if it has one.
    state_info: ClassVar[tuple[str, slice] | None] = None

    model: PumaParams = field(default_factory=PumaParams)
    null_space_gain: float = 20.0
    saturate: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.model, PumaParams):
            raise ValueError(f"model must be a PumaParams, got {type(self.model).__name__}")
        object.__setattr__(self, "null_space_gain", gain("null_space_gain", self.null_space_gain, True))

    # ------------------------------------------------------------- as an env option
    @classmethod
    def check_options(cls, values: Mapping[str, Any]) -> None:
        """Checks across options beyond each one's range (``ValueError``); none by default.
        ``values`` holds every env option by name."""

    @classmethod
    def from_options(cls, model: PumaParams, values: Mapping[str, Any]) -> TrackingLaw:
        """The law on the controller's ``model`` from the env's option values (by name)."""
        raise NotImplementedError(f"{cls.__name__} is not a registered law (no from_options)")

    # ------------------------------------------------------------- in the engine
    @property
    def kernel_mode(self) -> int:
        """The compiled engine's loop for this law (:class:`~redundant_env.layout.ControlMode`),
        or :data:`NO_KERNEL`: only the numpy backend runs it."""
        return NO_KERNEL

    def pack(self, ctrl: Array, adapt: Array) -> None:
        """Write the law's gains into its engine rows (:data:`~redundant_env.layout.CTRL`,
        :data:`~redundant_env.layout.ADAPT`); the base writes the mode, ``K_n`` and the clipping."""
        ctrl[CTRL.mode] = self.kernel_mode
        ctrl[CTRL.kn] = self.null_space_gain
        ctrl[CTRL.saturate] = 1.0 if self.saturate else 0.0

    def initial_state(self) -> Array:
        """The controller state at an episode's start (:data:`~redundant_env.layout.CSTATE`):
        zeros unless the law keeps a state of its own."""
        return np.zeros(CSTATE.size)

    def clip(self, tau_cmd: Array) -> Array:
        """The applied torque: ``tau_cmd`` (N·m) clipped at the model's limits when
        :attr:`saturate`, else ``tau_cmd`` itself."""
        if not self.saturate:
            return tau_cmd
        lim = self.model.torque_limit_array
        return np.clip(tau_cmd, -lim, lim)

    def command(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        x_d: ArrayLike,
        xd_d: ArrayLike,
        xdd_d: ArrayLike,
        self_motion: ArrayLike | None = None,
        cstate: ArrayLike | None = None,
        dt: float = 1e-3,
    ) -> ControlOutput:
        """Torque for state ``(q, q̇)`` (rad, rad/s; any leading batch shape) tracking
        ``(x_d, ẋ_d, ẍ_d)``, with the null-space speed ``self_motion`` (rad/s; ``None``: the
        pure tracking law) and the law's state ``cstate`` before this step of ``dt`` s."""
        raise NotImplementedError
