"""CommonRoad's multi-body model as the simulator's second plant (sim/commonroad.py): agreement with our plant,
per-wheel friction, the truth's conventions, drawn plants, errors."""

import dataclasses

import numpy as np
import pytest
import vehiclemodels  # noqa: E402, F401  (a test extra, pyproject [test]: absent, the install is broken)

from mufric_ecu.config.inputs import IN_AY, IN_STEER_DEG, IN_TQ_FL, IN_W_FL, IN_YAW_RATE  # noqa: E402
from mufric_ecu.config.vehicle import load_vehicle  # noqa: E402
from mufric_ecu.errors import ConfigError  # noqa: E402
from mufric_ecu.sim.commonroad import (  # noqa: E402
    COMBINED_SLIP_EXCESS,
    G_THEIRS,
    combined_slip_excess,
    simulate_commonroad,
    their_parameters,
)
from mufric_ecu.sim.params import plant_params  # noqa: E402
from mufric_ecu.sim.plant import (  # noqa: E402
    N_TRUTH,
    TR_ALPHA,
    TR_AY,
    TR_DELTA,
    TR_FX,
    TR_FY,
    TR_FZ,
    TR_MUROAD,
    TR_MUUTIL,
    TR_MUX,
    TR_MUY,
    TR_PHI,
    TR_R,
    TR_SLIP,
    TR_THETA,
    TR_TORQUE,
    TR_VX,
)
from mufric_ecu.sim.randomize import _ld, draw_plant  # noqa: E402
from mufric_ecu.sim.run import simulate  # noqa: E402
from mufric_ecu.sim.scenario import load_scenarios, scenario_from_dict  # noqa: E402
from mufric_ecu.sim.tire import BMW_320I_TIRE  # noqa: E402

MU = BMW_320I_TIRE["p_dx1"]  # lambda_mu = 1: both plants on the shipped curves
FL, FR, RL, RR = range(4)
# RMS difference to our plant as a fraction of the quantity's range over both runs (as sim/crosscheck.py);
# measured: v_x 0.27 %, wheel speeds 0.39 %, yaw rate 1.9 %, a_y 2.0 % (the worse of the two runs)
BOUNDS = {"vx": 0.01, "wheel_speeds": 0.01, "yaw_rate": 0.05, "ay": 0.05}
CASES = {
    # straight ABS braking from 90 km/h to a stop (and standstill), driver keeps the wheel straight
    "straight_braking": {"duration_s": 4.5, "initial": {"speed_kmh": 90},
                         "driver": {"steer_wheel_deg": 0.0, "brake_torque_nm": [[0.5, 0], [0.7, 3000]], "abs": True}},
    # steady left turn at 54 km/h held by the speed controller, a_y about 3.4 m/s^2
    "steady_cornering": {"duration_s": 6.0, "initial": {"speed_kmh": 54},
                         "driver": {"speed_kmh": 54, "steer_wheel_deg": 36.0, "steer_ramp_s": 1.0}},
}


def _scenario(name, d, mu=MU):
    d = dict(d, name=name, road={"mu": mu}, sensors={"noise": False})
    return scenario_from_dict(_ld(d, f"<test {name}>"), name)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bmw_320i")


@pytest.fixture(scope="module")
def runs(vehicle):
    """Per case: (CommonRoad's result, ours without drag and rolling resistance: their model has neither)."""
    out = {}
    for name, d in CASES.items():
        sc = _scenario(name, d)
        out[name] = (simulate_commonroad(sc, vehicle),
                     simulate(sc, vehicle, plant_overrides={"drag_area_m2": 0.0, "rolling_resistance": 0.0}))
    return out


def _signals(res):
    return {"vx": res.truth[:, TR_VX], "yaw_rate": res.truth[:, TR_R], "ay": res.truth[:, TR_AY],
            "wheel_speeds": res.true_inputs[:, IN_W_FL:IN_W_FL + 4]}


def test_the_shipped_car_is_their_parameter_set_2(vehicle):
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    theirs, ours = parameters_vehicle2(), their_parameters(plant_params(vehicle))
    for k in ("m", "m_s", "m_uf", "m_ur", "a", "b", "T_f", "T_r", "h_s", "R_w", "I_Phi_s", "I_y_s", "I_z", "K_sf",
              "K_sr", "K_sdf", "K_sdr", "K_tsf", "K_tsr", "K_zt", "I_y_w", "T_sb", "T_se"):
        assert getattr(ours, k) == pytest.approx(getattr(theirs, k), rel=1e-4), k


def test_result_has_the_simulators_shape(runs):
    cr, ours = runs["steady_cornering"]
    assert cr.truth.shape == ours.truth.shape == (ours.truth.shape[0], N_TRUTH)
    assert cr.true_inputs.shape == cr.inputs.shape == ours.true_inputs.shape
    assert np.all(np.isfinite(cr.truth)) and cr.plant_s > 0.0
    np.testing.assert_array_equal(cr.inputs, cr.true_inputs)  # noise off, torque gain 1


def test_agreement_with_our_plant(runs):
    sig = {c: (_signals(cr), _signals(ours)) for c, (cr, ours) in runs.items()}
    for q, bound in BOUNDS.items():
        span = max(np.ptp(o[q]) for _, o in sig.values())
        for case, (c, o) in sig.items():
            rms = float(np.sqrt(np.mean((c[q] - o[q]) ** 2)))
            assert rms / span <= bound, f"{case} {q}: RMS {rms:.4g} = {100 * rms / span:.2f} % of the range {span:.4g}"


def test_the_cases_exercise_what_they_claim(runs):
    brk, _ = runs["straight_braking"]
    cor, _ = runs["steady_cornering"]
    assert np.ptp(brk.truth[:, TR_VX]) > 20.0
    assert cor.truth[-1000:, TR_AY].mean() > 3.0


def test_braking_to_a_stop_stays_stopped(runs):
    cr, _ = runs["straight_braking"]
    vx = cr.truth[:, TR_VX]
    w = cr.true_inputs[:, IN_W_FL:IN_W_FL + 4]
    stop = int(np.argmax(vx == 0.0))
    assert stop > 0 and cr.truth.shape[0] - stop > 300  # stopped, and held at rest for the rest of the run
    assert np.all(vx[stop:] == 0.0) and np.all(w[stop:] == 0.0)
    assert np.all(w >= 0.0) and np.all(vx >= 0.0)


def test_split_friction_each_wheel_on_its_own_road(vehicle):
    sc = load_scenarios("split_mu_braking")[0]  # left 0.9, right 0.2, ABS braking
    cr = simulate_commonroad(sc, vehicle)
    tr = cr.truth
    np.testing.assert_array_equal(tr[:, TR_MUROAD + FR], 0.2)
    np.testing.assert_array_equal(tr[:, TR_MUROAD + FL], 0.9)
    braking = (tr[:, TR_TORQUE + FL] < -100.0) & (tr[:, TR_VX] > 1.0)
    assert braking.sum() > 3000
    util = tr[braking, TR_MUUTIL:TR_MUUTIL + 4]
    peak = tr[braking, TR_MUX:TR_MUX + 4]
    low, high = [FR, RR], [FL, RL]
    # their combined-slip forces are not capped: beyond the peak by at most the measured excess, but no further
    assert np.all(util[:, low] <= peak[:, low] * (1.0 + COMBINED_SLIP_EXCESS[0.2]))
    assert np.all(util[:, high] <= peak[:, high] * (1.0 + COMBINED_SLIP_EXCESS[0.9]))
    assert util[:, low].max() > 0.18  # the low side is at its limit (ABS), not idle
    assert util[:, low].mean() < 0.4 * util[:, high].mean()  # and clearly below the high side


def test_the_documented_excess_is_what_their_tire_does():
    got, _ = combined_slip_excess(0.2)
    assert COMBINED_SLIP_EXCESS[0.2] - 0.005 <= got <= COMBINED_SLIP_EXCESS[0.2] + 0.005


def test_truth_consistency(runs, vehicle):
    cr, ours = runs["steady_cornering"]
    tr = cr.truth
    fx, fy, fz = tr[:, TR_FX:TR_FX + 4], tr[:, TR_FY:TR_FY + 4], tr[:, TR_FZ:TR_FZ + 4]
    np.testing.assert_allclose(tr[:, TR_MUUTIL:TR_MUUTIL + 4], np.hypot(fx, fy) / fz, rtol=1e-12)
    np.testing.assert_array_equal(tr[:, TR_MUX:TR_MUX + 4], tr[:, TR_MUROAD:TR_MUROAD + 4])
    np.testing.assert_allclose(tr[:, TR_MUY:TR_MUY + 4], MU * BMW_320I_TIRE["p_dy1"] / BMW_320I_TIRE["p_dx1"])
    # a left turn (positive steering): wheel order and signs as our plant's
    st = slice(-2000, None)
    assert tr[st, TR_AY].min() > 2.0 and tr[st, TR_R].min() > 0.1 and tr[st, TR_DELTA].min() > 0.0
    assert np.all(fy[st] > 0.0) and np.all(tr[st, TR_ALPHA:TR_ALPHA + 4] > 0.0)
    assert np.all(fz[st, FR] > fz[st, FL] + 1000.0) and np.all(fz[st, RR] > fz[st, RL] + 1000.0)
    w = cr.true_inputs[st, IN_W_FL:IN_W_FL + 4]
    assert np.all(w[:, FR] > w[:, FL]) and np.all(w[:, RR] > w[:, RL])  # the outer wheels roll the longer path
    assert np.all(np.sign(tr[st, TR_PHI]) == np.sign(ours.truth[st, TR_PHI]))  # right side down
    # true inputs: IMU at the CG, steering wheel through the ratio
    np.testing.assert_allclose(cr.true_inputs[st, IN_YAW_RATE], tr[st, TR_R], atol=1e-3)
    phi = tr[st, TR_PHI]  # the specific force carries gravity's share along the rolled body's y axis
    np.testing.assert_allclose(cr.true_inputs[st, IN_AY], np.cos(phi) * tr[st, TR_AY] + np.sin(phi) * G_THEIRS,
                               atol=0.1)
    np.testing.assert_allclose(cr.true_inputs[:, IN_STEER_DEG], np.degrees(tr[:, TR_DELTA]) * vehicle.steering_ratio)


def test_braking_signs(runs):
    cr, _ = runs["straight_braking"]
    tr = cr.truth
    k = (tr[:, TR_TORQUE + FL] < -500.0) & (tr[:, TR_VX] > 2.0)
    assert k.sum() > 2000
    assert np.all(tr[k, TR_SLIP:TR_SLIP + 4] < 0.0) and np.all(tr[k, TR_FX:TR_FX + 4] < 0.0)
    assert np.all(tr[k, TR_THETA] > 0.0)  # nose down (ISO)
    np.testing.assert_array_equal(cr.true_inputs[:, IN_TQ_FL:IN_TQ_FL + 4], tr[:, TR_TORQUE:TR_TORQUE + 4])
    assert np.all(tr[k, TR_FZ + FL] > tr[k, TR_FZ + RL])  # load moves forward


def _front_slip_stiffness(res):
    """(F_x / F_z) / slip of the front wheels over the steady part of a light stop (per unit load)."""
    tr = res.truth
    k = (tr[:, TR_TORQUE + FL] < -200.0) & (tr[:, TR_VX] > 8.0)
    k[: int(np.argmax(k)) + 300] = False  # the brake ramp and the pitch transient
    fxz = tr[k, TR_FX:TR_FX + 2] / tr[k, TR_FZ:TR_FZ + 2]
    return float(np.median(fxz / tr[k, TR_SLIP:TR_SLIP + 2]))


def test_a_draw_changes_the_car(vehicle):
    draws = [draw_plant(s, BMW_320I_TIRE, "commonroad") for s in range(100)]
    stiff = max(draws, key=lambda d: d.factors["stiffness_x_front"])
    soft = min(draws, key=lambda d: d.factors["stiffness_x_front"])
    assert stiff.factors["stiffness_x_front"] > 1.4 and soft.factors["stiffness_x_front"] < 0.7
    sc = _scenario("light_stop", {"duration_s": 2.5, "initial": {"speed_kmh": 72},
                                  "driver": {"steer_wheel_deg": 0.0, "brake_torque_nm": [[0.2, 0], [0.4, 800]]}})
    k_nominal = _front_slip_stiffness(simulate_commonroad(sc, vehicle))
    assert 0.9 * BMW_320I_TIRE["p_kx1"] < k_nominal < 1.05 * BMW_320I_TIRE["p_kx1"]
    for d in (stiff, soft):
        res = simulate_commonroad(sc, vehicle, d)
        ratio = _front_slip_stiffness(res) / k_nominal
        f = d.factors["stiffness_x_front"]
        assert 0.85 * f < ratio < 1.1 * f, f"seed {d.seed}: front slip stiffness x{ratio:.3f}, drawn x{f:.3f}"
        # the same car as our plant of the draw: its mass carried by the tires at the start
        m = vehicle.mass_kg * d.factors["mass"]
        assert res.truth[0, TR_FZ:TR_FZ + 4].sum() == pytest.approx(m * G_THEIRS, rel=2e-3)
        w0 = res.true_inputs[0, IN_W_FL]
        assert w0 == pytest.approx(20.0 / (vehicle.rolling_radius_m * d.factors["rolling_radius"]), rel=2e-3)


def test_a_diverging_run_raises_config_error(vehicle):
    # a front damper of 1e6 N s/m: the unsprung heave's time constant (30 us) is far below the 1 ms step
    stiff = dataclasses.replace(vehicle, plant={"damper_front_nspm": 1e6})
    with pytest.raises(ConfigError, match="diverged"):
        simulate_commonroad(_scenario("stiff", {"duration_s": 0.5, "initial": {"speed_kmh": 50}}), stiff)


def test_a_spin_ends_the_run_there_or_fails_it_when_early(vehicle, monkeypatch):
    # power oversteer on snow, no TCS: the car spins until a wheel moves sideways, where their slip is undefined
    sc = _scenario("spin", {"duration_s": 2.5, "initial": {"speed_kmh": 50},
                            "driver": {"steer_wheel_deg": 60.0, "drive_torque_nm": [[0.0, 0], [0.2, 3000]]}}, mu=0.3)
    res = simulate_commonroad(sc, vehicle)
    assert "the car spun" in res.note
    n = res.truth.shape[0]
    assert 1000 <= n < sc.n_samples and res.inputs.shape[0] == n and res.t_ns.shape[0] == n
    assert np.all(np.isfinite(res.truth))
    # the same spin inside the first second of the manoeuvre: no run to speak of
    early = _scenario("spin", {"duration_s": 2.5, "initial": {"speed_kmh": 50},
                               "driver": {"steer_wheel_deg": 60.0, "drive_torque_nm": [[0.0, 0], [0.2, 3000]]}},
                      mu=0.3)
    from mufric_ecu.sim import commonroad as cr

    monkeypatch.setattr(cr, "MIN_TRUNCATED_S", n * 1e-3 + 0.1)
    with pytest.raises(ConfigError, match="the car spun"):
        simulate_commonroad(early, vehicle)


def test_a_load_dependent_friction_is_refused(vehicle):
    v = dataclasses.replace(vehicle, plant={"tire": {"p_dx2": -0.1}})
    with pytest.raises(ConfigError, match="p_dx2"):
        simulate_commonroad(_scenario("x", {"duration_s": 0.1}), v)


def test_wheel_speeds_and_torques_per_wheel_in_our_order(vehicle):
    # drive torque on the rear axle only (rwd): our rl, rr carry it, their LR, RR
    sc = _scenario("drive", {"duration_s": 1.0, "initial": {"speed_kmh": 36},
                             "driver": {"steer_wheel_deg": 0.0, "drive_torque_nm": [[0.1, 0], [0.3, 600]]}})
    res = simulate_commonroad(sc, vehicle)
    tq = res.truth[-1, TR_TORQUE:TR_TORQUE + 4]
    assert tq[FL] == tq[FR] == 0.0 and tq[RL] == pytest.approx(300.0) and tq[RR] == pytest.approx(300.0)
    slip = res.truth[-1, TR_SLIP:TR_SLIP + 4]
    assert slip[RL] > 0.0 and slip[RR] > 0.0 and abs(slip[FL]) < 0.2 * slip[RL]
