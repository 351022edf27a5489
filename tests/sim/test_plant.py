"""Physical sanity of the plant: rest, free rolling, coast-down, steady cornering, load transfer,
utilised friction within the tire's peak, braking limited by the road."""

import math

import numpy as np
import pytest

from mufric_ecu.config.inputs import IN_AX, IN_AY, IN_AZ, IN_W_FL, IN_YAW_RATE
from mufric_ecu.config.units import G0
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.sim.params import P_IW, P_LF, P_LR, P_M, P_R, P_TIRE, plant_params, static_loads
from mufric_ecu.sim.plant import TR_AX, TR_AY, TR_FZ, TR_MUUTIL, TR_MUX, TR_MUY, TR_R, TR_VX, TR_VY
from mufric_ecu.sim.run import simulate
from mufric_ecu.sim.scenario import list_scenarios, load_scenarios
from mufric_ecu.sim.tire import T_PKY1

IDEAL = {"drag_area_m2": 0.0, "rolling_resistance": 0.0}


def _sim(tmp_path, text, overrides=None, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    (sc,) = load_scenarios(p)
    return simulate(sc, plant_overrides=overrides)


def test_at_rest_specific_force_is_plus_g_and_loads_are_static(tmp_path):
    r = _sim(tmp_path, "duration_s: 1\nsensors: {noise: false}\ndriver: {steer_wheel_deg: 0}\n")
    u = r.true_inputs[-1]
    assert u[IN_AZ] == pytest.approx(G0, abs=1e-9)
    assert abs(u[IN_AX]) < 1e-9 and abs(u[IN_AY]) < 1e-9
    fz = r.truth[-1, TR_FZ:TR_FZ + 4]
    assert fz.sum() == pytest.approx(r.vehicle.mass_kg * G0, rel=1e-9)
    p = plant_params(r.vehicle)
    assert fz == pytest.approx(static_loads(p), rel=1e-9)
    # front share from the CG position: l_R / L of the sprung mass plus the unsprung corners
    assert fz[:2].sum() / fz.sum() == pytest.approx(p[P_LR] / (p[P_LF] + p[P_LR]), abs=0.02)


def test_free_rolling_wheel_speeds_equal_v_over_r_and_speed_is_kept(tmp_path):
    r = _sim(tmp_path, "duration_s: 5\ninitial: {speed_kmh: 72}\ndriver: {steer_wheel_deg: 0}\n", IDEAL)
    v = r.truth[:, TR_VX]
    assert v[-1] == pytest.approx(20.0, rel=1e-3)  # no drag, no rolling resistance: nothing slows it
    w = r.true_inputs[:, IN_W_FL:IN_W_FL + 4]
    R = r.vehicle.rolling_radius_m
    assert np.max(np.abs(w[1000:] * R / v[1000:, None] - 1.0)) < 1e-4


def test_coast_down_deceleration_matches_drag_and_rolling_resistance(tmp_path):
    r = _sim(tmp_path, "duration_s: 2\ninitial: {speed_kmh: 108}\ndriver: {steer_wheel_deg: 0}\n")
    p = plant_params(r.vehicle)
    pl = r.vehicle.plant
    k = 1000
    v = r.truth[k, TR_VX]
    # the spinning wheels decelerate too: effective mass m + 4 I_w / R^2
    m_eff = p[P_M] + 4 * p[P_IW] / p[P_R] ** 2
    expect = -(0.5 * 1.2 * pl["drag_area_m2"] * v * v + pl["rolling_resistance"] * p[P_M] * G0) / m_eff
    assert r.truth[k, TR_AX] == pytest.approx(expect, rel=0.05)


def test_steady_cornering_kinematics_and_understeer(tmp_path):
    # 60 km/h, small constant steering: steady state a_y = v r, and the steering needed matches the
    # linear single-track model with the tires' cornering stiffness C = |p_ky1| F_z per tire
    r = _sim(tmp_path, "duration_s: 6\ninitial: {speed_kmh: 60}\ndriver: {speed_kmh: 60, steer_wheel_deg: 12, "
                       "steer_ramp_s: 1}\nsensors: {noise: false}\n", IDEAL)
    tr = r.truth[-1]
    v, yaw, ay = tr[TR_VX], tr[TR_R], tr[TR_AY]
    assert ay == pytest.approx(v * yaw, rel=0.01)
    assert r.true_inputs[-1, IN_YAW_RATE] == pytest.approx(yaw, rel=0.01)
    p = plant_params(r.vehicle)
    fz = static_loads(p)
    ky = abs(p[P_TIRE + T_PKY1])
    cf, cr = 2 * ky * fz[0], 2 * ky * fz[2]
    L, lf, lr, m = p[P_LF] + p[P_LR], p[P_LF], p[P_LR], p[P_M]
    k_us = m / L * (lr / cf - lf / cr)
    delta = math.radians(12) / r.vehicle.steering_ratio
    yaw_lin = v * delta / (L + k_us * v * v)
    assert yaw == pytest.approx(yaw_lin, rel=0.10)
    assert ay / G0 < 0.2  # still in the linear range this comparison assumes


def test_braking_load_transfer_moves_load_forward(tmp_path):
    r = _sim(tmp_path, "duration_s: 3\ninitial: {speed_kmh: 90}\nroad: {mu: 1.0}\n"
                       "driver: {brake_torque_nm: [[0.5, 0], [0.7, 3000]], steer_wheel_deg: 0}\n", IDEAL)
    k = 2000
    ax = r.truth[k, TR_AX]
    assert -9.0 < ax < -3.0
    fz = r.truth[k, TR_FZ:TR_FZ + 4]
    p = plant_params(r.vehicle)
    dfront = fz[:2].sum() - static_loads(p)[:2].sum()
    # longitudinal load transfer m a_x h / L with h the total CG height (sprung transfer through the
    # pitch axis at the ground plus the unsprung masses' own, both within 15 %)
    expect = -p[P_M] * ax * r.vehicle.cg_height_m / (p[P_LF] + p[P_LR])
    assert dfront == pytest.approx(expect, rel=0.15)


def test_emergency_braking_is_limited_by_road_friction(tmp_path):
    for mu in (0.3, 0.9):
        r = _sim(tmp_path, f"duration_s: 3\ninitial: {{speed_kmh: 80}}\nroad: {{mu: {mu}}}\n"
                           "driver: {brake_torque_nm: [[0.2, 0], [0.3, 20000]], abs: false, steer_wheel_deg: 0}\n",
                 IDEAL, name=f"b{mu}.yaml")
        assert r.truth[:, TR_AX].min() >= -mu * G0 * 1.02
        assert r.truth[:, TR_AX].min() <= -mu * G0 * 0.6  # and it does brake hard


@pytest.mark.parametrize("name", [n for n in list_scenarios() if n != "song_t2_grid"])
def test_library_scenarios_stay_physical(name):
    (sc,) = load_scenarios(name)
    r = simulate(sc)
    tr = r.truth
    peak = np.maximum(tr[:, TR_MUX:TR_MUX + 4], tr[:, TR_MUY:TR_MUY + 4])
    util = tr[:, TR_MUUTIL:TR_MUUTIL + 4]
    assert np.all(util <= peak * (1 + 1e-9))  # utilised friction never above the tire's peak
    assert np.all(tr[:, TR_FZ:TR_FZ + 4] >= 0.0)
    assert np.all(np.isfinite(r.inputs))
    assert np.max(np.abs(tr[:, TR_VY])) < 40.0


def test_simulation_is_deterministic():
    (sc,) = load_scenarios("split_mu_braking")
    a, b = simulate(sc), simulate(sc)
    assert np.array_equal(a.truth, b.truth) and np.array_equal(a.inputs, b.inputs)


def test_sensor_noise_follows_the_seed():
    from dataclasses import replace

    (sc,) = load_scenarios("steady_cruise")
    sc = replace(sc, duration_s=1.0)
    a = simulate(sc)
    b = simulate(replace(sc, seed=sc.seed + 1))
    assert np.array_equal(a.truth, b.truth)  # the plant does not depend on the seed
    assert not np.array_equal(a.inputs, b.inputs)
    clean = simulate(replace(sc, noise=False))
    assert np.array_equal(clean.inputs, clean.true_inputs)
    assert np.std(a.inputs[:, IN_AX] - a.true_inputs[:, IN_AX]) > 0.01


def test_distance_based_friction_reaches_rear_wheels_one_wheelbase_later():
    (sc,) = load_scenarios("mu_step_braking")
    r = simulate(sc)
    from mufric_ecu.sim.plant import TR_MUROAD, TR_S

    mu = r.truth[:, TR_MUROAD:TR_MUROAD + 4]
    s = r.truth[:, TR_S]
    k_front = np.argmax(mu[:, 0] < 0.5)
    k_rear = np.argmax(mu[:, 2] < 0.5)
    assert k_rear > k_front
    assert s[k_rear] - s[k_front] == pytest.approx(r.vehicle.wheelbase_m, abs=0.05)
    assert load_vehicle().wheelbase_m > 2


def test_imu_lever_arm_adds_centripetal_and_tangential_terms(tmp_path):
    # the same steady turn seen by an IMU at the CG and one 1 m ahead of it: a_x differs by -r^2 x
    from mufric_ecu.config.inputs import IN_AX as AX
    from mufric_ecu.resources import data_dir

    text = (data_dir("vehicles") / "bmw_320i.yaml").read_text().replace(
        "imu_position_m: [0.0, 0.0, 0.0]", "imu_position_m: [1.0, 0.0, 0.0]")
    vfile = tmp_path / "v.yaml"
    vfile.write_text(text)
    scen = tmp_path / "s.yaml"
    scen.write_text("duration_s: 5\ninitial: {speed_kmh: 50}\ndriver: {speed_kmh: 50, steer_wheel_deg: 30, "
                    "steer_ramp_s: 1}\nsensors: {noise: false}\n")
    (sc,) = load_scenarios(scen)
    at_cg = simulate(sc, load_vehicle())
    ahead = simulate(sc, load_vehicle(vfile))
    r = at_cg.truth[-1, TR_R]
    assert abs(r) > 0.1
    d = ahead.true_inputs[-1, AX] - at_cg.true_inputs[-1, AX]
    assert d == pytest.approx(-r * r * 1.0, rel=0.02)


def test_select_low_rear_abs_keeps_a_split_friction_stop_straight(tmp_path):
    """Split friction (left 0.9, right 0.2), full ABS braking: with the rear brakes released by the wheel that
    slips more (select-low, the default) both rear torques stay equal and the car stops nearly straight;
    each rear wheel on its own spins it."""
    from mufric_ecu.sim.plant import TR_PSI, TR_TORQUE

    text = ("duration_s: 4\ninitial: {speed_kmh: 80}\nroad: {left: 0.9, right: 0.2}\n"
            "driver: {brake_torque_nm: [[0.5, 0], [0.7, 6000]], abs: true}\n")
    low = _sim(tmp_path, text)
    alone = _sim(tmp_path, text, {"abs_rear_select_low": 0.0}, name="alone.yaml")
    rl, rr = low.truth[:, TR_TORQUE + 2], low.truth[:, TR_TORQUE + 3]
    assert np.max(np.abs(rl - rr)) < 1e-6 * np.max(np.abs(rl))
    assert np.max(np.abs(low.truth[:, TR_PSI])) < math.radians(15)
    assert np.max(np.abs(alone.truth[:, TR_PSI])) > math.radians(45)
