"""Tire slips (6-DoF paper (19)) and the linear-model utilisation the brush inversion
(kernels/brush.py) turns into an excitation and a friction."""

import math

from ..jit import njit


@njit
def slip_compute(vx, vy, r, omega, R, x_c, y_c, delta, v_min):
    """(kappa, alpha) of one wheel, (19a)-(19b) at the wheel's own centre.

    The wheel centre at (x_c, y_c) from the centre of mass (y left) moves at (v_x - y_c r, v_y + x_c r);
    alpha = delta - atan((v_y + x_c r) / (v_x - y_c r)). The paper takes the centre of mass's v_x for every wheel:
    in a turn that reads the inner wheel braked and the outer driven by (t / 2) r / v_x (0.02 at 0.55 g and
    15 m/s: a linear-model utilisation 0.4 off on each wheel at the nominal slip stiffness 20). The paper's
    s_x = 1 - R omega / (V cos s_y) counts braking positive; this returns the ISO slip ratio kappa = -s_x (traction
    positive). Denominators never fall below v_min.
    """
    vlat = vy + x_c * r
    vlon = vx - y_c * r
    den = max(abs(vlon), v_min)
    alpha = delta - math.atan(vlat / den)
    V = math.sqrt(vlon * vlon + vlat * vlat)
    vw = max(V * math.cos(alpha), v_min)
    kappa = R * omega / vw - 1.0
    return kappa, alpha


@njit
def slip_lin_util(kappa, alpha, c_kappa, c_alpha, kappa_dead, alpha_dead):
    """(l, sigma): the linear-model utilisation l = sqrt((C_k kappa)^2 + (C_a tan alpha)^2) / ((1 + kappa) F_z)
    and the combined slip magnitude sigma = sqrt(kappa^2 + tan^2 alpha) / (1 + kappa) (NaN, NaN on
    non-finite slips).

    The slips are shrunk toward zero by their uncertainty (``kappa_dead``, ``alpha_dead``) first: an
    over-estimated slip would read as saturation, i.e. as low friction; a slip angle from a single-track
    v_y is uncertain by about a degree.
    """
    if not (math.isfinite(kappa) and math.isfinite(alpha)):
        return math.nan, math.nan
    kappa = math.copysign(max(abs(kappa) - kappa_dead, 0.0), kappa)
    alpha = math.copysign(max(abs(alpha) - alpha_dead, 0.0), alpha)
    onek = max(1.0 + kappa, 0.05)
    ta = math.tan(alpha)
    lx = c_kappa * kappa
    ly = c_alpha * ta
    return math.sqrt(lx * lx + ly * ly) / onek, math.sqrt(kappa * kappa + ta * ta) / onek


@njit
def slip_window_avg(s, off, lin, sig, k):
    """Exponential average of (l, sigma) in ``s[off:off + 2]`` with weight ``k`` per cycle (one RLS's window);
    it restarts from the sample where either is not finite (a restart sets s[off] to NaN)."""
    if math.isfinite(lin) and math.isfinite(s[off]):
        s[off] += k * (lin - s[off])
        s[off + 1] += k * (sig - s[off + 1])
    else:
        s[off] = lin
        s[off + 1] = sig


@njit
def slip_span_weight(u_slow, u_fast, width):
    """The weight of the slow window's slips: 1 where the slow utilisation is below the fast one by width / 2 or
    more (the inversion then uses it), 0 where above by as much, linear in between; 0 on non-finite input."""
    w = 0.5 + (u_fast - u_slow) / width
    if not math.isfinite(w):
        return 0.0
    return min(max(w, 0.0), 1.0)
