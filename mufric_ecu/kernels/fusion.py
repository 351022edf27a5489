"""Fusion (beyond the papers): per-wheel *available* friction with bounds and status, and the
road-level value.

Per wheel: the friction in use u (the RLS of the 6-DoF paper; the smaller of a slow and a fast one,
so that a friction drop reaches the bounds at once) is what the road offers at least: lower bound
u - util_margin. The brush inversion (kernels/brush.py) of u and the slips gives the excitation s and,
when s >= eps_min (the tire near its limit, where the inversion is well conditioned), the estimate.
The upper bound is the same inversion with u raised by ``hi_util`` and the linear-model utilisation
lowered by ``hi_slip_rel`` (slip and stiffness uncertainty); in the linear range, and on a wheel the axle split
guard withholds (the caller gives it no slip), it is mu_max. A wheel
slipping past ``sigma_peak`` is beyond its force peak: its peak may be up to ``slide_ratio`` times the
sliding friction it uses. Song's network (when trained) is blended into the estimate. An observed
estimate is held for ``hold_s`` (never above what the tire shows now), its upper bound est + hi_util
widening at ``widen_per_s``; the lower bound never rests on a held value, and a held value that falls below it
(the tire now uses more than was held: the road's grip has risen) is refuted: the hold ends (NOT_OBSERVABLE).
Calibration of the tunables: docs/calibration.md.
"""

import math

from ..constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from ..jit import njit
from .brush import brush_invert


@njit
def fusion_wheel(u, eps, mu_a, lin, sigma, mu_nn, w_nn, gate, degraded, held_mu, held_age_s, eps_min, mu_lin_min,
                 mu_max, util_margin, hi_util, hi_slip_rel, slide_ratio, sigma_peak, hold_s, widen_per_s):
    """(mu, lo, hi, status, held_mu, observed_now) for one wheel.

    ``eps``, ``mu_a``: brush_invert(u, lin); ``lin``, ``sigma``: slip_lin_util of the wheel's slips;
    ``gate``: the wheel's inputs are valid and the car moves forward above v_min;
    ``degraded``: an optional input of this wheel's methods is missing.
    """
    if not math.isfinite(u):
        return math.nan, math.nan, math.nan, ST_INVALID, held_mu, False
    lo = min(max(u - util_margin, 0.0), mu_max)
    hi = mu_max
    if gate and lin >= mu_lin_min:
        _, mu_h = brush_invert(u + hi_util, lin * (1.0 - hi_slip_rel))
        if math.isfinite(mu_h):
            hi = mu_h
        if sigma > sigma_peak:
            hi = max(hi, slide_ratio * u + hi_util)
    hi = min(max(hi, lo), mu_max)
    ok_st = ST_DEGRADED if degraded else ST_VALID
    if gate and eps >= eps_min and math.isfinite(mu_a):
        est = mu_a
        if math.isfinite(mu_nn) and w_nn > 0.0:
            est = (1.0 - w_nn) * mu_a + w_nn * mu_nn
        est = min(max(est, lo), hi)
        return est, lo, hi, ok_st, est, True
    if gate and math.isfinite(held_mu) and held_age_s <= hold_s and lo <= held_mu:
        # what the tire shows now (hi) overrules the held value; one below the lower bound is refuted (the tire now
        # uses more than it: the road has more grip than when it was observed) and ends the hold
        est = min(held_mu, hi)
        hi = min(est + hi_util + widen_per_s * held_age_s, hi)
        return est, lo, hi, ok_st, held_mu, False
    return math.nan, lo, hi, ST_NOT_OBSERVABLE, math.nan, False


@njit
def fusion_road(tab, c_mu, c_lo, c_hi, c_st, mu_max):
    """(mu, lo, hi, confidence, status) of the road from the four wheels' outputs: rows 0-3 of
    ``tab``, columns c_mu, c_lo, c_hi, c_st.

    Estimate: mean of the wheels that have one; bounds: the loosest of those wheels' bounds
    (a road under split friction is as uncertain as its worst wheel); confidence: the share
    of wheels with an estimate times the narrowness of the bounds.
    """
    n_est = 0
    s = 0.0
    lo_r = math.inf
    hi_r = -math.inf
    n_valid = 0
    n_invalid = 0
    n_deg = 0
    for i in range(4):
        st = tab[i, c_st]
        if st == ST_INVALID:
            n_invalid += 1
            continue
        if st == ST_DEGRADED:
            n_deg += 1
        if st == ST_VALID:
            n_valid += 1
        if math.isfinite(tab[i, c_mu]):
            n_est += 1
            s += tab[i, c_mu]
            lo_r = min(lo_r, tab[i, c_lo])
            hi_r = max(hi_r, tab[i, c_hi])
    if n_invalid == 4:
        return math.nan, math.nan, math.nan, 0.0, ST_INVALID
    if n_est == 0:
        lo_r = math.inf
        for i in range(4):
            if tab[i, c_st] != ST_INVALID:
                lo_r = min(lo_r, tab[i, c_lo])
        return math.nan, lo_r, mu_max, 0.0, ST_NOT_OBSERVABLE
    width = (hi_r - lo_r) / mu_max
    conf = (n_est / 4.0) * max(0.0, 1.0 - width)
    st_r = ST_VALID if (n_valid > 0 and n_invalid == 0 and n_deg == 0) else ST_DEGRADED
    return s / n_est, lo_r, hi_r, conf, st_r


@njit
def split_axle(l_i, u_i, l_j, u_j, ratio, margin, u_floor):
    """True when wheel i looks to be on lower friction than its axle partner j: its slip per utilisation
    (linear-model utilisation l over the measured u, u floored at ``u_floor``) exceeds ``ratio`` times
    the partner's plus ``margin``. The 6-DoF paper's per-corner force ((9), (13)-(14)) differs left to
    right only by load and rotation terms, so on split friction the low side is credited with about the
    axle's mean utilisation, more than it gives: its utilisation is no lower bound there, nor is its slip against
    it an upper bound (an inner driven rear accelerating out of a bend uses more than its load share: the open
    differential gives it the outer's force). On one road the inner wheel of a bend slips more but is also more
    utilised (less load), so the ratio stays near 1."""
    if not (math.isfinite(u_i) and math.isfinite(u_j)):
        return False
    return l_i / max(u_i, u_floor) > ratio * (l_j / max(u_j, u_floor)) + margin  # NaN l: False


@njit
def yawsplit_update(de_f, age, side, delta, r, vx, ax, ay, steer_rate, wheelbase, dt, k, thr, keep, ax_min, ay_max,
                    rate_max, hold_s, v_min, ok):
    """(de_f, age, side): split friction across the car from its yaw balance (beyond the papers).

    de = delta - L r / v_x is the kinematic single track's front-rear slip-angle difference alpha_f - alpha_r,
    low-passed with gain ``k`` into de_f. Braking or driving straight on one road the axles need no side force
    and de ~ 0; on split friction the unequal left and right forces have a yaw moment (t/2)(F_x,R - F_x,L) that
    side forces must hold (the driver's counter-steer, or side-slip while the car yaws): with F_y,f + F_y,r = m a_y
    ~ 0 they are equal and opposite, alpha_f - alpha_r has the moment's sign, F_x,R - F_x,L = -(2 L / t) F_y,f. So
    with |a_x| >= ``ax_min``, |a_y| <= ``ay_max``, the steering at rest (|``steer_rate``| <= ``rate_max``, road
    wheel: a lane change's yaw lags its steering, and the side forces of the lag read as an imbalance) and
    |de_f| > ``thr`` (the caller's threshold carries the understeer's share of de in a bend and the offsets' and
    biases' uncertainty):
    the side with the smaller |F_x| is low - the left (side +1) when de_f a_x < 0, else the right (-1). The
    verdict stands while the car still brakes or drives straight with |de_f| at least ``keep`` naming the same
    side (the threshold carries the yaw-rate bias's share L b / v_x, which grows as the car slows: a split seen at
    speed is not gone because the threshold rose), and ``hold_s`` after that (``age``); ``ok`` False (no steering
    angle, not moving) resets the filter. The 6-DoF method's per-corner forces (9)/(13) differ left to right only
    by load: without the wheels' own torques neither side's force is known then."""
    if ok and math.isfinite(delta) and math.isfinite(r) and vx >= v_min:
        de = delta - wheelbase * r / vx
        de_f = de if not math.isfinite(de_f) else de_f + k * (de - de_f)
        straight = abs(ax) >= ax_min and abs(ay) <= ay_max
        if straight and abs(de_f) > thr and abs(steer_rate) <= rate_max:
            age = 0.0
            side = 1.0 if de_f * ax < 0.0 else -1.0
        elif not (straight and side == (1.0 if de_f * ax < 0.0 else -1.0) and abs(de_f) >= keep):
            age += dt
    else:
        de_f = math.nan
        age += dt
    if not (age <= hold_s):
        side = 0.0
    return de_f, age, side


TF_UNUSED, TF_NARROWED, TF_CONFLICT, TF_ESTIMATE = 0, 1, 2, 3


@njit
def fusion_tire(mu_v, lo_v, hi_v, st_v, mu_t, age_s, max_age_s, valid_age_s, tol, mu_max):
    """(mu, lo, hi, status, use) of one wheel: the vehicle-sensor fusion's output (``*_v``) with the in-tire
    source's estimate ``mu_t`` (Hong et al., kernels/intire.py), ``age_s`` old.

    The in-tire source counts while it is at most ``max_age_s`` old and finite, and not on an INVALID
    wheel (its normal force comes from the vehicle sensors). It caps the upper bound at mu_t + ``tol`` and
    the estimate with it (TF_NARROWED). Where the vehicle sensors see too little excitation
    (NOT_OBSERVABLE) and the value is at most ``valid_age_s`` old, it is the estimate, VALID, with bounds
    mu_t -+ ``tol`` inside the vehicle's (TF_ESTIMATE): the source's friction (the kernel's sliding share
    with the vehicle's utilisation, offline/intire_eval.py part 3) read 0.00-0.08 high and never low on the
    simulator's flexible-carcass tire. It never overrides a VALID vehicle estimate nor raises one: a value
    ``max_age_s`` old is stale after a friction drop (an ice patch), the dangerous direction; as a cap, high
    or stale only means less narrowing. A cap below the vehicle's lower bound (the utilisation it measures)
    means the in-tire value is wrong: the vehicle's output stands, TF_CONFLICT.
    """
    if st_v == ST_INVALID or not (age_s <= max_age_s) or not (mu_t >= 0.0 and mu_t <= mu_max):
        return mu_v, lo_v, hi_v, st_v, TF_UNUSED
    cap = min(mu_t + tol, mu_max)
    lo = lo_v if math.isfinite(lo_v) else 0.0
    hi = hi_v if math.isfinite(hi_v) else mu_max
    if cap < lo:
        return mu_v, lo_v, hi_v, st_v, TF_CONFLICT
    hi = min(hi, cap)
    if st_v == ST_NOT_OBSERVABLE and age_s <= valid_age_s:
        mu = min(mu_t, hi)
        return mu, min(max(lo, mu_t - tol), mu), hi, ST_VALID, TF_ESTIMATE
    mu = min(mu_v, hi) if math.isfinite(mu_v) else mu_v
    return mu, lo_v, hi, st_v, TF_NARROWED


@njit
def peak_track(lp, pk, s_lp, u_now, s_now, k, fall, excited, restart):
    """(lp, pk, s_lp): the peak friction a wheel passed on the rising branch of its slip sweep (beyond the papers).

    Past its force peak (ABS cycling, lock-up, spin) a tire's utilisation falls to the sliding friction, and the
    brush inversion reads that (randomised suite: VALID 0.65 under ABS on a 0.85 road, the averaged utilisation 0.75);
    the slip sweep passed the peak on its rising branch. ``lp``: the utilisation ``u_now`` (the friction-drop
    detector's 5 ms one) low-passed with gain ``k``; ``s_lp``: the slip measure ``s_now`` (the linear-model
    utilisation) low-passed alike. ``pk``: the largest lp seen while s_lp rose, in the current excited episode,
    falling at ``fall`` per cycle (a later, lower peak is the road's now). Only the rising branch counts: a tire
    regaining grip (leaving a low patch, a brake release) has its utilisation overshoot while its slip falls (1.11
    on a 0.92 road). Outside an episode (``excited`` False) or at a friction drop (``restart``) the peak starts
    again. NaN u_now leaves everything unchanged; pk is NaN until a rising sample of the episode."""
    if not math.isfinite(u_now):
        return lp, pk, s_lp
    k = min(k, 1.0)
    lp = u_now if (restart or not math.isfinite(lp)) else lp + k * (u_now - lp)
    rising = False
    if math.isfinite(s_now):
        s_new = s_now if not math.isfinite(s_lp) else s_lp + k * (s_now - s_lp)
        rising = math.isfinite(s_lp) and s_new > s_lp
        s_lp = s_new
    if not excited:
        return lp, math.nan, s_lp
    if restart or not math.isfinite(pk):
        return lp, (lp if rising else math.nan), s_lp
    return lp, (max(lp, pk - fall) if rising else pk - fall), s_lp
