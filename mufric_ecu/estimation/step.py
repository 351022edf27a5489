"""The estimator's one njit step per cycle: decoded inputs in, per-wheel friction out.

The step is seven stages, each its own small njit function over the flat parameter and state buffers
(``estimation/layout.py`` lays them out by name and length; values that pass from one stage to the next
sit in the state's value block, ``sf[V_*]``). Papers: docs/references.md.

 1. validity: present, finite, plausible and younger than its message's timeout (else missing);
 2. conditioning: 50 Hz Butterworth on the 6 IMU channels, angular accelerations by differentiating the
    gyro rates on their own sample times, then low-pass;
 3. body: gravity removed with the estimated roll/pitch, IMU lever arm to the centre of mass;
 4. velocities and attitude: v_x from the wheels, v_y single-track, the side-slip monitor, attitude and
    gyro biases (learned at standstill);
 5. corners: corner accelerations (2)-(3), load transfer (4), (8), effective normal acceleration (10), ARX
    suspension filter (12), effective planar accelerations (9)/(13), steering rotation (14), the wheel
    torques' share, RLS (16) and gradient estimator (17), resultant (18), slips (19), linear-model
    utilisation, averaged, and the brush inversion (kernels/brush.py);
 6. Song's network (road level, when a trained model is loaded);
 7. fusion per wheel and for the road.
Time comes in as ``t_ns`` (int64, from the frame source or trace): nothing here reads a clock.
"""

import math

import numpy as np

from .. import constants as C
from ..config import inputs
from ..jit import borrowed, njit, view2d
from ..kernels.arx import arx_step
from ..kernels.body import attitude_update, bias_update, gravity_remove, lever_arm_remove
from ..kernels.brush import brush_invert
from ..kernels.corner import (
    corner_accel,
    effective_planar,
    load_transfer,
    roll_share,
    steer_rotate_cs,
    torque_share,
    wheel_torque_force,
)
from ..kernels.filters import biquad_step, sample_diff
from ..kernels.fusion import fusion_road, fusion_wheel, peak_track, split_axle, yawsplit_update
from ..kernels.mlp import mlp_forward
from ..kernels.observer import (
    RID_AX_MAX,
    RID_DELTA_MAX,
    RID_R_MIN,
    RID_V_MIN,
    radius_learn,
    radius_ratio,
    velocity_observer_step,
    vy_pull_gain,
    wheel_vx_cs,
)
from ..kernels.rls import RLS_MUX, RLS_MUY, ge_update, mu_resultant, rls_drop_reset, rls_update
from ..kernels.slip import slip_compute, slip_lin_util, slip_span_weight, slip_window_avg
from ..kernels.tireid import tireid_cap, tireid_changed, tireid_update
from . import layout as L

STEER_LEARN_V = 5.0  # m/s: steering-offset learning only above this speed ...
STEER_LEARN_R = 0.05  # rad/s: ... below this yaw rate ...
STEER_LEARN_AY = 1.0  # m/s^2: ... and this lateral acceleration
ATT_AX_MAX = 1.5  # m/s^2: attitude correction only below these accelerations (stage 4)
ATT_AY_MAX = 4.0
ATT_E_MAX = 1.0  # rad: the attitude's error bound at most what two angles clamped to +-0.5 rad can differ by
ALIGN_MAX_RAD = 0.12  # rad: the start-up alignment refuses a steeper attitude (a 12 % grade with the body's pitch)
# rad per m/s^2: the kinematic steering angle atan(L r / v_x) against the real one, the understeer gradient's
# share (4 deg/g, the top of the passenger-car range)
STEER_KIN_ERR = 0.007
# the centre-of-mass height's relative error: a wheel's load off its static share (the transfer, (4), (8)) is known to
# this share (a vehicle file's h is an estimate; the randomised suite draws +-20 %)
CG_H_REL_UNC = 0.2
YS_KEEP = 0.5  # the yaw-balance split stands while the imbalance stays above half its base threshold
YS_STIFF_MIN = 0.1  # the least share of the cornering stiffness the allowance assumes left under braking or driving
# rad/s road wheel: a new yaw-balance verdict only with the steering slower than this (1.5 deg/s; a 20 deg
# steering-wheel lane change at 0.5 Hz turns the road wheels at up to 4 deg/s)
YS_STEER_RATE = 0.026
# m/s: a standing car whose every valid wheel reads at least this in one sample did not accelerate there (1 g
# takes 0.3 s to it): the wheel signal restarted at speed (a spliced log, a gateway or ECU restart) and the
# velocity observer starts again from the wheels, as at power-on, instead of reading the whole difference as slip
RESTART_JUMP_MPS = 3.0
ROLL_DRIVE_RATIO = 3.0  # roll_share: a driven wheel slips forward by at least this times the free-rolling band
ROLL_STIFF_MAX = 2.0  # roll_share: a rolling wheel's slip stiffness at most this times the nominal c_kappa (the
# randomised suite draws 0.6-1.6 x), for the drive force it may hide inside the band
# the tire identification's gate (stage_tire_id): straight, gentle, fast enough for slip ratios to resolve
TID_V_MIN = 8.0  # m/s
TID_AY_MAX = 1.5  # m/s^2
TID_DELTA_MAX = 0.03  # rad road-wheel angle
TID_KAPPA_MAX = 0.05  # no wheel slips more (a wheel at that slip is not in its linear range on any road)
TID_HI_SHARE = 0.3  # and the axle-sum utilisation below this share of every wheel's upper bound
TID_LP_HZ = 5.0  # the regressors' low-pass (a 50 Hz update then sees nearly independent samples)
TID_SETTLE_S = 0.3  # the gate open this long before the low-passed regressors are used
TID_THETA_MIN, TID_THETA_MAX = 0.4, 2.5  # the relative stiffness the inversion accepts from the identification
TID_SD_FAST = 0.1  # a tire change is judged once the short estimate's standard deviation is below this ...
TID_K_SD = 4.0  # ... and it stands this many combined standard deviations and tire_change_rel away ...
TID_CHANGE_S = 2.0  # ... for this long (s of gated driving)
TID_REPORT_S = 10.0  # the tire-change fault stays reported at least this long (s)


@njit(inline="always")
def _v2(buf, off, shape):
    """The 2-D table of ``shape`` at ``buf[off:]`` (shapes from layout.py)."""
    return view2d(buf, off, shape[0], shape[1])


@njit(inline="always")
def _b(x):
    return 1.0 if x else 0.0


@njit(inline="always")
def _ok(u, u_t_ns, pf, pi, k, t_ns):
    """Input k is usable: its profile has it, its value is finite, plausible (|u| <= its limit) and younger than
    its timeout (read by flat index: a slice here would be a view with reference counting, per input and cycle)."""
    to = pi[L.PI_TIMEOUT + k]
    return to > 0 and math.isfinite(u[k]) and abs(u[k]) <= pf[L.PF_LIMIT + k] and (t_ns - u_t_ns[k]) <= to


@njit(inline="always")
def _still(u, u_t_ns, pf, pi, k, t_ns):
    """Wheel input k, older than its timeout, is a standstill value (|w| R at most the standstill speed) of a
    message that may slow down while the car stands (profile standstill_rate_hz), within that rate's timeout."""
    to = pi[L.PI_STILL_TIMEOUT + k]
    return (to > 0 and math.isfinite(u[k]) and abs(u[k]) * pf[L.PF_P + L.P_R] <= pf[L.PF_P + L.P_STANDSTILL]
            and (t_ns - u_t_ns[k]) <= to)


@njit(inline="always")
def stage_validity(t_ns, u, u_t_ns, pf, pi, sf, si):
    """1. This cycle's dt (the measured spacing where plausible) and every input's validity."""
    p = L.PF_P
    dt = pf[p + L.P_DT]
    ti = L.SI_TI
    if si[ti + L.TI_STEPS] > 0:
        dt_meas = (t_ns - si[ti + L.TI_T_PREV]) * 1e-9
        if dt_meas > 0.2 * dt and dt_meas < 5.0 * dt:
            dt = dt_meas
    si[ti + L.TI_T_PREV] = t_ns
    si[ti + L.TI_STEPS] += 1
    sf[L.V_DT] = dt
    faults = 0
    ok_ax = _ok(u, u_t_ns, pf, pi, inputs.IN_AX, t_ns)
    ok_ay = _ok(u, u_t_ns, pf, pi, inputs.IN_AY, t_ns)
    ok_az = _ok(u, u_t_ns, pf, pi, inputs.IN_AZ, t_ns)
    ok_p = _ok(u, u_t_ns, pf, pi, inputs.IN_ROLL_RATE, t_ns)
    ok_q = _ok(u, u_t_ns, pf, pi, inputs.IN_PITCH_RATE, t_ns)
    ok_r = _ok(u, u_t_ns, pf, pi, inputs.IN_YAW_RATE, t_ns)
    ok_st = _ok(u, u_t_ns, pf, pi, inputs.IN_STEER_DEG, t_ns)
    core = ok_ax and ok_ay and ok_r
    if not core:
        faults |= C.F_CORE_MISSING
    if not ok_az:
        faults |= C.F_AZ_MISSING
    if not ok_p:
        faults |= C.F_ROLL_MISSING
    if not ok_q:
        faults |= C.F_PITCH_MISSING
    if not ok_st:
        faults |= C.F_STEER_MISSING
    n_w = 0
    for i in range(4):
        ok = _ok(u, u_t_ns, pf, pi, inputs.IN_W_FL + i, t_ns) or _still(u, u_t_ns, pf, pi, inputs.IN_W_FL + i, t_ns)
        sf[L.V_OK_W0 + i] = _b(ok)
        if ok:
            n_w += 1
        else:
            faults |= C.F_WHEEL_MISSING
    sf[L.V_OK_AX] = _b(ok_ax)
    sf[L.V_OK_AY] = _b(ok_ay)
    sf[L.V_OK_AZ] = _b(ok_az)
    sf[L.V_OK_P] = _b(ok_p)
    sf[L.V_OK_Q] = _b(ok_q)
    sf[L.V_OK_R] = _b(ok_r)
    sf[L.V_OK_ST] = _b(ok_st)
    sf[L.V_CORE] = _b(core)
    sf[L.V_NW] = n_w
    sf[L.V_FAULTS] = faults


@njit(inline="always")
def stage_conditioning(u, u_t_ns, pf, sf, si):
    """2. The IMU channels through their low-pass; the gyro rates differentiated on their own sample times
    (a held 100 Hz rate gives no spikes), then low-passed."""
    p = L.PF_P
    x = L.SF_X
    sc = L.SF_SCRATCH
    ok_p, ok_q, ok_r = sf[L.V_OK_P] != 0.0, sf[L.V_OK_Q] != 0.0, sf[L.V_OK_R] != 0.0
    sf[sc + L.S_IN6 + L.CH_AX] = u[inputs.IN_AX] if sf[L.V_OK_AX] != 0.0 else math.nan
    sf[sc + L.S_IN6 + L.CH_AY] = u[inputs.IN_AY] if sf[L.V_OK_AY] != 0.0 else math.nan
    sf[sc + L.S_IN6 + L.CH_AZ] = u[inputs.IN_AZ] if sf[L.V_OK_AZ] != 0.0 else math.nan
    sf[sc + L.S_IN6 + L.CH_P] = u[inputs.IN_ROLL_RATE] if ok_p else math.nan
    sf[sc + L.S_IN6 + L.CH_Q] = u[inputs.IN_PITCH_RATE] if ok_q else math.nan
    sf[sc + L.S_IN6 + L.CH_R] = u[inputs.IN_YAW_RATE] if ok_r else math.nan
    biquad_step(_v2(pf, L.PF_LPF, L.SH_LPF_C), _v2(sf, L.SF_LPF, L.SH_LPF_Z),
                sf[sc + L.S_IN6:sc + L.S_IN6 + L.N_LPF], sf[sc + L.S_OUT6:sc + L.S_OUT6 + L.N_LPF])
    out6 = sc + L.S_OUT6
    sf[L.V_PR] = sf[out6 + L.CH_P] - sf[x + L.X_BP] if ok_p else 0.0
    sf[L.V_QR] = sf[out6 + L.CH_Q] - sf[x + L.X_BQ] if ok_q else 0.0
    sf[L.V_RR] = sf[out6 + L.CH_R] - sf[x + L.X_BR] if ok_r else 0.0
    d3 = sc + L.S_D3
    sf[d3] = u[inputs.IN_ROLL_RATE] if ok_p else math.nan
    sf[d3 + 1] = u[inputs.IN_PITCH_RATE] if ok_q else math.nan
    sf[d3 + 2] = u[inputs.IN_YAW_RATE] if ok_r else math.nan
    # inputs roll, pitch, yaw rate are consecutive slots: their sample times are u_t_ns[3:6]
    sample_diff(sf[d3:d3 + L.N_RATES], u_t_ns[inputs.IN_ROLL_RATE:inputs.IN_ROLL_RATE + L.N_RATES],
                sf[L.SF_DLAST:L.SF_DLAST + L.N_RATES], si[L.SI_DLAST_T:L.SI_DLAST_T + L.N_RATES],
                sf[L.SF_DRAW:L.SF_DRAW + L.N_RATES], pf[p + L.P_DT_MIN], pf[p + L.P_DT_MAX])
    df3 = sc + L.S_DF3
    biquad_step(_v2(pf, L.PF_DLPF, L.SH_DLPF_C), _v2(sf, L.SF_DLPF, L.SH_DLPF_Z),
                sf[L.SF_DRAW:L.SF_DRAW + L.N_RATES], sf[df3:df3 + L.N_RATES])
    sf[L.V_PD] = sf[df3] if ok_p else 0.0
    sf[L.V_QD] = sf[df3 + 1] if ok_q else 0.0
    sf[L.V_RD] = sf[df3 + 2] if ok_r else 0.0


@njit(inline="always")
def stage_body(pf, sf):
    """3. Body accelerations: gravity removed with the estimated attitude, the IMU lever arm to the centre
    of mass."""
    p = L.PF_P
    x = L.SF_X
    out6 = L.SF_SCRATCH + L.S_OUT6
    g = pf[p + L.P_G]
    fx = sf[out6 + L.CH_AX]
    fy = sf[out6 + L.CH_AY]
    if sf[L.V_OK_AZ] != 0.0:
        fz = sf[out6 + L.CH_AZ] - sf[x + L.X_BAZ]
    else:
        fz = g * math.cos(sf[x + L.X_PHI]) * math.cos(sf[x + L.X_THETA])  # no heave information: z'' = 0
    axk, ayk, azk = gravity_remove(fx, fy, fz, sf[x + L.X_PHI], sf[x + L.X_THETA], g)
    axk, ayk, azk = lever_arm_remove(axk, ayk, azk, sf[L.V_PR], sf[L.V_QR], sf[L.V_RR], sf[L.V_PD], sf[L.V_QD],
                                     sf[L.V_RD], pf[p + L.P_IMU_X], pf[p + L.P_IMU_Y], pf[p + L.P_IMU_Z])
    if sf[L.V_CORE] == 0.0:
        axk = math.nan
        ayk = math.nan
    sf[L.V_FX] = fx
    sf[L.V_FY] = fy
    sf[L.V_AXK] = axk
    sf[L.V_AYK] = ayk
    sf[L.V_AZK] = azk


@njit(inline="always")
def _align(sf, x, phi, theta, fx, fy, vx, r, vref, g, dt, window_s, ok):
    """Start-up (a restart may come at speed): roll and pitch from the gravity over a window of window_s in which
    the wheels give the body's acceleration and v_x r its lateral one (all four valid, not slipping, not sliding,
    |f_x| small): pitch asin((dv/T - mean f_x) / g) with dv the wheels' (``vref``: their mean) speed change over
    the window (exact, no filter lag),
    roll asin(mean(f_y - v_x r) / (g cos theta)). A window broken off starts again. Returns (phi, theta): the
    window's attitude once it is complete (X_ALIGNED set), else the integrated ones unchanged. A window of 0: no
    alignment (the attitude starts at zero, as the tests' level drives do)."""
    if window_s <= 0.0:
        sf[x + L.X_ALIGNED] = 1.0
        return phi, theta
    if not ok:
        sf[x + L.X_AL_N] = 0.0
        return phi, theta
    if sf[x + L.X_AL_N] == 0.0:
        sf[x + L.X_AL_T] = 0.0
        sf[x + L.X_AL_V0] = vref
        sf[x + L.X_AL_FX] = 0.0
        sf[x + L.X_AL_FY] = 0.0
    else:
        sf[x + L.X_AL_T] += dt
        sf[x + L.X_AL_FX] += fx * dt
        sf[x + L.X_AL_FY] += (fy - vx * r) * dt
    sf[x + L.X_AL_N] += 1.0
    t_w = sf[x + L.X_AL_T]
    if t_w < window_s:
        return phi, theta
    sf[x + L.X_AL_N] = 0.0  # complete: judged below, started again if refused
    a_w = (vref - sf[x + L.X_AL_V0]) / t_w
    s_th = (a_w - sf[x + L.X_AL_FX] / t_w) / g
    s_phi = sf[x + L.X_AL_FY] / (t_w * g)
    # the wheels gave the body's acceleration only if they did not spin up or lock: a wheel acceleration beyond the
    # gentle range, or an attitude no road and suspension give (ALIGN_MAX_RAD), is slip, not gravity
    if abs(a_w) >= ATT_AX_MAX or abs(s_th) > math.sin(ALIGN_MAX_RAD) or abs(s_phi) > math.sin(ALIGN_MAX_RAD):
        return phi, theta
    sf[x + L.X_ALIGNED] = 1.0
    th = math.asin(s_th)
    return math.asin(min(max(s_phi / math.cos(th), -1.0), 1.0)), th


@njit(inline="always")
def stage_velocities(u, pf, sf):
    """4. Steering offset, the velocity observer, the side-slip monitor, attitude and biases."""
    p = L.PF_P
    x = L.SF_X
    sc = L.SF_SCRATCH
    core = sf[L.V_CORE] != 0.0
    ok_st = sf[L.V_OK_ST] != 0.0
    rr = sf[L.V_RR]
    axk = sf[L.V_AXK]
    ayk = sf[L.V_AYK]
    fx = sf[L.V_FX]
    fy = sf[L.V_FY]
    dt = sf[L.V_DT]
    g = pf[p + L.P_G]
    faults = np.int64(sf[L.V_FAULTS])
    # Steering-wheel offset: a relative-to-power-on angle (the Ford logs) has an unknown straight-ahead
    # value. While driving straight (v_x > 5 m/s, small yaw rate and a_y) the kinematic single track
    # says delta_sw = ratio * atan(L r / v_x); the difference is learned slowly as the offset.
    if (ok_st and core and sf[x + L.X_VX] > STEER_LEARN_V and abs(rr) < STEER_LEARN_R
            and abs(ayk) < STEER_LEARN_AY):
        expected = math.degrees(math.atan(pf[p + L.P_L] * rr / sf[x + L.X_VX])) * pf[p + L.P_STEER_RATIO]
        sf[x + L.X_STEER_OFF] += pf[p + L.P_KSTEER] * (u[inputs.IN_STEER_DEG] - expected - sf[x + L.X_STEER_OFF])
        sf[x + L.X_STEER_T] += dt
    # what the learning has not yet removed of a relative angle's power-on offset (tau_steer = dt / k_steer): beyond
    # the slip angle's own dead band the angle is not used (a 360 deg offset read the fronts' cos(delta) as slip)
    steer_unc = pf[p + L.P_STEER_UNC0] * math.exp(-sf[x + L.X_STEER_T] * pf[p + L.P_KSTEER] / pf[p + L.P_DT])
    if ok_st and steer_unc > pf[p + L.P_ALPHA_DEAD]:
        ok_st = False
        sf[L.V_OK_ST] = 0.0
        faults |= C.F_STEER_UNLEARNED
    steer_deg = u[inputs.IN_STEER_DEG] - sf[x + L.X_STEER_OFF]
    vx = sf[x + L.X_VX]
    if ok_st:
        delta = steer_deg * (math.pi / 180.0) / pf[p + L.P_STEER_RATIO]
    else:
        # no usable steering angle: the kinematic single track's, from the yaw rate; it differs from the real one
        # by the axles' slip-angle difference, at most STEER_KIN_ERR per m/s^2 of a_y (the fronts' dead band)
        delta = math.atan(pf[p + L.P_L] * rr / max(vx, pf[p + L.P_VMIN])) if core else 0.0
        steer_unc = STEER_KIN_ERR * abs(ayk) if core else 0.0
    sf[L.V_STEER_UNC] = steer_unc
    vy = sf[x + L.X_VY]
    # the rolling radius: the nominal, or times what the yaw rate taught (radius_learn below)
    r_w = pf[p + L.P_R] * (radius_ratio(sf[x + L.X_RID_YY], sf[x + L.X_RID_XY]) if pf[p + L.P_RID] != 0.0 else 1.0)
    sf[L.V_R] = r_w
    cand = sc + L.S_NNW  # temporary: per-wheel v_x candidates
    n_w = np.int64(sf[L.V_NW])
    cd, sd = math.cos(delta), math.sin(delta)  # the fronts' angle; the rears' cos and sin are 1 and 0
    for i in range(4):
        if sf[L.V_OK_W0 + i] != 0.0:
            sf[cand + i] = wheel_vx_cs(u[inputs.IN_W_FL + i], r_w, pf[p + L.P_XC + i], pf[p + L.P_YC + i],
                                       vy, rr, cd if i < 2 else 1.0, sd if i < 2 else 0.0)
        else:
            sf[cand + i] = math.nan
    ax_obs = axk if core else 0.0
    ay_obs = ayk if core else 0.0
    if n_w > 0 and sf[x + L.X_INIT] != 0.0 and abs(vx) < pf[p + L.P_VMIN]:
        jumped = True
        for i in range(4):
            if math.isfinite(sf[cand + i]) and sf[cand + i] < RESTART_JUMP_MPS:
                jumped = False
        if jumped:
            sf[x + L.X_INIT] = 0.0
    if sf[x + L.X_INIT] == 0.0 and n_w > 0:
        s = 0.0
        for i in range(4):
            if math.isfinite(sf[cand + i]):
                s += sf[cand + i]
        vx = s / n_w
        sf[x + L.X_VREF_PREV] = vx
        sf[x + L.X_INIT] = 1.0
    # in a slide (last cycle's side-slip monitor) the single-track model's steady v_y is wrong: within the
    # slide window v_y integrates a_y - v_x r alone
    slide_obs = sf[x + L.X_SIDESLIP] > pf[p + L.P_SIDESLIP_MAX] and sf[x + L.X_SLIDE_S] < pf[p + L.P_SLIDE_WINDOW]
    k_vy = 0.0 if slide_obs else pf[p + L.P_KVY]
    k_vy = vy_pull_gain(k_vy, pf[p + L.P_KVY_TURN], ay_obs, g, pf[p + L.P_VY_TURN_LO], pf[p + L.P_VY_TURN_HI])
    # the body's v_y changing (last cycle's side-slip rate): on the slip side of the linear-model bound the
    # integration carries it (a gradual spin: a_y - v_x r at 1.2 m/s^2 for seconds, randomised seed 98)
    k_vy_drift = min(k_vy, pf[p + L.P_KVY_DRIFT]) if sf[x + L.X_SIDESLIP] > pf[p + L.P_VY_DRIFT_RATE] else k_vy
    vx, vy, vref, slipping = velocity_observer_step(
        vx, vy, sf[cand], sf[cand + 1], sf[cand + 2], sf[cand + 3], n_w, ax_obs, ay_obs, rr, pf[p + L.P_M],
        pf[p + L.P_LF], pf[p + L.P_L], pf[p + L.P_CAR], dt, pf[p + L.P_KVX], pf[p + L.P_KVX_SLIP],
        pf[p + L.P_SLIP_TOL], k_vy, pf[p + L.P_VMIN], pf[p + L.P_A_THR], pf[p + L.P_A_TOL],
        delta if (ok_st and core) else math.nan, g * pf[p + L.P_CALPHA], pf[p + L.P_VYF_TOL] + steer_unc, k_vy_drift)
    sf[x + L.X_VX] = vx
    sf[x + L.X_VY] = vy
    if math.isfinite(vref):
        sf[x + L.X_VDOT] += pf[p + L.P_KVDOT] * ((vref - sf[x + L.X_VREF_PREV]) / dt - sf[x + L.X_VDOT])
        sf[x + L.X_VREF_PREV] = vref
    # locked wheels read 0 while the car slides: the observer's a_x prediction then departs from them
    # (slipping), and standstill learning there would pull the pitch toward a_x / g
    standing = math.isfinite(vref) and abs(vref) < pf[p + L.P_STANDSTILL] and not slipping
    moving = vx > pf[p + L.P_VMIN] and not slipping
    if standing:
        faults |= C.F_STANDSTILL
    if vx < -pf[p + L.P_VMIN]:
        faults |= C.F_REVERSING
    # side-slip rate v_y' ~ a_y - v_x r, peak-held: the car slides. For slide_window_s at a yaw rate below
    # slide_yaw_rate_max the slips come from the integrated v_y and the corner forces stay the tires';
    # beyond (a spin) the slips are unknown and the lateral force's share by load no tire's: nothing is observable
    if core:
        e = abs(ay_obs - vx * rr)
        ss = sf[x + L.X_SIDESLIP]
        sf[x + L.X_SIDESLIP] = e if e > ss else ss + pf[p + L.P_KSIDESLIP] * (e - ss)
    sliding = core and sf[x + L.X_SIDESLIP] > pf[p + L.P_SIDESLIP_MAX]
    if sliding:
        faults |= C.F_BODY_SLIDING
        sf[x + L.X_SLIDE_S] += dt
    else:
        sf[x + L.X_SLIDE_S] = 0.0
    spinning = sliding and not (abs(rr) < pf[p + L.P_SLIDE_R_MAX] and sf[x + L.X_SLIDE_S] <= pf[p + L.P_SLIDE_WINDOW])
    # The attitude references assume a_x = dv_x/dt of the wheels and a_y = v_x r: both fail under hard
    # braking/driving (a constant slip s makes the wheels decelerate (1 - s) times slower) and near the
    # tire limit, so the slow correction runs in gentle driving only.
    # In a slide a_y = v_x r fails by the side-slip rate itself: no correction either, nor while the side-slip-rate
    # monitor reads above att_sideslip_max_mps2 (v_y changing) - for at most the slide window of the time that gate
    # alone holds it: in steady driving the monitor reads g x the roll's own error, or a bank it has not learned, which
    # only the correction removes
    ss_ok = sf[x + L.X_SIDESLIP] <= pf[p + L.P_ATT_SS]
    gentle = abs(fx) < ATT_AX_MAX and abs(fy) < ATT_AY_MAX and not sliding
    if ss_ok:
        sf[x + L.X_ATT_SHUT] = 0.0
    elif core and moving and gentle:
        sf[x + L.X_ATT_SHUT] += dt
    gentle = gentle and (ss_ok or sf[x + L.X_ATT_SHUT] > pf[p + L.P_SLIDE_WINDOW])
    att_on = core and (standing or (moving and gentle))
    phi, theta = attitude_update(sf[x + L.X_PHI], sf[x + L.X_THETA], sf[L.V_PR], sf[L.V_QR], fx, fy, vx,
                                 sf[x + L.X_VDOT], rr, g, dt, pf[p + L.P_KATT], att_on)
    if sf[x + L.X_ALIGNED] == 0.0:
        # the window's speed: the mean of all four wheels (the observer's reference switches between the fastest,
        # the mean and the slowest wheel with the sign of a_x, which carries the unknown gravity here)
        v4 = 0.0
        for i in range(4):
            v4 += sf[cand + i]
        v4 *= 0.25
        phi, theta = _align(sf, x, phi, theta, fx, fy, vx, rr, v4, g, dt, pf[p + L.P_ATT_ALIGN],
                            core and n_w == 4 and math.isfinite(v4) and not slipping and not sliding
                            and abs(fx) < ATT_AX_MAX)
    sf[x + L.X_PHI] = phi
    sf[x + L.X_THETA] = theta
    out6 = sc + L.S_OUT6
    if standing and core:
        sf[x + L.X_BIAS_T] += dt
        kb = pf[p + L.P_KBIAS]
        if sf[L.V_OK_P] != 0.0:
            sf[x + L.X_BP] = bias_update(sf[x + L.X_BP], sf[out6 + L.CH_P], 0.0, kb)
        if sf[L.V_OK_Q] != 0.0:
            sf[x + L.X_BQ] = bias_update(sf[x + L.X_BQ], sf[out6 + L.CH_Q], 0.0, kb)
        sf[x + L.X_BR] = bias_update(sf[x + L.X_BR], sf[out6 + L.CH_R], 0.0, kb)
    # the vertical offset (the Ford logs read 9.74 m/s^2 level) also in gentle driving (side-slip gate included): on
    # average the body neither rises nor sinks, so f_z - g cos(phi) cos(theta) is offset and noise
    if sf[L.V_OK_AZ] != 0.0 and core and (standing or (moving and gentle)):
        sf[x + L.X_BAZ] = bias_update(sf[x + L.X_BAZ], sf[out6 + L.CH_AZ], g * math.cos(phi) * math.cos(theta),
                                      pf[p + L.P_KBIAS])
    # the rolling radius from the yaw rate, on the axle the car does not drive (P_RID: 1 front, 2 rear), turning
    # gently at speed: its wheels roll freely, and their difference is the track times the yaw rate
    rid = np.int64(pf[p + L.P_RID])
    if rid != 0:
        a = 0 if rid == 1 else 2
        if (core and vx >= RID_V_MIN and abs(rr) >= RID_R_MIN and abs(ax_obs) <= RID_AX_MAX and not slipping
                and not sliding and sf[x + L.X_SIDESLIP] <= pf[p + L.P_ATT_SS] and sf[L.V_OK_W0 + a] != 0.0
                and sf[L.V_OK_W0 + a + 1] != 0.0
                and (a == 2 or (ok_st and abs(delta) <= RID_DELTA_MAX))):
            sf[x + L.X_RID_YY], sf[x + L.X_RID_XY] = radius_learn(
                sf[x + L.X_RID_YY], sf[x + L.X_RID_XY], u[inputs.IN_W_FL + a], u[inputs.IN_W_FL + a + 1],
                pf[p + L.P_R], pf[p + L.P_YC + a] - pf[p + L.P_YC + a + 1], rr, math.cos(delta) if a == 0 else 1.0, dt)
    sf[L.V_DELTA] = delta
    sf[L.V_STEER_DEG] = steer_deg
    sf[L.V_VX] = vx
    sf[L.V_VY] = vy
    sf[L.V_VREF] = vref
    sf[L.V_SLIPPING] = _b(slipping)
    sf[L.V_SLIDING] = _b(sliding)
    sf[L.V_SPINNING] = _b(spinning)
    sf[L.V_PHI] = phi
    sf[L.V_THETA] = theta
    sf[L.V_AX_OBS] = ax_obs
    sf[L.V_AY_OBS] = ay_obs
    sf[L.V_GATE_CAR] = _b(core and vx > pf[p + L.P_VMIN] and not spinning)
    sf[L.V_ALIGNED] = sf[x + L.X_ALIGNED]
    # what the standstill learning has not yet removed of a bias up to gyro_bias_max (tau_bias = dt / k_bias)
    sf[L.V_BIAS_UNC] = pf[p + L.P_GYRO_BIAS] * math.exp(-sf[x + L.X_BIAS_T] * pf[p + L.P_KBIAS] / pf[p + L.P_DT])
    # the attitude error that bias leaves: b tau_att against the correction, growing b per second while the correction
    # is off (hard braking or driving, a turn beyond ATT_AY_MAX, a side-slip rate, a slide, below v_min), decaying back
    # with tau_att once it runs
    # (only while the core inputs come: a service waiting for its first frames has no attitude to tilt)
    if core:
        e = sf[x + L.X_ATT_E] + dt * sf[L.V_BIAS_UNC]
        if att_on:
            e -= pf[p + L.P_KATT] * e
        sf[x + L.X_ATT_E] = min(e, ATT_E_MAX)
    sf[L.V_FAULTS] = faults


@njit(inline="always")
def stage_corner_forces(t_ns, u, u_t_ns, pf, pi, sf, si):
    """5a. Per corner: accelerations (2)-(3), effective normal acceleration (10) through the ARX filter (12),
    effective planar accelerations (9)/(13) in the wheel frame (14), and the wheel torques' share."""
    p = L.PF_P
    sc = L.SF_SCRATCH
    g = pf[p + L.P_G]
    core = sf[L.V_CORE] != 0.0
    axk, ayk, azk = sf[L.V_AXK], sf[L.V_AYK], sf[L.V_AZK]
    vx = sf[L.V_VX]
    delta = sf[L.V_DELTA]
    cd, sd = math.cos(delta), math.sin(delta)  # (14)'s rotation of the fronts; the rears' is the identity
    lt = pf[p + L.P_LOAD_TRANSFER] != 0.0
    df0, df1, df2, df3 = load_transfer(sf[L.V_AX_OBS], sf[L.V_AY_OBS], pf[p + L.P_M], pf[p + L.P_H], pf[p + L.P_L],
                                       pf[p + L.P_LW], lt)
    for i in range(4):
        axc, ayc, azc = corner_accel(axk, ayk, azk, sf[L.V_PD], sf[L.V_QD], sf[L.V_RD], sf[L.V_RR], vx, sf[L.V_VY],
                                     pf[p + L.P_XC + i], pf[p + L.P_YC + i], pf[p + L.P_CORIOLIS] != 0.0)  # (2)-(3)
        sf[sc + L.S_AXC + i] = axc
        sf[sc + L.S_AYC + i] = ayc
        sf[sc + L.S_AZE + i] = azc + pf[p + L.P_ETAX + i] * axk + pf[p + L.P_ETAY + i] * ayk  # (10)
    arx_step(_v2(pf, L.PF_ARX, L.SH_ARX_C), _v2(sf, L.SF_ARX, L.SH_ARX_Z), sf[sc + L.S_AZE:sc + L.S_AZE + 4],
             sf[sc + L.S_AZT:sc + L.S_AZT + 4])  # (12)
    # (9)'s factor F_z_eff / F_z for a_x. (13) computes F_z as F_z_eff - W/2: F_z_eff comes through the
    # suspension filter (12) with its lag, W of (4) at once, so at the onset of braking the difference fell
    # below the static load and the front force read +35 % (sixdof_40kmh_braking, 10.6 s). In steady state
    # (12) carries W_x and F_z_eff - W/2 is the static (m_s + m_u) g of (7), which x_factor_static uses
    # always. a_y keeps (13): in steady cornering its F_z_eff - W_y/2 carries the roll-stiffness split
    # between the axles that (4)'s halves do not (the static form read Song cases 1, 3, 5 0.01-0.03 lower).
    x_static = lt and pf[p + L.P_XFACTOR_STATIC] != 0.0
    for i in range(4):
        dfi = df0 if i == 0 else (df1 if i == 1 else (df2 if i == 2 else df3))
        axe, aye, fz_i, loaded = effective_planar(sf[sc + L.S_AXC + i], sf[sc + L.S_AYC + i], sf[sc + L.S_AZT + i],
                                                  pf[p + L.P_MC + i], dfi, g, pf[p + L.P_FZ_MIN])  # (9), (13)
        if x_static and loaded:
            axe = sf[sc + L.S_AXC + i] * fz_i / (pf[p + L.P_MC + i] * g)
        axw, ayw = steer_rotate_cs(axe, aye, cd if i < 2 else 1.0, sd if i < 2 else 0.0)  # (14)
        sf[sc + L.S_AXW + i] = axw
        sf[sc + L.S_AYW + i] = ayw
        sf[sc + L.S_FZI + i] = fz_i
        sf[sc + L.S_LOADED + i] = 1.0 if loaded else 0.0
    # each wheel's own force (T - J w') / R, through the 6-DoF signals' low-pass (the same 50 Hz design, so
    # both sides of the split are of one time); a locked wheel's brake torque is a reaction, not its force
    win = sc + L.S_WIN
    for i in range(4):
        sf[win + i] = u[inputs.IN_W_FL + i] if sf[L.V_OK_W0 + i] != 0.0 else math.nan
    sample_diff(sf[win:win + 4], u_t_ns[inputs.IN_W_FL:inputs.IN_W_FL + 4], sf[L.SF_WLAST:L.SF_WLAST + 4],
                si[L.SI_WLAST_T:L.SI_WLAST_T + 4], sf[L.SF_WDRAW:L.SF_WDRAW + 4], pf[p + L.P_DT_MIN],
                pf[p + L.P_DT_MAX])
    for i in range(4):
        turning = sf[L.V_OK_W0 + i] != 0.0 and u[inputs.IN_W_FL + i] * sf[L.V_R] >= pf[p + L.P_TQ_LOCK] * vx
        if turning and _ok(u, u_t_ns, pf, pi, inputs.IN_TQ_FL + i, t_ns):
            sf[sc + L.S_FTQIN + i] = wheel_torque_force(u[inputs.IN_TQ_FL + i], sf[L.SF_WDRAW + i], sf[L.V_R],
                                                        pf[p + L.P_J_WHEEL])
        else:
            sf[sc + L.S_FTQIN + i] = math.nan
    biquad_step(_v2(pf, L.PF_LPF, L.SH_LPF_C)[:4], _v2(sf, L.SF_TQLPF, L.SH_TQ_Z),
                sf[sc + L.S_FTQIN:sc + L.S_FTQIN + 4], sf[sc + L.S_FTQ:sc + L.S_FTQ + 4])
    for i in range(4):
        on = (pf[p + L.P_TQ_SHARE] != 0.0 and core and vx > pf[p + L.P_VMIN] and math.isfinite(sf[sc + L.S_FTQIN + i])
              and sf[sc + L.S_LOADED + i] != 0.0)
        sf[sc + L.S_TQON + i] = 1.0 if on else 0.0
    n_tq = torque_share(sf[sc + L.S_AXW:sc + L.S_AXW + 4], pf[p + L.P_MC:p + L.P_MC + 4],
                        sf[sc + L.S_FZI:sc + L.S_FZI + 4], sf[sc + L.S_FTQ:sc + L.S_FTQ + 4],
                        sf[sc + L.S_TQON:sc + L.S_TQON + 4], pf[p + L.P_TQ_TOL], pf[p + L.P_TQ_SUM_TOL],
                        pf[p + L.P_TQ_SUM_FLOOR], sf[sc + L.S_TQC:sc + L.S_TQC + 4], sf[sc + L.S_TQU:sc + L.S_TQU + 4])
    if n_tq < 0:
        sf[L.V_FAULTS] = np.int64(sf[L.V_FAULTS]) | C.F_TORQUE_IMPLAUSIBLE
    sf[L.V_NTQ] = n_tq
    for i in range(4):
        sf[sc + L.S_RSU + i] = 0.0
    if n_tq <= 0 and pf[p + L.P_ROLL_SHARE] != 0.0 and core and vx > pf[p + L.P_VMIN]:
        # no torques to tell the wheels' forces apart: a free-rolling axle in traction carries none (roll_share)
        for i in range(4):
            kap = math.nan
            if sf[L.V_OK_W0 + i] != 0.0:
                kap, _ = slip_compute(vx, sf[L.V_VY], sf[L.V_RR], u[inputs.IN_W_FL + i], sf[L.V_R],
                                      pf[p + L.P_LF] if i < 2 else -pf[p + L.P_LR], pf[p + L.P_YC + i],
                                      delta if i < 2 else 0.0, pf[p + L.P_VMIN])
            sf[sc + L.S_KAP + i] = kap
            sf[sc + L.S_RSON + i] = sf[sc + L.S_LOADED + i]
        roll_share(sf[sc + L.S_AXW:sc + L.S_AXW + 4], pf[p + L.P_MC:p + L.P_MC + 4], sf[sc + L.S_FZI:sc + L.S_FZI + 4],
                   sf[sc + L.S_KAP:sc + L.S_KAP + 4], sf[sc + L.S_RSON:sc + L.S_RSON + 4],
                   np.int64(pf[p + L.P_ROLL_SHARE]), max(pf[p + L.P_ROLL_FREE], pf[p + L.P_VX_ERR] / vx),
                   ROLL_DRIVE_RATIO,
                   ROLL_STIFF_MAX * pf[p + L.P_CKAPPA] * (pf[p + L.P_CK_REAR] if pf[p + L.P_ROLL_SHARE] == 1.0
                                                           else 1.0),  # the rolling axle's nominal
                   pf[p + L.P_FRR],
                   sf[sc + L.S_RSU:sc + L.S_RSU + 4])
    # the utilisation is an average over the RLS window: so is what the share may have put into it (a cycle where
    # the share does not fire still carries the window's shared force)
    kl = 1.0 - pf[p + L.P_LAMBDA]
    for i in range(4):
        fz_i = sf[sc + L.S_FZI + i]
        un = sf[sc + L.S_RSU + i] / fz_i if fz_i > 0.0 else 0.0
        sf[L.SF_RSUNC + i] += kl * (un - sf[L.SF_RSUNC + i])


@njit(inline="always")
def stage_corner_friction(u, pf, sf, out):
    """5b. Per corner: RLS (16) and the fast RLS with the friction-drop detector, gradient estimator (17),
    resultant (18), slips (19), the linear-model utilisation and the brush inversion."""
    p = L.PF_P
    x = L.SF_X
    sc = L.SF_SCRATCH
    g = pf[p + L.P_G]
    core = sf[L.V_CORE] != 0.0
    vx, vy, rr = sf[L.V_VX], sf[L.V_VY], sf[L.V_RR]
    delta = sf[L.V_DELTA]
    spinning = sf[L.V_SPINNING] != 0.0
    rls = _v2(sf, L.SF_RLS, L.SH_RLS)
    rls_f = _v2(sf, L.SF_RLSF, L.SH_RLS)
    u_vf = _v2(sf, L.SF_UVF, L.SH_UVF)
    ge = _v2(sf, L.SF_GE, L.SH_GE)
    ll = L.SF_LINLP
    sf[x + L.X_DROP_S] += sf[L.V_DT]
    tid = pf[p + L.P_TID] != 0.0
    for i in range(4):
        restart = 0
        azt = sf[sc + L.S_AZT + i]
        axw = sf[sc + L.S_AXW + i]
        ayw = sf[sc + L.S_AYW + i]
        fz_i = sf[sc + L.S_FZI + i]
        loaded = sf[sc + L.S_LOADED + i] != 0.0
        d_i = delta if i < 2 else 0.0
        phi_reg = azt + g
        if core and loaded:
            rls_update(rls, i, phi_reg, axw, ayw, pf[p + L.P_LAMBDA], pf[p + L.P_PMAX], pf[p + L.P_PHI_MIN])  # (16)
            rls_update(rls_f, i, phi_reg, axw, ayw, pf[p + L.P_LAMBDA_FAST], pf[p + L.P_PMAX], pf[p + L.P_PHI_MIN])
            restart = rls_drop_reset(rls_f, i, u_vf, phi_reg, axw, ayw, pf[p + L.P_KVF], pf[p + L.P_DROP_DELTA],
                                     pf[p + L.P_PHI_MIN])
            if restart:  # the fast window's slips restart with its utilisation; the paper's RLS goes on
                sf[ll + 4 * i] = math.nan
            ge_update(ge, i, phi_reg, axw, ayw, pf[p + L.P_GE_X], pf[p + L.P_GE_Y], pf[p + L.P_PHI_MIN])  # (17)
        sf[sc + L.S_RST + i] = 1.0 if restart else 0.0
        mux = rls[i, RLS_MUX]
        muy = rls[i, RLS_MUY]
        mu_use = mu_resultant(mux, muy)  # (18)
        w_ok = sf[L.V_OK_W0 + i] != 0.0
        x_axle = pf[p + L.P_LF] if i < 2 else -pf[p + L.P_LR]
        if w_ok and vx >= pf[p + L.P_VMIN]:
            # below v_min the slips are not computed: divided by v_min they read near -1 (full sliding) while
            # the car pulls away, and their window average would carry that past the gate at v_min
            kappa, alpha = slip_compute(vx, vy, rr, u[inputs.IN_W_FL + i], sf[L.V_R], x_axle, pf[p + L.P_YC + i],
                                        d_i, pf[p + L.P_VMIN])  # (19)
        else:
            kappa = math.nan
            alpha = math.nan
        # the fusion's utilisation: the paper's RLS, or the fast one when it is lower (a friction drop)
        u_f = min(mu_use, mu_resultant(rls_f[i, RLS_MUX], rls_f[i, RLS_MUY]))
        # the slip ratio's uncertainty grows as the speed falls: the observer's absolute error over v_x
        vden = max(abs(vx), pf[p + L.P_VMIN])
        k_dead = max(pf[p + L.P_KAPPA_DEAD], pf[p + L.P_VX_ERR] / vden)
        # an unlearned yaw-rate bias b moves the slip angle by (x_axle + v_y's share, at most L) b / v_x
        a_dead = pf[p + L.P_ALPHA_DEAD] + sf[L.V_BIAS_UNC] * (abs(x_axle) + pf[p + L.P_L]) / vden
        if i < 2:  # and a relative steering angle not yet learned the front wheels' by its offset
            a_dead += sf[L.V_STEER_UNC]
        ck = pf[p + L.P_CKAPPA] * (1.0 if i < 2 else pf[p + L.P_CK_REAR])
        ca = pf[p + L.P_CALPHA] * (1.0 if i < 2 else pf[p + L.P_CA_REAR])
        if tid:  # the axle's identified slip stiffness (stage_tire_id)
            ck *= min(max(sf[L.SF_TID + L.TID_TH + (0 if i < 2 else 1)], TID_THETA_MIN), TID_THETA_MAX)
        lin, sig = slip_lin_util(kappa, alpha, ck, ca, k_dead, a_dead)
        lin_now = lin
        sf[sc + L.S_LNOW + i] = lin_now
        # averaged over each RLS's window: the inversion compares utilisation and slip of one time span
        slip_window_avg(sf, ll + 4 * i, lin, sig, 1.0 - pf[p + L.P_LAMBDA_FAST])
        slip_window_avg(sf, ll + 4 * i + 2, lin, sig, 1.0 - pf[p + L.P_LAMBDA])
        r = pf[p + L.P_STEADY_RATIO]
        sf[sc + L.S_TRANS + i] = 1.0 if (lin_now * r < sf[ll + 4 * i] or mu_resultant(u_vf[i, 0], u_vf[i, 1]) >
                                         r * u_f + pf[p + L.P_UTIL_MARGIN]) else 0.0
        # where the paper's RLS is the smaller utilisation (a force rising, a brake's onset) its lag against the fast
        # window's slips would read as saturation: the slips of its own window
        w_s = slip_span_weight(mu_use, mu_resultant(rls_f[i, RLS_MUX], rls_f[i, RLS_MUY]), pf[p + L.P_SPAN_BLEND])
        lin = w_s * sf[ll + 4 * i + 2] + (1.0 - w_s) * sf[ll + 4 * i]
        sig = w_s * sf[ll + 4 * i + 3] + (1.0 - w_s) * sf[ll + 4 * i + 1]
        eps, mu_a = brush_invert(u_f, lin)
        if not (lin >= pf[p + L.P_MU_LIN_MIN]):  # slips too small for the ratio to mean anything
            eps = 0.0
            mu_a = math.nan
        if core and loaded and restart and eps >= pf[p + L.P_EPS_MIN]:
            # less utilisation at a saturated tire: a friction drop (a brake release lowers the slip)
            sf[x + L.X_DROP_S] = 0.0
        sf[sc + L.S_LIN + i] = lin
        sf[sc + L.S_SIG + i] = sig
        sf[sc + L.S_U + i] = 0.0 if spinning else u_f  # spinning: no lower bound either
        out[i, L.O_UX] = mux
        out[i, L.O_UY] = muy
        out[i, L.O_FZ] = fz_i
        out[i, L.O_FX] = pf[p + L.P_MC + i] * axw  # the force of (9)/(13)-(14) itself, before the RLS averages it
        out[i, L.O_KAPPA] = kappa
        out[i, L.O_ALPHA] = alpha
        out[i, L.O_MU_A] = mu_a
        out[i, L.O_EXC] = eps
        out[i, L.O_MU_GE] = mu_resultant(ge[i, 0], ge[i, 1])
        if not (core and w_ok):
            out[i, L.O_UX] = math.nan
            out[i, L.O_UY] = math.nan
            out[i, L.O_EXC] = math.nan
        sf[sc + L.S_NNX + 4 + i] = kappa


@njit(inline="always")
def stage_tire_id(pf, sf, out):
    """5c. The driven axle's slip stiffness from the axle-sum force against its slip over the rolling axle's, with
    an offset and a drag term (kernels/tireid.py), in gentle straight traction or cruise; a short-memory copy that
    moves away from it is a tire change (C.F_TIRE_CHANGED), and the long memory restarts from the short one. The
    rolling axle is the slip reference: braking, where every wheel slips and the velocity reference follows them,
    tells nothing."""
    p = L.PF_P
    t = L.SF_TID
    dt = sf[L.V_DT]
    driven = np.int64(pf[p + L.P_TID])
    if driven == 0:
        return
    vx = sf[L.V_VX]
    gate = (sf[L.V_GATE_CAR] != 0.0 and sf[L.V_ALIGNED] != 0.0 and sf[L.V_SLIPPING] == 0.0
            and sf[L.V_SLIDING] == 0.0 and vx >= TID_V_MIN and abs(sf[L.V_AY_OBS]) <= TID_AY_MAX
            and abs(sf[L.V_DELTA]) <= TID_DELTA_MAX)
    fz_t = 0.0
    fx_t = 0.0
    k_roll = 0.0
    hi_min = pf[p + L.P_MU_MAX]
    d0 = 0 if driven == 1 else 2  # the driven axle's first wheel
    r0 = 2 - d0  # the rolling axle's
    for i in range(4):
        k = out[i, L.O_KAPPA]
        fz = out[i, L.O_FZ]
        fx = out[i, L.O_FX]
        if not (sf[L.V_OK_W0 + i] != 0.0 and math.isfinite(k) and abs(k) <= TID_KAPPA_MAX and fz > 0.0
                and math.isfinite(fx)):
            gate = False
            continue
        fz_t += fz
        fx_t += fx
        if i == r0 or i == r0 + 1:
            k_roll += 0.5 * k
        h = sf[L.SF_HILP + i]
        if math.isfinite(h) and h < hi_min:
            hi_min = h
    x_d = 0.0
    y = 0.0
    if gate:
        y = fx_t / fz_t
        gate = y >= 0.0 and y <= min(pf[p + L.P_TID_UMAX], TID_HI_SHARE * hi_min)
    if gate:
        for i in range(d0, d0 + 2):
            x_d += out[i, L.O_FZ] * (out[i, L.O_KAPPA] - k_roll)
        x_d *= pf[p + L.P_CKAPPA] * (1.0 if driven == 1 else pf[p + L.P_CK_REAR]) / fz_t  # the axle's nominal
    lp = t + L.TID_LP
    if gate:
        kl = min(1.0, 2.0 * math.pi * TID_LP_HZ * dt)
        x0 = x_d if driven == 1 else 0.0
        x1 = x_d if driven == 2 else 0.0
        vr = vx / L.TID_V_REF
        v2 = vr * vr
        if math.isfinite(sf[lp]):
            sf[lp] += kl * (x0 - sf[lp])
            sf[lp + 1] += kl * (x1 - sf[lp + 1])
            sf[lp + 2] += kl * (y - sf[lp + 2])
            sf[lp + 3] += kl * (v2 - sf[lp + 3])
        else:
            sf[lp] = x0
            sf[lp + 1] = x1
            sf[lp + 2] = y
            sf[lp + 3] = v2
        sf[t + L.TID_ON_S] += dt
    else:
        for j in range(4):
            sf[lp + j] = math.nan
        sf[t + L.TID_ON_S] = 0.0
    sf[t + L.TID_N] += 1.0
    if sf[t + L.TID_FAULT_S] > 0.0:
        sf[t + L.TID_FAULT_S] = max(sf[t + L.TID_FAULT_S] - dt, 0.0)
    if sf[t + L.TID_FAULT_S] > 0.0:
        sf[L.V_FAULTS] = np.int64(sf[L.V_FAULTS]) | C.F_TIRE_CHANGED
    if not (gate and sf[t + L.TID_ON_S] >= TID_SETTLE_S and sf[t + L.TID_N] >= pf[p + L.P_TID_DECIM]):
        return
    sf[t + L.TID_N] = 0.0
    n = L.N_TID_PAR
    th = sf[t + L.TID_TH:t + L.TID_TH + n]
    pp = sf[t + L.TID_P:t + L.TID_P + n * n]
    ths = sf[t + L.TID_THS:t + L.TID_THS + n]
    pps = sf[t + L.TID_PS:t + L.TID_PS + n * n]
    f = sf[t + L.TID_F:t + L.TID_F + n]
    w = sf[t + L.TID_W:t + L.TID_W + n]
    f[0] = sf[lp]
    f[1] = sf[lp + 1]
    f[2] = 1.0
    f[3] = sf[lp + 3]
    v0 = pf[p + L.P_TID_V0]
    tireid_update(th, pp, f, sf[lp + 2], pf[p + L.P_TID_R], 1.0, pf[p + L.P_TID_Q], 2, w)
    tireid_update(ths, pps, f, sf[lp + 2], pf[p + L.P_TID_R], pf[p + L.P_TID_LAM_FAST], 0.0, 2, w)
    tireid_cap(pp, n, v0, 2, L.TID_V_OFFSET)
    tireid_cap(pps, n, v0, 2, L.TID_V_OFFSET)
    sf[t + L.TID_UPDATES] += 1.0
    step_s = pf[p + L.P_TID_DECIM] * dt
    changed = False
    for a in range(2):
        if tireid_changed(th, pp, n, ths, pps, a, TID_SD_FAST, TID_K_SD, pf[p + L.P_TID_REL]):
            sf[t + L.TID_CHG_S + a] += step_s
            changed = changed or sf[t + L.TID_CHG_S + a] >= TID_CHANGE_S
        else:
            sf[t + L.TID_CHG_S + a] = 0.0
    if changed:  # another tire: learn it again from what the short memory has seen of it
        for j in range(n):
            th[j] = ths[j]
        for j in range(n * n):
            pp[j] = pps[j]
        sf[t + L.TID_CHG_S] = 0.0
        sf[t + L.TID_CHG_S + 1] = 0.0
        sf[t + L.TID_FAULT_S] = TID_REPORT_S
        sf[L.V_FAULTS] = np.int64(sf[L.V_FAULTS]) | C.F_TIRE_CHANGED


@njit(inline="always")
def stage_network(u, pf, pi, sf):
    """6. Song's network at road level, where the car is driven steadily with every input it needs."""
    p = L.PF_P
    sc = L.SF_SCRATCH
    mu_nn = math.nan
    if (pf[p + L.P_W_NN] > 0.0 and sf[L.V_GATE_CAR] != 0.0 and sf[L.V_SLIDING] == 0.0 and sf[L.V_NW] == 4.0
            and sf[L.V_OK_ST] != 0.0):
        nnx = sc + L.S_NNX
        for i in range(4):
            sf[nnx + i] = u[inputs.IN_W_FL + i]
        sf[nnx + 8] = sf[L.V_RR]
        sf[nnx + 9] = sf[sc + L.S_OUT6 + L.CH_AX]
        sf[nnx + 10] = sf[sc + L.S_OUT6 + L.CH_AY]
        sf[nnx + 11] = sf[L.V_STEER_DEG]
        mu_nn = mlp_forward(pf[L.PF_NN:], pi[L.PI_NN_SHAPE], pi[L.PI_NN_SHAPE + 1], pi[L.PI_NN_SHAPE + 2],
                            sf[nnx:nnx + L.NN_IN], pf[p + L.P_NN_MARGIN], sf[sc + L.S_NNW:sc + L.S_NNW + 32])
    sf[L.V_MU_NN] = mu_nn


@njit(inline="always")
def stage_fusion(t_ns, pf, sf, si, out):
    """7. Fusion per wheel (estimate, bounds, status) and for the road."""
    p = L.PF_P
    x = L.SF_X
    sc = L.SF_SCRATCH
    core = sf[L.V_CORE] != 0.0
    vx = sf[L.V_VX]
    mu_nn = sf[L.V_MU_NN]
    gate_car = sf[L.V_GATE_CAR] != 0.0
    n_tq = np.int64(sf[L.V_NTQ])
    held = L.SF_HELD
    hi_lp = L.SF_HILP
    pkb = L.SF_PEAK
    exc_s = L.SF_EXC
    held_t = L.SI_HELD_T
    degraded_all = sf[L.V_OK_AZ] == 0.0 or sf[L.V_OK_P] == 0.0 or sf[L.V_OK_Q] == 0.0
    aligned = sf[L.V_ALIGNED] != 0.0
    # an unlearned roll/pitch-rate bias b tilts the attitude by b tau_att against its correction (more while it is off:
    # X_ATT_E), a yaw-rate bias the roll reference a_y = v_x r by v_x b / g: gravity leaks into the utilisation by as
    # many units of g
    b_unc = sf[L.V_BIAS_UNC]
    e_att = max(sf[x + L.X_ATT_E], b_unc * pf[p + L.P_DT] / pf[p + L.P_KATT]) + b_unc * abs(vx) / pf[p + L.P_G]
    # a friction drop is crossing the wheelbase: the 6-DoF method shares the body's deceleration by load, so
    # the front that met it is credited with the rears' grip; no load-shared wheel is observed, held values are stale
    crossing = sf[x + L.X_DROP_S] < pf[p + L.P_L] / max(vx, pf[p + L.P_VMIN]) + pf[p + L.P_DROP_HOLD]
    # split friction from the yaw balance: its thresholds carry the understeer a lateral acceleration puts into
    # delta - L r / v_x on tires whose cornering stiffness braking or driving has used up (at least the share
    # (a_x / g)^2 of it on a road of friction <= 1, the friction ellipse), and what an unlearned steering offset or
    # yaw-rate bias can. (A yaw acceleration's share is left out: at a split's onset the yaw acceleration is the
    # split's own signature - with it the calibration split's false highs went 19 -> 39.)
    ux = sf[L.V_AX_OBS] / pf[p + L.P_G]
    us = STEER_KIN_ERR * abs(sf[L.V_AY_OBS]) / max(1.0 - ux * ux, YS_STIFF_MIN)
    ys_thr = pf[p + L.P_YS_THR] + us + sf[L.V_STEER_UNC] + sf[L.V_BIAS_UNC] * pf[p + L.P_L] / max(vx, pf[p + L.P_VMIN])
    # the road-wheel angle's rate, low-passed as the imbalance is (a new verdict needs the steering at rest)
    d_prev = sf[x + L.X_YS_DPREV]
    d_rate = (sf[L.V_DELTA] - d_prev) / sf[L.V_DT] if math.isfinite(d_prev) else 0.0
    if math.isfinite(d_rate):
        sf[x + L.X_YS_DRATE] += pf[p + L.P_YS_K] * (d_rate - sf[x + L.X_YS_DRATE])
    sf[x + L.X_YS_DPREV] = sf[L.V_DELTA]
    de, age, side = yawsplit_update(sf[x + L.X_YS_DE], sf[x + L.X_YS_AGE], sf[x + L.X_YS_SIDE], sf[L.V_DELTA],
                                    sf[L.V_RR], vx, sf[L.V_AX_OBS], sf[L.V_AY_OBS], sf[x + L.X_YS_DRATE],
                                    pf[p + L.P_L], sf[L.V_DT], pf[p + L.P_YS_K], ys_thr,
                                    YS_KEEP * pf[p + L.P_YS_THR] + us, pf[p + L.P_YS_AX_MIN], pf[p + L.P_YS_AY_MAX],
                                    YS_STEER_RATE,
                                    pf[p + L.P_YS_HOLD], pf[p + L.P_VMIN], core and sf[L.V_OK_ST] != 0.0)
    sf[x + L.X_YS_DE] = de
    sf[x + L.X_YS_AGE] = age
    sf[x + L.X_YS_SIDE] = side
    any_split = False
    for i in range(4):
        out[i, L.O_MU_NN] = mu_nn
        if not (core and sf[L.V_OK_W0 + i] != 0.0):
            for c in range(L.N_OUT):
                out[i, c] = math.nan
            out[i, L.O_STATUS] = C.ST_INVALID
            sf[hi_lp + i] = math.nan
            sf[exc_s + i] = 0.0
            for c in range(3):  # no peak passed survives the wheel's gap (the next episode starts afresh)
                sf[pkb + 3 * i + c] = math.nan
            continue
        degraded = degraded_all or (i < 2 and sf[L.V_OK_ST] == 0.0)
        age = (t_ns - si[held_t + i]) * 1e-9
        # the excitation counts once it has stood at eps_min for the dwell: right after a friction step the
        # fast utilisation still holds the old road's friction, and its inversion reads high
        eps = out[i, L.O_EXC]
        lin = sf[sc + L.S_LIN + i]
        if sf[sc + L.S_TRANS + i] != 0.0:
            # off the force curve's steady state: the slip falls under its average (a brake release: the averaged
            # slip still reads saturated while the force is gone), or the force rises faster than the RLS follows
            # (a steering reversal: the utilisation lags through zero while the slip angle has built up) - the
            # inversion of the two would read a low friction; neither the estimate nor the bound is seen
            # (the dwell is neither counted nor restarted: ABS dips the slip for a few tens of ms each cycle)
            eps = 0.0
            lin = 0.0
        elif eps >= pf[p + L.P_EPS_MIN]:
            sf[exc_s + i] += pf[p + L.P_DT]
        else:
            sf[exc_s + i] = 0.0
        if sf[exc_s + i] < pf[p + L.P_EXC_DWELL]:
            eps = 0.0
        if not aligned:  # the gravity in the accelerations is not known yet: neither estimate nor bounds
            eps = 0.0
            lin = 0.0
        if not (sf[sc + L.S_U + i] >= pf[p + L.P_MU_ROAD_MIN]):
            # saturated below any road's friction: the slips are wrong - neither an estimate nor a bound from them
            eps = 0.0
            lin = 0.0
        # the peak this excited episode passed: past it the inversion reads the sliding friction (peak_track)
        u5 = mu_resultant(sf[L.SF_UVF + 3 * i], sf[L.SF_UVF + 3 * i + 1])  # the drop detector's 5 ms utilisation
        pk_lp, pk, pk_s = peak_track(sf[pkb + 3 * i], sf[pkb + 3 * i + 1], sf[pkb + 3 * i + 2], u5,
                                     sf[sc + L.S_LNOW + i], pf[p + L.P_PEAK_K], pf[p + L.P_PEAK_FALL],
                                     sf[exc_s + i] > 0.0 and aligned, sf[sc + L.S_RST + i] != 0.0)
        sf[pkb + 3 * i] = pk_lp
        sf[pkb + 3 * i + 1] = pk
        sf[pkb + 3 * i + 2] = pk_s
        mu_a = out[i, L.O_MU_A]
        # only of a force shared by load: a wheel's own force from its torque has the differentiated wheel speed in
        # it, whose 5 ms maximum over-reads (a split road's low side read 0.1 high)
        own_force = n_tq > 0 and sf[sc + L.S_TQON + i] != 0.0
        if pf[p + L.P_PEAK] != 0.0 and math.isfinite(pk) and math.isfinite(mu_a) and not own_force:
            mu_a = max(mu_a, pk)
        # split friction across the axle: (9)/(13) share the axle's force by load, not by grip, so the wheel
        # that slips much more per utilisation than its partner is credited with what it does not give - more on a
        # split road's low side, less for an inner driven wheel the differential gives the outer's force
        # (where the torques share the axle's force its wheels carry their own longitudinal forces: no guard needed
        # unless the lateral one, still shared by load, is a large part)
        shared = n_tq > 0 and sf[sc + L.S_TQON + i] != 0.0 and sf[sc + L.S_TQON + (i ^ 1)] != 0.0
        if shared and abs(out[i, L.O_UY]) > pf[p + L.P_TQ_LAT] * abs(out[i, L.O_UX]):
            shared = False  # the torques tell the wheels' longitudinal forces apart, not their lateral ones
        split = not shared and split_axle(sf[sc + L.S_LIN + i], sf[sc + L.S_U + i], sf[sc + L.S_LIN + (i ^ 1)],
                                          sf[sc + L.S_U + (i ^ 1)], pf[p + L.P_SPLIT_RATIO], pf[p + L.P_SPLIT_LIN],
                                          pf[p + L.P_UTIL_MARGIN])
        if split:
            # its utilisation is the axle's by load, not its own: the wheel that slips more (a spinning inner
            # driven wheel) uses more than that, and the inversion of its slip against it reads a low friction
            lin = 0.0
        if crossing and (not shared or sf[x + L.X_DROP_S] < pf[p + L.P_DROP_HOLD]):
            # a wheel whose longitudinal force is its own (torque-shared) is not credited with the rears' grip: only
            # the load-shared ones wait for the rears to cross, the others drop_hold_s while the fast utilisation
            # follows the drop down (at once it read 0.1 high for 12 ms on mu_step_braking's fronts); as split, the
            # old road's held value goes, and what a wheel observes on the new road after that is held as ever
            split = True
        # the yaw balance names a low side: its wheels as split above; the other side's utilisation is the axle's
        # mean, below its own - a lower bound still, but neither an estimate nor an upper bound (lin 0: mu_max)
        ysplit = side != 0.0 and not shared
        if ysplit and (side > 0.0) == (i % 2 == 0):
            split = True
        elif ysplit:
            eps = 0.0
            lin = 0.0
            sf[held + i] = math.nan
        if split:
            eps = 0.0
            sf[held + i] = math.nan  # lower friction than its partner (or a drop crossing): what it showed is gone
            any_split = True
        if eps >= pf[p + L.P_EPS_MIN] and pf[p + L.P_SAT_SOFT] < 1.0:
            # saturated only if a tire softer than the nominal one by this factor would be too: the drawn tires span
            # 0.6-1.6 x, and a soft tire's slip at two thirds of its peak reads as saturation (0.67 on 0.91)
            eps_soft, _ = brush_invert(sf[sc + L.S_U + i], lin * pf[p + L.P_SAT_SOFT])
            if not (eps_soft >= pf[p + L.P_EPS_MIN]):
                eps = 0.0
        if eps >= pf[p + L.P_EPS_MIN] and gate_car and aligned and u5 > max(mu_a, sf[sc + L.S_U + i]) + pf[
                p + L.P_OBS_REFUTE] + e_att:
            # the tire now (u5) uses more than the inversion's friction and its own utilisation: they lag a rising
            # force (braking onto a higher road read 0.65 for 0.94 within 0.2 s of the step) - not observed this cycle
            eps = 0.0
        refuted = u5 > sf[held + i] + pf[p + L.P_UTIL_MARGIN] + e_att  # NaN held: False
        if pf[p + L.P_HELD_REFUTE] != 0.0 and gate_car and aligned and refuted:
            # the tire now (u5) carries more than the held friction: the road's grip rose (a low patch left), and the
            # hold ends at once, not when the slow utilisation's lower bound overtakes it (0.25 s of 0.13 for 0.85)
            sf[held + i] = math.nan
        mu, lo, hi, st, held_mu, observed = fusion_wheel(
            sf[sc + L.S_U + i], eps, mu_a, lin, sf[sc + L.S_SIG + i], mu_nn,
            pf[p + L.P_W_NN], gate_car, degraded, sf[held + i], age, pf[p + L.P_EPS_MIN], pf[p + L.P_MU_LIN_MIN],
            pf[p + L.P_MU_MAX], pf[p + L.P_UTIL_MARGIN] + e_att, pf[p + L.P_HI_UTIL] + e_att, pf[p + L.P_HI_SLIP_REL],
            pf[p + L.P_SLIDE_RATIO], pf[p + L.P_SIGMA_PEAK], pf[p + L.P_HOLD], pf[p + L.P_WIDEN])
        if pf[p + L.P_UTIL_FLOOR] != 0.0 and observed and not split and aligned:
            # no road gives less than the tire uses: an observed estimate is at least the utilisation (Song's network
            # pulled a traction wheel's 0.31 to 0.25), less what the load's error allows - the share of the wheel's
            # load off its static one that the centre-of-mass height's error moves (an inner wheel at 0.67 g read a
            # utilisation of 0.9 where the plant's was 0.73)
            fz_i = sf[sc + L.S_FZI + i]
            d_fz = CG_H_REL_UNC * abs(fz_i - pf[p + L.P_MC + i] * pf[p + L.P_G]) / max(fz_i, 1.0)
            mu = min(max(mu, sf[sc + L.S_U + i] * (1.0 - d_fz)), hi)
            held_mu = mu
        if split or not aligned:
            lo = 0.0  # its utilisation is the axle's, not its own (or the gravity in it unknown): no lower bound
        if sf[sc + L.S_TQU + i] > 0.0 and sf[sc + L.S_FZI + i] > 0.0:  # the torque signals' error on the shared force
            lo = max(lo - sf[sc + L.S_TQU + i] / sf[sc + L.S_FZI + i], 0.0)
        if sf[L.SF_RSUNC + i] > 0.0:  # what a rolling axle may hide of the force roll_share gave this wheel
            lo = max(lo - sf[L.SF_RSUNC + i], 0.0)
        sf[held + i] = held_mu
        # the upper bound widens at a bounded rate and tightens through a low-pass (the inversion's bound
        # is steep near the linear range: unfiltered it chatters), never below the estimate or the lower bound
        h = sf[hi_lp + i]
        if not math.isfinite(h):
            h = hi
        elif hi < h:
            h += pf[p + L.P_KHI] * (hi - h)
        else:
            h = min(hi, h + pf[p + L.P_HI_RISE])
        # the tire now (u5) carries more than the bound says the road has: the bound is contradicted - the road's
        # grip rose (a low patch left) - and says nothing until the inversion narrows it again (braking off 0.32
        # onto 0.97: 87 ms of false low per wheel without, 15 with)
        if gate_car and aligned and not split and u5 > h + pf[p + L.P_UTIL_MARGIN] + e_att:
            h = pf[p + L.P_MU_MAX]
        sf[hi_lp + i] = h
        hi = max(h, lo)
        if math.isfinite(mu):
            hi = max(hi, mu)
        if observed:
            si[held_t + i] = t_ns
        out[i, L.O_MU] = mu
        out[i, L.O_LO] = lo
        out[i, L.O_HI] = hi
        out[i, L.O_STATUS] = st
        if not aligned:  # the utilisation holds an unknown share of gravity: not published (nor used downstream)
            out[i, L.O_UX] = math.nan
            out[i, L.O_UY] = math.nan
    for c in range(L.N_OUT):
        out[L.ROAD, c] = math.nan
    out[L.ROAD, L.O_ROAD_SPLIT] = 1.0 if any_split else 0.0
    road_fuse(out, pf[p + L.P_MU_MAX])
    out[L.ROAD, L.O_MU_NN] = mu_nn
    outputs_sanitize(out, pf[p + L.P_MU_MAX])


@njit
def estimator_step(t_ns, u, u_t_ns, pf, pi, sf, si, out, diag):
    """Advance the estimator one cycle. Returns the fault bits (constants.F_*).

    u (N_INPUTS,): latest decoded inputs (NaN: not available); u_t_ns: each one's sample time;
    pf, pi: flat parameters (layout.Params.f, .i); sf, si: flat state (layout.State.f, .i);
    out (5, N_OUT), diag (N_DIAG,): written.
    """
    # the caller holds every buffer for the call: their views inside need no reference counting
    u, u_t_ns, pf, pi, sf, si = borrowed(u), borrowed(u_t_ns), borrowed(pf), borrowed(pi), borrowed(sf), borrowed(si)
    out, diag = borrowed(out), borrowed(diag)
    stage_validity(t_ns, u, u_t_ns, pf, pi, sf, si)
    stage_conditioning(u, u_t_ns, pf, sf, si)
    stage_body(pf, sf)
    stage_velocities(u, pf, sf)
    stage_corner_forces(t_ns, u, u_t_ns, pf, pi, sf, si)
    stage_corner_friction(u, pf, sf, out)
    stage_tire_id(pf, sf, out)
    stage_network(u, pf, pi, sf)
    stage_fusion(t_ns, pf, sf, si, out)
    faults = np.int64(sf[L.V_FAULTS])
    diag[L.D_VX] = sf[L.V_VX]
    diag[L.D_VY] = sf[L.V_VY]
    diag[L.D_PHI] = sf[L.V_PHI]
    diag[L.D_THETA] = sf[L.V_THETA]
    diag[L.D_AX] = sf[L.V_AXK]
    diag[L.D_AY] = sf[L.V_AYK]
    diag[L.D_AZ] = sf[L.V_AZK]
    diag[L.D_VREF] = sf[L.V_VREF]
    diag[L.D_SLIPPING] = sf[L.V_SLIPPING]
    diag[L.D_FAULTS] = faults
    return faults


@njit
def road_fuse(out, mu_max):
    """The road row's estimate, bounds, confidence and status from the four wheel rows (fusion_road). Where a split
    guard withdrew a wheel's estimate (the road row's O_ROAD_SPLIT) the mean of the others would be the high side's:
    no road estimate then, NOT_OBSERVABLE between the answering wheels' lowest lower bound and mu_max. Nor where the
    estimates are of one side of the car only: the road under the other side is not known (a split road's high side
    alone read 0.74 for the mean 0.56)."""
    mu_r, lo_r, hi_r, conf, st_r = fusion_road(out, L.O_MU, L.O_LO, L.O_HI, L.O_STATUS, mu_max)
    left = math.isfinite(out[0, L.O_MU]) or math.isfinite(out[2, L.O_MU])
    right = math.isfinite(out[1, L.O_MU]) or math.isfinite(out[3, L.O_MU])
    if (out[L.ROAD, L.O_ROAD_SPLIT] == 1.0 or left != right) and st_r != C.ST_INVALID:
        mu_r = math.nan
        lo_r = math.inf
        for i in range(4):
            if out[i, L.O_STATUS] != C.ST_INVALID:
                lo_r = min(lo_r, out[i, L.O_LO])
        hi_r = mu_max
        conf = 0.0
        st_r = C.ST_NOT_OBSERVABLE
    out[L.ROAD, L.O_MU] = mu_r
    out[L.ROAD, L.O_LO] = lo_r
    out[L.ROAD, L.O_HI] = hi_r
    out[L.ROAD, L.O_CONF] = conf
    out[L.ROAD, L.O_STATUS] = st_r


@njit
def outputs_sanitize(out, mu_max):
    """Last line of defence: no Inf leaves the step, and a friction output that is not a finite
    number in [0, mu_max] turns its row INVALID (NaN), never a plausible-looking value."""
    for i in range(out.shape[0]):
        for c in range(out.shape[1]):
            if math.isinf(out[i, c]):
                out[i, c] = math.nan
        st = out[i, L.O_STATUS]
        if st == C.ST_VALID or st == C.ST_DEGRADED:
            ok = True
            for c in (L.O_MU, L.O_LO, L.O_HI):
                v = out[i, c]
                if not (v >= 0.0 and v <= mu_max):
                    ok = False
            if not ok:
                out[i, L.O_MU] = math.nan
                out[i, L.O_LO] = math.nan
                out[i, L.O_HI] = math.nan
                out[i, L.O_STATUS] = C.ST_INVALID
