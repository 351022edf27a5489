"""The cycle with the raw link's receive and send inside its njit call (``Cycle.run_io``) against the cycle
with the Python drain and send (``Cycle.run`` between ``BusLink.drain`` and ``send_rows``): the same frames,
cycle by cycle, on the same clock, must give byte-identical output frames and the same estimator state."""

import socket

import numpy as np
import pytest

from mufric_ecu.canio import buslink, mmsg
from mufric_ecu.canio.buslink import BusLink
from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import CANFD_FDF, CLASSIC_FRAME_BYTES, FRAME_BYTES, OFF_FLAGS
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ST_VALID
from mufric_ecu.estimation.layout import O_STATUS
from mufric_ecu.runtime.cycle import Cycle

from .conftest import write_native_trace


def _pair(capacity=64):
    link = BusLink("socketcan:fake", capacity=capacity)
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    a.setblocking(False)
    b.setblocking(False)
    link._sock = b  # no kernel time stamps: both paths take the cycle's time, so that they can be compared
    return link, a


def _drain_peer(peer):
    out = []
    while True:
        try:
            out.append(peer.recv(FRAME_BYTES))
        except BlockingIOError:
            return out


def test_run_io_gives_the_python_path_outputs_byte_for_byte(tmp_path, monkeypatch):
    trace = read_candump(write_native_trace(tmp_path / "t.log", seconds=1.2))
    v = load_vehicle()
    prof = load_profile("native", v)
    py_c, io_c = Cycle(prof, v), Cycle(prof, v)
    py_c.warmup()
    io_c.warmup()
    py_link, py_peer = _pair()
    io_link, io_peer = _pair()
    fast = io_link.fast_io(io_c.o_frames)
    assert fast is not None
    t_rx = trace.frames.t_ns[: trace.n]
    t0 = int(t_rx[0])
    period = 1_000_000
    i = 0
    valid = 0
    n_cycles = (int(t_rx[-1]) - t0) // period + 1
    for k in range(n_cycles):
        t_k = t0 + (k + 1) * period
        while i < trace.n and t_rx[i] <= t_k:
            row = trace.frames.rows[i]
            rec = bytes(row[: FRAME_BYTES if row[OFF_FLAGS] & CANFD_FDF else CLASSIC_FRAME_BYTES])
            py_peer.send(rec)
            io_peer.send(rec)
            i += 1
        if k % 37 == 5:  # now and then a record of neither size, on both
            py_peer.send(b"\x00" * 9)
            io_peer.send(b"\x00" * 9)
        health = k % 100 == 0
        n_out = Cycle.n_out(health) if k % 2 == 0 else 0  # output every other cycle
        monkeypatch.setattr(buslink.time, "time_ns", lambda t=t_k: t)  # the Python drain's clock, the cycle's
        n = py_link.drain()
        py_c.run(py_link.rx.rows, py_link.rx.t_ns, n, t_k, with_health=health)
        if n_out:
            py_link.send_rows(py_c.o_frames, n_out)
        monkeypatch.undo()
        io_c.run_io(fast, t_k, with_health=health, n_send=n_out)
        assert int(fast.io[mmsg.IO_N]) == n
        assert py_c.faults == io_c.faults
        got_py, got_io = _drain_peer(py_peer), _drain_peer(io_peer)
        assert len(got_py) == n_out and got_io == got_py, k
        valid += int(io_c.est.out[0, O_STATUS] == ST_VALID)
    assert np.array_equal(py_c.arena.af, io_c.arena.af, equal_nan=True)
    assert np.array_equal(py_c.arena.ai, io_c.arena.ai)
    assert py_link.counters.as_dict() == io_link.counters.as_dict()
    assert io_link.counters.rx_frames == trace.n and io_link.counters.rx_bad_size > 20
    assert valid > 100  # the run is not trivially equal: the wheels went VALID on both paths


def test_run_io_refuses_a_link_buffer_laid_out_on_other_rows():
    v = load_vehicle()
    c = Cycle(load_profile("native", v), v)
    link, peer = _pair()
    fast = link.fast_io(np.zeros_like(c.o_frames))  # not the cycle's output rows
    with pytest.raises(ValueError, match="other rows"):
        c.run_io(fast, 1)
    peer.close()


@pytest.mark.parametrize("fast_io", [True, False])
def test_a_lost_link_is_reopened_at_once_then_once_a_second_on_either_path(fast_io):
    """The stand-in's peer goes away for good right after start: the drain reads end of stream, the link is
    reopened at once (the connect fails: nobody listens), then retried once a second of cycles - the same on the
    njit path and the Python one (a count of down events per frame or per call would change it). Nothing
    raises; the health state carries BUS_DOWN; the shutdown's final frames have nowhere to go, counted."""
    import threading
    import time

    from mufric_ecu.canio.seqpacket import Peer
    from mufric_ecu.constants import FAULT_BUS_DOWN
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig

    peer = Peer(f"lost-{fast_io}-{time.monotonic_ns()}")
    svc = Service(ServiceConfig(bus=f"seqpacket:{peer.name}", profile="native"), fast_io=fast_io)
    # the link connects after the warm-up, which compiles on a cold numba cache (a minute or more)
    accepted = threading.Thread(target=peer.accept, args=(900,))
    accepted.start()
    svc.start()
    accepted.join(60)
    peer.close()
    svc.run(max_cycles=2600)
    assert (svc.link.fast is not None) == fast_io
    assert svc.counters["reopens"] == 3  # cycles 0, 1000, 2000
    assert svc.faults_active & FAULT_BUS_DOWN
    assert svc.link.counters.down >= 2599 and svc.link.counters.tx_errors > 0
