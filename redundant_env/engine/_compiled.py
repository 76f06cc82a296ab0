"""The compiled backend of the engine (numba): the per-arm step, the observation, the rollout
of the resolved-rate start construction.

One call of :func:`step` advances ``K`` independent arms by ``n_sub`` control steps of ``dt``;
per control step, in this order (the order of :mod:`._numpy`, the reference):

1. the controller at the state: computed torque (:func:`._scalar.control`, inside the step's
   loop) or, in a loop of its own before it, computed torque with integral action or the
   adaptive law (:func:`._adaptive.adaptive_control`), which also advance the controller's
   state (the error integral, the estimate) where the command is finite; a non-finite command
   ends the arm's call (status ``NONFINITE``) before any metric counts;
2. the step's metrics are accumulated (state before the step, torque during it);
3. a commanded torque beyond ``torque_factor`` times a limit (``TORQUE``) or a tracking error
   beyond ``max_error`` (``TRACKING``) ends it without integrating;
4. RK4 with the torque held; a non-finite result keeps the previous state (``NONFINITE``); a
   joint outside the plant's limits ends it after the update (``JOINT_LIMIT``).
(Before step 1, where an arm has obstacles, its clearance at the state is computed
(:func:`_block_clearance`): in contact (``CONTACT``) it ends there, else the clearance
barrier of the state is summed.)

5. where an arm has sensors (``RedundantPuma-v2``), its encoders read the new state, the
   difference of the counts is filtered into the measured velocity, and the measurement the
   observation is computed at is kept at its latency (:func:`_block_sense`).

Then each arm's results (:data:`~redundant_env.layout.STEP`: means, reward, status, the last
control step's torques and points) and its observation (:data:`~redundant_env.layout.OBS_V2`,
at the measurement where the arm has sensors) are written, and the call's sums are added to
the arm's episode totals.

The arms are advanced in blocks of :data:`BLOCK` by a loop that LLVM vectorises across arms
(SIMD: 4 arms per instruction with AVX2): the block's state and parameters sit in one scratch
array with a compile-time row stride, and the loop body has no branches and no libm calls. An
arm computes the same bits in a SIMD lane as in the scalar remainder loop, so a vector env
reproduces single envs exactly (tested).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..layout import (
    ADAPT,
    CSTATE,
    CTRL,
    METRIC_MAXES,
    METRIC_SUMS,
    METRICS,
    OBS_V2,
    OBSTACLES,
    PARAMS,
    PATH,
    REWARD,
    REWARD_TERMS,
    SENSE,
    SENSOR,
    STEP,
    Status,
    indices,
)
from ..robot.obstacles import CLEARANCE_CAP
from ._adaptive import adaptive_control
from ._clearance import clearance, obstacle_features
from ._jit import ijit, pjit, prange, vjit
from ._jit import set_threads as set_threads  # the engine sets the threaded kernel's width
from ._loaders import BLOCK, ld_ctrl, ld_estimate, ld_params, ld_path, st_features
from ._scalar import (
    barrier,
    control,
    features,
    finite,
    forward_dynamics,
    gravity,
    joint_range,
    kin,
    path,
    solve_rows,
    trig,
)
from .laws import anfis_speed, gradient_speed

NP, NC, NT, NR, NM, NO = PARAMS.size, CTRL.size, PATH.size, REWARD.size, METRICS.size, OBS_V2.size
NA, NX, NSE, NSN, NOB = ADAPT.size, CSTATE.size, SENSE.size, SENSOR.size, OBSTACLES.size
# parameter rows of a block (stride BLOCK), kept by the engine between calls (:data:`PARAM_ROWS`)
_BP = 0  # plant row
_BMD = _BP + NP  # controller's model row
_BC = _BMD + NP  # controller row
_BTK = _BC + NC  # path row
_BRW = _BTK + NT  # reward row
_BAD = _BRW + NR  # adaptation row (box and gains of the adaptive law)
_BSE = _BAD + NA  # sensing row (layout.SENSE)
_BOB = _BSE + NSE  # obstacle row (layout.OBSTACLES)
PARAM_ROWS = _BOB + NOB
# scratch rows of a block (stride BLOCK), per call
_RQ = 0  # q (3)
_RV = 3  # q̇ (3)
_RT = 6  # t
_RS = 7  # self-motion speed s
_RST = 8  # status: 0 running, > 0 ended in this call (a layout.Status code), -1 inactive arm
#: the status codes as the rows hold them (floats; compile-time constants of the kernels)
_ST_OK, _ST_TORQUE, _ST_TRACKING = float(Status.OK), float(Status.TORQUE), float(Status.TRACKING)
_ST_NONFINITE, _ST_JOINT_LIMIT = float(Status.NONFINITE), float(Status.JOINT_LIMIT)
_ST_CONTACT = float(Status.CONTACT)
_INACTIVE = -1.0  # an arm this call does not run
_RM = 9  # metric sums of this call
_RPR = _RM + NM  # the last control step: τ (3), τ_cmd (3), x (2), x_d (2), h
_RNZ = _RPR + 11  # measurement noise of the observation: q (3), q̇ (3)
_ROB = _RNZ + 6  # the observation's SI features (NO)
_RX = _ROB + NO  # the controller's state (CSTATE): error integral (2), estimate θ̂ (11)
_RCO = _RX + NX  # a separate control loop's outputs: τ_cmd (3), e (2), h, x (2), x_d (2)
_RSN = _RCO + 10  # the sensors' state (layout.SENSOR)
_NROWS = _RSN + NSN
_SN_C, _SN_V = _RSN + SENSOR.start("count"), _RSN + SENSOR.start("v")
_SN_QM, _SN_VM, _SN_TM = _RSN + SENSOR.start("q_meas"), _RSN + SENSOR.start("v_meas"), _RSN + SENSOR.t_meas


# named indices (compile-time constants)
_SAT, _TF, _ME = CTRL.saturate, CTRL.torque_factor, CTRL.max_error
_KI, _IMAX, _KN = CTRL.ki, CTRL.i_max, CTRL.kn
_XI, _XT, _XSF = CSTATE.start("integral"), CSTATE.start("theta"), CSTATE.s_ref
_ALO, _AHI, _AG = ADAPT.start("lo"), ADAPT.start("hi"), ADAPT.start("gamma")
_QLO, _QHI = CTRL.start("q_lo"), CTRL.start("q_hi")
_TLIM = PARAMS.start("torque_limit")
_M_TAU, _M_TN, _M_PK, _M_SAT = (
    METRICS.start("abs_tau"),
    METRICS.tau_norm_sq,
    METRICS.start("tau_cmd_peak"),
    METRICS.saturated_steps,
)
_M_E, _M_E2, _M_EMAX, _M_H, _M_N = (
    METRICS.start("abs_e"),
    METRICS.e_sq,
    METRICS.e_max,
    METRICS.h_min,
    METRICS.steps,
)
_M_TD, _M_LIM, _M_EF, _M_CL = METRICS.tau_dyn_sq, METRICS.limit, METRICS.effort, METRICS.clearance
#: metric fields that add up over calls, and those that are maxima (h_min is the minimum)
_SUMS = indices(METRICS, METRIC_SUMS)
_MAXES = indices(METRICS, METRIC_MAXES)
_W_H, _W_HS, _W_E, _W_T, _W_P = REWARD.w_h, REWARD.h_safe, REWARD.w_e, REWARD.w_tau, REWARD.penalty
_W_D, _W_S, _W_SM, _W_L, _W_LS = REWARD.w_dyn, REWARD.w_s, REWARD.s_max, REWARD.w_lim, REWARD.lim_start
_W_C, _W_CS = REWARD.w_clear, REWARD.clear_start
_ON, _OCL = OBS_V2.start("n"), OBS_V2.start("clearance")  # the observation's n, its obstacle fields
assert NO - _OCL == 8 and OBS_V2.names[-3:] == ("clearance", "n_grad_clearance", "discs")
_CAP = CLEARANCE_CAP


@vjit
def _block_step(W, Pb, nb, dt):
    """One control step of computed torque for the arms ``0 .. nb-1`` of a block (scratch
    ``W``, parameters ``Pb``), masked per arm by its status; branch-free so that it vectorises."""
    B = BLOCK
    for j in range(nb):
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        v1, v2, v3 = W[_RV * B + j], W[(_RV + 1) * B + j], W[(_RV + 2) * B + j]
        ti = W[_RT * B + j]
        M = ld_params(Pb, _BMD * B + j)
        C = ld_ctrl(Pb, _BC * B + j)
        T = ld_path(Pb, _BTK * B + j)
        C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
        tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz = control(
            C1, S1, C2, S2, C3, S3, v1, v2, v3, ti, T, M, C, W[_RS * B + j], 0.0, 0.0
        )
        _advance_arm(
            W, Pb, j, dt, q1, q2, q3, v1, v2, v3, ti, C1, S1, C2, S2, C3, S3, tc1, tc2, tc3, ex, ez, h, x, z,
            xdx, xdz,
        )  # fmt: skip


@vjit
def _block_step_given(W, Pb, nb, dt):
    """:func:`_block_step` with the command of a separate control loop (scratch rows ``_RCO``)."""
    B = BLOCK
    for j in range(nb):
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        v1, v2, v3 = W[_RV * B + j], W[(_RV + 1) * B + j], W[(_RV + 2) * B + j]
        C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
        o = _RCO * B + j
        _advance_arm(
            W, Pb, j, dt, q1, q2, q3, v1, v2, v3, W[_RT * B + j], C1, S1, C2, S2, C3, S3, W[o], W[o + B],
            W[o + 2 * B], W[o + 3 * B], W[o + 4 * B], W[o + 5 * B], W[o + 6 * B], W[o + 7 * B], W[o + 8 * B],
            W[o + 9 * B],
        )  # fmt: skip


@vjit
def _control_integral(W, Pb, nb, dt):
    """Computed torque with integral action for the running arms of a block: the command into
    the rows ``_RCO`` and the error integral advanced (held while the torque saturates,
    clipped at ``±i_max``) where the command is finite."""
    B = BLOCK
    for j in range(nb):
        alive = W[_RST * B + j] == _ST_OK
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        v1, v2, v3 = W[_RV * B + j], W[(_RV + 1) * B + j], W[(_RV + 2) * B + j]
        M = ld_params(Pb, _BMD * B + j)
        C = ld_ctrl(Pb, _BC * B + j)
        C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
        ix, iz = W[(_RX + _XI) * B + j], W[(_RX + _XI + 1) * B + j]
        ki = C[_KI]
        tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz = control(
            C1, S1, C2, S2, C3, S3, v1, v2, v3, W[_RT * B + j], ld_path(Pb, _BTK * B + j), M, C,
            W[_RS * B + j], ki * ix, ki * iz,
        )  # fmt: skip
        L1, L2, L3 = M[_TLIM], M[_TLIM + 1], M[_TLIM + 2]
        held = (abs(tc1) > L1) | (abs(tc2) > L2) | (abs(tc3) > L3)
        held = held & (C[_SAT] > 0.5)
        keep = alive & finite(tc1) & finite(tc2) & finite(tc3)
        im = C[_IMAX]
        nx = min(max(ix + (0.0 if held else dt * ex), -im), im)
        nz = min(max(iz + (0.0 if held else dt * ez), -im), im)
        W[(_RX + _XI) * B + j] = nx if keep else ix
        W[(_RX + _XI + 1) * B + j] = nz if keep else iz
        _put_command(W, j, tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz)


@vjit
def _control_adaptive(W, Pb, nb, dt):
    """The adaptive law for the running arms of a block: the command into the rows ``_RCO`` and
    the estimate advanced by one projected Euler step where the command is finite."""
    B = BLOCK
    for j in range(nb):
        alive = W[_RST * B + j] == _ST_OK
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        v1, v2, v3 = W[_RV * B + j], W[(_RV + 1) * B + j], W[(_RV + 2) * B + j]
        C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
        ot = (_RX + _XT) * B + j
        osf = (_RX + _XSF) * B + j
        th = ld_estimate(W, ot)
        C = ld_ctrl(Pb, _BC * B + j)
        sp, sf = W[_RS * B + j], W[osf]
        r = adaptive_control(
            C1, S1, C2, S2, C3, S3, v1, v2, v3, W[_RT * B + j], ld_path(Pb, _BTK * B + j),
            ld_params(Pb, _BMD * B + j), C, sp, th, sf,
        )  # fmt: skip
        keep = alive & finite(r[0]) & finite(r[1]) & finite(r[2])
        nsf = sf + min(dt * C[_KN], 1.0) * (sp - sf)  # the self-motion filter, one Euler step
        W[osf] = nsf if keep else sf
        oa = _BAD * B + j
        for k in range(11):
            lo, hi, gk = Pb[oa + (_ALO + k) * B], Pb[oa + (_AHI + k) * B], Pb[oa + (_AG + k) * B]
            nk = min(max(th[k] - dt * gk * r[10 + k], lo), hi)
            W[ot + k * B] = nk if keep else th[k]
        _put_command(W, j, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9])


@ijit
def _put_command(W, j, tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz):
    """A control loop's outputs into the scratch rows ``_RCO`` of arm ``j``."""
    B = BLOCK
    o = _RCO * B + j
    W[o] = tc1
    W[o + B] = tc2
    W[o + 2 * B] = tc3
    W[o + 3 * B] = ex
    W[o + 4 * B] = ez
    W[o + 5 * B] = h
    W[o + 6 * B] = x
    W[o + 7 * B] = z
    W[o + 8 * B] = xdx
    W[o + 9 * B] = xdz


@ijit
def _advance_arm(
    W, Pb, j, dt, q1, q2, q3, v1, v2, v3, ti, C1, S1, C2, S2, C3, S3, tc1, tc2, tc3, ex, ez, h, x, z, xdx, xdz
):
    """The rest of a control step of arm ``j`` given its command: saturation, termination
    checks, RK4 with the torque held, status and metrics (masked by the arm's status)."""
    B = BLOCK
    hd = 0.5 * dt
    s6 = dt / 6.0
    st = W[_RST * B + j]
    alive = st == _ST_OK
    P = ld_params(Pb, _BP * B + j)
    M = ld_params(Pb, _BMD * B + j)
    C = ld_ctrl(Pb, _BC * B + j)
    L1, L2, L3 = M[_TLIM], M[_TLIM + 1], M[_TLIM + 2]
    fin_tc = finite(tc1) & finite(tc2) & finite(tc3)
    sat = C[_SAT] > 0.5
    ta1 = min(max(tc1, -L1), L1) if sat else tc1
    ta2 = min(max(tc2, -L2), L2) if sat else tc2
    ta3 = min(max(tc3, -L3), L3) if sat else tc3
    e2 = ex * ex + ez * ez
    acc = alive & fin_tc  # this control step runs: its metrics count
    f = C[_TF]
    over_tau = (abs(tc1) > f * L1) | (abs(tc2) > f * L2) | (abs(tc3) > f * L3)
    over_e = e2 > C[_ME] * C[_ME]
    integ = acc & (not over_tau) & (not over_e)
    # RK4 with the torque held (computed in every lane, kept where ``integ``)
    k1a, k1b, k1c = forward_dynamics(C1, S1, C2, S2, C3, S3, v1, v2, v3, ta1, ta2, ta3, P)
    va1, va2, va3 = v1 + hd * k1a, v2 + hd * k1b, v3 + hd * k1c
    r = trig(q1 + hd * v1, q2 + hd * v2, q3 + hd * v3)
    k2a, k2b, k2c = forward_dynamics(r[0], r[1], r[2], r[3], r[4], r[5], va1, va2, va3, ta1, ta2, ta3, P)
    vb1, vb2, vb3 = v1 + hd * k2a, v2 + hd * k2b, v3 + hd * k2c
    r = trig(q1 + hd * va1, q2 + hd * va2, q3 + hd * va3)
    k3a, k3b, k3c = forward_dynamics(r[0], r[1], r[2], r[3], r[4], r[5], vb1, vb2, vb3, ta1, ta2, ta3, P)
    vc1, vc2, vc3 = v1 + dt * k3a, v2 + dt * k3b, v3 + dt * k3c
    r = trig(q1 + dt * vb1, q2 + dt * vb2, q3 + dt * vb3)
    k4a, k4b, k4c = forward_dynamics(r[0], r[1], r[2], r[3], r[4], r[5], vc1, vc2, vc3, ta1, ta2, ta3, P)
    n1 = q1 + s6 * (v1 + 2.0 * va1 + 2.0 * vb1 + vc1)
    n2 = q2 + s6 * (v2 + 2.0 * va2 + 2.0 * vb2 + vc2)
    n3 = q3 + s6 * (v3 + 2.0 * va3 + 2.0 * vb3 + vc3)
    u1 = v1 + s6 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    u2 = v2 + s6 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    u3 = v3 + s6 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
    fin_n = finite(n1) & finite(n2) & finite(n3) & finite(u1) & finite(u2) & finite(u3)
    upd = integ & fin_n
    out_lim = (n1 < C[_QLO]) | (n2 < C[_QLO + 1]) | (n3 < C[_QLO + 2])
    out_lim = out_lim | (n1 > C[_QHI]) | (n2 > C[_QHI + 1]) | (n3 > C[_QHI + 2])
    # status of this step (the first failing check wins; codes of layout.Status)
    new = _ST_OK
    new = _ST_JOINT_LIMIT if out_lim else new
    new = _ST_NONFINITE if not fin_n else new
    new = _ST_TRACKING if over_e else new
    new = _ST_TORQUE if over_tau else new
    new = _ST_NONFINITE if not fin_tc else new
    W[_RST * B + j] = new if alive else st
    W[_RQ * B + j] = n1 if upd else q1
    W[(_RQ + 1) * B + j] = n2 if upd else q2
    W[(_RQ + 2) * B + j] = n3 if upd else q3
    W[_RV * B + j] = u1 if upd else v1
    W[(_RV + 1) * B + j] = u2 if upd else v2
    W[(_RV + 2) * B + j] = u3 if upd else v3
    W[_RT * B + j] = ti + dt if upd else ti
    # metrics of this control step (state before the step, torque during it)
    o = _RM * B + j
    one = 1.0 if acc else 0.0
    W[o + _M_TAU * B] += one * abs(ta1)
    W[o + (_M_TAU + 1) * B] += one * abs(ta2)
    W[o + (_M_TAU + 2) * B] += one * abs(ta3)
    w1, w2, w3 = ta1 / L1, ta2 / L2, ta3 / L3
    W[o + _M_TN * B] += one * ((w1 * w1 + w2 * w2 + w3 * w3) / 3.0)
    W[o + _M_PK * B] = max(W[o + _M_PK * B], abs(tc1)) if acc else W[o + _M_PK * B]
    W[o + (_M_PK + 1) * B] = max(W[o + (_M_PK + 1) * B], abs(tc2)) if acc else W[o + (_M_PK + 1) * B]
    W[o + (_M_PK + 2) * B] = max(W[o + (_M_PK + 2) * B], abs(tc3)) if acc else W[o + (_M_PK + 2) * B]
    W[o + _M_SAT * B] += one if (ta1 != tc1) | (ta2 != tc2) | (ta3 != tc3) else 0.0
    W[o + _M_E * B] += one * abs(ex)
    W[o + (_M_E + 1) * B] += one * abs(ez)
    W[o + _M_E2 * B] += one * e2
    W[o + _M_EMAX * B] = max(W[o + _M_EMAX * B], math.sqrt(e2)) if acc else W[o + _M_EMAX * B]
    W[o + _M_H * B] = min(W[o + _M_H * B], h) if acc else W[o + _M_H * B]
    W[o + _M_N * B] += one
    # the v1 score's per-step terms: torque beyond the plant's gravity load, joint-limit barrier
    g1, g2, g3 = gravity(C1, S1, C2, S2, C3, S3, P)
    y1, y2, y3 = (ta1 - g1) / L1, (ta2 - g2) / L2, (ta3 - g3) / L3
    W[o + _M_TD * B] += one * ((y1 * y1 + y2 * y2 + y3 * y3) / 3.0)
    ls = Pb[(_BRW + _W_LS) * B + j]
    b1 = barrier(joint_range(q1, C[_QLO], C[_QHI]), ls)
    b2 = barrier(joint_range(q2, C[_QLO + 1], C[_QHI + 1]), ls)
    b3 = barrier(joint_range(q3, C[_QLO + 2], C[_QHI + 2]), ls)
    W[o + _M_LIM * B] += one * ((b1 + b2 + b3) / 3.0)
    p = _RPR * B + j
    W[p + 0 * B] = ta1 if acc else W[p + 0 * B]
    W[p + 1 * B] = ta2 if acc else W[p + 1 * B]
    W[p + 2 * B] = ta3 if acc else W[p + 2 * B]
    W[p + 3 * B] = tc1 if acc else W[p + 3 * B]
    W[p + 4 * B] = tc2 if acc else W[p + 4 * B]
    W[p + 5 * B] = tc3 if acc else W[p + 5 * B]
    W[p + 6 * B] = x if acc else W[p + 6 * B]
    W[p + 7 * B] = z if acc else W[p + 7 * B]
    W[p + 8 * B] = xdx if acc else W[p + 8 * B]
    W[p + 9 * B] = xdz if acc else W[p + 9 * B]
    W[p + 10 * B] = h if acc else W[p + 10 * B]


@vjit
def _law_speeds(W, Pb, nb, law, LP, S):
    """Before a control step: the self-motion law ``law`` (1 gradient, 2 ANFIS, row ``LP``) sets
    the speed of every running arm of the block from its state, and its effort is summed. The
    step itself (:func:`_block_step`) is unchanged: it reads the speed row as always."""
    B = BLOCK
    for j in range(nb):
        if W[_RST * B + j] != _ST_OK:
            continue
        q1, q2, q3 = W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j]
        if law == 1:
            C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
            M, C = ld_params(Pb, _BMD * B + j), ld_ctrl(Pb, _BC * B + j)
            sp = gradient_speed(q1, q2, q3, C1, S1, C2, S2, C3, S3, M, C, LP)
        else:
            sp = anfis_speed(q2, q3, LP, S, j, B)
        W[_RS * B + j] = sp
        sm = sp / Pb[(_BRW + _W_SM) * B + j]
        W[(_RM + _M_EF) * B + j] += sm * sm


@ijit
def _discs(Pb, j):
    """The obstacle row (:data:`~redundant_env.layout.OBSTACLES`) of arm ``j`` of a block."""
    B = BLOCK
    o = _BOB * B + j
    return (Pb[o], Pb[o + B], Pb[o + 2 * B], Pb[o + 3 * B], Pb[o + 4 * B], Pb[o + 5 * B])


@vjit
def _block_clearance(W, Pb, nb):
    """At the start of a control step: each running arm's clearance from its discs (the plant's
    geometry); one in contact (``c <= 0``) ends (``CONTACT``), the others add the clearance
    barrier ``(max(0, 1 − c / clear_start))²`` to their sum. Branch-free."""
    B = BLOCK
    for j in range(nb):
        alive = W[_RST * B + j] == _ST_OK
        C1, S1, C2, S2, C3, S3 = trig(W[_RQ * B + j], W[(_RQ + 1) * B + j], W[(_RQ + 2) * B + j])
        c = clearance(C1, S1, C2, S2, C3, S3, ld_params(Pb, _BP * B + j), _discs(Pb, j))[0]
        cs = Pb[(_BRW + _W_CS) * B + j]
        u = max(1.0 - c / (cs if cs > 0.0 else 1.0), 0.0) if cs > 0.0 else 0.0
        hit = alive & (c <= 0.0)
        W[_RST * B + j] = _ST_CONTACT if hit else W[_RST * B + j]
        W[(_RM + _M_CL) * B + j] += u * u if alive & (not hit) else 0.0


@vjit
def _block_sense(W, Pb, nb, dt, k, n_sub):
    """After control step ``k`` (of ``n_sub``): each arm's encoders read its state (quantised to
    the resolution; none where 0), the difference of the counts is filtered into the velocity,
    and the measurement ``latency`` steps before the call's end is kept (the exact state for an
    arm without sensing); :mod:`redundant_env.robot.sensors`. Branch-free."""
    B = BLOCK
    for j in range(nb):
        o = _BSE * B + j
        on = Pb[o] > 0.5
        r, a, lat = Pb[o + B], Pb[o + 2 * B], Pb[o + 3 * B]
        rr = r if r > 0.0 else 1.0
        take = float(k) == float(n_sub - 1) - lat
        for c in range(3):
            qc, vc = W[(_RQ + c) * B + j], W[(_RV + c) * B + j]
            qm = rr * math.floor(qc / rr + 0.5)
            qm = qm if r > 0.0 else qc
            vf = W[(_SN_V + c) * B + j]
            vf = vf + a * ((qm - W[(_SN_C + c) * B + j]) / dt - vf)
            W[(_SN_C + c) * B + j] = qm
            W[(_SN_V + c) * B + j] = vf
            W[(_SN_QM + c) * B + j] = (qm if on else qc) if take else W[(_SN_QM + c) * B + j]
            W[(_SN_VM + c) * B + j] = (vf if on else vc) if take else W[(_SN_VM + c) * B + j]
        W[_SN_TM * B + j] = W[_RT * B + j] if take else W[_SN_TM * B + j]


@vjit
def _block_features(W, Pb, nb, rq, rv, rt):
    """The observation features of the arms ``0 .. nb-1`` of a block scratch at the state in
    its rows ``rq`` (q), ``rv`` (q̇), ``rt`` (t) plus the noise rows; a branch-free loop that
    vectorises."""
    B = BLOCK
    for j in range(nb):
        f = features(
            W[rq * B + j] + W[_RNZ * B + j], W[(rq + 1) * B + j] + W[(_RNZ + 1) * B + j],
            W[(rq + 2) * B + j] + W[(_RNZ + 2) * B + j], W[rv * B + j] + W[(_RNZ + 3) * B + j],
            W[(rv + 1) * B + j] + W[(_RNZ + 4) * B + j], W[(rv + 2) * B + j] + W[(_RNZ + 5) * B + j],
            W[rt * B + j], ld_path(Pb, _BTK * B + j), ld_params(Pb, _BMD * B + j),
            ld_ctrl(Pb, _BC * B + j),
        )  # fmt: skip
        st_features(W, _ROB * B + j, f)


@vjit
def _block_obstacle_features(W, Pb, nb, rq):
    """The observation's obstacle fields of the arms of a block at the angles in its rows
    ``rq`` plus the noise rows, after :func:`_block_features` (it reads their ``n``); a pass of
    its own so that the other fields' code is the same with obstacles or without."""
    B = BLOCK
    for j in range(nb):
        f = obstacle_features(
            W[rq * B + j] + W[_RNZ * B + j], W[(rq + 1) * B + j] + W[(_RNZ + 1) * B + j],
            W[(rq + 2) * B + j] + W[(_RNZ + 2) * B + j], W[(_ROB + _ON) * B + j],
            W[(_ROB + _ON + 1) * B + j], W[(_ROB + _ON + 2) * B + j], ld_params(Pb, _BMD * B + j),
            _discs(Pb, j),
        )  # fmt: skip
        for k in range(8):
            W[(_ROB + _OCL + k) * B + j] = f[k]


_S_TAU, _S_PK, _S_TN, _S_SAT = (
    STEP.start("tau_mean_abs"),
    STEP.start("tau_cmd_peak"),
    STEP.tau_norm_sq,
    STEP.saturated_steps,
)
_S_E, _S_E2, _S_EMAX, _S_H, _S_N = (
    STEP.start("e_mean_abs"),
    STEP.e_sq_mean,
    STEP.e_max,
    STEP.h_min,
    STEP.control_steps,
)
_S_R, _S_ST, _S_T, _S_S, _S_PR = STEP.reward, STEP.status, STEP.t, STEP.self_motion, STEP.start("tau")
_S_TD, _S_LIM, _S_EF, _S_CL = STEP.tau_dyn_sq, STEP.limit, STEP.effort, STEP.clearance
_S_RW, _N_RW = STEP.start(REWARD_TERMS[0]), len(REWARD_TERMS)
assert indices(STEP, REWARD_TERMS) == tuple(range(_S_RW, _S_RW + _N_RW)) and _N_RW == 8


@vjit
def _advance_block(
    b, nb, q, qd, t, s, blk, n_sub, dt, active, noise, scale, totals, out, obs, status, law, LP, mode, cs,
    sensor, sensing, obstacles,
):  # fmt: skip
    """Advance the arms of block ``b`` (``nb <= BLOCK`` of them) through a scratch, then write
    their results, totals, controller states and observations. ``mode``: the torque law
    (:class:`~redundant_env.layout.ControlMode`) of every arm."""
    B = BLOCK
    i0 = b * B
    Pb = blk[b]
    W = np.empty(_NROWS * B)
    S = np.empty(64 * B)  # the ANFIS law's scratch (up to 64 sets)
    for j in range(nb):
        i = i0 + j
        for k in range(3):
            W[(_RQ + k) * B + j] = q[i, k]
            W[(_RV + k) * B + j] = qd[i, k]
        W[_RT * B + j] = t[i]
        W[_RS * B + j] = s[i]
        for k in range(NM):
            W[(_RM + k) * B + j] = 0.0
        W[(_RM + _M_H) * B + j] = np.inf
        for k in range(11):
            W[(_RPR + k) * B + j] = 0.0
        W[_RST * B + j] = _ST_OK if active[i] else _INACTIVE
        for k in range(6):
            W[(_RNZ + k) * B + j] = noise[i, k]
        for k in range(NX):
            W[(_RX + k) * B + j] = cs[i, k]
        for k in range(NSN):
            W[(_RSN + k) * B + j] = sensor[i, k]
        W[(_ROB + _OCL) * B + j] = _CAP  # the obstacle fields without obstacles: the cap, zeros
        for k in range(1, 8):
            W[(_ROB + _OCL + k) * B + j] = 0.0
    for ks in range(n_sub):
        if obstacles:
            _block_clearance(W, Pb, nb)
        if law != 0:
            _law_speeds(W, Pb, nb, law, LP, S)
        if mode == 0:
            _block_step(W, Pb, nb, dt)
        else:
            if mode == 1:
                _control_integral(W, Pb, nb, dt)
            else:
                _control_adaptive(W, Pb, nb, dt)
            _block_step_given(W, Pb, nb, dt)
        if sensing:
            _block_sense(W, Pb, nb, dt, ks, n_sub)
    for j in range(nb):
        i = i0 + j
        o = out[i]
        if active[i]:
            for k in range(3):
                q[i, k] = W[(_RQ + k) * B + j]
                qd[i, k] = W[(_RV + k) * B + j]
            t[i] = W[_RT * B + j]
            for k in range(NX):
                cs[i, k] = W[(_RX + k) * B + j]
            for k in range(NSN):
                sensor[i, k] = W[(_RSN + k) * B + j]
            m = W[(_RM + _M_N) * B + j]
            nn = m + (m == 0.0)
            for k in range(3):
                o[_S_TAU + k] = W[(_RM + _M_TAU + k) * B + j] / nn
                o[_S_PK + k] = W[(_RM + _M_PK + k) * B + j]
            o[_S_TN] = W[(_RM + _M_TN) * B + j] / nn
            o[_S_SAT] = W[(_RM + _M_SAT) * B + j]
            o[_S_E] = W[(_RM + _M_E) * B + j] / nn
            o[_S_E + 1] = W[(_RM + _M_E + 1) * B + j] / nn
            o[_S_E2] = W[(_RM + _M_E2) * B + j] / nn
            o[_S_EMAX] = W[(_RM + _M_EMAX) * B + j]
            hmin = W[(_RM + _M_H) * B + j] if m > 0.0 else 0.0  # no control step: no h to report
            o[_S_H] = hmin
            o[_S_N] = m
            st = W[_RST * B + j]
            r = _BRW * B + j
            if law == 0:  # the commanded speed held over the call
                sm = s[i] / Pb[r + _W_SM * B]
                ef = sm * sm
                ef = ef if finite(ef) else 0.0  # a non-finite speed ran no step
                W[(_RM + _M_EF) * B + j] = ef * m
            else:
                ef = W[(_RM + _M_EF) * B + j] / nn
            o[_S_TD] = W[(_RM + _M_TD) * B + j] / nn
            o[_S_LIM] = W[(_RM + _M_LIM) * B + j] / nn
            o[_S_EF] = ef
            o[_S_CL] = W[(_RM + _M_CL) * B + j] / nn
            # the reward's weighted terms (REWARD_TERMS), then their sum
            o[_S_RW] = Pb[r + _W_H * B] * min(hmin / Pb[r + _W_HS * B], 1.0)
            o[_S_RW + 1] = -Pb[r + _W_E * B] * (math.sqrt(o[_S_E2]) * 1e3)
            o[_S_RW + 2] = -Pb[r + _W_T * B] * o[_S_TN]
            o[_S_RW + 3] = -Pb[r + _W_P * B] * (1.0 if st != _ST_OK else 0.0)
            o[_S_RW + 4] = -Pb[r + _W_D * B] * o[_S_TD]
            o[_S_RW + 5] = -Pb[r + _W_S * B] * ef
            o[_S_RW + 6] = -Pb[r + _W_L * B] * o[_S_LIM]
            o[_S_RW + 7] = -Pb[r + _W_C * B] * o[_S_CL]
            rw = 0.0
            for k in range(_N_RW):
                rw += o[_S_RW + k]
            o[_S_R] = rw
            o[_S_ST] = st
            status[i] = int(st)
            o[_S_T] = t[i]
            o[_S_S] = W[_RS * B + j]  # the commanded speed, or the law's at the last control step
            for k in range(11):
                o[_S_PR + k] = W[(_RPR + k) * B + j]
            # episode totals: sums add, extrema combine
            tt = totals[i]
            for k in _SUMS:
                tt[k] += W[(_RM + k) * B + j]
            for k in _MAXES:
                tt[k] = max(tt[k], W[(_RM + k) * B + j])
            tt[_M_H] = min(tt[_M_H], W[(_RM + _M_H) * B + j])
        else:
            for k in range(o.shape[0]):
                o[k] = 0.0
            o[_S_T] = t[i]
    if sensing:
        _block_features(W, Pb, nb, _SN_QM, _SN_VM, _SN_TM)
    else:
        _block_features(W, Pb, nb, _RQ, _RV, _RT)
    if obstacles:
        _block_obstacle_features(W, Pb, nb, _SN_QM if sensing else _RQ)
    for j in range(nb):
        ob = obs[i0 + j]
        for k in range(NO):
            ob[k] = W[(_ROB + k) * B + j] * scale[k]


class StepState(NamedTuple):
    """The arrays a compiled step works on in place, kept by the engine across calls: the state
    of every arm (``q``, ``qd`` rad, rad/s; ``t`` s; ``s`` the null-space speeds, rad/s), the
    parameter rows block by block (``blk``), the observation's scale and the observation
    (``scale``, ``obs``, :data:`~redundant_env.layout.OBS_V2`), the episode sums (``totals``,
    :data:`~redundant_env.layout.METRICS`), the last status of each arm (``status``,
    :class:`~redundant_env.layout.Status`) and the controllers' states (``cs``,
    :data:`~redundant_env.layout.CSTATE`) and the sensors' states (``sensor``,
    :data:`~redundant_env.layout.SENSOR`)."""

    q: np.ndarray
    qd: np.ndarray
    t: np.ndarray
    s: np.ndarray
    blk: np.ndarray
    scale: np.ndarray
    totals: np.ndarray
    obs: np.ndarray
    status: np.ndarray
    cs: np.ndarray
    sensor: np.ndarray


@vjit
def step(S, out, active, noise, n_sub, dt, law, LP, mode, sensing, obstacles):
    """Advance every ``active`` arm of the state ``S`` (:class:`StepState`) by up to ``n_sub``
    control steps of ``dt`` s, in place; write ``out`` (:data:`STEP` rows), the status of the
    active arms and every arm's observation. ``noise``: the observation's measurement noise
    ``(n, 6)``; ``law``, ``LP``: a packed self-motion law (0: the speeds ``S.s``); ``mode``: the
    torque law (:class:`~redundant_env.layout.ControlMode`); ``sensing``: some arm measures
    through its sensors (:func:`_block_sense`; the observation is then the measured state's);
    ``obstacles``: some arm has obstacles (:func:`_block_clearance`)."""
    q, qd, t, s, blk, scale, totals, obs, status, cs, sensor = S
    n = q.shape[0]
    for b in range((n + BLOCK - 1) // BLOCK):
        nb = min(BLOCK, n - b * BLOCK)
        _advance_block(
            b, nb, q, qd, t, s, blk, n_sub, dt, active, noise, scale, totals, out, obs, status, law, LP,
            mode, cs, sensor, sensing, obstacles,
        )  # fmt: skip


@pjit
def step_parallel(S, out, active, noise, n_sub, dt, law, LP, mode, sensing, obstacles):
    """:func:`step` with the blocks spread over threads (worth it from a few blocks)."""
    q, qd, t, s, blk, scale, totals, obs, status, cs, sensor = S
    n = q.shape[0]
    for b in prange((n + BLOCK - 1) // BLOCK):
        nb = min(BLOCK, n - b * BLOCK)
        _advance_block(
            b, nb, q, qd, t, s, blk, n_sub, dt, active, noise, scale, totals, out, obs, status, law, LP,
            mode, cs, sensor, sensing, obstacles,
        )  # fmt: skip


@vjit
def observe(q, qd, t, blk, scale, obs):
    """Write the observation of every arm at its state ``(q, q̇)`` into ``obs``."""
    B = BLOCK
    for i in range(q.shape[0]):
        Pb, j = blk[i // B], i % B
        f = features(
            q[i, 0], q[i, 1], q[i, 2], qd[i, 0], qd[i, 1], qd[i, 2], t[i], ld_path(Pb, _BTK * B + j),
            ld_params(Pb, _BMD * B + j), ld_ctrl(Pb, _BC * B + j),
        )  # fmt: skip
        ob = obs[i]
        for k in range(_OCL):
            ob[k] = f[k] * scale[k]
    for i in range(q.shape[0]):  # the obstacle fields, in a loop of their own (see above)
        Pb, j = blk[i // B], i % B
        ob = obs[i]
        f = obstacle_features(
            q[i, 0], q[i, 1], q[i, 2], ob[_ON], ob[_ON + 1], ob[_ON + 2], ld_params(Pb, _BMD * B + j),
            _discs(Pb, j),
        )  # fmt: skip
        for k in range(8):
            ob[_OCL + k] = f[k] * scale[_OCL + k]


@ijit
def _rr_rate(q1, q2, q3, t, T, P):
    """Resolved-rate joint velocity ``J⁺ ẋ_d(t)`` of one arm."""
    C1, S1, C2, S2, C3, S3 = trig(q1, q2, q3)
    (_x, _z, _xd, _zd, j11, j12, j13, j21, j22, j23, _jdx, _jdz, _cx, _cy, _cz, _t2x, _t2z, _t3x, _t3z) = kin(
        C1, S1, C2, S2, C3, S3, 0.0, 0.0, 0.0, P
    )
    _xx, _xz, vx, vz, _ax, _az, _c, _s = path(T, t)
    return solve_rows(j11, j12, j13, j21, j22, j23, 0.0, vx, vz)


@vjit
def resolved_rate(q, t0, h, n_steps, T, P):
    """Integrate ``q̇ = J⁺ ẋ_d(t)`` from ``t0`` by ``n_steps`` RK4 steps of ``h`` (may be < 0)."""
    q1, q2, q3 = q[0], q[1], q[2]
    t = t0
    for _ in range(n_steps):
        a1, a2, a3 = _rr_rate(q1, q2, q3, t, T, P)
        b1, b2, b3 = _rr_rate(q1 + 0.5 * h * a1, q2 + 0.5 * h * a2, q3 + 0.5 * h * a3, t + 0.5 * h, T, P)
        c1, c2, c3 = _rr_rate(q1 + 0.5 * h * b1, q2 + 0.5 * h * b2, q3 + 0.5 * h * b3, t + 0.5 * h, T, P)
        d1, d2, d3 = _rr_rate(q1 + h * c1, q2 + h * c2, q3 + h * c3, t + h, T, P)
        q1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        q2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        q3 += h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        t += h
    out = np.empty(3)
    out[0], out[1], out[2] = q1, q2, q3
    return out
