"""The numpy reference backend of the engine: the same step as :mod:`._compiled`, written with
the core's batched functions (:class:`~redundant_env.control.computed_torque.ComputedTorqueController`,
:func:`~redundant_env.robot.dynamics.forward_dynamics`, :func:`~redundant_env.engine.paths.evaluate`). It runs
without numba; ``tests/test_engine.py`` compares the two backends field by field.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..control.self_motion import SelfMotionLaw, joint_range
from ..layout import (
    CTRL,
    METRIC_MAXES,
    METRICS,
    OBS_V2,
    PREVIEW_DT,
    PREVIEW_STEPS,
    REWARD,
    REWARD_TERMS,
    SENSE,
    SENSOR,
    STEP,
    Status,
    indices,
)
from ..robot.dynamics import forward_dynamics, gravity_torque
from ..robot.kinematics import jacobian, kinematic_state, pseudo_inverse
from ..robot.obstacles import MAX_DISCS, clearance
from ..robot.params import PumaParams
from .paths import evaluate, phase

if TYPE_CHECKING:
    from . import Engine

__all__ = ["barrier", "features", "joint_range", "resolved_rate", "rk4_step", "step"]

Array = NDArray[np.float64]
_SUMS_MAX = indices(METRICS, METRIC_MAXES)


def rk4_step(q: Array, qd: Array, tau: Array, dt: float, params: PumaParams) -> tuple[Array, Array]:
    """One classical RK4 step of ``q̈ = FD(q, q̇, tau)`` with ``tau`` held (batched)."""

    def f(qq: Array, vv: Array) -> Array:
        return forward_dynamics(qq, vv, tau, params)

    a1 = f(q, qd)
    q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
    a2 = f(q2, v2)
    q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
    a3 = f(q3, v3)
    q4, v4 = q + dt * v3, qd + dt * a3
    a4 = f(q4, v4)
    q_next = q + dt / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
    qd_next = qd + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, qd_next


def barrier(u: Array, start: Array | float) -> Array:
    """Joint-limit nearness ``(max(0, |u| − start) / (1 − start))²`` (0 inside, 1 at the limit)."""
    d = np.maximum(np.abs(u) - start, 0.0) / (1.0 - start)
    return d * d


def step(eng: Engine, active: NDArray[np.bool_], noise: Array, law: SelfMotionLaw | None = None) -> None:
    """Advance the active arms of ``eng`` by ``eng.n_sub`` control steps (see :mod:`._compiled`
    for the order of the checks); write ``eng.out``, ``eng.obs``, the totals and the status.
    ``law``: a self-motion law evaluated at every control step (``None``: the speeds)."""
    dt, eng.out[~active] = eng.dt, 0.0
    eng.out[~active, STEP.t] = eng.t[~active]
    for servo, idx in _groups(eng, active):
        plant, ctrl = eng.plants[idx[0]], eng.controllers[idx[0]]
        assert plant is not None and ctrl is not None
        C = eng.ctrl[idx[0]]
        factor, max_e = C[CTRL.torque_factor], C[CTRL.max_error]
        lo, hi = C[CTRL.q_lo], C[CTRL.q_hi]
        lim = np.array(ctrl.model.torque_limits)
        lstart = eng.reward[idx, REWARD.lim_start][:, None]
        q, qd, t, cs = eng.q[idx].copy(), eng.qd[idx].copy(), eng.t[idx].copy(), eng.cstate[idx].copy()
        s, rows = eng.s[idx].copy(), eng.path[idx]
        s_max = eng.reward[idx, REWARD.s_max]
        m = np.zeros((len(idx), METRICS.size))
        m[:, METRICS.h_min] = np.inf
        history = []  # the state after each control step, for the sensors
        probe = np.zeros((len(idx), 11))
        st = np.zeros(len(idx), dtype=np.int64)
        alive = np.ones(len(idx), dtype=bool)
        for _ in range(eng.n_sub):
            _contact(eng, idx, q, plant, st, alive, m)  # with obstacles: contact ends an arm
            a = np.flatnonzero(alive)
            if a.size == 0:
                break
            x_d, v_d, a_d = evaluate(rows[a], t[a])
            if law is not None:  # before the step, for every running arm (as the compiled law)
                s[a] = law.speed(q[a], ctrl.model, lo, hi)
                m[a, METRICS.effort] += (s[a] / s_max[a]) ** 2
            out = ctrl.command(q[a], qd[a], x_d, v_d, a_d, s[a] if servo else None, cstate=cs[a], dt=dt)
            tc, ta = out.tau_cmd, out.tau
            fin = np.all(np.isfinite(tc), axis=1)
            st[a[~fin]] = Status.NONFINITE
            alive[a[~fin]] = False
            assert out.cstate is not None
            cs[a[fin]] = out.cstate[fin]  # the controller's state advances with each step that counts
            a, tc, ta = a[fin], tc[fin], ta[fin]
            x, x_d = out.state.x[fin], x_d[fin]
            h = out.state.h[fin]
            e2 = _accumulate(m, a, ta, tc, x_d - x, h, q[a], plant, lim, (lo, hi, lstart[a]))
            probe[a] = np.concatenate([ta, tc, x, x_d, h[:, None]], axis=1)
            over = np.any(np.abs(tc) > factor * lim, axis=1)
            st[a[over]] = Status.TORQUE
            far = ~over & (e2 > max_e * max_e)
            st[a[far]] = Status.TRACKING
            stop = over | far
            alive[a[stop]] = False
            a, ta = a[~stop], ta[~stop]
            if a.size:
                _integrate(a, ta, (q, qd, t), dt, plant, (lo, hi), st, alive)
            history.append((q.copy(), qd.copy(), t.copy()))
        _sense(eng, idx, history, (q, qd, t))
        eng.q[idx], eng.qd[idx], eng.t[idx] = q, qd, t
        eng.cstate[idx] = cs
        eng.status[idx] = st
        _results(eng, idx, m, st, probe, s if law is not None else None)
    _observe(eng, noise)


def measured(eng: Engine) -> tuple[Array, Array, Array]:
    """``(q, q̇, t)`` of every arm as its observation sees it: its sensors' measurement, or its
    state where it has none."""
    q, qd, t = eng.q, eng.qd, eng.t
    if eng.sensing_on.any():
        on = eng.sensing_on[:, None]
        q = np.where(on, eng.sensor[:, SENSOR.q_meas], q)
        qd = np.where(on, eng.sensor[:, SENSOR.v_meas], qd)
        t = np.where(eng.sensing_on, eng.sensor[:, SENSOR.t_meas], t)
    return q, qd, t


def _observe(eng: Engine, noise: Array) -> None:
    """``eng.obs`` at every arm's measurement plus ``noise``."""
    q, qd, t = measured(eng)
    eng.obs[:] = features(eng, q + noise[:, :3], qd + noise[:, 3:], t)


def _sense(
    eng: Engine,
    idx: NDArray[np.intp],
    history: list[tuple[Array, Array, Array]],
    last: tuple[Array, Array, Array],
) -> None:
    """The sensors of arms ``idx`` through the states after each control step (``history``; a
    stopped arm holds ``last`` for the call's remaining steps): the arithmetic of the compiled
    ``_block_sense``, arm by arm."""
    if not eng.sensing_on.any():
        return
    history = history + [history[-1] if history else last] * (eng.n_sub - len(history))
    rows, sv = eng.sense_rows[idx], eng.sensor[idx]
    on = rows[:, SENSE.on] > 0.5
    r, a, lat = rows[:, SENSE.resolution, None], rows[:, SENSE.alpha, None], rows[:, SENSE.latency]
    rr = np.where(r > 0.0, r, 1.0)
    for k, (q, qd, t) in enumerate(history):
        qm = np.where(r > 0.0, rr * np.floor(q / rr + 0.5), q)
        vf = sv[:, SENSOR.v] + a * ((qm - sv[:, SENSOR.count]) / eng.dt - sv[:, SENSOR.v])
        sv[:, SENSOR.count], sv[:, SENSOR.v] = qm, vf
        take = float(k) == float(eng.n_sub - 1) - lat
        sv[take, SENSOR.q_meas] = np.where(on[:, None], qm, q)[take]
        sv[take, SENSOR.v_meas] = np.where(on[:, None], vf, qd)[take]
        sv[take, SENSOR.t_meas] = t[take]
    eng.sensor[idx] = sv


def _contact(
    eng: Engine,
    idx: NDArray[np.intp],
    q: Array,
    plant: PumaParams,
    st: NDArray[np.int64],
    alive: NDArray[np.bool_],
    m: Array,
) -> None:
    """The compiled ``_block_clearance`` for the running arms of ``idx`` (their ``q``): contact
    ends an arm (``CONTACT``), the others add the clearance barrier to their sum (none without
    obstacles)."""
    a = np.flatnonzero(alive)
    if a.size == 0 or not eng.obstacles_on.any():
        return
    discs = eng.obstacle_rows[idx[a]].reshape(-1, MAX_DISCS, 3)
    c = clearance(q[a], discs, plant)[0]
    cs = eng.reward[idx[a], REWARD.clear_start]
    u = np.where(cs > 0.0, np.maximum(1.0 - c / np.where(cs > 0.0, cs, 1.0), 0.0), 0.0)
    hit = c <= 0.0
    st[a[hit]] = Status.CONTACT
    alive[a[hit]] = False
    m[a[~hit], METRICS.clearance] += (u * u)[~hit]


def _groups(eng: Engine, active: NDArray[np.bool_]) -> list[tuple[bool, NDArray[np.intp]]]:
    """The active arms in groups that share a plant, a controller and the servo's state:
    ``(servo, arm indices)``, in the order of their first arm."""
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for i in np.flatnonzero(active):
        servo = bool(eng.ctrl[i, CTRL.kn] > 0.0)
        groups.setdefault((id(eng.plants[i]), id(eng.controllers[i]), servo), []).append(int(i))
    return [(servo, np.array(idx)) for (_, _, servo), idx in groups.items()]


def _integrate(
    a: NDArray[np.intp],
    ta: Array,
    state: tuple[Array, Array, Array],
    dt: float,
    plant: PumaParams,
    limits: tuple[Array, Array],
    st: NDArray[np.int64],
    alive: NDArray[np.bool_],
) -> None:
    """One RK4 step of the arms ``a`` under the torques ``ta`` (N·m), in place in ``state``
    ``(q, q̇, t)``; an arm whose new state is not finite keeps its old one and ends
    (``NONFINITE``), one that leaves its joint range ends after the step (``JOINT_LIMIT``)."""
    q, qd, t = state
    lo, hi = limits
    qn, qdn = rk4_step(q[a], qd[a], ta, dt, plant)
    fin = np.all(np.isfinite(qn), axis=1) & np.all(np.isfinite(qdn), axis=1)
    st[a[~fin]] = Status.NONFINITE
    alive[a[~fin]] = False
    a, qn, qdn = a[fin], qn[fin], qdn[fin]
    q[a], qd[a] = qn, qdn
    t[a] += dt
    outside = np.any((qn < lo) | (qn > hi), axis=1)
    st[a[outside]] = Status.JOINT_LIMIT
    alive[a[outside]] = False


def _accumulate(
    m: Array,
    a: NDArray[np.intp],
    ta: Array,
    tc: Array,
    e: Array,
    h: Array,
    q: Array,
    plant: PumaParams,
    lim: Array,
    limits: tuple[Array, Array, Array],
) -> Array:
    """Add one control step of the arms ``a`` to their sums ``m`` (:data:`METRICS`): applied and
    commanded torque ``ta``, ``tc`` (N·m), task error ``e`` (m), ``h`` (m²) at ``q`` (rad), with
    the actuator limits ``lim`` and the joint limits and barrier start ``limits``; returns
    ``|e|²`` (m²)."""
    lo, hi, lstart = limits
    m[a, METRICS.abs_tau] += np.abs(ta)
    m[a, METRICS.tau_norm_sq] += np.sum((ta / lim) ** 2, axis=1) / 3.0
    m[a, METRICS.tau_cmd_peak] = np.maximum(m[a, METRICS.tau_cmd_peak], np.abs(tc))
    m[a, METRICS.saturated_steps] += np.any(ta != tc, axis=1)
    m[a, METRICS.abs_e] += np.abs(e)
    e2 = np.sum(e * e, axis=1)
    m[a, METRICS.e_sq] += e2
    m[a, METRICS.e_max] = np.maximum(m[a, METRICS.e_max], np.sqrt(e2))
    m[a, METRICS.h_min] = np.minimum(m[a, METRICS.h_min], h)
    m[a, METRICS.steps] += 1.0
    m[a, METRICS.tau_dyn_sq] += np.sum(((ta - gravity_torque(q, plant)) / lim) ** 2, axis=1) / 3.0
    m[a, METRICS.limit] += np.sum(barrier(joint_range(q, lo, hi), lstart), axis=1) / 3.0
    return e2


def _results(
    eng: Engine, idx: NDArray[np.intp], m: Array, st: NDArray[np.int64], probe: Array, law_s: Array | None
) -> None:
    """The :data:`STEP` rows, rewards and episode totals of the arms ``idx`` from their sums
    (``law_s``: a law's speeds at the last control step, its effort already summed in ``m``)."""
    n = m[:, METRICS.steps]
    nn = n + (n == 0.0)
    h_min = np.where(n > 0.0, m[:, METRICS.h_min], 0.0)
    o = np.zeros((len(idx), STEP.size))
    o[:, STEP.tau_mean_abs] = m[:, METRICS.abs_tau] / nn[:, None]
    o[:, STEP.tau_cmd_peak] = m[:, METRICS.tau_cmd_peak]
    o[:, STEP.tau_norm_sq] = m[:, METRICS.tau_norm_sq] / nn
    o[:, STEP.saturated_steps] = m[:, METRICS.saturated_steps]
    o[:, STEP.e_mean_abs] = m[:, METRICS.abs_e] / nn[:, None]
    o[:, STEP.e_sq_mean] = m[:, METRICS.e_sq] / nn
    o[:, STEP.e_max] = m[:, METRICS.e_max]
    o[:, STEP.h_min] = h_min
    o[:, STEP.control_steps] = n
    R = eng.reward[idx]
    if law_s is None:
        with np.errstate(invalid="ignore", over="ignore"):
            ef = (eng.s[idx] / R[:, REWARD.s_max]) ** 2
        ef = np.where(np.isfinite(ef), ef, 0.0)  # a non-finite speed ran no step
        m[:, METRICS.effort] = ef * n
    else:
        ef = m[:, METRICS.effort] / nn
    o[:, STEP.tau_dyn_sq] = m[:, METRICS.tau_dyn_sq] / nn
    o[:, STEP.limit] = m[:, METRICS.limit] / nn
    o[:, STEP.effort] = ef
    o[:, STEP.clearance] = m[:, METRICS.clearance] / nn
    terms = (  # the reward's weighted terms (REWARD_TERMS), then their sum
        R[:, REWARD.w_h] * np.minimum(h_min / R[:, REWARD.h_safe], 1.0),
        -R[:, REWARD.w_e] * (np.sqrt(o[:, STEP.e_sq_mean]) * 1e3),
        -R[:, REWARD.w_tau] * o[:, STEP.tau_norm_sq],
        -R[:, REWARD.penalty] * (st != 0),
        -R[:, REWARD.w_dyn] * o[:, STEP.tau_dyn_sq],
        -R[:, REWARD.w_s] * ef,
        -R[:, REWARD.w_lim] * o[:, STEP.limit],
        -R[:, REWARD.w_clear] * o[:, STEP.clearance],
    )
    rw = np.zeros(len(idx))
    for name, term in zip(REWARD_TERMS, terms, strict=True):
        o[:, STEP.start(name)] = term
        rw += term
    o[:, STEP.reward] = rw
    o[:, STEP.status] = st
    o[:, STEP.t] = eng.t[idx]
    o[:, STEP.self_motion] = eng.s[idx] if law_s is None else law_s
    o[:, STEP.start("tau") : STEP.h + 1] = probe
    eng.out[idx] = o
    tot = eng.totals[idx]
    mx = list(_SUMS_MAX)
    summed = tot + m
    summed[:, mx] = np.maximum(tot[:, mx], m[:, mx])
    summed[:, METRICS.h_min] = np.minimum(tot[:, METRICS.h_min], m[:, METRICS.h_min])
    eng.totals[idx] = summed


def features(eng: Engine, q: Array, qd: Array, t: Array | None = None) -> Array:
    """The observation (documented units, :data:`OBS_V2`) of every arm of ``eng`` at ``(q, q̇)``
    and the time ``t`` (s; default the arms' own)."""
    out = np.empty((eng.n, OBS_V2.size))
    OBS = OBS_V2
    t = eng.t if t is None else t
    groups: dict[int, list[int]] = {}
    for i in range(eng.n):
        groups.setdefault(id(eng.models[i]), []).append(i)
    for idx_list in groups.values():
        idx = np.array(idx_list)
        model = eng.models[idx[0]]
        assert model is not None  # every arm is placed before it is observed
        st = kinematic_state(q[idx], qd[idx], model)
        x_d, v_d, _ = evaluate(eng.path[idx], t[idx])
        th = phase(eng.path[idx], t[idx])
        o = out[idx]
        o[:, OBS.sin_q] = np.sin(q[idx])
        o[:, OBS.cos_q] = np.cos(q[idx])
        o[:, OBS.qd] = qd[idx]
        o[:, OBS.e] = x_d - st.x
        o[:, OBS.e_dot] = v_d - st.xd
        o[:, OBS.sin_phase] = np.sin(th)
        o[:, OBS.cos_phase] = np.cos(th)
        o[:, OBS.h] = st.h
        o[:, OBS.n] = st.n
        o[:, OBS.n_grad_h] = np.einsum("ki,ki->k", st.n, st.grad_h)
        o[:, OBS.n_qd] = np.einsum("ki,ki->k", st.n, qd[idx])
        o[:, OBS.q_range] = joint_range(q[idx], eng.ctrl[idx][:, CTRL.q_lo], eng.ctrl[idx][:, CTRL.q_hi])
        for k in range(PREVIEW_STEPS):
            ahead = evaluate(eng.path[idx], t[idx] + (k + 1.0) * PREVIEW_DT)[0]
            o[:, OBS.preview.start + 2 * k : OBS.preview.start + 2 * k + 2] = ahead
        discs = eng.obstacle_rows[idx]
        c, grad = clearance(q[idx], discs.reshape(-1, MAX_DISCS, 3), model)
        o[:, OBS.clearance] = c
        o[:, OBS.n_grad_clearance] = np.einsum("ki,ki->k", st.n, grad)
        o[:, OBS.discs] = discs
        out[idx] = o
    return out * eng.obs_scale


def resolved_rate(q: Array, t0: float, h: float, n_steps: int, path_row: Array, params: PumaParams) -> Array:
    """Integrate ``q̇ = J⁺ ẋ_d(t)`` from ``t0`` by ``n_steps`` RK4 steps of ``h`` (may be < 0)."""

    def qdot(t: float, qq: Array) -> Array:
        _, xd, _ = evaluate(path_row, t)
        return pseudo_inverse(jacobian(qq, params)) @ xd

    q = np.array(q, dtype=float)
    t = t0
    for _ in range(n_steps):
        k1 = qdot(t, q)
        k2 = qdot(t + h / 2, q + h / 2 * k1)
        k3 = qdot(t + h / 2, q + h / 2 * k2)
        k4 = qdot(t + h, q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return q
