"""RLS (16) and the gradient estimator (17): closed-form cases and the reference."""

import numpy as np
import pytest

from mufric_ecu.kernels.rls import RLS_FROZEN, RLS_OK, ge_update, mu_resultant, rls_update
from mufric_ecu.reference.kernels import ge_step, rls_step

G = 9.81


def test_rls_converges_to_known_ratio_with_noise():
    rng = np.random.default_rng(0)
    th = np.zeros((1, 3))
    th[0, 2] = 0.01
    mux, muy = -0.62, 0.18
    for _ in range(3000):
        phi = G + rng.normal(0, 0.5)
        rls_update(th, 0, phi, mux * phi + rng.normal(0, 0.3), muy * phi + rng.normal(0, 0.3), 0.995, 1.0, 2.0)
    assert th[0, 0] == pytest.approx(mux, abs=0.02) and th[0, 1] == pytest.approx(muy, abs=0.02)


def test_rls_forgetting_tracks_a_step():
    th = np.zeros((1, 3))
    th[0, 2] = 0.01
    for k in range(4000):
        mu = 0.2 if k < 2000 else 0.8
        rls_update(th, 0, G, mu * G, 0.0, 0.995, 1.0, 2.0)
        if k == 1999:
            assert th[0, 0] == pytest.approx(0.2, abs=1e-3)
    assert th[0, 0] == pytest.approx(0.8, abs=1e-3)
    # with lambda = 0.995 the memory is ~200 samples: 90 % of the step within ~500 samples
    th2 = np.array([[0.2, 0.0, th[0, 2]]])
    for _k in range(500):
        rls_update(th2, 0, G, 0.8 * G, 0.0, 0.995, 1.0, 2.0)
    assert th2[0, 0] > 0.2 + 0.9 * 0.6


def test_rls_freezes_unloaded_wheel_and_bad_input():
    th = np.array([[0.5, 0.1, 0.01]])
    before = th.copy()
    assert rls_update(th, 0, 0.5, 1.0, 1.0, 0.995, 1.0, 2.0) == RLS_FROZEN  # airborne: phi < phi_min
    assert rls_update(th, 0, np.nan, 1.0, 1.0, 0.995, 1.0, 2.0) == RLS_FROZEN
    assert rls_update(th, 0, G, np.inf, 1.0, 0.995, 1.0, 2.0) == RLS_FROZEN
    assert np.array_equal(th, before)
    assert rls_update(th, 0, G, 1.0, 1.0, 0.995, 1.0, 2.0) == RLS_OK


def test_rls_covariance_capped():
    th = np.array([[0.0, 0.0, 0.5]])
    for _ in range(10):
        rls_update(th, 0, 2.5, 0.0, 0.0, 0.9, 0.6, 2.0)
    assert th[0, 2] <= 0.6


def test_rls_and_ge_match_reference_on_random_sequences():
    rng = np.random.default_rng(3)
    th = np.array([[0.0, 0.0, 0.01]])
    ge = np.zeros((1, 2))
    r_th, r_p, r_ge = np.zeros(2), 0.01, np.zeros(2)
    for k in range(5000):
        phi = G + rng.normal(0, 3)
        y = (rng.normal(-3, 2), rng.normal(1, 2))
        if k % 97 == 0:
            y = (np.nan, y[1])
        rls_update(th, 0, phi, y[0], y[1], 0.99, 1.0, 2.0)
        ge_update(ge, 0, phi, y[0], y[1], 0.002, 0.003, 2.0)
        r_th, r_p, _ = rls_step(r_th, r_p, phi, y, 0.99, 1.0, 2.0)
        r_ge = ge_step(r_ge, phi, y, (0.002, 0.003), 2.0)
    assert np.allclose(th[0, :2], r_th, rtol=1e-9) and th[0, 2] == pytest.approx(r_p, rel=1e-9)
    assert np.allclose(ge[0], r_ge, rtol=1e-9)


def test_ge_converges_slower_than_rls_but_to_the_same_value():
    ge = np.zeros((1, 2))
    for _ in range(20000):
        ge_update(ge, 0, G, 0.7 * G, -0.2 * G, 0.002, 0.002, 2.0)
    assert ge[0, 0] == pytest.approx(0.7, abs=1e-6) and ge[0, 1] == pytest.approx(-0.2, abs=1e-6)


def test_resultant():
    assert mu_resultant(0.6, 0.8) == pytest.approx(1.0)


def _fast_rls_with_drop(reset: bool, n=400, step=200, delta=0.15):
    """Fast RLS (0.1 s at 1 kHz) over a utilisation step 0.85 -> 0.27 at ``step``; returns its resultant."""
    from mufric_ecu.kernels.rls import rls_drop_reset

    th = np.array([[0.85, 0.0, 0.01]])
    vf = np.zeros((1, 3))
    vf[:, :2] = np.nan
    out = []
    for k in range(n):
        mu = 0.85 if k < step else 0.27
        rls_update(th, 0, G, -mu * G, 0.0, 0.99, 1.0, 2.0)
        if reset:
            rls_drop_reset(th, 0, vf, G, -mu * G, 0.0, 0.2, delta, 2.0)
        out.append(mu_resultant(th[0, 0], th[0, 1]))
    return np.array(out)


def test_drop_reset_brings_a_friction_drop_to_the_fast_utilisation_within_milliseconds():
    plain = _fast_rls_with_drop(False)
    fast = _fast_rls_with_drop(True)
    # without the detector 0.1 s of memory: still above 0.37 after 50 ms
    assert plain[250] > 0.37
    # with it (5 ms low-pass at gain 0.2 per sample): within 0.1 of the new value after 10 samples
    assert np.all(fast[210:] < 0.37) and fast[399] == pytest.approx(0.27, abs=1e-3)
    # before the step, and for a rise, it never acts
    assert np.array_equal(plain[:200], fast[:200])


def test_drop_reset_ignores_bad_input_and_matches_reference():
    from mufric_ecu.kernels.rls import rls_drop_reset
    from mufric_ecu.reference.kernels import rls_drop_reset as ref_reset

    th = np.array([[0.5, 0.1, 0.01]])
    vf = np.zeros((1, 3))
    vf[:, :2] = np.nan
    for phi, yx in ((1.0, -5.0), (G, np.nan), (np.inf, 1.0)):  # unloaded, NaN, Inf
        assert rls_drop_reset(th, 0, vf, phi, yx, 0.0, 0.2, 0.15, 2.0) == 0
    assert np.all(np.isnan(vf[0, :2])) and th[0, 0] == 0.5
    rng = np.random.default_rng(3)
    n_reset = 0
    th_r, vf_r, falling = th[0, :2].copy(), np.full(2, np.nan), False
    for k in range(500):
        if k % 100 == 0:  # the friction in use back up at 0.8, then a drop to 0.2 after 50 samples
            th[0, :2] = th_r = np.array([-0.8, 0.0])
        phi = G + rng.normal(0, 1.0)
        y = rng.normal(0, 1.0, 2) + np.array([-0.8 if k % 100 < 50 else -0.2, 0.0]) * phi
        a = rls_drop_reset(th, 0, vf, phi, y[0], y[1], 0.2, 0.15, 2.0)
        th_r, vf_r, falling, b = ref_reset(th_r, vf_r, falling, phi, y, 0.2, 0.15, 2.0)
        assert bool(a) == b
        assert np.allclose(th[0, :2], th_r, rtol=1e-12) and np.allclose(vf[0, :2], vf_r, rtol=1e-12)
        n_reset += b
    assert n_reset > 10  # the random sequence exercises the restart


def test_drop_detector_gain_above_one_is_capped():
    """At a 100 Hz cycle dt / tau_util_drop_s is 2: uncapped the low-pass alternated around its input
    (vf = 2 x - vf) and restarted the fast RLS on every other sample; capped it is the input itself."""
    from mufric_ecu.kernels.rls import rls_drop_reset

    th = np.array([[0.5, 0.0, 0.01]])
    vf = np.zeros((1, 3))
    vf[0, :2] = (0.0, 0.0)  # a stale start far from the input
    restarts = [rls_drop_reset(th, 0, vf, G, 0.5 * G, 0.0, 2.0, 0.15, 2.0) for _ in range(20)]
    assert vf[0, 0] == pytest.approx(0.5) and sum(restarts) == 0
