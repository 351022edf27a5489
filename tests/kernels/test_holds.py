"""The held value's refutation by the tire's 5 ms utilisation (held_refute), the softer-tire check of a saturation
(saturation_soft_tire) and an observation the 5 ms utilisation exceeds (observed_refute_margin), estimation/step.py
stage_fusion: the step against the reference on the randomised calibration runs where each fires (seed 53, a bend
off a 0.21 patch onto 0.85; seed 115, a slalom on a drawn tire; seed 12, braking off 0.32 onto 0.97), and that the
rule changes the outputs there (so that the lockstep sees it work)."""

import numpy as np
import pytest

from mufric_ecu.config.inputs import N_INPUTS
from mufric_ecu.constants import ST_VALID
from mufric_ecu.estimation import layout as L
from mufric_ecu.sim.randomize import suite_run
from mufric_ecu.sim.tire import BMW_320I_TIRE

from .conftest import lockstep

OVER = {"driven_axle": 2.0}  # as the suite declares it for the rear-driven plant


def _inputs(seed, kind):
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.sim.run import simulate

    v = load_vehicle("bmw_320i")
    run = suite_run(seed, v, BMW_320I_TIRE)
    assert run.kind == kind
    return v, simulate(run.scenario, v, draw=run.draw).inputs


OFF = {"held_refute": 0.0, "saturation_soft_tire": 1.0, "observed_refute_margin": 2.0}


@pytest.mark.parametrize("seed, kind, name", [(53, "friction_patch", "held_refute"),
                                              (115, "transient_cornering", "saturation_soft_tire"),
                                              (12, "friction_step", "observed_refute_margin")])
def test_the_step_matches_the_reference_where_the_rule_fires(seed, kind, name):
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, inputs = _inputs(seed, kind)
    n = len(inputs)
    timeout = np.full(N_INPUTS, 10_000_000, np.int64)
    valid = {}
    for over in (OVER, OVER | {name: OFF[name]}):
        est = Estimator(v, timeout_ns=timeout, overrides=over)
        n_valid = [0]

        def count(k, f, est=est, n_valid=n_valid):
            n_valid[0] += int(np.sum(est.out[:4, L.O_STATUS] == ST_VALID))

        if over is OVER:  # the shipped rule, against the reference
            lockstep(est, ReferenceEstimator(est.params), inputs, n, count)
        else:
            for k in range(n):
                t = 1_000_000_000 + k * 1_000_000
                est.step(t, inputs[k], np.full(N_INPUTS, t, np.int64))
                count(k, 0)
        valid[over is OVER] = n_valid[0]
    # each rule takes VALID answers away on its run: the lockstep above went through the cycles where it fired
    assert valid[True] < valid[False] - 100, valid
