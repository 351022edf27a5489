"""The bus link: frames from a python-can bus into a FrameBuffer, and frame rows out.

Opened through python-can (any interface it supports) with kernel filters on
exactly the profile's IDs. On SocketCAN the raw socket (``bus.socket``) is
drained non-blocking with ``recvmsg_into`` straight into the buffer's preallocated
rows, kernel receive timestamps (``SO_TIMESTAMPNS``) kept, no ``can.Message``
built; other interfaces fall back to ``bus.recv(0)``. Sending never blocks: a
full transmit queue is counted, not waited on. Error frames are delivered by the
kernel and counted by the decoder (CAN_ERR_FLAG), never decoded as data.
"""

import errno
import logging
import socket
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import BusError, ConfigError
from . import mmsg
from .frames import (
    CAN_EFF_MASK,
    CAN_SFF_MASK,
    CANFD_FDF,
    CLASSIC_FRAME_BYTES,
    FRAME_BYTES,
    OFF_FLAGS,
    FrameBuffer,
    frame_fields,
)
from .rawsock import ANC_SIZE, SO_RXQ_OVFL, SO_TIMESTAMPNS, ancillary

if TYPE_CHECKING:
    import can

log = logging.getLogger(__name__)

SOL_CAN_RAW = 101  # SOL_CAN_BASE + CAN_RAW
CAN_RAW_FILTER = 1


@dataclass(frozen=True)
class BusSpec:
    interface: str
    channel: str

    def __str__(self):
        return f"{self.interface}:{self.channel}"


def parse_bus_spec(spec: str) -> BusSpec:
    """``INTERFACE:CHANNEL``, e.g. ``socketcan:vcan0`` or ``virtual:demo``."""
    iface, sep, chan = str(spec).partition(":")
    if not sep or not iface or not chan:
        raise ConfigError(f"bus {spec!r}: expected INTERFACE:CHANNEL (e.g. socketcan:vcan0, virtual:demo)")
    return BusSpec(iface, chan)


def kernel_filters(frame_ids, extended=()) -> list:
    """python-can filter list matching exactly the given IDs."""
    ext = set(extended)
    return [{"can_id": i, "can_mask": CAN_EFF_MASK if i in ext else CAN_SFF_MASK, "extended": i in ext}
            for i in frame_ids]


class _Counter:
    """One link counter: a word of the counters' array (the fast path's njit code counts into the same words)."""

    def __init__(self, index: int):
        self.index = index

    def __get__(self, obj, owner=None) -> int:
        return int(obj.a[self.index])

    def __set__(self, obj, value: int):
        obj.a[self.index] = value


class LinkCounters:
    # rx_kernel_dropped: frames the kernel dropped because the socket's queue was full (SO_RXQ_OVFL), as of
    # the last frame received; the process was too slow to drain it (rx_overflow: our buffer was full)
    rx_frames = _Counter(mmsg.CT_RX_FRAMES)
    rx_bad_size = _Counter(mmsg.CT_RX_BAD_SIZE)
    rx_overflow = _Counter(mmsg.CT_RX_OVERFLOW)
    rx_kernel_dropped = _Counter(mmsg.CT_RX_KERNEL_DROPPED)
    rx_errors = _Counter(mmsg.CT_RX_ERRORS)
    tx_frames = _Counter(mmsg.CT_TX_FRAMES)
    tx_full = _Counter(mmsg.CT_TX_FULL)
    tx_errors = _Counter(mmsg.CT_TX_ERRORS)
    down = _Counter(mmsg.CT_DOWN)

    def __init__(self):
        self.a = np.zeros(len(mmsg.COUNTERS), np.int64)

    def as_dict(self):
        return {k: int(self.a[i]) for i, k in enumerate(mmsg.COUNTERS)}


class BusLink:
    def __init__(self, spec: str | BusSpec, frame_ids=(), fd: bool = True, capacity: int = 512,
                 rx: FrameBuffer | None = None, **options):
        """``rx``: receive into this buffer (shared with another link, see ``drain(keep=True)``)."""
        self.spec = spec if isinstance(spec, BusSpec) else parse_bus_spec(spec)
        self.frame_ids = list(frame_ids)
        self.fd = fd
        self.options = options
        self.rx = rx if rx is not None else FrameBuffer(capacity)
        capacity = self.rx.capacity
        self.counters = LinkCounters()
        self.bus: can.BusABC | None = None
        self._sock: socket.socket | None = None
        # One memoryview per row, made once: recvmsg_into then writes into the buffer in place.
        self._views = [memoryview(self.rx.rows[i]) for i in range(capacity)]
        self.fast: mmsg.MmsgIO | None = None

    def fast_io(self, tx_rows: np.ndarray) -> "mmsg.MmsgIO | None":
        """The raw path's njit receive and send (canio/mmsg.py) on this link's frame buffer and ``tx_rows``, for
        the cycle's one call; None where the link is not raw SocketCAN (or its stand-in) or the platform's
        structs are not the ones laid out there. The link's counters then live in its buffer; reopening keeps
        it (the new socket's descriptor is written into it)."""
        if self._sock is None or mmsg.UNSUPPORTED:
            return None
        if self.fast is None:
            self.fast = mmsg.MmsgIO(self._sock.fileno(), self.rx.rows, self.rx.t_ns, tx_rows, self.counters.a)
            self.counters.a = self.fast.counters
        elif not mmsg.same_buffer(self.fast.tx_rows, tx_rows):  # its headers point at the first one's rows
            raise ValueError("fast_io: this link's send headers are laid out on other output rows")
        return self.fast

    @property
    def is_raw(self) -> bool:
        return self._sock is not None

    def open(self):
        if self.spec.interface == "seqpacket":  # the raw path's stand-in on hosts without CAN (seqpacket.py)
            from . import seqpacket

            sock = seqpacket.connect(self.spec.channel)
            try:
                sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
            except OSError as exc:
                log.debug("bus %s: no receive time stamps: %s", self.spec, exc)
            self._sock = sock
            if self.fast is not None:
                self.fast.fd = sock.fileno()
            return self
        import can  # imported here so that tools which never open a bus stay light

        filters = kernel_filters(self.frame_ids) if self.frame_ids else None
        try:
            self.bus = can.Bus(interface=self.spec.interface, channel=self.spec.channel, fd=self.fd,
                               can_filters=filters, receive_own_messages=False, **self.options)
        except Exception as exc:  # python-can raises interface-specific types
            raise BusError(f"bus {self.spec}: cannot open: {exc}") from exc
        raw = getattr(self.bus, "socket", None)
        if self.spec.interface == "socketcan" and isinstance(raw, socket.socket):
            sock = raw
            sock.setblocking(False)
            sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
            try:
                sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
            except OSError as exc:  # counting kernel drops is a diagnostic, not a requirement
                log.warning("bus %s: kernel drop counter unavailable: %s", self.spec, exc)
            self._sock = sock
            if self.fast is not None:
                self.fast.fd = sock.fileno()
        return self

    def close(self):
        if self.bus is None and self._sock is not None:  # a seqpacket stand-in: the socket is ours
            self._sock.close()
        if self.bus is not None:
            try:
                self.bus.shutdown()
            except Exception as exc:  # shutting down a dead interface may fail; nothing to recover
                log.debug("bus %s shutdown: %s", self.spec, exc)
        self.bus = None
        self._sock = None
        if self.fast is not None:
            self.fast.fd = -1  # the njit drain counts the link down until it is reopened

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    def fileno(self) -> int:
        return self._sock.fileno() if self._sock is not None else -1

    def kernel_filter_count(self) -> int:
        """Number of CAN_RAW_FILTER entries the kernel holds for our socket (-1 if not raw)."""
        if self._sock is None or self.spec.interface != "socketcan":
            return -1
        raw = self._sock.getsockopt(SOL_CAN_RAW, CAN_RAW_FILTER, 8 * 512)
        return len(raw) // 8

    def drain(self, keep: bool = False) -> int:
        """Read every pending frame into ``self.rx`` (cleared first, unless ``keep``: appended after what
        another link sharing the buffer drained this cycle); returns the buffer's frame count."""
        if not keep:
            self.rx.clear()
        if self._sock is not None:
            return self._drain_raw(self._sock)
        if self.bus is None:  # closed, or a reopen failed: down until the next reopen works
            self.counters.down += 1
            return self.rx.n
        return self._drain_python_can()

    def _drain_raw(self, sock) -> int:
        rx = self.rx
        c = self.counters
        while True:
            if rx.n >= rx.capacity:
                c.rx_overflow += 1  # the rest waits in the socket for the next cycle
                break
            i = rx.n
            try:
                nbytes, anc, _flags, _addr = sock.recvmsg_into([self._views[i]], ANC_SIZE)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                c.rx_errors += 1
                if exc.errno in (errno.ENETDOWN, errno.ENODEV, errno.ENXIO):
                    c.down += 1
                break
            row = rx.rows[i]
            if nbytes == 0:  # the stand-in's peer has closed (a CAN socket never reads 0 bytes)
                c.down += 1
                break
            if nbytes == FRAME_BYTES:
                row[OFF_FLAGS] |= CANFD_FDF
            elif nbytes == CLASSIC_FRAME_BYTES:
                row[OFF_FLAGS] = 0  # __pad in struct can_frame
            else:
                c.rx_bad_size += 1
                continue
            t_ns, dropped = ancillary(anc)
            if dropped >= 0:
                c.rx_kernel_dropped = dropped
            rx.t_ns[i] = t_ns if t_ns else time.time_ns()
            rx.n += 1
            c.rx_frames += 1
        return rx.n

    def _drain_python_can(self) -> int:
        import can

        rx = self.rx
        c = self.counters
        assert self.bus is not None
        while rx.n < rx.capacity:
            try:
                msg = self.bus.recv(0)
            except can.CanError:
                c.rx_errors += 1
                break
            if msg is None:
                break
            t_ns = int(round(msg.timestamp * 1e9)) if msg.timestamp else time.time_ns()
            rx.append(t_ns, msg.arbitration_id, bytes(msg.data), msg.is_fd, msg.bitrate_switch, msg.is_extended_id,
                      msg.is_remote_frame, msg.is_error_frame)
            c.rx_frames += 1
        else:
            c.rx_overflow += 1
        return rx.n

    def send_rows(self, rows: np.ndarray, n: int) -> int:
        """Send frame rows (frame-buffer layout); returns how many went out."""
        sent = 0
        c = self.counters
        if self._sock is None and self.bus is None:  # closed, or a reopen failed
            c.tx_errors += n
            return 0
        for i in range(n):
            row = rows[i]
            if self._sock is not None:
                size = FRAME_BYTES if row[OFF_FLAGS] & CANFD_FDF else CLASSIC_FRAME_BYTES
                try:
                    self._sock.send(memoryview(row)[:size], socket.MSG_DONTWAIT)
                except (BlockingIOError, InterruptedError):
                    c.tx_full += 1
                    continue
                except OSError as exc:
                    if exc.errno == errno.ENOBUFS:
                        c.tx_full += 1
                    else:
                        c.tx_errors += 1
                        if exc.errno in (errno.ENETDOWN, errno.ENODEV, errno.ENXIO):
                            c.down += 1
                    continue
            else:
                if not self._send_python_can(row):
                    continue
            sent += 1
            c.tx_frames += 1
        return sent

    def _send_python_can(self, row) -> bool:
        import can

        ident, data, fd, brs, ext, rtr, err = frame_fields(row)
        msg = can.Message(arbitration_id=ident, data=data, is_fd=fd, bitrate_switch=brs, is_extended_id=ext,
                          is_remote_frame=rtr, is_error_frame=err)
        assert self.bus is not None
        try:
            self.bus.send(msg, timeout=0)
        except can.CanOperationError:
            self.counters.tx_full += 1
            return False
        except can.CanError:
            self.counters.tx_errors += 1
            return False
        return True

