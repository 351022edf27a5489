"""Tire slips (6-DoF paper (19)) and the Dugoff-based excitation and friction inversion
(Song 2017, (1)-(4), (13)-(14))."""

import math

from ..jit import njit


@njit
def slip_compute(vx, vy, r, omega, R, x_axle, delta, v_min):
    """(kappa, alpha) of one wheel, (19a)-(19b).

    alpha = delta - atan((v_y + x r) / v_x) with x = l_F (front) or -l_R (rear);
    the paper's s_x = 1 - R omega / (V cos s_y) counts braking positive; this returns the
    ISO slip ratio kappa = -s_x (traction positive). Denominators never fall below v_min.
    """
    vlat = vy + x_axle * r
    den = max(abs(vx), v_min)
    alpha = delta - math.atan(vlat / den)
    V = math.sqrt(vx * vx + vlat * vlat)
    vw = max(V * math.cos(alpha), v_min)
    kappa = R * omega / vw - 1.0
    return kappa, alpha


@njit
def dugoff_invert(mu_use, kappa, alpha, c_kappa, c_alpha, mu_lin_min, kappa_dead, alpha_dead):
    """(excitation, mu) of a tire from its utilised friction and slips, through Dugoff's model.

    Dugoff (Song (1)-(4)): F = F_lin f(l), f = l (2 - l) for l < 1, with F_lin the linear force
    from the slip stiffnesses (per unit load c_kappa, c_alpha) and l = mu F_z / (2 |F_lin|).
    With rho = mu_use / mu_lin the measured share of the linear force, l = 1 - sqrt(1 - rho) and
    mu = 2 l mu_lin. Excitation = 1 - rho = (1 - l)^2: 0 in the linear range (mu only bounded
    from below), 1 when sliding (mu = mu_use). Returns (0, NaN) when the slips are too small
    (mu_lin < mu_lin_min) for the ratio to mean anything.

    The slips are shrunk toward zero by their uncertainty (``kappa_dead``, ``alpha_dead``) first:
    an over-estimated slip would read as saturation, i.e. as low friction (the dangerous side);
    a slip angle from a single-track v_y is uncertain by about a degree.
    """
    if not (math.isfinite(kappa) and math.isfinite(alpha)):
        return 0.0, math.nan
    kappa = math.copysign(max(abs(kappa) - kappa_dead, 0.0), kappa)
    alpha = math.copysign(max(abs(alpha) - alpha_dead, 0.0), alpha)
    onek = 1.0 + kappa
    if onek < 0.05:
        onek = 0.05
    lx = c_kappa * kappa
    ly = c_alpha * math.tan(alpha)
    mu_lin = math.sqrt(lx * lx + ly * ly) / onek
    if not (mu_lin >= mu_lin_min) or not math.isfinite(mu_use):
        return 0.0, math.nan
    rho = mu_use / mu_lin
    if rho >= 1.0:
        return 0.0, 2.0 * mu_lin  # linear range: Dugoff's boundary is a lower bound only
    if rho < 0.0:
        rho = 0.0
    lam = 1.0 - math.sqrt(1.0 - rho)
    return 1.0 - rho, 2.0 * lam * mu_lin
