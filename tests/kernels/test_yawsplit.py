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
            rate_max=0.026, hold_s=0.3, v_min=2.0)


def _run(fn, steps, steer_rate=0.0):
    de, age, side = 0.0, 1e9, 0.0
    out = []
    for delta, r, vx, ax, ay, dt, ok in steps:
        de, age, side = fn(de, age, side, delta, r, vx, ax, ay, steer_rate, ARGS["wheelbase"], dt, ARGS["k"],
                           ARGS["thr"], ARGS["keep"], ARGS["ax_min"], ARGS["ay_max"], ARGS["rate_max"],
                           ARGS["hold_s"], ARGS["v_min"], ok)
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


def test_no_new_verdict_while_the_steering_moves():
    """A lane change's yaw lags its steering: with the steering turning faster than rate_max no side is named
    (a verdict already standing is kept by its own rule)."""
    got = _run(yawsplit_update, _split_stop(True), steer_rate=0.05)
    assert np.all(got[:, 2] == 0.0)
    assert _run(yawsplit_update, _split_stop(True), steer_rate=0.02)[-1, 2] == 1.0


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
        de, age, side = yawsplit_update(de, age, side, math.radians(0.3), 0.0, 10.0, -6.0, 0.0, 0.0, L, 1e-3, 0.02,
                                        math.radians(1.0), ARGS["keep"], 1.0, 1.0, 0.026, 0.3, 2.0, True)
    assert side == 1.0 and age == 0.0
    n = 0
    while side != 0.0:  # the brake released: held for hold_s
        de, age, side = yawsplit_update(de, age, side, math.radians(0.3), 0.0, 10.0, 0.0, 0.0, 0.0, L, 1e-3, 0.02,
                                        ARGS["thr"], ARGS["keep"], 1.0, 1.0, 0.026, 0.3, 2.0, True)
        n += 1
    assert n == pytest.approx(300, abs=2)


def test_a_verdict_whose_sign_flips_is_not_kept():
    """Braking with the left named low (de > 0): when de turns negative (a lane change's other half) the keep
    branch does not hold the old side; the hold runs out and the right may be named in its turn."""
    de, age, side = math.radians(0.4), 0.0, 1.0
    for _ in range(400):
        de, age, side = yawsplit_update(de, age, side, math.radians(-0.1), 0.0, 20.0, -6.0, 0.0, 0.0, L, 1e-3, 0.02,
                                        math.radians(0.3), ARGS["keep"], 1.0, 1.0, 0.026, 0.3, 2.0, True)
    assert side == 0.0 and age > 0.3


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


def test_the_step_matches_the_reference_while_it_fires(tmp_path):
    """The step and the readable reference on a split stop without torques, sample by sample, with the detector
    firing (the synthetic drives of tests/estimation steer the kinematic angle: there it never fires)."""
    from mufric_ecu.config.inputs import IN_TQ_FL, N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.estimation import layout as Lay
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    v = load_vehicle()
    run = suite_run(102, v, BMW_320I_TIRE)
    res = simulate(run.scenario, v, draw=run.draw)
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    ref = ReferenceEstimator(est.params)
    fired = 0
    for k in range(0, 4000):
        t = 1_000_000_000 + k * 1_000_000
        u = res.inputs[k].copy()
        u[IN_TQ_FL:IN_TQ_FL + 4] = np.nan  # no wheel torques
        ut = np.full(N_INPUTS, t, np.int64)
        f1 = est.step(t, u, ut)
        f2, out, _ = ref.step(t, u, ut)
        assert f1 == f2, k
        assert np.array_equal(np.isnan(est.out), np.isnan(out)), k
        m = ~np.isnan(out)
        assert np.allclose(est.out[m], out[m], rtol=1e-9, atol=1e-9), k
        side = est.state.f[Lay.SF_X + Lay.X_YS_SIDE]
        assert side == ref.ys[2], k
        fired += side != 0.0
    assert fired > 500, f"the detector fired on {fired} samples only: this test would not see it broken"


def test_a_lane_change_under_braking_on_one_road_is_no_split(tmp_path):
    """90 km/h, a 20 deg steering-wheel sine at 0.5 Hz while braking with ABS on a uniform 0.5 road, no torques:
    the transient's side forces are not a split (a cold review's case; before the understeer allowance scaled
    with the braking's share of the tire, the detector fired for about a second)."""
    from mufric_ecu.config.inputs import IN_TQ_FL, N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.estimation import layout as Lay
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.sim.randomize import _ld
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.scenario import scenario_from_dict

    v = load_vehicle()
    d = {"duration_s": 6, "initial": {"speed_kmh": 90, "lead_in_s": 1.0}, "road": {"mu": 0.5},
         "driver": {"steer_sine": {"amplitude_deg": 20.0, "frequency_hz": 0.5, "start_s": 1.5, "cycles": 1},
                    "brake_torque_nm": [[1.0, 0], [1.2, 4000]], "abs": True}}
    res = simulate(scenario_from_dict(_ld(d, "lc"), "lc"), v)
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    braking = 0
    for k in range(res.inputs.shape[0]):
        t = 1_000_000_000 + k * 1_000_000
        u = res.inputs[k].copy()
        u[IN_TQ_FL:IN_TQ_FL + 4] = np.nan
        est.step(t, u, np.full(N_INPUTS, t, np.int64))
        assert est.state.f[Lay.SF_X + Lay.X_YS_SIDE] == 0.0, f"fired at {k} ms"
        braking += est.state.f[Lay.V_AX_OBS] < -2.0
    assert braking > 2000  # it did brake through the manoeuvre
