"""Task: the circle, the singular point and the start configuration."""

from __future__ import annotations

import numpy as np
import pytest

from redundant_env.robot.kinematics import (
    forward_kinematics,
    jacobian,
    manipulability,
    max_manipulability,
)
from redundant_env.tasks.circle import CircleTask, TaskConfig, make_task


@pytest.fixture(scope="module")
def setup():
    return make_task()


def test_desired_derivatives_are_consistent():
    task = CircleTask((0.7, 0.0), 0.1, 4.0, 0.3, -1)
    t = np.linspace(0, 4, 9)
    eps = 1e-6
    x, xd, xdd = task.desired(t)
    hi, lo = task.desired(t + eps), task.desired(t - eps)
    np.testing.assert_allclose(xd, (hi[0] - lo[0]) / (2 * eps), atol=1e-8)
    np.testing.assert_allclose(xdd, (hi[1] - lo[1]) / (2 * eps), atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(x - [0.7, 0.0], axis=-1), 0.1)


def test_circle_is_tangent_inside_at_x0(setup):
    cfg = setup.config
    x_t = setup.task.desired(cfg.t_tangent)[0]
    np.testing.assert_allclose(x_t, setup.x_singular, atol=1e-12)
    np.testing.assert_allclose(setup.x_singular, [0.809125, 0.0], atol=1e-6)
    path = setup.task.desired(np.linspace(0, cfg.period, 401))[0]
    assert np.linalg.norm(path, axis=-1).max() <= np.linalg.norm(setup.x_singular) + 1e-12
    assert setup.task.center == pytest.approx((0.809125 - 0.1, 0.0), abs=1e-6)


def test_start_is_on_the_path_with_matching_velocity(setup):
    x_d, xd_d, _ = setup.task.desired(0.0)
    np.testing.assert_allclose(forward_kinematics(setup.q_start), x_d, atol=1e-12)
    np.testing.assert_allclose(jacobian(setup.q_start) @ setup.qd_start, xd_d, atol=1e-12)


def test_tangent_configuration_is_near_singular(setup):
    hmax, _ = max_manipulability()
    assert manipulability(setup.q_tangent) < 0.01 * hmax
    assert manipulability(setup.q_start) > 0.25 * hmax
    np.testing.assert_allclose(forward_kinematics(setup.q_tangent), setup.x_singular, atol=1e-12)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"radius": 0.0}, "radius"),
        ({"radius": 0.5}, "radius"),
        ({"period": -1.0}, "period"),
        ({"offset": 0.0}, "offset"),
        ({"direction": 2}, "direction"),
        ({"dt": float("nan")}, "dt"),
        ({"t_tangent": -1.0}, "t_tangent"),
    ],
)
def test_invalid_task_config_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        TaskConfig(**kw)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"radius": -0.1}, "radius"),
        ({"period": 0.0}, "period"),
        ({"center": (0.0, np.nan)}, "center"),
        ({"direction": 0}, "direction"),
    ],
)
def test_invalid_circle_raises(kw, match):
    args = {"center": (0.7, 0.0), "radius": 0.1, "period": 4.0} | kw
    with pytest.raises(ValueError, match=match):
        CircleTask(**args)


def test_desired_rejects_non_finite_time():
    with pytest.raises(ValueError, match="t"):
        CircleTask((0.7, 0.0), 0.1, 4.0).desired(np.nan)
