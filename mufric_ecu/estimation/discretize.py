"""Discrete-time filter design at start-up (plain Python; the kernels only run the coefficients)."""

import math


def butter2_lowpass(fc_hz: float, fs_hz: float) -> tuple:
    """Second-order Butterworth low-pass (b0, b1, b2, a1, a2), bilinear transform with pre-warping.

    H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2); unity gain at DC.
    """
    if not 0 < fc_hz < fs_hz / 2:
        raise ValueError(f"cut-off {fc_hz} Hz must lie in (0, {fs_hz / 2}) Hz")
    k = math.tan(math.pi * fc_hz / fs_hz)
    q = 1.0 / math.sqrt(2.0)
    norm = 1.0 / (1.0 + k / q + k * k)
    b0 = k * k * norm
    return (b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm)


def arx2_from_second_order(fn_hz: float, zeta: float, fs_hz: float) -> tuple:
    """ARX (a1, a2, b0, b1, b2) of wn^2 / (s^2 + 2 zeta wn s + wn^2), bilinear with pre-warping at fn."""
    wn = 2.0 * math.pi * fn_hz
    c = wn / math.tan(wn / (2.0 * fs_hz))  # pre-warped bilinear constant
    a0 = c * c + 2.0 * zeta * wn * c + wn * wn
    b = wn * wn / a0
    return (2.0 * (wn * wn - c * c) / a0, (c * c - 2.0 * zeta * wn * c + wn * wn) / a0, b, 2.0 * b, b)


ARX_FS_HZ = 1000.0  # the rate of the vehicle files' ARX coefficients (12): the paper's 1 kHz, `identify`'s


def arx2_resample(coef, fs_from_hz: float, fs_to_hz: float) -> tuple:
    """The second-order ARX ``coef`` (a1, a2, b0, b1, b2), discrete at ``fs_from_hz``, for ``fs_to_hz``:
    its poles back to continuous time (s = fs ln z), as a natural frequency and damping, discretised
    again by arx2_from_second_order with the same static gain (the numerator's shape is that of
    arx2_from_second_order; the frequency is capped at 0.4 fs_to, as the other filters are). Coefficients
    for 1 kHz run at 100 Hz would be a filter ten times slower."""
    import cmath

    a1, a2, b0, b1, b2 = (float(c) for c in coef)
    gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
    disc = cmath.sqrt(a1 * a1 - 4.0 * a2)
    s1, s2 = (cmath.log((-a1 + disc) / 2.0) * fs_from_hz, cmath.log((-a1 - disc) / 2.0) * fs_from_hz)
    wn = math.sqrt(abs((s1 * s2).real))
    zeta = -(s1 + s2).real / (2.0 * wn)
    fn = min(wn / (2.0 * math.pi), 0.4 * fs_to_hz)
    a1n, a2n, b0n, b1n, b2n = arx2_from_second_order(fn, zeta, fs_to_hz)
    return (a1n, a2n, gain * b0n, gain * b1n, gain * b2n)
