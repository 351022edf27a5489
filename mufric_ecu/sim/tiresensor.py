"""In-tire accelerometer signals (Hong et al.) from a tire model richer than the estimator's.

The estimator (kernels/intire.py) assumes a parabolic deflection with a bending stiffness and the
rigid-carcass brush model. This model, per revolution of one wheel:

- a brush tread (stiffness ``c_py`` per unit length and slip) on a flexible carcass: a string under
  tension ``S`` on an elastic foundation ``k`` (Pacejka, *Tyre and Vehicle Dynamics*, Sec. 3.3), solved
  with the parabolic pressure p(x) = 3 F_z / (4 a) (1 - x^2 / a^2) by fixed-point iteration: in
  adhesion the tread force per length is c_py times the tread deflection (a - x) tan(alpha) + v(a) - v(x),
  where v is the carcass deflection; it saturates at mu p(x). v = q convolved with the string's Green's
  function exp(-|d| / lambda) / (2 sqrt(S k)), lambda = sqrt(S / k): non-zero outside the patch too;
- the radial acceleration of Hong (1)-(2) with the loaded radius from F_z (vertical stiffness
  ``kz``), smoothed over ``edge_m`` of circumference (a real carcass has no sharp corners);
- the lateral acceleration v'' V^2 of the inner liner moving at V through the deflection, plus the
  compressive deflection component of Hong Fig. 8 (an even bump in the patch, sign set per tire),
  the orientation error outside the patch (the sensor axis tilted by the carcass slope v' picks up
  the radial acceleration, Hong Sec. 2.2), a random per-revolution shift (Hong Fig. 9) and white noise.

All parameters differ from the estimator's nominal ones (kernels/intire.py takes its own).
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TireSensorModel:
    r0_m: float = 0.3443  # unloaded radius at the sensor (inner liner of a 225/45 R17 tread ~ 0.012 m below)
    kz_npm: float = 2.3e5  # vertical stiffness
    patch_ratio: float = 0.7  # contact half length / geometric chord half length
    c_py: float = 7.0e6  # tread lateral stiffness, N/m^2 (C_alpha = 2 c_py a^2 ~ 63 kN/rad at 4 kN)
    tension_n: float = 2.4e4  # carcass string tension S
    foundation_npm2: float = 9.0e5  # carcass lateral foundation stiffness k
    comp_defl_m: float = 1.5e-4  # compressive lateral deflection at the patch centre at 4 kN
    edge_m: float = 0.006  # circumferential smoothing of the radial edges
    shift_std_mps2: float = 8.0  # per-revolution random lateral shift (Hong Fig. 9)
    noise_std_mps2: float = 4.0  # white noise per sample, both axes
    fs_hz: float = 14000.0  # sample rate of dbc/mufric_tire.dbc (14 kHz: 50 samples in a 0.13 m patch at 130 km/h)


def patch_half_length(m: TireSensorModel, fz: float) -> float:
    defl = max(fz, 0.0) / m.kz_npm
    return m.patch_ratio * math.sqrt(max(2.0 * m.r0_m * defl - defl * defl, 0.0))


def tread_forces(m: TireSensorModel, fz: float, tan_alpha: float, mu: float, n: int = 120, iters: int = 200):
    """(x, q, v_patch, Fy, Mz): tread force per length q(x) on the patch grid x (leading edge x = +a),
    the carcass deflection v there, and the resultants; string-carcass brush model."""
    a = patch_half_length(m, fz)
    x = np.linspace(a, -a, n)
    dx = 2.0 * a / (n - 1)
    w = np.full(n, dx)
    w[0] = w[-1] = dx / 2
    p = 3.0 * fz / (4.0 * a) * np.clip(1.0 - (x / a) ** 2, 0.0, None)
    lam = math.sqrt(m.tension_n / m.foundation_npm2)
    G = np.exp(-np.abs(x[:, None] - x[None, :]) / lam) / (2.0 * math.sqrt(m.tension_n * m.foundation_npm2))
    v = np.zeros(n)
    q = np.zeros(n)
    for _ in range(iters):
        e = (a - x) * tan_alpha + v[0] - v
        q_new = np.clip(m.c_py * e, -mu * p, mu * p)
        v_new = G @ (q_new * w)
        if np.max(np.abs(v_new - v)) < 1e-10:
            v, q = v_new, q_new
            break
        v = 0.5 * v + 0.5 * v_new  # under-relaxed: the carcass and tread solve each other
        q = q_new
    fy = float(np.sum(q * w))
    mz = float(np.sum(q * x * w))
    return x, q, v, fy, mz


def revolution(m: TireSensorModel, fz: float, alpha_rad: float, mu: float, v_mps: float, rng,
               comp_sign: float = 1.0) -> tuple[np.ndarray, np.ndarray, dict]:
    """(a_r, a_y, info) of one revolution sampled at fs, starting half a revolution before the patch centre.
    ``info``: fy_n, mz_nm, a_m, n_patch (samples in the patch)."""
    r0 = m.r0_m
    omega = max(v_mps, 0.5) / r0
    n = round(2.0 * math.pi / omega * m.fs_hz)
    a = patch_half_length(m, fz)
    xg, q, _, fy, mz = tread_forces(m, fz, math.tan(alpha_rad), mu)
    # fine circumferential grid (4x the sample rate), position s from the patch centre
    over = 4
    nf = n * over
    s = (np.arange(nf) / nf - 0.5) * 2.0 * math.pi * r0
    ds = 2.0 * math.pi * r0 / nf
    # carcass deflection everywhere: the patch force through the string's Green's function
    lam = math.sqrt(m.tension_n / m.foundation_npm2)
    wq = np.gradient(-xg) * q  # force per grid cell (x runs from +a to -a)
    v = (np.exp(-np.abs(s[:, None] - (-xg)[None, :]) / lam) @ wq) / (2.0 * math.sqrt(m.tension_n * m.foundation_npm2))
    inside = np.abs(s) < a
    v = v + comp_sign * m.comp_defl_m * (fz / 4000.0) * np.where(inside, (1.0 - (s / a) ** 2) ** 2, 0.0)
    vpp = np.gradient(np.gradient(v, ds), ds)
    vp = np.gradient(v, ds)
    a_lat = vpp * v_mps ** 2
    # radial acceleration, Hong (1)-(2): theta measured so that the patch centre is at pi
    rl = r0 - fz / m.kz_npm
    th = math.pi + s / r0
    phi_l = math.asin(min(a / r0, 0.99))
    in_geo = np.abs(th - math.pi) < phi_l
    a_rad = np.where(in_geo, -2.0 * rl * omega ** 2 / np.cos(th) * np.tan(th) ** 2, -r0 * omega ** 2)
    k = max(int(m.edge_m / ds), 1)
    ker = np.exp(-0.5 * (np.arange(-3 * k, 3 * k + 1) / k) ** 2)
    ker /= ker.sum()
    a_rad = np.convolve(np.concatenate([a_rad[-3 * k:], a_rad, a_rad[:3 * k]]), ker, "valid")
    a_lat_meas = a_lat + vp * a_rad  # sensor axis tilted by the carcass slope
    a_r = a_rad[::over] + rng.normal(0.0, m.noise_std_mps2, n)
    a_y = a_lat_meas[::over] + rng.normal(0.0, m.shift_std_mps2) + rng.normal(0.0, m.noise_std_mps2, n)
    n_patch = int(np.count_nonzero(inside[::over]))
    return a_r, a_y, {"fy_n": fy, "mz_nm": mz, "a_m": a, "n_patch": n_patch}


def blocks(revs, n_s: int = 14, seq0: int = 0):
    """Split revolutions [(a_r, a_y), ...] into the modules' blocks (seq, rev_start, a_r[n_s], a_y[n_s]), as
    dbc/mufric_tire.dbc carries them. The module cuts revolutions on block boundaries: each revolution is
    trimmed to whole blocks (the samples past the last whole block, under 1 ms, are dropped)."""
    out = []
    seq = seq0
    for a_r, a_y in revs:
        nb = len(a_r) // n_s
        for b in range(nb):
            out.append((seq % 65536, b == 0, a_r[b * n_s:(b + 1) * n_s], a_y[b * n_s:(b + 1) * n_s]))
            seq += 1
    return out
