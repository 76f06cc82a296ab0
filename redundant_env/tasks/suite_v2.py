"""The task distribution of ``RedundantPuma-v2``: v1's crossings, placed so that the elbow
branch matters.

A v1 task (:mod:`.suite`) starts on one elbow branch, traced back from the interior singular
configuration it meets at the first crossing; the singular configuration has the elbow
straight, where the two branches meet (the fold), so the escape from it is also the choice of
the branch the arm goes on with. The two branches are mirror images of each other: without
joint ranges they are equally good, and on v1 (paths in front of the shoulder) they nearly are.
A v2 task is drawn as a v1 task and then **turned about the shoulder** so that the start's
shoulder angle is ``θ2 = σ u``, with ``σ`` the sign of the start's elbow angle ``θ3 − β``
(``β = atan2(d4, a3)``, the straight elbow) and ``u`` the task's **placement**, drawn from
its seed: ``u = ±U(2.2, 2.8)`` rad, either sign equally likely. With ``u < 0`` the start
branch's best configurations lie toward the shoulder's limit (``θ2 = ±π``, where its
joint-limit barrier grows) and its mirror image away from it: switching at the escape pays,
the more so the larger ``|u|``. With ``u > 0`` the mirror image is the one near the limit:
staying pays. The start keeps at least 0.34 rad from the shoulder's limit (a start nearer it
ends most episodes there whatever the policy does: a lottery, not a decision; ``docs/v2.md``).
The two-branch DP ceiling (:mod:`.ceiling_dp`, ``folds=True``) tells which, task by task; the
ceiling table records it (:mod:`.ceiling_table`).

v2 adds a fifth family, ``drift``: a loop (a third harmonic of radius U(0.05, 0.09) m) carried
once per episode along a flat ellipse (tangential semi-axis U(0.30, 0.50) m, radial
U(0.02, 0.06) m; period U(11, 13) s), a workpiece that passes the arm, reaching U(30, 80) mm
beyond the singular circle (v1's families: 2–12 mm). Its polar angle sweeps about ±0.5 rad over
the episode, so which branch is better can change during it, and the tool spends about a third
of the time outside the singular circle, where the branches meet: an arm that stays on one
branch at the escape may gain by passing the fold later, at a time the path decides.

Everything else (crossings, timing, start, the perturbed plant, the rejection rules, the joint
ranges :data:`.suite.JOINT_LIMITS`) is v1's. The family is drawn first (the five equally
likely) and a rejected draw is redrawn within it, so the families stay balanced; a draw whose
turned start lies outside the joint ranges is redrawn. Seeds are split (:data:`SPLITS`),
disjoint from v1's.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from ..engine.paths import FourierCurve
from ..robot.params import PumaParams
from .suite import FAMILIES, SuiteTask, _draw, _shape, _start

__all__ = ["FAMILIES_V2", "PLACEMENT", "SPLITS", "elbow_sign", "sample_task", "turned"]

#: Path families of v2, drawn with equal probability: v1's and ``drift``.
FAMILIES_V2 = (*FAMILIES, "drift")
#: Task seeds of each split, ``[start, stop)``: disjoint ranges, disjoint from v1's.
SPLITS: dict[str, tuple[int, int]] = {"train": (3_000_000, 3_001_000), "test": (4_000_000, 4_000_250)}
#: The range of ``|u|``, the start's shoulder angle toward its branch's side (rad).
PLACEMENT = (2.2, 2.8)
_PERIODS = {"drift": (11.0, 13.0)}
_DEPTHS = {"drift": (0.03, 0.08)}
_NOMINAL = PumaParams()


def _shape_v2(family: str, rng: np.random.Generator) -> list:
    """v1's shapes (:func:`.suite._shape`) and ``drift``'s, in the (tangential, radial) frame."""
    if family != "drift":
        return _shape(family, rng)
    at, ar, r = rng.uniform(0.30, 0.50), rng.uniform(0.02, 0.06), rng.uniform(0.05, 0.09)
    return [
        (np.array([at, 0.0]), np.array([0.0, ar])),
        (np.zeros(2), np.zeros(2)),
        (np.array([r, 0.0]), np.array([0.0, r])),
    ]


def elbow_sign(q: np.ndarray, params: PumaParams = _NOMINAL) -> float:
    """``σ``: +1 if the elbow angle ``θ3`` exceeds the straight elbow ``β = atan2(d4, a3)``,
    else −1 (the elbow branch of ``q``)."""
    return 1.0 if float(q[1]) - math.atan2(params.d4, params.a3) > 0.0 else -1.0


def turned(path: FourierCurve, angle: float) -> FourierCurve:
    """``path`` turned by ``angle`` (rad, counter-clockwise in the ``x``-``z`` plane) about the
    shoulder: an arm turned with it has ``θ2`` smaller by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)

    def rot(v: tuple[float, float]) -> tuple[float, float]:
        return (c * v[0] - s * v[1], s * v[0] + c * v[1])

    coef = tuple((rot(a), rot(b)) for a, b in path.coefficients)
    return FourierCurve(rot(path.center), coef, path.period, path.phase0, path.direction)


def _place(task: SuiteTask, u: float, params: PumaParams) -> SuiteTask | None:
    """``task`` turned so that its start has ``θ2 = σ u`` (``None`` if that start lies outside
    the joint ranges)."""
    got = _start(task, params, "auto")
    if got is None:
        return None
    q_start = got[2]
    angle = float(q_start[0]) - elbow_sign(q_start, params) * u
    placed = replace(
        task, path=turned(task.path, angle), polar_angle=task.polar_angle + angle, rotation=angle
    )
    return placed if _start(placed, params, "auto") is not None else None


@functools.lru_cache(maxsize=8192)
def sample_task(seed: int, perturbed: bool = False, params: PumaParams | None = None) -> SuiteTask:
    """The v2 task of ``seed`` (any int >= 0; see the module docstring), reproducible bit for
    bit; ``RuntimeError`` if 100 draws in a row are rejected."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    p = _NOMINAL if params is None else params
    rng = np.random.default_rng([int(seed), 0x5EED, 2])
    family = (FAMILIES_V2[int(rng.integers(len(FAMILIES_V2)))],)
    for _ in range(100):
        task = _draw(int(seed), p, perturbed, rng, family, _shape_v2, _PERIODS, _DEPTHS)
        u = (1.0 if rng.random() < 0.5 else -1.0) * rng.uniform(*PLACEMENT)
        placed = None if task is None else _place(task, u, p)
        if placed is not None:
            return placed
    raise RuntimeError(f"no admissible v2 task for seed {seed}")
