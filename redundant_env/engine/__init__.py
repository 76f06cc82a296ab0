"""The simulation engine: ``K`` arms advanced together, one step per backend.

:class:`Engine` owns the per-arm step — controller, RK4 integrator, metrics, termination, reward
and observation — behind one call, :meth:`Engine.step`, whose inputs are arguments. Two
backends compute it: ``"numba"`` (:mod:`._compiled`, a SIMD kernel over blocks of arms) and
``"numpy"`` (:mod:`._numpy`, the reference written with the core's batched functions; it runs
with numba absent). ``"auto"`` picks numba when it is installed. Every row that crosses into a
backend is a named layout of :mod:`redundant_env.layout`.

Users: the environments (one engine of ``K`` arms), :func:`redundant_env.simulate.simulate` (a
recorder over a one-arm engine at the control rate) and the task construction
(:func:`resolved_rate`).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..control.base import TrackingLaw as Controller
from ..control.self_motion import SelfMotionLaw
from ..layout import (
    ADAPT,
    CSTATE,
    CTRL,
    H_MAX,
    METRICS,
    OBS,
    OBS_V2,
    OBSTACLES,
    PARAMS,
    PATH,
    SENSE,
    SENSOR,
    STEP,
    Status,
)
from ..robot.params import PumaParams
from ..robot.sensors import Encoders
from . import _numpy
from ._numpy import rk4_step
from .backend import ANNOUNCE_AFTER_S, BACKENDS, HAVE_NUMBA, WARM, first_call, load_kernels, resolve_backend
from .paths import Path
from .placing import place_discs, place_sensors
from .rows import pack_controller, pack_params, pack_reward
from .scores import episode_scores
from .threads import KernelThreads

__all__ = [
    "ANNOUNCE_AFTER_S",
    "BACKENDS",
    "HAVE_NUMBA",
    "Engine",
    "episode_scores",
    "first_call",
    "pack_controller",
    "pack_params",
    "pack_reward",
    "resolve_backend",
    "resolved_rate",
    "rk4_step",
]

Array = NDArray[np.float64]


#: SI features -> the observation's documented units (mm, fractions of h_max); the engine
#: computes the :data:`~redundant_env.layout.OBS_V2` row, whose first fields are ``OBS`` and
#: ``OBS_V1``'s.
OBS_SCALE = np.ones(OBS_V2.size)
OBS_SCALE[OBS.e] = 1e3
OBS_SCALE[OBS.e_dot] = 1e3
OBS_SCALE[OBS.h] = 1.0 / H_MAX
OBS_SCALE[OBS.n_grad_h] = 1.0 / H_MAX

_NO_LAW = np.zeros(1)


def resolved_rate(
    q: ArrayLike, t0: float, h: float, n_steps: int, path: Path, params: PumaParams, backend: str = "auto"
) -> Array:
    """Integrate the resolved-rate motion ``q̇ = J⁺ ẋ_d(t)`` along ``path`` from ``(t0, q)`` by
    ``n_steps`` RK4 steps of ``h`` s (``h < 0``: backwards in time); returns ``q`` (rad)."""
    q = np.asarray(q, dtype=np.float64)
    if resolve_backend(backend) == "numba":
        c = load_kernels()
        with first_call("resolved_rate"):
            return c.resolved_rate(q, float(t0), float(h), int(n_steps), path.row, pack_params(params))
    return _numpy.resolved_rate(q, t0, h, n_steps, path.row, params)


class Engine:
    """``n`` arms: state, per-arm plant, controller model, controller row, path and reward, and
    the two backends.

    Args:
        n: number of arms.
        dt: control and RK4 step, s.
        n_sub: control steps per :meth:`step`.
        backend: ``"auto"``, ``"numba"`` or ``"numpy"``.
        threads: the compiled step's threads: ``"auto"`` (serial or threaded, whichever runs
            faster here and now, :mod:`redundant_env.engine.threads`), 1 (serial) or ``k``.

    State (read freely, written by :meth:`place` and :meth:`step`): ``q``, ``qd`` (rad, rad/s),
    ``t`` (s), ``s`` (the last commanded null-space speed, rad/s), ``cstate`` (the controller's
    own state, :data:`~redundant_env.layout.CSTATE`: the error integral, the parameter
    estimate), ``status`` (the last call's :class:`~redundant_env.layout.Status`), ``totals``
    (episode sums, :data:`METRICS`), ``out`` (the last call's :data:`STEP` rows) and ``obs`` (the
    last observation, :data:`OBS_V2`, whose first :data:`OBS` fields are the v0 observation;
    ``sensor``, the sensors' states, :data:`~redundant_env.layout.SENSOR`; ``sensing_on``, which
    arms observe through sensors; ``obstacle_rows``, ``obstacles_on``: each arm's discs and
    which arms have any).
    The parameter rows (``plant_rows``, ``model_rows``, ``ctrl``, ``adapt``, ``path``,
    ``reward``) are set by :meth:`place` only: the compiled backend keeps its own block-major
    copy of them, so writing them directly would not reach it. One call of :meth:`step` runs one
    torque law (``CTRL.mode``) for all its arms.
    """

    def __init__(
        self, n: int, dt: float = 1e-3, n_sub: int = 1, backend: str = "auto", threads: int | str = "auto"
    ) -> None:
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"n must be an int >= 1, got {n!r}")
        if not (math.isfinite(dt) and 0.0 < dt <= 0.1):
            raise ValueError(f"dt must be in (0, 0.1] s, got {dt!r}")
        if not (isinstance(n_sub, (int, np.integer)) and n_sub >= 1):
            raise ValueError(f"n_sub must be an int >= 1, got {n_sub!r}")
        self.n, self.dt, self.n_sub = int(n), float(dt), int(n_sub)
        self.backend = resolve_backend(backend)
        #: the choice of the compiled step's kernel (serial or threaded)
        self.kernel_threads = KernelThreads(self.n, threads)
        self.q = np.zeros((n, 3))
        self.qd = np.zeros((n, 3))
        self.t = np.zeros(n)
        self.s = np.zeros(n)
        self.status = np.zeros(n, dtype=np.int64)
        self.path = np.zeros((n, PATH.size))
        self.plant_rows = np.zeros((n, PARAMS.size))
        self.model_rows = np.zeros((n, PARAMS.size))
        self.ctrl = np.zeros((n, CTRL.size))
        self.adapt = np.zeros((n, ADAPT.size))
        self.cstate = np.zeros((n, CSTATE.size))
        self.reward = np.tile(pack_reward(), (n, 1))
        self.totals = np.zeros((n, METRICS.size))
        self.out = np.zeros((n, STEP.size))
        self.obs = np.zeros((n, OBS_V2.size))
        self.sense_rows = np.zeros((n, SENSE.size))
        self.sensor = np.zeros((n, SENSOR.size))
        self.sensing_on = np.zeros(n, dtype=bool)
        self.obstacle_rows = np.zeros((n, OBSTACLES.size))
        self.obstacles_on = np.zeros(n, dtype=bool)
        self.obs_scale = OBS_SCALE
        self._zero_noise = np.zeros((n, 6))
        self._all_active = np.ones(n, dtype=bool)  # the mask of every call without one (not written)
        self.plants: list[PumaParams | None] = [None] * n
        self.models: list[PumaParams | None] = [None] * n
        self.controllers: list[Controller | None] = [None] * n
        self.paths: list[Path | None] = [None] * n
        self._packed: dict[int, tuple[PumaParams, Array]] = {}  # id -> (params kept alive, row)
        self._kernels = load_kernels() if self.backend == "numba" else None
        if self._kernels is not None:  # the compiled backend's block-major copy of the rows
            blocks = (n + self._kernels.BLOCK - 1) // self._kernels.BLOCK
            self._blk = np.zeros((blocks, self._kernels.PARAM_ROWS * self._kernels.BLOCK))
            self._blk_view = self._blk.reshape(blocks, self._kernels.PARAM_ROWS, self._kernels.BLOCK)
            self._state = self._step_state()
        self._ctrl_rows: dict[tuple, tuple[Controller, Array, Array]] = {}
        self._modes = np.zeros(n, dtype=np.int64)
        self._mode: int | None = 0  # the one law of every arm (None: to be checked)
        self._no_reward = pack_reward()
        self._fresh_totals = np.zeros(METRICS.size)
        self._fresh_totals[METRICS.h_min] = np.inf

    def __getstate__(self) -> dict[str, Any]:
        """The engine's state without its compiled module (a module does not pickle) and
        without the caches keyed by object ids (which a copy's objects do not share): a
        pickled or deep-copied engine goes on exactly as the original would."""
        state = self.__dict__.copy()
        state["_kernels"] = None
        state["_packed"], state["_ctrl_rows"] = {}, {}
        state.pop("_blk_view", None)  # a view of _blk: pickled on its own it would be a copy
        state.pop("_state", None)  # the compiled step's tuple of these arrays: rebuilt
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.backend == "numba":
            self._kernels = load_kernels()
            k = self._kernels
            self._blk_view = self._blk.reshape(self._blk.shape[0], k.PARAM_ROWS, k.BLOCK)
            self._state = self._step_state()

    def _step_state(self) -> Any:
        """The compiled step's state: these very arrays (written in place, never rebound)."""
        assert self._kernels is not None
        return self._kernels.StepState(
            self.q, self.qd, self.t, self.s, self._blk, self.obs_scale, self.totals, self.obs, self.status,
            self.cstate, self.sensor,
        )  # fmt: skip

    def _pack(self, p: PumaParams) -> Array:
        hit = self._packed.get(id(p))
        if hit is None or hit[0] is not p:
            if len(self._packed) > 4 * self.n + 64:  # e.g. a new plant per episode: start afresh
                self._packed.clear()
            hit = (p, pack_params(p))
            self._packed[id(p)] = hit
        return hit[1]

    def place(
        self,
        i: int,
        q: ArrayLike,
        qd: ArrayLike,
        path: Path,
        plant: PumaParams,
        controller: Controller,
        torque_factor: float = math.inf,
        max_error: float = math.inf,
        reward: Array | None = None,
        servo: bool = True,
        sensing: Encoders | None = None,
        discs: ArrayLike | None = None,
    ) -> None:
        """Start an episode of arm ``i`` at ``(q, q̇)`` and ``t = 0`` on ``path`` (totals cleared).

        ``torque_factor``, ``max_error`` (m): the termination bounds (``inf``: none); ``reward``:
        a :func:`pack_reward` row (``None``: reward 0); ``servo=False``: the pure law 6a;
        ``sensing``: the arm's observation is measured through these sensors (``None``: exact);
        ``discs``: the obstacles, ``(k, 3)`` of ``(x, z, ρ)`` m, ``k <= 2`` (``None``: none; a link
        touching one ends the episode, ``Status.CONTACT``).
        """
        self.q[i] = q
        self.qd[i] = qd
        self.t[i] = 0.0
        self.s[i] = 0.0
        self.status[i] = Status.OK
        self.path[i] = path.row
        self.paths[i] = path
        self.plants[i] = plant
        self.models[i] = controller.model
        self.controllers[i] = controller
        self.plant_rows[i] = self._pack(plant)
        self.model_rows[i] = self._pack(controller.model)
        self._place_controller(i, plant, controller, torque_factor, max_error, servo)
        self.reward[i] = self._no_reward if reward is None else reward
        self.totals[i] = self._fresh_totals
        place_sensors(self, i, sensing)
        place_discs(self, i, discs)
        if self._kernels is not None:
            b, j = divmod(i, self._kernels.BLOCK)
            rows = (
                self.plant_rows,
                self.model_rows,
                self.ctrl,
                self.path,
                self.reward,
                self.adapt,
                self.sense_rows,
                self.obstacle_rows,
            )
            self._blk_view[b, :, j] = np.concatenate([r[i] for r in rows])

    def _place_controller(
        self,
        i: int,
        plant: PumaParams,
        controller: Controller,
        torque_factor: float,
        max_error: float,
        servo: bool,
    ) -> None:
        """Arm ``i``'s controller row, adaptation row, controller state and torque law."""
        key = (id(controller), plant.joint_limits, torque_factor, max_error, servo)
        hit = self._ctrl_rows.get(key)
        if hit is None or hit[0] is not controller:
            hit = (
                controller,
                *pack_controller(controller, torque_factor, max_error, plant.joint_limits, servo),
            )
            self._ctrl_rows[key] = hit
        ctrl = hit[1]
        self.ctrl[i] = ctrl
        self.adapt[i] = hit[2]
        self.cstate[i] = controller.initial_state()
        mode = int(ctrl[CTRL.mode])
        if mode != self._modes[i] or self._mode is None:
            self._modes[i] = mode
            self._mode = None

    @property
    def mode(self) -> int:
        """The torque law of every arm (:class:`~redundant_env.layout.ControlMode`);
        :class:`ValueError` when the arms were placed with different laws."""
        if self._mode is None:
            modes = np.unique(self._modes)
            if len(modes) > 1:
                raise ValueError(
                    f"one engine runs one torque law for all its arms; placed: {sorted(modes.tolist())}"
                )
            self._mode = int(modes[0])
        return self._mode

    def step(
        self,
        speed: ArrayLike,
        active: NDArray[np.bool_] | None = None,
        noise: Array | None = None,
        law: SelfMotionLaw | None = None,
    ) -> Array:
        """Advance the ``active`` arms (default all) by ``n_sub`` control steps with the null-space
        speeds ``speed`` (rad/s, one per arm).

        Returns ``out``, the :data:`STEP` rows (a new array at every call, so views of it stay
        valid; inactive arms get zeros and their time), and fills :attr:`obs` for every arm at
        the measured state ``(q, q̇) + noise`` (``noise``: ``(n, 6)`` rad, rad/s; default none).
        A non-finite speed ends that arm's call with ``Status.NONFINITE`` and keeps its state.

        ``law`` (a :class:`~redundant_env.control.self_motion.SelfMotionLaw`: the gradient or
        the ANFIS law): the null-space speed is that
        law's, evaluated from the state at every control step, and ``speed`` is ignored; the
        step's ``self_motion`` is the law's speed at its last control step, its ``effort`` the
        mean over the control steps."""
        if law is not None and not isinstance(law, SelfMotionLaw):
            raise ValueError(f"law must be a SelfMotionLaw (GradientLaw, AnfisLaw) or None, got {law!r}")
        kind, lp = (0, _NO_LAW) if law is None else (law.kind, law.row)
        mode = self.mode
        self.s[:] = speed
        act = self._all_active if active is None else active
        self.out = np.empty((self.n, STEP.size))  # a fresh row block per call: results may be kept
        nz = self._zero_noise if noise is None else noise
        if self._kernels is not None:
            self._step_compiled(act, nz, kind, lp, mode)
        else:
            _numpy.step(self, act, nz, law)
        return self.out

    def _step_compiled(self, act: NDArray[np.bool_], noise: Array, kind: int, lp: Array, mode: int) -> None:
        """One call of the compiled step, serial or threaded (the chooser's pick, timed)."""
        assert self._kernels is not None
        c, chooser = self._kernels, self.kernel_threads
        threaded = chooser.pick()
        fn, name = (c.step_parallel, "step_parallel") if threaded else (c.step, "step")
        sensing, obstacles = bool(self.sensing_on.any()), bool(self.obstacles_on.any())
        args = (self._state, self.out, act, noise, self.n_sub, self.dt, kind, lp, mode, sensing, obstacles)
        warm = name in WARM
        if threaded:
            c.set_threads(chooser.threads)
        if chooser.fixed is not None and warm:  # a fixed kernel: nothing to measure
            fn(*args)
            return
        t0 = time.perf_counter()
        if warm:
            fn(*args)
        else:
            with first_call(name):
                fn(*args)
        chooser.record(time.perf_counter() - t0, counted=warm)

    def observe(self, noise: Array | None = None) -> Array:
        """The observation of every arm at its state (plus ``noise``), :data:`OBS_V2` rows (fills
        and returns :attr:`obs`); an arm with sensors is observed at its measurement."""
        q, qd, t = _numpy.measured(self)
        if noise is not None:
            q, qd = q + noise[:, :3], qd + noise[:, 3:]
        if self._kernels is not None:
            with first_call("observe"):
                self._kernels.observe(
                    np.ascontiguousarray(q), np.ascontiguousarray(qd), np.ascontiguousarray(t), self._blk,
                    self.obs_scale, self.obs,
                )  # fmt: skip
        else:
            self.obs[:] = _numpy.features(self, q, qd, t)
        return self.obs
