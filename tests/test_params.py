"""Parameters: the planar reduction of the AKB table and validation of every field."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from redundant_env.robot.params import (
    AKB_LINKS,
    PUMA560_JOINT_LIMITS,
    PumaParams,
    planar_bodies_from_links,
)


def test_planar_bodies():
    masses, com, inertias = planar_bodies_from_links()
    assert masses == pytest.approx((17.4, 4.8 + 0.82, 0.34 + 0.09))
    # link 2 COM (0.068, 0.006) in frame 2: y2 = -v1, so +0.006 along y2 is -0.006 along v1
    assert com[0] == pytest.approx((0.068, -0.006))
    # links 3+4: link 3 COM (0, -0.070) -> +0.070 along v2; link 4 at (a3, d4 - 0.019)
    m34 = 4.8 + 0.82
    assert com[1] == pytest.approx(((0.82 * -0.0203) / m34, (4.8 * 0.070 + 0.82 * 0.4141) / m34))
    assert com[2] == pytest.approx((0.0, 0.09 * 0.032 / 0.43))
    assert inertias[0] == pytest.approx(0.539)  # Izz of link 2


def test_defaults():
    p = PumaParams()
    assert (p.a2, p.a3, p.d4, p.d6) == (0.4318, -0.0203, 0.4331, 0.05625)
    assert p.torque_limits == (186.4, 89.4, 20.1)
    assert p.include_motor_inertia and p.joint_limits is None
    assert p.with_real_joint_limits().joint_limits == PUMA560_JOINT_LIMITS
    assert AKB_LINKS[4].a == -0.0203
    assert hash(p) == hash(PumaParams())


def test_constants_are_read_only():
    k = PumaParams().constants
    with pytest.raises(ValueError):
        k.J[0] = 1.0


def test_no_motor_inertia_switch():
    assert np.all(PumaParams(include_motor_inertia=False).constants.motor == 0.0)


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("masses", (17.4, -1.0, 0.43), "masses"),
        ("masses", (17.4, 0.0, 0.43), "masses"),
        ("masses", (17.4, 5.0), "masses"),
        ("inertias", (0.5, math.nan, 0.1), "inertias"),
        ("motor_inertias", (-1.0, 0.0, 0.0), "motor_inertias"),
        ("viscous_friction", (0.0, -0.1, 0.0), "viscous_friction"),
        ("torque_limits", (100.0, 0.0, 10.0), "torque_limits"),
        ("a2", math.inf, "a2"),
        ("a2", -0.4, "a2"),
        ("d6", 0.0, "d6"),
        ("a3", "x", "a3"),
        ("payload", -1.0, "payload"),
        ("gravity", -9.81, "gravity"),
        ("com", ((0.0, 0.0), (0.0, math.nan), (0.0, 0.0)), r"com\[1\]"),
        ("joint_limits", ((0.0, -1.0), (0.0, 1.0), (0.0, 1.0)), r"joint_limits\[0\]"),
        ("joint_limits", ((0.0, 1.0),), "joint_limits"),
        ("include_motor_inertia", "yes", "include_motor_inertia"),
    ],
)
def test_invalid_fields_raise(field, value, match):
    with pytest.raises(ValueError, match=match):
        replace(PumaParams(), **{field: value})
