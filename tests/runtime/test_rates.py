"""Declared against measured rates: inputs that do not come at their profile's rate are not used (their
time constants would be another rate's) and the health frame says why; real traffic at its declared rates,
gaps and jitter included, raises no such fault."""

import csv
from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.cli.main import main
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import FAULT_RATE_MISMATCH, ID_HEALTH, ID_MU_ROAD, ID_MU_WHEEL, ST_DEGRADED, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline

from .conftest import unexplained_statuses

ROOT = Path(__file__).resolve().parents[2]
DRIVE = ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz"  # 1 kHz native inputs: braking, ABS, torques


def _every(src, k, tmp_path):
    """The drive's inputs at 1/k of their rate: every k-th frame of each message, re-encoded with
    consecutive alive counters and CRCs (what a sender at that rate transmits)."""
    full, part, out = tmp_path / "full.csv", tmp_path / f"every{k}.csv", tmp_path / f"every{k}.log"
    assert main(["decode", str(src), "--profile", "native", "-o", str(full)]) == 0
    rows = list(csv.reader(full.open()))
    seen: dict[str, int] = {}
    kept = [rows[0]]
    for r in rows[1:]:
        seen[r[1]] = seen.get(r[1], 0) + 1
        if (seen[r[1]] - 1) % k == 0:
            kept.append(r)
    with part.open("w", newline="") as fh:
        csv.writer(fh).writerows(kept)
    assert main(["encode", str(part), "--profile", "native", "-o", str(out)]) == 0
    return out


def _run(trace_path, profile="native", vehicle="bmw_320i"):
    v = load_vehicle(vehicle)
    c = Cycle(load_profile(profile, v), v)
    res = replay_offline(read_candump(trace_path), c)
    assert res.outputs is not None
    return decode_outputs(res.outputs), c


def _usable(table):
    cols = {n: i for i, n in enumerate(table.columns)}
    wheel = table.values[table.ids == ID_MU_WHEEL][:, [cols[f"Status_{w}"] for w in ("FL", "FR", "RL", "RR")]]
    road = table.values[table.ids == ID_MU_ROAD][:, cols["MuRoadStatus"]]
    return int(np.isin(wheel, (ST_VALID, ST_DEGRADED)).sum() + np.isin(road, (ST_VALID, ST_DEGRADED)).sum())


def _rate_faults(table):
    cols = {n: i for i, n in enumerate(table.columns)}
    af = table.values[table.ids == ID_HEALTH][:, cols["ActiveFaults"]].astype(np.int64)
    return (af & FAULT_RATE_MISMATCH) != 0


@pytest.mark.parametrize("k", [2, 5, 10])
def test_inputs_slower_than_declared_are_not_used_and_reported(k, tmp_path):
    """The native profile declares 1 kHz; the same drive at 500, 200 and 100 Hz (before this check, 200 Hz
    read VALID with 2145 false-low samples on RL): no VALID or DEGRADED value, the rate fault in the health
    frames from the verdict on (32 intervals), every INVALID value explained."""
    table, c = _run(_every(DRIVE, k, tmp_path))
    assert _usable(table) == 0
    rf = _rate_faults(table)
    assert rf.size > 50 and rf[10:].all()  # from the second health frame after 32 intervals at 100 Hz on
    assert np.all(c.cstate[:-1, codec.MS_RATE_BAD] == 1)
    judged, bad = unexplained_statuses(table)
    assert judged > 1000 and bad == 0


def test_the_same_drive_at_its_declared_rate_has_no_rate_fault():
    table, c = _run(DRIVE)
    assert _usable(table) > 1000  # it is estimated
    assert not _rate_faults(table).any()
    assert np.all(c.cstate[:-1, codec.MS_RATE_BAD] == 0)


def test_the_ford_logs_have_no_rate_fault():
    """100 Hz IMU and wheel speeds, 50 Hz steering as declared, a 0.7 s capture gap in the 50 km/h log."""
    logs = sorted((ROOT / "fixtures" / "real" / "ford_fusion_2017").glob("*.candump.gz"))
    assert len(logs) == 4
    for log in logs:
        table, c = _run(log, "ford_fusion_2017", "ford_fusion_2017")
        assert not _rate_faults(table).any(), log.name
        assert np.all(c.cstate[:-1, codec.MS_RX] > 100), log.name  # every message was judged


def _stream(intervals_ns, period_ns, timeout_ns, still_period_ns=0, on_change=False):
    cs = codec.new_codec_state(1)
    t = 1_000_000_000
    verdicts = []
    for d in intervals_ns:
        t += int(d)
        codec.rate_update(cs, 0, t, period_ns, timeout_ns, still_period_ns, on_change)
        cs[0, codec.MS_LAST_T_NS] = t
        verdicts.append(int(cs[0, codec.MS_RATE_BAD]))
    return np.array(verdicts), cs


def test_rate_verdict_kernel():
    P, TO = 10_000_000, 100_000_000  # 100 Hz declared, timeout 10 periods
    ok, _ = _stream([P] * 200, P, TO)
    assert not ok.any()
    # judged once a window of 32 declared periods (320 ms here) has passed
    slow, cs = _stream([10 * P] * 200, P, 10 * TO)  # 10 Hz
    assert not slow[:3].any() and slow[4:].all()
    assert cs[0, codec.MS_PERIOD_AVG_NS] == 10 * P
    fast, _ = _stream([P // 2] * 200, P, TO)  # 200 Hz
    assert not fast[:63].any() and fast[64:].all()
    bunched, _ = _stream([0, 2 * P] * 100, P, TO)  # frames received two at a time: the rate is right
    assert not bunched.any()
    gap, _ = _stream([P] * 100 + [70 * P] + [P] * 100, P, TO)  # a 0.7 s capture gap: a timeout, not a rate
    assert not gap.any()
    late_start, _ = _stream([70 * P] + [P] * 100, P, TO)  # a silence right after the first frame: no rate either
    assert not late_start.any()
    # far slower than declared: every interval a silence, so no window ever closes; two silences in a row say so,
    # and a window of the declared rate afterwards clears it
    crawl, _ = _stream([P] * 50 + [30 * P] * 3 + [P] * 200, P, TO)
    assert not crawl[:51].any() and crawl[51:53].all() and not crawl[-50:].any()
    jitter, _ = _stream(P + np.random.default_rng(0).integers(-P // 2, P // 2, 400), P, TO)
    assert not jitter.any()
    # 1 kHz with 10 ms timestamps (a logger with two decimals): ten frames on one stamp, then a 10 ms step
    P1, TO1 = 1_000_000, 10_000_000
    coarse, cs = _stream(([0] * 9 + [10 * P1]) * 100, P1, TO1)
    assert not coarse.any() and abs(cs[0, codec.MS_PERIOD_AVG_NS] - P1) <= P1 // 10
    # a declared standstill rate (1 Hz): 100 Hz, then 1 Hz for 10 s, then 100 Hz again - never a verdict;
    # undeclared the 1 Hz stretch is a rate far below the declared one
    S = 1_000_000_000
    still, _ = _stream([P] * 100 + [S] * 10 + [P] * 100, P, TO, still_period_ns=S)
    assert not still.any()
    undeclared, _ = _stream([P] * 100 + [S] * 10 + [P] * 100, P, TO)
    assert undeclared[101:110].all()
    # the standstill rate is no blanket: an interval between the two rates is still a silence, and two judged
    odd, _ = _stream([P] * 100 + [S // 4] * 3, P, TO, still_period_ns=S)
    assert odd[-2:].all()


def test_an_on_change_message_is_judged_by_its_heartbeat_only():
    P, TO = 10_000_000, 100_000_000  # a 100 Hz heartbeat, timeout 10 periods
    # sent on change between heartbeats: up to ten times the heartbeat's rate is no mismatch ...
    burst, _ = _stream([P // 10] * 1000 + [P] * 100 + [P // 3] * 300, P, TO, on_change=True)
    assert not burst.any()
    # ... which a periodic message at that rate would be
    periodic, _ = _stream([P // 10] * 1000, P, TO)
    assert periodic[-10:].all()
    # slower than its heartbeat is off for it too
    slow, _ = _stream([3 * P] * 200, P, 3 * TO, on_change=True)
    assert slow[-10:].all()


def _with_message(tmp_path, message, extra):
    """The native profile with ``extra`` (YAML flow-mapping keys) added to ``message``'s entry."""
    import re

    from mufric_ecu.resources import data_dir

    text = (data_dir("profiles") / "native.yaml").read_text()
    text, n = re.subn(rf"(  {message}: {{)rate_hz: 1000}}", rf"\1{extra}}}", text)
    assert n == 1
    path = tmp_path / f"native_{message.lower()}.yaml"
    path.write_text(text)
    return str(path)


def test_torques_sent_on_change_with_a_heartbeat_are_used_and_raise_no_rate_fault(tmp_path):
    """The 1 kHz drive through a profile that declares the torque message on change with a 100 Hz heartbeat:
    the torques at 1 kHz are legal there (as a periodic 100 Hz message they are a mismatch), their sample time is
    their receive time (no sample clock on sends that are not periodic), and the drive is estimated."""
    on_change = _with_message(tmp_path, "MUFRIC_TORQUE", "rate_hz: 100, on_change: true")
    table, c = _run(DRIVE, on_change)
    tq = [m.name for m in c.profile.messages].index("MUFRIC_TORQUE")
    assert not _rate_faults(table).any() and c.cstate[tq, codec.MS_RATE_BAD] == 0
    assert _usable(table) > 1000
    assert c.cstate[tq, codec.MS_SAMPLE_T_NS] == c.cstate[tq, codec.MS_LAST_T_NS]
    periodic = _with_message(tmp_path, "MUFRIC_TORQUE", "rate_hz: 100")
    table, c = _run(DRIVE, periodic)
    assert _rate_faults(table)[10:].all() and c.cstate[tq, codec.MS_RATE_BAD] == 1


def test_on_change_is_refused_for_sampled_signals_and_with_a_standstill_rate(tmp_path):
    from mufric_ecu.errors import ConfigError

    v = load_vehicle()
    with pytest.raises(ConfigError, match=r"MUFRIC_IN' carries ax, ay, .*w_rr: sampled signals come periodically"):
        load_profile(_with_message(tmp_path, "MUFRIC_IN", "rate_hz: 1000, on_change: true"), v)
    with pytest.raises(ConfigError, match=r"on_change must be true or false, got 'yes'"):
        load_profile(_with_message(tmp_path, "MUFRIC_TORQUE", "rate_hz: 1000, on_change: 'yes'"), v)
    with pytest.raises(ConfigError, match=r"a message sent on change has a heartbeat \(rate_hz\), not a standstill"):
        load_profile(_with_message(tmp_path, "MUFRIC_TORQUE", "rate_hz: 1000, on_change: true, "
                                                              "standstill_rate_hz: 1"), v)


def test_a_rate_mismatch_between_two_health_frames_is_in_the_next_one():
    """The verdict set for one cycle and cleared the next (a window judged off, the next one on): the health
    frame 50 cycles later still carries FAULT_RATE_MISMATCH, and the one after it no longer does."""
    from mufric_ecu.canio.candump import Trace
    from mufric_ecu.canio.frames import FrameBuffer
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline.decode import decode_outputs
    from mufric_ecu.runtime.cycle import Cycle

    v = load_vehicle()
    c = Cycle(load_profile("native", v), v)
    none = np.zeros((1, 72), np.uint8), np.zeros(1, np.int64)

    def health_faults_now(k):
        c.run(*none, 0, 10**12 + k * 1_000_000, with_health=True)
        fb = FrameBuffer(1)
        fb.append(10**12, ID_HEALTH, bytes(c.o_frames[2][8:8 + 64]), True, True)
        t = decode_outputs(Trace(fb, [0], ["x"], lines=1))
        return int(t.values[0, t.columns.index("ActiveFaults")])

    health_faults_now(0)
    for k in range(1, 100):
        c.cstate[0, codec.MS_RATE_BAD] = 1 if k == 20 else 0
        c.run(*none, 0, 10**12 + k * 1_000_000)
    assert health_faults_now(100) & FAULT_RATE_MISMATCH
    for k in range(101, 200):
        c.run(*none, 0, 10**12 + k * 1_000_000)
    assert not health_faults_now(200) & FAULT_RATE_MISMATCH
