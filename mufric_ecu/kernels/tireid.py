"""Online identification of the axles' longitudinal slip stiffness (issue 18, item 1).

In gentle straight driving the tires are linear and friction does not enter: the sum of the four wheels'
longitudinal forces (the 6-DoF method's, (9)/(14): the body's, however it is shared) is
    sum_i F_x,i / F_z,tot = theta_F phi_F + theta_R phi_R + theta_0 + theta_v (v_x / v_ref)^2,
    phi_A = C_nom sum_{i in A} F_z,i kappa_i / F_z,tot,
theta_A the axle's stiffness relative to its nominal C_nom (c_kappa, at the rear times c_kappa_rear_ratio), theta_0
what rolling resistance and a common slip offset add, theta_v the aerodynamic drag (the 6-DoF force is the net one:
without that term a faster drive read the stiffness lower, 0.86 against 1.01 between 110-140 and 60-100 km/h in a cold
review). The axle sum needs no force distribution: a driven axle's slip against a rolling one separates the two in
traction, braking adds both.

``tireid_update`` is one Kalman step of that regression (the stiffness terms a random walk of variance ``q`` per
update, ``lam`` < 1 forgets for the short-memory copy that detects a tire change); ``tireid_cap`` bounds a covariance
that forgetting without excitation would wind up.
"""

import math

from ..jit import njit


@njit
def tireid_update(th, P, f, y, r, lam, q, n_q, w):
    """One measurement y = th . f + e, var(e) = r, into ``th`` (n) and ``P`` (n x n, flat row-major) in place; the
    first ``n_q`` parameters walk with variance ``q`` per update; ``w`` (n) is workspace. Returns the innovation
    over its standard deviation; NaN (nothing changed) on a non-finite input or r <= 0."""
    n = th.shape[0]
    if not (math.isfinite(y) and r > 0.0):
        return math.nan
    for a in range(n):
        if not math.isfinite(f[a]):
            return math.nan
    s = r
    e = y
    for a in range(n):
        pa = 0.0
        for b in range(n):
            pa += P[a * n + b] * f[b]
        w[a] = pa
        s += f[a] * pa
        e -= th[a] * f[a]
    for a in range(n):
        th[a] += w[a] / s * e
    # P - k (P f)^T with k = P f / s, symmetrised (rounding would otherwise let it drift off symmetry over hours)
    for a in range(n):
        for b in range(a, n):
            v = (P[a * n + b] - w[a] * w[b] / s) / lam
            if a == b and a < n_q:
                v += q
            P[a * n + b] = v
            P[b * n + a] = v
    return e / math.sqrt(s)


@njit
def tireid_cap(P, n, v0, n0, v2):
    """Scale the rows and columns of ``P`` (n x n) whose variance exceeds its ceiling (``v0`` for the first ``n0``
    parameters, ``v2`` for the rest) down to it: D P D with a diagonal D keeps it positive semi-definite."""
    for a in range(n):
        cap = v0 if a < n0 else v2
        if P[a * n + a] > cap:
            d = math.sqrt(cap / P[a * n + a])
            for b in range(n):
                P[a * n + b] *= d
                P[b * n + a] *= d


@njit
def tireid_changed(th, P, n, th_s, P_s, a, sd_fast, k_sd, rel):
    """True where axle ``a``'s short-memory estimate has seen enough (its standard deviation below ``sd_fast``) and
    stands apart from the long-memory one by more than ``k_sd`` of their combined standard deviation and more than
    ``rel`` of the long-memory value: the tire is not the one learned."""
    v = P[a * n + a]
    vs = P_s[a * n + a]
    if not (vs >= 0.0 and v >= 0.0 and math.sqrt(vs) < sd_fast):
        return False
    d = abs(th_s[a] - th[a])
    return d > k_sd * math.sqrt(v + vs) and d > rel * abs(th[a])
