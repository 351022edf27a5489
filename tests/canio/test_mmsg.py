"""The raw path's njit receive and send (recvmmsg/sendmmsg) against the Python drain and send on the same
records, over AF_UNIX SOCK_SEQPACKET pairs (the raw path's stand-in; the vcan stage runs it on SocketCAN)."""

import socket
import struct

import numpy as np
import pytest

from mufric_ecu.canio import mmsg
from mufric_ecu.canio.buslink import BusLink
from mufric_ecu.canio.frames import CANFD_FDF, CLASSIC_FRAME_BYTES, FRAME_BYTES, OFF_FLAGS, write_frame
from mufric_ecu.canio.rawsock import SO_TIMESTAMPNS


def test_this_platform_runs_the_fast_path():
    """The project's machines (x86_64 Linux, glibc) have the struct layout mmsg.py lays out: were the check to
    refuse it, the service would quietly fall back to the Python drain."""
    assert mmsg.UNSUPPORTED is None


def _link(capacity=8, stamps=True):
    """A link whose raw socket is one end of a seqpacket pair; the other end returned."""
    link = BusLink("socketcan:fake", capacity=capacity)
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    a.setblocking(False)
    b.setblocking(False)
    if stamps:
        b.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    link._sock = b
    return link, a


def _records():
    out = []
    row = np.zeros(FRAME_BYTES, np.uint8)
    for i in range(5):
        write_frame(row, 0x100 + i, bytes(range(i, i + 32)), fd=True, brs=i % 2 == 0)
        out.append(row.tobytes())
    write_frame(row, 0x91, b"\xde\xad\xbe\xef", fd=False)
    out.append(row.tobytes()[:CLASSIC_FRAME_BYTES])
    out.append(b"\x01" * 20)  # neither size: counted, skipped, the rows after it close up
    write_frame(row, 0x7FF, bytes(8), fd=False)
    out.append(row.tobytes()[:CLASSIC_FRAME_BYTES])
    return out


def test_drain_matches_the_python_drain_row_for_row():
    recs = _records()
    py, py_peer = _link(capacity=16, stamps=False)
    fast, fast_peer = _link(capacity=16, stamps=False)
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    io = fast.fast_io(tx)
    assert io is not None
    for r in recs:
        py_peer.send(r)
        fast_peer.send(r)
    # rows hold stale bytes from an earlier cycle, as in the service: both paths must set the flag byte alike
    py.rx.rows[:] = 0xAA
    fast.rx.rows[:] = 0xAA
    n_py = py.drain()
    n_fast = io.drain(wall_ns=123)
    assert n_py == n_fast == 7
    assert np.array_equal(py.rx.rows[:7, :16], fast.rx.rows[:7, :16])
    fd_rows = fast.rx.rows[:5]
    assert np.array_equal(py.rx.rows[:5], fd_rows) and np.all(fd_rows[:, OFF_FLAGS] & CANFD_FDF)
    assert fast.rx.rows[5, OFF_FLAGS] == 0 and int.from_bytes(bytes(fast.rx.rows[6, :4]), "little") == 0x7FF
    assert np.all(fast.rx.t_ns[:7] == 123)  # no kernel time stamps on this socket: the cycle's wall time
    assert fast.counters.as_dict() == {**py.counters.as_dict()} and fast.counters.rx_bad_size == 1
    assert int(io.io[mmsg.IO_T_NEWEST]) == 123
    assert io.drain(wall_ns=5) == 0 and fast.counters.rx_errors == 0  # empty: EAGAIN is not an error


def test_kernel_receive_times_are_taken():
    import time

    link, peer = _link()
    io = link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    t0 = time.time_ns()
    for r in _records()[:3]:
        peer.send(r)
    assert io.drain(wall_ns=1) == 3
    t = link.rx.t_ns[:3]
    assert np.all(t >= t0 - 1_000_000) and np.all(t <= time.time_ns()) and np.all(np.diff(t) >= 0)
    assert int(io.io[mmsg.IO_T_NEWEST]) == int(t.max())


def test_control_data_parser_reads_time_and_drop_count():
    """SO_TIMESTAMPNS and SO_RXQ_OVFL as the kernel lays them out (a CAN socket sends both; the stand-in
    cannot produce the drop count), another level skipped, a truncated header stopping the walk."""
    from mufric_ecu.canio.mmsg import CTRL_WORDS, _stamp

    def cmsg(level, kind, data):
        ln = 16 + len(data)
        return struct.pack("=QiI", ln, level, kind) + data + b"\0" * ((-ln) % 8)

    buf = cmsg(6, 1, b"\x07" * 4) + cmsg(1, SO_TIMESTAMPNS, struct.pack("=qq", 1_700_000_000, 5)) + \
        cmsg(1, 40, struct.pack("=I", 17))
    words = np.zeros(3 + len(buf) // 8, np.int64)
    words[3:] = np.frombuffer(buf, np.int64)
    assert _stamp(words, 3, len(buf)) == (1_700_000_000 * 10**9 + 5, 17)
    assert _stamp(words, 3, 20) == (0, -1)  # the first message's data only: nothing of ours
    words[3] = 8  # a header claiming less than itself: stop, never loop
    assert _stamp(words, 3, len(buf)) == (0, -1)
    assert CTRL_WORDS * 8 >= socket.CMSG_SPACE(16) + socket.CMSG_SPACE(4)


def test_overflow_leaves_the_rest_for_the_next_cycle():
    link, peer = _link(capacity=4)
    io = link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    recs = _records()
    for r in recs[:6]:
        peer.send(r)
    assert io.drain(1) == 4 and link.counters.rx_overflow == 1
    assert io.drain(1) == 2 and link.counters.rx_overflow == 1
    assert link.counters.rx_frames == 6


def test_send_matches_the_python_send():
    link, peer = _link()
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    write_frame(tx[0], 0x1F0, bytes(range(48)), fd=True)
    write_frame(tx[1], 0x91, b"\x01\x02", fd=False)
    write_frame(tx[2], 0x1F1, bytes(8), fd=True)
    io = link.fast_io(tx)
    assert io.send(2) == 2 and link.counters.tx_frames == 2
    got = [peer.recv(100) for _ in range(2)]
    assert got == [tx[0].tobytes(), tx[1].tobytes()[:CLASSIC_FRAME_BYTES]]
    assert link.send_rows(tx, 2) == 2 and [peer.recv(100) for _ in range(2)] == got  # the Python send, alike
    assert io.send(0) == 0 and io.send(99) == 3  # at most the rows it was built on


def test_full_queue_is_counted_per_frame_never_waited_on():
    link, peer = _link()
    link._sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    for q in range(3):
        write_frame(tx[q], 0x1F0 + q, bytes(64), fd=True)
    io = link.fast_io(tx)
    sent = sum(io.send(3) for _ in range(400))  # nobody reads the peer
    assert link.counters.tx_full > 0 and sent > 0
    assert sent + link.counters.tx_full == 1200 and link.counters.tx_errors == 0


def test_closed_peer_and_closed_link_count_the_link_down():
    link, peer = _link()
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    write_frame(tx[0], 0x1F0, bytes(8), fd=True)
    io = link.fast_io(tx)
    peer.close()
    assert io.drain(1) == 0 and link.counters.down == 1  # end of stream: no endless zero-length reads
    assert io.send(1) == 0 and link.counters.tx_errors == 1  # EPIPE, no SIGPIPE
    link.close()  # the descriptor is gone: counted down every cycle until a reopen works
    assert io.fd == -1
    assert io.drain(1) == 0 and io.send(1) == 0
    assert link.counters.down == 2 and link.counters.tx_errors == 2  # as the Python path counts (below)


def test_a_descriptor_closed_under_the_link_counts_it_down():
    link, peer = _link()
    io = link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    fd = link._sock.fileno()
    link._sock.close()  # the number is stale now (EBADF), not -1
    assert io.fd == fd and io.drain(1) == 0
    assert link.counters.rx_errors == 1 and link.counters.down == 1
    peer.close()


def test_the_fd_flag_is_set_on_72_byte_records_whatever_their_flag_byte():
    link, peer = _link()
    io = link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    row = np.zeros(FRAME_BYTES, np.uint8)
    write_frame(row, 0x100, bytes(range(12)), fd=True, brs=True)
    row[OFF_FLAGS] = 0x01  # BRS only: a sender that left FDF out of a struct canfd_frame
    peer.send(row.tobytes())
    link.rx.rows[:] = 0xFF
    assert io.drain(1) == 1 and link.rx.rows[0, OFF_FLAGS] == 0x01 | CANFD_FDF


def test_kernel_drop_counts_and_times_over_several_drains():
    """Real control data with both messages (UDP on loopback: AF_UNIX never sends the drop count): a first drain
    with the time stamp only, then drains after the kernel dropped frames. The kernel shortens each header's
    control length to what it wrote; unless it is restored the next drain loses the drop count."""
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    r.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1)  # the minimum: the kernel drops soon
    r.bind(("127.0.0.1", 0))
    r.setblocking(False)
    r.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    r.setsockopt(socket.SOL_SOCKET, 40, 1)  # SO_RXQ_OVFL
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(r.getsockname())
    link = BusLink("socketcan:fake", capacity=64)
    link._sock = r
    io = link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    row = np.zeros(FRAME_BYTES, np.uint8)
    write_frame(row, 0x100, bytes(64), fd=True)
    seen = []
    for burst in (1, 200, 200, 200):
        for _ in range(burst):
            s.send(row.tobytes())
        n = 0
        for _ in range(200):  # loopback delivers at once; a busy machine may take a moment
            n = io.drain(1)
            if n:
                break
        assert n >= 1 and np.all(link.rx.t_ns[:n] > 1_600_000_000 * 10**9)  # kernel times, not the 1 passed in
        seen.append(link.counters.rx_kernel_dropped)
    # a frame carries the count as of its arrival: the drops of one burst show on the next burst's frames
    assert seen[0] == 0 and seen[2] > 0 and seen[3] > seen[2] and seen == sorted(seen)
    s.close()
    r.close()


def test_python_drain_on_a_closed_peer_stops():
    link, peer = _link()
    peer.close()
    assert link.drain() == 0 and link.counters.down == 1
    link.close()
    assert link.drain() == 0 and link.send_rows(np.zeros((1, FRAME_BYTES), np.uint8), 1) == 0
    assert link.counters.down == 2 and link.counters.tx_errors == 1


def test_counters_survive_the_switch_to_the_fast_path():
    link, peer = _link()
    peer.send(b"\x00" * 3)
    link.drain()
    assert link.counters.rx_bad_size == 1
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    io = link.fast_io(tx)
    peer.send(b"\x00" * 3)
    io.drain(1)
    assert link.counters.rx_bad_size == 2 and link.fast_io(tx) is io


def test_one_link_buffer_serves_one_set_of_output_rows():
    link, peer = _link()
    tx = np.zeros((3, FRAME_BYTES), np.uint8)
    assert link.fast_io(tx) is link.fast_io(tx)
    with pytest.raises(ValueError, match="other output rows"):
        link.fast_io(np.zeros((3, FRAME_BYTES), np.uint8))
    with pytest.raises(ValueError, match="one per row"):
        mmsg.MmsgIO(-1, np.zeros((4, FRAME_BYTES), np.uint8), np.zeros(2, np.int64), tx)


def test_rejects_buffers_it_cannot_address():
    with pytest.raises(ValueError, match="rx_rows"):
        mmsg.MmsgIO(-1, np.zeros((4, 16), np.uint8), np.zeros(4, np.int64), np.zeros((3, FRAME_BYTES), np.uint8))
    with pytest.raises(ValueError, match="rx_t"):
        mmsg.MmsgIO(-1, np.zeros((4, FRAME_BYTES), np.uint8), np.zeros(4), np.zeros((3, FRAME_BYTES), np.uint8))
