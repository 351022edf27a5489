"""Song et al. (2017) BP network inference: 12-10-10-1, tansig hidden layers, purelin output,
MATLAB ``mapminmax`` normalisation of inputs and output to [-1, 1].

The weights live in one flat float64 array (``nn``) in this order: W1 (h1 x n), b1, W2
(h2 x h1), b2, W3 (1 x h2), b3, x_min (n), x_max (n), y_min, y_max (see mlp_size).
"""

import math

from ..jit import njit


def mlp_size(n_in: int, h1: int, h2: int) -> int:
    return h1 * n_in + h1 + h2 * h1 + h2 + h2 + 1 + 2 * n_in + 2


def mlp_unpack(flat, n_in: int, h1: int, h2: int) -> tuple:
    """(W1, b1, W2, b2, W3, b3) as views of the flat layout's leading weights (training and tools; the
    normalisation ranges follow them)."""
    i = 0
    w1 = flat[i:i + h1 * n_in].reshape(h1, n_in)
    i += h1 * n_in
    b1 = flat[i:i + h1]
    i += h1
    w2 = flat[i:i + h2 * h1].reshape(h2, h1)
    i += h2 * h1
    b2 = flat[i:i + h2]
    i += h2
    w3 = flat[i:i + h2].reshape(1, h2)
    i += h2
    return w1, b1, w2, b2, w3, flat[i:i + 1]


@njit
def mlp_forward(nn, n_in, h1, h2, x, x_margin, scratch):
    """Network output for input ``x`` (n_in,), de-normalised; ``scratch`` holds n_in + h1 + h2 floats.

    Returns NaN for a non-finite input and for one outside the training range widened by
    ``x_margin`` (normalised |x| > 1 + x_margin): a network extrapolates without saying so.
    """
    o_w1 = 0
    o_b1 = o_w1 + h1 * n_in
    o_w2 = o_b1 + h1
    o_b2 = o_w2 + h2 * h1
    o_w3 = o_b2 + h2
    o_b3 = o_w3 + h2
    o_xmin = o_b3 + 1
    o_xmax = o_xmin + n_in
    o_ymin = o_xmax + n_in
    for j in range(n_in):
        if not math.isfinite(x[j]):
            return math.nan
        lo = nn[o_xmin + j]
        span = nn[o_xmax + j] - lo
        xn = 0.0
        if span > 0.0:
            xn = 2.0 * (x[j] - lo) / span - 1.0
        if abs(xn) > 1.0 + x_margin:
            return math.nan
        scratch[j] = xn
    for k in range(h1):
        s = nn[o_b1 + k]
        for j in range(n_in):
            s += nn[o_w1 + k * n_in + j] * scratch[j]
        scratch[n_in + k] = math.tanh(s)
    for k in range(h2):
        s = nn[o_b2 + k]
        for j in range(h1):
            s += nn[o_w2 + k * h1 + j] * scratch[n_in + j]
        scratch[n_in + h1 + k] = math.tanh(s)
    s = nn[o_b3]
    for j in range(h2):
        s += nn[o_w3 + j] * scratch[n_in + h1 + j]
    y_min = nn[o_ymin]
    y_max = nn[o_ymin + 1]
    return (s + 1.0) * 0.5 * (y_max - y_min) + y_min
