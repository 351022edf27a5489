"""Raw SocketCAN without python-can: open, send frame rows, receive with kernel timestamps.

For the processes that only move frames (the trace player, the recorder, the latency floor
responder): no python-can and no numba import, so they start in well under a second even in the
emulated test VM. Rows are the frame buffer's layout (``struct canfd_frame``, frames.py).
"""

import errno
import socket
import struct

from ..errors import BusError
from .frames import CANFD_FDF, CLASSIC_FRAME_BYTES, FRAME_BYTES, OFF_FLAGS

SO_TIMESTAMPNS = 35  # linux/asm-generic/socket.h
SO_RXQ_OVFL = 40  # each received message then carries the socket's count of frames the kernel dropped
SOL_CAN_RAW = 101
CAN_RAW_FILTER = 1
CAN_RAW_ERR_FILTER = 2
CAN_RAW_RECV_OWN_MSGS = 4
CAN_RAW_FD_FRAMES = 5
CAN_ERR_MASK = 0x1FFFFFFF
_TIMESPEC = struct.Struct("@qq")
_U32 = struct.Struct("=I")
ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size) + socket.CMSG_SPACE(_U32.size)


def ancillary(anc) -> tuple[int, int]:
    """(kernel receive time in ns or 0, the socket's kernel drop count or -1) of one received message."""
    t_ns, dropped = 0, -1
    for level, kind, data in anc:
        if level != socket.SOL_SOCKET:
            continue
        if kind == SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            t_ns = sec * 1_000_000_000 + nsec
        elif kind == SO_RXQ_OVFL and len(data) >= _U32.size:
            dropped = _U32.unpack_from(data)[0]
    return t_ns, dropped


def open_raw(channel: str, fd: bool = True, ids=None, errors: bool = False, blocking: bool = True,
             timestamps: bool = True) -> socket.socket:
    """A bound raw CAN socket; ``ids``: kernel filters on exactly these 11-bit IDs (None: everything);
    ``errors``: also deliver error frames."""
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except (OSError, AttributeError) as exc:
        raise BusError(f"raw CAN socket: {exc} (this kernel has no SocketCAN)") from None
    try:
        if fd:
            s.setsockopt(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, 1)
        if ids is not None:
            s.setsockopt(SOL_CAN_RAW, CAN_RAW_FILTER,
                         b"".join(struct.pack("=II", i, 0x7FF | 0x80000000 | 0x40000000) for i in ids) or b"")
        if errors:
            s.setsockopt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, struct.pack("=I", CAN_ERR_MASK))
        if timestamps:
            s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        s.bind((channel,))
    except OSError as exc:
        s.close()
        raise BusError(f"raw CAN socket on {channel}: {exc}") from None
    s.setblocking(blocking)
    return s


def send_row(s: socket.socket, row) -> int:
    """0 sent, 1 transmit queue full, 2 interface down or another error."""
    size = FRAME_BYTES if row[OFF_FLAGS] & CANFD_FDF else CLASSIC_FRAME_BYTES
    try:
        s.send(memoryview(row)[:size])
        return 0
    except (BlockingIOError, InterruptedError):
        return 1
    except OSError as exc:
        return 1 if exc.errno == errno.ENOBUFS else 2


def recv_into(s: socket.socket, view, row) -> int:
    """Receive one frame into ``row`` (via its memoryview ``view``); returns its kernel time stamp in ns,
    -1 on a timeout/would-block, -2 on an error. Classic frames get their flag byte cleared."""
    try:
        nbytes, anc, _f, _a = s.recvmsg_into([view], ANC_SIZE)
    except (TimeoutError, BlockingIOError, InterruptedError):
        return -1
    except OSError:
        return -2
    if nbytes == CLASSIC_FRAME_BYTES:
        row[OFF_FLAGS] = 0
    elif nbytes == FRAME_BYTES:
        row[OFF_FLAGS] |= CANFD_FDF
    else:
        return -2
    return ancillary(anc)[0]
