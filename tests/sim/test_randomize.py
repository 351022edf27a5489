"""The randomised plants and scenarios: reproducible from the seed, inside the stated ranges, and the drawn tire
curves have the shape that was drawn (measured on the plant's own tire function, not on the formulas that drew it)."""

import math

import numpy as np
import pytest

from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.sim.params import P_HS, P_M, P_MU_SCALING, P_R, P_TIRE, P_TIRE_REAR, plant_params
from mufric_ecu.sim.randomize import E_RANGE, KINDS, PLANT_RANGES, draw_plant, draw_scenario, peak_bx, suite_run
from mufric_ecu.sim.run import simulate
from mufric_ecu.sim.tire import BMW_320I_TIRE, TIRE_COEFFS, TIRE_MF, tire_forces, tire_vector


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bmw_320i")


def test_a_run_is_rebuilt_from_its_seed(vehicle):
    a, b = suite_run(1234, vehicle, BMW_320I_TIRE), suite_run(1234, vehicle, BMW_320I_TIRE)
    assert a.draw == b.draw and a.scenario == b.scenario
    c = suite_run(1235, vehicle, BMW_320I_TIRE)
    assert c.draw.factors != a.draw.factors
    # the two plants of one seed draw different cars (their own salts)
    assert draw_plant(7, BMW_320I_TIRE, "commonroad").factors != draw_plant(7, BMW_320I_TIRE, "project").factors


def test_draws_stay_in_their_ranges_and_cover_them():
    draws = [draw_plant(s, BMW_320I_TIRE) for s in range(300)]
    for k, (lo, hi) in PLANT_RANGES.items():
        v = np.array([d.factors[k] for d in draws])
        assert v.min() >= lo and v.max() <= hi, k
        assert v.min() < lo + 0.1 * (hi - lo) and v.max() > hi - 0.1 * (hi - lo), f"{k} does not span its range"
    sim = [d.similarity for d in draws]
    assert 0.35 < np.mean(sim) < 0.65
    for d in draws:
        for t in (d.tire_front, d.tire_rear):
            assert E_RANGE[0] <= t["p_ex1"] <= E_RANGE[1] and E_RANGE[0] <= t["p_ey1"] <= E_RANGE[1]


def _curve(tp, kappa=None, alpha=None, lam_mu=1.1739, similarity=False, fz=4000.0):
    if kappa is not None:
        return np.array([tire_forces(TIRE_MF, k, 0.0, fz, lam_mu, tp, similarity)[0] for k in kappa])
    return np.array([tire_forces(TIRE_MF, 0.0, a, fz, lam_mu, tp, similarity)[1] for a in alpha])


@pytest.mark.parametrize("seed", [3, 11, 42, 97])
def test_the_drawn_tire_has_the_drawn_stiffness_sliding_ratio_and_peak_slip(seed):
    d = draw_plant(seed, BMW_320I_TIRE)
    f = d.factors
    # the pure-slip curves: without the side force a longitudinal slip induces (r_vy1), which the friction-ellipse
    # cap would trade against F_x near the peak
    tp = tire_vector({**d.tire_front, "r_vy1": 0.0})
    fz = 4000.0
    # slip stiffness at zero slip against the shipped tire's
    k0 = _curve(tire_vector(BMW_320I_TIRE), kappa=[1e-5])[0] / 1e-5
    k1 = _curve(tp, kappa=[1e-5])[0] / 1e-5
    assert k1 / k0 == pytest.approx(f["stiffness_x_front"], rel=1e-3)
    ka = np.linspace(0.0, 1.0, 20001)
    fx = _curve(tp, kappa=ka)
    kpk = ka[np.argmax(fx)]
    assert kpk == pytest.approx(d.peak_slip["x_front"], abs=2e-4)
    # the sliding ratio is the large-slip limit: at kappa = 1 the curve is near it when E < 1 (not there yet)
    c = d.tire_front["p_cx1"]
    assert math.sin(c * math.pi / 2) == pytest.approx(f["sliding_ratio_x"], rel=1e-9)
    big = _curve(tp, kappa=[50.0])[0] / fx.max()
    assert big == pytest.approx(f["sliding_ratio_x"], abs=0.03)
    # lateral: the peak slip angle too
    al = np.linspace(0.0, 0.6, 12001)
    fy = _curve(tp, alpha=al)
    assert al[np.argmax(fy)] == pytest.approx(d.peak_slip["y_front_rad"], abs=1e-4)
    assert fx.max() / fz == pytest.approx(1.1739, rel=1e-6)


def test_peak_slip_solves_the_magic_formula():
    for c, e in ((1.3, -0.5), (1.65, 0.46), (1.9, 0.9)):
        bx = peak_bx(c, e)
        phi = bx - e * (bx - math.atan(bx))
        assert c * math.atan(phi) == pytest.approx(math.pi / 2, abs=1e-9)


def test_the_two_friction_scaling_conventions():
    tp = tire_vector(BMW_320I_TIRE)
    ka = np.linspace(0.0, 0.5, 5001)
    peak = {}
    for sim in (False, True):
        for mu in (1.1739, 0.3):
            peak[sim, mu] = ka[np.argmax(_curve(tp, kappa=ka, lam_mu=mu, similarity=sim))]
    assert peak[True, 0.3] == pytest.approx(peak[True, 1.1739], abs=2e-4)  # similarity: the same slip
    assert peak[False, 0.3] < 0.6 * peak[False, 1.1739]  # stiffness kept: the peak moves to small slip
    k_sim = _curve(tp, kappa=[1e-5], lam_mu=0.3, similarity=True)[0]
    k_kept = _curve(tp, kappa=[1e-5], lam_mu=0.3, similarity=False)[0]
    assert k_sim / k_kept == pytest.approx(0.3 / 1.1739, rel=1e-3)


def test_a_draw_changes_the_plant_it_is_applied_to(vehicle):
    p = plant_params(vehicle)
    d = draw_plant(5, BMW_320I_TIRE)
    q = d.apply(p)
    assert q[P_M] == pytest.approx(p[P_M] * d.factors["mass"])
    assert q[P_HS] == pytest.approx(p[P_HS] * d.factors["cg_height"])
    assert q[P_R] == pytest.approx(p[P_R] * d.factors["rolling_radius"])
    assert q[P_MU_SCALING] == (1.0 if d.similarity else 0.0)
    i = TIRE_COEFFS.index("p_kx1")
    assert q[P_TIRE + i] == pytest.approx(p[P_TIRE + i] * d.factors["stiffness_x_front"])
    assert q[P_TIRE_REAR + i] == pytest.approx(p[P_TIRE_REAR + i] * d.factors["stiffness_x_rear"])
    assert np.array_equal(p, plant_params(vehicle)), "apply must not change its argument"


def test_the_rear_tire_block_drives_the_rear_wheels(vehicle):
    """Braking on the same scenario with only the rear axle's slip stiffness drawn softer: the rear slip grows,
    the front's does not."""
    from mufric_ecu.sim.randomize import _ld
    from mufric_ecu.sim.scenario import scenario_from_dict

    # 0.4 g on a dry road: the tires in their near-linear range, where slip follows stiffness
    sc = scenario_from_dict(_ld({"duration_s": 3, "initial": {"speed_kmh": 80}, "road": {"mu": 0.9},
                                 "driver": {"brake_torque_nm": [[0.5, 0], [0.7, 1400]]}}, "test"), "test")
    base = draw_plant(0, BMW_320I_TIRE)
    neutral = type(base)(0, {**base.factors, **{k: 1.0 for k in ("mass", "cg_height", "rolling_radius")}}, False,
                         dict(BMW_320I_TIRE), dict(BMW_320I_TIRE))
    soft_rear = type(base)(0, neutral.factors, False, dict(BMW_320I_TIRE),
                           {**BMW_320I_TIRE, "p_kx1": BMW_320I_TIRE["p_kx1"] * 0.6})
    from mufric_ecu.sim.plant import TR_SLIP

    a = simulate(sc, vehicle, draw=neutral).truth
    b = simulate(sc, vehicle, draw=soft_rear).truth
    k = int(2.0 * 1000)  # braking by then
    assert abs(b[k, TR_SLIP + 2]) > 1.3 * abs(a[k, TR_SLIP + 2])
    assert abs(b[k, TR_SLIP]) == pytest.approx(abs(a[k, TR_SLIP]), rel=0.15)


def test_every_kind_in_every_block_of_seeds_and_every_torque_variant(vehicle):
    kinds = [draw_scenario(s, vehicle)[0].name.split("_", 2)[2] for s in range(1000, 1000 + len(KINDS))]
    assert sorted(kinds) == sorted(KINDS)
    torques = {draw_scenario(s, vehicle)[1] for s in range(40)}
    assert torques == {"none", "exact", "gain_error"}
    profiles = {draw_scenario(s, vehicle)[1]: draw_scenario(s, vehicle)[0].profile for s in range(40)}
    assert profiles["none"] == "native_no_torque" and profiles["exact"] == "native"
