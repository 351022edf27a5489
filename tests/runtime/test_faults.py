"""Faults injected into the end-to-end harness (live service over the virtual bus): corrupted CRCs,
counter jumps, an input gap, error frames, implausible values. Affected outputs go INVALID within
10 cycles of the fault being detectable and recover within 50 cycles; the health frame reports it."""


import math

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.constants import FAULT_COUNTER, FAULT_CRC, FAULT_INPUT_MISSING, ST_INVALID

from .conftest import LIVE_ATTEMPTS, run_live, skip_if_stalled, write_native_trace

# windows of cycles (= input frame index, one MUFRIC_IN per ms) where each fault is injected
CRC = (400, 450)
GAP = (700, 760)
IMPLAUSIBLE = (1000, 1040)
ERRFRAMES = (1200, 1210)
COUNTER = (1300, 1320)


def corrupt(lines):
    out = []
    for i, ln in enumerate(lines):
        ts, ch, fr = ln.split()
        ident, data = fr.split("##")
        if CRC[0] <= i < CRC[1]:
            b = bytearray.fromhex(data[1:])
            b[10] ^= 0x01  # one payload bit: the E2E CRC no longer matches
            data = data[0] + b.hex().upper()
        if GAP[0] <= i < GAP[1]:
            continue
        if IMPLAUSIBLE[0] <= i < IMPLAUSIBLE[1]:
            # Ax = +60 m/s^2 (raw 30000), far beyond the plausibility limit; CRC recomputed below
            b = bytearray.fromhex(data[1:])
            b[3:5] = (30000).to_bytes(2, "little", signed=True)
            from mufric_ecu.dbc.e2e import e2e_p5_protect

            arr = np.frombuffer(bytes(b), dtype=np.uint8).copy()
            e2e_p5_protect(arr, 0, 32, 0x1001)
            data = data[0] + bytes(arr).hex().upper()
        if COUNTER[0] <= i < COUNTER[1]:
            b = bytearray.fromhex(data[1:])
            b[2] = 0  # a stuck counter; CRC recomputed
            from mufric_ecu.dbc.e2e import e2e_p5_protect

            arr = np.frombuffer(bytes(b), dtype=np.uint8).copy()
            e2e_p5_protect(arr, 0, 32, 0x1001)
            data = data[0] + bytes(arr).hex().upper()
        out.append(f"{ts} {ch} {ident}##{data}")
        if ERRFRAMES[0] <= i < ERRFRAMES[1]:
            out.append(f"{ts} {ch} 20000004#0000000000000000")
    return out


@pytest.fixture(scope="module")
def faulty_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("faults")
    clean = write_native_trace(d / "clean.log", seconds=1.6, decel=4.0, seed=3)
    p = d / "faulty.log"
    p.write_text("\n".join(corrupt(clean.read_text().splitlines())) + "\n")
    trace = read_candump(p, strict=True)
    # the injected faults silence the accepted IMU frames three times (CRC 50 ms, gap 60 ms, stuck counter
    # ~17 ms); a usable run has no other silence past the timeout
    for attempt in range(LIVE_ATTEMPTS):
        svc, table = run_live(trace, f"fault-test-{attempt}", 1.8)
        if len(svc.imu_gaps) <= 3:
            break
    skip_if_stalled(len(svc.imu_gaps) > 3, f"last: {len(svc.imu_gaps)} silences past 8 ms, 3 injected")
    return svc, table, trace


def invalid_by_ms(table, cols):
    """FL INVALID per millisecond of trace time: output frames placed by their receive time from the first
    output that is not INVALID (the first input frame's), so that cycles the loop skipped after an overrun
    do not shift the windows."""
    m = table.ids == 0x180
    st = table.values[m][:-1, cols["Status_FL"]]
    t = table.t_ns[m][:-1]
    ok = np.flatnonzero(st != ST_INVALID)
    idx = np.round((t - t[ok[0]]) / 1e6).astype(np.int64)
    out = np.zeros(int(idx.max()) + 1, bool)
    keep = idx >= 0
    out[idx[keep]] = st[keep] == ST_INVALID
    return out




def test_faults_go_invalid_and_recover(faulty_run):
    svc, table, trace = faulty_run
    cols = {n: i for i, n in enumerate(table.columns)}
    wheel = table.values[table.ids == 0x180]
    st = wheel[:-1, cols["Status_FL"]]
    assert len(st) == svc.summary()["cycles"] > 500  # a frame every cycle (the last: shutdown's INVALID)
    invalid = invalid_by_ms(table, cols)  # by trace time (frame index = ms)
    # each fault window shows INVALID somewhere inside it (after <= 10 cycles) and clean output after
    for start, stop, name in ((CRC[0], CRC[1], "crc"), (GAP[0], GAP[1], "gap"),
                              (IMPLAUSIBLE[0], IMPLAUSIBLE[1], "implausible")):
        seg = invalid[start - 60:stop + 60]  # live timing: +- a few tens of ms
        assert seg.any(), name
        runs = np.flatnonzero(seg)
        assert runs[-1] - runs[0] <= (stop - start) + 10 + 50, name  # set within 10, cleared within 50 cycles
    # after the last fault the outputs are not INVALID (until the trace ends at 1.6 s)
    assert not invalid[COUNTER[1] + 60:1550].any()
    # never a NaN on the bus as a value: the decoder saw SNA codes only where the status allows it
    est = wheel[:-1, cols["MuEst_FL"]]
    assert np.all(np.isnan(est[st == ST_INVALID]))


def test_every_invalid_value_of_the_fault_run_is_explained_by_a_fault_bit(faulty_run):
    from .conftest import unexplained_statuses

    _, table, _ = faulty_run
    judged, bad = unexplained_statuses(table)
    assert judged > 50 and bad == 0, (judged, bad)


def test_health_frame_reports_the_faults(faulty_run):
    svc, table, _ = faulty_run
    cols = {n: i for i, n in enumerate(table.columns)}
    h = table.values[table.ids == 0x1F0][:, cols["ActiveFaults"]].astype(np.int64)
    seen = int(np.bitwise_or.reduce(h))
    # (error frames never reach the service on python-can's virtual bus, which filters them out in
    # software: their counting is tested in the codec tests and on real SocketCAN in the vcan stage)
    for bit in (FAULT_CRC, FAULT_INPUT_MISSING, FAULT_COUNTER):
        assert seen & bit, hex(bit)
    assert int(h[-2]) & (FAULT_CRC | FAULT_COUNTER) == 0  # cleared once the faults stopped


def test_interface_down_and_full_tx_queue_survived_and_reported(tmp_path):
    """A link whose interface goes down (receive errors, ENETDOWN) and whose transmit queue is full for
    a while: the loop keeps running, reopens the bus, reports BUS_DOWN / TX_FULL, and recovers."""
    import time

    from mufric_ecu.canio.buslink import BusLink
    from mufric_ecu.constants import FAULT_BUS_DOWN, FAULT_TX_FULL

    # the windows are placed by the loop's own time since its first drain, not by call count: a loaded host
    # (a CI run got 481 cycles into 1.3 s) then still meets both faults and the time to recover after them
    DOWN_MS, FULL_MS = (300, 400), (600, 650)
    calls = {"t0": 0, "drain": 0, "down": 0, "send": 0, "full": 0, "dropped": 0, "reopen": 0}

    def ms_since_start():
        if not calls["t0"]:
            calls["t0"] = time.monotonic_ns()
        return (time.monotonic_ns() - calls["t0"]) / 1e6

    class FlakyLink(BusLink):
        def drain(self):
            calls["drain"] += 1
            if DOWN_MS[0] <= ms_since_start() < DOWN_MS[1]:  # interface down
                calls["down"] += 1
                self.rx.clear()
                self.counters.rx_errors += 1
                self.counters.down += 1
                return 0
            return super().drain()

        def open(self):
            calls["reopen"] += 1
            return super().open()

        def send_rows(self, rows, n):
            calls["send"] += 1
            if FULL_MS[0] <= ms_since_start() < FULL_MS[1]:  # queue full: counted, never waited on
                calls["full"] += 1
                calls["dropped"] += n
                self.counters.tx_full += n
                return 0
            return super().send_rows(rows, n)

    # the trace outlasts the late window below by ~0.4 s: the player starts before the loop's first drain
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.6))

    def recovered_share(table):
        """Status_FL not INVALID in the friction frames received 300-500 ms after the queue's window (by the
        listener's clock, from the first friction frame's, ~ the loop's first cycle); NaN with fewer than 20."""
        cols = {n: i for i, n in enumerate(table.columns)}
        m = table.ids == 0x180
        if not m.any():
            return math.nan
        t_s = (table.t_ns[m] - table.t_ns[m][0]) / 1e9
        late = (t_s >= FULL_MS[1] / 1e3 + 0.3) & (t_s < FULL_MS[1] / 1e3 + 0.5)
        if np.count_nonzero(late) < 20:
            return math.nan
        return float(np.mean(table.values[m][late, cols["Status_FL"]] != ST_INVALID))

    def player_stalls(svc):
        """The IMU's silences past its timeout other than the injected outage (the longest silence of 80 ms or
        more): the player thread stalling, after which the estimates rightly go INVALID for a while."""
        gaps = sorted(svc.imu_gaps)
        if gaps and gaps[-1] >= 0.8 * (DOWN_MS[1] - DOWN_MS[0]) * 1e6:
            gaps = gaps[:-1]
        return gaps

    for attempt in range(LIVE_ATTEMPTS):
        for k in calls:
            calls[k] = 0
        svc, table = run_live(trace, f"flaky-test-{attempt}", 1.6, bus_factory=FlakyLink)
        share = recovered_share(table)
        stalls = player_stalls(svc)
        met = calls["down"] >= 1 and calls["full"] >= 1
        if share > 0.9 and met:
            break
    # a run the host stalled (the loop through a whole window, or the player past the IMU timeout where the
    # estimates did not come back) is not the test's premise: after LIVE_ATTEMPTS such runs it is skipped
    skip_if_stalled(not met or not np.isfinite(share) or (share <= 0.9 and bool(stalls)),
                    f"last: {[round(g / 1e6, 1) for g in stalls]} ms besides the outage, {calls}, share {share}")
    s = svc.summary()
    # the loop kept its schedule through both faults: every 1 ms period of its run a cycle or a counted overrun
    # (the last wake-up's lateness aside; benchmarks/test_system.py holds the same)
    assert abs(s["cycles"] + s["overruns"] - svc.run_ns / 1e6) <= 5, (s["cycles"], s["overruns"], svc.run_ns)
    assert calls["reopen"] >= 2, calls  # start-up open + at least one reopen
    assert s["link"]["tx_full"] == calls["dropped"] > 0  # every dropped frame counted, none more
    cols = {n: i for i, n in enumerate(table.columns)}
    h = table.values[table.ids == 0x1F0][:, cols["ActiveFaults"]].astype(np.int64)
    seen = int(np.bitwise_or.reduce(h))
    assert seen & FAULT_BUS_DOWN
    assert seen & FAULT_TX_FULL
    assert int(h[-2]) & (FAULT_BUS_DOWN | FAULT_TX_FULL) == 0  # cleared after recovery
    assert share > 0.9, share  # estimates back after the outage and the full queue


def test_wall_clock_jump_is_reported_once_and_estimates_recover(tmp_path, monkeypatch):
    """The wall clock steps 5 s ahead mid-run (an NTP step): the kernel (here python-can's time stamps) and
    the cycle both see the new time. Detected, counted, reported in the health frame, cleared afterwards;
    the friction frames are valid again at the end."""
    import time

    from mufric_ecu.constants import FAULT_CLOCK_JUMP

    real_ns, real_s = time.time_ns, time.time
    step = [0]

    def on_cycle(k, t_ns, cycle):
        if k == 400:
            step[0] = 5_000_000_000

    monkeypatch.setattr(time, "time_ns", lambda: real_ns() + step[0])
    monkeypatch.setattr(time, "time", lambda: real_s() + step[0] / 1e9)
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.6, decel=4.0, seed=5))
    for attempt in range(LIVE_ATTEMPTS):  # a run whose player stalled past the IMU timeout is not the trace's timing
        step[0] = 0
        svc, table = run_live(trace, f"clock-jump-test-{attempt}", 1.6, on_cycle=on_cycle)
        stalls = [g for g in svc.imu_gaps if g < 1_000_000_000]  # the 5 s jump itself is no stall
        if not stalls:
            break
    skip_if_stalled(bool(stalls), f"last: {[round(g / 1e6, 1) for g in stalls]} ms")
    assert svc.counters["clock_jumps"] == 1
    cols = {n: i for i, n in enumerate(table.columns)}
    h = table.values[table.ids == 0x1F0]
    faults = h[:, cols["ActiveFaults"]].astype(np.int64)
    assert np.count_nonzero(faults & FAULT_CLOCK_JUMP) == 1  # one health frame reports it
    assert not (faults[-3:] & FAULT_CLOCK_JUMP).any()
    mu = table.values[table.ids == 0x180]
    st = mu[:, cols["Status_FL"]]
    t = table.t_ns[table.ids == 0x180]
    k_jump = int(np.argmax(np.diff(t) > 2_000_000_000)) + 1  # the listener's clock jumped too
    assert k_jump > 300 and np.all(st[k_jump - 100:k_jump] != ST_INVALID)
    # within 50 cycles of the jump the friction frames are valid again, to the end of the run (the last
    # frames are the shutdown's INVALID)
    bad = np.flatnonzero(st[k_jump + 50:-2] == ST_INVALID)
    assert bad.size == 0, (f"INVALID frames {bad.size} of {st.size - k_jump - 52} after the jump, at "
                           f"{(bad[:5] + k_jump + 50 - st.size).tolist()} from the end; IMU gaps {svc.imu_gaps}")


def test_wheel_torques_of_the_wrong_sign_are_reported_and_not_used(tmp_path):
    """A profile whose torque signal has the wrong sign (brake torque positive): the service reports
    FAULT_TORQUE_IMPLAUSIBLE in the health frame while braking and keeps estimating (friction frames not
    INVALID); with the right sign the fault never shows."""
    from mufric_ecu.constants import FAULT_TORQUE_IMPLAUSIBLE
    from mufric_ecu.sim.synthetic import torques_split

    def run(sign, name):
        fn = torques_split(530, total_nm=sign * -1500.0)  # 4 m/s^2 x 1520 kg x 0.3 m ~ 1800 N m
        trace = read_candump(write_native_trace(tmp_path / f"{name}.log", seconds=1.6, decel=4.0, seed=6,
                                                torque_fn=fn))
        # a run whose player stalled past the IMU timeout is not the trace's timing
        for attempt in range(LIVE_ATTEMPTS):
            svc, table = run_live(trace, f"{name}-{attempt}", 1.6)
            if not svc.imu_gaps:
                break
        skip_if_stalled(bool(svc.imu_gaps), f"last: {[round(g / 1e6, 1) for g in svc.imu_gaps]} ms")
        cols = {n: i for i, n in enumerate(table.columns)}
        h = table.values[table.ids == 0x1F0][:, cols["ActiveFaults"]].astype(np.int64)
        st = table.values[table.ids == 0x180][:, cols["Status_FL"]]
        return h, st

    h, st = run(-1.0, "torque-wrong-sign")
    print("health frames with the fault:", np.count_nonzero(h & FAULT_TORQUE_IMPLAUSIBLE), "of", len(h))
    assert np.count_nonzero(h & FAULT_TORQUE_IMPLAUSIBLE) >= 5  # 10 Hz health frames over ~1 s of braking
    assert not (h[:3] & FAULT_TORQUE_IMPLAUSIBLE).any()  # not before braking
    assert np.all(st[200:-2] != ST_INVALID)
    h, st = run(1.0, "torque-right-sign")
    # the synthetic wheel slip steps within one cycle at the brake onset: J w' spikes the torque forces and
    # trips the check for ~8 ms. A health frame reports the faults since the last one, so a trip across a frame's
    # instant shows in two consecutive frames (a CI rehearsal: frames 5 and 6): one episode at most
    seen = (h & FAULT_TORQUE_IMPLAUSIBLE) != 0
    episodes = np.count_nonzero(np.diff(np.r_[0, seen.astype(int)]) == 1)
    assert episodes <= 1 and np.count_nonzero(seen) <= 2, seen
