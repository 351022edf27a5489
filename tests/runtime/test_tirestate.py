"""The tire-state file (runtime/tirestate.py): a round trip; a missing file is the prior without a word; a corrupt,
foreign or implausible one is ignored with exactly one log line and leaves the state at its prior; the service
loads it at start and writes it at shutdown."""

import json
import logging

import numpy as np
import pytest

from mufric_ecu.estimation import layout as L
from mufric_ecu.runtime import tirestate as T

VEH = ("bmw_320i", "ab" * 32)
V0 = 0.35 ** 2  # tire_id_prior_sd squared
PRIOR = (V0, 2)  # the prior's variance, rear-driven
A, B = L.TID_LEARNED
N = L.N_TID_PAR


def _learned_state():
    tid = L.new_state(0.01, V0).tire_id
    tid[L.TID_TH:L.TID_TH + N] = (1.0, 1.32, -0.015, -0.02)
    tid[L.TID_P:L.TID_P + N * N] = np.diag([V0, 2.5e-4, 1e-6, 1e-6]).ravel()
    tid[L.TID_UPDATES] = 500
    return tid


def test_round_trip(tmp_path):
    p = tmp_path / "tire_state.json"
    src = _learned_state()
    T.save(p, src[A:B], *VEH)
    dst = L.new_state(0.01, V0).tire_id
    assert T.load(p, dst, *VEH, *PRIOR)
    assert np.array_equal(dst[A:B], src[A:B])
    assert not p.with_name(p.name + ".tmp").exists()


def test_missing_file_is_the_prior_silently(tmp_path, caplog):
    dst = L.new_state(0.01, 0.1).tire_id
    before = dst.copy()
    with caplog.at_level(logging.INFO):
        assert not T.load(tmp_path / "none.json", dst, *VEH, *PRIOR)
    assert not caplog.records and np.array_equal(dst, before, equal_nan=True)


def _doc(tmp_path):
    p = tmp_path / "tire_state.json"
    T.save(p, _learned_state()[A:B], *VEH)
    return p, json.loads(p.read_text())


def _with(d, i, x):
    v = list(d["learned"])
    v[i] = x
    return json.dumps(_resign({**d, "learned": v}))


def _resign(d):
    d["sha256"] = T._digest(d)
    return d


@pytest.mark.parametrize("corrupt, why", [
    (lambda d: "not json {", "unreadable"),
    (lambda d: b"\xff\xfe\x00garbage", "unreadable"),
    (lambda d: json.dumps([1, 2, 3]), "not a JSON object"),
    (lambda d: json.dumps({**d, "learned": [9.0] + d["learned"][1:]}), "checksum"),  # edited, not re-signed
    (lambda d: json.dumps(_resign({**d, "version": 2})), "version 2"),
    (lambda d: json.dumps(_resign({**d, "vehicle_sha256": "cd" * 32})), "learned on vehicle"),
    (lambda d: json.dumps(_resign({**d, "vehicle": "other_car"})), "learned on vehicle"),
    (lambda d: json.dumps(_resign({**d, "learned": d["learned"][:5]})), "finite numbers"),
    (lambda d: json.dumps(_resign({**d, "learned": [float("nan")] + d["learned"][1:]})), "finite numbers"),
    (lambda d: _with(d, 1, 9.0), "outside"),
    (lambda d: _with(d, 1, 0.3), "outside"),  # below what the step would use
    (lambda d: _with(d, N + N + 1, 0.0), "variances"),  # a zero variance: it would never learn again
    (lambda d: _with(d, N + N + 1, 1e300), "variances"),
    (lambda d: _with(d, 0, 1.2), "rolling axle"),  # the rolling front is never learned
    (lambda d: _with(d, N + 1, 1e-6), "positive definite"),  # not symmetric
    (lambda d: json.dumps(_resign({**d, "version": True})), "version True"),
    (lambda d: _with(d, 1, True), "finite numbers"),
    (lambda d: json.dumps(_resign({**d, "learned": [10 ** 400] + d["learned"][1:]})), "unreadable"),
    (lambda d: "[" * 100000 + "]" * 100000, "unreadable"),  # nesting beyond the parser's recursion
])
def test_a_bad_file_is_ignored_with_one_log_line(tmp_path, caplog, corrupt, why):
    p, d = _doc(tmp_path)
    content = corrupt(d)
    (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
    dst = L.new_state(0.01, V0).tire_id
    before = dst.copy()
    with caplog.at_level(logging.INFO):
        assert not T.load(p, dst, *VEH, *PRIOR)
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 1 and caplog.records[0].levelno == logging.WARNING, msgs
    assert why in msgs[0] and str(p) in msgs[0] and "prior" in msgs[0]
    assert np.array_equal(dst, before, equal_nan=True)


def test_the_service_loads_at_start_and_saves_at_shutdown(tmp_path, monkeypatch, caplog):
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig

    monkeypatch.setenv("STATE_DIRECTORY", str(tmp_path))
    svc = Service(ServiceConfig(bus="virtual:tirestate", profile="native", vehicle="bmw_320i"))
    v = svc.vehicle
    p = tmp_path / T.FILE_NAME
    T.save(p, _learned_state()[A:B], v.name, v.sha256)
    with caplog.at_level(logging.INFO, logger="mufric_ecu.runtime.tirestate"):
        svc.start()
    assert any("tire state loaded" in r.getMessage() for r in caplog.records)
    tid = svc.cycle.est.state.tire_id
    assert tid[L.TID_TH + 1] == 1.32  # into the cycle's own state (the arena)
    tid[L.TID_TH + 1] = 1.25  # as if it had learned more
    tid[L.TID_UPDATES] += 1
    svc.run(max_cycles=20)  # ends with shutdown()
    d = json.loads(p.read_text())
    assert d["learned"][1] == 1.25 and d["vehicle_sha256"] == v.sha256


def test_a_directory_in_its_place_or_an_unreadable_one_is_one_log_line(tmp_path, caplog):
    (tmp_path / "d").mkdir()
    dst = L.new_state(0.01, V0).tire_id
    with caplog.at_level(logging.INFO):
        assert not T.load(tmp_path / "d", dst, *VEH, *PRIOR)
    assert len(caplog.records) == 1 and "unreadable" in caplog.records[0].getMessage()


def test_the_keeper_snapshots_in_the_loop_and_writes_from_its_thread(tmp_path):
    """The writer thread asks, the loop's poll() copies between cycles, the thread writes; nothing new: no write."""
    import time

    tid = _learned_state()
    p = tmp_path / T.FILE_NAME
    k = T.TireStateKeeper(p, tid, *VEH, *PRIOR, every_s=0.05)
    k.start()
    t0 = time.monotonic()
    while not p.exists() and time.monotonic() - t0 < 10.0:
        k.poll()  # the loop, between cycles
        time.sleep(0.005)
    assert p.exists(), "the keeper never wrote"
    first = p.stat().st_mtime_ns
    tid[L.TID_TH + 1] = 1.28  # learned more
    tid[L.TID_UPDATES] += 1
    t0 = time.monotonic()
    while json.loads(p.read_text())["learned"][1] != 1.28 and time.monotonic() - t0 < 10.0:
        k.poll()
        time.sleep(0.005)
    k.stop()
    d = json.loads(p.read_text())
    assert d["learned"][1] == 1.28 and p.stat().st_mtime_ns >= first
    dst = L.new_state(0.01, V0).tire_id
    assert T.load(p, dst, *VEH, *PRIOR) and dst[L.TID_TH + 1] == 1.28


def test_tire_state_off_keeps_nothing(tmp_path, monkeypatch):
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig

    monkeypatch.setenv("STATE_DIRECTORY", str(tmp_path))
    svc = Service(ServiceConfig(bus="virtual:tirestate-off", profile="native", vehicle="bmw_320i", tire_state="off"))
    assert svc.tire_state is None
    monkeypatch.delenv("STATE_DIRECTORY")
    assert Service(ServiceConfig(bus="virtual:tirestate-none", profile="native", vehicle="bmw_320i")).tire_state is None
