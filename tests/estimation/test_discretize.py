"""Start-up filter design: the ARX of the vehicle files (discrete at 1 kHz) resampled for the cycle rate."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from mufric_ecu.estimation.discretize import arx2_from_second_order, arx2_resample


def _step(coef, n):
    a1, a2, b0, b1, b2 = coef
    return lfilter([b0, b1, b2], [1.0, a1, a2], np.ones(n))


@pytest.mark.parametrize("fn,zeta,gain", [(3.5, 0.14, 1.0), (12.0, 0.5, 1.0), (8.0, 1.6, 0.7)])
def test_resampled_arx_has_the_same_dynamics_at_100_hz(fn, zeta, gain):
    c1k = tuple(gain * v if k >= 2 else v for k, v in enumerate(arx2_from_second_order(fn, zeta, 1000.0)))
    c100 = arx2_resample(c1k, 1000.0, 100.0)
    ref = tuple(gain * v if k >= 2 else v for k, v in enumerate(arx2_from_second_order(fn, zeta, 100.0)))
    np.testing.assert_allclose(c100, ref, rtol=0.02, atol=1e-4)
    # step responses over 2 s against the 1 kHz one (every 10th sample): the resampled filter is as close
    # as a 100 Hz design can be; used as it is, the 1 kHz filter at 100 Hz is ten times slower
    s1k, s100 = _step(c1k, 2000), _step(c100, 200)
    assert s100[-1] == pytest.approx(gain, rel=1e-2)  # static gain kept (zeta 0.14 still rings 0.1 % at 2 s)
    err = np.max(np.abs(s1k[9::10] - s100))
    assert np.max(np.abs(s1k[9::10] - _step(c1k, 200))) > 3 * err


def test_resampling_to_the_same_rate_keeps_the_filter_and_caps_the_frequency():
    c = arx2_from_second_order(12.0, 0.5, 1000.0)
    np.testing.assert_allclose(arx2_resample(c, 1000.0, 1000.0), c, rtol=1e-3, atol=1e-9)
    a1, a2, *_ = arx2_resample(arx2_from_second_order(60.0, 0.5, 1000.0), 1000.0, 100.0)  # 60 Hz at 100 Hz
    poles = np.roots([1.0, a1, a2])
    assert np.all(np.abs(poles) < 1)
    wn = abs(np.log(poles[0]) * 100.0)
    assert wn / (2 * math.pi) == pytest.approx(40.0, rel=0.05)  # capped at 0.4 x 100 Hz
