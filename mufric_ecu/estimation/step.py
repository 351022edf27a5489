"""The estimator's one njit step per cycle: decoded inputs in, per-wheel friction out.

Order of work (papers: docs/references.md):
 1. input validity: present, finite and younger than its message's timeout (else missing);
 2. conditioning: 50 Hz Butterworth on the 6 IMU channels, angular accelerations by
    differentiating the gyro rates on their own sample times, then low-pass;
 3. body: gyro biases (learned at standstill), gravity removed with the estimated roll/pitch,
    IMU lever arm to the centre of mass;
 4. velocity observer (v_x from wheels, v_y single-track) and attitude correction;
 5. per corner: corner accelerations (2)-(3), load transfer (4), (8), effective normal
    acceleration (10), ARX suspension filter (12), effective planar accelerations (9)/(13),
    steering rotation (14), RLS (16) and gradient estimator (17), resultant (18), slips (19),
    linear-model utilisation, averaged, and the brush inversion (kernels/brush.py);
 6. Song's network (road level, when a trained model is loaded);
 7. fusion per wheel and for the road.
Time comes in as ``t_ns`` (int64, from the frame source or trace): nothing here reads a clock.
"""

import math

import numpy as np

from ..config.inputs import (
    IN_AX,
    IN_AY,
    IN_AZ,
    IN_PITCH_RATE,
    IN_ROLL_RATE,
    IN_STEER_DEG,
    IN_TQ_FL,
    IN_W_FL,
    IN_YAW_RATE,
    N_INPUTS,
)
from ..constants import (
    F_AZ_MISSING,
    F_BODY_SLIDING,
    F_CORE_MISSING,
    F_PITCH_MISSING,
    F_REVERSING,
    F_ROLL_MISSING,
    F_STANDSTILL,
    F_STEER_MISSING,
    F_TORQUE_IMPLAUSIBLE,
    F_WHEEL_MISSING,
    ST_DEGRADED,
    ST_INVALID,
    ST_VALID,
)
from ..jit import njit
from ..kernels.arx import arx_step
from ..kernels.body import attitude_update, bias_update, gravity_remove, lever_arm_remove
from ..kernels.brush import brush_invert
from ..kernels.corner import (
    corner_accel,
    effective_planar,
    load_transfer,
    steer_rotate,
    torque_share,
    wheel_torque_force,
)
from ..kernels.filters import biquad_step, sample_diff
from ..kernels.fusion import fusion_road, fusion_wheel, split_axle
from ..kernels.mlp import mlp_forward
from ..kernels.observer import velocity_observer_step, wheel_vx
from ..kernels.rls import RLS_MUX, RLS_MUY, ge_update, mu_resultant, rls_drop_reset, rls_update
from ..kernels.slip import slip_compute, slip_lin_util
from .layout import (
    CH_AX,
    CH_AY,
    CH_AZ,
    CH_P,
    CH_Q,
    CH_R,
    D_AX,
    D_AY,
    D_AZ,
    D_FAULTS,
    D_PHI,
    D_SLIPPING,
    D_THETA,
    D_VREF,
    D_VX,
    D_VY,
    N_LPF,
    N_OUT,
    N_P,
    N_RATES,
    N_SCRATCH,
    N_X,
    NN_IN,
    O_ALPHA,
    O_CONF,
    O_EXC,
    O_FX,
    O_FZ,
    O_HI,
    O_KAPPA,
    O_LO,
    O_MU,
    O_MU_A,
    O_MU_GE,
    O_MU_NN,
    O_STATUS,
    O_UX,
    O_UY,
    P_A_THR,
    P_A_TOL,
    P_ALPHA_DEAD,
    P_CALPHA,
    P_CAR,
    P_CKAPPA,
    P_CORIOLIS,
    P_DROP_DELTA,
    P_DROP_HOLD,
    P_DT,
    P_DT_MAX,
    P_DT_MIN,
    P_EPS_MIN,
    P_ETAX,
    P_ETAY,
    P_EXC_DWELL,
    P_FZ_MIN,
    P_G,
    P_GE_X,
    P_GE_Y,
    P_H,
    P_HI_RISE,
    P_HI_SLIP_REL,
    P_HI_UTIL,
    P_HOLD,
    P_IMU_X,
    P_IMU_Y,
    P_IMU_Z,
    P_J_WHEEL,
    P_KAPPA_DEAD,
    P_KATT,
    P_KBIAS,
    P_KHI,
    P_KSIDESLIP,
    P_KSTEER,
    P_KVDOT,
    P_KVF,
    P_KVX,
    P_KVX_SLIP,
    P_KVY,
    P_L,
    P_LAMBDA,
    P_LAMBDA_FAST,
    P_LF,
    P_LOAD_TRANSFER,
    P_LR,
    P_LW,
    P_M,
    P_MC,
    P_MU_LIN_MIN,
    P_MU_MAX,
    P_NN_MARGIN,
    P_PHI_MIN,
    P_PMAX,
    P_R,
    P_SIDESLIP_MAX,
    P_SIGMA_PEAK,
    P_SLIDE_R_MAX,
    P_SLIDE_RATIO,
    P_SLIDE_WINDOW,
    P_SLIP_TOL,
    P_SPLIT_LIN,
    P_SPLIT_RATIO,
    P_STANDSTILL,
    P_STEER_RATIO,
    P_TQ_LOCK,
    P_TQ_SHARE,
    P_TQ_SUM_FLOOR,
    P_TQ_SUM_TOL,
    P_TQ_TOL,
    P_UTIL_MARGIN,
    P_VMIN,
    P_W_NN,
    P_WIDEN,
    P_XC,
    P_XFACTOR_STATIC,
    P_YC,
    PF_ARX,
    PF_DLPF,
    PF_LIMIT,
    PF_LPF,
    PF_NN,
    PF_P,
    PI_NN_SHAPE,
    PI_TIMEOUT,
    ROAD,
    SF_ARX,
    SF_DLAST,
    SF_DLPF,
    SF_DRAW,
    SF_EXC,
    SF_GE,
    SF_HELD,
    SF_HILP,
    SF_LINLP,
    SF_LPF,
    SF_RLS,
    SF_RLSF,
    SF_SCRATCH,
    SF_TQLPF,
    SF_UVF,
    SF_WDRAW,
    SF_WLAST,
    SF_X,
    SI_DLAST_T,
    SI_HELD_T,
    SI_TI,
    SI_WLAST_T,
    TI_STEPS,
    TI_T_PREV,
    X_BAZ,
    X_BP,
    X_BQ,
    X_BR,
    X_DROP_S,
    X_INIT,
    X_PHI,
    X_SIDESLIP,
    X_SLIDE_S,
    X_STEER_OFF,
    X_THETA,
    X_VDOT,
    X_VREF_PREV,
    X_VX,
    X_VY,
)

# scratch layout (state.scratch): filter input/output vectors and the network's workspace
STEER_LEARN_V = 5.0  # m/s: steering-offset learning only above this speed ...
STEER_LEARN_R = 0.05  # rad/s: ... below this yaw rate ...
STEER_LEARN_AY = 1.0  # m/s^2: ... and this lateral acceleration
ATT_AX_MAX = 1.5  # m/s^2: attitude correction only below these accelerations (see the step)
ATT_AY_MAX = 4.0
S_IN6, S_OUT6, S_D3, S_DF3, S_AZE, S_AZT, S_AXC, S_AYC, S_NNX, S_NNW = 0, 6, 12, 15, 18, 22, 26, 30, 34, 46
S_LIN, S_SIG, S_U = 78, 82, 86  # per wheel: linear-model utilisation, combined slip, fused utilisation
S_AXW, S_AYW, S_FZI, S_LOADED = 90, 94, 98, 102  # per wheel: (9)/(13)-(14) wheel-frame accelerations, F_z, loaded
S_WIN, S_FTQIN, S_FTQ, S_TQON, S_TQC, S_TQU = 106, 110, 114, 118, 122, 126  # per wheel: speed, torque force
# raw/filtered, shared by torque, torque_share's scratch, the shared force's uncertainty (N)


@njit
def estimator_step(t_ns, u, u_t_ns, pf, pi, sf, si, out, diag):
    """Advance the estimator one cycle. Returns the fault bits (constants.F_*).

    u (N_INPUTS,): latest decoded inputs (NaN: not available); u_t_ns: each one's sample time;
    pf, pi: flat parameters (layout.Params.f, .i); sf, si: flat state (layout.State.f, .i);
    out (5, N_OUT), diag (N_DIAG,): written.
    """
    p = pf[PF_P:PF_P + N_P]
    lpf_c = pf[PF_LPF:PF_LPF + 5 * N_LPF].reshape((N_LPF, 5))
    dlpf_c = pf[PF_DLPF:PF_DLPF + 5 * N_RATES].reshape((N_RATES, 5))
    arx_c = pf[PF_ARX:PF_ARX + 20].reshape((4, 5))
    nn = pf[PF_NN:]
    timeout_ns = pi[PI_TIMEOUT:PI_TIMEOUT + N_INPUTS]
    limit = pf[PF_LIMIT:PF_LIMIT + N_INPUTS]
    x = sf[SF_X:SF_X + N_X]
    lpf_z = sf[SF_LPF:SF_LPF + 3 * N_LPF].reshape((N_LPF, 3))
    dlpf_z = sf[SF_DLPF:SF_DLPF + 3 * N_RATES].reshape((N_RATES, 3))
    d_last = sf[SF_DLAST:SF_DLAST + N_RATES]
    d_raw = sf[SF_DRAW:SF_DRAW + N_RATES]
    arx_z = sf[SF_ARX:SF_ARX + 16].reshape((4, 4))
    rls = sf[SF_RLS:SF_RLS + 12].reshape((4, 3))
    rls_f = sf[SF_RLSF:SF_RLSF + 12].reshape((4, 3))
    u_vf = sf[SF_UVF:SF_UVF + 12].reshape((4, 3))
    ge = sf[SF_GE:SF_GE + 8].reshape((4, 2))
    held = sf[SF_HELD:SF_HELD + 4]
    hi_lp = sf[SF_HILP:SF_HILP + 4]
    exc_s = sf[SF_EXC:SF_EXC + 4]
    lin_lp = sf[SF_LINLP:SF_LINLP + 8].reshape((4, 2))
    w_last = sf[SF_WLAST:SF_WLAST + 4]
    w_draw = sf[SF_WDRAW:SF_WDRAW + 4]
    tq_z = sf[SF_TQLPF:SF_TQLPF + 12].reshape((4, 3))
    sc = sf[SF_SCRATCH:SF_SCRATCH + N_SCRATCH]
    d_last_t = si[SI_DLAST_T:SI_DLAST_T + N_RATES]
    held_t = si[SI_HELD_T:SI_HELD_T + 4]
    ti = si[SI_TI:SI_TI + 2]
    w_last_t = si[SI_WLAST_T:SI_WLAST_T + 4]
    g = p[P_G]
    dt = p[P_DT]
    if ti[TI_STEPS] > 0:
        dt_meas = (t_ns - ti[TI_T_PREV]) * 1e-9
        if dt_meas > 0.2 * dt and dt_meas < 5.0 * dt:
            dt = dt_meas
    ti[TI_T_PREV] = t_ns
    ti[TI_STEPS] += 1

    # 1. validity ------------------------------------------------------------------------------
    faults = 0
    ok_ax = _valid(u, u_t_ns, timeout_ns, limit, IN_AX, t_ns)
    ok_ay = _valid(u, u_t_ns, timeout_ns, limit, IN_AY, t_ns)
    ok_az = _valid(u, u_t_ns, timeout_ns, limit, IN_AZ, t_ns)
    ok_p = _valid(u, u_t_ns, timeout_ns, limit, IN_ROLL_RATE, t_ns)
    ok_q = _valid(u, u_t_ns, timeout_ns, limit, IN_PITCH_RATE, t_ns)
    ok_r = _valid(u, u_t_ns, timeout_ns, limit, IN_YAW_RATE, t_ns)
    ok_st = _valid(u, u_t_ns, timeout_ns, limit, IN_STEER_DEG, t_ns)
    core = ok_ax and ok_ay and ok_r
    if not core:
        faults |= F_CORE_MISSING
    if not ok_az:
        faults |= F_AZ_MISSING
    if not ok_p:
        faults |= F_ROLL_MISSING
    if not ok_q:
        faults |= F_PITCH_MISSING
    if not ok_st:
        faults |= F_STEER_MISSING
    ok_w = (_valid(u, u_t_ns, timeout_ns, limit, IN_W_FL, t_ns),
            _valid(u, u_t_ns, timeout_ns, limit, IN_W_FL + 1, t_ns),
            _valid(u, u_t_ns, timeout_ns, limit, IN_W_FL + 2, t_ns),
            _valid(u, u_t_ns, timeout_ns, limit, IN_W_FL + 3, t_ns))
    n_w = 0
    for i in range(4):
        if ok_w[i]:
            n_w += 1
        else:
            faults |= F_WHEEL_MISSING

    # 2. conditioning ---------------------------------------------------------------------------
    sc[S_IN6 + CH_AX] = u[IN_AX] if ok_ax else math.nan
    sc[S_IN6 + CH_AY] = u[IN_AY] if ok_ay else math.nan
    sc[S_IN6 + CH_AZ] = u[IN_AZ] if ok_az else math.nan
    sc[S_IN6 + CH_P] = u[IN_ROLL_RATE] if ok_p else math.nan
    sc[S_IN6 + CH_Q] = u[IN_PITCH_RATE] if ok_q else math.nan
    sc[S_IN6 + CH_R] = u[IN_YAW_RATE] if ok_r else math.nan
    biquad_step(lpf_c, lpf_z, sc[S_IN6:S_IN6 + 6], sc[S_OUT6:S_OUT6 + 6])
    pr = sc[S_OUT6 + CH_P] - x[X_BP] if ok_p else 0.0
    qr = sc[S_OUT6 + CH_Q] - x[X_BQ] if ok_q else 0.0
    rr = sc[S_OUT6 + CH_R] - x[X_BR] if ok_r else 0.0
    # angular accelerations on the gyro samples' own times (a held 100 Hz rate gives no spikes)
    sc[S_D3] = u[IN_ROLL_RATE] if ok_p else math.nan
    sc[S_D3 + 1] = u[IN_PITCH_RATE] if ok_q else math.nan
    sc[S_D3 + 2] = u[IN_YAW_RATE] if ok_r else math.nan
    # inputs roll, pitch, yaw rate are consecutive slots: their sample times are u_t_ns[3:6]
    sample_diff(sc[S_D3:S_D3 + 3], u_t_ns[IN_ROLL_RATE:IN_ROLL_RATE + 3], d_last, d_last_t,
                d_raw, p[P_DT_MIN], p[P_DT_MAX])
    biquad_step(dlpf_c, dlpf_z, d_raw, sc[S_DF3:S_DF3 + 3])
    pd = sc[S_DF3] if ok_p else 0.0
    qd = sc[S_DF3 + 1] if ok_q else 0.0
    rd = sc[S_DF3 + 2] if ok_r else 0.0

    # 3. body: gravity and lever arm ---------------------------------------------------------------
    fx = sc[S_OUT6 + CH_AX]
    fy = sc[S_OUT6 + CH_AY]
    if ok_az:
        fz = sc[S_OUT6 + CH_AZ] - x[X_BAZ]
    else:
        fz = g * math.cos(x[X_PHI]) * math.cos(x[X_THETA])  # no heave information: z'' = 0
    axk, ayk, azk = gravity_remove(fx, fy, fz, x[X_PHI], x[X_THETA], g)
    axk, ayk, azk = lever_arm_remove(axk, ayk, azk, pr, qr, rr, pd, qd, rd, p[P_IMU_X], p[P_IMU_Y], p[P_IMU_Z])
    if not core:
        axk = math.nan
        ayk = math.nan

    # 4. velocities and attitude -------------------------------------------------------------------
    # Steering-wheel offset: a relative-to-power-on angle (the Ford logs) has an unknown straight-ahead
    # value. While driving straight (v_x > 5 m/s, small yaw rate and a_y) the kinematic single track
    # says delta_sw = ratio * atan(L r / v_x); the difference is learned slowly as the offset.
    if ok_st and core and x[X_VX] > STEER_LEARN_V and abs(rr) < STEER_LEARN_R and abs(ayk) < STEER_LEARN_AY:
        expected = math.degrees(math.atan(p[P_L] * rr / x[X_VX])) * p[P_STEER_RATIO]
        x[X_STEER_OFF] += p[P_KSTEER] * (u[IN_STEER_DEG] - expected - x[X_STEER_OFF])
    steer_deg = u[IN_STEER_DEG] - x[X_STEER_OFF]
    delta = steer_deg * (math.pi / 180.0) / p[P_STEER_RATIO] if ok_st else 0.0
    vx = x[X_VX]
    vy = x[X_VY]
    cand = sc[S_NNW:S_NNW + 4]  # temporary: per-wheel v_x candidates
    for i in range(4):
        if ok_w[i]:
            d_i = delta if i < 2 else 0.0
            cand[i] = wheel_vx(u[IN_W_FL + i], p[P_R], p[P_XC + i], p[P_YC + i], vy, rr, d_i)
        else:
            cand[i] = math.nan
    ax_obs = axk if core else 0.0
    ay_obs = ayk if core else 0.0
    if x[X_INIT] == 0.0 and n_w > 0:
        s = 0.0
        for i in range(4):
            if math.isfinite(cand[i]):
                s += cand[i]
        vx = s / n_w
        x[X_VREF_PREV] = vx
        x[X_INIT] = 1.0
    # in a slide (last cycle's side-slip monitor) the single-track model's steady v_y is wrong: within the
    # slide window v_y integrates a_y - v_x r alone
    slide_obs = x[X_SIDESLIP] > p[P_SIDESLIP_MAX] and x[X_SLIDE_S] < p[P_SLIDE_WINDOW]
    k_vy = 0.0 if slide_obs else p[P_KVY]
    vx, vy, vref, slipping = velocity_observer_step(
        vx, vy, cand[0], cand[1], cand[2], cand[3], n_w, ax_obs, ay_obs, rr, p[P_M], p[P_LF], p[P_L], p[P_CAR], dt,
        p[P_KVX], p[P_KVX_SLIP], p[P_SLIP_TOL], k_vy, p[P_VMIN], p[P_A_THR], p[P_A_TOL])
    x[X_VX] = vx
    x[X_VY] = vy
    if math.isfinite(vref):
        x[X_VDOT] += p[P_KVDOT] * ((vref - x[X_VREF_PREV]) / dt - x[X_VDOT])
        x[X_VREF_PREV] = vref
    # locked wheels read 0 while the car slides: the observer's a_x prediction then departs from them
    # (slipping), and standstill learning there would pull the pitch toward a_x / g
    standing = math.isfinite(vref) and abs(vref) < p[P_STANDSTILL] and not slipping
    moving = vx > p[P_VMIN] and not slipping
    if standing:
        faults |= F_STANDSTILL
    if vx < -p[P_VMIN]:
        faults |= F_REVERSING
    # side-slip rate v_y' ~ a_y - v_x r, peak-held: the car slides. For slide_window_s at a yaw rate below
    # slide_yaw_rate_max the slips come from the integrated v_y and the corner forces stay the tires';
    # beyond (a spin) the corners' accelerations are rotation, not tire force per corner mass, and the
    # slips are unknown: nothing is observable
    if core:
        e = abs(ay_obs - vx * rr)
        x[X_SIDESLIP] = e if e > x[X_SIDESLIP] else x[X_SIDESLIP] + p[P_KSIDESLIP] * (e - x[X_SIDESLIP])
    sliding = core and x[X_SIDESLIP] > p[P_SIDESLIP_MAX]
    if sliding:
        faults |= F_BODY_SLIDING
        x[X_SLIDE_S] += dt
    else:
        x[X_SLIDE_S] = 0.0
    spinning = sliding and not (abs(rr) < p[P_SLIDE_R_MAX] and x[X_SLIDE_S] <= p[P_SLIDE_WINDOW])
    # The attitude references assume a_x = dv_x/dt of the wheels and a_y = v_x r: both fail under hard
    # braking/driving (a constant slip s makes the wheels decelerate (1 - s) times slower) and near the
    # tire limit, so the slow correction runs in gentle driving only.
    # In a slide a_y = v_x r fails by the side-slip rate itself: no correction either.
    gentle = abs(fx) < ATT_AX_MAX and abs(fy) < ATT_AY_MAX and not sliding
    phi, theta = attitude_update(x[X_PHI], x[X_THETA], pr, qr, fx, fy, vx, x[X_VDOT], rr, g, dt, p[P_KATT],
                                 core and (standing or (moving and gentle)))
    x[X_PHI] = phi
    x[X_THETA] = theta
    if standing and core:
        kb = p[P_KBIAS]
        if ok_p:
            x[X_BP] = bias_update(x[X_BP], sc[S_OUT6 + CH_P], 0.0, kb)
        if ok_q:
            x[X_BQ] = bias_update(x[X_BQ], sc[S_OUT6 + CH_Q], 0.0, kb)
        x[X_BR] = bias_update(x[X_BR], sc[S_OUT6 + CH_R], 0.0, kb)
    # the vertical offset (the Ford logs read 9.74 m/s^2 level) also in gentle driving: on average the
    # body neither rises nor sinks, so f_z - g cos(phi) cos(theta) is offset and noise
    if ok_az and core and (standing or (moving and gentle)):
        x[X_BAZ] = bias_update(x[X_BAZ], sc[S_OUT6 + CH_AZ], g * math.cos(phi) * math.cos(theta), p[P_KBIAS])

    # 5. per corner ------------------------------------------------------------------------------
    lt = p[P_LOAD_TRANSFER] != 0.0
    df0, df1, df2, df3 = load_transfer(ax_obs, ay_obs, p[P_M], p[P_H], p[P_L], p[P_LW], lt)
    for i in range(4):
        axc, ayc, azc = corner_accel(axk, ayk, azk, pd, qd, rd, rr, vx, vy, p[P_XC + i], p[P_YC + i],
                                     p[P_CORIOLIS] != 0.0)  # (2)-(3)
        sc[S_AXC + i] = axc
        sc[S_AYC + i] = ayc
        sc[S_AZE + i] = azc + p[P_ETAX + i] * axk + p[P_ETAY + i] * ayk  # (10)
    arx_step(arx_c, arx_z, sc[S_AZE:S_AZE + 4], sc[S_AZT:S_AZT + 4])  # (12)
    # (9)'s factor F_z_eff / F_z for a_x. (13) computes F_z as F_z_eff - W/2: F_z_eff comes through the
    # suspension filter (12) with its lag, W of (4) at once, so at the onset of braking the difference fell
    # below the static load and the front force read +35 % (sixdof_40kmh_braking, 10.6 s). In steady state
    # (12) carries W_x and F_z_eff - W/2 is the static (m_s + m_u) g of (7), which x_factor_static uses
    # always. a_y keeps (13): in steady cornering its F_z_eff - W_y/2 carries the roll-stiffness split
    # between the axles that (4)'s halves do not (the static form read Song cases 1, 3, 5 0.01-0.03 lower).
    x_static = lt and p[P_XFACTOR_STATIC] != 0.0
    for i in range(4):
        dfi = df0 if i == 0 else (df1 if i == 1 else (df2 if i == 2 else df3))
        axe, aye, fz_i, loaded = effective_planar(sc[S_AXC + i], sc[S_AYC + i], sc[S_AZT + i], p[P_MC + i], dfi, g,
                                                  p[P_FZ_MIN])  # (9), (13)
        if x_static and loaded:
            axe = sc[S_AXC + i] * fz_i / (p[P_MC + i] * g)
        axw, ayw = steer_rotate(axe, aye, delta if i < 2 else 0.0)  # (14)
        sc[S_AXW + i] = axw
        sc[S_AYW + i] = ayw
        sc[S_FZI + i] = fz_i
        sc[S_LOADED + i] = 1.0 if loaded else 0.0
    # each wheel's own force (T - J w') / R, through the 6-DoF signals' low-pass (the same 50 Hz design, so
    # both sides of the split are of one time); a locked wheel's brake torque is a reaction, not its force
    for i in range(4):
        sc[S_WIN + i] = u[IN_W_FL + i] if ok_w[i] else math.nan
    sample_diff(sc[S_WIN:S_WIN + 4], u_t_ns[IN_W_FL:IN_W_FL + 4], w_last, w_last_t, w_draw, p[P_DT_MIN], p[P_DT_MAX])
    for i in range(4):
        turning = ok_w[i] and u[IN_W_FL + i] * p[P_R] >= p[P_TQ_LOCK] * vx
        if turning and _valid(u, u_t_ns, timeout_ns, limit, IN_TQ_FL + i, t_ns):
            sc[S_FTQIN + i] = wheel_torque_force(u[IN_TQ_FL + i], w_draw[i], p[P_R], p[P_J_WHEEL])
        else:
            sc[S_FTQIN + i] = math.nan
    biquad_step(lpf_c[:4], tq_z, sc[S_FTQIN:S_FTQIN + 4], sc[S_FTQ:S_FTQ + 4])
    for i in range(4):
        on = (p[P_TQ_SHARE] != 0.0 and core and vx > p[P_VMIN] and math.isfinite(sc[S_FTQIN + i])
              and sc[S_LOADED + i] != 0.0)
        sc[S_TQON + i] = 1.0 if on else 0.0
    n_tq = torque_share(sc[S_AXW:S_AXW + 4], p[P_MC:P_MC + 4], sc[S_FZI:S_FZI + 4], sc[S_FTQ:S_FTQ + 4],
                        sc[S_TQON:S_TQON + 4], p[P_TQ_TOL], p[P_TQ_SUM_TOL], p[P_TQ_SUM_FLOOR],
                        sc[S_TQC:S_TQC + 4], sc[S_TQU:S_TQU + 4])
    if n_tq < 0:
        faults |= F_TORQUE_IMPLAUSIBLE
    x[X_DROP_S] += dt
    gate_car = core and vx > p[P_VMIN] and not spinning
    for i in range(4):
        restart = 0
        azt = sc[S_AZT + i]
        axw = sc[S_AXW + i]
        ayw = sc[S_AYW + i]
        fz_i = sc[S_FZI + i]
        loaded = sc[S_LOADED + i] != 0.0
        d_i = delta if i < 2 else 0.0
        phi_reg = azt + g
        if core and loaded:
            rls_update(rls, i, phi_reg, axw, ayw, p[P_LAMBDA], p[P_PMAX], p[P_PHI_MIN])  # (16)
            rls_update(rls_f, i, phi_reg, axw, ayw, p[P_LAMBDA_FAST], p[P_PMAX], p[P_PHI_MIN])
            restart = rls_drop_reset(rls_f, i, u_vf, phi_reg, axw, ayw, p[P_KVF], p[P_DROP_DELTA], p[P_PHI_MIN])
            if restart:
                lin_lp[i, 0] = math.nan  # the slips' average restarts with the utilisation's
            ge_update(ge, i, phi_reg, axw, ayw, p[P_GE_X], p[P_GE_Y], p[P_PHI_MIN])  # (17)
        mux = rls[i, RLS_MUX]
        muy = rls[i, RLS_MUY]
        mu_use = mu_resultant(mux, muy)  # (18)
        w_ok = ok_w[i]
        x_axle = p[P_LF] if i < 2 else -p[P_LR]
        if w_ok:
            kappa, alpha = slip_compute(vx, vy, rr, u[IN_W_FL + i], p[P_R], x_axle, d_i, p[P_VMIN])  # (19)
        else:
            kappa = math.nan
            alpha = math.nan
        # the fusion's utilisation: the paper's RLS, or the fast one when it is lower (a friction drop)
        u_f = min(mu_use, mu_resultant(rls_f[i, RLS_MUX], rls_f[i, RLS_MUY]))
        lin, sig = slip_lin_util(kappa, alpha, p[P_CKAPPA], p[P_CALPHA], p[P_KAPPA_DEAD], p[P_ALPHA_DEAD])
        # averaged over the fast RLS's window: the inversion compares utilisation and slip of one time span
        kf = 1.0 - p[P_LAMBDA_FAST]
        if math.isfinite(lin) and math.isfinite(lin_lp[i, 0]):
            lin_lp[i, 0] += kf * (lin - lin_lp[i, 0])
            lin_lp[i, 1] += kf * (sig - lin_lp[i, 1])
        else:
            lin_lp[i, 0] = lin
            lin_lp[i, 1] = sig
        lin = lin_lp[i, 0]
        sig = lin_lp[i, 1]
        eps, mu_a = brush_invert(u_f, lin)
        if not (lin >= p[P_MU_LIN_MIN]):  # slips too small for the ratio to mean anything
            eps = 0.0
            mu_a = math.nan
        if core and loaded and restart and eps >= p[P_EPS_MIN]:
            x[X_DROP_S] = 0.0  # less utilisation at a saturated tire: a friction drop (a brake release lowers the slip)
        sc[S_LIN + i] = lin
        sc[S_SIG + i] = sig
        sc[S_U + i] = 0.0 if spinning else u_f  # spinning: no lower bound either
        out[i, O_UX] = mux
        out[i, O_UY] = muy
        out[i, O_FZ] = fz_i
        out[i, O_FX] = p[P_MC + i] * axw  # the force of (9)/(13)-(14) itself, before the RLS averages it
        out[i, O_KAPPA] = kappa
        out[i, O_ALPHA] = alpha
        out[i, O_MU_A] = mu_a
        out[i, O_EXC] = eps
        out[i, O_MU_GE] = mu_resultant(ge[i, 0], ge[i, 1])
        if not (core and w_ok):
            out[i, O_UX] = math.nan
            out[i, O_UY] = math.nan
            out[i, O_EXC] = math.nan
        sc[S_NNX + 4 + i] = kappa

    # 6. Song's network (road level) -------------------------------------------------------------
    mu_nn = math.nan
    if p[P_W_NN] > 0.0 and gate_car and not sliding and n_w == 4 and ok_st:
        for i in range(4):
            sc[S_NNX + i] = u[IN_W_FL + i]
        sc[S_NNX + 8] = rr
        sc[S_NNX + 9] = sc[S_OUT6 + CH_AX]
        sc[S_NNX + 10] = sc[S_OUT6 + CH_AY]
        sc[S_NNX + 11] = steer_deg
        mu_nn = mlp_forward(nn, pi[PI_NN_SHAPE], pi[PI_NN_SHAPE + 1], pi[PI_NN_SHAPE + 2],
                            sc[S_NNX:S_NNX + NN_IN], p[P_NN_MARGIN], sc[S_NNW:S_NNW + 32])

    # 7. fusion ----------------------------------------------------------------------------------
    degraded_all = (not ok_az) or (not ok_p) or (not ok_q)
    # a friction drop is crossing the wheelbase: the 6-DoF method shares the body's deceleration by load, so
    # the front that met it is credited with the rears' grip; no wheel is observed, held values are stale
    crossing = x[X_DROP_S] < p[P_L] / max(vx, p[P_VMIN]) + p[P_DROP_HOLD]
    for i in range(4):
        out[i, O_MU_NN] = mu_nn
        if not (core and ok_w[i]):
            for c in range(N_OUT):
                out[i, c] = math.nan
            out[i, O_STATUS] = ST_INVALID
            hi_lp[i] = math.nan
            exc_s[i] = 0.0
            continue
        degraded = degraded_all or (i < 2 and not ok_st)
        age = (t_ns - held_t[i]) * 1e-9
        # the excitation counts once it has stood at eps_min for the dwell: right after a friction step the
        # fast utilisation still holds the old road's friction, and its inversion reads high
        eps = out[i, O_EXC]
        exc_s[i] = exc_s[i] + p[P_DT] if eps >= p[P_EPS_MIN] else 0.0
        if exc_s[i] < p[P_EXC_DWELL]:
            eps = 0.0
        # split friction across the axle: (9)/(13) share the axle's force by load, not by grip, so the wheel
        # that slips much more per utilisation than its partner is credited with more than it gives
        # (where the torques share the axle's force its wheels carry their own forces: no guard needed)
        shared = n_tq > 0 and sc[S_TQON + i] != 0.0 and sc[S_TQON + (i ^ 1)] != 0.0
        split = not shared and split_axle(sc[S_LIN + i], sc[S_U + i], sc[S_LIN + (i ^ 1)], sc[S_U + (i ^ 1)],
                                          p[P_SPLIT_RATIO], p[P_SPLIT_LIN], p[P_UTIL_MARGIN])
        split = split or crossing
        if split:
            eps = 0.0
            held[i] = math.nan  # lower friction than its partner (or a drop crossing): what it showed is gone
        mu, lo, hi, st, held_mu, observed = fusion_wheel(
            sc[S_U + i], eps, out[i, O_MU_A], sc[S_LIN + i], sc[S_SIG + i], mu_nn, p[P_W_NN], gate_car,
            degraded, held[i], age, p[P_EPS_MIN], p[P_MU_LIN_MIN], p[P_MU_MAX], p[P_UTIL_MARGIN], p[P_HI_UTIL],
            p[P_HI_SLIP_REL], p[P_SLIDE_RATIO], p[P_SIGMA_PEAK], p[P_HOLD], p[P_WIDEN])
        if split:
            lo = 0.0  # its utilisation is the axle's, not its own: no lower bound
        if sc[S_TQU + i] > 0.0 and sc[S_FZI + i] > 0.0:  # the torque signals' error on the shared force
            lo = max(lo - sc[S_TQU + i] / sc[S_FZI + i], 0.0)
        held[i] = held_mu
        # the upper bound widens at a bounded rate and tightens through a low-pass (the inversion's bound
        # is steep near the linear range: unfiltered it chatters), never below the estimate or the lower bound
        h = hi_lp[i]
        if not math.isfinite(h):
            h = hi
        elif hi < h:
            h += p[P_KHI] * (hi - h)
        else:
            h = min(hi, h + p[P_HI_RISE])
        hi_lp[i] = h
        hi = max(h, lo)
        if math.isfinite(mu):
            hi = max(hi, mu)
        if observed:
            held_t[i] = t_ns
        out[i, O_MU] = mu
        out[i, O_LO] = lo
        out[i, O_HI] = hi
        out[i, O_STATUS] = st
    for c in range(N_OUT):
        out[ROAD, c] = math.nan
    road_fuse(out, p[P_MU_MAX])
    out[ROAD, O_MU_NN] = mu_nn

    outputs_sanitize(out, p[P_MU_MAX])
    diag[D_VX] = vx
    diag[D_VY] = vy
    diag[D_PHI] = phi
    diag[D_THETA] = theta
    diag[D_AX] = axk
    diag[D_AY] = ayk
    diag[D_AZ] = azk
    diag[D_VREF] = vref
    diag[D_SLIPPING] = 1.0 if slipping else 0.0
    diag[D_FAULTS] = faults
    return faults


@njit(inline="always")
def _valid(u, u_t_ns, timeout_ns, limit, k, t_ns):
    """Input k is usable: its profile has it, its value is finite, plausible (|u| <= limit) and
    younger than its timeout."""
    to = timeout_ns[k]
    return to > 0 and math.isfinite(u[k]) and abs(u[k]) <= limit[k] and (t_ns - u_t_ns[k]) <= to


@njit
def road_fuse(out, mu_max):
    """The road row's estimate, bounds, confidence and status from the four wheel rows (fusion_road)."""
    mu_r, lo_r, hi_r, conf, st_r = fusion_road(out, O_MU, O_LO, O_HI, O_STATUS, mu_max)
    out[ROAD, O_MU] = mu_r
    out[ROAD, O_LO] = lo_r
    out[ROAD, O_HI] = hi_r
    out[ROAD, O_CONF] = conf
    out[ROAD, O_STATUS] = st_r


@njit
def outputs_sanitize(out, mu_max):
    """Last line of defence: no Inf leaves the step, and a friction output that is not a finite
    number in [0, mu_max] turns its row INVALID (NaN), never a plausible-looking value."""
    for i in range(out.shape[0]):
        for c in range(out.shape[1]):
            if math.isinf(out[i, c]):
                out[i, c] = math.nan
        st = out[i, O_STATUS]
        if st == ST_VALID or st == ST_DEGRADED:
            ok = True
            for c in (O_MU, O_LO, O_HI):
                v = out[i, c]
                if not (v >= 0.0 and v <= mu_max):
                    ok = False
            if not ok:
                out[i, O_MU] = math.nan
                out[i, O_LO] = math.nan
                out[i, O_HI] = math.nan
                out[i, O_STATUS] = ST_INVALID


def step_dtype_check(u: np.ndarray, u_t_ns: np.ndarray):
    """Start-up check of the input arrays' types (the step itself never raises)."""
    if u.dtype != np.float64 or u.shape != (N_INPUTS,) or u_t_ns.dtype != np.int64 or u_t_ns.shape != (N_INPUTS,):
        raise TypeError("estimator inputs must be float64[N_INPUTS] and int64[N_INPUTS]")
