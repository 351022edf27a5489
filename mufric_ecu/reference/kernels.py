"""Readable reference implementations of the kernels: plain Python loops and NumPy, written
from the equations (not from the njit code), used as the tests' and the benchmark's oracle.

Each function names the equation it implements; signs follow ISO 8855 as in the kernels.
"""

import math

import numpy as np

from ..constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from ..kernels.observer import RID_AGREE, RID_HI, RID_LO, RID_MEMORY_S, RID_W0, VY_AY_SIDE

# --- filters ---------------------------------------------------------------------------------------

class Biquad:
    """Second-order section y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) x, written
    in its difference-equation form with an explicit input/output history."""

    def __init__(self, coef):
        self.b0, self.b1, self.b2, self.a1, self.a2 = (float(c) for c in coef)
        self.x1: float | None = None  # the history, None until the first sample
        self.x2: float | None = None
        self.y1: float | None = None
        self.y2: float | None = None
        self.y = math.nan

    def step(self, x):
        if not math.isfinite(x):
            return self.y
        if self.x1 is None:  # start at rest at the first sample (unity DC gain)
            self.x1 = self.x2 = self.y1 = self.y2 = x
        assert self.x2 is not None and self.y1 is not None and self.y2 is not None  # set together with x1
        y = (self.b0 * x + self.b1 * self.x1 + self.b2 * self.x2 - self.a1 * self.y1 - self.a2 * self.y2)
        self.x2, self.x1 = self.x1, x
        self.y2, self.y1 = self.y1, y
        self.y = y
        return y


class SampleDiff:
    """Derivative on the samples' own times: changes only when a new sample arrives."""

    def __init__(self, dt_min_s, dt_max_s):
        self.dt_min = dt_min_s
        self.dt_max = dt_max_s
        self.last_x = math.nan
        self.last_t = 0
        self.d = 0.0

    def step(self, x, t_ns):
        if t_ns == self.last_t:
            return self.d
        if not math.isfinite(x):
            self.d = 0.0
            self.last_x = math.nan
        else:
            dt = (t_ns - self.last_t) * 1e-9
            if math.isfinite(self.last_x) and 0 < dt < self.dt_min:
                return self.d  # bunched samples: wait for one far enough from the anchor
            self.d = (x - self.last_x) / dt if (math.isfinite(self.last_x) and 0 < dt <= self.dt_max) else 0.0
            self.last_x = x
        self.last_t = t_ns
        return self.d


class Arx2:
    """(12): y(k) = -a1 y(k-1) - a2 y(k-2) + b0 u(k) + b1 u(k-1) + b2 u(k-2)."""

    def __init__(self, coef):
        self.a1, self.a2, self.b0, self.b1, self.b2 = (float(c) for c in coef)
        self.u = [0.0, 0.0]
        self.y = [0.0, 0.0]

    def step(self, u):
        if not math.isfinite(u):
            return self.y[0]
        y = -self.a1 * self.y[0] - self.a2 * self.y[1] + self.b0 * u + self.b1 * self.u[0] + self.b2 * self.u[1]
        self.u = [u, self.u[0]]
        self.y = [y, self.y[0]]
        return y


# --- recursive estimators ---------------------------------------------------------------------------

def rls_step(theta, P, phi, y, lam, p_max, phi_min):
    """(16) in the standard scalar-regressor form; returns (theta, P, updated)."""
    y = np.asarray(y, dtype=float)
    if not (math.isfinite(phi) and phi >= phi_min and np.all(np.isfinite(y))):
        return theta, P, False
    K = P * phi / (lam + P * phi ** 2)
    theta = theta + K * (y - theta * phi)
    P = min((P - K * phi * P) / lam, p_max)
    return theta, P, True


def rls_drop_reset(theta, vf, falling, phi, y, k, delta, phi_min):
    """Friction-drop detector: vf, the instantaneous y / phi low-passed; theta restarts from it when its
    resultant falls delta below theta's and follows it while it keeps falling. Returns
    (theta, vf, falling, restarted)."""
    y = np.asarray(y, dtype=float)
    if not (math.isfinite(phi) and phi >= phi_min and np.all(np.isfinite(y))):
        return theta, vf, falling, False
    vf = y / phi if not np.all(np.isfinite(vf)) else vf + min(k, 1.0) * (y / phi - vf)
    u_vf, u_th = math.hypot(*vf), math.hypot(*theta)
    if u_vf < u_th - delta or (falling and u_vf < u_th):
        return vf.copy(), vf, True, True
    return theta, vf, False, False


def ge_step(theta, phi, y, gamma, phi_min):
    """(17): theta = (I - Gamma phi^2) theta + Gamma y phi."""
    y = np.asarray(y, dtype=float)
    if not (math.isfinite(phi) and phi >= phi_min and np.all(np.isfinite(y))):
        return theta
    gamma = np.asarray(gamma, dtype=float)
    return (1.0 - gamma * phi ** 2) * theta + gamma * y * phi


# --- vehicle kinematics -----------------------------------------------------------------------------

def gravity_remove(f, phi, theta, g):
    """Specific force -> kinematic acceleration: a = f - R^T (0, 0, g) in ISO axes."""
    fx, fy, fz = f
    return np.array([fx + g * math.sin(theta), fy - g * math.sin(phi) * math.cos(theta),
                     fz - g * math.cos(phi) * math.cos(theta)])


def lever_arm_remove(a, w, wd, r):
    """a_cg = a_imu - wd x r - w x (w x r)."""
    a, w, wd, r = (np.asarray(v, dtype=float) for v in (a, w, wd, r))
    return a - np.cross(wd, r) - np.cross(w, np.cross(w, r))


def corner_accel(a, wd, r, v, xc, yc, coriolis_paper):
    """(2)-(3) at the corner (xc, yc)."""
    ax, ay, az = a
    pd, qd, rd = wd
    az_c = az + yc * pd - xc * qd
    if coriolis_paper:
        return ax - yc * rd + v[1] * r, ay + xc * rd - v[0] * r, az_c
    return ax - yc * rd, ay + xc * rd, az_c  # the body's centripetal part is no tire's (kernels/corner.py)


def load_transfer(ax, ay, m, h, L, lw, enabled):
    """(4) and (8), ISO signs, per corner FL, FR, RL, RR."""
    if not enabled:
        return [0.0, 0.0, 0.0, 0.0]
    wx = m * ax * h / L
    wy = m * ay * h / lw
    return [0.5 * (-wx - wy), 0.5 * (-wx + wy), 0.5 * (wx - wy), 0.5 * (wx + wy)]


def effective_planar(ax, ay, az_eff, m_corner, dF, g, fz_min):
    """(9) with (13)."""
    fz = m_corner * (az_eff + g)
    if not (fz - dF > fz_min and fz > fz_min):
        return ax, ay, fz, False
    factor = 1.0 + dF / (fz - dF)
    return ax * factor, ay * factor, fz, True


def steer_rotate(x, y, delta):
    """(14)."""
    R = np.array([[math.cos(delta), math.sin(delta)], [-math.sin(delta), math.cos(delta)]])
    return tuple(R @ np.array([x, y]))


def torque_share(ax_w, m_c, fz, f_tq, on, tol, sum_tol, sum_floor):
    """kernels/corner.py torque_share: the set's 6-DoF force; each wheel's departure from the load share,
    shrunk by tol |f_i| toward 0 and re-centred by load, from its torque. Returns (ax, n, uncertainty)."""
    idx = [i for i in range(4) if on[i]]
    fz_s = sum(fz[i] for i in idx)
    f_s = sum(f_tq[i] for i in idx)
    ax = list(ax_w)
    unc = [0.0] * 4
    if len(idx) < 2 or not fz_s > 0:
        return ax, 0, unc
    f6_s = sum(m_c[i] * ax_w[i] for i in idx)  # the torques must tell the 6-DoF total (sign, scale)
    if not abs(f_s - f6_s) <= sum_tol * max(abs(f6_s), sum_floor * fz_s):
        return ax, -1, unc
    c = {}
    for i in idx:
        d = f_tq[i] - fz[i] / fz_s * f_s
        c[i] = math.copysign(max(abs(d) - tol * abs(f_tq[i]), 0.0), d)
    c_s = sum(c.values())
    moved = any(v != 0.0 for v in c.values())
    abs_s = sum(abs(f_tq[i]) for i in idx)
    for i in idx:
        ax[i] = ax_w[i] + (c[i] - fz[i] / fz_s * c_s) / m_c[i]
        if moved:  # the torques' relative error on what the share moved: the lower bound carries it
            unc[i] = 2.0 * tol * (abs(f_tq[i]) + fz[i] / fz_s * abs_s)
    return ax, len(idx), unc


def slips(vx, vy, r, omega, R, x_c, y_c, delta, v_min):
    """(19a)-(19b) at the wheel centre (x_c, y_c), which moves at (v_x - y_c r, v_y + x_c r); returns the ISO slip
    ratio kappa = -s_x and the slip angle."""
    v_lat = vy + x_c * r
    v_lon = vx - y_c * r
    alpha = delta - math.atan(v_lat / max(abs(v_lon), v_min))
    V = math.sqrt(v_lon * v_lon + v_lat * v_lat)
    s_x = 1.0 - R * omega / max(V * math.cos(alpha), v_min)
    return -s_x, alpha


def linear_utilisation(kappa, alpha, c_kappa, c_alpha, kappa_dead, alpha_dead):
    """(l, sigma): linear-model utilisation and combined slip, slips shrunk by their uncertainty first."""
    if not (math.isfinite(kappa) and math.isfinite(alpha)):
        return math.nan, math.nan
    kappa = math.copysign(max(abs(kappa) - kappa_dead, 0.0), kappa)
    alpha = math.copysign(max(abs(alpha) - alpha_dead, 0.0), alpha)
    onek = max(1.0 + kappa, 0.05)
    return math.hypot(c_kappa * kappa, c_alpha * math.tan(alpha)) / onek, math.hypot(kappa, math.tan(alpha)) / onek


def window_avg(avg, x, k):
    """(l, sigma) averaged with weight k per cycle; restarts from x where either is not finite."""
    if math.isfinite(x[0]) and math.isfinite(avg[0]):
        return (avg[0] + k * (x[0] - avg[0]), avg[1] + k * (x[1] - avg[1]))
    return x


def span_weight(u_slow, u_fast, width):
    """The slow window's share of the slips: clip(1/2 + (u_fast - u_slow) / width, 0, 1), 0 when undefined."""
    w = 0.5 + (u_fast - u_slow) / width
    return min(max(w, 0.0), 1.0) if math.isfinite(w) else 0.0


def brush_invert(u, lin):
    """Brush model, parabolic pressure: u / lin = 1 - s + s^2 / 3 with s = lin / (3 mu); returns (s, mu)."""
    if not (math.isfinite(u) and math.isfinite(lin)) or not lin > 0.0 or u < 0.0:
        return 0.0, math.nan
    rho = u / lin
    if rho >= 1.0:
        return 0.0, math.nan  # linear range: friction not observable
    if rho <= 1.0 / 3.0:
        return 1.0, u  # sliding
    # smaller root of s^2 / 3 - s + (1 - rho) = 0
    s = (3.0 - math.sqrt(9.0 - 12.0 * (1.0 - rho))) / 2.0
    return s, lin / (3.0 * s)


def mlp_forward(model_flat, n, h1, h2, x, x_margin=math.inf):
    """Song's network from its matrices: mapminmax, tanh, tanh, linear, reverse mapminmax; NaN for an
    input outside the training range widened by ``x_margin`` of its half-range."""
    f = np.asarray(model_flat, dtype=float)
    o = 0
    W1 = f[o:o + h1 * n].reshape(h1, n)
    o += h1 * n
    b1 = f[o:o + h1]
    o += h1
    W2 = f[o:o + h2 * h1].reshape(h2, h1)
    o += h2 * h1
    b2 = f[o:o + h2]
    o += h2
    W3 = f[o:o + h2].reshape(1, h2)
    o += h2
    b3 = f[o:o + 1]
    o += 1
    xmin = f[o:o + n]
    o += n
    xmax = f[o:o + n]
    o += n
    ymin, ymax = f[o], f[o + 1]
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return math.nan
    span = xmax - xmin
    xn = np.where(span > 0, 2.0 * (x - xmin) / np.where(span > 0, span, 1.0) - 1.0, 0.0)
    if np.any(np.abs(xn) > 1.0 + x_margin):
        return math.nan
    a1 = np.tanh(W1 @ xn + b1)
    a2 = np.tanh(W2 @ a1 + b2)
    yn = (W3 @ a2 + b3)[0]
    return (yn + 1.0) / 2.0 * (ymax - ymin) + ymin


def radius_learn(sums, w_l, w_r, R, track, r, cd, dt):
    """The rolling radius's instrument-variable sums, one sample: k R (w_l - w_r) = -track r cos(delta) with the yaw
    rate side as the instrument, forgetting over RID_MEMORY_S; ``sums`` [yy, xy] in place."""
    x, y = R * (w_l - w_r), -track * r * cd
    agree = x * y > 0.0 and abs(x) <= RID_AGREE * abs(y) and abs(y) <= RID_AGREE * abs(x)  # the wheels see the turn
    if math.isfinite(x) and math.isfinite(y) and dt > 0.0 and agree:
        lam = max(1.0 - dt / RID_MEMORY_S, 0.0)
        sums[0] = lam * sums[0] + y * y * dt
        sums[1] = lam * sums[1] + x * y * dt


def radius_ratio(sums):
    """k = (W0 + sum yy) / (W0 + sum xy), the prior k = 1 weighted W0, within [RID_LO, RID_HI]."""
    k = (RID_W0 + sums[0]) / (RID_W0 + sums[1])
    return float(np.clip(k, RID_LO, RID_HI)) if math.isfinite(k) else 1.0


def vy_pull_gain(k0, k_turn, ay, g, u_lo, u_hi):
    """v_y's pull gain: k0 to |a_y| = u_lo g, k_turn from u_hi g, its time constant linear in |a_y| / g between."""
    if k0 <= 0.0 or k_turn <= 0.0 or not (k0 == k0 and k_turn == k_turn):
        return k0
    u = abs(ay) / g
    if not math.isfinite(u):
        return k0
    f = float(np.clip((u - u_lo) / (u_hi - u_lo), 0.0, 1.0)) if u_hi > u_lo else float(u >= u_hi)
    if f == 0.0 or k_turn == k0:
        return k0
    tau0, tau1 = 1.0 / k0, 1.0 / k_turn
    return 1.0 / (tau0 + f * (tau1 - tau0))


def velocity_observer(vx, vy, cands, ax, ay, r, m, lf, L, c_alpha_r, dt, k_vx, k_vx_slip, slip_tol, k_vy, v_min,
                      a_thr, a_tol, delta_f, ca_f, tol_f, k_vy_drift):
    """v_x anchored on the wheels (fastest when braking, slowest when driving, else mean), carried
    by dv_x/dt = a_x + v_y r; v_y pulled toward the linear tires' bound: of the rear's and (with a steering angle
    ``delta_f``) the front's steady state, the one with more slip angle; more slowly (``k_vy_drift``) from the
    side of more slip still, beyond |a_y| 1 m/s^2."""
    vx_pred = vx + dt * (ax + vy * r)
    ok = [c for c in cands if math.isfinite(c)]
    ref = math.nan
    if ok:
        ref = max(ok) if ax < -a_thr else (min(ok) if ax > a_thr else sum(ok) / len(ok))
    slipping = False
    if math.isfinite(ref):
        slipping = abs(ref - vx_pred) / max(abs(vx_pred), 1.0) > slip_tol
        # coasting with the wheels agreeing (within half slip_tol): they roll and the prediction drifted
        if abs(ax) <= a_thr and len(ok) >= 2 and max(ok) - min(ok) <= 0.5 * slip_tol * max(abs(ref), 1.0):
            slipping = False
        k = min(k_vx_slip if slipping else k_vx, 1.0)
        vx = vx_pred + k * (ref - vx_pred)
        if ax < -a_thr and ref < vx_pred:  # braking: slipping wheels carry no speed, others pull at most a_tol
            vx = vx_pred if slipping else max(vx, vx_pred - a_tol * dt)
        elif ax > a_thr and ref > vx_pred:
            vx = vx_pred if slipping else min(vx, vx_pred + a_tol * dt)
        if abs(ref) < 0.05 and abs(ax) < 0.5:
            vx = ref
    else:
        vx = vx_pred
    lr = L - lf
    if abs(vx) > v_min:
        bounds = [lr * r - vx * m * lf * ay / (L * c_alpha_r)]
        if math.isfinite(delta_f) and ca_f > 0.0 and vx > 0.0:
            bounds.append(vx * math.tan(delta_f - ay / ca_f) - lf * r + math.copysign(tol_f * vx, ay))
        vy_model = bounds[0] if ay == 0.0 else (min(bounds) if ay > 0.0 else max(bounds))
        vy_pred = vy + dt * (ay - vx * r)
        slip_side = (vy_pred - vy_model) * ay < 0.0 and abs(ay) > VY_AY_SIDE
        vy = vy_pred + min(min(k_vy, k_vy_drift) if slip_side else k_vy, 1.0) * (vy_model - vy_pred)
    else:
        vy = lr * r
    return vx, vy, ref, slipping


def wheel_vx(omega, R, xc, yc, vy, r, delta):
    cd = max(math.cos(delta), 0.3)
    return (R * omega - (vy + xc * r) * math.sin(delta)) / cd + yc * r


# --- fusion ------------------------------------------------------------------------------------------

VALID, NOT_OBSERVABLE, DEGRADED, INVALID = ST_VALID, ST_NOT_OBSERVABLE, ST_DEGRADED, ST_INVALID


def fusion_wheel(u, eps, mu_a, lin, sigma, mu_nn, w_nn, gate, degraded, held_mu, held_age_s, c):
    """c: dict of eps_min, lin_min, mu_max, util, hi_util, hi_slip, slide, sigma_pk, hold, widen.
    Returns (mu, lo, hi, status, held, observed)."""
    if not math.isfinite(u):
        return math.nan, math.nan, math.nan, INVALID, held_mu, False
    mu_max = c["mu_max"]
    lo = min(max(u - c["util"], 0.0), mu_max)
    hi = mu_max
    if gate and lin >= c["lin_min"]:
        mu_h = brush_invert(u + c["hi_util"], lin * (1.0 - c["hi_slip"]))[1]  # pessimistic inputs
        if math.isfinite(mu_h):
            hi = mu_h
        if sigma > c["sigma_pk"]:  # past the force peak: the peak may exceed the sliding friction
            hi = max(hi, c["slide"] * u + c["hi_util"])
    hi = min(max(hi, lo), mu_max)
    ok_status = DEGRADED if degraded else VALID
    if gate and eps >= c["eps_min"] and math.isfinite(mu_a):
        est = (1 - w_nn) * mu_a + w_nn * mu_nn if (math.isfinite(mu_nn) and w_nn > 0) else mu_a
        est = min(max(est, lo), hi)
        return est, lo, hi, ok_status, est, True
    if gate and math.isfinite(held_mu) and held_age_s <= c["hold"] and lo <= held_mu:  # below lo: refuted
        est = min(held_mu, hi)
        return est, lo, min(est + c["hi_util"] + c["widen"] * held_age_s, hi), ok_status, held_mu, False
    return math.nan, lo, hi, NOT_OBSERVABLE, math.nan, False


def fusion_road(mu, lo, hi, status, mu_max):
    wheels = range(4)
    if all(status[i] == INVALID for i in wheels):
        return math.nan, math.nan, math.nan, 0.0, INVALID
    est = [i for i in wheels if status[i] != INVALID and math.isfinite(mu[i])]
    if not est:
        return math.nan, min(lo[i] for i in wheels if status[i] != INVALID), mu_max, 0.0, NOT_OBSERVABLE
    lo_r = min(lo[i] for i in est)
    hi_r = max(hi[i] for i in est)
    conf = len(est) / 4.0 * max(0.0, 1.0 - (hi_r - lo_r) / mu_max)
    all_valid = all(status[i] not in (INVALID, DEGRADED) for i in wheels) and any(status[i] == VALID for i in wheels)
    return sum(mu[i] for i in est) / len(est), lo_r, hi_r, conf, VALID if all_valid else DEGRADED


def split_axle(l_i, u_i, l_j, u_j, ratio, margin, u_floor):
    """kernels/fusion.py split_axle: wheel i slips far more per utilisation than its axle partner j."""
    if not (math.isfinite(u_i) and math.isfinite(u_j)):
        return False
    return l_i / max(u_i, u_floor) > ratio * (l_j / max(u_j, u_floor)) + margin


def yawsplit_update(de_f, age, side, delta, r, vx, ax, ay, steer_rate, wheelbase, dt, k, thr, keep, ax_min, ay_max,
                    rate_max, hold_s, v_min, ok):
    """kernels/fusion.py yawsplit_update: the front-rear slip-angle difference delta - L r / v_x, low-passed; beyond
    ``thr`` in straight braking or driving the yaw moment of unequal side forces is held by side forces. Returns
    (filtered difference, time since an imbalance, side: +1 the left wheels on the lower friction, -1 the right)."""
    if not (ok and vx >= v_min and math.isfinite(delta) and math.isfinite(r)):
        return math.nan, age + dt, (side if age + dt <= hold_s else 0.0)
    diff = delta - wheelbase * r / vx
    de_f = diff if math.isnan(de_f) else (1.0 - k) * de_f + k * diff
    straight = abs(ax) >= ax_min and abs(ay) <= ay_max
    if straight and abs(de_f) > thr and abs(steer_rate) <= rate_max:  # a new verdict with the steering at rest
        # braking (a_x < 0) with de > 0: the side forces hold a moment to the left, so the right side brakes
        # harder - the left is the low side; driving, the other way round
        return de_f, 0.0, (1.0 if de_f * ax < 0.0 else -1.0)
    same = side == (1.0 if de_f * ax < 0.0 else -1.0)
    if straight and same and abs(de_f) >= keep:  # still imbalanced that way: the verdict stands, its age too
        return de_f, age, side
    age += dt
    return de_f, age, (side if age <= hold_s else 0.0)


def fusion_tire(mu_v, lo_v, hi_v, st_v, mu_t, age_s, max_age_s, valid_age_s, tol, mu_max):
    """kernels/fusion.py fusion_tire: returns (mu, lo, hi, status, use) with use 0 unused, 1 narrowed,
    2 conflict, 3 the estimate."""
    usable = st_v != INVALID and age_s <= max_age_s and 0.0 <= mu_t <= mu_max  # NaN compares False
    if not usable:
        return mu_v, lo_v, hi_v, st_v, 0
    cap = min(mu_t + tol, mu_max)
    if cap < (lo_v if math.isfinite(lo_v) else 0.0):
        return mu_v, lo_v, hi_v, st_v, 2
    hi = min(hi_v if math.isfinite(hi_v) else mu_max, cap)
    if st_v == NOT_OBSERVABLE and age_s <= valid_age_s:
        lo = max(lo_v if math.isfinite(lo_v) else 0.0, mu_t - tol)
        mu = min(mu_t, hi)
        return mu, min(lo, mu), hi, VALID, 3
    return (min(mu_v, hi) if math.isfinite(mu_v) else mu_v), lo_v, hi, st_v, 1


def roll_share(ax_w, m_c, fz, kappa, on, driven, k_free, ratio, c_max, f_rr):
    """kernels/corner.py roll_share: driven 1 (front) or 2 (rear); in traction with both wheels of the other axle
    rolling (|kappa| <= k_free) and every driven wheel slipping forward by ratio k_free, the set's force and the
    rolling wheels' rolling resistance f_rr F_z by load to the driven wheels, -f_rr F_z to each rolling one; their
    uncertainty the rolling wheels' (c_max k_free + f_rr) F_z by load, at most what each gained.
    Returns (ax, n, uncertainty)."""
    ax = list(ax_w)
    unc = [0.0] * 4
    if driven not in (1, 2):
        return ax, 0, unc
    rolling = [2, 3] if driven == 1 else [0, 1]
    drive = [i for i in ([0, 1] if driven == 1 else [2, 3]) if on[i]]
    idx = [i for i in range(4) if on[i]]
    f_s = sum(m_c[i] * ax_w[i] for i in idx)
    fz_d = sum(fz[i] for i in drive)
    if not all(on[i] and abs(kappa[i]) <= k_free for i in rolling) or not all(kappa[i] >= ratio * k_free
                                                                               for i in drive):
        return ax, 0, unc
    if not f_s > 0 or not drive or not fz_d > 0:
        return ax, 0, unc
    fz_f = sum(fz[i] for i in rolling)
    for i in idx:
        f_new = (f_s + f_rr * fz_f) * fz[i] / fz_d if i in drive else -f_rr * fz[i]
        if i in drive:
            unc[i] = min(max(f_new - m_c[i] * ax_w[i], 0.0), (c_max * k_free + f_rr) * fz_f * fz[i] / fz_d)
        ax[i] = f_new / m_c[i]
    return ax, len(drive), unc


def peak_track(lp, pk, s_lp, u_now, s_now, k, fall, excited, restart):
    """kernels/fusion.py peak_track: u_now and the slip s_now low-passed; the largest low-passed utilisation while the
    slip rose, falling at ``fall`` per cycle, over an excited episode (NaN outside one), restarted at a drop."""
    if not math.isfinite(u_now):
        return lp, pk, s_lp
    k = min(k, 1.0)
    lp = u_now if restart or not math.isfinite(lp) else lp + k * (u_now - lp)
    rising = False
    if math.isfinite(s_now):
        s_new = s_now if not math.isfinite(s_lp) else s_lp + k * (s_now - s_lp)
        rising = math.isfinite(s_lp) and s_new > s_lp
        s_lp = s_new
    if not excited:
        return lp, math.nan, s_lp
    if restart or not math.isfinite(pk):
        return lp, lp if rising else math.nan, s_lp
    return lp, max(lp, pk - fall) if rising else pk - fall, s_lp


def tireid_step(theta, P, phi, y, r, lam, q, n_q):
    """kernels/tireid.py tireid_update as the textbook Kalman step: K = P phi / (phi' P phi + r),
    theta + K e, P = (I - K phi') P / lam + q on the first ``n_q`` diagonal terms. Returns (theta, P, e / sqrt(s))."""
    phi = np.asarray(phi, float)
    n = len(phi)
    s = float(phi @ P @ phi) + r
    k = P @ phi / s
    e = y - float(theta @ phi)
    P = (np.eye(n) - np.outer(k, phi)) @ P / lam + np.diag([q] * n_q + [0.0] * (n - n_q))
    return theta + k * e, 0.5 * (P + P.T), e / math.sqrt(s)


def tireid_cap(P, v0, n0, v2):
    """kernels/tireid.py tireid_cap: D P D with D scaling each variance above its ceiling (v0 for the first n0
    parameters, v2 for the rest) down to it."""
    n = P.shape[0]
    cap = np.array([v0] * n0 + [v2] * (n - n0))
    d = np.where(np.diag(P) > cap, np.sqrt(cap / np.maximum(np.diag(P), 1e-300)), 1.0)
    return P * np.outer(d, d)


def tireid_changed(th, P, th_s, P_s, a, sd_fast, k_sd, rel):
    """kernels/tireid.py tireid_changed."""
    if not (P[a, a] >= 0.0 and P_s[a, a] >= 0.0 and math.sqrt(P_s[a, a]) < sd_fast):
        return False
    d = abs(th_s[a] - th[a])
    return d > k_sd * math.sqrt(P[a, a] + P_s[a, a]) and d > rel * abs(th[a])
