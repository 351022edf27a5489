"""Vehicle velocity observer: v_x from the wheels when they roll, carried through slip by a_x;
v_y from a kinematic integration pulled toward the single-track estimate.

The 6-DoF paper integrated accelerations for v_x, v_y and names that as its main error
source (Sec. V-C); here the wheels anchor v_x and a single-track model anchors v_y. Beyond the paper, the
anchor is a bound: a tire's force never exceeds its linear tire's at the same slip angle (brush and Magic
Formula curves are concave), so each axle's linear model, the rear's and, with a steering angle, the front's,
bounds v_y from the side of less slip where the nominal stiffness is at least the tire's, and the axle that
saturates is read from the one that does not (Grip et al., IEEE CSM 2009, use the same kinematics with a
friction-adapted tire; here no friction enters). With nominal values softer than the tire's it is an anchor on
the slip side of the truth, as the rear model alone was.
"""

import math

from ..jit import njit


@njit
def wheel_vx_cs(omega, R, xc, yc, vy, r, cd, sd):
    """The centre-of-mass speed v_x implied by one wheel's speed, assuming it rolls freely, given the cos ``cd``
    and sin ``sd`` of its steering angle delta (the step takes them once a cycle: the two fronts share one angle,
    and a rear's are 1 and 0 exactly).

    The wheel centre moves at (v_x - y_c r, v_y + x_c r); its component along the wheel plane
    (steered by delta) is R omega.
    """
    vyc = vy + xc * r
    if cd < 0.3:
        cd = 0.3
    return (R * omega - vyc * sd) / cd + yc * r


ROLL_AGREE = 0.5  # wheels within this share of slip_tol of each other agree (velocity_observer_step)
VY_AY_SIDE = 1.0  # m/s^2: below this |a_y| the side of less slip is not told from noise; the bound pulls both ways


# the rolling radius learned from the yaw rate (radius_learn, radius_ratio): its prior's weight (the sums' units,
# (m/s)^2 s: half a second of the wheels 0.28 m/s apart, a 0.2 rad/s turn), the memory (s of gated driving), the
# ratio's range, and the gate: v_x, |r| at least, |a_x| at most (braking or driving slips the wheels apart)
RID_W0 = 0.04
RID_MEMORY_S = 600.0
RID_LO, RID_HI = 0.9, 1.1
RID_V_MIN, RID_R_MIN, RID_AX_MAX, RID_DELTA_MAX = 5.0, 0.1, 1.0, 0.3
# a sample counts only where the wheels see the turn: their difference within this factor of the track x yaw rate
# (wheel speeds that do not show the yaw - a swapped pair, a replay that drops the track - teach nothing)
RID_AGREE = 2.0


@njit
def radius_learn(syy, sxy, w_l, w_r, R, track, r, cd, dt):
    """(syy, sxy): one sample of the rolling radius's ratio k to the nominal ``R`` from an axle the car does not
    drive, its left and right wheel speeds ``w_l``, ``w_r`` (rad/s) in a turn at the (low-passed) yaw rate ``r``.

    The wheel planes move at v_x -+ (t / 2) r along the axle's angle delta (cd = cos delta; the lateral terms are the
    same for both wheels), so k x = y with x = R (w_l - w_r) and y = -t r cd. The yaw rate is the instrument:
    k = sum y y / sum x y, with memory RID_MEMORY_S - least squares on x would read k low by the wheel-speed noise's
    share of sum x x (1 % at 0.1 rad/s). A radius a few per cent off (wear, pressure, another tire) scales v_x from the
    wheels, and every kinematic sum with it: a_y - v_x r by as many per cent of a_y."""
    x = R * (w_l - w_r)
    y = -track * r * cd
    if not (math.isfinite(x) and math.isfinite(y) and dt > 0.0 and x * y > 0.0
            and abs(x) <= RID_AGREE * abs(y) and abs(y) <= RID_AGREE * abs(x)):
        return syy, sxy
    lam = max(1.0 - dt / RID_MEMORY_S, 0.0)
    return lam * syy + y * y * dt, lam * sxy + x * y * dt


@njit
def radius_ratio(syy, sxy):
    """The learned rolling radius over the nominal: the sums with the prior k = 1 of weight RID_W0, within
    [RID_LO, RID_HI]."""
    k = (RID_W0 + syy) / (RID_W0 + sxy)
    if not math.isfinite(k):
        return 1.0
    return min(max(k, RID_LO), RID_HI)


@njit
def vy_pull_gain(k0, k_turn, ay, g, u_lo, u_hi):
    """The per-cycle gain of v_y's pull toward the linear-tire bound at lateral acceleration ``ay``: ``k0`` up to
    |a_y| = ``u_lo`` g, ``k_turn`` from ``u_hi`` g, the time constant dt / k linear in |a_y| / g between.

    A linear tire is the anchor only while the tire is linear, and the higher the lateral acceleration the more of
    the roads a car drives on have it non-linear (0.3 g is 60 % of a 0.5 road, where the slip angle runs well past
    the linear tire's); the integration of a_y - v_x r then carries the turn-in's slip angle longer. ``k0`` 0 (a
    slide) stays 0."""
    if not (k0 > 0.0 and k_turn > 0.0):
        return k0
    u = abs(ay) / g
    if not math.isfinite(u):  # no lateral acceleration to schedule on: the full pull
        return k0
    if u_hi > u_lo:
        f = min(max((u - u_lo) / (u_hi - u_lo), 0.0), 1.0)
    else:
        f = 1.0 if u >= u_hi else 0.0
    if f == 0.0 or k_turn == k0:  # exactly k0 (the schedule off: the time constants equal)
        return k0
    return 1.0 / (1.0 / k0 + f * (1.0 / k_turn - 1.0 / k0))


@njit
def velocity_observer_step(vx, vy, v_fl, v_fr, v_rl, v_rr, n_ok, ax, ay, r, m, lf, L, c_alpha_r, dt,
                           k_vx, k_vx_slip, slip_tol, k_vy, v_min, a_thr, a_tol, delta_f, ca_f, tol_f, k_vy_drift):
    """One step. v_fl..v_rr: per-wheel v_x candidates (NaN where the wheel speed is missing),
    n_ok: how many are valid. Returns (v_x, v_y, reference, slipping).

    Reference: while braking (a_x < -a_thr) the fastest wheel, while driving (a_x > a_thr) the
    slowest, else the mean. Prediction dv_x/dt = a_x + v_y r (ISO). The correction gain
    drops to ``k_vx_slip`` when the reference departs from the prediction by more than
    ``slip_tol`` (relative): the wheels are slipping and a_x carries the estimate - unless the car neither
    brakes nor drives and at least two wheels agree within ``ROLL_AGREE`` slip_tol: a common slip of every
    wheel with no force to hold it is the prediction's drift, not the wheels'.

    v_y: dv_y/dt = a_y - v_x r, pulled with gain ``k_vy`` toward the linear-model bound: the rear axle's steady
    state l_R r - v_x m l_F a_y / (L C_alpha,R); with a front road-wheel angle ``delta_f`` (NaN: none) and v_x > 0
    also the front's v_x tan(delta_f - a_y / ``ca_f``) - l_F r (``ca_f`` = g c_alpha, the front's a_y per rad of
    slip angle), widened by ``tol_f`` rad, whichever lies on the side of more slip angle (the smaller for a_y > 0).
    A bound only where the nominal stiffnesses are at least the tire's; softer nominal values put it on the slip
    side of the truth, as the rear model alone did. On the slip side of the bound (more slip than the linear
    tires: a saturated axle, or drift) the pull is min(k_vy, ``k_vy_drift``): the caller lowers it while the
    side-slip rate says the body's v_y is changing.
    """
    vx_pred = vx + dt * (ax + vy * r)
    ref = math.nan
    lo = math.inf
    hi = -math.inf
    if n_ok > 0:
        s = 0.0
        for v in (v_fl, v_fr, v_rl, v_rr):
            if math.isfinite(v):
                lo = min(lo, v)
                hi = max(hi, v)
                s += v
        if ax < -a_thr:
            ref = hi
        elif ax > a_thr:
            ref = lo
        else:
            ref = s / n_ok
    slipping = False
    if math.isfinite(ref):
        mismatch = abs(ref - vx_pred) / max(abs(vx_pred), 1.0)
        slipping = mismatch > slip_tol
        if slipping and abs(ax) <= a_thr and n_ok >= 2 and hi - lo <= ROLL_AGREE * slip_tol * max(abs(ref), 1.0):
            # neither braking nor driving, and the wheels agree with each other: they roll, and it is the
            # prediction that drifted (a slide's integration left v_x 15 % high and all four wheels read a
            # common -14 % slip for seconds, a dry road's sliding friction; randomised test seed 1043)
            slipping = False
        k = k_vx_slip if slipping else k_vx
        vx = vx_pred + min(k, 1.0) * (ref - vx_pred)
        # Braking (driving), wheels below (above) the prediction carry no speed information while they
        # slip, and otherwise pull v_x at most a_tol faster than a_x says: wheels sliding into ABS slip
        # over 0.2 s stayed inside slip_tol at every step and took v_x along (-8 %, mu_step_braking)
        if ax < -a_thr and ref < vx_pred:
            vx = vx_pred if slipping else max(vx, vx_pred - a_tol * dt)
        elif ax > a_thr and ref > vx_pred:
            vx = vx_pred if slipping else min(vx, vx_pred + a_tol * dt)
        if abs(ref) < 0.05 and abs(ax) < 0.5:
            vx = ref  # standing: no integration drift
    else:
        vx = vx_pred
    # single-track steady state: rear slip angle carries m lf / L a_y (ISO signs)
    if abs(vx) > v_min:
        vy_model = (L - lf) * r - vx * m * lf * ay / (L * c_alpha_r)
        if math.isfinite(delta_f) and ca_f > 0.0 and vx > 0.0:
            vy_f = vx * math.tan(delta_f - ay / ca_f) - lf * r  # slip_compute's alpha_f solved for v_y
            tol = tol_f * vx
            if ay > 0.0:
                vy_model = min(vy_model, vy_f + tol)
            elif ay < 0.0:
                vy_model = max(vy_model, vy_f - tol)
        vy_pred = vy + dt * (ay - vx * r)
        k = k_vy
        if (ay > VY_AY_SIDE and vy_pred < vy_model) or (ay < -VY_AY_SIDE and vy_pred > vy_model):
            k = min(k_vy, k_vy_drift)
        vy = vy_pred + min(k, 1.0) * (vy_model - vy_pred)
    else:
        vy = (L - lf) * r  # kinematic: rear axle without slip
    return vx, vy, ref, slipping
