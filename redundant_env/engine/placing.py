"""An arm's sensors and obstacles as :meth:`redundant_env.engine.Engine.place` sets them."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..layout import SENSOR
from ..robot.obstacles import check_discs
from ..robot.sensors import Encoders

if TYPE_CHECKING:
    from . import Engine

__all__ = ["place_discs", "place_sensors"]


def place_sensors(eng: Engine, i: int, sensing: Encoders | None) -> None:
    """Arm ``i``'s sensing row and its sensors' state at the start (the counts of ``q``, the
    filter settled at ``q̇``); ``None``: the exact state."""
    if sensing is None:
        eng.sense_rows[i] = 0.0
        eng.sensing_on[i] = False
        eng.sensor[i] = 0.0
        return
    if not isinstance(sensing, Encoders):
        raise ValueError(f"sensing must be an Encoders or None, got {sensing!r}")
    if sensing.latency_steps >= eng.n_sub:
        raise ValueError(
            f"sensing.latency_steps must be below the {eng.n_sub} control steps of a call, "
            f"got {sensing.latency_steps}"
        )
    eng.sense_rows[i] = sensing.row(eng.dt)
    eng.sensing_on[i] = True
    qm = sensing.quantise(eng.q[i])
    sv = eng.sensor[i]
    sv[SENSOR.count], sv[SENSOR.v] = qm, eng.qd[i]
    sv[SENSOR.q_meas], sv[SENSOR.v_meas], sv[SENSOR.t_meas] = qm, eng.qd[i], 0.0


def place_discs(eng: Engine, i: int, discs: ArrayLike | None) -> None:
    """Arm ``i``'s obstacle row (:data:`~redundant_env.layout.OBSTACLES`): ``discs`` ``(k, 3)``
    of ``(x, z, ρ)`` m (:func:`~redundant_env.robot.obstacles.check_discs`), ``None``: none."""
    if discs is None:
        eng.obstacle_rows[i] = 0.0
        eng.obstacles_on[i] = False
        return
    d = check_discs(discs)
    eng.obstacle_rows[i] = d.reshape(-1)
    eng.obstacles_on[i] = bool(np.any(d[:, 2] > 0.0))
