"""Brush model (Pacejka, parabolic pressure): its inversion against the textbook force formula, the
linear-model utilisation of the slips, and both against the NumPy reference."""

import math

import numpy as np
import pytest

from mufric_ecu.kernels.brush import brush_invert, brush_lateral
from mufric_ecu.kernels.slip import slip_lin_util, slip_span_weight, slip_window_avg
from mufric_ecu.reference import kernels as R

FZ, A, CPY_A2 = 4000.0, 0.08, 50000.0  # N, m, c_py a^2 (N per unit slip): C_alpha = 2 c_py a^2 = 1e5 N/rad


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.6, 1.0, 1.2])
@pytest.mark.parametrize("alpha_deg", [0.5, 1.0, 2.0, 4.0, 8.0])
def test_inversion_recovers_friction_from_the_textbook_force(mu, alpha_deg):
    ta = math.tan(math.radians(alpha_deg))
    fy, _ = brush_lateral(mu, FZ, CPY_A2, A, ta)
    u = abs(fy) / FZ
    lin = 2.0 * CPY_A2 * ta / FZ  # the linear force C_alpha tan(alpha) per unit load
    s, mu_hat = brush_invert(u, lin)
    theta_sigma = 2.0 * CPY_A2 / (3.0 * mu * FZ) * ta
    if theta_sigma >= 1.0:  # sliding: the force is mu F_z and the inversion says so
        assert s == 1.0 and mu_hat == pytest.approx(mu, rel=1e-12)
    else:
        assert s == pytest.approx(theta_sigma, rel=1e-9) and mu_hat == pytest.approx(mu, rel=1e-9)
    assert brush_invert(u, lin) == pytest.approx(R.brush_invert(u, lin), rel=1e-12)


def test_linear_range_and_bad_input_are_not_observable():
    assert brush_invert(0.2, 0.2)[0] == 0.0 and math.isnan(brush_invert(0.2, 0.2)[1])  # u = l: no saturation seen
    assert math.isnan(brush_invert(0.3, 0.25)[1])  # more utilisation than the linear model: noise, not friction
    for u, lin in [(math.nan, 1.0), (0.5, math.nan), (0.5, 0.0), (-0.1, 1.0), (math.inf, 1.0), (0.5, -math.inf)]:
        s, mu = brush_invert(u, lin)
        assert s == 0.0 and math.isnan(mu)


def test_aligning_moment_vanishes_at_sliding_and_has_the_trail_sign():
    ta = math.tan(math.radians(1.0))
    fy, mz = brush_lateral(1.0, FZ, CPY_A2, A, ta)
    assert fy > 0 and mz < 0  # pneumatic trail behind the contact centre: M_z opposes F_y
    # small slip: trail a / 3 of the parabolic pressure distribution
    fy0, mz0 = brush_lateral(1.0, FZ, CPY_A2, A, 1e-6)
    assert -mz0 / fy0 == pytest.approx(A / 3.0, rel=1e-4)
    assert brush_lateral(0.3, FZ, CPY_A2, A, math.tan(math.radians(10.0)))[1] == 0.0


def test_linear_utilisation_dead_band_only_lowers_it_and_matches_reference():
    l0, s0 = slip_lin_util(-0.05, 0.03, 20.0, 15.0, 0.0, 0.0)
    assert l0 == pytest.approx(math.hypot(20 * 0.05, 15 * math.tan(0.03)) / 0.95)
    assert s0 == pytest.approx(math.hypot(0.05, math.tan(0.03)) / 0.95)
    l1, _ = slip_lin_util(-0.05, 0.03, 20.0, 15.0, 0.01, 0.02)
    assert l1 < l0  # an uncertain slip never reads as more saturation
    assert all(math.isnan(x) for x in slip_lin_util(np.nan, 0.0, 20, 15, 0.0, 0.0))
    rng = np.random.default_rng(3)
    for _ in range(200):
        k, a = rng.uniform(-0.99, 1.0), rng.uniform(-0.5, 0.5)
        assert slip_lin_util(k, a, 20.0, 15.0, 0.01, 0.02) == pytest.approx(
            R.linear_utilisation(k, a, 20.0, 15.0, 0.01, 0.02), rel=1e-12)


def test_mu_from_share_inverts_the_lateral_force_formula():
    from mufric_ecu.kernels.brush import brush_lateral, brush_mu_from_share

    c_py_a2 = 7.0e6 * 0.07 ** 2
    for mu in (0.1, 0.3, 0.9):
        for fz in (2000.0, 4000.0):
            for deg in (0.3, 1.0, 2.0, 6.0):
                ta = math.tan(math.radians(deg))
                fy, _ = brush_lateral(mu, fz, c_py_a2, 0.07, ta)
                x = min(2.0 * c_py_a2 / (3.0 * mu * fz) * ta, 1.0)
                assert brush_mu_from_share(abs(fy) / fz, x) == pytest.approx(mu, rel=1e-12)
    assert math.isnan(brush_mu_from_share(0.2, 0.0)) and math.isnan(brush_mu_from_share(math.nan, 0.5))


def test_slip_window_average_restarts_on_non_finite_and_matches_reference():
    s = np.full(2, np.nan)
    ref = (math.nan, math.nan)
    k = 0.01
    rng = np.random.default_rng(3)
    xs = [(float(a), float(b)) for a, b in rng.uniform(0.0, 1.0, (200, 2))]
    xs[50] = (math.nan, math.nan)  # a cycle without slips: the average restarts at the next one
    xs[120] = (math.inf, 0.3)
    for i, (lin, sig) in enumerate(xs):
        slip_window_avg(s, 0, lin, sig, k)
        ref = R.window_avg(ref, (lin, sig), k)
        assert np.allclose(s, ref, rtol=1e-12, equal_nan=True), i
        if i in (51, 121):  # the first finite sample after a restart is the average
            assert tuple(s) == xs[i]
    assert 0.0 < s[0] < 1.0 and 0.0 < s[1] < 1.0


@pytest.mark.parametrize("u_slow, u_fast, w", [(0.3, 0.3, 0.5), (0.3, 0.31, 1.0), (0.3, 0.29, 0.0), (0.3, 0.305, 0.75),
                                              (math.nan, 0.3, 0.0), (0.3, math.inf, 0.0), (math.inf, math.inf, 0.0)])
def test_span_weight_takes_the_slow_window_where_its_utilisation_is_the_smaller(u_slow, u_fast, w):
    assert slip_span_weight(u_slow, u_fast, 0.02) == pytest.approx(w, abs=1e-12)
    assert slip_span_weight(u_slow, u_fast, 0.02) == pytest.approx(R.span_weight(u_slow, u_fast, 0.02), abs=1e-12)


def test_a_rising_force_on_a_linear_tire_reads_linear_over_the_slow_window():
    """A linear tire (u = l) under a force ramp: the paper's 0.2 s window lags the 0.1 s one, so its utilisation
    against the fast window's slips reads as saturation (a friction near the utilisation, a false low); against
    the slips of its own window it reads linear, not observable."""
    lam_slow, lam_fast = 0.995, 0.99  # per 1 ms cycle: the RLS windows
    s = np.full(4, np.nan)
    u_slow = u_fast = 0.0
    eps_wrong, mu_wrong = 0.0, math.nan
    for k in range(250):
        lin = 0.8 * k / 250  # a 0.25 s brake onset to 0.8 on a linear tire
        u_slow += (1.0 - lam_slow) * (lin - u_slow)
        u_fast += (1.0 - lam_fast) * (lin - u_fast)
        slip_window_avg(s, 0, lin, lin / 20.0, 1.0 - lam_fast)
        slip_window_avg(s, 2, lin, lin / 20.0, 1.0 - lam_slow)
        w = slip_span_weight(u_slow, u_fast, 0.02)
        l_used = w * s[2] + (1.0 - w) * s[0]
        u_used = min(u_slow, u_fast)
        if k > 100:
            assert w == 1.0
            eps, mu = brush_invert(u_used, l_used)
            assert eps < 0.05 and math.isnan(mu), k
            e_fast, mu_fast = brush_invert(u_used, s[0])
            if e_fast > eps_wrong:
                eps_wrong, mu_wrong = e_fast, mu_fast
    # the fast window's slips read it half saturated: a friction answer near the utilisation, a false low
    assert eps_wrong > 0.45 and math.isfinite(mu_wrong)
