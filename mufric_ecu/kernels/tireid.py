"""Online identification of the axles' longitudinal slip stiffness (issue 18, item 1).

In gentle straight driving the tires are linear and friction does not enter: the sum of the four wheels'
longitudinal forces (the 6-DoF method's, (9)/(14): the body's, however it is shared) is
    sum_i F_x,i / F_z,tot = theta_F phi_F + theta_R phi_R + theta_0,
    phi_A = C_nom sum_{i in A} F_z,i kappa_i / F_z,tot,
theta_A the axle's stiffness relative to the nominal C_nom (c_kappa) and theta_0 what rolling resistance, drag and a
common slip offset (the velocity reference's, a rolling-radius error) add. The axle sum needs no force
distribution: a driven axle's slip against a rolling one separates the two in traction, braking adds both.

``tireid_update`` is one Kalman step of that regression (theta a random walk of variance ``q`` per update on the
stiffness terms, ``lam`` < 1 forgets for the short-memory copy that detects a tire change); ``tireid_cap``
bounds a covariance that forgetting without excitation would wind up.
"""

import math

from ..jit import njit

N_TH = 3  # theta_F, theta_R, theta_0
N_PP = 9  # their covariance, row-major


@njit
def tireid_update(th, P, f0, f1, f2, y, r, lam, q):
    """One measurement y = th . (f0, f1, f2) + e, var(e) = r, into ``th`` (3) and ``P`` (3 x 3, flat) in place.
    Returns the innovation over its standard deviation; NaN (nothing changed) on a non-finite input or r <= 0."""
    if not (math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2) and math.isfinite(y) and r > 0.0):
        return math.nan
    pf0 = P[0] * f0 + P[1] * f1 + P[2] * f2
    pf1 = P[3] * f0 + P[4] * f1 + P[5] * f2
    pf2 = P[6] * f0 + P[7] * f1 + P[8] * f2
    s = f0 * pf0 + f1 * pf1 + f2 * pf2 + r
    e = y - (th[0] * f0 + th[1] * f1 + th[2] * f2)
    k0, k1, k2 = pf0 / s, pf1 / s, pf2 / s
    th[0] += k0 * e
    th[1] += k1 * e
    th[2] += k2 * e
    # P - k (P f)^T, symmetrised (rounding would otherwise let it drift off symmetry over hours)
    a00 = (P[0] - k0 * pf0) / lam + q
    a11 = (P[4] - k1 * pf1) / lam + q
    a22 = (P[8] - k2 * pf2) / lam
    a01 = 0.5 * ((P[1] - k0 * pf1) + (P[3] - k1 * pf0)) / lam
    a02 = 0.5 * ((P[2] - k0 * pf2) + (P[6] - k2 * pf0)) / lam
    a12 = 0.5 * ((P[5] - k1 * pf2) + (P[7] - k2 * pf1)) / lam
    P[0], P[4], P[8] = a00, a11, a22
    P[1] = P[3] = a01
    P[2] = P[6] = a02
    P[5] = P[7] = a12
    return e / math.sqrt(s)


@njit
def tireid_cap(P, v0, v2):
    """Scale the rows and columns of ``P`` whose variance exceeds its ceiling (``v0`` for the stiffness terms,
    ``v2`` for theta_0) down to it: D P D with a diagonal D keeps it positive semi-definite."""
    d0 = math.sqrt(v0 / P[0]) if P[0] > v0 else 1.0
    d1 = math.sqrt(v0 / P[4]) if P[4] > v0 else 1.0
    d2 = math.sqrt(v2 / P[8]) if P[8] > v2 else 1.0
    if d0 == 1.0 and d1 == 1.0 and d2 == 1.0:
        return
    P[0] *= d0 * d0
    P[4] *= d1 * d1
    P[8] *= d2 * d2
    P[1] *= d0 * d1
    P[3] = P[1]
    P[2] *= d0 * d2
    P[6] = P[2]
    P[5] *= d1 * d2
    P[7] = P[5]


@njit
def tireid_changed(th, P, th_s, P_s, a, sd_fast, k_sd, rel):
    """True where axle ``a``'s short-memory estimate has seen enough (its standard deviation below ``sd_fast``) and
    stands apart from the long-memory one by more than ``k_sd`` of their combined standard deviation and more than
    ``rel`` of the long-memory value: the tire is not the one learned."""
    v = P[4 * a]
    vs = P_s[4 * a]
    if not (vs >= 0.0 and v >= 0.0 and math.sqrt(vs) < sd_fast):
        return False
    d = abs(th_s[a] - th[a])
    return d > k_sd * math.sqrt(v + vs) and d > rel * abs(th[a])
