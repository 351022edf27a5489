"""The service's promises to its operator (docs/runtime.md): the systemd watchdog is fed only while the service
is healthy and again once it is; SIGTERM ends the loop with final INVALID frames on the bus; SIGUSR1 writes the
timing histograms of the cycles run so far."""

import json
import os
import signal
import threading
import time

import can
import numpy as np
import pytest

from mufric_ecu.canio.buslink import BusLink
from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.player import play
from mufric_ecu.constants import ID_HEALTH, ID_MU_ROAD, ID_MU_WHEEL, ST_INVALID, ST_VALID, SVC_STOPPING
from mufric_ecu.runtime.notify import Notifier
from mufric_ecu.runtime.service import Service
from mufric_ecu.runtime.service_config import ServiceConfig

from .conftest import LIVE_ATTEMPTS, collect, write_native_trace


class RecordingNotifier(Notifier):
    """systemd's side of the notify protocol, as the service sees it: WATCHDOG_USEC set, every message kept
    with the cycle it was sent in."""

    def __init__(self, watchdog_usec: int, cycles):
        super().__init__({"WATCHDOG_USEC": str(watchdog_usec)})
        self.cycles = cycles  # () -> the cycle count now
        self.messages: list[tuple[int, str]] = []

    def send(self, text: str) -> bool:
        self.messages.append((self.cycles(), text))
        return True


@pytest.fixture
def restore_signals():
    saved = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1)}
    yield
    for s, h in saved.items():
        signal.signal(s, h)


def _played(trace, chan):
    done, ready = threading.Event(), threading.Event()
    th = threading.Thread(target=play, args=(trace, f"virtual:{chan}"), kwargs={"stop": done.is_set,
                                                                               "ready": ready.set}, daemon=True)
    th.start()
    assert ready.wait(60)
    return done, th


def test_watchdog_is_withheld_while_the_bus_is_down_and_resumes(tmp_path, restore_signals):
    """The interface goes down for 400 cycles: from the health frame that reports BUS_DOWN until one that
    no longer does, no WATCHDOG=1 (systemd restarts a service that stays unhealthy); before and after,
    one every half watchdog period. A loaded host's missed deadlines also withhold the watchdog (10 % of a health
    period's cycles: the service is unhealthy then, by design), so a run whose counts miss with that many misses
    is run again, and after LIVE_ATTEMPTS such runs the test is skipped, saying so (a CI rehearsal's stalled host
    left 3 pings in 1.3 s with the player stalling 8-15 ms)."""
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.4))
    misses = []
    calls = {"drain": 0}

    class DownLink(BusLink):
        def drain(self):
            calls["drain"] += 1
            if 300 <= calls["drain"] < 700:
                self.rx.clear()
                self.counters.rx_errors += 1
                self.counters.down += 1
                return 0
            return super().drain()

    for attempt in range(LIVE_ATTEMPTS):
        calls["drain"] = 0
        chan = f"watchdog-test-{attempt}"
        svc = Service(ServiceConfig(bus=f"virtual:{chan}", profile="native"), bus_factory=DownLink)
        svc.notifier = RecordingNotifier(100_000, lambda: calls["drain"])  # WatchdogSec 100 ms: a ping every 50 ms
        svc.start()
        done, th = _played(trace, chan)
        svc.run(duration_s=1.3)
        done.set()
        th.join(2)
        pings = np.array([k for k, m in svc.notifier.messages if m == "WATCHDOG=1"])
        # withheld while the bus is down: a stall only withholds more, so this holds on any host
        assert not np.any((pings > 400) & (pings <= 700)), pings
        # the first health frame after the onset (cycle 300) reports it within 100 cycles; the first one without
        # new receive errors after cycle 700 ends it within 200
        if np.sum(pings < 300) >= 4 and np.sum(pings > 900) >= 2:  # fed while healthy, before and after
            return
        misses.append(svc.stats.deadline_misses)
        assert svc.stats.deadline_misses >= 10, (pings, svc.stats.deadline_misses)  # not the host's: a failure
    pytest.skip(f"this host cannot keep the loop's schedule: {misses} deadline misses in {LIVE_ATTEMPTS} runs")


def test_sigterm_sends_final_invalid_frames_and_stopping(tmp_path, restore_signals):
    """SIGTERM in the middle of a braking run (VALID friction on the bus): the loop ends at once, and the
    last frames it sends say INVALID with no estimate, the health frame STOPPING; systemd hears STOPPING=1."""
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=2.0))
    chan = "sigterm-test"
    svc = Service(ServiceConfig(bus=f"virtual:{chan}", profile="native"))
    svc.notifier = RecordingNotifier(0, lambda: svc.counters["cycles"])
    listener = can.Bus(interface="virtual", channel=chan)
    svc.start()
    done, th = _played(trace, chan)
    threading.Timer(1.6, os.kill, (os.getpid(), signal.SIGTERM)).start()  # into the braking
    t0 = time.monotonic()
    svc.run(duration_s=10.0)
    wall = time.monotonic() - t0
    done.set()
    th.join(2)
    table = collect(listener)
    listener.shutdown()
    assert wall < 5.0  # ended by the signal, not by the duration
    cols = {n: i for i, n in enumerate(table.columns)}
    wheel = table.values[table.ids == ID_MU_WHEEL]
    status = wheel[:, [cols[f"Status_{w}"] for w in ("FL", "FR", "RL", "RR")]]
    assert np.any(status[:-1] == ST_VALID)  # friction was on the bus before the signal
    assert np.all(status[-1] == ST_INVALID)
    assert np.all(np.isnan(wheel[-1, [cols[f"MuEst_{w}"] for w in ("FL", "FR", "RL", "RR")]]))
    assert table.values[table.ids == ID_MU_ROAD][-1, cols["MuRoadStatus"]] == ST_INVALID
    assert table.ids[-1] == ID_HEALTH and table.values[-1, cols["ServiceState"]] == SVC_STOPPING
    assert svc.notifier.messages[-1][1] == "STOPPING=1"


def test_sigusr1_writes_the_timing_histograms_of_the_cycles_so_far(tmp_path, restore_signals):
    stats = tmp_path / "stats.json"
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.0))
    chan = "usr1-test"
    svc = Service(ServiceConfig(bus=f"virtual:{chan}", profile="native", stats_path=str(stats)))
    svc.start()
    done, th = _played(trace, chan)
    threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGUSR1)).start()
    svc.run(duration_s=1.0)
    done.set()
    th.join(2)
    doc = json.loads(stats.read_text())
    cycles = doc["summary"]["cycles"]
    assert 100 < cycles < svc.counters["cycles"]  # written mid-run, with the cycles run until then
    for name in ("compute_ns_hist", "jitter_ns_hist"):
        h = doc[name]
        edges, counts = np.array(h["edges_ns"]), np.array(h["counts"])
        assert edges.size == counts.size + 1 and np.all(np.diff(edges) > 0)
        assert counts.sum() == cycles  # every cycle so far in the histogram, once
    assert doc["compute_ns_hist"]["edges_ns"][0] > 0  # compute times are real durations


def test_the_final_health_frame_carries_the_services_faults(restore_signals):
    """A service with a CRC fault active at shutdown: the STOPPING health frame says so (it carried only the
    estimator's faults)."""
    from mufric_ecu.constants import FAULT_CRC

    chan = "stopping-faults"
    svc = Service(ServiceConfig(bus=f"virtual:{chan}", profile="native"))
    listener = can.Bus(interface="virtual", channel=chan)
    svc.start()
    svc.faults_active = FAULT_CRC  # as _fill_health leaves it after a frame with a CRC error
    svc.shutdown()
    table = collect(listener)
    listener.shutdown()
    cols = {n: i for i, n in enumerate(table.columns)}
    assert table.ids[-1] == ID_HEALTH and table.values[-1, cols["ServiceState"]] == SVC_STOPPING
    assert int(table.values[-1, cols["ActiveFaults"]]) & FAULT_CRC
