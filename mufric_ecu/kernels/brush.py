"""The brush tire model with a parabolic pressure distribution (Pacejka, *Tyre and Vehicle Dynamics*,
3rd ed., Sec. 3.2): forces, aligning moment and the inversion that gives friction from utilisation.

Symbols: l = C sigma / F_z is the linear-model utilisation (the force per unit load the tire would
make without sliding), s = l / (3 mu) the share of the sliding slip reached (0 linear, 1 full sliding).
Per unit load, F / F_z = mu (1 - (1 - s)^3) = l (1 - s + s^2 / 3) for s < 1, mu beyond.
"""

import math

from ..jit import njit


@njit
def brush_invert(u, lin):
    """(s, mu) from the utilised friction ``u`` = |F| / F_z and the linear-model utilisation ``lin``.

    rho = u / lin = 1 - s + s^2 / 3 on [1/3, 1] gives s = (3 - sqrt(12 rho - 3)) / 2 and mu = lin / (3 s);
    rho <= 1/3 is full sliding (mu = u, s = 1); rho >= 1 the linear range, where mu is not observable
    (returns (0, NaN)). Non-finite or non-positive inputs return (0, NaN).
    """
    if not (math.isfinite(u) and math.isfinite(lin)) or not (lin > 0.0) or u < 0.0:
        return 0.0, math.nan
    rho = u / lin
    if rho >= 1.0:
        return 0.0, math.nan
    if rho <= 1.0 / 3.0:
        return 1.0, u
    s = 0.5 * (3.0 - math.sqrt(12.0 * rho - 3.0))
    return s, lin / (3.0 * s)


@njit
def brush_lateral(mu, fz, c_py_a2, a, tan_alpha):
    """(F_y, M_z) of the pure-side-slip brush model, parabolic pressure, theta = 2 c_py a^2 / (3 mu F_z),
    sigma = tan(alpha): for |theta sigma| < 1 F_y = 3 mu F_z theta sigma (1 - |theta sigma| + (theta sigma)^2 / 3),
    M_z = -mu F_z a theta sigma (1 - 3 |theta sigma| + 3 (theta sigma)^2 - |theta sigma|^3); beyond the sliding slip
    angle |F_y| = mu F_z and M_z = 0. ``c_py_a2`` is c_py a^2 (N per unit slip)."""
    if not (mu > 0.0 and fz > 0.0):
        return 0.0, 0.0
    ts = 2.0 * c_py_a2 / (3.0 * mu * fz) * tan_alpha
    x = abs(ts)
    if x >= 1.0:
        return math.copysign(mu * fz, ts), 0.0
    fy = 3.0 * mu * fz * ts * (1.0 - x + ts * ts / 3.0)
    mz = -mu * fz * a * ts * (1.0 - 3.0 * x + 3.0 * ts * ts - x * x * x)
    return fy, mz


@njit
def brush_mu_from_share(u, x):
    """mu from the utilised friction ``u`` = |F_y| / F_z and x = |theta sigma| (the share of the sliding slip
    angle reached, as the in-tire source's trail ratio gives it): |F_y| / (mu F_z) = 3 x (1 - x + x^2 / 3)
    for x < 1, 1 beyond (brush_lateral). NaN where x <= 0 (linear range) or the inputs are not finite."""
    if not (math.isfinite(u) and math.isfinite(x)) or not (x > 0.0) or u < 0.0:
        return math.nan
    if x >= 1.0:
        return u
    return u / (3.0 * x * (1.0 - x + x * x / 3.0))
