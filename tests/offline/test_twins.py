"""offline/twins.py: a steady turn's indistinguishable twin plant."""

import math

import numpy as np
import pytest

from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.errors import ConfigError
from mufric_ecu.offline.twins import compare, steady_index, stiffness_scale
from mufric_ecu.sim.params import P_TIRE, P_TIRE_REAR, plant_params

TP = plant_params(load_vehicle("bmw_320i"))[P_TIRE:P_TIRE_REAR].copy()
FZ = 4000.0


@pytest.mark.parametrize("alpha_deg,eps_deg", [(2.0, 0.5), (-3.0, 1.0)])
def test_pure_cornering_scale_is_the_magic_formulas_own(alpha_deg, eps_deg):
    """Without longitudinal slip the MF's lateral force is a function of B alpha: scaling B by s gives the force of
    alpha at alpha / s, so the scale for eps more slip is alpha / (alpha + eps) exactly (sign of alpha kept)."""
    a, e = math.radians(alpha_deg), math.radians(eps_deg)
    s = stiffness_scale(TP, [a], [FZ], [0.0], [0.8], [0.8], False, e)
    assert s == pytest.approx(abs(a) / (abs(a) + e), rel=1e-6)


def test_no_scale_past_the_peak():
    with pytest.raises(ConfigError, match="past its peak"):
        stiffness_scale(TP, [math.radians(25.0)], [FZ], [0.0], [0.3], [0.3], False, math.radians(2.0))


def test_a_run_that_does_not_end_in_a_steady_turn_is_refused():
    t = np.arange(0, 4.0, 1e-3)
    with pytest.raises(ConfigError, match="not a steady turn"):
        steady_index({"yaw_rate": 0.3 * np.sin(2.0 * t)}, t)
    assert steady_index({"yaw_rate": np.full(t.size, 0.3)}, t) == (int(np.searchsorted(t, t[-1] - 2.0)), t.size)


def test_the_twin_differs_in_a_x_by_its_side_slip_and_its_slip_angles_are_a_degree_apart():
    """Calibration seed 90 (a steady turn at 5.2 m/s^2, the tires near 90 % of their peak): over the steady window
    the twin's a_y, rates and steering agree within their noise, its true slip angles are ~1 deg larger on the same
    road, and its a_x differs by -delta(v_y r) (the longitudinal equation of motion; v_x' nearly equal). The shipped
    estimator reads the two alike - it uses no such channel - so its slip angle is >= 0.4 deg off on one."""
    r = compare(90, eps_deg=1.0)
    assert r["kind"] == "steady_cornering"
    assert r["in_drawn_range"]
    inp = r["inputs"]
    for name in ("ay", "az", "roll_rate", "pitch_rate", "yaw_rate", "steer_wheel_deg"):
        assert inp[name]["max_over_sigma"] < 1.5, name
    c = r["coriolis"]
    assert c["minus_d_vy_r_mps2"] > 0.05
    assert c["a_x_diff_mps2"] == pytest.approx(c["minus_d_vy_r_mps2"] + c["d_vx_dot_mps2"], abs=0.02)
    assert len(r["truth"]) == 4
    for w, t in r["truth"].items():
        assert 0.8 < t["alpha_deg"][1] - t["alpha_deg"][0] < 1.3, w
        assert t["mu_peak_y"][0] == pytest.approx(t["mu_peak_y"][1], rel=1e-6)  # the same road
        e = r["estimator"][w]
        assert e["max_abs_alpha_diff_deg"] < 0.2, w
        err = [abs(e["alpha_deg"][g] - t["alpha_deg"][g]) for g in (0, 1)]
        assert max(err) >= 0.4, (w, err)


def test_a_friction_twin_reads_alike_in_every_input():
    """The same turn on a road 1.25 x as grippy, with softer tires (cornering and slip stiffness scaled, inside the
    suite's drawn ranges): the same slip angles and slip ratios, every input within half its noise over the steady
    window, and peak friction 25 % apart with both tires excited (>= 0.6 of their peak): the plant-truth oracle that
    a steady turn alone does not tell the friction (an error >= 0.07 on one of the two, whatever the estimator)."""
    r = compare(90, eps_deg=0.0, friction_ratio=1.25, estimate=False)
    assert r["in_drawn_range"]
    assert len(r["inputs"]) == 11
    for name, v in r["inputs"].items():
        assert v["max_over_sigma"] < 0.5, name
        # a constant difference is hidden only below the sensor's unknown bias (wheels: below 0.02 % of the speed)
        if v["bias_sigma"]:
            assert abs(v["mean_diff"]) < 0.2 * v["bias_sigma"], name
        else:
            assert abs(v["mean_rel"]) < 2e-4, name
    for w, t in r["truth"].items():
        assert t["alpha_deg"][1] == pytest.approx(t["alpha_deg"][0], abs=0.05), w
        assert t["mu_peak_y"][1] / t["mu_peak_y"][0] == pytest.approx(1.25, rel=0.01), w
        assert min(t["utilisation"]) >= 0.6, w
