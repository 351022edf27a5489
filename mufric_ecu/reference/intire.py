"""Readable NumPy reference of kernels/intire.py (Hong et al.'s in-tire accelerometer method): the test
oracle of the njit kernel, written with array operations and a list of stored revolutions."""

import math

import numpy as np

from ..kernels.intire import (
    IO_A,
    IO_CATEGORY,
    IO_FY,
    IO_MU,
    IO_MZ,
    IO_N_PATCH,
    IO_STATUS,
    IO_TRAIL,
    IO_X,
    IT_BAD_INPUT,
    IT_BAD_PATCH,
    IT_NOT_OBSERVABLE,
    IT_OK,
    MAXP,
    MODE_PAPER,
    N_IO,
    SNR_MIN,
)
from ..kernels.intire import trail_ratio_invert as _trail_njit

H = 3  # the jerk's half span in samples


def trail_ratio_invert(tr):
    """x with (1 - x)^3 / (3 (1 - x + x^2 / 3)) = tr, by the same bisection (exact to 2^-60)."""
    return _trail_njit(tr)


def _cumtrapz(f, dt):
    """Running trapezoid integral starting at 0 (same length as f)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * dt)])


class IntireReference:
    def __init__(self, n_fit):
        self.n_fit = n_fit
        self.revs = []  # newest last: (y, g, (y'_T, y_T, a))

    def step(self, a_r, a_y, fs, fz, r0, c_bend, eta, mode, u_min, x_min):
        out = np.full(N_IO, np.nan)
        out[IO_STATUS] = IT_BAD_INPUT
        n = len(a_r)
        if n < 16 or not (fs > 0 and fz > 0 and r0 > 0 and c_bend > 0):
            return IT_BAD_INPUT, out
        if not (np.all(np.isfinite(a_r)) and np.all(np.isfinite(a_y))):
            return IT_BAD_INPUT, out
        jerk = a_r[2 * H:] - a_r[:-2 * H]  # jerk[i - H] belongs to sample i
        out[IO_STATUS] = IT_BAD_PATCH
        i_l = int(np.argmax(jerk)) + H if jerk.max() > 0 else -1
        rest = jerk[i_l + 1 - H:] if i_l >= 0 else np.zeros(0)
        i_t = int(np.argmin(rest)) + i_l + 1 if rest.size and rest.min() < 0 else -1
        m = i_t - i_l
        mean_jerk = np.mean(np.abs(jerk))
        if (i_l < 0 or i_t < 0 or m < 8 or m + 1 > MAXP or m > n // 4 or jerk.max() < 5 * mean_jerk
                or -rest.min() < 5 * mean_jerk):
            return IT_BAD_PATCH, out
        phi = math.pi * m / n
        a = r0 * math.sin(phi)
        dt = 1.0 / fs
        vbar = 2 * a / (m * dt)
        out[IO_A], out[IO_N_PATCH] = a, m
        seg = a_y[i_l:i_t + 1]
        ic = i_l + m // 2
        # Table 2 on the profile turned to the negative side (rectangle rule for the sign, as the kernel)
        vel = np.cumsum(0.5 * (seg[1:] + seg[:-1]) * dt)
        sgn = -1.0 if np.sum(vel * dt) > 0 else 1.0
        i2 = (i_l + ic) // 2
        acc1, acc2, acc3 = sgn * a_y[i_l], sgn * a_y[i2], sgn * a_y[ic]
        cat1 = acc1 > acc2 > acc3 and np.mean(sgn * a_y[i2:ic + 1]) > 0
        out[IO_CATEGORY] = 1 if cat1 else 2
        prof = seg - (a_y[ic] if cat1 else 0.0)
        y = _cumtrapz(_cumtrapz(prof, dt), dt)
        sx = np.arange(m + 1) * vbar * dt
        g = (math.sin(phi) ** 2 if cat1 else 1.0) * sx ** 2
        free = seg - np.mean(a_y)
        v1 = _cumtrapz(free, dt)
        y1 = _cumtrapz(v1, dt)
        self.revs.append([y, g, (v1[-1] / vbar, y1[-1], a, float(y @ g / (g @ g)))])
        self.revs = self.revs[-self.n_fit:]
        ys = np.concatenate([r[0] for r in self.revs])
        gs = np.concatenate([r[1] for r in self.revs])
        alpha = float(ys @ gs / (gs @ gs))
        self.revs[-1][0] = alpha * g  # (15)
        yp = np.mean([r[2][0] for r in self.revs])
        mom = np.mean([r[2][1] - r[2][2] * r[2][0] for r in self.revs])
        if mode == MODE_PAPER:
            fy = -2 * alpha * c_bend
            mz = -eta * a * fy
        else:
            fy = -c_bend * yp / (2 * a)
            mz = -c_bend * mom / (2 * a)
        out[IO_FY], out[IO_MZ] = fy, mz
        u = abs(fy) / fz
        f = np.array([r[2][3] if mode == MODE_PAPER else r[2][0] / (2 * r[2][2]) for r in self.revs])
        distinct = len(f) >= 3 and abs(f.mean()) > SNR_MIN * np.std(f, ddof=1) / math.sqrt(len(f))
        if not u >= u_min or not distinct:
            out[IO_STATUS] = IT_NOT_OBSERVABLE
            return IT_NOT_OBSERVABLE, out
        tr = -mz / (fy * a)
        x = trail_ratio_invert(tr)
        out[IO_TRAIL], out[IO_X] = tr, x
        if x <= 0 or (mode != MODE_PAPER and not x >= x_min):
            out[IO_STATUS] = IT_NOT_OBSERVABLE
            return IT_NOT_OBSERVABLE, out
        out[IO_MU] = u / (3 * x * (1 - x + x * x / 3))
        out[IO_STATUS] = IT_OK
        return IT_OK, out
