"""peak_track (kernels/fusion.py) against its reference: an ABS-like slip sweep, grip regained, restarts, gaps, NaN."""

import math

import numpy as np

from mufric_ecu.kernels.fusion import peak_track
from mufric_ecu.reference import kernels as R


def _run(fn, u, s, excited, restart, k=0.05, fall=0.0005):
    lp, pk, s_lp = math.nan, math.nan, math.nan
    out = []
    for x, y, e, r in zip(u, s, excited, restart, strict=True):
        lp, pk, s_lp = fn(lp, pk, s_lp, x, y, k, fall, e, r)
        out.append((lp, pk, s_lp))
    return np.array(out)


def _sweep(rng, n=3000, peak=0.85, slide=0.6):
    """ABS at 8 Hz: the slip rises through each cycle (released at its start); the utilisation rises with it to the
    peak at mid-cycle and falls past it toward the sliding level, with noise."""
    t = np.arange(n) * 1e-3
    phase = (t * 8.0) % 1.0
    u = np.where(phase < 0.5, slide + (peak - slide) * phase / 0.5, peak - (peak - slide) * (phase - 0.5) / 0.5)
    return u + rng.normal(0.0, 0.01, n), 0.2 + phase


def test_holds_the_peak_of_the_sweep_not_its_mean():
    rng = np.random.default_rng(3)
    u, s = _sweep(rng)
    got = _run(peak_track, u, s, [True] * len(u), [False] * len(u))
    tail = got[1000:, 1]
    assert np.all(np.isfinite(tail))
    mean = np.mean(u[1000:])  # where the average (the RLS) sits: 0.725
    # between two peaks (0.125 s) it falls by 0.06 at the default 0.5/s: toward the 0.85 peak, well above the mean
    assert np.median(tail) > mean + 0.04 and np.max(tail) < 0.85 + 0.03, (np.median(tail), mean)


def test_an_overshoot_while_the_slip_falls_is_no_peak():
    # grip regained: the slip falls while the utilisation overshoots to 1.1, then both settle at 0.8 / a steady slip
    n = 600
    s = np.r_[np.linspace(1.0, 0.5, 300), np.full(300, 0.5)]
    u = np.r_[0.8 + 0.3 * np.sin(np.linspace(0, math.pi, 300)), np.full(300, 0.8)]
    got = _run(peak_track, u, s, np.ones(n, bool), np.zeros(n, bool), k=1.0)
    assert np.all(np.isnan(got[:, 1])), "no rising slip sample: no peak"
    # the same overshoot with the slip rising is a peak passed
    s_up = np.r_[np.linspace(0.5, 1.0, 300), np.full(300, 1.0)]
    got = _run(peak_track, u, s_up, np.ones(n, bool), np.zeros(n, bool), k=1.0, fall=0.0)
    assert abs(np.nanmax(got[:, 1]) - 1.1) < 1e-3


def test_agrees_with_the_reference_through_nan_gaps_restarts_and_episodes():
    rng = np.random.default_rng(4)
    u, s = _sweep(rng, 4000)
    u[500:520] = np.nan
    u[2100] = math.inf
    s[3000:3010] = np.nan
    excited = np.ones(4000, bool)
    excited[1200:1300] = False
    restart = np.zeros(4000, bool)
    restart[[800, 2500]] = True
    a = _run(peak_track, u, s, excited, restart)
    b = _run(R.peak_track, u, s, excited, restart)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    m = ~np.isnan(a)
    assert np.allclose(a[m], b[m], rtol=1e-12, atol=1e-12)


def test_outside_an_episode_no_peak_and_a_restart_drops_it():
    u = np.r_[np.full(500, 0.8), np.full(500, 0.3)]
    s = np.arange(1000) * 1e-3  # rising throughout
    ex = np.ones(1000, bool)
    rs = np.zeros(1000, bool)
    rs[500] = True  # the drop detector fired: the old road's peak is gone at once
    got = _run(peak_track, u, s, ex, rs, k=1.0)
    assert got[499, 1] == 0.8 and got[500, 1] == 0.3
    # without the restart it falls only at `fall` per cycle
    got = _run(peak_track, u, s, ex, np.zeros(1000, bool), k=1.0, fall=0.001)
    assert abs(got[600, 1] - (0.8 - 101 * 0.001)) < 1e-9  # 101 cycles from 500 to 600
    got = _run(peak_track, u, s, np.zeros(1000, bool), np.zeros(1000, bool))
    assert np.all(np.isnan(got[:, 1])) and np.all(np.isfinite(got[:, 0]))
    # zero excitation of the tire: a zero utilisation is tracked as zero, not as NaN
    got = _run(peak_track, np.zeros(100), s[:100], np.ones(100, bool), np.zeros(100, bool))
    assert np.all(got[1:, 1] == 0.0)
