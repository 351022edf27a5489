"""can-utils' compiled player and recorder (``canplayer``, ``candump -L``) as subprocesses.

They keep a trace's timing where a Python thread cannot: in the emulated test VM a Python player fell
1-3.5 s behind a 1 kHz trace's 3 s slice, ``canplayer`` stayed within 5 ms (docs/testing.md). Both come with
Debian's ``can-utils``.
"""

import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from ..canio.candump import CandumpWriter, Trace
from ..errors import BusError

RCVBUF = 8 << 20  # candump -r: a recorder starved by a busy machine must not lose frames


def _tool(name: str) -> str:
    found = shutil.which(name)
    if found is None:
        raise BusError(f"{name} not found: install Debian's can-utils (apt-get install can-utils)")
    return found


def canplay(trace: Trace, channel: str, timeout_s: float = 3600.0) -> dict:
    """Play ``trace`` onto ``channel`` with ``canplayer`` on the trace's own timing; returns ``{"sent": n}``.
    The trace is written out under ``channel``'s name first (canplayer sends on the interface a log line names
    and reads no compressed logs)."""
    exe = _tool("canplayer")
    with tempfile.TemporaryDirectory(prefix="mufric-canplayer-") as d:
        path = Path(d) / "trace.log"
        with CandumpWriter(path, channel) as w:
            w.write_buffer(trace.frames)
        r = subprocess.run([exe, "-I", str(path)], capture_output=True, text=True, timeout=timeout_s)
    if r.returncode != 0:
        raise BusError(f"canplayer on {channel} failed (exit {r.returncode}): {r.stderr.strip()[-500:]}")
    return {"sent": trace.n, "player": "canplayer"}  # canplayer exits non-zero on a frame it could not send


class Candump:
    """``candump -L`` on ``channel`` into ``path`` (kernel receive time stamps, microseconds) until stop();
    also a context manager (stopped on leaving). The 8 MB socket buffer needs root (SO_RCVBUFFORCE); as a
    user candump gets what net.core.rmem_max allows."""

    def __init__(self, channel: str, path):
        exe = _tool("candump")
        self.path = Path(path)
        self._out = open(self.path, "w")
        self.proc = subprocess.Popen([exe, "-L", "-r", str(RCVBUF), channel], stdout=self._out, stderr=subprocess.PIPE)
        # candump prints nothing when it is ready; its socket is bound within milliseconds of starting, and a
        # slow machine gets a second more than the slowest start seen in the guest (0.2 s)
        time.sleep(1.0)
        if self.proc.poll() is not None:
            self._out.close()
            assert self.proc.stderr is not None  # stderr=PIPE
            raise BusError(f"candump on {channel} exited: {self.proc.stderr.read().decode(errors='replace')}")

    def stop(self, settle_s: float = 0.5) -> Path:
        """Stop recording; a candump that had exited by itself (an interface gone) is a BusError."""
        time.sleep(settle_s)  # the last answers of what was just played
        died = self.proc.poll()
        if died is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._out.close()
        assert self.proc.stderr is not None  # stderr=PIPE
        err = self.proc.stderr.read().decode(errors="replace").strip()
        self.proc.stderr.close()
        if died is not None:
            raise BusError(f"candump stopped recording before it was asked to (exit {died}): {err[-500:]}")
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.proc.poll() is None or not self._out.closed:
            try:
                self.stop(settle_s=0.0)
            except BusError:
                if exc[0] is None:
                    raise
