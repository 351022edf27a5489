"""Fusion (beyond the papers): per-wheel *available* friction with bounds and status, and the
road-level value.

Sources per wheel: the friction in use from the RLS (a lower bound on what the road offers),
the Dugoff inversion of utilisation and slips (an estimate, meaningful only when the tire
works in its non-linear range: excitation >= eps_min) and, when a trained model is loaded,
Song's network. Without excitation the wheel is NOT_OBSERVABLE: no estimate, bounds from
the friction in use up to mu_max. An observed estimate is held for ``hold_s`` with bounds
widening at ``widen_per_s``. The margins are calibration parameters (see README).
"""

import math

from ..jit import njit

ST_VALID, ST_NOT_OBSERVABLE, ST_DEGRADED, ST_INVALID = 0, 1, 2, 3


@njit
def fusion_wheel(mu_use, eps, mu_a, mu_nn, w_nn, gate, degraded, held_mu, held_age_s, eps_min, mu_max,
                 lo_margin, hi_margin, util_margin, hold_s, widen_per_s):
    """(mu, lo, hi, status, held_mu, observed_now) for one wheel.

    ``gate``: the wheel's inputs are valid and the car moves forward above v_min;
    ``degraded``: an optional input of this wheel's methods is missing.
    """
    if not math.isfinite(mu_use):
        return math.nan, math.nan, math.nan, ST_INVALID, held_mu, False
    floor = min(max(mu_use - util_margin, 0.0), mu_max)
    if gate and eps >= eps_min and math.isfinite(mu_a):
        est = mu_a
        if math.isfinite(mu_nn) and w_nn > 0.0:
            est = (1.0 - w_nn) * mu_a + w_nn * mu_nn
        est = min(max(est, mu_use), mu_max)
        lo = max(floor, est - lo_margin)
        hi = min(max(est + hi_margin, lo), mu_max)
        return est, lo, hi, ST_DEGRADED if degraded else ST_VALID, est, True
    if gate and math.isfinite(held_mu) and held_age_s <= hold_s:
        widen = widen_per_s * held_age_s
        est = max(held_mu, mu_use)
        lo = max(floor, est - lo_margin - widen)
        hi = min(max(est + hi_margin + widen, lo), mu_max)
        return est, lo, hi, ST_DEGRADED if degraded else ST_VALID, held_mu, False
    return math.nan, floor, mu_max, ST_NOT_OBSERVABLE, math.nan, False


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
