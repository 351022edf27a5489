"""The yaw-balance split detector (kernels/fusion.py yawsplit_update) against the reference (reference/kernels.py),
on a single-track model's numbers, with NaN, a missing steering angle and jittered dt; and on the plant: a split
friction stop without wheel torques where the low side read above its road without it."""

import math

import numpy as np
import pytest

from mufric_ecu.kernels.fusion import yawsplit_update
from mufric_ecu.reference import kernels as ref

L = 2.578  # BMW 320i wheelbase, m
ARGS = dict(wheelbase=L, k=0.02, thr=math.radians(0.12), keep=math.radians(0.06), ax_min=1.0, ay_max=1.0,
            hold_s=0.3, v_min=2.0)


def _run(fn, steps):
    de, age, side = 0.0, 1e9, 0.0
    out = []
    for delta, r, vx, ax, ay, dt, ok in steps:
        de, age, side = fn(de, age, side, delta, r, vx, ax, ay, ARGS["wheelbase"], dt, ARGS["k"], ARGS["thr"],
                           ARGS["keep"], ARGS["ax_min"], ARGS["ay_max"], ARGS["hold_s"], ARGS["v_min"], ok)
        out.append((de, age, side))
    return np.array(out)


def _split_stop(left_low: bool, n=3000, seed=0):
    """Braking at -6 m/s^2 from 25 m/s; from sample 500 the driver counter-steers toward the low side by
    0.3 deg road-wheel (the side forces holding the yaw moment of the high side's larger braking force), the yaw
    rate near zero; dt jittered +-20 %."""
    rng = np.random.default_rng(seed)
    steps = []
    v = 25.0
    for k in range(n):
        dt = 1e-3 * rng.uniform(0.8, 1.2)
        counter = math.radians(0.3) * (1.0 if left_low else -1.0) if k >= 500 else 0.0
        steps.append((counter + rng.normal(0, 2e-4), rng.normal(0, 1e-3), v, -6.0, rng.normal(0, 0.1), dt, True))
        v = max(v - 6.0 * dt, 3.0)
    return steps


@pytest.mark.parametrize("left_low", [True, False])
def test_names_the_low_side_of_a_split_stop(left_low):
    got = _run(yawsplit_update, _split_stop(left_low))
    assert np.all(got[:500, 2] == 0.0), "a uniform road's straight stop is no split"
    assert np.all(got[800:, 2] == (1.0 if left_low else -1.0))


def test_traction_names_the_other_side():
    """Driving: the high side pushes harder, the yaw moment and so the counter-steer turn the other way."""
    steps = [(s[0], s[1], s[2], 3.0, s[4], s[5], s[6]) for s in _split_stop(True)]
    assert _run(yawsplit_update, steps)[-1, 2] == -1.0


def test_agrees_with_the_reference_with_nan_gaps_and_a_missing_steering_angle():
    steps = _split_stop(True, seed=3)
    for k in (700, 701, 1500):
        steps[k] = (math.nan,) + steps[k][1:]
    for k in range(2000, 2100):
        steps[k] = steps[k][:6] + (False,)  # no steering angle for 0.1 s: the filter restarts
    steps[2500] = (steps[2500][0], math.inf) + steps[2500][2:]
    a, b = _run(yawsplit_update, steps), _run(ref.yawsplit_update, steps)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.allclose(np.nan_to_num(a), np.nan_to_num(b), rtol=1e-12, atol=1e-15)
    assert np.isnan(a[2050, 0])  # reset while the angle is missing


def test_the_verdict_outlives_the_rising_threshold_while_braking_and_then_is_held():
    """With the threshold above the imbalance (a yaw-rate bias's share as the car slows) the verdict stands while
    the imbalance stays above keep; once the braking ends it is held hold_s, then released."""
    steps = _split_stop(True)[:1500]
    got = _run(yawsplit_update, steps)
    assert got[-1, 2] == 1.0
    de, age, side = got[-1]
    for _ in range(100):  # still braking, threshold now 1 deg (above the 0.3 deg imbalance): the verdict stands
        de, age, side = yawsplit_update(de, age, side, math.radians(0.3), 0.0, 10.0, -6.0, 0.0, L, 1e-3, 0.02,
                                        math.radians(1.0), ARGS["keep"], 1.0, 1.0, 0.3, 2.0, True)
    assert side == 1.0 and age == 0.0
    n = 0
    while side != 0.0:  # the brake released: held for hold_s
        de, age, side = yawsplit_update(de, age, side, math.radians(0.3), 0.0, 10.0, 0.0, 0.0, L, 1e-3, 0.02,
                                        ARGS["thr"], ARGS["keep"], 1.0, 1.0, 0.3, 2.0, True)
        n += 1
    assert n == pytest.approx(300, abs=2)


def test_a_bend_and_zero_excitation_are_no_split():
    rng = np.random.default_rng(1)
    # braking in a bend: the understeer's delta - L r / v_x is large, but |a_y| is above ay_max
    bend = [(math.radians(2.0), 0.2, 20.0, -4.0, 4.0, 1e-3, True)] * 1000
    assert np.all(_run(yawsplit_update, bend)[:, 2] == 0.0)
    # cruising (a_x ~ 0) with a steering offset: not braking or driving, nothing to hold
    cruise = [(math.radians(0.5), rng.normal(0, 1e-3), 25.0, 0.0, 0.0, 1e-3, True) for _ in range(1000)]
    assert np.all(_run(yawsplit_update, cruise)[:, 2] == 0.0)
    # below v_min the slip-angle difference means nothing
    slow = [(math.radians(1.0), 0.0, 1.0, -6.0, 0.0, 1e-3, True)] * 500
    got = _run(yawsplit_update, slow)
    assert np.all(got[:, 2] == 0.0) and np.all(np.isnan(got[:, 0]))


@pytest.fixture(scope="module")
def split_run(tmp_path_factory):
    """Calibration seed 102 of the randomised suite: split friction braking without wheel torques (front right on
    0.29, left on 0.67)."""
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline.evaluate import evaluate
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate, write_outputs
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    v = load_vehicle()
    run = suite_run(102, v, BMW_320I_TIRE)
    assert run.kind == "split_friction" and run.torques == "none"
    prof = load_profile(run.scenario.profile, v)
    out = tmp_path_factory.mktemp("ys") / "t.log.gz"
    write_outputs(simulate(run.scenario, v, draw=run.draw), prof, out, extra_meta=run.draw.meta())
    return lambda over=None: evaluate(out, prof, v, overrides=over)


def test_without_it_the_low_side_reads_high(split_run):
    on = split_run()
    off = split_run({"split_yaw_deg": 10.0})  # the threshold past any counter-steer: the detector off
    fh_on = sum(m["false_high_events"] for m in on["wheels"].values())
    fh_off = sum(m["false_high_events"] for m in off["wheels"].values())
    assert fh_off >= 10, f"the detector off should show the false highs it exists for (got {fh_off})"
    assert fh_on == 0, f"false-high events with the detector: {fh_on}"
    assert on["wheels"]["fl"]["n_valid"] + on["wheels"]["fr"]["n_valid"] < off["wheels"]["fl"]["n_valid"] + \
        off["wheels"]["fr"]["n_valid"]
