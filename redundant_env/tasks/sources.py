"""Task sources: where an env's episodes come from.

A :class:`TaskSource` turns a seeded draw into a task: the path, the start state and the plant
of one episode (:class:`Drawn`). Three sources serve the two env versions:

- :class:`PaperCircle`: the paper's circle, the same task every episode (``RedundantPuma-v0``,
  ``task="default"``);
- :class:`RandomCircles`: another circle near the singular family each episode, optionally with
  a perturbed plant (v0, ``task="random"`` / ``"random-mismatch"``);
- :class:`SuiteTasks`: the task of a seed of a split of a suite (v1's, ``RedundantPuma-v1``;
  v2's, ``RedundantPuma-v2``), optionally with a perturbed plant drawn from the same seed.

:func:`perturb` is the one perturbation of a plant (body masses and inertias scaled, a payload
added); both perturbed variants use it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot.params import PumaParams
from .circle import TaskConfig, TaskSetup, make_task
from .suite import faster, make_suite_setup
from .suite_table import V1_SUITE, Suite, task_setup

__all__ = [
    "Drawn",
    "PaperCircle",
    "RandomCircles",
    "SuiteTasks",
    "TaskSource",
    "check_limits",
    "perturb",
    "random_circle",
]


class Drawn(NamedTuple):
    """One episode's task: its ``setup`` (path, start state), the simulated ``plant`` and the
    task's ``seed`` (``-1`` where the source has no seeds)."""

    setup: TaskSetup
    plant: PumaParams
    seed: int = -1
    #: the obstacles, ``(k, 3)`` discs ``(x, z, ρ)`` m (``None``: none)
    discs: NDArray[np.float64] | None = None


def perturb(plant: PumaParams, mass_factors: ArrayLike, payload: float) -> PumaParams:
    """``plant`` with each body's mass and inertia scaled by ``mass_factors`` (three factors)
    and ``payload`` kg more at the flange; ``plant`` itself when there is nothing to change."""
    f = np.asarray(mass_factors, dtype=float)
    if np.all(f == 1.0) and payload == 0.0:
        return plant
    return replace(
        plant,
        masses=tuple(np.array(plant.masses) * f),
        inertias=tuple(np.array(plant.inertias) * f),
        payload=plant.payload + payload,
    )


def check_limits(setup: TaskSetup, plant: PumaParams) -> None:
    """``ValueError`` if the task's start lies outside the plant's joint limits."""
    if plant.joint_limits is None:
        return
    lims = np.array(plant.joint_limits)
    q = setup.q_start
    if np.any((q < lims[:, 0]) | (q > lims[:, 1])):
        raise ValueError(
            f"joint_limits: the task's start q = {np.round(q, 3).tolist()} rad lies outside "
            f"{np.round(lims, 3).tolist()}; the interior singular family needs |θ5| ≈ 177°, "
            "beyond the real PUMA's ±100° (the paper ignores joint limits)"
        )


class TaskSource:
    """Where the episodes come from: :meth:`TaskSource.draw` gives the next episode's task.

    Args:
        model: the controller's model (tasks are built with it: the start is traced back with
            the model the controller knows).
        plant: the simulated robot before any perturbation of the task.
        backend: the engine backend of the task construction (``"auto"``, ``"numba"``,
            ``"numpy"``).
    """

    def __init__(self, model: PumaParams, plant: PumaParams, backend: str = "auto") -> None:
        self.model, self.plant, self.backend = model, plant, backend

    def draw(self, rng: np.random.Generator, seed: int | None = None) -> Drawn:
        """The next episode's task, drawn from ``rng`` (``seed``: that task, seeded sources)."""
        raise NotImplementedError

    def check_seed(self, seed: object, name: str = "task_seed") -> int:
        """``seed`` as a task seed of this source (``ValueError`` naming ``name`` if not)."""
        raise ValueError(f"{name}: this task source has no seeds")


class PaperCircle(TaskSource):
    """The paper's circle (:func:`~redundant_env.tasks.circle.make_task` of ``config``), the
    same task every episode; built once, its start checked against the plant's limits."""

    def __init__(
        self, config: TaskConfig, model: PumaParams, plant: PumaParams, backend: str = "auto"
    ) -> None:
        super().__init__(model, plant, backend)
        self.setup = make_task(config, model, backend)
        check_limits(self.setup, plant)

    def draw(self, rng: np.random.Generator, seed: int | None = None) -> Drawn:
        return Drawn(self.setup, self.plant)


def random_circle(rng: np.random.Generator, dt: float) -> TaskConfig:
    """A circle near the singular family drawn from ``rng`` (control step ``dt`` s).

    Tangent point at polar angle U(-0.6, 0.6) rad; radius U(0.06, 0.12) m; period U(3, 4) s
    (one lap fits the 400-step episode); start phase U(π/3, 2π/3); either direction; offset
    ±U(0.005, 0.02) rad; gap U(0, 0.5) mm (h at the tangent point below 6 % of h_max).
    """
    u = rng.uniform
    period = u(3.0, 4.0)
    omega = 2 * math.pi / period
    tc = TaskConfig(
        radius=u(0.06, 0.12),
        period=period,
        t_tangent=u(math.pi / 3, 2 * math.pi / 3) / omega,
        direction=1 if rng.random() < 0.5 else -1,
        offset=(1 if rng.random() < 0.5 else -1) * u(0.005, 0.02),
        q1_singular=-u(-0.6, 0.6),
        gap=u(0.0, 0.0005),
        dt=dt,
        duration=period,
    )
    return tc


class RandomCircles(TaskSource):
    """Another circle near the singular family each episode (:func:`random_circle`); with
    ``mismatch``, the plant's body masses and inertias × U(0.9, 1.1) and an unknown payload
    U(0, 1) kg (the controller keeps the nominal model)."""

    def __init__(
        self, dt: float, mismatch: bool, model: PumaParams, plant: PumaParams, backend: str = "auto"
    ) -> None:
        super().__init__(model, plant, backend)
        self.dt, self.mismatch = float(dt), bool(mismatch)

    def draw(self, rng: np.random.Generator, seed: int | None = None) -> Drawn:
        tc = random_circle(rng, self.dt)
        plant = self.plant
        if self.mismatch:
            plant = perturb(plant, rng.uniform(0.9, 1.1, size=3), rng.uniform(0.0, 1.0))
        setup = make_task(tc, self.model, self.backend)
        check_limits(setup, plant)
        return Drawn(setup, plant)


class SuiteTasks(TaskSource):
    """A suite (``suite``: v1's by default, :mod:`redundant_env.tasks.suite_table`): the task of
    a seed of ``split`` (its splits, e.g. :data:`~redundant_env.tasks.suite.SPLITS`), drawn from
    the generator or given; with ``perturbed``, the plant perturbation drawn from the same seed
    (:func:`perturb`); with ``speed`` other than 1, every path run that many times faster
    (:func:`~redundant_env.tasks.suite.faster`: the same curve, its start traced again); with
    ``obstacles``, the task's discs of the obstacle table (:mod:`redundant_env.tasks.obstacles`:
    only its seeds)."""

    def __init__(
        self,
        split: str,
        perturbed: bool,
        model: PumaParams,
        plant: PumaParams,
        backend: str = "auto",
        speed: float = 1.0,
        suite: Suite = V1_SUITE,
        obstacles: bool = False,
    ) -> None:
        if split not in suite.splits:
            raise ValueError(f"split must be one of {list(suite.splits)}, got {split!r}")
        super().__init__(model, plant, backend)
        self.split, self.perturbed, self.speed, self.suite = split, bool(perturbed), float(speed), suite
        #: the obstacle tasks of the split by seed (empty without obstacles)
        self.discs: dict[int, np.ndarray] = {}
        if obstacles:
            from .obstacles import load_obstacles

            lo, hi = suite.splits[split]
            self.discs = {k: v for k, v in load_obstacles().items() if lo <= k < hi}

    def check_seed(self, seed: object, name: str = "task_seed") -> int:
        lo, hi = self.suite.splits[self.split]
        if (
            isinstance(seed, (bool, np.bool_))
            or not isinstance(seed, (int, np.integer))
            or not lo <= seed < hi
        ):
            raise ValueError(f"{name} must be an int in [{lo}, {hi}) for split={self.split!r}, got {seed!r}")
        if self.discs and int(seed) not in self.discs:
            known = sorted(self.discs)
            raise ValueError(
                f"{name} must be one of the {len(known)} obstacle tasks of split={self.split!r} "
                f"({known[0]} … {known[-1]}, redundant_env/data/v2_obstacles.npz), got {seed!r}"
            )
        return int(seed)

    def draw(self, rng: np.random.Generator, seed: int | None = None) -> Drawn:
        if seed is None and self.discs:
            keys = sorted(self.discs)
            seed = keys[int(rng.integers(len(keys)))]
        elif seed is None:
            lo, hi = self.suite.splits[self.split]
            seed = int(lo + rng.integers(hi - lo))
        else:
            seed = self.check_seed(seed)
        task, setup = task_setup(seed, self.perturbed, self.model, self.backend, self.suite)
        if self.speed != 1.0:
            task = faster(task, self.speed)
            setup = make_suite_setup(task, self.model, self.backend)
        discs = self.discs.get(seed) if self.discs else None
        return Drawn(setup, perturb(self.plant, task.mass_factors, task.payload), seed, discs)
