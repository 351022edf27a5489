"""Identification: the ARX parameterisation, and the output-error fit recovering a known system."""

import numpy as np
import pytest

from mufric_ecu.offline.identify import arx_of, arx_sim, fit_corner


def test_arx_of_has_the_gain_and_is_stable():
    a1, a2, b0, b1, b2 = arx_of(8.0, 0.4, 1.7)
    assert (b0 + b1 + b2) / (1 + a1 + a2) == pytest.approx(1.7)  # DC gain
    assert np.all(np.abs(np.roots([1, a1, a2])) < 1)
    step = arx_sim(arx_of(8.0, 0.4, 1.0), np.r_[np.zeros(10), np.ones(2000)])
    assert step[-1] == pytest.approx(1.0, abs=1e-6) and step.max() > 1.1  # under-damped overshoot


@pytest.mark.parametrize("lateral", [False, True])
def test_output_error_fit_recovers_a_known_corner(lateral):
    rng = np.random.default_rng(4)
    n = 6000
    t = np.arange(n) / 1000.0
    az = 0.8 * np.sin(2 * np.pi * 1.3 * t) + 0.3 * np.sin(2 * np.pi * 7.0 * t) + rng.normal(0, 0.05, n)
    ax = np.where(t > 3.0, -6.0, 0.0) + rng.normal(0, 0.05, n)
    ay = 2.0 * np.sin(2 * np.pi * 0.4 * t) if lateral else np.zeros(n)
    truth = (9.0, 0.35, 1.0, -0.4, 0.7 if lateral else -0.3)
    y = arx_sim(arx_of(*truth[:3]), az + truth[3] * ax + truth[4] * ay) + rng.normal(0, 0.02, n)
    th, rms, inf = fit_corner(az, ax, ay, y, lateral, eta_y_fixed=-0.3)
    assert th[0] == pytest.approx(9.0, rel=0.1) and th[1] == pytest.approx(0.35, abs=0.08)
    assert th[2] == 1.0 and th[3] == pytest.approx(-0.4, abs=0.03)  # unity static gain, by construction
    assert th[4] == pytest.approx(truth[4], abs=0.05)  # fitted with lateral data, else the given value
    assert rms < 0.03
