"""Playing a candump trace onto a python-can bus on its original timing (absolute schedule).

Numba-free on purpose (a replayer process should start fast). Sleeps to each frame's due time
on the monotonic clock; gaps under 100 us are not slept (as can.player). A full transmit queue is
retried briefly, then the frame is counted as dropped.
"""

import time

from ..canio.buslink import parse_bus_spec
from ..canio.candump import Trace
from ..canio.frames import frame_fields
from ..errors import BusError


def play(trace: Trace, bus_spec: str, loop: int = 1, fd: bool = True, stop=None, bus=None, speed: float = 1.0,
         ids=None, ready=None, **options) -> dict:
    """Returns counters: sent, dropped, late_max_us. ``stop``: a callable polled between frames;
    ``ids``: send only frames with these IDs (default: all); ``ready``: called once the frames are
    prepared, just before the first is due (building 72 000 messages takes a second or more)."""
    spec = parse_bus_spec(bus_spec)
    if spec.interface == "socketcan" and bus is None and not options:
        return play_raw(trace, spec.channel, loop=loop, stop=stop, speed=speed, ids=ids, ready=ready)
    import can

    own = bus is None
    if own:
        try:
            bus = can.Bus(interface=spec.interface, channel=spec.channel, fd=fd, **options)
        except Exception as exc:
            raise BusError(f"bus {spec}: cannot open: {exc}") from exc
    n = trace.n
    msgs = []
    keep = []
    for i in range(n):
        ident, data, is_fd, brs, ext, rtr, err = frame_fields(trace.frames.rows[i])
        if ids is not None and ident not in ids:
            continue
        keep.append(i)
        msgs.append(can.Message(arbitration_id=ident, data=data, is_fd=is_fd, bitrate_switch=brs, is_extended_id=ext,
                                is_remote_frame=rtr, is_error_frame=err))
    t_rel = (trace.frames.t_ns[keep] - trace.frames.t_ns[0]) if n else []
    n = len(msgs)
    sent = dropped = 0
    late_max = 0
    if ready is not None:
        ready()
    try:
        for _ in range(loop):
            t0 = time.monotonic_ns()
            for i in range(n):
                if stop is not None and stop():
                    return {"sent": sent, "dropped": dropped, "late_max_us": late_max / 1e3}
                due = t0 + int(t_rel[i] / speed)
                now = time.monotonic_ns()
                if due - now > 100_000:
                    time.sleep((due - now) / 1e9)
                late_max = max(late_max, time.monotonic_ns() - due)
                try:
                    bus.send(msgs[i], timeout=0.005)
                    sent += 1
                except can.CanError:
                    dropped += 1
    finally:
        if own:
            bus.shutdown()
    return {"sent": sent, "dropped": dropped, "late_max_us": late_max / 1e3}


def play_raw(trace: Trace, channel: str, loop: int = 1, stop=None, speed: float = 1.0, ids=None, ready=None) -> dict:
    """``play`` on a raw SocketCAN socket (no python-can: starts at once, sends with less overhead)."""
    from ..canio.rawsock import open_raw, send_row

    s = open_raw(channel, fd=True, timestamps=False)
    rows = trace.frames.rows[: trace.n]
    keep = [i for i in range(trace.n) if ids is None or frame_fields(rows[i])[0] in ids]
    t_rel = [(int(trace.frames.t_ns[i]) - int(trace.frames.t_ns[0])) for i in keep]
    sent = dropped = down = 0
    late_max = 0
    if ready is not None:
        ready()
    try:
        for _ in range(loop):
            t0 = time.monotonic_ns()
            for j, i in enumerate(keep):
                if stop is not None and stop():
                    return {"sent": sent, "dropped": dropped, "down": down, "late_max_us": late_max / 1e3}
                due = t0 + int(t_rel[j] / speed)
                now = time.monotonic_ns()
                if due - now > 100_000:
                    time.sleep((due - now) / 1e9)
                late_max = max(late_max, time.monotonic_ns() - due)
                r = send_row(s, rows[i])
                if r == 0:
                    sent += 1
                elif r == 1:
                    time.sleep(0.0005)  # queue full: one retry, then count it
                    if send_row(s, rows[i]) == 0:
                        sent += 1
                    else:
                        dropped += 1
                else:
                    down += 1
    finally:
        s.close()
    return {"sent": sent, "dropped": dropped, "down": down, "late_max_us": late_max / 1e3}
