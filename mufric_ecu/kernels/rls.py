"""Per-wheel friction in use: RLS with forgetting (6-DoF paper (15)-(16)), the gradient
estimator (17) and the resultant (18)."""

import math

from ..jit import njit

# state columns per wheel
RLS_MUX, RLS_MUY, RLS_P = 0, 1, 2
RLS_OK, RLS_FROZEN = 0, 1


@njit
def rls_update(theta, i, phi, yx, yy, lam, p_max, phi_min):
    """One RLS step of wheel row ``i`` of ``theta`` (n, 3): mu_x, mu_y, P.

    Model (15): [a_x, a_y] = [mu_x, mu_y] (a_z + g), scalar regressor phi = a_z + g shared by
    both outputs. Standard scalar form (the printed (16c) drops a P(k-1) in its denominator):
    K = P phi / (lam + P phi^2);  mu += K (y - mu phi);  P = (P - K phi P) / lam, capped at p_max.
    A regressor below ``phi_min`` (unloaded or airborne wheel) or a non-finite input freezes
    the wheel instead of dividing. Returns RLS_OK or RLS_FROZEN.
    """
    if not (phi >= phi_min) or not math.isfinite(yx) or not math.isfinite(yy) or not math.isfinite(phi):
        return RLS_FROZEN
    P = theta[i, RLS_P]
    den = lam + P * phi * phi
    K = P * phi / den
    theta[i, RLS_MUX] += K * (yx - theta[i, RLS_MUX] * phi)
    theta[i, RLS_MUY] += K * (yy - theta[i, RLS_MUY] * phi)
    P = (P - K * phi * P) / lam
    theta[i, RLS_P] = min(P, p_max)
    return RLS_OK


@njit
def ge_update(theta, i, phi, yx, yy, gx, gy, phi_min):
    """Gradient estimator (17) for wheel row ``i`` of ``theta`` (n, 2): mu = (1 - G phi^2) mu + G y phi."""
    if not (phi >= phi_min) or not math.isfinite(yx) or not math.isfinite(yy) or not math.isfinite(phi):
        return RLS_FROZEN
    theta[i, 0] = (1.0 - gx * phi * phi) * theta[i, 0] + gx * yx * phi
    theta[i, 1] = (1.0 - gy * phi * phi) * theta[i, 1] + gy * yy * phi
    return RLS_OK


@njit
def mu_resultant(mux, muy):
    """(18)."""
    return math.sqrt(mux * mux + muy * muy)
