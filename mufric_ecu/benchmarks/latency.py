"""The latency check: a trace replayed onto SocketCAN, the daemon's answers recorded with kernel time stamps.

For each friction frame (MUFRIC_MU_WHEEL) the latency is the time since the newest input frame of the trigger ID
before it (by default the trace's most frequent ID: the IMU message), kernel time stamps on both sides;
each trigger frame counts once (a later output that saw no newer input is not a new answer). The floor is the
same measurement against a minimal responder (raw socket; drains, answers the newest trigger frame with a reply
echoing its first 8 bytes, as fast as Python can; replies are matched to their trigger by those bytes), in the
same run on the same machine: the daemon's latency is reported as a ratio to it. Output period jitter is the spread
of the intervals between consecutive friction frames around the daemon's cycle period.

Numba-free: the daemon is a separate process (``mufric-ecu run``), so are the recorder and the responder;
this process only plays the trace and reads the recordings.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ..canio.candump import read_candump
from ..canio.canutils import Candump, canplay
from ..canio.frames import FRAME_BYTES, frame_fields, write_frame
from ..canio.player import play
from ..constants import ID_MU_WHEEL
from ..errors import BusError, MufricError

OUT_ID = ID_MU_WHEEL


def stats_us(a_ns) -> dict:
    a = np.asarray(a_ns, dtype=np.float64) / 1e3
    if a.size == 0:
        return {"p50": None, "p99": None, "p999": None, "max": None, "n": 0}
    return {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)), "p999": float(np.percentile(a, 99.9)),
            "max": float(a.max()), "n": int(a.size)}


def trigger_of(trace) -> int:
    ids = Counter(frame_fields(trace.frames.rows[i])[0] for i in range(trace.n))
    return ids.most_common(1)[0][0]


def pair_latencies(rec, trigger: int, out_id: int = OUT_ID):
    """(latencies ns, output intervals ns, trigger count) from a recording: for each output frame, the time
    since the newest trigger frame before it (the input it is the answer to), counted once per trigger frame
    (a later output that saw no newer input is not a new answer)."""
    in_ns: list[int] = []
    out_ns: list[int] = []
    for i in range(rec.n):
        ident = frame_fields(rec.frames.rows[i])[0]
        if ident == trigger:
            in_ns.append(int(rec.frames.t_ns[i]))
        elif ident == out_id:
            out_ns.append(int(rec.frames.t_ns[i]))
    t_in, t_out = np.array(in_ns, np.int64), np.array(out_ns, np.int64)
    if not t_in.size or not t_out.size:
        return np.zeros(0, np.int64), np.diff(t_out), int(t_in.size)
    j = np.searchsorted(t_in, t_out, side="left") - 1  # newest trigger strictly before each output
    ok = j >= 0
    j, to = j[ok], t_out[ok]
    first = np.ones(j.size, bool)
    first[1:] = j[1:] != j[:-1]
    return to[first] - t_in[j[first]], np.diff(t_out), int(t_in.size)


def pair_echoes(rec, trigger: int, out_id: int = OUT_ID):
    """Floor latencies: each reply of the responder echoes its trigger frame's payload, so it is matched to
    the newest trigger with the same bytes before it (a backlogged responder would otherwise be credited
    with the next, newer trigger)."""
    last = {}
    lat = []
    n_trig = 0
    for i in range(rec.n):
        ident, data, *_ = frame_fields(rec.frames.rows[i])
        t = int(rec.frames.t_ns[i])
        if ident == trigger:
            last[bytes(data[:8])] = t
            n_trig += 1
        elif ident == out_id:
            t_in = last.pop(bytes(data[:8]), None)
            if t_in is not None:
                lat.append(t - t_in)
    return np.array(lat, np.int64), n_trig


class _Notify:
    """A systemd-style notify socket that reads continuously (the datagram queue holds ~10 messages)."""

    def __init__(self, path):
        self.path = str(path)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.sock.settimeout(0.2)
        self.messages = []
        self.ready = threading.Event()
        self._stop = False
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        while not self._stop:
            try:
                m = self.sock.recv(4096).decode(errors="replace")
            except (TimeoutError, OSError):
                continue
            self.messages.append(m)
            if "READY=1" in m:
                self.ready.set()

    def close(self):
        self._stop = True
        self.thread.join(1)
        self.sock.close()


def _recorder(channel, path, workdir):
    ready = Path(workdir) / f"{Path(path).name}.ready"
    p = subprocess.Popen([sys.executable, "-m", "mufric_ecu.canio.recorder", channel, str(path), "--ready", str(ready)],
                         stderr=subprocess.PIPE)
    t0 = time.monotonic()
    while not ready.exists():
        if p.poll() is not None or time.monotonic() - t0 > 120:
            assert p.stderr is not None  # stderr=PIPE
            raise BusError(f"recorder on {channel} did not start: {p.stderr.read().decode(errors='replace')}")
        time.sleep(0.05)
    return p


def _stop(p, timeout=60):
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    try:
        p.wait(timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def responder(channel: str, trigger: int, reply_id: int = OUT_ID, stop=None, ready=None):
    """The floor: answer the newest pending ``trigger`` frame with one 32-byte FD frame ``reply_id`` echoing
    its first 8 bytes, as fast as Python can (the daemon, too, answers the newest input it drained)."""
    from ..canio.rawsock import open_raw, recv_into, send_row

    s = open_raw(channel, fd=True, ids=[trigger], timestamps=False)
    if ready:
        Path(ready).write_text("ready\n")
    s.settimeout(0.1)
    row = np.zeros(FRAME_BYTES, np.uint8)
    out = np.zeros(FRAME_BYTES, np.uint8)
    write_frame(out, reply_id, bytes(32), fd=True, brs=True)
    view = row.data  # a memoryview of the row
    n = 0
    while not (stop is not None and stop()):
        if recv_into(s, view, row) < 0:
            continue
        # like the daemon, answer the newest pending input: drain what queued meanwhile first
        s.setblocking(False)
        while recv_into(s, view, row) >= 0:
            pass
        s.settimeout(0.1)
        out[8:16] = row[8:16]  # echo the trigger's first 8 bytes: the floor's pairing key
        send_row(s, out)
        n += 1
    s.close()
    return n


def _phase(trace, channel, trigger, workdir, name, speed, start_target, can_utils=False):
    """Record while ``trace`` plays; ``start_target()`` starts what answers and returns a stopper.
    ``can_utils``: canplayer plays and candump -L records (canio/canutils.py) instead of this package's
    Python player and recorder."""
    rec_path = Path(workdir) / f"{name}.rec.log"
    stop_target = start_target()
    if can_utils:
        try:
            with Candump(channel, rec_path) as dump:
                played = canplay(trace, channel)
                dump.stop()
        finally:
            info = stop_target()
    else:
        rec = _recorder(channel, rec_path, workdir)
        try:
            played = play(trace, f"socketcan:{channel}", speed=speed)
            time.sleep(0.5)
        finally:
            _stop(rec)
            info = stop_target()
    recd = read_candump(rec_path)
    lat, periods, n_trig = pair_latencies(recd, trigger)
    if name == "floor":
        lat, n_trig = pair_echoes(recd, trigger)
    return {"latency": lat, "periods": periods, "triggers": n_trig, "played": played, "info": info,
            "recording": str(rec_path)}


def measure(trace_path, bus: str = "socketcan:vcan0", attach: bool = False, profile: str = "native",
            vehicle: str = "bmw_320i", rate_hz: int = 1000, speed: float = 1.0, trigger: int | None = None,
            workdir=None, ready_timeout_s: float = 600.0, input_sync: bool = True, can_utils: bool = False,
            log=print) -> dict:
    iface, _, channel = bus.partition(":")
    if iface != "socketcan":
        raise BusError(f"latency needs a SocketCAN interface (socketcan:CHANNEL), got {bus!r}")
    if can_utils and speed != 1.0:
        raise MufricError(f"canplayer plays a trace on its own timing only (--speed {speed:g} needs the Python player)")
    trace = read_candump(trace_path)
    if trace.n == 0:
        raise MufricError(f"{trace_path}: no frames")
    trigger = trigger_of(trace) if trigger is None else trigger
    workdir = Path(workdir or tempfile.mkdtemp(prefix="mufric-latency-"))
    workdir.mkdir(parents=True, exist_ok=True)

    def start_floor():
        # a separate process, as the daemon is: a thread would share this process's GIL with the player
        ready = workdir / "responder.ready"
        p = subprocess.Popen([sys.executable, "-m", "mufric_ecu.benchmarks.latency", "--responder", channel,
                              "--trigger", hex(trigger), "--ready", str(ready)])
        t0 = time.monotonic()
        while not ready.exists() and p.poll() is None and time.monotonic() - t0 < 120:
            time.sleep(0.05)
        return lambda: _stop(p) or {}

    log(f"floor: minimal responder on {channel}, trigger 0x{trigger:X}")
    floor = _phase(trace, channel, trigger, workdir, "floor", speed, start_floor, can_utils)

    def start_daemon():
        if attach:
            return lambda: {}
        sock_dir = Path(tempfile.mkdtemp(prefix="mufric-notify-"))  # not in workdir: 9p cannot hold sockets
        notify = _Notify(sock_dir / "notify.sock")
        summary = workdir / "daemon-summary.json"
        cmd = [sys.executable, "-m", "mufric_ecu.cli.main", "run", "--bus", bus, "--profile", profile, "--vehicle",
               vehicle, "--rate", str(rate_hz), "--summary", str(summary)] + (["--input-sync"] if input_sync else [])
        env = dict(os.environ, NOTIFY_SOCKET=notify.path)
        errlog = open(workdir / "daemon.log", "w")
        p = subprocess.Popen(cmd, env=env, stderr=errlog)
        log(f"daemon: {' '.join(cmd[3:])}; waiting for READY=1")
        t0 = time.monotonic()
        while not notify.ready.wait(0.5):
            if p.poll() is not None or time.monotonic() - t0 > ready_timeout_s:
                _stop(p)
                notify.close()
                errlog.close()
                raise MufricError(f"daemon did not become ready: {(workdir / 'daemon.log').read_text()[-2000:]}")
        log(f"daemon ready after {time.monotonic() - t0:.1f} s")

        def stopper():
            _stop(p)
            notify.close()
            errlog.close()
            return json.loads(summary.read_text()) if summary.is_file() else {}

        return stopper

    daemon = _phase(trace, channel, trigger, workdir, "daemon", speed, start_daemon, can_utils)
    lat, fl = stats_us(daemon["latency"]), stats_us(floor["latency"])
    period_ns = 1e9 / rate_hz
    jitter = np.abs(daemon["periods"] - period_ns) if daemon["periods"].size else np.zeros(0)
    ratio = {q: (lat[q] / fl[q] if lat[q] is not None and fl[q] else None) for q in ("p50", "p99")}
    return {"trace": str(trace_path), "bus": bus, "trigger_id": trigger, "rate_hz": rate_hz, "speed": speed,
            "input_sync": input_sync, "player": "canplayer" if can_utils else "python",
            "latency_us": lat, "floor_us": fl, "ratio": ratio,
            "period_jitter_us": stats_us(jitter), "triggers": daemon["triggers"],
            "answered": int(daemon["latency"].size), "floor_answered": int(floor["latency"].size),
            "played": daemon["played"], "daemon": daemon["info"], "workdir": str(workdir),
            "_lat_ns": daemon["latency"], "_floor_ns": floor["latency"]}


def histogram_png(result: dict, path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label in (("_floor_ns", "floor (minimal responder)"), ("_lat_ns", "mufric-ecu daemon")):
        a = np.asarray(result[key]) / 1e3
        if a.size:
            ax.hist(a, bins=60, alpha=0.6, label=f"{label}, p50 {np.median(a):.0f} us")
    ax.set_xlabel("input-to-output latency (us, kernel time stamps)")
    ax.set_ylabel("frames")
    ax.set_title(f"{Path(result['trace']).name} on {result['bus']}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="internal: the latency floor responder")
    ap.add_argument("--responder", metavar="CHANNEL", required=True)
    ap.add_argument("--trigger", type=lambda s: int(s, 0), required=True)
    ap.add_argument("--ready")
    a = ap.parse_args(argv)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    responder(a.responder, a.trigger, stop=lambda: bool(stopping), ready=a.ready)
    return 0


if __name__ == "__main__":
    sys.exit(main())
