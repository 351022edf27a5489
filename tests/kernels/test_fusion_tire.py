"""The in-tire source in the fusion (kernels/fusion.py fusion_tire) against its reference and by case."""

import math

import numpy as np
import pytest

from mufric_ecu.constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.kernels.fusion import TF_CONFLICT, TF_ESTIMATE, TF_NARROWED, TF_UNUSED, fusion_tire
from mufric_ecu.reference import kernels as R

MU_MAX, TOL, AGE, VALID_AGE = 1.3, 0.15, 0.5, 0.25


def fuse(mu_v, lo_v, hi_v, st_v, mu_t, age=0.1):
    return fusion_tire(mu_v, lo_v, hi_v, st_v, mu_t, age, AGE, VALID_AGE, TOL, MU_MAX)


def test_a_fresh_value_is_the_estimate_where_the_vehicle_sees_too_little():
    mu, lo, hi, st, use = fuse(math.nan, 0.1, 1.3, ST_NOT_OBSERVABLE, 0.3)
    assert use == TF_ESTIMATE and st == ST_VALID and (mu, lo, hi) == pytest.approx((0.3, 0.15, 0.45))
    # inside the vehicle's bounds: its measured utilisation 0.2 stays the lower bound, its 0.4 the upper
    mu, lo, hi, st, use = fuse(math.nan, 0.2, 0.4, ST_NOT_OBSERVABLE, 0.3)
    assert (mu, lo, hi, st, use) == pytest.approx((0.3, 0.2, 0.4, ST_VALID, TF_ESTIMATE))
    mu, lo, hi, st, use = fuse(math.nan, 0.1, 0.25, ST_NOT_OBSERVABLE, 0.3)  # never above the vehicle's bound
    assert st == ST_VALID and mu == pytest.approx(0.25) and lo <= mu <= hi
    # older than valid_age: a cap only, the wheel stays NOT_OBSERVABLE
    mu, lo, hi, st, use = fuse(math.nan, 0.1, 1.3, ST_NOT_OBSERVABLE, 0.3, age=0.3)
    assert use == TF_NARROWED and st == ST_NOT_OBSERVABLE and math.isnan(mu)
    assert (lo, hi) == pytest.approx((0.1, 0.45))


def test_caps_a_vehicle_estimate_never_raises_it():
    mu, lo, hi, st, use = fuse(0.8, 0.4, 1.0, ST_VALID, 0.5)  # a high estimate comes down to the cap
    assert st == ST_VALID and (mu, lo, hi) == pytest.approx((0.65, 0.4, 0.65))
    mu, lo, hi, st, use = fuse(0.5, 0.4, 0.6, ST_DEGRADED, 0.9)  # a cap above the vehicle's bound changes nothing
    assert (mu, lo, hi, st, use) == (0.5, 0.4, 0.6, ST_DEGRADED, TF_NARROWED)


def test_a_cap_below_the_measured_utilisation_is_a_conflict_and_changes_nothing():
    assert fuse(0.9, 0.85, 1.2, ST_VALID, 0.3) == (0.9, 0.85, 1.2, ST_VALID, TF_CONFLICT)


@pytest.mark.parametrize("st_v,mu_t,age", [(ST_INVALID, 0.5, 0.1), (ST_VALID, math.nan, 0.1), (ST_VALID, 0.5, 0.6),
                                           (ST_VALID, math.inf, 0.1), (ST_VALID, -0.2, 0.1), (ST_VALID, 0.5, math.nan)])
def test_unused_when_stale_non_finite_out_of_range_or_the_wheel_is_invalid(st_v, mu_t, age):
    v = (0.5, 0.4, 0.9, st_v)
    assert fuse(*v, mu_t, age) == (*v, TF_UNUSED)


def test_matches_the_reference_on_random_cases():
    rng = np.random.default_rng(5)
    for _ in range(3000):
        st_v = int(rng.integers(0, 4))
        lo = rng.uniform(0, 1.0) if rng.random() > 0.1 else math.nan
        hi = (lo if math.isfinite(lo) else 0.0) + rng.uniform(0, 0.8)
        mu_v = rng.uniform(0, 1.3) if rng.random() > 0.3 else math.nan
        mu_t = rng.choice([rng.uniform(-0.1, 1.4), math.nan, math.inf])
        age = rng.uniform(0, 1.0)
        got = fuse(mu_v, lo, hi, st_v, mu_t, age)
        ref = R.fusion_tire(mu_v, lo, hi, st_v, mu_t, age, AGE, VALID_AGE, TOL, MU_MAX)
        assert got[3:] == ref[3:]
        np.testing.assert_allclose(got[:3], ref[:3], rtol=0, atol=1e-12, equal_nan=True)


def test_split_axle_flags_the_low_side_of_split_friction_not_the_inner_wheel_of_a_bend():
    from mufric_ecu.kernels.fusion import split_axle

    args = (1.3, 0.1, 0.05)
    # split braking (split_mu_braking at 1.2 s): the low side slips twice as much at the same utilisation
    assert split_axle(1.27, 0.29, 0.77, 0.35, *args) and not split_axle(0.77, 0.35, 1.27, 0.29, *args)
    # a bend with drive torque: the inner wheel slips more, but it is also more utilised (less load)
    assert not split_axle(0.6, 0.40, 0.4, 0.28, *args)
    # nothing to compare: a wheel without slips, or without a utilisation
    assert not split_axle(math.nan, 0.3, 0.5, 0.3, *args) and not split_axle(0.9, math.nan, 0.1, 0.3, *args)
    rng = np.random.default_rng(2)
    for _ in range(2000):
        v = [rng.choice([rng.uniform(0, 2), math.nan, 0.0]) for _ in range(4)]
        assert split_axle(*v, *args) == R.split_axle(*v, *args)


@pytest.mark.parametrize("road_split, answers", [(0.0, True), (1.0, False)])
def test_no_in_tire_estimate_from_an_axles_utilisation_under_a_split(road_split, answers):
    """A cold review's case: the in-tire friction is the tire's sliding share with the vehicle sensors' utilisation;
    in a cycle where a split guard withdrew an estimate (the road row's O_ROAD_SPLIT) that utilisation is the axle's
    (0.38 on a wheel giving 0.12), so the source gives no estimate then."""
    import numpy as np

    from mufric_ecu.constants import ST_NOT_OBSERVABLE
    from mufric_ecu.estimation import layout as L
    from mufric_ecu.estimation.tiresource import TireSource, tire_update
    from mufric_ecu.kernels.intire import IO_STATUS, IO_X, IT_OK

    src = TireSource()
    t_ns = 5_000_000_000
    src.out[0, IO_STATUS] = IT_OK
    src.out[0, IO_X] = 0.5
    src.ts[4] = t_ns  # wheel 0's revolution is fresh
    est_out = np.full((5, L.N_OUT), np.nan)
    est_out[:4, L.O_STATUS] = ST_NOT_OBSERVABLE
    est_out[:4, L.O_LO] = 0.0
    est_out[:4, L.O_HI] = 1.3
    est_out[:4, L.O_UX] = -0.3
    est_out[:4, L.O_UY] = 0.25
    est_out[:4, L.O_FZ] = 3000.0
    est_out[L.ROAD, L.O_ROAD_SPLIT] = road_split
    tire_update(t_ns, est_out, src.tp, src.asm, src.rev, src.buf_y, src.buf_g, src.buf_mom, src.buf_len, src.ring,
                src.out, src.mu_t, src.ts, src.use)
    assert (est_out[0, L.O_STATUS] != ST_NOT_OBSERVABLE) == answers, est_out[0]
    assert np.isfinite(est_out[0, L.O_MU]) == answers
