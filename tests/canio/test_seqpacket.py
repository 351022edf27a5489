"""The raw-path stand-in on a host without CAN: the bus link drains an AF_UNIX SOCK_SEQPACKET peer with its
SocketCAN code (recvmsg_into into the frame buffer, sizes, flags, receive times) and sends through it; the
whole service runs over it."""

import threading
import time

import numpy as np

from mufric_ecu.canio.buslink import BusLink
from mufric_ecu.canio.candump import Trace, read_candump
from mufric_ecu.canio.frames import CANFD_FDF, CLASSIC_FRAME_BYTES, FRAME_BYTES, OFF_FLAGS, FrameBuffer, write_frame
from mufric_ecu.canio.seqpacket import Peer
from mufric_ecu.constants import ID_MU_WHEEL, ST_VALID


def _record(can_id, data, fd=True):
    row = np.zeros(FRAME_BYTES, np.uint8)
    write_frame(row, can_id, data, fd=fd)
    return bytes(row[: FRAME_BYTES if fd else CLASSIC_FRAME_BYTES])


def test_link_drains_and_sends_through_its_raw_path():
    peer = Peer(f"link-test-{time.monotonic_ns()}")
    link = BusLink(f"seqpacket:{peer.name}")
    link.open()
    try:
        peer.accept(5)
        assert link.is_raw and link.kernel_filter_count() == -1
        peer.send(_record(0x100, bytes(range(32))))
        peer.send(_record(0x217, b"\x01\x02\x03\x04\x05\x06\x07\x08", fd=False))
        peer.send(b"\x00" * 10)  # neither a canfd_frame nor a can_frame: counted, not decoded
        time.sleep(0.05)
        t0 = time.time_ns()
        assert link.drain() == 2
        rows = link.rx.rows
        assert int.from_bytes(bytes(rows[0, :4]), "little") == 0x100 and rows[0, 4] == 32
        assert rows[0, OFF_FLAGS] & CANFD_FDF and bytes(rows[0, 8:40]) == bytes(range(32))
        assert int.from_bytes(bytes(rows[1, :4]), "little") == 0x217 and rows[1, OFF_FLAGS] == 0
        assert link.counters.rx_bad_size == 1 and link.counters.rx_frames == 2
        assert abs(int(link.rx.t_ns[0]) - t0) < 1_000_000_000  # kernel stamp or the drain's wall clock
        assert link.drain() == 0  # nothing pending: non-blocking
        assert link.send_rows(rows, 2) == 2
        got = peer.recv_all(timeout_s=1.0)
        assert [len(r) for r in got] == [FRAME_BYTES, CLASSIC_FRAME_BYTES]
        assert got[0][8:40] == bytes(range(32))
    finally:
        link.close()
        peer.close()


def test_the_service_runs_over_the_stand_in(tmp_path):
    """A braking trace played into the service's own raw path: one friction frame per cycle comes back, every
    one passing its E2E checks, and the wheels go VALID as the car brakes."""
    from mufric_ecu.offline.decode import decode_outputs
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig

    from ..runtime.conftest import write_native_trace

    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.5))
    peer = Peer(f"svc-test-{time.monotonic_ns()}")
    svc = Service(ServiceConfig(bus=f"seqpacket:{peer.name}", profile="native"))
    # the link connects after the warm-up, which compiles on a cold numba cache (a minute or more)
    accepted = threading.Thread(target=peer.accept, args=(900,))
    accepted.start()
    svc.start()
    accepted.join(60)
    assert svc.link.is_raw  # the raw SocketCAN path, not python-can's
    received: list[bytes] = []
    done = threading.Event()
    played = threading.Event()

    def play_and_listen():
        t_first = int(trace.frames.t_ns[0])
        start = time.monotonic_ns()
        for i in range(trace.n):
            due = start + int(trace.frames.t_ns[i]) - t_first
            while time.monotonic_ns() < due:
                received.extend(peer.recv_all())
                time.sleep(0.0002)
            row = trace.frames.rows[i]
            peer.send(bytes(row[: FRAME_BYTES if row[OFF_FLAGS] & CANFD_FDF else CLASSIC_FRAME_BYTES]))
        played.set()
        while not done.is_set():
            received.extend(peer.recv_all(timeout_s=0.05))

    # the service runs until the player has sent the whole trace and 0.1 s more (on a loaded host the player thread
    # falls behind the service's own clock: a fixed duration then ended the run before the braking was sent)
    after = []

    def stop_when_played(k, t_ns, cycle):
        if played.is_set():
            after.append(k)
            if len(after) >= 100:
                svc.stop_requested = True

    th = threading.Thread(target=play_and_listen, daemon=True)
    th.start()
    try:
        svc.run(duration_s=30.0, on_cycle=stop_when_played)
    finally:
        done.set()
        th.join(5)
        peer.close()
    assert played.is_set() and len(after) >= 100  # the whole trace went in before the run ended
    assert svc.summary()["link"]["rx_frames"] >= 1000
    assert svc.link.fast is not None  # drained and sent from inside the cycle's njit call (canio/mmsg.py)
    fb = FrameBuffer(len(received))
    for i, rec in enumerate(received):
        fb.rows[i, : len(rec)] = np.frombuffer(rec, np.uint8)
        if len(rec) == FRAME_BYTES:
            fb.rows[i, OFF_FLAGS] |= CANFD_FDF
        fb.t_ns[i] = i
    fb.n = len(received)
    table = decode_outputs(Trace(fb, [], []))
    assert table.values.shape[0] == len(received)  # every frame sent decodes: CRC and counter hold
    wheel = table.values[table.ids == ID_MU_WHEEL]
    cycles = svc.summary()["cycles"]
    # one per cycle: received, or counted as a full transmit queue (a reader thread starved on a loaded host lets the
    # socket fill); the last ones may still be in flight
    assert wheel.shape[0] + svc.summary()["link"]["tx_full"] >= cycles - 5 and wheel.shape[0] >= 0.5 * cycles
    cols = {n: i for i, n in enumerate(table.columns)}
    assert np.any(wheel[:, cols["Status_FL"]] == ST_VALID)  # braking with slip on the raw path
