"""The frame buffer every frame source fills and the njit codec reads.

One row per frame, laid out as Linux ``struct canfd_frame`` (72 bytes; ``struct
can_frame`` shares the offsets of its first 16 bytes), so the SocketCAN drain can
``recvmsg_into`` a row directly: bytes 0-3 ``can_id`` (little-endian, with the
EFF/RTR/ERR flag bits), byte 4 ``len``, byte 5 ``flags`` (BRS, ESI, FDF), bytes
8.. data. Receive times are kept beside it as int64 nanoseconds.
"""

import numpy as np

FRAME_BYTES = 72
CLASSIC_FRAME_BYTES = 16
OFF_ID = 0
OFF_LEN = 4
OFF_FLAGS = 5
OFF_DATA = 8
MAX_DATA = 64

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CAN_SFF_MASK = 0x7FF
CAN_EFF_MASK = 0x1FFFFFFF

CANFD_BRS = 0x01
CANFD_ESI = 0x02
CANFD_FDF = 0x04

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def fd_length_for(n: int) -> int:
    """Smallest valid CAN FD payload length holding ``n`` bytes."""
    for ln in FD_LENGTHS:
        if ln >= n:
            return ln
    raise ValueError(f"payload of {n} bytes exceeds CAN FD's 64")


class FrameBuffer:
    """Preallocated frames (``rows``) and their receive times (``t_ns``); ``n`` rows in use."""

    def __init__(self, capacity: int):
        self.rows = np.zeros((capacity, FRAME_BYTES), dtype=np.uint8)
        self.t_ns = np.zeros(capacity, dtype=np.int64)
        self.n = 0

    @property
    def capacity(self) -> int:
        return self.rows.shape[0]

    def clear(self):
        self.n = 0

    def append(self, t_ns: int, can_id: int, data: bytes, fd: bool = False, brs: bool = False,
               extended: bool = False, rtr: bool = False, error: bool = False) -> bool:
        """Add one frame (slow path: traces, python-can fallback). False when full."""
        if self.n >= self.capacity:
            return False
        i = self.n
        write_frame(self.rows[i], can_id, data, fd, brs, extended, rtr, error)
        self.t_ns[i] = t_ns
        self.n += 1
        return True


def write_frame(row, can_id, data, fd=False, brs=False, extended=False, rtr=False, error=False):
    cid = can_id & (CAN_EFF_MASK if (extended or error) else CAN_SFF_MASK)
    if extended:
        cid |= CAN_EFF_FLAG
    if rtr:
        cid |= CAN_RTR_FLAG
    if error:
        cid |= CAN_ERR_FLAG
    row[:] = 0
    row[0:4] = np.frombuffer(int(cid).to_bytes(4, "little"), dtype=np.uint8)
    n = len(data)
    row[OFF_LEN] = n
    row[OFF_FLAGS] = (CANFD_FDF | (CANFD_BRS if brs else 0)) if fd else 0
    if n:
        row[OFF_DATA:OFF_DATA + n] = np.frombuffer(bytes(data), dtype=np.uint8)


def frame_fields(row) -> tuple:
    """(can_id without flags, data bytes, fd, brs, extended, rtr, error) of one row."""
    cid = int.from_bytes(bytes(row[0:4]), "little")
    n = int(row[OFF_LEN])
    flags = int(row[OFF_FLAGS])
    ext = bool(cid & CAN_EFF_FLAG)
    err = bool(cid & CAN_ERR_FLAG)
    ident = cid & (CAN_EFF_MASK if (ext or err) else CAN_SFF_MASK)
    return (ident, bytes(row[OFF_DATA:OFF_DATA + n]), bool(flags & CANFD_FDF), bool(flags & CANFD_BRS),
            ext, bool(cid & CAN_RTR_FLAG), err)
