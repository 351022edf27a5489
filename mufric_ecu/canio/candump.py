"""Reading and writing ``candump -L`` traces, classic and CAN FD.

Line format (can-utils ``lib.c``): ``(<sec>.<usec>) <channel> <frame>`` where
``<frame>`` is ``<id>#<hex data>`` (classic), ``<id>#R[<dlc>]`` (remote),
``<id>##<flags nibble><hex data>`` (CAN FD). A 3-digit ID is standard, an 8-digit
one extended (or an error frame when it carries CAN_ERR_FLAG). Timestamps become
int64 nanoseconds without passing through a float. ``.gz`` files are read and
written transparently.

Lenient reading (the default for replay) skips and counts malformed lines;
strict reading raises :class:`TraceError` naming file and line.
"""

import gzip
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TraceError
from .frames import CAN_EFF_MASK, CAN_ERR_FLAG, CANFD_BRS, CANFD_ESI, FD_LENGTHS, FrameBuffer, frame_fields

_HEX = set("0123456789abcdefABCDEF")
MAX_REPORTED = 20


@dataclass
class Trace:
    frames: FrameBuffer
    channels: list  # per frame: index into channel_names
    channel_names: list
    lines: int = 0
    skipped: int = 0
    time_backwards: int = 0
    errors: list = field(default_factory=list)  # first MAX_REPORTED "file:line: reason"

    @property
    def n(self) -> int:
        return self.frames.n

    def summary(self) -> str:
        s = f"{self.n} frames from {self.lines} lines"
        if self.skipped:
            s += f", {self.skipped} malformed lines skipped"
        if self.time_backwards:
            s += f", {self.time_backwards} timestamps going backwards"
        return s


def _open_text(path: Path, mode: str):
    if str(path).endswith(".gz"):
        return io.TextIOWrapper(gzip.open(path, mode + "b"), encoding="ascii", errors="replace", newline="\n")
    return open(path, mode, encoding="ascii", errors="replace", newline="\n")


def parse_timestamp_ns(text: str) -> int:
    if not (text.startswith("(") and text.endswith(")")):
        raise ValueError("timestamp not in parentheses")
    body = text[1:-1]
    sec, dot, frac = body.partition(".")
    if not sec.isdigit() or (dot and not frac.isdigit()) or len(frac) > 9:
        raise ValueError(f"bad timestamp {text!r}")
    return int(sec) * 1_000_000_000 + (int(frac.ljust(9, "0")) if frac else 0)


def parse_frame(text: str) -> tuple:
    """(can_id, data, fd, brs, esi, extended, rtr, error) of a ``<id>#...`` frame field."""
    ident, sep, rest = text.partition("#")
    if not sep or not ident or any(ch not in _HEX for ch in ident) or len(ident) not in (3, 8):
        raise ValueError(f"bad frame {text!r}")
    can_id = int(ident, 16)
    extended = len(ident) == 8
    error = extended and bool(can_id & CAN_ERR_FLAG)
    if extended:
        can_id &= CAN_EFF_MASK
        extended = not error
    elif can_id > 0x7FF:
        raise ValueError(f"standard ID {ident} out of range")
    fd = brs = esi = rtr = False
    if rest.startswith("#"):
        fd = True
        if len(rest) < 2 or rest[1] not in _HEX:
            raise ValueError(f"bad CAN FD flags in {text!r}")
        flags = int(rest[1], 16)
        brs, esi = bool(flags & CANFD_BRS), bool(flags & CANFD_ESI)
        hexdata = rest[2:]
    elif rest[:1] in ("R", "r"):
        rtr = True
        hexdata = ""
    else:
        hexdata = rest
    hexdata = hexdata.replace(".", "")  # candump -L never writes separators, but some tools do
    if len(hexdata) % 2 or any(ch not in _HEX for ch in hexdata):
        raise ValueError(f"bad data in {text!r}")
    data = bytes.fromhex(hexdata)
    if fd:
        if len(data) not in FD_LENGTHS:
            raise ValueError(f"CAN FD payload of {len(data)} bytes is not a valid FD length")
    elif len(data) > 8:
        raise ValueError(f"classic frame with {len(data)} data bytes")
    return can_id, data, fd, brs, esi, extended, rtr, error


def read_candump(path, strict: bool = False, capacity: int | None = None) -> Trace:
    """Read a whole candump -L file into a :class:`Trace`."""
    path = Path(path)
    try:
        fh = _open_text(path, "r")
        with fh:
            lines = fh.read().split("\n")
    except OSError as exc:
        raise TraceError(f"{path}: {exc.strerror or exc}") from exc
    except (EOFError, gzip.BadGzipFile) as exc:
        raise TraceError(f"{path}: truncated or corrupt gzip file ({exc})") from exc
    buf = FrameBuffer(capacity or max(len(lines), 1))
    trace = Trace(buf, [], [])
    chan_index: dict[str, int] = {}
    last_t = None
    for lineno, line in enumerate(lines, 1):
        line = line.strip()
        if not line:
            continue
        trace.lines += 1
        try:
            parts = line.split()
            # python-can's writer may append " R"/" T" (direction): accept and ignore it
            if len(parts) == 4 and parts[3] in ("R", "T"):
                parts = parts[:3]
            if len(parts) != 3:
                raise ValueError("expected '(<time>) <channel> <id>#<data>'")
            t_ns = parse_timestamp_ns(parts[0])
            can_id, data, fd, brs, esi, ext, rtr, err = parse_frame(parts[2])
        except ValueError as exc:
            if strict:
                raise TraceError(f"{path}:{lineno}: {exc}") from None
            trace.skipped += 1
            if len(trace.errors) < MAX_REPORTED:
                trace.errors.append(f"{path}:{lineno}: {exc}")
            continue
        if last_t is not None and t_ns < last_t:
            if strict:
                raise TraceError(f"{path}:{lineno}: timestamp goes backwards")
            trace.time_backwards += 1
        last_t = t_ns
        ch = chan_index.setdefault(parts[1], len(chan_index))
        if not buf.append(t_ns, can_id, data, fd, brs, ext, rtr, err):
            raise TraceError(f"{path}: more than {buf.capacity} frames")
        trace.channels.append(ch)
    trace.channel_names = list(chan_index)
    return trace


def format_line(t_ns: int, channel: str, can_id: int, data: bytes, fd=False, brs=False, esi=False,
                extended=False, rtr=False, error=False) -> str:
    sec, rem = divmod(int(t_ns), 1_000_000_000)
    ts = f"({sec}.{rem // 1000:06d})"
    if error:
        ident = f"{(can_id & CAN_EFF_MASK) | CAN_ERR_FLAG:08X}"
    elif extended:
        ident = f"{can_id:08X}"
    else:
        ident = f"{can_id:03X}"
    if rtr:
        body = "R"
    elif fd:
        body = f"#{(CANFD_BRS if brs else 0) | (CANFD_ESI if esi else 0):X}{data.hex().upper()}"
    else:
        body = data.hex().upper()
    return f"{ts} {channel} {ident}#{body}"


class CandumpWriter:
    """Writes frames as candump -L lines (accepted by ``canplayer`` and python-can)."""

    def __init__(self, path, channel: str = "can0"):
        self.path = Path(path)
        self.channel = channel
        self._fh = _open_text(self.path, "w")
        self.count = 0

    def write(self, t_ns, can_id, data, fd=False, brs=False, extended=False, rtr=False, error=False, channel=None):
        self._fh.write(format_line(t_ns, channel or self.channel, can_id, data, fd, brs, False, extended, rtr,
                                   error) + "\n")
        self.count += 1

    def write_row(self, t_ns, row, channel=None):
        ident, data, fd, brs, ext, rtr, err = frame_fields(row)
        self.write(t_ns, ident, data, fd, brs, ext, rtr, err, channel)

    def write_buffer(self, buf: FrameBuffer, channel=None):
        for i in range(buf.n):
            self.write_row(int(buf.t_ns[i]), buf.rows[i], channel)

    def close(self):
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def trace_rows(trace: Trace) -> np.ndarray:
    return trace.frames.rows[: trace.n]
