"""The live service: bus link + cycle + rate keeper + health, as the daemon runs it.

Start-up (fail fast, typed errors): configuration, profile, vehicle, model, bus; warm-up of every
kernel; optional real-time set-up; then ``gc.collect(); gc.freeze(); gc.disable()`` and READY=1.
Each cycle: drain, decode, step, encode, send (one njit call for the middle three). Time handed to
the estimator is the wall clock of the cycle (the kernel stamps received frames with the same
clock); the schedule runs on the monotonic clock. A wall-clock jump is detected against the
monotonic clock and counted.
"""

import gc
import hashlib
import json
import logging
import os
import signal
import time
from pathlib import Path

from .. import __version__
from ..canio.buslink import BusLink
from ..canio.mmsg import IO_N, IO_T_NEWEST
from ..config.profile import load_profile
from ..config.vehicle import load_vehicle
from ..constants import (
    FAULT_BUS_DOWN,
    FAULT_CLOCK_JUMP,
    FAULT_COUNTER,
    FAULT_CRC,
    FAULT_ERROR_FRAMES,
    FAULT_OVERRUN,
    FAULT_TX_FULL,
    SVC_DEGRADED,
    SVC_RUNNING,
    SVC_STOPPING,
)
from ..errors import BusError, ConfigError
from ..estimation.tiresource import TS_DISCARDED, TS_OK, TS_REVS, TireSource, TireSourceConfig
from .cycle import Cycle
from .notify import Notifier
from .ratekeeper import RateKeeper, TimingStats
from .service_config import ServiceConfig

log = logging.getLogger(__name__)

CLOCK_JUMP_NS = 50_000_000


def config_hash(cfg: ServiceConfig, profile, vehicle) -> int:
    h = hashlib.sha256()
    for part in (cfg.source and Path(cfg.source).read_bytes() or b"", profile.sha256.encode(), vehicle.sha256.encode()):
        h.update(part)
    for f in profile.dbc_files:
        h.update(f.encode())
    return int.from_bytes(h.digest()[:4], "big")


class Service:
    def __init__(self, cfg: ServiceConfig, notifier: Notifier | None = None, bus_factory=None, fast_io: bool = True):
        """``fast_io``: on raw SocketCAN (or its stand-in) receive and send inside the cycle's njit call
        (canio/mmsg.py); False keeps the Python drain and send (the benchmark's comparison)."""
        self.cfg = cfg
        self.fast_io = fast_io
        self.vehicle = load_vehicle(cfg.vehicle)
        self.profile = load_profile(cfg.profile, self.vehicle)
        self.cycle = Cycle(self.profile, self.vehicle, cfg.cycle_hz, step_on=cfg.step_on,
                           tire=TireSourceConfig() if cfg.tire_sensor else None)
        tire_ids = list(self.cycle.tire.ids)
        ids = list(self.profile.frame_ids) + (tire_ids if not cfg.tire_bus else [])
        self.link = (bus_factory or BusLink)(cfg.bus, frame_ids=ids, fd=cfg.fd, **cfg.bus_options)
        # the tire modules' own interface drains into the same buffer after the vehicle bus: one cycle call
        self.tire_link = BusLink(cfg.tire_bus, frame_ids=tire_ids, fd=True, rx=self.link.rx) if cfg.tire_bus else None
        self.notifier = notifier or Notifier()
        self.stats = TimingStats()
        self.rate = RateKeeper(cfg.cycle_hz)
        self.run_ns = 0  # how long the last run() lasted, from its schedule's start to its end (ns)
        self.hash = config_hash(cfg, self.profile, self.vehicle)
        self.tire_state = self._tire_state_keeper()
        self.stop_requested = False
        self.faults_active = 0
        self.counters = {"cycles": 0, "frames_in": 0, "frames_out": 0, "clock_jumps": 0, "reopens": 0,
                         "watchdog_pings": 0, "watchdog_withheld": 0, "watchdog_unsent": 0}
        self._last_codec: tuple[int, ...] | None = None
        self._want_stats = False
        self._clock_jumped = False
        self._period_miss_ratio = 0.0

    def _tire_state_keeper(self):
        from . import tirestate

        mode = self.cfg.tire_state
        path = None if mode == "off" else (tirestate.default_path() if mode == "auto" else Path(mode))
        if path is None:
            return None
        from ..estimation.layout import P_TID, P_TID_V0

        p = self.cycle.est.params.p
        return tirestate.TireStateKeeper(path, self.cycle.est.state.tire_id, self.vehicle.name, self.vehicle.sha256,
                                         float(p[P_TID_V0]), int(p[P_TID]))

    # --- start-up ---------------------------------------------------------------------------------
    def setup_realtime(self):
        rt = self.cfg.realtime
        problems = []
        if rt.cpu_affinity:
            try:
                os.sched_setaffinity(0, set(rt.cpu_affinity))
            except OSError as exc:
                problems.append(f"cpu_affinity {list(rt.cpu_affinity)}: {exc.strerror}")
        if rt.sched_fifo_priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt.sched_fifo_priority))
            except OSError as exc:
                problems.append(f"SCHED_FIFO {rt.sched_fifo_priority}: {exc.strerror}")
        if rt.mlockall:
            try:
                import ctypes

                libc = ctypes.CDLL(None, use_errno=True)
                if libc.mlockall(3) != 0:  # MCL_CURRENT | MCL_FUTURE
                    problems.append(f"mlockall: {os.strerror(ctypes.get_errno())}")
            except OSError as exc:
                problems.append(f"mlockall: {exc}")
        for p in problems:
            if rt.required:
                raise ConfigError(f"real-time set-up required but failed: {p}")
            log.warning("real-time set-up: %s (continuing)", p)
        return problems

    def start(self):
        self.cycle.warmup()
        if self.tire_state is not None:
            self.tire_state.load()
            self.tire_state.start()
        self.link.open()
        if self.tire_link is not None:
            self.tire_link.open()
        self.setup_realtime()
        # the handlers before ours come back at shutdown: a process that runs more than one service (the demo)
        # keeps its Ctrl-C
        self._old_handlers = {signal.SIGTERM: signal.signal(signal.SIGTERM, self._on_term),
                              signal.SIGINT: signal.signal(signal.SIGINT, self._on_term)}
        if hasattr(signal, "SIGUSR1"):
            self._old_handlers[signal.SIGUSR1] = signal.signal(signal.SIGUSR1, self._on_usr1)
        gc.collect()
        gc.freeze()
        gc.disable()
        self.notifier.ready(f"running {self.cfg.cycle_hz} Hz on {self.cfg.bus}")
        log.info("mufric-ecu %s running: %s Hz, bus %s, profile %s, vehicle %s", __version__, self.cfg.cycle_hz,
                 self.cfg.bus, self.profile.name, self.vehicle.name)

    def _on_term(self, _signum, _frame):
        self.stop_requested = True

    def _on_usr1(self, _signum, _frame):
        self._want_stats = True

    # --- the loop ---------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None, max_cycles: int | None = None, on_cycle=None):
        """The loop, until SIGTERM, ``duration_s`` or ``max_cycles``; ``on_cycle(k, t_ns, cycle)`` after
        each cycle (tests and tools; keep it cheap)."""
        cfg = self.cfg
        c = self.cycle
        link = self.link
        health_every = cfg.cycle_hz // cfg.health_hz
        wd_every_ns = self.notifier.watchdog_ns // 2 if self.notifier.watchdog_ns else 0
        mono = time.monotonic_ns
        wall = time.time_ns
        # one njit call for drain, decode, step, encode and send where the link is raw and alone
        fast = link.fast_io(c.o_frames) if self.fast_io and self.tire_link is None else None
        self._fill_health(0, 0)  # the first cycle's health frame (before the schedule starts: it costs ms once)
        down_seen, reopen_at = [0, 0], [0, 0]
        self.rate.start()
        t_start = mono()
        offset = wall() - t_start  # wall - monotonic, to detect clock jumps
        last_wd = last_withheld = t_start
        t_prev_done = t_start
        health_since = 0
        k = 0
        end_ns = t_start + int(duration_s * 1e9) if duration_s else None
        poll = self._input_poll() if cfg.input_sync else None
        tire_state = self.tire_state
        while not self.stop_requested:
            if poll is not None:
                late, _ = self.rate.wait_input(poll)
            else:
                late = self.rate.wait()
            t_wake = mono()
            t_now = wall()
            if abs((t_now - t_wake) - offset) > CLOCK_JUMP_NS:
                self.counters["clock_jumps"] += 1
                self._clock_jumped = True  # reported in the next health frame, then cleared
                offset = t_now - t_wake
            with_health = (k % health_every) == 0
            send = (k % cfg.output_divisor) == 0
            n_out = c.n_out(with_health) if send else 0
            if fast is not None:
                c.run_io(fast, t_now, with_health, n_out)
                n = link.rx.n = int(fast.io[IO_N])
                t_done = mono()
                lat = (t_now - int(fast.io[IO_T_NEWEST])) + (t_done - t_wake) if n else 0
            else:
                n = link.drain()
                if self.tire_link is not None:
                    n = self.tire_link.drain(keep=True)
                c.run(link.rx.rows, link.rx.t_ns, n, t_now, with_health=with_health)
                if n_out:
                    link.send_rows(c.o_frames, n_out)
                t_done = mono()
                lat = (t_now - int(link.rx.t_ns[:n].max())) + (t_done - t_wake) if n else 0
            self.stats.add(t_done - t_wake, late, lat)
            if late > self.rate.period_ns:
                self.stats.miss(late, (t_wake - late) - t_prev_done)  # the deadline, from the cycle before's end
            t_prev_done = t_done
            self.counters["cycles"] += 1
            self.counters["frames_in"] += n
            self.counters["frames_out"] += n_out
            if wd_every_ns and t_done - last_wd >= wd_every_ns:
                if self.healthy():  # at once when health returns: the next ping is not put off
                    # sent, or not (the socket full or systemd gone: counted apart, never waited on)
                    self.counters["watchdog_pings" if self.notifier.watchdog() else "watchdog_unsent"] += 1
                    last_wd = last_withheld = t_done
                elif t_done - last_withheld >= wd_every_ns:
                    # counted once per half watchdog period: the summary says how long systemd heard
                    # nothing and that the loop withheld it (unhealthy), not that the notifier broke
                    self.counters["watchdog_withheld"] += 1
                    last_withheld = t_done
            if link.counters.down != down_seen[0] and k >= reopen_at[0]:
                down_seen[0], reopen_at[0] = self._reopen(self.link, cfg.bus, k)
            if self.tire_link is not None and self.tire_link.counters.down != down_seen[1] and k >= reopen_at[1]:
                down_seen[1], reopen_at[1] = self._reopen(self.tire_link, cfg.tire_bus, k)
            if on_cycle is not None:
                on_cycle(k, t_now, c)
            if self._want_stats:
                self._want_stats = False
                self.write_stats()
            if tire_state is not None:
                tire_state.poll()
            k += 1
            if k % health_every == 0:
                # the next cycle sends a health frame: its figures (up to this cycle) are prepared now, in this
                # cycle's slack after its outputs went out, not inside the next one between wake-up and output
                self._fill_health(mono() - t_start, health_since)
                health_since = self.stats.n
            if end_ns is not None and t_done >= end_ns:
                break
            if max_cycles is not None and k >= max_cycles:
                break
        self.stats.overruns = self.rate.overruns
        self.run_ns = mono() - t_start
        self.shutdown()

    def _input_poll(self):
        """poll(timeout_s) -> input pending, on the raw socket; None (timer only) on other interfaces."""
        import select

        if not self.link.is_raw:
            log.warning("input_sync needs raw SocketCAN; bus %s runs on the timer", self.cfg.bus)
            return None
        p = select.poll()
        fd = [self.link.fileno()]
        p.register(fd[0], select.POLLIN)

        def poll(timeout_s):
            cur = self.link.fileno()
            if cur != fd[0]:  # reopened after the interface went down
                if fd[0] >= 0:
                    p.unregister(fd[0])
                fd[0] = cur
                if cur < 0:
                    time.sleep(timeout_s)
                    return False
                p.register(cur, select.POLLIN)
            return bool(p.poll(max(timeout_s * 1e3, 0.0)))

        return poll

    def healthy(self) -> bool:
        """The bus works and the loop keeps its schedule: fewer than 10 % of the last health period's
        cycles missed their deadline (the watchdog is fed only then; a single overrun on a shared
        machine is counted and reported, not fatal)."""
        return not (self.faults_active & FAULT_BUS_DOWN) and self._period_miss_ratio < 0.1

    def _reopen(self, link, spec, k):
        """Reopen a link that counted itself down; returns (its down count now, the first cycle of the next
        attempt): at once when it goes down, then at most once a second while it stays down (whichever path,
        however many errors a cycle counts)."""
        self.counters["reopens"] += 1
        try:
            link.close()
            link.open()
        except BusError as exc:
            log.warning("bus %s: reopen failed: %s", spec, exc)
        return link.counters.down, k + self.cfg.cycle_hz

    def _fill_health(self, uptime_ns, since):
        import numpy as np

        from ..dbc import codec
        from ..estimation.layout import D_FAULTS_SINCE, D_SVC_SINCE
        from .cycle import health_faults

        st = self.stats
        comp = st.window(st.compute_ns, since)
        jit = st.window(st.jitter_ns, since)
        lat = st.window(st.latency_ns, since)
        cs = self.cycle.cstate
        crc = int(cs[:-1, codec.MS_CRC_ERR].sum())
        cnt = int(cs[:-1, codec.MS_CNT_ERR].sum())
        errf = int(cs[-1, codec.CS_ERROR_FRAMES])
        prev = self._last_codec or (crc, cnt, errf, 0, 0, 0)
        lc = self.link.counters
        tl = self.tire_link.counters if self.tire_link is not None else None
        bus_err = lc.rx_errors + lc.tx_errors + (tl.rx_errors if tl is not None else 0)
        # the estimator's faults since the last health frame (the cycle adds this cycle's when it encodes)
        faults = int(health_faults(np.int64(self.cycle.est.diag[D_FAULTS_SINCE])))
        faults |= int(self.cycle.est.diag[D_SVC_SINCE])
        faults |= FAULT_CRC if crc > prev[0] else 0
        faults |= FAULT_COUNTER if cnt > prev[1] else 0
        faults |= FAULT_ERROR_FRAMES if errf > prev[2] else 0
        faults |= FAULT_BUS_DOWN if bus_err > prev[3] else 0
        faults |= FAULT_TX_FULL if lc.tx_full > prev[4] else 0
        faults |= FAULT_OVERRUN if self.rate.overruns > prev[5] else 0
        self._period_miss_ratio = (self.rate.overruns - prev[5]) / max(comp.size, 1)
        if self._clock_jumped:
            faults |= FAULT_CLOCK_JUMP
            self._clock_jumped = False
        self._last_codec = (crc, cnt, errf, bus_err, lc.tx_full, self.rate.overruns)
        self.faults_active = faults
        major, minor, patch = (int(x) for x in __version__.split(".")[:3])
        self.cycle.set_health(
            SwVersionMajor=major, SwVersionMinor=minor, SwVersionPatch=patch, ConfigHash=self.hash,
            Uptime=uptime_ns * 1e-9,
            CycleTimeMean=float(comp.mean()) / 1e3 if comp.size else 0.0,
            CycleTimeMax=float(comp.max()) / 1e3 if comp.size else 0.0,
            WakeJitterMax=float(jit.max()) / 1e3 if jit.size else 0.0,
            LatencyMax=float(np.max(lat)) / 1e3 if lat.size else 0.0,
            DeadlineMisses=st.deadline_misses, ActiveFaults=faults,
            ServiceState=SVC_DEGRADED if faults else SVC_RUNNING)
        self.notifier.status(f"cycles={self.counters['cycles']} misses={st.deadline_misses} faults=0x{faults:x}")

    def shutdown(self):
        """Final INVALID frames so that consumers do not keep a stale value, then STOPPING=1."""
        self.notifier.stopping()
        try:
            c = self.cycle
            # the service's faults as of its last health frame go out with the final one too
            c.set_health(ServiceState=SVC_STOPPING, ActiveFaults=self.faults_active)
            c.run(self.link.rx.rows, self.link.rx.t_ns, 0, time.time_ns(), with_health=True, invalid=True)
            self.link.send_rows(c.o_frames, c.n_out(True))
        finally:
            if self.tire_state is not None:
                self.tire_state.stop()
            self.link.close()
            if self.tire_link is not None:
                self.tire_link.close()
            gc.enable()
            for sig, handler in getattr(self, "_old_handlers", {}).items():
                signal.signal(sig, handler if handler is not None else signal.SIG_DFL)

    def write_stats(self, path=None):
        path = path or self.cfg.stats_path or f"/tmp/mufric-ecu-stats-{os.getpid()}.json"
        s = self.stats
        n = min(s.n, s.capacity)
        doc = {"summary": self.summary(), "compute_ns_hist": _hist(s.compute_ns[:n]),
               "jitter_ns_hist": _hist(s.jitter_ns[:n])}
        Path(path).write_text(json.dumps(doc, indent=1))
        return path

    def summary(self) -> dict:
        d = self.stats.summary()
        d.update(self.counters)
        d["link"] = self.link.counters.as_dict()
        if self.tire_link is not None:
            d["tire_link"] = self.tire_link.counters.as_dict()
        if self.cfg.tire_sensor:
            tire = self.cycle.tire
            assert isinstance(tire, TireSource)  # the cycle has a source whenever the service configured one
            ts = tire.ts
            d["tire"] = {"revolutions": int(ts[TS_REVS]), "revolutions_ok": int(ts[TS_OK]),
                         "revolutions_discarded": int(ts[TS_DISCARDED])}
        return d


def _hist(a):
    import numpy as np

    if a.size == 0:
        return {}
    edges = np.unique(np.percentile(a, np.linspace(0, 100, 41)))
    counts, edges = np.histogram(a, bins=edges if edges.size > 1 else 10)
    return {"edges_ns": edges.tolist(), "counts": counts.tolist()}
