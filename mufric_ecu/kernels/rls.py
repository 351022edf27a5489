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
def rls_drop_reset(theta, i, vf, phi, yx, yy, k, delta, phi_min):
    """Friction-drop detector for wheel row ``i`` of the fast RLS ``theta`` (n, 3).

    ``vf`` (n, 3): the instantaneous mu_x, mu_y = y / phi low-passed with gain ``k`` (a few ms), and a
    flag; when its resultant falls more than ``delta`` below theta's, theta restarts from it, and follows
    it down while it keeps falling (the flag): the fast RLS's window (0.1 s) would otherwise hold the
    friction from before a drop that long (mu_step_braking: 0.24 s above the new road). Returns 1 on a
    restart, else 0.
    """
    if not (phi >= phi_min) or not math.isfinite(yx) or not math.isfinite(yy) or not math.isfinite(phi):
        return 0
    mx = yx / phi
    my = yy / phi
    k = min(k, 1.0)  # dt / tau at a slow cycle rate (100 Hz: 2) would overshoot
    if math.isfinite(vf[i, 0]):
        vf[i, 0] += k * (mx - vf[i, 0])
        vf[i, 1] += k * (my - vf[i, 1])
    else:
        vf[i, 0] = mx
        vf[i, 1] = my
    u_vf = mu_resultant(vf[i, 0], vf[i, 1])
    u_th = mu_resultant(theta[i, RLS_MUX], theta[i, RLS_MUY])
    if u_vf < u_th - delta or (vf[i, 2] != 0.0 and u_vf < u_th):
        theta[i, RLS_MUX] = vf[i, 0]
        theta[i, RLS_MUY] = vf[i, 1]
        vf[i, 2] = 1.0
        return 1
    vf[i, 2] = 0.0
    return 0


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
