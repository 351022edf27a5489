"""Full-vehicle plant: sprung body in 6 DoF, four unsprung masses in heave, four wheel spins.

Axes ISO 8855 (x forward, y left, z up; roll positive right side down, pitch positive nose down).
Corners fl, fr, rl, rr at (x_i, y_i) = (l_F, +T_F/2), (l_F, -T_F/2), (-l_R, +T_R/2), (-l_R, -T_R/2).

- Planar motion of the whole mass m in the yaw frame: m (dv_x/dt - r v_y) = sum F_x - drag,
  m (dv_y/dt + r v_x) = sum F_y, I_z dr/dt = sum (x_i F_y,i - y_i F_x,i); tire forces rotated by the
  road-wheel angle (fronts only).
- Sprung mass heave, roll and pitch about axes at ground level (roll centres at the ground, no
  anti-dive/anti-squat, as CommonRoad's BMW 320i set with h_raf = h_rar = 0): the inertial forces
  m_s a_y h_s and -m_s a_x h_s and the gravity moments m_s g h_s phi, m_s g h_s theta act against
  the corner suspension forces (spring, damper, auxiliary roll stiffness per axle); inertias taken
  about those axes (I + m_s h_s^2).
- Unsprung corners in heave between suspension and a linear tire spring (F_z >= 0, lift-off allowed).
- Wheel spin I_w d(omega)/dt = T_drive - T_brake - R F_x - f_r R F_z, integrated linearly implicitly in
  the tire's slip stiffness (stable at low speed, where the explicit step would need dt < I_w v / (R^2 K)),
  omega >= 0 (forward driving only).

States are deviations from the static equilibrium (vertical) plus planar position and velocities;
integration is semi-implicit (symplectic) Euler on ``substeps`` sub-steps per 1 kHz sample.
"""

import math

import numpy as np

from ..config.units import G0
from ..jit import njit
from .params import (
    P_ABS_SELECT_LOW,
    P_BRAKE_FRONT,
    P_CDA,
    P_CSF,
    P_CSR,
    P_DRIVE_FRONT,
    P_FRR,
    P_HS,
    P_IMU_X,
    P_IMU_Y,
    P_IMU_Z,
    P_IW,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_KAF,
    P_KAR,
    P_KSF,
    P_KSR,
    P_KT,
    P_LF,
    P_LR,
    P_M,
    P_MAX_STEER,
    P_MS,
    P_MU0,
    P_MU_SCALING,
    P_R,
    P_SLIP_LIMIT,
    P_STEER_RATIO,
    P_TF,
    P_TIRE,
    P_TIRE_MODEL,
    P_TIRE_REAR,
    P_TR,
    RHO_AIR,
)
from .tire import tire_forces

# state vector
(X_PX, X_PY, X_PSI, X_VX, X_VY, X_R, X_Z, X_VZ, X_PHI, X_P, X_TH, X_Q, X_S) = range(13)
X_ZU = 13  # 4 unsprung heave deviations
X_VZU = 17  # 4 unsprung heave rates
X_W = 21  # 4 wheel spins, rad/s
X_GB = 25  # 4 ABS brake gains (1 = full pressure)
X_GD = 29  # 4 TCS drive gains
X_IERR = 33  # speed controller integral
N_STATE = 34

# truth columns per sample (per-wheel blocks of 4: fl, fr, rl, rr)
(TR_VX, TR_VY, TR_R, TR_AX, TR_AY, TR_PX, TR_PY, TR_PSI, TR_S, TR_PHI, TR_THETA, TR_DELTA) = range(12)
TR_MUX, TR_MUY, TR_FX, TR_FY, TR_FZ, TR_SLIP, TR_ALPHA, TR_MUUTIL, TR_TORQUE, TR_MUROAD = (
    12 + 4 * i for i in range(10))
N_TRUTH = 52

V_EPS = 0.5  # m/s: slip denominators never below this (standstill: slips -> 0 instead of 0/0)
ROAD_TIME, ROAD_DISTANCE = 0, 1


@njit
def corner_xy(p, i):
    x = p[P_LF] if i < 2 else -p[P_LR]
    t = p[P_TF] if i < 2 else p[P_TR]
    y = 0.5 * t if i % 2 == 0 else -0.5 * t
    return x, y


@njit
def plant_substep(x, p, fz0, delta, t_drive, t_brake, mu, dt, frc, acc):
    """Advance state ``x`` by ``dt``. Writes per-corner [fx, fy, fz, kappa, alpha, mux, muy, torque] into
    ``frc`` (4 x 8) and [a_x, a_y, dr/dt, z'', phi'', theta''] (yaw-frame accelerations) into ``acc``."""
    vx, vy, r = x[X_VX], x[X_VY], x[X_R]
    R = p[P_R]
    tp_front = p[P_TIRE:P_TIRE_REAR]
    tp_rear = p[P_TIRE_REAR:]
    model = int(p[P_TIRE_MODEL])
    similarity = p[P_MU_SCALING] != 0.0
    sfx = 0.0
    sfy = 0.0
    smz = 0.0
    sfs = 0.0
    sroll = 0.0
    spitch = 0.0
    for i in range(4):
        xi, yi = corner_xy(p, i)
        front = i < 2
        # suspension: sprung corner heave and rate vs unsprung
        zs = x[X_Z] + yi * x[X_PHI] - xi * x[X_TH]
        vzs = x[X_VZ] + yi * x[X_P] - xi * x[X_Q]
        ks = p[P_KSF] if front else p[P_KSR]
        cs = p[P_CSF] if front else p[P_CSR]
        ka = p[P_KAF] if front else p[P_KAR]
        tw = p[P_TF] if front else p[P_TR]
        j = i + 1 if i % 2 == 0 else i - 1  # the other corner of the axle
        xj, yj = corner_xy(p, j)
        zs_j = x[X_Z] + yj * x[X_PHI] - xj * x[X_TH]
        rel_roll = ((zs - x[X_ZU + i]) - (zs_j - x[X_ZU + j])) * (1.0 if yi > 0 else -1.0) / tw
        side = 1.0 if yi > 0 else -1.0
        fs = ks * (x[X_ZU + i] - zs) + cs * (x[X_VZU + i] - vzs) - side * ka * rel_roll / tw
        fz = max(fz0[i] - p[P_KT] * x[X_ZU + i], 0.0)
        # wheel-plane velocities and slips
        d = delta if front else 0.0
        cd, sd = math.cos(d), math.sin(d)
        vxi = vx - yi * r
        vyi = vy + xi * r
        vxw = vxi * cd + vyi * sd
        vyw = -vxi * sd + vyi * cd
        den = max(abs(vxw), V_EPS)
        w = x[X_W + i]
        kappa = (R * w - vxw) / den
        alpha = -math.atan(vyw / den)
        fx, fy, dfx, mux, muy = tire_forces(model, kappa, alpha, fz, mu[i], tp_front if front else tp_rear,
                                            similarity)
        k_w = max(dfx, 0.0) * R / den  # dF_x/d(omega) >= 0 (beyond the peak: explicit part only)
        # wheel spin, linearly implicit in F_x(omega)
        iw = p[P_IW]
        t_rr = p[P_FRR] * fz * R if w > 0.0 else 0.0
        w_new = w + dt / iw * (t_drive[i] - t_brake[i] - R * fx - t_rr) / (1.0 + dt * R * k_w / iw)
        x[X_W + i] = max(w_new, 0.0)
        # body-frame forces and moments
        fxb = fx * cd - fy * sd
        fyb = fx * sd + fy * cd
        sfx += fxb
        sfy += fyb
        smz += xi * fyb - yi * fxb
        sfs += fs
        sroll += yi * fs
        spitch -= xi * fs
        # unsprung heave (deviation): tire spring deviation minus suspension force
        mu_i = p[P_MU0 + i]
        x[X_VZU + i] += dt * ((fz - fz0[i]) - fs) / mu_i
        frc[i, 0], frc[i, 1], frc[i, 2], frc[i, 3] = fx, fy, fz, kappa
        frc[i, 4], frc[i, 5], frc[i, 6], frc[i, 7] = alpha, mux, muy, t_drive[i] - t_brake[i]
    m, ms, hs = p[P_M], p[P_MS], p[P_HS]
    drag = 0.5 * RHO_AIR * p[P_CDA] * vx * abs(vx)
    ax = (sfx - drag) / m
    ay = sfy / m
    rdot = smz / p[P_IZZ]
    zdd = sfs / ms
    phidd = (sroll + ms * hs * (ay + G0 * x[X_PHI])) / (p[P_IXX] + ms * hs * hs)
    thdd = (spitch - ms * hs * ax + ms * G0 * hs * x[X_TH]) / (p[P_IYY] + ms * hs * hs)
    # semi-implicit Euler: velocities, then positions with the new velocities
    x[X_VX] += dt * (ax + r * vy)
    x[X_VY] += dt * (ay - r * vx)
    x[X_R] += dt * rdot
    x[X_VZ] += dt * zdd
    x[X_P] += dt * phidd
    x[X_Q] += dt * thdd
    x[X_Z] += dt * x[X_VZ]
    x[X_PHI] += dt * x[X_P]
    x[X_TH] += dt * x[X_Q]
    for i in range(4):
        x[X_ZU + i] += dt * x[X_VZU + i]
    c, s = math.cos(x[X_PSI]), math.sin(x[X_PSI])
    x[X_PX] += dt * (x[X_VX] * c - x[X_VY] * s)
    x[X_PY] += dt * (x[X_VX] * s + x[X_VY] * c)
    x[X_PSI] += dt * x[X_R]
    x[X_S] += dt * math.sqrt(x[X_VX] ** 2 + x[X_VY] ** 2)
    acc[0], acc[1], acc[2], acc[3], acc[4], acc[5] = ax, ay, rdot, zdd, phidd, thdd


@njit
def imu_measure(x, p, acc, out):
    """True specific force (3) and angular rates (3) at the IMU mounting point, body axes.

    f = R^T (a - g) with a the mounting point's acceleration (CG acceleration plus
    d(omega)/dt x r + omega x (omega x r)); rates from the ZYX Euler kinematics.
    """
    phi, th = x[X_PHI], x[X_TH]
    cph, sph, cth, sth = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
    psid, phid, thd = x[X_R], x[X_P], x[X_Q]
    wx = phid - psid * sth
    wy = thd * cph + psid * sph * cth
    wz = -thd * sph + psid * cph * cth
    ax_, ay_, az_ = acc[0], acc[1], acc[3] + G0
    # yaw frame -> body: pitch about y, then roll about x
    fx1 = cth * ax_ - sth * az_
    fz1 = sth * ax_ + cth * az_
    fx = fx1
    fy = cph * ay_ + sph * fz1
    fz = -sph * ay_ + cph * fz1
    # lever arm (angular accelerations ~ Euler second derivatives, small-angle)
    rx, ry, rz = p[P_IMU_X], p[P_IMU_Y], p[P_IMU_Z]
    dwx, dwy, dwz = acc[4], acc[5], acc[2]
    # omega x r and omega x (omega x r)
    cx = wy * rz - wz * ry
    cy = wz * rx - wx * rz
    cz = wx * ry - wy * rx
    fx += dwy * rz - dwz * ry + (wy * cz - wz * cy)
    fy += dwz * rx - dwx * rz + (wz * cx - wx * cz)
    fz += dwx * ry - dwy * rx + (wx * cy - wy * cx)
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, wx, wy, wz


@njit
def road_mu(basis, t, s, p, road_x, road_mu_tab, out):
    """Per-wheel road friction from the piecewise-linear tables (held beyond their ends)."""
    for i in range(4):
        if basis == ROAD_DISTANCE:
            xi, _ = corner_xy(p, i)
            q = s + xi + p[P_LR]  # distance of the wheel from where the rear axle started
        else:
            q = t
        out[i] = np.interp(q, road_x[i], road_mu_tab[i])


@njit
def path_steer(x, p, path_x, path_y, lookahead_s):
    """Pure-pursuit road-wheel angle toward the path y(X) at a look-ahead of ``lookahead_s`` seconds."""
    v = max(x[X_VX], 1.0)
    ld = max(6.0, lookahead_s * v)
    xt = x[X_PX] + ld * math.cos(x[X_PSI])
    yt = np.interp(xt, path_x, path_y)
    dx = xt - x[X_PX]
    dy = yt - x[X_PY]
    eta = math.atan2(dy, dx) - x[X_PSI]
    L = p[P_LF] + p[P_LR]
    return math.atan(2.0 * L * math.sin(eta) / math.sqrt(dx * dx + dy * dy))


@njit
def sim_run(p, fz0, x, n, substeps, steer, speed_ref, drive, brake, abs_on, tcs_on, basis, road_x, road_mu_tab,
            path_x, path_y, truth, sens):
    """Run ``n`` samples of 1 ms. Inputs per sample: ``steer`` road-wheel angle (rad; NaN: follow the path),
    ``speed_ref`` (m/s; NaN: off), ``drive``/``brake`` open-loop per-wheel torques (n x 4, N m).
    Writes ``truth`` (n x N_TRUTH) and ``sens`` (n x 16: the true logical inputs, config/inputs.py order)."""
    dt = 1e-3 / substeps
    frc = np.zeros((4, 8))
    acc = np.zeros(6)
    mu = np.zeros(4)
    td = np.zeros(4)
    tb = np.zeros(4)
    imu = np.zeros(6)
    R = p[P_R]
    m = p[P_M]
    delta_prev = 0.0
    for k in range(n):
        t = k * 1e-3
        road_mu(basis, t, x[X_S], p, road_x, road_mu_tab, mu)
        # driver: steering
        if steer[k] != steer[k]:
            delta = path_steer(x, p, path_x, path_y, 0.8)
        else:
            delta = steer[k]
        delta = min(max(delta, -p[P_MAX_STEER]), p[P_MAX_STEER])
        # driver: speed controller (PI on speed, with drag feed-forward) on top of the open-loop torques
        f_cmd = 0.0
        if speed_ref[k] == speed_ref[k]:
            e = speed_ref[k] - x[X_VX]
            x[X_IERR] = min(max(x[X_IERR] + e * 1e-3, -5.0), 5.0)
            f_cmd = m * (1.5 * e + 0.3 * x[X_IERR]) + 0.5 * RHO_AIR * p[P_CDA] * x[X_VX] ** 2
        for i in range(4):
            front = i < 2
            share_d = p[P_DRIVE_FRONT] if front else 1.0 - p[P_DRIVE_FRONT]
            share_b = p[P_BRAKE_FRONT] if front else 1.0 - p[P_BRAKE_FRONT]
            td[i] = drive[k, i] + (0.5 * share_d * f_cmd * R if f_cmd > 0.0 else 0.0)
            tb[i] = brake[k, i] + (-0.5 * share_b * f_cmd * R if f_cmd < 0.0 else 0.0)
            # ABS / TCS: slip limiters that release torque past the slip threshold (previous sample's slip)
            if k > 0:
                kap = truth[k - 1, TR_SLIP + i]
                kap_b = kap
                if not front and p[P_ABS_SELECT_LOW] != 0.0:
                    kap_b = min(truth[k - 1, TR_SLIP + 2], truth[k - 1, TR_SLIP + 3])  # select-low rear axle
                if abs_on:
                    x[X_GB + i] = max(x[X_GB + i] - 0.05, 0.0) if kap_b < -p[P_SLIP_LIMIT] else min(
                        x[X_GB + i] + 0.01, 1.0)
                if tcs_on:
                    x[X_GD + i] = max(x[X_GD + i] - 0.05, 0.0) if kap > p[P_SLIP_LIMIT] else min(
                        x[X_GD + i] + 0.01, 1.0)
            td[i] *= x[X_GD + i]
            tb[i] = max(tb[i], 0.0) * x[X_GB + i]
        for _ in range(substeps):
            plant_substep(x, p, fz0, delta, td, tb, mu, dt, frc, acc)
        # truth
        tr = truth[k]
        tr[TR_VX], tr[TR_VY], tr[TR_R] = x[X_VX], x[X_VY], x[X_R]
        tr[TR_AX], tr[TR_AY] = acc[0], acc[1]
        tr[TR_PX], tr[TR_PY], tr[TR_PSI], tr[TR_S] = x[X_PX], x[X_PY], x[X_PSI], x[X_S]
        tr[TR_PHI], tr[TR_THETA], tr[TR_DELTA] = x[X_PHI], x[X_TH], delta
        for i in range(4):
            fx, fy, fz = frc[i, 0], frc[i, 1], frc[i, 2]
            tr[TR_FX + i], tr[TR_FY + i], tr[TR_FZ + i] = fx, fy, fz
            tr[TR_SLIP + i], tr[TR_ALPHA + i] = frc[i, 3], frc[i, 4]
            tr[TR_MUX + i], tr[TR_MUY + i] = frc[i, 5], frc[i, 6]
            tr[TR_MUUTIL + i] = math.sqrt(fx * fx + fy * fy) / fz if fz > 0.0 else 0.0
            tr[TR_TORQUE + i] = frc[i, 7]
            tr[TR_MUROAD + i] = mu[i]
        # true sensor values (logical inputs, SI; steering wheel in deg)
        imu_measure(x, p, acc, imu)
        se = sens[k]
        for j in range(6):
            se[j] = imu[j]
        for i in range(4):
            se[6 + i] = x[X_W + i]
            se[12 + i] = frc[i, 7]
        se[10] = math.degrees(delta) * p[P_STEER_RATIO]
        se[11] = math.degrees(delta - delta_prev) * 1e3 * p[P_STEER_RATIO] if k > 0 else 0.0
        delta_prev = delta


def initial_state(p: np.ndarray, v0_mps: float) -> np.ndarray:
    x = np.zeros(N_STATE)
    x[X_VX] = v0_mps
    x[X_W:X_W + 4] = v0_mps / p[P_R]
    x[X_GB:X_GB + 4] = 1.0
    x[X_GD:X_GD + 4] = 1.0
    return x
