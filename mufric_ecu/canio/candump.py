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
from .candump_scan import L_SLOW, MAX_CHANNEL_BYTES, MAX_CHANNELS, count_lines, scan
from .frames import (
    CAN_EFF_MASK,
    CAN_ERR_FLAG,
    CANFD_BRS,
    CANFD_ESI,
    FD_LENGTHS,
    FRAME_BYTES,
    FrameBuffer,
    frame_fields,
    write_frame,
)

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
    t = int(sec) * 1_000_000_000 + (int(frac.ljust(9, "0")) if frac else 0)
    if t >= 1 << 63:
        raise ValueError(f"timestamp {text!r} beyond int64 nanoseconds")
    return t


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


def _parse_line(line: str) -> tuple:
    """(channel, t_ns, frame fields as parse_frame's) of one stripped, non-blank line; ValueError names the
    fault."""
    parts = line.split()
    # python-can's writer may append " R"/" T" (direction): accept and ignore it
    if len(parts) == 4 and parts[3] in ("R", "T"):
        parts = parts[:3]
    if len(parts) != 3:
        raise ValueError("expected '(<time>) <channel> <id>#<data>'")
    return parts[1], parse_timestamp_ns(parts[0]), parse_frame(parts[2])


def _read_bytes(path: Path) -> bytes:
    try:
        if str(path).endswith(".gz"):
            with gzip.open(path, "rb") as fh:
                return fh.read()
        return path.read_bytes()
    except OSError as exc:
        raise TraceError(f"{path}: {exc.strerror or exc}") from exc
    except (EOFError, gzip.BadGzipFile) as exc:
        raise TraceError(f"{path}: truncated or corrupt gzip file ({exc})") from exc


def read_candump(path, strict: bool = False, capacity: int | None = None) -> Trace:
    """Read a whole candump -L file into a :class:`Trace`.

    One njit pass (candump_scan.py) reads the canonical lines into the frame buffer; the lines it leaves are
    read here by the line parser, which also names every malformed one."""
    path = Path(path)
    raw = _read_bytes(path)
    data = np.frombuffer(raw, np.uint8)
    n_lines, slots = count_lines(data)
    cap = capacity or max(n_lines, 1)
    buf = FrameBuffer(cap)
    direct = cap >= slots  # the scan writes into the buffer itself (always, unless a capacity was given)
    if direct:
        rows, t_ns = buf.rows, buf.t_ns
    else:
        rows, t_ns = np.zeros((slots, FRAME_BYTES), np.uint8), np.zeros(slots, np.int64)
    m = max(slots, 1)
    kind, chan = np.empty(m, np.int8), np.full(m, -1, np.int64)
    line_no, lo, hi = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    tab, tab_len = np.zeros((MAX_CHANNELS, MAX_CHANNEL_BYTES), np.uint8), np.zeros(MAX_CHANNELS, np.int64)
    n_tab = np.zeros(1, np.int64)
    k = int(scan(data, rows, t_ns, kind, line_no, lo, hi, chan, tab, tab_len, n_tab))
    names = [bytes(tab[c, :tab_len[c]]).decode("ascii") for c in range(int(n_tab[0]))]
    index = {name: c for c, name in enumerate(names)}
    trace = Trace(buf, [], [], lines=k)
    keep = np.ones(k, bool)
    first_bad = None  # strict: (slot, message) of the first malformed line
    for q in np.flatnonzero(kind[:k] == L_SLOW):
        text = raw[lo[q]:hi[q]].decode("ascii", errors="replace")
        try:
            name, t, (can_id, payload, fd, brs, _esi, ext, rtr, err) = _parse_line(text)
        except ValueError as exc:
            if strict:
                first_bad = (int(q), f"{path}:{int(line_no[q])}: {exc}")
                break
            keep[q] = False
            trace.skipped += 1
            if len(trace.errors) < MAX_REPORTED:
                trace.errors.append(f"{path}:{int(line_no[q])}: {exc}")
            continue
        write_frame(rows[q], can_id, payload, fd, brs, ext, rtr, err)
        t_ns[q] = t
        if name not in index:
            index[name] = len(names)
            names.append(name)
        chan[q] = index[name]
    end = first_bad[0] if first_bad is not None else k
    back = np.flatnonzero(np.diff(t_ns[:end][keep[:end]]) < 0)
    if strict:  # the first fault in line order: the capacity running out counts among them
        j_back = int(back[0]) + 1 if back.size else end
        if cap < min(end, j_back):
            raise TraceError(f"{path}: more than {cap} frames")
        if back.size:
            line = int(line_no[:end][keep[:end]][back[0] + 1])
            raise TraceError(f"{path}:{line}: timestamp goes backwards")
        if first_bad is not None:
            raise TraceError(first_bad[1]) from None
    trace.time_backwards = int(back.size)
    kept = np.flatnonzero(keep)
    if kept.size > cap:
        raise TraceError(f"{path}: more than {cap} frames")
    if kept.size < k or not direct:
        buf.rows[:kept.size] = rows[kept]
        buf.t_ns[:kept.size] = t_ns[kept]
        buf.rows[kept.size:k] = 0
        buf.t_ns[kept.size:k] = 0
    buf.n = int(kept.size)
    prov = chan[:k][keep]
    if prov.size:
        ids, first = np.unique(prov, return_index=True)
        order = ids[np.argsort(first)]  # channels numbered as they first appear, as the line parser would
        remap = np.empty(int(ids.max()) + 1, np.int64)
        remap[order] = np.arange(order.size)
        trace.channels = remap[prov].tolist()
        trace.channel_names = [names[int(c)] for c in order]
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
