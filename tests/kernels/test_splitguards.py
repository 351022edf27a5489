"""The split guards for torque-shared wheels with a large lateral share (estimation/step.py stage_fusion,
torque_lateral_ratio) and the road row under a split (road_fuse): the step against the reference and the C port on
calibration seed 46 of the randomised suite (split-friction braking in a bend, exact wheel torques), where the rules
fire, and what they change there."""

import numpy as np
import pytest

from mufric_ecu.benchmarks import native as bench_native
from mufric_ecu.config.inputs import N_INPUTS
from mufric_ecu.constants import ST_DEGRADED, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.estimation import layout as L
from mufric_ecu.sim.plant import TR_MUX, TR_MUY
from mufric_ecu.sim.randomize import suite_run
from mufric_ecu.sim.tire import BMW_320I_TIRE

from .conftest import lockstep

OVER = {"driven_axle": 2.0}  # as the suite declares it for the rear-driven plant


@pytest.fixture(scope="module")
def split_stop():
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.sim.run import simulate

    v = load_vehicle("bmw_320i")
    run = suite_run(46, v, BMW_320I_TIRE)
    assert run.kind == "split_friction" and run.torques == "exact"
    return v, simulate(run.scenario, v, draw=run.draw)


def _run(v, res, overrides):
    from mufric_ecu.estimation.estimator import Estimator

    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=overrides)
    n = min(len(res.inputs), len(res.truth) - 1)  # truth row k + 1 is the state after input row k
    road_split = np.zeros(n, bool)
    high = np.zeros(n, int)  # wheels answering with an estimate above the tire's peak + 0.1
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
        road_split[k] = est.out[L.ROAD, L.O_ROAD_SPLIT] == 1.0
        o = est.out[:4]
        peak = np.maximum(res.truth[k + 1, TR_MUX:TR_MUX + 4], res.truth[k + 1, TR_MUY:TR_MUY + 4])
        answer = (o[:, L.O_STATUS] == ST_VALID) | (o[:, L.O_STATUS] == ST_DEGRADED)
        high[k] = np.sum(answer & (np.nan_to_num(o[:, L.O_MU]) > peak + 0.1))
        if road_split[k]:
            assert est.out[L.ROAD, L.O_STATUS] == ST_NOT_OBSERVABLE and np.isnan(est.out[L.ROAD, L.O_MU])
    return road_split, high


def test_the_rules_fire_and_take_the_low_sides_false_highs(split_stop):
    v, res = split_stop
    road_on, high_on = _run(v, res, OVER)
    road_off, high_off = _run(v, res, OVER | {"torque_lateral_ratio": 1e6})
    assert road_on.sum() > 500, road_on.sum()
    assert high_off.sum() > 500, "the low side no longer reads high without the rule: this test sees nothing"
    # wheel-cycles answering above the tire's peak + 0.1: 1156 without the rule, 273 with it (what remains is the
    # torque share's own over-read of the low side's longitudinal force, 0.28 on 0.22)
    assert high_on.sum() < 0.3 * high_off.sum(), (high_on.sum(), high_off.sum())


def test_the_step_matches_the_reference_through_the_split(split_stop):
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, res = split_stop
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=OVER)
    ref = ReferenceEstimator(est.params)
    flagged = []
    lockstep(est, ref, res.inputs, len(res.inputs), lambda k, f: flagged.append(est.out[L.ROAD, L.O_ROAD_SPLIT]))
    assert sum(x == 1.0 for x in flagged) > 500


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_the_c_port_matches_through_the_split(split_stop):
    v, res = split_stop
    n = len(res.inputs)
    ts = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    uts = np.ascontiguousarray(np.repeat(ts[:, None], N_INPUTS, axis=1))
    r = bench_native.run(repeats=1, overrides=OVER, inputs=(v, ts, np.ascontiguousarray(res.inputs), uts))
    assert r["available"] and not r["stale"] and r["match_1e9"], r["max_rel_diff"]
