"""The live service in one process over python-can's virtual bus: start-up, notify protocol,
frames out with valid E2E, agreement with the offline replay, fault injection, shutdown."""

import os
import socket
import threading

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import FAULT_INPUT_MISSING, FAULT_OPTIONAL_MISSING, FAULT_WHEEL_MISSING, ST_INVALID, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.errors import ConfigError
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.notify import Notifier
from mufric_ecu.runtime.offline import replay_offline
from mufric_ecu.runtime.ratekeeper import RateKeeper
from mufric_ecu.runtime.service_config import load_service_config

from .conftest import IMU_GAP_MAX_NS, LIVE_ATTEMPTS, run_live, skip_if_stalled


@pytest.fixture(scope="module")
def live_run(native_trace, tmp_path_factory):
    """One service run shared by the tests below: the trace played in real time, with systemd's
    notify socket; then the same trace through the offline replay."""
    sock_path = str(tmp_path_factory.mktemp("notify") / "notify.sock")
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    srv.bind(sock_path)
    srv.settimeout(0.05)
    msgs = []
    reading = threading.Event()

    def reader():  # like systemd, read continuously: unix datagram queues hold only ~10 messages
        while not reading.is_set():
            try:
                msgs.append(srv.recv(4096).decode())
            except OSError:
                pass

    rd = threading.Thread(target=reader, daemon=True)
    rd.start()
    env = {"NOTIFY_SOCKET": sock_path, "WATCHDOG_USEC": "200000"}
    trace = read_candump(native_trace)
    for attempt in range(LIVE_ATTEMPTS):  # a run whose player stalled past the IMU timeout is not the trace's timing
        msgs.clear()
        svc, live = run_live(trace, f"svc-test-{attempt}", 1.7, Notifier(env))
        if svc.max_imu_gap_ns <= IMU_GAP_MAX_NS:
            break
    skip_if_stalled(svc.max_imu_gap_ns > IMU_GAP_MAX_NS, f"last: {svc.max_imu_gap_ns / 1e6:.1f} ms")
    reading.set()
    rd.join(1)
    srv.close()
    v = load_vehicle()
    off_cycle = Cycle(load_profile("native", v), v)
    rec = []
    replay_offline(trace, off_cycle, None, on_cycle=lambda k, t, c: rec.append(c.est.out[:4, [0, 6]].copy()))
    return svc, live, msgs, np.array(rec)


def test_notify_protocol(live_run):
    svc, live, msgs, _ = live_run
    assert msgs[0].startswith("READY=1")
    s = svc.summary()
    pings = sum(m == "WATCHDOG=1" for m in msgs)
    assert pings == s["watchdog_pings"] >= 1  # what the loop sent, systemd heard (read continuously: none lost)
    # one due every 100 ms (half of WATCHDOG_USEC) over ~1.7 s: sent while healthy, else withheld and counted.
    # A loaded host's missed deadlines make the loop unhealthy (10 % of a health period's cycles, by design),
    # so a withheld ping needs those overruns behind it; the virtual bus itself never goes down here
    assert pings + s["watchdog_withheld"] + s["watchdog_unsent"] >= 14, s
    assert s["watchdog_withheld"] == 0 or s["overruns"] >= 10, s
    assert any(m.startswith("STATUS=cycles=") for m in msgs)
    assert msgs[-1] == "STOPPING=1"


def test_keeps_its_rate_and_every_cycle_sends(live_run):
    svc, live, _, _ = live_run
    s = svc.summary()
    # 1.7 s at 1 kHz: the cycles run and the periods skipped after overruns (a loaded host skips more; how many it
    # runs is the timing benchmark's to report, not a pass mark here), judged by the loop's own counters
    assert s["cycles"] + s["overruns"] >= 1650 and s["cycles"] >= 100, s
    assert s["frames_out"] >= 2 * s["cycles"]
    n_wheel = int((live.ids == 0x180).sum())
    assert n_wheel == s["cycles"] + 1  # plus the final INVALID frame at shutdown
    assert int(live.cstate[:-1, codec.MS_REJECTED].sum()) == 0  # counters and CRCs valid on every frame


def test_live_agrees_with_offline_replay(live_run):
    svc, live, _, offline = live_run
    cols = {n: i for i, n in enumerate(live.columns)}
    rows = live.values[live.ids == 0x180]
    # the same phases: valid while braking, live and offline, with the same estimate to the DBC
    # resolution (0.01) give or take the live timing (frames may land one cycle later)
    i_live = np.flatnonzero(rows[:-1, cols["Status_FL"]] == ST_VALID)
    i_off = np.flatnonzero(offline[:, 0, 1] == ST_VALID)
    # (the number of VALID frames differs by the cycles the live loop skipped after overruns; the
    # cycle-by-cycle comparison is test_live_and_offline_agree_cycle_by_cycle)
    assert len(i_live) > 300 and len(i_off) > 300
    live_est = np.median(rows[i_live[-300:], cols["MuEst_FL"]])
    off_est = np.median(offline[i_off[-300:], 0, 0])
    # the same step sequence live and offline (sample mode): equal to the DBC resolution
    assert live_est == pytest.approx(off_est, abs=0.0100001)
    last = rows[-1]
    assert last[cols["Status_FL"]] == ST_INVALID and np.isnan(last[cols["MuEst_FL"]])  # shutdown: SNA (not available)


def test_health_frames_carry_version_hash_and_faults(live_run):
    svc, live, _, _ = live_run
    cols = {n: i for i, n in enumerate(live.columns)}
    is_h = live.ids == 0x1F0
    h = live.values[is_h]
    assert len(h) == -(-svc.summary()["cycles"] // 100) + 1  # every 100th cycle's, from the first, and STOPPING's
    assert h[-2, cols["ConfigHash"]] == svc.hash and h[-2, cols["SwVersionMinor"]] == 1
    # while the trace plays (its first second) every input is there: no input fault, and the warm-up's own
    # step (no inputs at all) does not leak into the first frame; after the trace ends the inputs go missing
    faults = h[:, cols["ActiveFaults"]].astype(np.int64)
    # (by receive time, not by count: a loaded host's loop reaches its 10th health frame after the trace's end)
    playing = live.t_ns[is_h] < live.t_ns[is_h][0] + 1_000_000_000
    assert playing.sum() >= 3, playing.sum()
    assert not np.any(faults[playing] & (FAULT_INPUT_MISSING | FAULT_OPTIONAL_MISSING | FAULT_WHEEL_MISSING)), faults
    assert int(faults[-1]) & FAULT_INPUT_MISSING  # 0.2 s after the trace's last frame
    assert h[-1, cols["ServiceState"]] == 3  # STOPPING


def test_rate_keeper_skips_ahead_after_overrun_no_burst():
    now = [0]

    def clock():
        now[0] += 1_000  # every reading of the fake clock takes 1 us
        return now[0]

    def sleep(s):
        now[0] += int(s * 1e9)

    rk = RateKeeper(1000, clock=clock, sleep=sleep)
    rk.start(0)
    rk.wait()
    assert now[0] >= 1_000_000
    now[0] += 5_500_000  # a 5.5 ms stall
    late = rk.wait()
    assert rk.overruns == 4 and late > 0  # deadline 2 ms served late; 3, 4, 5, 6 ms skipped
    t = now[0]
    rk.wait()
    assert now[0] - t >= 400_000  # the next cycle waits for its own deadline: no catch-up burst


def test_input_synchronised_wait_starts_on_input_and_falls_back_to_the_timer():
    now = [0]

    def clock():
        now[0] += 1_000
        return now[0]

    def sleep(s):
        now[0] += int(s * 1e9)

    arrivals = [1_200_000, None]  # an input 1.2 ms into the schedule, then silence

    def poll(timeout_s):
        due = arrivals.pop(0) if arrivals else None
        if due is not None and due <= now[0] + timeout_s * 1e9:
            now[0] = max(now[0], due)
            return True
        now[0] += int(timeout_s * 1e9)
        return False

    rk = RateKeeper(1000, clock=clock, sleep=sleep)
    rk.start(0)  # nominal next start 1 ms
    late, got = rk.wait_input(poll)
    assert got and late == 0 and 1_200_000 <= now[0] < 1_300_000  # started by the input, not the timer
    t_in = now[0]
    late, got = rk.wait_input(poll)  # no input: the fallback at 1.5 periods after that start
    assert not got and t_in + 1_500_000 <= now[0] < t_in + 1_600_000
    t = now[0]
    arrivals[:] = [t + 100_000]  # an input too soon (0.1 ms): the cycle still waits half a period
    late, got = rk.wait_input(poll)
    assert now[0] - t >= 500_000 and got


@pytest.mark.parametrize("text,match", [
    ("bus: vcan0\n", "INTERFACE:CHANNEL"),
    ("bogus: 1\n", "unknown key 'bogus'"),
    ("cycle_hz: 0\n", "out of range"),
    ("realtime: {cpu_affinity: [x]}\n", "cpu_affinity"),
    ("cycle_hz: 1000\nhealth_hz: 7\n", "must divide"),
    ("cycle_hz: 1000\nhealth_hz: 10\noutput_divisor: 3\n", "output_divisor 3 must divide the cycles per health"),
    ("input_sync: yes please\n", "input_sync must be true or false"),
    ("step_on: imu\n", "step_on must be one of auto, timer"),
    ("tire_state: 3\n", "tire_state must be auto, off or a file path"),
])
def test_service_config_errors(tmp_path, text, match):
    p = tmp_path / "svc.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_service_config(p)


def test_run_cli_config_error_exits_2(tmp_path):
    import subprocess
    import sys

    p = tmp_path / "svc.yaml"
    p.write_text("profile: nonesuch\n")
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.cli.main", "run", "--config", str(p), "--duration", "0.1"],
                       capture_output=True, text=True, env={**os.environ, "NOTIFY_SOCKET": ""})
    assert r.returncode == 2 and "unknown profile 'nonesuch'" in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if "error" in ln]) == 1


def test_check_command(tmp_path, capsys):
    from pathlib import Path

    from mufric_ecu.cli.main import main

    example = Path(__file__).resolve().parents[2] / "systemd" / "config.example.yaml"
    assert main(["check", "--config", str(example)]) == 0
    assert "ok: bus socketcan:can0, profile native" in capsys.readouterr().err
    bad = tmp_path / "c.yaml"
    bad.write_text("profile: ford_fusion_2017\nvehicle: bmw_320i\noutput_divisor: 0\n")
    assert main(["check", "--config", str(bad)]) == 2
    assert "output_divisor" in capsys.readouterr().err
    tire = tmp_path / "t.yaml"
    tire.write_text("tire_sensor: true\ntire_bus: socketcan:can1\n")
    assert main(["check", "--config", str(tire)]) == 0
    assert "in-tire modules (mufric_tire.dbc) on socketcan:can1" in capsys.readouterr().err


def test_live_and_offline_agree_cycle_by_cycle(native_trace):
    """A noisy trace played live (virtual bus, real time), and the inputs exactly as the live service
    received them (frames and receive times) replayed offline: cycles are paired by the number of input
    frames decoded so far, and every pair agrees (friction signals at the bus's 0.01 resolution, statuses
    equal). The estimator steps once per IMU sample at the sample's time (cycle_run's sample mode), so
    frames the live loop receives two in one cycle give the step sequence of the replay.

    What the pairs are not compared against is the trace's own timing: the sample clock
    (codec.sample_clock_update) estimates sample times from the receive times, and the live receive times
    carry the scheduler's jitter, so the sample times - and with them dt and every filter - differ from a
    replay of the trace by that jitter. Measured in six runs on a loaded 2-core host: against the trace's
    timing 20 of 1370 and 133 of 1444 pairs beyond 0.01 in the two runs whose IMU frames arrived up to
    6-7 ms apart, none in the four with gaps up to 4.6 ms; against the received inputs none in any run."""
    from mufric_ecu.dbc import codec
    from mufric_ecu.estimation.layout import O_HI, O_LO, O_MU, O_STATUS, O_UX, O_UY

    cols = [O_MU, O_LO, O_HI, O_UX, O_UY, O_STATUS]

    def recorder(store):
        def rec(k, t, cy):
            store.setdefault(int(cy.cstate[-1, codec.CS_FRAMES]), cy.est.out[:4, cols].copy())
        return rec

    from mufric_ecu.canio.candump import Trace
    from mufric_ecu.canio.frames import FrameBuffer

    trace = read_candump(native_trace)
    for attempt in range(LIVE_ATTEMPTS):  # as in live_run: a run whose IMU stalled past its timeout steps on
        live, off, received = {}, {}, []  # timeouts, which a replay whose cycles fall elsewhere need not see
        svc, _ = run_live(trace, f"agree-test-{attempt}", 1.7, on_cycle=recorder(live), record_inputs=received)
        if svc.max_imu_gap_ns <= IMU_GAP_MAX_NS:
            break
    skip_if_stalled(svc.max_imu_gap_ns > IMU_GAP_MAX_NS, f"last: {svc.max_imu_gap_ns / 1e6:.1f} ms")
    rows = np.concatenate([r for r, _ in received])
    fb = FrameBuffer(rows.shape[0])
    fb.rows[:] = rows
    fb.t_ns[:] = np.concatenate([t for _, t in received])
    fb.n = rows.shape[0]
    v = load_vehicle()
    replay_offline(Trace(fb, [], []), Cycle(load_profile("native", v), v), None, on_cycle=recorder(off))
    common = sorted(set(live) & set(off))
    assert len(common) > 700  # frames that arrive two in a cycle share one count: fewer pairs under load
    differ = []
    for n in common:
        a, b = np.round(live[n], 2), np.round(off[n], 2)  # as encoded: 0.01 resolution
        same = (np.isnan(a) & np.isnan(b)) | (np.abs(a - b) <= 0.0100001)
        if not same.all():
            differ.append(n)
    assert differ == [], f"{len(differ)} of {len(common)} pairs differ, first at frame count {differ[:5]}"


def test_tire_modules_on_their_own_bus_reach_the_cycle_live():
    """The in-tire modules' frames on a second virtual bus (tire_bus) drain into the same cycle: their
    revolutions are assembled and processed live, none discarded (estimation/tiresource.py)."""
    import threading

    from mufric_ecu.canio.player import play
    from mufric_ecu.estimation.tiresource import TS_DISCARDED, TS_REVS
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig
    from mufric_ecu.sim.fixtures import fixture_trace

    trace = read_candump(fixture_trace("tire_cornering_mu03"))
    svc = Service(ServiceConfig(bus="virtual:tire-veh", profile="native", vehicle="bmw_320i", tire_sensor=True,
                                tire_bus="virtual:tire-mod"))
    assert svc.cycle.tire_on
    svc.start()
    done = threading.Event()
    tire_ids = set(svc.cycle.tire.ids)
    veh_ids = {0x100, 0x101}
    ready = [threading.Event(), threading.Event()]
    players = [threading.Thread(target=play, args=(trace, spec), kwargs={"stop": done.is_set, "ids": ids,
                                                                         "ready": ev.set}, daemon=True)
               for spec, ids, ev in (("virtual:tire-veh", veh_ids, ready[0]), ("virtual:tire-mod", tire_ids, ready[1]))]
    for th in players:
        th.start()
    for ev in ready:  # the players build their messages first (a second or more on a slow machine)
        assert ev.wait(60)
    svc.run(duration_s=2.0)
    done.set()
    for th in players:
        th.join(2)
    ts = svc.cycle.tire.ts
    # 50 km/h: a revolution every ~0.155 s per wheel, so ~45 in 2 s over four wheels (fewer under load)
    assert ts[TS_REVS] >= 30 and ts[TS_DISCARDED] == 0
    assert codec.stats_of(svc.cycle.cstate)[codec.CS_UNKNOWN_ID] == 0
    assert svc.summary()["tire"]["revolutions"] == ts[TS_REVS]


def test_tire_bus_without_tire_sensor_is_a_configuration_error(tmp_path):
    p = tmp_path / "svc.yaml"
    p.write_text("tire_bus: virtual:x\n")
    with pytest.raises(ConfigError, match="tire_sensor is false"):
        load_service_config(p)
