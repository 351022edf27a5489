"""Training: the back-propagated Jacobian, Levenberg-Marquardt on a known function, the model file the
estimator loads, and features taken from the estimator's own step."""

import numpy as np
import pytest

from mufric_ecu.estimation.model import load_model
from mufric_ecu.estimation.tunables import estimator_config
from mufric_ecu.offline.train import _init, forward_jac, train_lm


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    theta = _init(rng)
    X = rng.uniform(-1, 1, (7, 12))
    _, J = forward_jac(theta, X)
    h = 1e-6
    num = np.empty_like(J)
    for p in range(theta.size):
        d = np.zeros_like(theta)
        d[p] = h
        num[:, p] = (forward_jac(theta + d, X, False)[0] - forward_jac(theta - d, X, False)[0]) / (2 * h)
    assert np.max(np.abs(J - num)) < 1e-6


def test_levenberg_marquardt_fits_a_smooth_function_and_stops_early():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (3000, 12))
    y = np.tanh(X[:, 0] * 1.5 - 0.5 * X[:, 3]) * 0.8
    theta, best, epochs = train_lm(X[:2000], y[:2000], X[2000:], y[2000:], seed=1, max_epochs=200)
    pred = forward_jac(theta, X[2000:], False)[0]
    assert np.mean((pred - y[2000:]) ** 2) < 1e-3
    assert best <= epochs <= 200


def test_trained_model_round_trips_through_the_estimators_loader(tmp_path):
    from mufric_ecu.estimation.model import write_model
    from mufric_ecu.kernels.mlp import mlp_forward
    from mufric_ecu.offline.train import _unpack

    rng = np.random.default_rng(2)
    theta = _init(rng)
    x_min, x_max, yr = np.full(12, -2.0), np.full(12, 3.0), (0.1, 1.1)
    write_model(tmp_path / "m.json", *_unpack(theta), x_min, x_max, yr, trained=True, vehicle="x")
    m = load_model(tmp_path / "m.json")
    assert m.trained
    x = rng.uniform(-2, 3, 12)
    xn = 2 * (x - x_min) / (x_max - x_min) - 1
    ours = (forward_jac(theta, xn[None, :], False)[0][0] + 1) / 2 * (yr[1] - yr[0]) + yr[0]
    assert mlp_forward(m.flat, 12, 10, 10, x, 0.1, np.zeros(32)) == pytest.approx(ours, rel=1e-12)


def test_features_come_from_the_estimators_step(tmp_path):
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline.train import features_of_run
    from mufric_ecu.sim.plant import TR_MUX
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.scenario import load_scenarios

    p = tmp_path / "s.yaml"
    p.write_text("duration_s: 2\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                 "driver: {torque_per_wheel_nm: 200, steer_wheel_deg: 90, steer_ramp_s: 0.3}\n")
    (sc,) = load_scenarios(p)
    v = load_vehicle()
    res = simulate(sc, v)
    X, y = features_of_run(res, v, res.truth[:, TR_MUX:TR_MUX + 4].mean(axis=1), stride=50, excited_only=False)
    assert X.shape[0] > 20 and np.all(np.isfinite(X)) and np.all(y == pytest.approx(0.5))
    k = 1000  # the row of sample 1000 (after the 0.5 s skip, every 50th)
    row = X[(k - 500) // 50]
    assert row[:4] == pytest.approx(res.inputs[k, 6:10], abs=1e-9)  # measured wheel speeds, as the step saw them
    assert row[11] == pytest.approx(res.inputs[k, 10], abs=2.0)  # steering-wheel angle (offset-corrected)
    assert row[4:8].mean() > 0  # drive torque on all wheels: traction slip on balance


def _run(tmp_path, text):
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.sim.plant import TR_MUX
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.scenario import load_scenarios

    p = tmp_path / "s.yaml"
    p.write_text(text)
    (sc,) = load_scenarios(p)
    v = load_vehicle()
    res = simulate(sc, v)
    return res, v, res.truth[:, TR_MUX:TR_MUX + 4].mean(axis=1)


def test_only_excited_samples_are_kept(tmp_path):
    from mufric_ecu.offline.train import features_of_run

    cruise = _run(tmp_path, "duration_s: 2\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                            "driver: {speed_kmh: [[0, 60], [2, 60]]}\n")
    X, _ = features_of_run(*cruise, stride=20)
    X_all, _ = features_of_run(*cruise, stride=20, excited_only=False)
    assert X.shape[0] == 0 and X_all.shape[0] > 50  # the network would learn nothing there but the mean
    braking = _run(tmp_path, "duration_s: 2\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                             "driver: {speed_kmh: [[0, 60], [2, 60]], brake_torque_nm: [[0.8, 0], [1.0, 4000]]}\n")
    X, _ = features_of_run(*braking, stride=20)
    X_all, _ = features_of_run(*braking, stride=20, excited_only=False)
    assert 0 < X.shape[0] < X_all.shape[0]  # braking is excited, the coasting before it is not


def test_a_grid_without_excitation_is_refused(tmp_path, monkeypatch):
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.errors import ConfigError
    from mufric_ecu.offline import train as tr

    p = tmp_path / "cruise.yaml"
    p.write_text("duration_s: 1.5\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n")
    with pytest.raises(ConfigError, match="no run excites"):
        tr.train(load_vehicle(), tmp_path / "m.json", scenario=str(p), log=lambda *_: None)
    assert not (tmp_path / "m.json").exists()


def test_shipped_model_is_trained_for_the_shipped_vehicle_and_reads_the_road(tmp_path):
    """The trained network on a run it never saw (friction 0.45 and 0.75 are off the training grid's
    values; braking, not Song's constant torques): within 0.1 of the road's friction where it is used."""
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.kernels.mlp import mlp_forward
    from mufric_ecu.offline.train import features_of_run

    v = load_vehicle()
    m = load_model(estimator_config(v).model_path)
    assert m.trained and m.meta["vehicle"] == v.name and m.meta["vehicle_sha256"] == v.sha256
    assert min(s["R"] for s in m.meta["stats"].values()) > 0.99
    for mu in (0.45, 0.75):
        res, _, y = _run(tmp_path, f"duration_s: 3\ninitial: {{speed_kmh: 50}}\nroad: {{mu: {mu}}}\n"
                                   "driver: {torque_per_wheel_nm: 400, steer_wheel_deg: 150, steer_ramp_s: 0.3}\n")
        X, _ = features_of_run(res, v, y, stride=10)
        pred = np.array([mlp_forward(m.flat, *m.shape, x, 0.1, np.zeros(32)) for x in X])
        pred = pred[np.isfinite(pred)]
        assert pred.size > 20
        assert np.median(np.abs(pred - mu)) < 0.1, (mu, np.median(pred))


def test_randomized_plants_give_each_run_its_own_car(tmp_path, monkeypatch):
    """With --plants randomized every grid run is simulated on its own drawn plant (the train draws, not the
    suites'); the project's plant is the same for every run."""
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.errors import ConfigError
    from mufric_ecu.offline import train as tr
    from mufric_ecu.sim import run as sim_run
    from mufric_ecu.sim.randomize import draw_plant
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    p = tmp_path / "g.yaml"
    p.write_text("duration_s: 1.2\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                 "driver: {torque_per_wheel_nm: 300, steer_wheel_deg: 90, steer_ramp_s: 0.3}\n"
                 "grid: {road.mu: [0.3, 0.6, 0.9]}\n")
    seen = []
    real = sim_run.simulate

    def spy(sc, vehicle=None, plant_overrides=None, draw=None):
        seen.append(draw)
        return real(sc, vehicle, plant_overrides, draw)

    monkeypatch.setattr(tr, "simulate", spy)
    v = load_vehicle()
    data, h_rand, _ = tr.build_dataset(v, str(p), stride=50, excited_only=False, plants="randomized")
    assert len(seen) == 3 and all(d is not None for d in seen)
    assert len({d.factors["stiffness_x_front"] for d in seen}) == 3
    assert seen[0].factors == draw_plant(0, BMW_320I_TIRE, "train").factors  # the train draws, run 0
    seen.clear()
    _, h_proj, _ = tr.build_dataset(v, str(p), stride=50, excited_only=False)
    assert seen == [None, None, None]
    assert h_rand != h_proj, "the drawn plants must change the data"
    with pytest.raises(ConfigError, match="plants"):
        tr.build_dataset(v, str(p), plants="random")
