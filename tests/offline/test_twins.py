"""offline/twins.py: a steady turn beside a twin plant with other slip angles or friction."""

import math

import numpy as np
import pytest

from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.errors import ConfigError
from mufric_ecu.offline.twins import compare, scaled_tire, steady_index, stiffness_scale
from mufric_ecu.sim.params import P_TIRE, P_TIRE_REAR, plant_params
from mufric_ecu.sim.tire import TIRE_MF, tire_forces

TP = plant_params(load_vehicle("bmw_320i"))[P_TIRE:P_TIRE_REAR].copy()
FZ = 4000.0
MU = 0.8


def _fy(tp, alpha_rad):
    return tire_forces(TIRE_MF, 0.0, alpha_rad, FZ, MU, tp, False)[1]


def _peak_deg(tp):
    grid = np.radians(np.arange(0.01, 30.0, 0.01))
    return float(np.degrees(grid[np.argmax([_fy(tp, a) for a in grid])]))


@pytest.mark.parametrize("s", [0.7, 1.4])
def test_a_scaled_tire_keeps_its_peak_slip_and_scales_its_slope(s):
    q, moved = scaled_tire(TP, "y", s)
    assert moved == pytest.approx(1.0)
    assert _peak_deg(q) == pytest.approx(_peak_deg(TP), abs=0.02)
    a = math.radians(0.05)
    assert _fy(q, a) / _fy(TP, a) == pytest.approx(s, rel=0.01)


@pytest.mark.parametrize("alpha_deg,eps_deg", [(2.0, 0.5), (-3.0, 1.0), (3.5, 0.5)])
def test_the_scale_gives_the_same_force_at_more_slip_on_the_rising_branch(alpha_deg, eps_deg):
    """The twin tire's force at alpha + eps (in the force's direction) is the original's at alpha, on its rising
    branch; 3.5 deg is 0.96 of the peak, where the force at 5 x the stiffness has fallen below it (a scan from the
    top would refuse it)."""
    a, e = math.radians(alpha_deg), math.radians(eps_deg)
    s = stiffness_scale(TP, [a], [FZ], [0.0], [MU], [MU], False, e)
    assert s < 1.0
    q = scaled_tire(TP, "y", s)[0]
    a_b = a + math.copysign(e, a)
    assert _fy(q, a_b) == pytest.approx(_fy(TP, a), rel=1e-6)
    assert abs(alpha_deg) + eps_deg < _peak_deg(q)


def test_no_scale_past_the_peak():
    with pytest.raises(ConfigError, match="no cornering-stiffness factor"):
        stiffness_scale(TP, [math.radians(25.0)], [FZ], [0.0], [0.3], [0.3], False, math.radians(2.0))


def test_a_run_that_does_not_end_in_a_steady_turn_is_refused():
    t = np.arange(0, 4.0, 1e-3)
    with pytest.raises(ConfigError, match="not a steady turn"):
        steady_index({"yaw_rate": 0.3 * np.sin(2.0 * t)}, t)
    with pytest.raises(ConfigError, match="not a steady turn"):
        steady_index({"yaw_rate": np.zeros(t.size)}, t)  # straight
    assert steady_index({"yaw_rate": np.full(t.size, 0.3)}, t) == (1999, 4000)


def test_the_twin_differs_in_a_x_by_its_side_slip_and_its_slip_angles_are_a_degree_apart():
    """Calibration seed 90 (a steady turn at 5.2 m/s^2, the tires near 90 % of their peak): over the steady window
    the twin's a_y and rates agree within their noise, its true slip angles are ~1 deg larger on the same road,
    and its a_x differs by -delta(v_y r) (the longitudinal equation of motion; v_x' nearly equal)."""
    r = compare(90, eps_deg=1.0)
    assert r["kind"] == "steady_cornering"
    assert r["in_drawn_range"]
    inp = r["inputs"]
    for name in ("ay", "az", "roll_rate", "pitch_rate", "yaw_rate"):
        assert inp[name]["max_over_sigma"] < 1.5, name
    c = r["coriolis"]
    assert c["minus_d_vy_r_mps2"] > 0.05
    assert c["a_x_diff_mps2"] == pytest.approx(c["minus_d_vy_r_mps2"] + c["d_vx_dot_mps2"], abs=0.02)
    assert len(r["truth"]) == 4
    for w, t in r["truth"].items():
        assert 0.8 < t["alpha_deg"][1] - t["alpha_deg"][0] < 1.3, w
        assert t["mu_peak_x"][0] == pytest.approx(t["mu_peak_x"][1], rel=1e-6)  # the same road
    assert sorted(r["estimator"]) == ["fl", "fr", "rl", "rr"]
    assert all(math.isfinite(a) for e in r["estimator"].values() for a in e["alpha_deg"])


def test_a_friction_twin_reads_alike_in_every_input():
    """The same turn on a road 1.25 x as grippy, with softer tires (cornering and slip stiffness scaled, peak slips
    kept, inside the suite's drawn ranges): the same slip angles and slip ratios, every input on the bus within
    half its noise over the steady window and its mean difference below the sensors' unknown bias, and peak
    friction 25 % apart with both tires excited: from the steady window alone no estimator tells the two apart."""
    r = compare(90, eps_deg=0.0, friction_ratio=1.25, estimate=False)
    assert r["in_drawn_range"]
    assert len(r["inputs"]) == 12  # native_no_torque: every input but the four torques
    for name, v in r["inputs"].items():
        if v["max_over_sigma"] is not None:
            assert v["max_over_sigma"] < 0.5, name
        # a constant difference is hidden only below the sensor's unknown bias (the rest: below 0.02 % of it)
        if v["bias_sigma"]:
            assert abs(v["mean_diff"]) < 0.2 * v["bias_sigma"], name
        else:
            assert abs(v["mean_rel"]) < 2e-4, name
    assert len(r["truth"]) == 4
    for w, t in r["truth"].items():
        assert t["alpha_deg"][1] == pytest.approx(t["alpha_deg"][0], abs=0.05), w
        assert t["mu_peak_x"][1] / t["mu_peak_x"][0] == pytest.approx(1.25, rel=0.01), w
        assert min(t["utilisation"]) >= 0.6, w
