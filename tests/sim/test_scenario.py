"""Scenario YAML: the library loads; malformed files fail with file:line; grids expand."""

import numpy as np
import pytest

from mufric_ecu.errors import ConfigError
from mufric_ecu.sim.scenario import list_scenarios, load_scenarios


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_shipped_scenario_loads():
    names = list_scenarios()
    assert {"song_t3_7", "sixdof_60kmh_braking", "split_mu_braking", "iso3888_mu04", "steady_cruise"} <= set(names)
    for n in names:
        runs = load_scenarios(n)
        assert runs and all(r.duration_s > 0 for r in runs)


def test_song_table2_grid_has_every_combination():
    runs = load_scenarios("song_t2_grid")
    assert len(runs) == 4 * 7 * 3 * 3
    combos = {(r.road_mu[0].y[0], r.steer_wheel_deg.y[0], r.torque_per_wheel_nm.y[0], r.speed0_kmh) for r in runs}
    assert len(combos) == len(runs)
    assert {c[0] for c in combos} == {0.2, 0.5, 0.7, 0.9}
    assert len({r.name for r in runs}) == len(runs)


def test_breakpoints_steps_and_sides(tmp_path):
    p = _write(tmp_path, "duration_s: 2\nroad: {along: distance, left: [[0, 0.8], [10, 0.8], [10, 0.2]], right: 0.5}\n")
    (sc,) = load_scenarios(p)
    fl, fr, rl, rr = sc.road_mu
    assert fl == rl and fr == rr
    assert fl.sample([9.0, 11.0]).tolist() == pytest.approx([0.8, 0.2])
    assert fr.sample([0.0, 100.0]).tolist() == [0.5, 0.5]
    assert sc.road_along == "distance"


@pytest.mark.parametrize("text, needle", [
    ("duration_s: 2\ncolour: red\n", ":2: unknown key 'colour'"),
    ("road: {mu: 0.5}\n", "missing required key 'duration_s'"),
    ("duration_s: 2\nroad: {mu: 3.0}\n", ":2: 'mu' = 3.0 out of range"),
    ("duration_s: 2\nroad: {mu: [[0, 0.5], [-1, 0.4]]}\n", "must not go back"),
    ("duration_s: 2\nroad: {mu: [[0, 0.5, 1]]}\n", "each breakpoint must be [x, value]"),
    ("duration_s: 2\nroad: {mu: 0.5, left: 0.3}\n", "not both"),
    ("duration_s: 2\nroad: {left: 0.3}\n", "but not right"),
    ("duration_s: 2\ndriver: {path: figure_eight}\n", "unknown path 'figure_eight'"),
    ("duration_s: 2\ndriver: {steer_wheel_deg: 10, path: iso3888_1}\n", "give one of"),
    ("duration_s: 2\ndriver: {abs: maybe}\n", "'abs' must be true or false"),
    ("duration_s: 2\ngrid: {road.mu: []}\n", "non-empty list"),
    ("duration_s: 2\nsensors: {torque_gain: [1.0, 1.1]}\n", "torque_gain must be a number or four numbers"),
    ("duration_s: 2\nsensors: {torque_gain: 0}\n", "each in [0.1, 10]"),
])
def test_bad_scenarios_name_file_and_line(tmp_path, text, needle):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_scenarios(p)
    assert needle in str(e.value) and str(p) in str(e.value)


def test_torque_gain_scales_the_reported_wheel_torques(tmp_path):
    """sensors.torque_gain: a brake-pressure estimate's pad-friction error, per wheel; the plant's torque is
    the truth, the reported one (the trace's) is scaled."""
    import numpy as np

    from mufric_ecu.config.inputs import IN_TQ_FL
    from mufric_ecu.sim.plant import TR_TORQUE
    from mufric_ecu.sim.run import simulate

    p = _write(tmp_path, "duration_s: 1\ninitial: {speed_kmh: 50}\nsensors: {torque_gain: [0.8, 1.0, 1.0, 1.25]}\n"
                         "driver: {brake_torque_nm: [[0.2, 0], [0.3, 2000]]}\n")
    (sc,) = load_scenarios(p)
    assert sc.torque_gain == (0.8, 1.0, 1.0, 1.25)
    r = simulate(sc)
    tq_true = r.truth[:, TR_TORQUE:TR_TORQUE + 4]
    assert np.abs(tq_true[500:]).min() > 100.0  # braking
    assert r.inputs[:, IN_TQ_FL:IN_TQ_FL + 4] == pytest.approx(tq_true * np.array([0.8, 1.0, 1.0, 1.25]))


def test_a_lead_in_cruises_first_and_shifts_the_manoeuvre_and_the_road(tmp_path):
    """lead_in_s: the car cruises at its initial speed (speed held, straight, no torque) before the manoeuvre,
    whose driver inputs are then those of the same scenario without it, shifted; a road along time or distance
    counts from the lead-in's end."""
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.sim.driver import driver_inputs
    from mufric_ecu.sim.params import plant_params
    from mufric_ecu.sim.run import road_tables

    body = ("duration_s: 2\nroad: {along: %s, mu: [[0, 0.8], [1, 0.8], [1, 0.2]]}\n"
            "driver: {torque_per_wheel_nm: 150, steer_wheel_deg: 90, steer_ramp_s: 0.3, "
            "brake_torque_nm: [[0.5, 0], [0.7, 3000]]}\n")
    p = plant_params(load_vehicle())
    for along in ("time", "distance"):
        (plain,) = load_scenarios(_write(tmp_path, "initial: {speed_kmh: 72}\n" + body % along))
        (led,) = load_scenarios(_write(tmp_path, "initial: {speed_kmh: 72, lead_in_s: 0.5}\n" + body % along))
        assert led.n_samples == plain.n_samples + 500
        a, b = driver_inputs(plain, p), driver_inputs(led, p)
        steer, speed, drive, brake = b[:4]
        assert np.all(steer[:500] == 0.0) and np.all(drive[:500] == 0.0) and np.all(brake[:500] == 0.0)
        assert np.all(speed[:500] == pytest.approx(20.0))
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_allclose(y[500:], x, rtol=1e-9, atol=1e-12)  # t - lead_in rounds
        shift = 0.5 if along == "time" else 20.0 * 0.5
        np.testing.assert_allclose(road_tables(led)[1], road_tables(plain)[1] + shift)


def test_a_lead_in_shifts_per_wheel_roads_of_different_lengths_alike(tmp_path):
    """Per-wheel tables of different lengths are padded to one length: the padding follows the shifted table
    (an unshifted pad once read the left wheels 0.2 at 25 m of a road that is 0.9 there)."""
    from mufric_ecu.sim.run import road_tables

    text = ("initial: {speed_kmh: 72, lead_in_s: 1}\nduration_s: 2\n"
            "road: {along: distance, left: [[0, 0.9], [30, 0.9], [30, 0.2], [60, 0.2]], right: 0.5}\n")
    (sc,) = load_scenarios(_write(tmp_path, text))
    _, xs, ys = road_tables(sc)
    assert np.all(np.diff(xs, axis=1) > 0)  # every wheel's x still increasing
    for i in range(4):
        assert np.interp(25.0, xs[i], ys[i]) == pytest.approx(0.9 if i in (0, 2) else 0.5)
