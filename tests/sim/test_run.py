"""Simulated traces: frames decode (with cantools, independently of our codec) to the sensor values,
at the profile's rates, on the truth file's clock; the committed fixtures regenerate identically."""

import json

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import frame_fields
from mufric_ecu.config.inputs import INPUT_INDEX
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.sim import fixtures
from mufric_ecu.sim.run import T0_NS, simulate, write_outputs
from mufric_ecu.sim.scenario import load_scenarios
from mufric_ecu.sim.truth import PER_WHEEL, VEHICLE, WHEELS, load_truth


def _scenario(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    (sc,) = load_scenarios(p)
    return sc


def _decoded(trace_path, profile):
    """{frame id: [(t_ns, {logical input: value})]} via cantools."""
    by_id = {profile.message(m.name).frame_id: profile.message(m.name) for m in profile.messages}
    tr = read_candump(trace_path, strict=True)
    out = {}
    for i in range(tr.n):
        ident, data, fd, *_ = frame_fields(tr.frames.rows[i])
        msg = by_id[ident]
        d = msg.decode(data, decode_choices=False)
        vals = {im.name: float(d[im.signal]) * im.k + im.c for im in profile.inputs
                if im is not None and im.message == msg.name}
        out.setdefault(ident, []).append((int(tr.frames.t_ns[i]), fd, vals))
    return out


def test_native_trace_carries_the_sensor_values_on_the_truth_clock(tmp_path):
    sc = _scenario(tmp_path, "duration_s: 1\ninitial: {speed_kmh: 50}\nroad: {mu: 0.6}\n"
                             "driver: {steer_sine: {amplitude_deg: 40, frequency_hz: 1}}\n")
    v = load_vehicle()
    prof = load_profile("native", v)
    res = simulate(sc, v)
    info = write_outputs(res, prof, tmp_path / "run.log.gz")
    frames = _decoded(tmp_path / "run.log.gz", prof)
    assert sorted(frames) == [0x100, 0x101] and all(len(f) == 1000 for f in frames.values())
    truth, meta = load_truth(info["truth"])
    assert truth["t"][0] == T0_NS / 1e9 and len(truth["t"]) == 1000
    for k, (t_ns, fd, vals) in enumerate(frames[0x100]):
        assert fd
        assert abs(t_ns / 1e9 - truth["t"][k]) < 1e-3  # stamped in the sample's own millisecond
        u = res.inputs[k]
        for name in ("ax", "ay", "yaw_rate", "w_fl", "steer_wheel_deg"):
            # the DBC's resolution: Ax 0.002 m/s^2, wheel 0.01 rad/s, steering 0.05 deg, yaw 0.0001 rad/s
            assert vals[name] == pytest.approx(u[INPUT_INDEX[name]], abs=0.026)
    for key in ["vx", "vy", "yaw_rate"] + [f"{q}_{w}" for q in PER_WHEEL for w in WHEELS] + list(VEHICLE):
        assert key in truth and truth[key].shape == (1000,)
    assert truth["mu_peak_x_fl"][0] == pytest.approx(0.6)
    assert meta["vehicle"] == "bmw_320i" and meta["profile"] == "native" and meta["seed"] == sc.seed
    assert json.loads(json.dumps(meta)) == meta


def test_production_profile_rates_and_classic_frames(tmp_path):
    sc = _scenario(tmp_path, "duration_s: 1\ninitial: {speed_kmh: 40}\n")
    v = load_vehicle("ford_fusion_2017")
    prof = load_profile("ford_fusion_2017", v)
    res = simulate(sc, v)
    write_outputs(res, prof, tmp_path / "ford.log")
    frames = _decoded(tmp_path / "ford.log", prof)
    assert len(frames[0x91]) == len(frames[0x92]) == len(frames[0x217]) == 100  # 100 Hz
    assert len(frames[0x76]) == 50  # steering at 50 Hz
    assert not any(fd for f in frames.values() for _, fd, _ in f)
    dt = np.diff([t for t, _, _ in frames[0x217]]) / 1e6
    assert np.all(np.abs(dt - 10.0) < 0.05)
    # wheel speeds as the car would report them: v / R of the simulated car
    w = [vals["w_rl"] for _, _, vals in frames[0x217]]
    assert np.median(w) == pytest.approx(40 / 3.6 / v.rolling_radius_m, rel=0.01)


def test_our_decoder_accepts_every_simulated_frame(tmp_path):
    from mufric_ecu.cli.main import main

    sc = _scenario(tmp_path, "duration_s: 0.5\ninitial: {speed_kmh: 30}\n")
    for name in ("native", "ford_fusion_2017", "bosch_mm5_abs"):
        v = load_vehicle("ford_fusion_2017" if name == "ford_fusion_2017" else "bmw_320i")
        write_outputs(simulate(sc, v), load_profile(name, v), tmp_path / f"{name}.log")
        out = tmp_path / f"{name}.csv"
        assert main(["decode", str(tmp_path / f"{name}.log"), "--profile", name, "-o", str(out)]) == 0
        rows = out.read_text().splitlines()
        n = read_candump(tmp_path / f"{name}.log").n
        assert len(rows) - 1 == n  # every frame passed length, counter and CRC/checksum checks


def test_committed_fixture_regenerates_identically(tmp_path):
    name = "split_mu_braking"
    assert fixtures.fixture_trace(name).is_file(), "fixtures/sim is missing: python -m mufric_ecu.sim.fixtures"
    fixtures.generate(name, tmp_path)
    assert fixtures.identical(fixtures.fixture_trace(name), tmp_path / f"{name}.log.gz") == []


def test_every_verification_scenario_is_committed():
    for name in fixtures.ALL_FIXTURES:
        assert fixtures.fixture_trace(name).is_file()
        truth, meta = load_truth(str(fixtures.fixture_trace(name)).replace(".log.gz", ".truth.npz"))
        assert meta["scenario"] == name
    total = sum(p.stat().st_size for p in fixtures.fixture_dir().iterdir())
    assert total < 38e6  # the repository carries them: 17 fixtures, the demo drive and the low-speed run, 37 MB
