"""Each axle's nominal stiffness (c_kappa_rear_ratio, c_alpha_rear_ratio; estimation/step.py stage_slips and
stage_tire_id): the step against the reference with the rear tires other than the front ones, and the rear ratios
reaching the rear wheels' linear-model utilisation only."""

import numpy as np
import pytest

from mufric_ecu.config.inputs import N_INPUTS
from mufric_ecu.estimation import layout as L
from mufric_ecu.sim.randomize import suite_run
from mufric_ecu.sim.tire import BMW_320I_TIRE

from .conftest import lockstep

# the suite's rear-driven plant declared, and the driven axle's slip stiffness identified (its regressor carries
# the driven axle's nominal)
OVER = {"driven_axle": 2.0, "tire_id": 1.0}
RATIOS = {"c_kappa_rear_ratio": 0.6, "c_alpha_rear_ratio": 1.4}


def _inputs(seed=12, kind="friction_step"):
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.sim.run import simulate

    v = load_vehicle("bmw_320i")
    run = suite_run(seed, v, BMW_320I_TIRE)
    assert run.kind == kind
    return v, simulate(run.scenario, v, draw=run.draw).inputs


def _lin_now(v, inputs, over, n):
    from mufric_ecu.estimation.estimator import Estimator

    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=over)
    rows = np.full((n, 4), np.nan)
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        est.step(t, inputs[k], np.full(N_INPUTS, t, np.int64))
        rows[k] = est.state.f[L.SF_SCRATCH + L.S_LNOW:L.SF_SCRATCH + L.S_LNOW + 4]
    return rows


@pytest.mark.parametrize("seed, kind", [(12, "friction_step"), (115, "transient_cornering")])
def test_the_step_matches_the_reference_with_other_rear_tires(seed, kind):
    """Seed 12 (braking off 0.32 onto 0.97) reaches the identification's regressor, seed 115 (a slalom) the
    cornering stiffness: the lockstep fails on a reference without either."""
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, inputs = _inputs(seed, kind)
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=OVER | RATIOS)
    assert est.params.p[L.P_CK_REAR] == 0.6 and est.params.p[L.P_CA_REAR] == 1.4
    lockstep(est, ReferenceEstimator(est.params), inputs, len(inputs))


@pytest.mark.parametrize("seed, kind, moved", [(12, "friction_step", "slip"),
                                               (115, "transient_cornering", "cornering")])
def test_the_rear_ratios_reach_the_rear_wheels_only(seed, kind, moved):
    """Braking (seed 12) the rears' linear-model utilisation moves by the slip stiffness's ratio 0.6, in a slalom
    (seed 115) mostly by the cornering stiffness's 1.4; the fronts' not at all."""
    v, inputs = _inputs(seed, kind)
    n = len(inputs)
    # identification off: it would learn the rear's stiffness over either prior
    a = _lin_now(v, inputs, OVER | {"tire_id": 0.0}, n)
    b = _lin_now(v, inputs, OVER | {"tire_id": 0.0} | RATIOS, n)
    both = np.isfinite(a) & np.isfinite(b)
    slipping = both[:, 2:] & (a[:, 2:] > 0.05)
    assert slipping.sum() > 1000, "too few rear samples with slip: this test would not see the ratios"
    assert np.array_equal(np.isnan(a[:, :2]), np.isnan(b[:, :2]))
    assert np.allclose(a[:, :2][both[:, :2]], b[:, :2][both[:, :2]], rtol=0, atol=1e-12)
    # the rears' move by between the two ratios (longitudinal slip alone: 0.6, lateral alone: 1.4)
    r = b[:, 2:][slipping] / a[:, 2:][slipping]
    assert np.all((r > 0.6 - 1e-9) & (r < 1.4 + 1e-9)), (r.min(), r.max())
    if moved == "slip":
        assert np.mean(r < 0.7) > 0.5, "the slip stiffness's ratio barely moved the rears' utilisation"
    else:
        assert np.mean(r > 1.1) > 0.5, "the cornering stiffness's ratio barely moved the rears' utilisation"
