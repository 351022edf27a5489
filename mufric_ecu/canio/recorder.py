"""Record every frame on a SocketCAN interface, with kernel receive time stamps, to a candump -L log.

Numba- and python-can-free (raw socket, canio/rawsock.py) so that it starts at once even in the
emulated test VM. Runs until ``--duration`` elapses or SIGTERM/SIGINT; ``--ready FILE`` is created
once the socket is bound (so a caller knows nothing sent afterwards is missed).

    python -m mufric_ecu.canio.recorder vcan0 out.log [--duration 10] [--ready FILE]
"""

import argparse
import signal
import socket
import sys
import time
from pathlib import Path

import numpy as np

from ..canio.candump import CandumpWriter
from ..canio.frames import FRAME_BYTES
from ..canio.rawsock import open_raw, recv_into


def record(channel: str, out_path, duration_s: float | None = None, stop=None, ready=None,
           rcvbuf: int = 8 << 20) -> dict:
    s = open_raw(channel, fd=True, errors=True, blocking=True)
    try:
        s.setsockopt(socket.SOL_SOCKET, 33, rcvbuf)  # SO_RCVBUFFORCE (root): a slow writer must not lose frames
    except OSError:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(0.1)
    row = np.zeros(FRAME_BYTES, np.uint8)
    view = row.data  # a memoryview of the row
    n = errors = 0
    end = time.monotonic() + duration_s if duration_s else None
    if ready:
        Path(ready).write_text("ready\n")
    with CandumpWriter(out_path, channel) as w:
        while not (stop is not None and stop()) and (end is None or time.monotonic() < end):
            t = recv_into(s, view, row)
            if t == -1:
                continue
            if t == -2:
                errors += 1
                time.sleep(0.01)  # interface down: keep listening
                continue
            w.write_row(t or time.time_ns(), row)
            n += 1
    s.close()
    return {"frames": n, "errors": errors}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Record a SocketCAN interface to a candump -L log (kernel times).")
    ap.add_argument("channel")
    ap.add_argument("output")
    ap.add_argument("--duration", type=float)
    ap.add_argument("--ready", help="create this file once listening")
    a = ap.parse_args(argv)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    signal.signal(signal.SIGINT, lambda *_: stopping.append(1))
    r = record(a.channel, a.output, a.duration, stop=lambda: bool(stopping), ready=a.ready)
    print(f"{a.output}: {r['frames']} frames recorded, {r['errors']} receive errors", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
