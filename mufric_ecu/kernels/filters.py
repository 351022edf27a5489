"""Signal conditioning: second-order sections and differentiation on the samples' own times."""

import math

from ..jit import njit

# z columns of biquad_step
BQ_S1, BQ_S2, BQ_Y = 0, 1, 2


@njit
def biquad_step(coef, z, x, out):
    """One sample of a second-order section per channel (direct form II transposed).

    coef (n, 5): b0, b1, b2, a1, a2 with H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2);
    z (n, 3): two states and the last output (NaN until the channel's first finite sample, which
    initialises it at steady state, so a held 9.81 does not ring from zero). A non-finite input
    holds the last output and leaves the state untouched.
    """
    for i in range(x.shape[0]):
        xi = x[i]
        if not math.isfinite(xi):
            out[i] = z[i, BQ_Y]
            continue
        b0 = coef[i, 0]
        if math.isnan(z[i, BQ_Y]):
            # steady state of a unity-DC-gain section at input xi
            z[i, BQ_S1] = xi * (1.0 - b0)
            z[i, BQ_S2] = xi * (coef[i, 2] - coef[i, 4])
        y = b0 * xi + z[i, BQ_S1]
        z[i, BQ_S1] = coef[i, 1] * xi - coef[i, 3] * y + z[i, BQ_S2]
        z[i, BQ_S2] = coef[i, 2] * xi - coef[i, 4] * y
        z[i, BQ_Y] = y
        out[i] = y


@njit
def sample_diff(x, x_t_ns, last_x, last_t_ns, d, dt_min_s, dt_max_s):
    """Derivative of held, irregularly sampled signals, on the samples' own times.

    A channel's derivative changes only when a new sample arrives (its time ``x_t_ns``
    differs from the last one): d = (x - x_prev) / (t - t_prev). Between samples it is
    held, so a 100 Hz input held at 1 kHz gives no spikes. Samples closer than ``dt_min_s``
    to the last one used (frames bunched by bus or scheduler jitter) wait for a later one, so that
    noise is never divided by a tiny interval. A gap over ``dt_max_s``, a time going backwards or a
    non-finite value restarts the channel (d = 0).
    """
    for i in range(x.shape[0]):
        t = x_t_ns[i]
        if t == last_t_ns[i]:
            continue
        xi = x[i]
        if not math.isfinite(xi):
            d[i] = 0.0
            last_t_ns[i] = t
            last_x[i] = math.nan
            continue
        dt = (t - last_t_ns[i]) * 1e-9
        if math.isfinite(last_x[i]) and 0.0 < dt < dt_min_s:
            continue  # too close: keep the older sample as the anchor
        if math.isfinite(last_x[i]) and 0.0 < dt <= dt_max_s:
            d[i] = (xi - last_x[i]) / dt
        else:
            d[i] = 0.0
        last_x[i] = xi
        last_t_ns[i] = t
