"""A stand-in for SocketCAN on hosts without CAN: ``seqpacket:NAME`` buses are AF_UNIX SOCK_SEQPACKET
connections (abstract address ``mufric-seqpacket-NAME``) carrying ``struct canfd_frame`` records (72 bytes,
or 16 for a classic ``struct can_frame``), one per message, as a raw CAN socket does. The bus link drains them
with the very ``recvmsg_into`` calls and frame buffer of its raw SocketCAN path (receive times from
``SO_TIMESTAMPNS`` where the kernel gives them for the socket type, else the wall clock at the drain), so the
product's own I/O path runs and is measured on the host. What it does not have: kernel ID filters (every
frame arrives; the decoder ignores foreign IDs), bus arbitration and error frames.

The peer (a test or benchmark playing inputs and reading outputs) listens; the service's link connects.
"""

import socket

from ..errors import BusError


def address(name: str) -> str:
    return "\0mufric-seqpacket-" + name


def connect(name: str, timeout_s: float = 5.0) -> socket.socket:
    """The service's end: connected, non-blocking."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    sock.settimeout(timeout_s)
    try:
        sock.connect(address(name))
    except OSError as exc:
        sock.close()
        raise BusError(f"bus seqpacket:{name}: cannot connect (no peer listening?): {exc}") from exc
    sock.setblocking(False)
    return sock


class Peer:
    """The other end: listens on ``seqpacket:NAME``, accepts the service's link, sends and receives rows."""

    def __init__(self, name: str):
        self.name = name
        self.server = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.server.bind(address(name))
        self.server.listen(1)
        self.conn: socket.socket | None = None

    def accept(self, timeout_s: float = 30.0) -> "Peer":
        self.server.settimeout(timeout_s)
        self.conn, _ = self.server.accept()
        return self

    def send(self, record: bytes):
        assert self.conn is not None
        self.conn.send(record)

    def recv_all(self, timeout_s: float = 0.0, limit: int = 1_000_000) -> list[bytes]:
        """Every record pending (waiting up to ``timeout_s`` for the first)."""
        assert self.conn is not None
        out: list[bytes] = []
        self.conn.settimeout(timeout_s if timeout_s > 0 else None)
        self.conn.setblocking(timeout_s > 0)
        while len(out) < limit:
            try:
                rec = self.conn.recv(72)
            except (BlockingIOError, TimeoutError, InterruptedError):
                break
            if not rec:
                break
            out.append(rec)
            self.conn.setblocking(False)
        return out

    def close(self):
        for s in (self.conn, self.server):
            if s is not None:
                s.close()
