"""State of ``K`` arms advanced together: the compiled kernels or a pure-numpy fallback.

:class:`ArmBatch` is what both environments step. ``backend="numba"`` runs
:func:`redundant_env._kernels.advance`; ``backend="numpy"`` runs the same algorithm written with
the core's batched functions (:class:`~redundant_env.control.ComputedTorqueController`,
:func:`~redundant_env.simulate.rk4_step`). ``tests/test_env_kernels.py`` checks that the two
agree. Per control step ``k`` of an agent step, in this order:

1. controller at the measured state; a non-finite command ends the arm's step (status 3);
2. the step's metrics are accumulated (state before the step, torque during it);
3. a commanded torque beyond ``torque_factor`` times a limit (status 1) or a tracking error
   beyond ``max_error`` (status 2) ends it without integrating;
4. RK4 with the torque held; a non-finite result keeps the previous state (status 3); a joint
   outside the plant's limits ends it after the update (status 4).
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K
from .control import ComputedTorqueController
from .kinematics import kinematic_state
from .params import PumaParams
from .simulate import rk4_step
from .task import CircleTask

__all__ = ["OBS_SIZE", "ArmBatch", "resolve_backend"]

OBS_SIZE = 21


def resolve_backend(backend: str) -> str:
    """``"auto"`` -> ``"numba"`` when available, else ``"numpy"``; validates the name."""
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be 'auto', 'numba' or 'numpy', got {backend!r}")
    if backend == "auto":
        return "numba" if K.HAVE_NUMBA else "numpy"
    if backend == "numba" and not K.HAVE_NUMBA:
        raise ValueError("backend='numba' requested but numba is not available")
    return backend


class ArmBatch:
    """``K`` arms: state arrays, per-arm task, plant and controller, and the two backends."""

    def __init__(self, n: int, backend: str = "auto", parallel_threshold: int = 2 * K.BLOCK) -> None:
        self.n = n
        self.backend = resolve_backend(backend)
        self.parallel_threshold = parallel_threshold
        self.q = np.zeros((n, 3))
        self.qd = np.zeros((n, 3))
        self.t = np.zeros(n)
        self.s = np.zeros(n)
        self.task = np.zeros((n, 5))
        self.plant_rows = np.zeros((n, K.PARAM_SIZE))
        self.model_rows = np.zeros((n, K.PARAM_SIZE))
        self.ctrl_rows = np.zeros((n, K.CTRL_SIZE))
        self.metrics = np.zeros((n, K.METRIC_SIZE))
        self.status = np.zeros(n, dtype=np.int64)
        self.plants: list[PumaParams | None] = [None] * n
        self.controllers: list[ComputedTorqueController | None] = [None] * n
        self.tasks: list[CircleTask | None] = [None] * n
        self._cold = {"advance", "observe"} if self.backend == "numba" else set()  # first calls
        self._packed: dict[int, np.ndarray] = {}  # id(PumaParams) -> row, kept alive below
        self._keep: dict[int, object] = {}

    def _pack(self, p: PumaParams) -> np.ndarray:
        row = self._packed.get(id(p))
        if row is None:
            row = K.pack_params(p)
            self._packed[id(p)] = row
            self._keep[id(p)] = p
        return row

    def set_arm(
        self,
        i: int,
        q: np.ndarray,
        qd: np.ndarray,
        task: CircleTask,
        plant: PumaParams,
        controller: ComputedTorqueController,
        torque_factor: float,
        max_error: float,
    ) -> None:
        """Place arm ``i`` at ``(q, q̇)`` at ``t = 0`` on ``task``."""
        self.q[i] = q
        self.qd[i] = qd
        self.t[i] = 0.0
        self.s[i] = 0.0
        self.task[i] = K.task_row(task)
        self.tasks[i] = task
        self.plants[i] = plant
        self.controllers[i] = controller
        self.plant_rows[i] = self._pack(plant)
        self.model_rows[i] = self._pack(controller.model)
        c = controller
        self.ctrl_rows[i] = K.pack_controller(
            c.kp,
            c.kv,
            c.null_space_gain,
            c.dls_lambda_max,
            c.dls_threshold,
            c.saturate,
            torque_factor,
            max_error,
            plant.joint_limits,
        )

    # ------------------------------------------------------------------------------ advance
    def advance(self, n_sub: int, dt: float, active: np.ndarray) -> None:
        """Advance the active arms by ``n_sub`` control steps; fills ``metrics`` and ``status``."""
        if self.backend == "numba":
            fn = K.advance_parallel if self.n >= self.parallel_threshold else K.advance
            args = (
                self.q,
                self.qd,
                self.t,
                self.s,
                self.task,
                self.plant_rows,
                self.model_rows,
                self.ctrl_rows,
                n_sub,
                dt,
                active,
                self.metrics,
                self.status,
            )
            if "advance" in self._cold:
                with K.first_call("advance_parallel" if fn is K.advance_parallel else "advance"):
                    fn(*args)
                self._cold.discard("advance")
            else:
                fn(*args)
        else:
            self._advance_numpy(n_sub, dt, active)

    def _advance_numpy(self, n_sub: int, dt: float, active: np.ndarray) -> None:
        groups: dict[tuple[int, int], list[int]] = {}
        for i in np.flatnonzero(active):
            groups.setdefault((id(self.plants[i]), id(self.controllers[i])), []).append(int(i))
        for idx_list in groups.values():
            idx = np.array(idx_list)
            plant = self.plants[idx[0]]
            ctrl = self.controllers[idx[0]]
            assert plant is not None and ctrl is not None
            C = self.ctrl_rows[idx[0]]
            factor, max_e = C[6], C[7]
            lo, hi = C[8:11], C[11:14]
            lim = np.array(ctrl.model.torque_limits)
            q, qd, t = self.q[idx].copy(), self.qd[idx].copy(), self.t[idx].copy()
            s, tk = self.s[idx], self.task[idx]
            m = np.zeros((len(idx), K.METRIC_SIZE))
            m[:, 12] = np.inf
            st = np.zeros(len(idx), dtype=np.int64)
            alive = np.ones(len(idx), dtype=bool)
            for _ in range(n_sub):
                a = np.flatnonzero(alive)
                if a.size == 0:
                    break
                th = tk[a, 4] + tk[a, 3] * t[a]
                r, om = tk[a, 2:3], tk[a, 3:4]
                cs = np.stack([np.cos(th), np.sin(th)], axis=-1)
                sn = np.stack([-np.sin(th), np.cos(th)], axis=-1)
                x_d = tk[a, 0:2] + r * cs
                out = ctrl.command(q[a], qd[a], x_d, r * om * sn, -r * om * om * cs, s[a])
                tc, ta = out.tau_cmd, out.tau
                fin = np.all(np.isfinite(tc), axis=1)
                st[a[~fin]] = K.STATUS_NONFINITE
                alive[a[~fin]] = False
                a, tc, ta = a[fin], tc[fin], ta[fin]
                e = (x_d - out.state.x)[fin]
                h = out.state.h[fin]
                m[a, 0:3] += np.abs(ta)
                m[a, 3] += np.sum((ta / lim) ** 2, axis=1) / 3.0
                m[a, 4:7] = np.maximum(m[a, 4:7], np.abs(tc))
                m[a, 7] += np.any(ta != tc, axis=1)
                m[a, 8:10] += np.abs(e)
                e2 = np.sum(e * e, axis=1)
                m[a, 10] += e2
                m[a, 11] = np.maximum(m[a, 11], np.sqrt(e2))
                m[a, 12] = np.minimum(m[a, 12], h)
                m[a, 13] += 1.0
                over = np.any(np.abs(tc) > factor * lim, axis=1)
                st[a[over]] = K.STATUS_TORQUE
                far = ~over & (e2 > max_e * max_e)
                st[a[far]] = K.STATUS_TRACKING
                stop = over | far
                alive[a[stop]] = False
                a, ta = a[~stop], ta[~stop]
                if a.size == 0:
                    continue
                qn, qdn = rk4_step(q[a], qd[a], ta, dt, plant)
                fin = np.all(np.isfinite(qn), axis=1) & np.all(np.isfinite(qdn), axis=1)
                st[a[~fin]] = K.STATUS_NONFINITE
                alive[a[~fin]] = False
                a, qn, qdn = a[fin], qn[fin], qdn[fin]
                q[a], qd[a] = qn, qdn
                t[a] += dt
                outside = np.any((qn < lo) | (qn > hi), axis=1)
                st[a[outside]] = K.STATUS_JOINT_LIMIT
                alive[a[outside]] = False
            m[m[:, 13] == 0.0, 12] = 0.0  # no control step ran: no h to report
            self.q[idx], self.qd[idx], self.t[idx] = q, qd, t
            self.metrics[idx] = m
            self.status[idx] = st

    # ------------------------------------------------------------------------------ observe
    def observe(self, q: np.ndarray | None = None, qd: np.ndarray | None = None) -> np.ndarray:
        """The raw observation features (SI units) of every arm, ``(K, 21)`` float64; ``q``,
        ``q̇`` default to the true state (pass noisy measurements to observe those)."""
        q = self.q if q is None else q
        qd = self.qd if qd is None else qd
        out = np.empty((self.n, OBS_SIZE))
        if self.backend == "numba":
            if "observe" in self._cold:
                with K.first_call("observe"):
                    K.observe(q, qd, self.t, self.task, self.model_rows, out)
                self._cold.discard("observe")
            else:
                K.observe(q, qd, self.t, self.task, self.model_rows, out)
            return out
        groups: dict[int, list[int]] = {}
        for i in range(self.n):
            groups.setdefault(id(self.controllers[i].model), []).append(i)  # type: ignore[union-attr]
        for idx_list in groups.values():
            idx = np.array(idx_list)
            ctrl = self.controllers[idx[0]]
            assert ctrl is not None  # every arm is placed before it is observed
            model = ctrl.model
            st = kinematic_state(q[idx], qd[idx], model)
            tk = self.task[idx]
            th = tk[:, 4] + tk[:, 3] * self.t[idx]
            r, om = tk[:, 2], tk[:, 3]
            x_d = tk[:, 0:2] + r[:, None] * np.stack([np.cos(th), np.sin(th)], axis=-1)
            v_d = (r * om)[:, None] * np.stack([-np.sin(th), np.cos(th)], axis=-1)
            o = out[idx]
            o[:, 0:3] = np.sin(q[idx])
            o[:, 3:6] = np.cos(q[idx])
            o[:, 6:9] = qd[idx]
            o[:, 9:11] = x_d - st.x
            o[:, 11:13] = v_d - st.xd
            o[:, 13] = np.sin(th)
            o[:, 14] = np.cos(th)
            o[:, 15] = st.h
            o[:, 16:19] = st.n
            o[:, 19] = np.einsum("ki,ki->k", st.n, st.grad_h)
            o[:, 20] = np.einsum("ki,ki->k", st.n, qd[idx])
            out[idx] = o
        return out
