"""Tire force models of the simulator: Pacejka Magic Formula with combined slip, and Dugoff.

Magic Formula: the MF 5.2 equations of Pacejka, *Tire and Vehicle Dynamics* (3rd ed.), Sec. 4.3.2
((4.E9)-(4.E30) pure slip, (4.E50)-(4.E67) combined slip), with turn slip and camber neglected and all
scaling factors 1 except the friction scaling lambda_mu, which scales the peak factors D_x, D_y but not
the slip stiffnesses (as a wet or icy road does). The combined force is capped at the friction ellipse of
the pure-slip peaks (``tire_forces`` says why). The coefficient set shipped for the BMW 320i is the one
of commonroad-vehicle-models (parameters_tire.yaml, ADAMS handbook values); like that package, the
cornering stiffness is simplified to K_y = p_ky1 F_z.

Dugoff (Song 2017 (1)-(4)): linear forces from the slip stiffnesses, saturated by
f(l) = l (2 - l) for l < 1, with l = mu F_z (1 + kappa) / (2 sqrt((C_x kappa)^2 + (C_a tan a)^2)).

Signs (ISO 8855, as the estimator): kappa = (R omega - v_x,w) / |v_x,w| (traction positive);
alpha = -atan(v_y,w / |v_x,w|), positive when it produces a leftward (positive) F_y.
"""

import math

import numpy as np

from ..jit import njit

TIRE_MF = 0
TIRE_DUGOFF = 1
TIRE_MODELS = {"magic_formula": TIRE_MF, "dugoff": TIRE_DUGOFF}

# Coefficient vector (names as in Pacejka / CommonRoad); order is the index.
TIRE_COEFFS = ("p_cx1", "p_dx1", "p_dx2", "p_ex1", "p_kx1", "p_hx1", "p_vx1",
               "r_bx1", "r_bx2", "r_cx1", "r_ex1", "r_hx1",
               "p_cy1", "p_dy1", "p_dy2", "p_ey1", "p_ky1",
               "r_by1", "r_by2", "r_by3", "r_cy1", "r_ey1", "r_hy1", "r_vy1", "r_vy4", "r_vy5", "r_vy6",
               "fz0")
(T_PCX1, T_PDX1, T_PDX2, T_PEX1, T_PKX1, T_PHX1, T_PVX1,
 T_RBX1, T_RBX2, T_RCX1, T_REX1, T_RHX1,
 T_PCY1, T_PDY1, T_PDY2, T_PEY1, T_PKY1,
 T_RBY1, T_RBY2, T_RBY3, T_RCY1, T_REY1, T_RHY1, T_RVY1, T_RVY4, T_RVY5, T_RVY6,
 T_FZ0) = range(len(TIRE_COEFFS))
N_TIRE = len(TIRE_COEFFS)

# commonroad-vehicle-models 3.0.2, parameters/parameters_tire.yaml (camber terms dropped: the plant has no
# camber). p_dx2, p_dy2 (load sensitivity of the peak) are 0 there; fz0 (nominal load) only matters with them.
# Their pure-slip shifts p_hx1 = 0.0012297 and p_vx1 = -8.8098e-06 are set to 0: the plant has no low-speed
# tire model, and a force at zero slip (78 N per tire from p_hx1) would push a parked car.
BMW_320I_TIRE = {
    "p_cx1": 1.6411, "p_dx1": 1.1739, "p_dx2": 0.0, "p_ex1": 0.46403, "p_kx1": 22.303, "p_hx1": 0.0,
    "p_vx1": 0.0, "r_bx1": 13.276, "r_bx2": -13.778, "r_cx1": 1.2568, "r_ex1": 0.65225,
    "r_hx1": 0.0050722, "p_cy1": 1.3507, "p_dy1": 1.0489, "p_dy2": 0.0, "p_ey1": -0.0074722, "p_ky1": -21.92,
    "r_by1": 7.1433, "r_by2": 9.1916, "r_by3": -0.027856, "r_cy1": 1.0719, "r_ey1": -0.27572,
    "r_hy1": 5.7448e-06, "r_vy1": -0.027825, "r_vy4": 12.12, "r_vy5": 1.9, "r_vy6": -10.704, "fz0": 4000.0,
}


def tire_vector(coeffs: dict) -> np.ndarray:
    return np.array([float(coeffs[k]) for k in TIRE_COEFFS], dtype=np.float64)


@njit
def mf_shape(B, C, E, x):
    """The Magic Formula's sine-arctangent shape, (4.E9)/(4.E19)."""
    bx = B * x
    return math.sin(C * math.atan(bx - E * (bx - math.atan(bx))))


@njit
def mf_weight(B, C, E, x, sh):
    """Combined-slip weighting G = cos(C atan(B x_s ...)) / cos(C atan(B S_h ...)), (4.E56)/(4.E64)."""
    xs = x + sh
    num = math.cos(C * math.atan(B * xs - E * (B * xs - math.atan(B * xs))))
    den = math.cos(C * math.atan(B * sh - E * (B * sh - math.atan(B * sh))))
    return num / den


@njit
def tire_peaks(fz, lam, tp):
    """(mu_peak_x, mu_peak_y): D_x / F_z and D_y / F_z of the friction-scaled curves, (4.E13)/(4.E23)."""
    dfz = (fz - tp[T_FZ0]) / tp[T_FZ0]
    return lam * (tp[T_PDX1] + tp[T_PDX2] * dfz), lam * (tp[T_PDY1] + tp[T_PDY2] * dfz)


@njit
def mf_forces(kappa, alpha, fz, lam, tp, lam_k=1.0):
    """(F_x, F_y, dF_x/dkappa) in N of one tire, MF 5.2 combined slip. ``lam`` is lambda_mu; ``lam_k``
    scales the slip stiffnesses K_x, K_y (1: a low-friction road keeps the tire's stiffness).

    The slope is the pure-slip one times the combined-slip weight (dG/dkappa neglected): the plant
    only uses it to integrate the wheel spin stably."""
    if fz <= 0.0:
        return 0.0, 0.0, 0.0
    mux, muy = tire_peaks(fz, lam, tp)
    # pure longitudinal (4.E9)-(4.E18)
    Dx = mux * fz
    Cx = tp[T_PCX1]
    Bx = lam_k * tp[T_PKX1] * fz / (Cx * Dx)
    Ex = tp[T_PEX1]
    bk = Bx * (kappa + tp[T_PHX1])
    phi = bk - Ex * (bk - math.atan(bk))
    fx0 = Dx * math.sin(Cx * math.atan(phi)) + fz * tp[T_PVX1]
    dfx0 = Dx * math.cos(Cx * math.atan(phi)) * Cx / (1.0 + phi * phi) * (Bx - Ex * (Bx - Bx / (1.0 + bk * bk)))
    # pure lateral (4.E19)-(4.E30); the MF's own slip-angle sign is opposite to ours (a_mf = -alpha)
    a_mf = -alpha
    Dy = muy * fz
    Cy = tp[T_PCY1]
    By = lam_k * tp[T_PKY1] * fz / (Cy * Dy)
    fy0 = Dy * mf_shape(By, Cy, tp[T_PEY1], a_mf)
    # combined slip (4.E50)-(4.E67); the MF's own slip ratio counts braking positive (s = -kappa)
    s = -kappa
    Bxa = tp[T_RBX1] * math.cos(math.atan(tp[T_RBX2] * s))
    gxa = mf_weight(Bxa, tp[T_RCX1], tp[T_REX1], a_mf, tp[T_RHX1])
    Byk = tp[T_RBY1] * math.cos(math.atan(tp[T_RBY2] * (a_mf - tp[T_RBY3])))
    gyk = mf_weight(Byk, tp[T_RCY1], tp[T_REY1], s, tp[T_RHY1])
    svyk = muy * fz * tp[T_RVY1] * math.cos(math.atan(tp[T_RVY4] * a_mf)) * math.sin(
        tp[T_RVY5] * math.atan(tp[T_RVY6] * s))
    return gxa * fx0, gyk * fy0 + svyk, gxa * dfx0


@njit
def dugoff_forces(kappa, alpha, fz, mu, c_kappa, c_alpha):
    """(F_x, F_y) in N of Dugoff's tire (Song 2017 (1)-(4)); c_kappa, c_alpha per unit load."""
    if fz <= 0.0:
        return 0.0, 0.0
    one_k = max(1.0 + kappa, 1e-3)  # kappa -> -1 at lock: the forces stay finite (l -> 0 cancels)
    fx_lin = c_kappa * fz * kappa
    fy_lin = c_alpha * fz * math.tan(alpha)
    den = 2.0 * math.sqrt(fx_lin * fx_lin + fy_lin * fy_lin)
    if den <= 0.0:
        return 0.0, 0.0
    lam = mu * fz * one_k / den
    f = (2.0 - lam) * lam if lam < 1.0 else 1.0
    return fx_lin / one_k * f, fy_lin / one_k * f


@njit
def tire_forces(model, kappa, alpha, fz, mu_road, tp, similarity=False):
    """(F_x, F_y, dF_x/dkappa, mu_peak_x, mu_peak_y) of one tire on a road of peak friction ``mu_road``.

    ``mu_road`` is the peak longitudinal friction at the nominal load: the MF's lambda_mu is
    mu_road / p_dx1, so the truth label mu_peak_x equals mu_road when p_dx2 = 0. The two conventions of
    friction scaling in MF tires: ``similarity`` False scales the peak factors only (the slip stiffnesses are
    kept: the peak moves to smaller slip on a slippery road, Pacejka's lambda_mu); True scales the slip
    stiffnesses too (the curve shrinks by lambda_mu at the same slip: the similarity method). Dugoff's tire is
    isotropic (mu_peak_x = mu_peak_y = mu_road) with the MF's low-slip stiffnesses.
    """
    if model == TIRE_DUGOFF:
        fx, fy = dugoff_forces(kappa, alpha, fz, mu_road, tp[T_PKX1], abs(tp[T_PKY1]))
        fx2, _ = dugoff_forces(kappa + 1e-4, alpha, fz, mu_road, tp[T_PKX1], abs(tp[T_PKY1]))
        return fx, fy, (fx2 - fx) * 1e4, mu_road, mu_road
    lam = mu_road / tp[T_PDX1]
    fx, fy, dfx = mf_forces(kappa, alpha, fz, lam, tp, lam if similarity else 1.0)
    mx, my = tire_peaks(fz, lam, tp)
    # MF 5.2's combined-slip weights with the shipped coefficients let |F| exceed the pure-slip peaks by up
    # to 13.5 % (kappa = -0.08, alpha = 2.75 deg, on a slip grid): the force is capped at the friction
    # ellipse of the peaks, so that mu_peak_x / mu_peak_y are the tire's actual limits.
    e = (fx / (mx * fz)) ** 2 + (fy / (my * fz)) ** 2
    if e > 1.0:
        k = 1.0 / math.sqrt(e)
        return fx * k, fy * k, dfx * k, mx, my
    return fx, fy, dfx, mx, my
