"""Velocity observer (kernels/observer.py): v_x carried through wheel slip, against the reference."""

import math

import numpy as np
import pytest

from mufric_ecu.kernels.observer import velocity_observer_step
from mufric_ecu.reference.kernels import velocity_observer

DT = 1e-3
# m, lf, L, c_alpha_r; k_vx (tau 50 ms), k_vx_slip (5 s), slip_tol, k_vy, v_min, a_thr, a_tol
CAR = (1093.0, 1.16, 2.58, 80000.0)
GAINS = (DT / 0.05, DT / 5.0, 0.04, DT / 0.3, 2.0, 0.5, 1.0)


def _abs_stop(slip_of_t, decel=8.0, v0=25.0, n=2500, a_err=0.0):
    """Straight braking at ``decel``; every wheel (1 + slip) times the true speed. Returns (v_true, v_est)."""
    vx, vy, v = v0, 0.0, v0
    out = []
    for k in range(n):
        v = max(v - decel * DT, 0.0)
        w = v * (1.0 + slip_of_t(k * DT))
        vx, vy, _, _ = velocity_observer_step(vx, vy, w, w, w, w, 4, -decel + a_err, 0.0, 0.0, *CAR, DT, *GAINS)
        out.append((v, vx))
    return np.array(out)


def test_abs_slip_building_up_over_200_ms_does_not_take_the_speed_along():
    """Wheels sliding into 10 % ABS slip over 0.2 s: each step stays inside slip_tol, so without the
    a_tol limit the observer followed them (mu_step_braking: 8 % low). Now 0.1 m/s at most (what a_tol
    lets through while the slip is inside slip_tol), from 25 m/s to the stop."""
    r = _abs_stop(lambda t: -0.1 * min(max((t - 0.3) / 0.2, 0.0), 1.0))
    moving = r[:, 0] > 1.0
    assert np.max(np.abs(r[moving, 1] - r[moving, 0])) < 0.1


def test_free_rolling_wheels_correct_an_accelerometer_error():
    """a_x reads 0.5 m/s^2 too little deceleration: the rolling wheels (no slip) keep v_x on them, and a
    reading 0.5 too much is corrected upward the same way."""
    for err in (0.5, -0.5):
        r = _abs_stop(lambda t: 0.0, a_err=err)
        moving = r[:, 0] > 3.0
        assert np.max(np.abs(r[moving, 1] - r[moving, 0])) < 0.1, err


def test_matches_reference():
    rng = np.random.default_rng(5)
    vx = vy = vx_r = vy_r = 20.0
    vy = vy_r = 0.0
    for k in range(3000):
        ax = rng.choice([-8.0, -0.2, 3.0]) + rng.normal(0, 0.3)
        c = 20.0 - 0.002 * k + rng.normal(0, 0.5, 4) - (rng.random() < 0.3) * rng.random(4) * 3.0
        c[rng.random(4) < 0.05] = math.nan
        n_ok = int(np.sum(np.isfinite(c)))
        ay, r = rng.normal(0, 2.0), rng.normal(0, 0.1)
        vx, vy, ref, sl = velocity_observer_step(vx, vy, *c, n_ok, ax, ay, r, *CAR, DT, *GAINS)
        vx_r, vy_r, ref_r, sl_r = velocity_observer(vx_r, vy_r, list(c), ax, ay, r, *CAR, DT, *GAINS)
        assert sl == sl_r and vx == pytest.approx(vx_r, rel=1e-12) and vy == pytest.approx(vy_r, rel=1e-12, abs=1e-12)
        assert (math.isnan(ref) and math.isnan(ref_r)) or ref == pytest.approx(ref_r, rel=1e-12)
