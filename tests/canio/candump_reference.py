"""The candump reader as it was before its njit fast path: a line at a time in Python. The tests hold the
reader (candump.read_candump) to it, trace for trace: frames, times, channels, counts and errors."""

import gzip
from pathlib import Path

import numpy as np

from mufric_ecu.canio.candump import MAX_REPORTED, Trace, _open_text, parse_frame, parse_timestamp_ns
from mufric_ecu.canio.frames import FrameBuffer
from mufric_ecu.errors import TraceError


def read_candump_reference(path, strict: bool = False, capacity: int | None = None) -> Trace:
    """The reader, one line at a time."""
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


def _same(a, b):
    """Two traces read from one file agree in everything a caller sees."""
    assert (a.n, a.lines, a.skipped, a.time_backwards) == (b.n, b.lines, b.skipped, b.time_backwards)
    assert a.frames.capacity == b.frames.capacity
    np.testing.assert_array_equal(a.frames.rows[: a.n], b.frames.rows[: b.n])
    np.testing.assert_array_equal(a.frames.t_ns[: a.n], b.frames.t_ns[: b.n])
    assert a.channels == b.channels and a.channel_names == b.channel_names
    assert a.errors == b.errors
