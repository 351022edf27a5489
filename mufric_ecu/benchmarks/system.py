"""Whole-process figures: start-up to the first output frame (cold and warm numba cache), resident
memory after warm-up, allocation check; and the I/O path a user would write first (python-can recv per
frame + cantools decode + the same jitted step + cantools encode + send) next to the project's path
(batch drain + one njit cycle call + send), both on python-can's virtual bus in the same run."""

import json
import os
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import MufricError

_STARTUP = r"""
import time, sys
t0 = time.perf_counter()
import numpy as np
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.canio.frames import FRAME_BYTES
v = load_vehicle(); c = Cycle(load_profile("native", v), v)
c.run(np.zeros((1, FRAME_BYTES), np.uint8), np.zeros(1, np.int64), 0, 10**12, with_health=True)
print(time.perf_counter() - t0)
"""


# A gateway installs the runtime dependencies only. With scipy importable (the extras: sim, test) numba's
# array-math module imports scipy.linalg when it loads, to probe for BLAS the kernels do not use: 0.2-0.4 s of
# every start here. The start-up is measured as installed (scipy hidden from the process) and as this
# environment has it.
_WITHOUT_EXTRAS = "import sys\nsys.modules['scipy'] = None  # as a runtime-only install\n"
WARM_RUNS = 3


def startup_s() -> dict:
    """Process start (interpreter + imports + configuration + compile or cache load) to the first
    encoded output frame, in a fresh process: with an empty cache (cold), then with it (warm, the median of
    WARM_RUNS), both without the extras; and warm with this environment's extras (``warm_with_extras``)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}

        def once(code: str) -> float:
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                raise RuntimeError(r.stderr[-500:])
            return wall

        cold = once(_WITHOUT_EXTRAS + _STARTUP)
        warm = [once(_WITHOUT_EXTRAS + _STARTUP) for _ in range(WARM_RUNS)]
        extras = [once(_STARTUP) for _ in range(WARM_RUNS)]
        return {"cold": cold, "warm": float(np.median(warm)), "warm_with_extras": float(np.median(extras))}


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def allocations() -> dict:
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.benchmarks.alloc_check"], capture_output=True, text=True)
    d = json.loads(r.stdout.strip().splitlines()[-1])
    return {"in_step": d["in_step_allocations"], "boxing_unfreed": d["boxing_unfreed"],
            "py_blocks_growth": d["py_blocks_growth"]}


def io_paths(n_cycles: int = 3000) -> dict:
    """Per-cycle time of the paths, each draining the 2 native input frames of a cycle and sending the 2
    friction frames back: the project's on python-can's virtual bus ("project"), the project's raw SocketCAN
    path over its AF_UNIX SOCK_SEQPACKET stand-in ("project_raw": recvmmsg into the frame buffer and sendmmsg
    inside the cycle's njit call, canio/mmsg.py, the path a gateway runs; "project_raw_recvmsg": the same socket
    drained by Python's recvmsg_into per frame, the path before), and the python-can + cantools baseline on the
    virtual bus."""
    import can
    from cantools.autosar.end_to_end import apply_profile5_crc

    from ..canio.buslink import BusLink
    from ..canio.frames import frame_fields
    from ..canio.seqpacket import Peer
    from ..config.vehicle import load_vehicle
    from ..dbc.codec import MS_SAMPLE_T_NS
    from ..dbc.database import native_dbc
    from ..dbc.layout import e2e_of
    from ..runtime.cycle import Cycle
    from .codec import _stats_us, input_cycles

    profile, cycles = input_cycles(256)
    msgs = [[can.Message(arbitration_id=frame_fields(b.rows[i])[0], data=frame_fields(b.rows[i])[1], is_fd=True,
                         bitrate_switch=True, is_extended_id=False) for i in range(b.n)] for b in cycles]
    v = load_vehicle()
    db = native_dbc()
    out_msgs = [db.get_message_by_name(n) for n in ("MUFRIC_MU_WHEEL", "MUFRIC_MU_ROAD")]
    res = {}
    records = [[bytes(b.rows[i]) for i in range(b.n)] for b in cycles]
    canfd = struct.Struct("=IBB2x64s")  # struct canfd_frame, as a user of a raw socket would pack it
    for name in ("project", "project_raw", "project_raw_recvmsg", "baseline", "baseline_raw"):
        chan = f"bench-{name}-{time.monotonic_ns()}"
        sender = can.Bus(interface="virtual", channel=chan)
        sink = can.Bus(interface="virtual", channel=chan)
        cyc = Cycle(profile, v)
        cyc.warmup()
        peer = None
        fast = None
        if name.startswith("project_raw") or name == "baseline_raw":
            peer = Peer(chan)
            link = BusLink(f"seqpacket:{chan}").open()
            peer.accept(10)
            if name == "project_raw":
                fast = link.fast_io(cyc.o_frames)
        else:
            link = BusLink(f"virtual:{chan}", frame_ids=profile.frame_ids).open()
        times = np.empty(n_cycles, dtype=np.int64)
        ids = {m.name: m.frame_id for m in profile.messages}
        by_msg: dict[int, list[tuple[int, str, float]]] = {fid: [] for fid in ids.values()}
        for slot, im in enumerate(profile.inputs):
            if im is not None:
                by_msg[ids[im.message]].append((slot, im.signal, im.k))
        msg_row = {fid: cyc.layout.message_row(fid) for fid in ids.values()}
        t_ns = 10**12
        for k in range(n_cycles):
            if peer is not None:
                for rec in records[k % 256]:
                    peer.send(rec)
            else:
                for m in msgs[k % 256]:
                    sender.send(m)
            t_ns += 1_000_000
            t0 = time.perf_counter_ns()
            if fast is not None:
                cyc.run_io(fast, t_ns, n_send=2)
            elif name.startswith("project"):
                n = link.drain()
                cyc.run(link.rx.rows, link.rx.t_ns, n, t_ns)
                link.send_rows(cyc.o_frames, 2)
            elif name == "baseline":
                while (m := link.bus.recv(0)) is not None:
                    d = db.decode_message(m.arbitration_id, bytes(m.data), decode_choices=False)
                    row = msg_row[m.arbitration_id]
                    for slot, sig, kf in by_msg[m.arbitration_id]:
                        cyc.u[slot] = d[sig] * kf
                    cyc.cstate[row, MS_SAMPLE_T_NS] = int(m.timestamp * 1e9)  # the baseline: receive times
                cyc.run(link.rx.rows, link.rx.t_ns, 0, t_ns)  # the same jitted step, on the values decoded above
                for om in out_msgs:
                    data = db.encode_message(om.frame_id, {s.name: 0 for s in om.signals}, strict=False)
                    link.bus.send(can.Message(arbitration_id=om.frame_id, is_fd=True, is_extended_id=False,
                                              data=apply_profile5_crc(data, e2e_of(om)[1])))
            else:  # the baseline on the raw socket: recv per frame, struct, cantools, the same step, send
                sock = link._sock
                while True:
                    try:
                        rec = sock.recv(72)
                    except BlockingIOError:
                        break
                    fid, ln, _flags, payload = canfd.unpack(rec.ljust(72, b"\0"))
                    fid &= 0x7FF
                    d = db.decode_message(fid, payload[:ln], decode_choices=False)
                    row = msg_row[fid]
                    for slot, sig, kf in by_msg[fid]:
                        cyc.u[slot] = d[sig] * kf
                    cyc.cstate[row, MS_SAMPLE_T_NS] = time.time_ns()
                cyc.run(link.rx.rows, link.rx.t_ns, 0, t_ns)
                for om in out_msgs:
                    out = apply_profile5_crc(db.encode_message(om.frame_id, {s.name: 0 for s in om.signals},
                                                               strict=False), e2e_of(om)[1])
                    assert out is not None  # our own messages carry their E2E profile
                    sock.send(canfd.pack(om.frame_id, len(out), 0x04, bytes(out)))
            times[k] = time.perf_counter_ns() - t0
            if peer is not None:
                peer.recv_all()
            while sink.recv(0) is not None:
                pass
        link.close()
        if peer is not None:
            peer.close()
        sender.shutdown()
        sink.shutdown()
        res[name] = _stats_us(times[100:])
    res["vs_baseline"] = res["baseline"]["p50"] / res["project"]["p50"]
    res["raw_vs_baseline"] = res["baseline"]["p50"] / res["project_raw"]["p50"]
    res["raw_recvmsg_vs_baseline"] = res["baseline"]["p50"] / res["project_raw_recvmsg"]["p50"]
    # on the same link: the raw socket as a user would drive it from Python with cantools
    res["raw_vs_baseline_raw"] = res["baseline_raw"]["p50"] / res["project_raw"]["p50"]
    return res


def live_loop(seconds: float = 10.0, fixture: str = "sixdof_40kmh_braking", rate_hz: int = 1000,
              fifo_priority: int = 0, link: str = "seqpacket", sample_s: float = 0.0, progress=None) -> dict:
    """The service's own loop at ``rate_hz``, a committed simulated fixture (native profile, 1 kHz inputs)
    played into it by a thread on its timing, looped for as long as the run lasts: its cycle compute time,
    wake-up lateness and deadline misses as the service records them, and the process's RSS afterwards.

    ``link``: ``seqpacket`` - the product's raw SocketCAN path (recvmsg_into into the frame buffer, sendmsg)
    over its AF_UNIX SOCK_SEQPACKET stand-in (canio/seqpacket.py), the path a gateway runs; ``virtual`` -
    python-can's in-process virtual bus, whose per-message Python objects the raw path never creates. The
    player shares the GIL with the loop either way (on a gateway the kernel delivers the frames).
    ``fifo_priority`` > 0 runs the loop under SCHED_FIFO (the service's real-time set-up, required: an error
    where the scheduler refuses it). ``sample_s`` > 0 (the soak): the loop runs in stretches of that length,
    and after each the RSS, that stretch's cycle times and the counters so far are kept (``samples``) and
    passed to ``progress(sample)``; the loop's schedule re-anchors at each stretch."""
    import math
    import threading

    from ..canio.candump import read_candump
    from ..dbc import codec
    from ..runtime.service import Service
    from ..runtime.service_config import RealtimeConfig, ServiceConfig
    from ..sim.fixtures import fixture_trace

    if link not in ("seqpacket", "virtual"):
        raise ValueError(f"link must be seqpacket or virtual, got {link!r}")
    trace = read_candump(fixture_trace(fixture))
    chan = f"mufric-bench-live-{os.getpid()}"
    rt = RealtimeConfig(sched_fifo_priority=fifo_priority, required=True) if fifo_priority > 0 else RealtimeConfig()
    svc = Service(ServiceConfig(bus=f"{link}:{chan}", profile="native", vehicle="bmw_320i", cycle_hz=rate_hz,
                                realtime=rt))
    done = threading.Event()
    span_s = max(float(trace.frames.t_ns[trace.n - 1] - trace.frames.t_ns[0]) * 1e-9, 1e-3) if trace.n else 1.0
    loops = math.ceil(seconds / span_s) + 1
    if link == "seqpacket":
        from ..canio.seqpacket import Peer

        peer = Peer(chan)
        # the link connects after the warm-up, which compiles on a cold numba cache (a minute or more)
        accepted = threading.Thread(target=peer.accept, args=(900.0,), daemon=True)
        accepted.start()
        svc.start()
        accepted.join(60.0)
        if peer.conn is None:
            raise RuntimeError(f"seqpacket:{chan}: the service's link did not connect")
        records = [bytes(trace.frames.rows[i]) for i in range(trace.n)]
        t_rel = (trace.frames.t_ns[: trace.n] - trace.frames.t_ns[0]).tolist()

        def feed():
            for _ in range(loops):
                t0 = time.monotonic_ns()
                for rec, dt in zip(records, t_rel, strict=True):
                    if done.is_set():
                        return
                    wait = t0 + dt - time.monotonic_ns()
                    if wait > 100_000:
                        time.sleep(wait / 1e9)
                    try:
                        peer.send(rec)
                        if dt % 10_000_000 < 1_000_000:
                            peer.recv_all()  # the outputs, read as a consumer would (the socket's buffer is finite)
                    except (BrokenPipeError, ConnectionResetError):
                        return  # the service has shut down and closed its end

        th = threading.Thread(target=feed, daemon=True)
    else:
        from ..canio.player import play

        peer = None
        svc.start()
        th = threading.Thread(target=play, args=(trace, f"virtual:{chan}"),
                              kwargs={"stop": done.is_set, "loop": loops}, daemon=True)
    rss_warm = rss_mb()
    th.start()
    samples = []
    if sample_s > 0:
        # sampled from the loop's own cycle callback (its run ends with the service's shutdown): a sample costs
        # the cycle it is taken in a few milliseconds, one deadline miss a sample at most
        mark = {"next": sample_s, "t0": time.monotonic()}
        since = [0]  # the cycle index the stretch began at

        def take(k, t_ns, cy):
            ran = time.monotonic() - mark["t0"]
            if ran < mark["next"]:
                return
            c = svc.counters  # not svc.summary(): its percentiles over the whole ring would cost deadlines
            lk = svc.link.counters.as_dict()
            sample = {"t_s": round(mark["next"], 3), "rss_mb": rss_mb(),
                      "cycle_us": svc.stats.summary(since=since[0]).get("compute_us"),
                      "cycles": c["cycles"], "deadline_misses": svc.stats.deadline_misses,
                      "overruns": svc.rate.overruns, "frames_in": c["frames_in"],
                      "faults_active": int(svc.faults_active),
                      "counter_errors": int(cy.cstate[:-1, codec.MS_CNT_ERR].sum()),
                      "crc_errors": int(cy.cstate[:-1, codec.MS_CRC_ERR].sum()),
                      "tx_full": lk["tx_full"]}
            samples.append(sample)
            since[0], mark["next"] = svc.stats.n, mark["next"] + sample_s
            if progress is not None:
                progress(sample)

        run_s = seconds + 0.5 * sample_s  # the last sample falls inside the run
    before = _cpu_accounting()
    if sample_s > 0:
        svc.run(duration_s=run_s, on_cycle=take)
    else:
        svc.run(duration_s=seconds)
    after = _cpu_accounting()
    done.set()
    th.join(2.0)
    if peer is not None:
        peer.close()
    s = svc.summary()
    return {"seconds": seconds, "run_s": svc.run_ns / 1e9, "rate_hz": rate_hz, "fixture": fixture, "link": link,
            "sched_fifo_priority": fifo_priority, "cycles": s["cycles"],
            "cycle_us": s.get("compute_us"), "wake_late_us": s.get("jitter_us"), "deadline_misses":
            s["deadline_misses"], "overruns": s["overruns"], "frames_in": s["frames_in"], "frames_out": s["frames_out"],
            "rss_mb_warm": rss_warm, "rss_mb_after": rss_mb(), "pid": os.getpid(), "loops": loops,
            "misses": {**svc.stats.miss_causes(),
                       **{k: after[k] - before[k] for k in after}},
            **({"samples": samples} if samples else {})}


def _cpu_accounting() -> dict:
    """The calling thread's context switches (getrusage) and the machine's stolen CPU time (/proc/stat: time
    the hypervisor ran something else on this guest's virtual CPUs, all of them, in seconds)."""
    import resource

    ru = resource.getrusage(getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF))
    steal = float("nan")
    try:
        with open("/proc/stat") as fh:
            fields = fh.readline().split()
        if fields[0] == "cpu" and len(fields) > 8:
            steal = int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError):
        pass
    return {"involuntary_switches": ru.ru_nivcsw, "voluntary_switches": ru.ru_nvcsw, "host_steal_s": steal}


def live_loop_process(seconds: float = 10.0, fifo_priority: int = 0, link: str = "seqpacket",
                      sample_s: float = 0.0) -> dict:
    """:func:`live_loop` in a fresh process (the service and its player thread, nothing of the bench), so
    that its RSS figures are the running service's. With ``sample_s`` (the soak) the process's progress
    lines, one a sample, go to this process's stderr as they come."""
    cmd = [sys.executable, "-m", "mufric_ecu.benchmarks.system", "--live-seconds", str(seconds),
           "--fifo", str(fifo_priority), "--link", link, "--sample-seconds", str(sample_s)]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=None if sample_s else subprocess.PIPE, text=True,
                       timeout=seconds * 3 + 300)
    if r.returncode != 0:
        raise MufricError(f"live loop process failed (exit {r.returncode}): {(r.stderr or '').strip()[-500:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def soak_summary(live: dict) -> dict:
    """What a soak's samples say: RSS growth after the first sample, cycle time early against late, counters."""
    sm = live["samples"]
    first, last = sm[0], sm[-1]
    fed = [b["frames_in"] - a["frames_in"] for a, b in zip(sm, sm[1:], strict=False)]
    return {"minutes": live["seconds"] / 60, "samples": len(sm),
            "frames_in_min_per_stretch": min(fed) if fed else sm[0]["frames_in"],  # a feed that stopped shows
            "rss_mb_first": first["rss_mb"],
            "rss_mb_last": last["rss_mb"], "rss_mb_max": max(x["rss_mb"] for x in sm),
            "rss_growth_mb": last["rss_mb"] - first["rss_mb"],
            "cycle_p99_us_first": (first["cycle_us"] or {}).get("p99"),
            "cycle_p99_us_last": (last["cycle_us"] or {}).get("p99"),
            "cycle_p99_us_max": max((x["cycle_us"] or {}).get("p99", 0.0) for x in sm),
            "deadline_misses": last["deadline_misses"], "overruns": last["overruns"], "cycles": last["cycles"],
            "counter_errors": last["counter_errors"], "crc_errors": last["crc_errors"], "tx_full": last["tx_full"],
            "faults_active_seen": sorted({x["faults_active"] for x in sm}), "trace_loops_played": live["loops"]}


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="The service's live loop (one JSON line).")
    ap.add_argument("--live-seconds", type=float, default=10.0)
    ap.add_argument("--fifo", type=int, default=0)
    ap.add_argument("--link", choices=("seqpacket", "virtual"), default="seqpacket",
                    help="the raw path's SOCK_SEQPACKET stand-in (default) or python-can's virtual bus")
    ap.add_argument("--sample-seconds", type=float, default=0.0, help="the soak: sample every this many seconds")
    a = ap.parse_args()

    def _progress(x):
        c = x["cycle_us"] or {}
        sys.stderr.write(f"  soak {x['t_s'] / 60:6.1f} min: RSS {x['rss_mb']:.1f} MB, cycle p50 "
                         f"{c.get('p50', 0):.0f} us p99 {c.get('p99', 0):.0f} us, {x['deadline_misses']} deadline "
                         f"misses, {x['counter_errors']} counter errors, faults 0x{x['faults_active']:X}\n")
        sys.stderr.flush()

    sys.stdout.write(json.dumps(live_loop(a.live_seconds, fifo_priority=a.fifo, link=a.link,
                                          sample_s=a.sample_seconds, progress=_progress)) + "\n")
