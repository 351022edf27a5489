"""Filters against scipy (independent oracle) and the readable reference, with NaN/Inf and jitter."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from mufric_ecu.estimation.discretize import arx2_from_second_order, butter2_lowpass
from mufric_ecu.kernels.arx import arx_step
from mufric_ecu.kernels.filters import biquad_step, sample_diff
from mufric_ecu.reference.kernels import Arx2, Biquad, SampleDiff


def run_biquad(coef, xs):
    c = np.tile(coef, (1, 1))
    z = np.full((1, 3), np.nan)
    out = np.empty(1)
    ys = []
    for x in xs:
        biquad_step(c, z, np.array([x]), out)
        ys.append(out[0])
    return np.array(ys)


def test_butterworth_design_matches_scipy():
    import scipy.signal as ss

    b, a = ss.butter(2, 50, fs=1000)
    ours = butter2_lowpass(50, 1000)
    assert np.allclose(ours[:3], b, rtol=1e-12) and np.allclose(ours[3:], a[1:], rtol=1e-12)


def test_biquad_matches_scipy_lfilter_from_steady_state():
    coef = np.array(butter2_lowpass(50, 1000))
    rng = np.random.default_rng(0)
    xs = 9.81 + rng.normal(0, 1, 3000)
    b, a = coef[:3], np.r_[1.0, coef[3:]]
    from scipy.signal import lfilter_zi

    ref, _ = lfilter(b, a, xs, zi=lfilter_zi(b, a) * xs[0])
    assert np.allclose(run_biquad(coef, xs), ref, rtol=0, atol=1e-12)


def test_biquad_holds_on_nan_and_inf_and_matches_reference():
    coef = np.array(butter2_lowpass(20, 1000))
    rng = np.random.default_rng(1)
    xs = rng.normal(0, 1, 2000)
    xs[[5, 300, 301, 999]] = [np.nan, np.inf, -np.inf, np.nan]
    ours = run_biquad(coef, xs)
    rb = Biquad(coef)
    ref = np.array([rb.step(x) for x in xs])
    assert np.all(np.isfinite(ours))
    assert ours[300] == ours[299] and ours[301] == ours[299]  # held through bad samples
    assert np.allclose(ours, ref, rtol=1e-9, atol=1e-12)


def test_biquad_nan_before_first_sample_then_starts_at_rest():
    coef = np.array(butter2_lowpass(50, 1000))
    ys = run_biquad(coef, [np.nan, np.nan, 9.81, 9.81, 9.81])
    assert np.isnan(ys[0]) and np.isnan(ys[1])
    assert ys[2:] == pytest.approx([9.81] * 3, abs=1e-12)  # no ringing from zero


def test_arx_impulse_response_matches_lfilter():
    coef = np.array(arx2_from_second_order(12.0, 0.5, 1000.0))
    u = np.zeros(400)
    u[0] = 1.0
    z = np.zeros((1, 4))
    out = np.empty(1)
    ys = []
    for x in u:
        arx_step(coef.reshape(1, 5), z, np.array([x]), out)
        ys.append(out[0])
    ref = lfilter(coef[2:], np.r_[1.0, coef[:2]], u)
    assert np.allclose(ys, ref, atol=1e-15)
    assert sum(ys) == pytest.approx(1.0, abs=1e-3)  # unity static gain: the impulse response sums to 1
    a = Arx2(coef)
    assert np.allclose([a.step(x) for x in u], ys, atol=1e-15)


def test_sample_diff_on_held_jittered_samples_no_spikes():
    rng = np.random.default_rng(2)
    # a 100 Hz ramp of slope 2/s, held at 1 kHz, with +-2 ms jitter on the sample times
    t_s, x_s = [], []
    t = 0
    for _k in range(200):
        t += 10_000_000 + int(rng.integers(-2_000_000, 2_000_000))
        t_s.append(t)
        x_s.append(2.0 * t * 1e-9)
    last_x = np.full(1, np.nan)
    last_t = np.zeros(1, np.int64)
    d = np.zeros(1)
    ref = SampleDiff(0.0005, 0.5)
    outs, refs = [], []
    for k in range(len(t_s)):
        for _ in range(10):  # ten 1 kHz cycles see the same held sample
            sample_diff(np.array([x_s[k]]), np.array([t_s[k]], np.int64), last_x, last_t, d, 0.0005, 0.5)
            outs.append(d[0])
            refs.append(ref.step(x_s[k], t_s[k]))
    outs = np.array(outs[20:])
    assert np.allclose(outs, 2.0, rtol=1e-9)  # exact slope despite holding and jitter
    assert np.allclose(outs, refs[20:], rtol=1e-12)


def test_sample_diff_restarts_on_gap_nan_and_backwards_time():
    last_x = np.full(1, np.nan)
    last_t = np.zeros(1, np.int64)
    d = np.zeros(1)
    seq = [(1.0, 1_000_000_000), (2.0, 1_010_000_000), (3.0, 2_000_000_000), (np.nan, 2_010_000_000),
           (5.0, 2_020_000_000), (6.0, 2_030_000_000), (7.0, 2_000_000_000)]
    got = []
    ref = SampleDiff(0.0005, 0.5)
    for x, t in seq:
        sample_diff(np.array([x]), np.array([t], np.int64), last_x, last_t, d, 0.0005, 0.5)
        got.append(d[0])
        assert math.isclose(got[-1], ref.step(x, t), rel_tol=1e-12, abs_tol=0.0)
    assert got[1] == pytest.approx(100.0)
    assert got[2] == 0.0  # 0.99 s gap > dt_max
    assert got[3] == 0.0 and got[4] == 0.0  # NaN restarts
    assert got[5] == pytest.approx(100.0)
    assert got[6] == 0.0  # time going backwards: no derivative


def test_sample_diff_bunched_samples_wait_for_a_later_one():
    last_x = np.full(1, np.nan)
    last_t = np.zeros(1, np.int64)
    d = np.zeros(1)
    ref = SampleDiff(0.0005, 0.5)
    got = []
    # a 1 kHz ramp of slope 1/s whose frames arrive bunched: 50 us apart, then 1.95 ms apart
    for x, t in ((0.000, 10_000_000), (0.001, 11_000_000), (0.00105, 11_050_000), (0.003, 13_000_000)):
        sample_diff(np.array([x]), np.array([t], np.int64), last_x, last_t, d, 0.0005, 0.5)
        got.append(d[0])
        assert math.isclose(got[-1], ref.step(x, t), rel_tol=1e-12)
    assert got[1] == pytest.approx(1.0)
    assert got[2] == pytest.approx(1.0)  # 50 us after the anchor: not used yet
    assert got[3] == pytest.approx(1.0)  # from the 11 ms anchor: (0.003 - 0.001) / 2 ms
