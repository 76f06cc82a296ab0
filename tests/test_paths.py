"""Desired paths: one representation, evaluated the same way by both backends."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from redundant_env import engine as E
from redundant_env.control.computed_torque import ComputedTorqueController
from redundant_env.engine import Engine
from redundant_env.engine.paths import CircleTask, Ellipse, FigureEight, FourierCurve, Path, evaluate
from redundant_env.layout import PATH, PATH_HARMONICS, STEP
from redundant_env.tasks.circle import make_task


def _random_row(rng):
    row = rng.normal(0.0, 0.05, PATH.size)
    row[PATH.center] = (0.7, 0.0)
    row[PATH.omega] = rng.uniform(-3.0, 3.0)
    row[PATH.phase0] = rng.uniform(-math.pi, math.pi)
    return row


def test_derivatives_are_those_of_the_position():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 3.0, 50)
    h = 1e-5
    for _ in range(5):
        row = _random_row(rng)
        _, v, a = evaluate(row, t)
        xp, vp, _ = evaluate(row, t + h)
        xm, vm, _ = evaluate(row, t - h)
        np.testing.assert_allclose(v, (xp - xm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-7)


def test_the_circle_is_the_first_harmonic():
    c = CircleTask((0.7, 0.1), 0.1, 4.0, 0.3, -1)
    t = np.linspace(0.0, 4.0, 9)
    th = 0.3 - 2 * math.pi / 4.0 * t
    x, v, a = c.desired(t)
    np.testing.assert_array_equal(x, np.stack([0.7 + 0.1 * np.cos(th), 0.1 + 0.1 * np.sin(th)], -1))
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), 0.1 * 2 * math.pi / 4.0, rtol=1e-14)
    np.testing.assert_allclose(a, -((2 * math.pi / 4.0) ** 2) * (x - (0.7, 0.1)), atol=1e-15)
    assert PATH_HARMONICS >= 2  # room for a figure-eight


@pytest.mark.skipif(not E.HAVE_NUMBA, reason="numba not available")
def test_compiled_path_equals_numpy_for_every_harmonic():
    from redundant_env.engine._scalar import path

    rng = np.random.default_rng(1)
    for _ in range(20):
        row = _random_row(rng)
        t = float(rng.uniform(0, 10))
        x, v, a = evaluate(row, t)
        got = path(row, t)
        np.testing.assert_allclose(got[0:2], x, atol=1e-14)
        np.testing.assert_allclose(got[2:4], v, atol=1e-13)
        np.testing.assert_allclose(got[4:6], a, atol=1e-12)


@dataclass(frozen=True)
class AxisEllipse(Path):
    """A new path family is one class: it fills the Fourier row."""

    center: tuple[float, float]
    axes: tuple[float, float]
    period: float

    def __post_init__(self) -> None:
        row = np.zeros(PATH.size)
        row[PATH.center] = self.center
        row[PATH.omega] = 2 * math.pi / self.period
        row[PATH.a1] = (self.axes[0], 0.0)
        row[PATH.b1] = (0.0, self.axes[1])
        object.__setattr__(self, "row", row)


@pytest.mark.skipif(not E.HAVE_NUMBA, reason="numba not available")
def test_a_new_family_runs_in_both_backends_unchanged():
    s = make_task()
    ell = AxisEllipse((float(s.task.center[0]), float(s.task.center[1])), (0.1, 0.06), 4.0)
    q0 = s.q_start  # off the ellipse by a few cm: the controller pulls the tool onto it
    ctrl = ComputedTorqueController()
    outs = []
    for backend in ("numba", "numpy"):
        e = Engine(1, 1e-3, 10, backend)
        e.place(0, q0, np.zeros(3), ell, ctrl.model, ctrl)
        for _ in range(30):
            e.step(np.zeros(1))
        outs.append(e.out[0].copy())
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(outs[0][STEP.x_d], evaluate(ell.row, outs[0][STEP.t] - 1e-3)[0], atol=1e-12)


FAMILIES = [
    CircleTask((0.7, 0.05), 0.08, 3.0, 0.4, -1),
    Ellipse((0.65, 0.0), (0.12, 0.05), 5.0, rotation=0.7, phase0=1.0),
    FigureEight((0.6, -0.1), (0.1, 0.04), 6.0, rotation=-0.3, direction=-1),
    FourierCurve(
        (0.6, 0.0),
        (((0.1, 0.0), (0.0, 0.08)), ((0.01, -0.02), (0.0, 0.0)), ((0.0, 0.005), (0.003, 0.0))),
        8.0,
    ),
]


@pytest.mark.parametrize("path", FAMILIES, ids=lambda p: type(p).__name__)
def test_each_family_is_closed_and_its_derivatives_are_those_of_its_position(path):
    t = np.linspace(0.0, path.period, 97)
    h = 1e-5
    x, v, a = path.desired(t)
    xp, vp, _ = path.desired(t + h)
    xm, vm, _ = path.desired(t - h)
    np.testing.assert_allclose(v, (xp - xm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(x[0], x[-1], atol=1e-14)  # one lap per period


def test_family_geometry():
    e = Ellipse((0.6, 0.1), (0.2, 0.05), 4.0, rotation=math.pi / 2)
    np.testing.assert_allclose(e.desired(0.0)[0], (0.6, 0.3), atol=1e-15)  # major axis along z
    f = FigureEight((0.6, 0.0), (0.1, 0.03), 4.0)
    np.testing.assert_allclose(f.desired(0.0)[0], f.desired(2.0)[0], atol=1e-15)  # crosses at the centre
    np.testing.assert_allclose(f.desired(1.0)[0], (0.7, 0.0), atol=1e-15)  # θ = π/2: (A, B sin π)
    z = f.desired(np.linspace(0, 4, 401))[0][:, 1]
    assert z.max() == pytest.approx(0.03, rel=1e-4)
    c = CircleTask((0.6, 0.0), 0.1, 4.0)
    fc = FourierCurve((0.6, 0.0), (((0.1, 0.0), (0.0, 0.1)),), 4.0)
    np.testing.assert_array_equal(c.row, fc.row)
    np.testing.assert_array_equal(
        AxisEllipse((0.6, 0.0), (0.1, 0.05), 4.0).row, Ellipse((0.6, 0.0), (0.1, 0.05), 4.0).row
    )


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Ellipse((0.6, 0.0), (0.1, -0.05), 4.0), "axes"),
        (lambda: Ellipse((0.6, 0.0), (0.1, 0.05), 0.0), "period"),
        (lambda: FigureEight((0.6, math.nan), (0.1, 0.05), 4.0), "center"),
        (lambda: FigureEight((0.6, 0.0), (0.1, 0.05), 4.0, direction=True), "direction"),
        (lambda: FourierCurve((0.6, 0.0), (), 4.0), "harmonics"),
        (lambda: FourierCurve((0.6, 0.0), (((0.0, 0.0), (0.0, 0.0)),), 4.0), "zero"),
        (lambda: FourierCurve((0.6, 0.0), ((((0.1, 0.0), (0.0, 0.1))),) * 4, 4.0), "harmonics"),
    ],
)
def test_bad_family_arguments_raise_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.skipif(not E.HAVE_NUMBA, reason="numba not available")
@pytest.mark.parametrize("path", FAMILIES, ids=lambda p: type(p).__name__)
def test_each_family_runs_the_same_in_both_backends(path):
    from redundant_env.engine._scalar import path as compiled_path

    for t in (0.0, 0.3 * path.period, 2.7):
        x, v, a = path.desired(t)
        got = compiled_path(path.row, t)
        np.testing.assert_allclose(got[0:2], x, atol=1e-14)
        np.testing.assert_allclose(got[2:4], v, atol=1e-13)
        np.testing.assert_allclose(got[4:6], a, atol=1e-12)
