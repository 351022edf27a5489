"""The raw path without the interpreter: ``recvmmsg``/``sendmmsg`` called from inside the cycle's njit call.

The Python drain (buslink.py) costs a ``recvmsg_into`` call, its ancillary-data tuples and an exception per
cycle for the empty socket - about two thirds of the live cycle on the 2-core build machine. Here one
``recvmmsg`` fills the frame buffer's rows and one ``sendmmsg`` sends the output rows, both from njit code
(numba calls libc by symbol name, so the kernel stays in numba's on-disk cache), on message headers laid out
once in one int64 buffer ``io``:

``io`` (int64 words): the link's counters (``COUNTERS``, the order of buslink.LinkCounters), then the header
(``IO_*``: file descriptor, capacities, this cycle's send count, the newest receive time, region offsets and
addresses), then the regions: the receive ``struct mmsghdr`` array (one per frame-buffer row, each with one
``struct iovec`` on its row and a control buffer for ``SO_TIMESTAMPNS`` and ``SO_RXQ_OVFL``), and the send
headers (one per output row). The addresses point into the frame buffer and the output rows, which
``MmsgIO`` keeps alive.

Same behaviour as the Python drain and send: sizes 72 (``struct canfd_frame``, FDF set) and 16
(``struct can_frame``, flag byte cleared), other sizes counted and skipped; the kernel's receive time, else
the cycle's wall time; a full buffer counted as an overflow (the rest waits for the next cycle); a full
transmit queue counted per frame, never waited on; ``ENETDOWN``/``ENODEV``/``ENXIO`` and a closed descriptor
count the link as down (the service reopens it). Where it differs from the Python path: frames without a
kernel time get the cycle's wall time (passed in), not the drain's; a descriptor closed under it (``EBADF``)
counts the link down; a zero-length record (the stand-in's peer has closed: a CAN socket never reads one, the
peer never sends one) counts it down after the rest of that batch is kept. Linux, 64-bit, little-endian
(x86_64, aarch64: the kernel's struct layout); checked at import.
"""

import ctypes
import errno
import socket
import sys
from typing import Any

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..jit import njit
from .frames import CANFD_FDF, CLASSIC_FRAME_BYTES, FRAME_BYTES, OFF_FLAGS
from .rawsock import ANC_SIZE, SO_RXQ_OVFL, SO_TIMESTAMPNS

COUNTERS = ("rx_frames", "rx_bad_size", "rx_overflow", "rx_kernel_dropped", "rx_errors", "tx_frames", "tx_full",
            "tx_errors", "down")
(CT_RX_FRAMES, CT_RX_BAD_SIZE, CT_RX_OVERFLOW, CT_RX_KERNEL_DROPPED, CT_RX_ERRORS, CT_TX_FRAMES, CT_TX_FULL,
 CT_TX_ERRORS, CT_DOWN) = range(len(COUNTERS))
# header words after the counters
(IO_FD, IO_CAP, IO_N_TX, IO_N_SEND, IO_N, IO_T_NEWEST, IO_RXH, IO_CTRL, IO_TXH, IO_TXV, IO_RXH_ADDR,
 IO_TXH_ADDR) = range(len(COUNTERS), len(COUNTERS) + 12)
N_IO_HEADER = len(COUNTERS) + 12

# struct mmsghdr in int64 words (msghdr: name, namelen, iov, iovlen, control, controllen, flags; msg_len)
H_WORDS = 8
H_NAME, H_NAMELEN, H_IOV, H_IOVLEN, H_CONTROL, H_CONTROLLEN, H_FLAGS, H_LEN = range(H_WORDS)
CTRL_WORDS = (ANC_SIZE + 7) // 8
CMSG_HDR = 16  # struct cmsghdr: cmsg_len (size_t), cmsg_level, cmsg_type (int); data follows, 8-aligned
MSG_DONTWAIT = 0x40
MSG_NOSIGNAL = 0x4000


class _Msghdr(ctypes.Structure):
    _fields_ = [("msg_name", ctypes.c_void_p), ("msg_namelen", ctypes.c_uint32), ("msg_iov", ctypes.c_void_p),
                ("msg_iovlen", ctypes.c_size_t), ("msg_control", ctypes.c_void_p),
                ("msg_controllen", ctypes.c_size_t), ("msg_flags", ctypes.c_int)]


class _Mmsghdr(ctypes.Structure):
    _fields_ = [("msg_hdr", _Msghdr), ("msg_len", ctypes.c_uint)]


def _check_platform() -> str | None:
    """Why the layout above is not this platform's (None: it is)."""
    if not sys.platform.startswith("linux"):
        return f"recvmmsg/sendmmsg: Linux only (this is {sys.platform})"
    if sys.byteorder != "little" or ctypes.sizeof(ctypes.c_void_p) != 8:
        return "recvmmsg/sendmmsg: 64-bit little-endian only"
    want = {"msg_iov": 8 * H_IOV, "msg_iovlen": 8 * H_IOVLEN, "msg_control": 8 * H_CONTROL,
            "msg_controllen": 8 * H_CONTROLLEN, "msg_flags": 8 * H_FLAGS}
    for name, off in want.items():
        if getattr(_Msghdr, name).offset != off:
            return f"struct msghdr: {name} at byte {getattr(_Msghdr, name).offset}, expected {off}"
    if _Mmsghdr.msg_len.offset != 8 * H_LEN or ctypes.sizeof(_Mmsghdr) != 8 * H_WORDS:
        return "struct mmsghdr: not 64 bytes with msg_len at byte 56"
    if socket.SOL_SOCKET != 1:
        return "SOL_SOCKET is not 1"
    return None


UNSUPPORTED = _check_platform()  # the service then keeps the Python drain (buslink.py)


def _libc_call(name: str, n_args: int):
    """An intrinsic calling ``int name(int fd, void *vec, unsigned vlen, int flags[, NULL])`` by symbol."""

    def typer(typingctx, fd, addr, vlen, flags):
        sig = types.int64(types.int64, types.int64, types.int64, types.int64)

        def codegen(context, builder, signature, args):
            i32, p = ir.IntType(32), ir.IntType(8).as_pointer()
            argt = [i32, p, i32, i32] + ([p] if n_args == 5 else [])
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, argt), name)
            call = [builder.trunc(args[0], i32), builder.inttoptr(args[1], p), builder.trunc(args[2], i32),
                    builder.trunc(args[3], i32)] + ([ir.Constant(p, None)] if n_args == 5 else [])
            return builder.sext(builder.call(fn, call), ir.IntType(64))

        return sig, codegen

    typer.__name__ = f"_{name}"
    return intrinsic(typer)


@intrinsic
def _errno_location(typingctx):
    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32.as_pointer(), []), "__errno_location")
        return builder.sext(builder.load(builder.call(fn, [])), ir.IntType(64))

    return types.int64(), codegen


# called from njit code only (numba supplies the typing context): typed for the checker as what they are there
_recvmmsg: Any = _libc_call("recvmmsg", 5)
_sendmmsg: Any = _libc_call("sendmmsg", 4)
_errno: Any = _errno_location


@njit(inline="always")
def _is_down(e):
    return e == errno.ENETDOWN or e == errno.ENODEV or e == errno.ENXIO or e == errno.EBADF


@njit(inline="always")
def _stamp(io, c, clen):
    """(receive time in ns or 0, the kernel's drop count or -1) from one message's control data at word ``c``."""
    t, dropped = 0, -1
    off = 0
    while off + CMSG_HDR <= clen:
        w = c + off // 8
        ln = io[w]
        level = io[w + 1] & 0xFFFFFFFF
        kind = io[w + 1] >> 32
        if ln < CMSG_HDR or off + ln > clen:
            break
        if level == 1:  # SOL_SOCKET
            if kind == SO_TIMESTAMPNS and ln >= CMSG_HDR + 16:
                t = io[w + 2] * 1_000_000_000 + io[w + 3]
            elif kind == SO_RXQ_OVFL and ln >= CMSG_HDR + 4:
                dropped = io[w + 2] & 0xFFFFFFFF
        off += (ln + 7) & ~7
    return t, dropped


@njit
def mmsg_drain(io, rows, t_rx, wall_ns):
    """Every pending frame into ``rows``/``t_rx`` (from row 0); returns the count (also ``io[IO_N]``)."""
    cap = io[IO_CAP]
    fd = io[IO_FD]
    n = 0
    newest = 0
    if fd < 0:
        io[CT_DOWN] += 1
        io[IO_N] = 0
        return 0
    h0, c0 = io[IO_RXH], io[IO_CTRL]
    tries = 0
    while True:
        if n >= cap:
            io[CT_RX_OVERFLOW] += 1  # the rest waits in the socket for the next cycle
            break
        vlen = cap - n
        r = _recvmmsg(fd, io[IO_RXH_ADDR] + n * (8 * H_WORDS), vlen, MSG_DONTWAIT)
        if r < 0:
            e = _errno()
            if e == errno.EINTR and tries < 3:  # a signal before anything was read: again, as Python retries
                tries += 1
                continue
            if e != errno.EAGAIN and e != errno.EINTR:
                io[CT_RX_ERRORS] += 1
                if _is_down(e):
                    io[CT_DOWN] += 1
            break
        j0 = n
        eof = r == 0
        for j in range(j0, j0 + r):
            h = h0 + j * H_WORDS
            nbytes = io[h + H_LEN] & 0xFFFFFFFF
            clen = io[h + H_CONTROLLEN]
            io[h + H_CONTROLLEN] = 8 * CTRL_WORDS  # the kernel wrote its length: restored for the next call
            io[h + H_FLAGS] = 0
            io[h + H_LEN] = 0
            if nbytes == 0:
                eof = True  # the stream stand-in's peer has closed (a CAN socket never reads 0 bytes)
                continue
            if nbytes == FRAME_BYTES:
                flags = rows[j, OFF_FLAGS] | CANFD_FDF
            elif nbytes == CLASSIC_FRAME_BYTES:
                flags = 0  # __pad in struct can_frame
            else:
                io[CT_RX_BAD_SIZE] += 1
                continue
            t, dropped = _stamp(io, c0 + j * CTRL_WORDS, clen)
            if dropped >= 0:
                io[CT_RX_KERNEL_DROPPED] = dropped
            if n != j:
                rows[n, :] = rows[j, :]
            rows[n, OFF_FLAGS] = flags
            t_rx[n] = t if t != 0 else wall_ns
            if t_rx[n] > newest:
                newest = t_rx[n]
            n += 1
            io[CT_RX_FRAMES] += 1
        if eof:
            io[CT_DOWN] += 1
            break
        if r < vlen:
            break
    io[IO_N] = n
    io[IO_T_NEWEST] = newest
    return n


@njit
def mmsg_send(io, rows, n):
    """Send ``rows[:n]`` (at most the send capacity); returns how many went out. Never blocks."""
    n = min(n, io[IO_N_TX])
    if n <= 0:
        return 0
    fd = io[IO_FD]
    if fd < 0:
        io[CT_TX_ERRORS] += n  # the drain has counted the link down this cycle
        return 0
    v0 = io[IO_TXV]
    for q in range(n):
        io[v0 + 2 * q + 1] = FRAME_BYTES if rows[q, OFF_FLAGS] & CANFD_FDF else CLASSIC_FRAME_BYTES
    q = 0
    sent = 0
    tries = 0
    while q < n:
        r = _sendmmsg(fd, io[IO_TXH_ADDR] + q * (8 * H_WORDS), n - q, MSG_DONTWAIT | MSG_NOSIGNAL)
        if r > 0:
            q += r
            sent += r
            continue
        e = _errno() if r < 0 else errno.EAGAIN
        if e == errno.EINTR and tries < 3:  # interrupted before anything went out: again, as Python retries
            tries += 1
            continue
        if e == errno.EAGAIN or e == errno.ENOBUFS or e == errno.EINTR:
            io[CT_TX_FULL] += 1
        else:
            io[CT_TX_ERRORS] += 1
            if _is_down(e):
                io[CT_DOWN] += 1
        q += 1  # that frame is dropped, counted; the next one is tried (as the Python send does)
    io[CT_TX_FRAMES] += sent
    return sent


def same_buffer(a: np.ndarray, b: np.ndarray) -> bool:
    """The same memory, shape and strides (what the headers' addresses were taken from)."""
    return (a.ctypes.data == b.ctypes.data and a.shape == b.shape and a.strides == b.strides
            and a.dtype == b.dtype)


class MmsgIO:
    """The ``io`` buffer for one socket, the receive rows ``rx_rows``/``rx_t`` and the send rows ``tx_rows``
    (both kept alive here: the headers hold their addresses)."""

    def __init__(self, fd: int, rx_rows: np.ndarray, rx_t: np.ndarray, tx_rows: np.ndarray, counters=None):
        if UNSUPPORTED:
            raise OSError(UNSUPPORTED)
        for name, a, dt in (("rx_rows", rx_rows, np.uint8), ("tx_rows", tx_rows, np.uint8), ("rx_t", rx_t, np.int64)):
            if a.dtype != dt or not a.flags.c_contiguous:
                raise ValueError(f"{name}: needs a C-contiguous {np.dtype(dt)} array")
        for name, a in (("rx_rows", rx_rows), ("tx_rows", tx_rows)):
            if a.ndim != 2 or a.shape[1] != FRAME_BYTES:
                raise ValueError(f"{name}: needs rows of {FRAME_BYTES} bytes, got shape {a.shape}")
        cap, ntx = rx_rows.shape[0], tx_rows.shape[0]
        if rx_t.ndim != 1 or rx_t.shape[0] < cap:  # the drain writes one time per row, unchecked
            raise ValueError(f"rx_t: needs at least {cap} entries (one per row), got shape {rx_t.shape}")
        rxh = N_IO_HEADER
        rxv = rxh + cap * H_WORDS
        ctrl = rxv + 2 * cap
        txh = ctrl + cap * CTRL_WORDS
        txv = txh + ntx * H_WORDS
        io = np.zeros(txv + 2 * ntx, np.int64)
        base = io.ctypes.data
        io[IO_FD], io[IO_CAP], io[IO_N_TX] = fd, cap, ntx
        io[IO_RXH], io[IO_CTRL], io[IO_TXH], io[IO_TXV] = rxh, ctrl, txh, txv
        io[IO_RXH_ADDR], io[IO_TXH_ADDR] = base + 8 * rxh, base + 8 * txh
        for j in range(cap):
            h = rxh + j * H_WORDS
            io[rxv + 2 * j], io[rxv + 2 * j + 1] = rx_rows.ctypes.data + j * FRAME_BYTES, FRAME_BYTES
            io[h + H_IOV], io[h + H_IOVLEN] = base + 8 * (rxv + 2 * j), 1
            io[h + H_CONTROL], io[h + H_CONTROLLEN] = base + 8 * (ctrl + j * CTRL_WORDS), 8 * CTRL_WORDS
        for q in range(ntx):
            h = txh + q * H_WORDS
            io[txv + 2 * q], io[txv + 2 * q + 1] = tx_rows.ctypes.data + q * FRAME_BYTES, FRAME_BYTES
            io[h + H_IOV], io[h + H_IOVLEN] = base + 8 * (txv + 2 * q), 1
        if counters is not None:
            io[: len(COUNTERS)] = counters
        self.io = io
        self.counters = io[: len(COUNTERS)]  # a view: buslink.LinkCounters reads and writes it
        self.rx_rows, self.rx_t, self.tx_rows = rx_rows, rx_t, tx_rows

    @property
    def fd(self) -> int:
        return int(self.io[IO_FD])

    @fd.setter
    def fd(self, value: int):
        self.io[IO_FD] = value

    def set_send(self, n: int):
        self.io[IO_N_SEND] = n

    def drain(self, wall_ns: int) -> int:
        """One drain from Python (tests; the service drains inside its cycle call)."""
        return int(mmsg_drain(self.io, self.rx_rows, self.rx_t, np.int64(wall_ns)))

    def send(self, n: int) -> int:
        return int(mmsg_send(self.io, self.tx_rows, n))
