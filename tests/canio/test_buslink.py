"""Bus link on python-can's virtual bus (fallback path) and the raw drain on a socketpair stand-in.

The real SocketCAN path (kernel filters, vcan, interface down) is exercised by the vcan stage.
"""

import socket

import can
import numpy as np
import pytest

from mufric_ecu.canio.buslink import BusLink, kernel_filters, parse_bus_spec
from mufric_ecu.canio.frames import FRAME_BYTES, FrameBuffer, frame_fields, write_frame
from mufric_ecu.errors import BusError, ConfigError


def test_parse_bus_spec():
    s = parse_bus_spec("socketcan:vcan0")
    assert (s.interface, s.channel) == ("socketcan", "vcan0")
    for bad in ("vcan0", ":x", "socketcan:"):
        with pytest.raises(ConfigError, match="INTERFACE:CHANNEL"):
            parse_bus_spec(bad)


def test_kernel_filters_exact_ids():
    f = kernel_filters([0x91, 0x1ABCDEF], extended=[0x1ABCDEF])
    assert f[0] == {"can_id": 0x91, "can_mask": 0x7FF, "extended": False}
    assert f[1]["can_mask"] == 0x1FFFFFFF and f[1]["extended"]


def test_unknown_interface_is_bus_error():
    with pytest.raises(BusError, match="nosuch:x"):
        BusLink("nosuch:x").open()


def test_virtual_bus_round_trip_with_filters():
    with BusLink("virtual:t1", frame_ids=[0x100]) as rx, can.Bus(interface="virtual", channel="t1") as peer:
        peer.send(can.Message(arbitration_id=0x100, data=bytes(range(32)), is_fd=True, bitrate_switch=True,
                              is_extended_id=False))
        peer.send(can.Message(arbitration_id=0x555, data=b"\x01", is_extended_id=False))  # filtered out
        n = rx.drain()
        ids = [frame_fields(rx.rx.rows[i])[0] for i in range(n)]
        assert ids == [0x100]
        assert frame_fields(rx.rx.rows[0])[1] == bytes(range(32)) and rx.rx.t_ns[0] > 0
        buf = FrameBuffer(1)
        buf.append(0, 0x180, bytes(8), fd=True, brs=True)
        assert rx.send_rows(buf.rows, 1) == 1
        m = peer.recv(1.0)
        assert m.arbitration_id == 0x180 and m.is_fd


def _raw_link(capacity=8):
    link = BusLink("socketcan:fake", capacity=capacity)
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    b.setblocking(False)
    a.setblocking(False)
    b.setsockopt(socket.SOL_SOCKET, 35, 1)
    link._sock = b  # stand-in for bus.socket: same recvmsg_into/send API
    return link, a


def test_raw_drain_reads_fd_and_classic_with_kernel_timestamps():
    link, peer = _raw_link()
    row = np.zeros(FRAME_BYTES, np.uint8)
    write_frame(row, 0x100, bytes(range(32)), fd=True, brs=True)
    peer.send(row.tobytes())
    write_frame(row, 0x91, b"\xde\xad", fd=False)
    peer.send(row.tobytes()[:16])
    peer.send(b"\x00" * 5)  # a datagram of neither size: counted, skipped
    n = link.drain()
    assert n == 2
    f0 = frame_fields(link.rx.rows[0])
    f1 = frame_fields(link.rx.rows[1])
    assert f0[:3] == (0x100, bytes(range(32)), True) and f1[:3] == (0x91, b"\xde\xad", False)
    assert link.counters.rx_bad_size == 1
    assert link.rx.t_ns[0] > 1_600_000_000 * 10**9  # kernel wall-clock timestamp, ns
    assert link.drain() == 0  # non-blocking when empty


def test_raw_drain_overflow_leaves_rest_for_next_cycle():
    link, peer = _raw_link(capacity=4)
    row = np.zeros(FRAME_BYTES, np.uint8)
    for i in range(6):
        write_frame(row, 0x100 + i, b"\x00", fd=False)
        peer.send(row.tobytes()[:16])
    assert link.drain() == 4 and link.counters.rx_overflow == 1
    assert link.drain() == 2


def test_raw_send_never_blocks_counts_full_queue():
    link, peer = _raw_link()
    buf = FrameBuffer(64)
    for _i in range(64):
        buf.append(0, 0x180, bytes(32), fd=True)
    sent_total = 0
    for _ in range(200):  # nobody reads the peer: its receive queue fills up
        sent_total += link.send_rows(buf.rows, 64)
    assert link.counters.tx_full > 0
    assert sent_total + link.counters.tx_full == 200 * 64


def test_ancillary_data_gives_kernel_time_and_drop_count():
    """SO_TIMESTAMPNS and SO_RXQ_OVFL control messages as the kernel attaches them (the VM test reads them
    off a real socket); other levels and short data are ignored."""
    import socket
    import struct

    from mufric_ecu.canio.rawsock import SO_RXQ_OVFL, SO_TIMESTAMPNS, ancillary

    ts = struct.pack("@qq", 1_700_000_000, 123_456_789)
    anc = [(socket.SOL_SOCKET, SO_TIMESTAMPNS, ts), (socket.SOL_SOCKET, SO_RXQ_OVFL, struct.pack("=I", 7))]
    assert ancillary(anc) == (1_700_000_000_123_456_789, 7)
    assert ancillary([(socket.SOL_SOCKET, SO_TIMESTAMPNS, ts)]) == (1_700_000_000_123_456_789, -1)
    assert ancillary([(socket.SOL_SOCKET, SO_RXQ_OVFL, b"\x01"), (101, SO_TIMESTAMPNS, ts)]) == (0, -1)
