"""peak_track (kernels/fusion.py) against its reference: an ABS-like utilisation sweep, restarts, gaps, NaN."""

import math

import numpy as np

from mufric_ecu.kernels.fusion import peak_track
from mufric_ecu.reference import kernels as R


def _run(fn, u, excited, restart, k=0.05, fall=0.0005):
    lp, pk = math.nan, math.nan
    out = []
    for x, e, r in zip(u, excited, restart, strict=True):
        lp, pk = fn(lp, pk, x, k, fall, e, r)
        out.append((lp, pk))
    return np.array(out)


def _sweep(rng, n=3000, peak=0.85, slide=0.6):
    """An ABS-like cycle at 8 Hz: the utilisation rises to the peak and falls to the sliding level, with noise."""
    t = np.arange(n) * 1e-3
    phase = (t * 8.0) % 1.0
    u = np.where(phase < 0.5, slide + (peak - slide) * phase / 0.5, peak - (peak - slide) * (phase - 0.5) / 0.5)
    return u + rng.normal(0.0, 0.01, n)


def test_holds_the_peak_of_the_sweep_not_its_mean():
    rng = np.random.default_rng(3)
    u = _sweep(rng)
    got = _run(peak_track, u, [True] * len(u), [False] * len(u))
    tail = got[1000:, 1]
    assert np.all(np.isfinite(tail))
    mean = np.mean(u[1000:])  # where the average (the RLS) sits: 0.725
    # between two peaks (0.125 s) it falls by 0.06 at the default 0.5/s: toward the 0.85 peak, well above the mean
    assert np.median(tail) > mean + 0.04 and np.max(tail) < 0.85 + 0.03, (np.median(tail), mean)


def test_agrees_with_the_reference_through_nan_gaps_restarts_and_episodes():
    rng = np.random.default_rng(4)
    u = _sweep(rng, 4000)
    u[500:520] = np.nan
    u[2100] = math.inf
    excited = np.ones(4000, bool)
    excited[1200:1300] = False
    restart = np.zeros(4000, bool)
    restart[[800, 2500]] = True
    a = _run(peak_track, u, excited, restart)
    b = _run(R.peak_track, u, excited, restart)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    m = ~np.isnan(a)
    assert np.allclose(a[m], b[m], rtol=1e-12, atol=1e-12)


def test_outside_an_episode_no_peak_and_a_restart_drops_it():
    u = np.r_[np.full(500, 0.8), np.full(500, 0.3)]
    ex = np.ones(1000, bool)
    rs = np.zeros(1000, bool)
    rs[500] = True  # the drop detector fired: the old road's peak is gone at once
    got = _run(peak_track, u, ex, rs, k=1.0)
    assert got[499, 1] == 0.8 and got[500, 1] == 0.3
    # without the restart it falls only at `fall` per cycle
    got = _run(peak_track, u, ex, np.zeros(1000, bool), k=1.0, fall=0.001)
    assert abs(got[600, 1] - (0.8 - 101 * 0.001)) < 1e-9  # 101 cycles from 500 to 600
    ex[:] = False
    got = _run(peak_track, u, ex, np.zeros(1000, bool))
    assert np.all(np.isnan(got[:, 1])) and np.all(np.isfinite(got[:, 0]))
    # zero excitation of the tire: a zero utilisation is tracked as zero, not as NaN
    got = _run(peak_track, np.zeros(100), np.ones(100, bool), np.zeros(100, bool))
    assert np.all(got[:, 1] == 0.0)
