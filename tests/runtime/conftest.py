"""A short native-profile trace (synthetic braking, E2E-protected frames) shared by runtime tests."""

import numpy as np
import pytest

from mufric_ecu.canio.candump import CandumpWriter
from mufric_ecu.canio.frames import FRAME_BYTES
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.dbc import codec
from mufric_ecu.sim.synthetic import drive


def write_native_trace(path, seconds=1.5, decel=6.0, seed=0, noise=0.01, torque_fn=None):
    """MUFRIC_IN frames of a synthetic braking run; with ``torque_fn`` (tools/synthetic.drive's) the
    MUFRIC_TORQUE frames too."""
    v = load_vehicle()
    p = load_profile("native", v)
    lay = p.layout(encode=True)
    cst = codec.new_codec_state(lay.msg_i.shape[0])
    frame = np.zeros((1, FRAME_BYTES), np.uint8)
    vals = np.full(lay.n_slots, np.nan)
    n = int(seconds * 1000)
    with CandumpWriter(path, "vcan0") as w:
        for _k, (t, u, _ut) in enumerate(drive(v, n, lambda k: -decel if k > n // 3 else 0.0,
                                             slip_fn=lambda k: -0.08 if k > n // 3 else 0.0, noise=noise, seed=seed,
                                             torque_fn=torque_fn)):
            vals[:16] = u
            codec.encode_message(0, vals, lay.sig_i, lay.sig_f, lay.msg_i, frame, 0, cst)  # MUFRIC_IN
            w.write_row(t, frame[0])
            if torque_fn is not None:
                codec.encode_message(1, vals, lay.sig_i, lay.sig_f, lay.msg_i, frame, 0, cst)  # MUFRIC_TORQUE
                w.write_row(t, frame[0])
    return path


def collect(bus):
    """The product's output frames a listener received, decoded (offline/decode.py)."""
    from mufric_ecu.canio.candump import Trace
    from mufric_ecu.canio.frames import FrameBuffer
    from mufric_ecu.offline.decode import decode_outputs

    msgs = []
    while (m := bus.recv(0)) is not None:
        if m.arbitration_id in (0x180, 0x181, 0x1F0):
            msgs.append(m)
    buf = FrameBuffer(max(len(msgs), 1))
    for m in msgs:
        buf.append(int(m.timestamp * 1e9), m.arbitration_id, bytes(m.data), m.is_fd, m.bitrate_switch)
    return decode_outputs(Trace(buf, [0] * buf.n, ["v"], lines=buf.n))


IMU_GAP_MAX_NS = 8_000_000  # below the native IMU message's 10 ms timeout
LIVE_ATTEMPTS = 4  # live runs tried before a host that stalls the player every time is declared too slow


def skip_if_stalled(stalled: bool, what: str):
    """After LIVE_ATTEMPTS runs whose player thread stalled past the IMU timeout, the host cannot replay
    the trace on its timing (a shared machine several times slower than usual does this: the service's
    cycle and the player share one interpreter): the test's premise is gone, so it is skipped, saying so,
    instead of judging the service on inputs that are not the trace's."""
    if stalled:
        pytest.skip(f"this host cannot replay the trace in real time: the player stalled in {LIVE_ATTEMPTS} "
                    f"runs ({what})")


def run_live(trace, channel, duration_s, notifier=None, on_cycle=None, record_inputs=None, bus_factory=None):
    """The service in this (main) thread on virtual:<channel>, the trace played onto the same bus by a
    thread on its original timing, a listener collecting the output frames. Returns (service, outputs).
    ``record_inputs``: a list that receives (rows, receive times) of the frames each cycle decoded."""
    import threading

    import can

    from mufric_ecu.canio.player import play
    from mufric_ecu.dbc import codec
    from mufric_ecu.runtime.service import Service
    from mufric_ecu.runtime.service_config import ServiceConfig

    svc = Service(ServiceConfig(bus=f"virtual:{channel}", profile="native", vehicle="bmw_320i"), notifier,
                  bus_factory=bus_factory)
    if record_inputs is not None:
        run_cycle = svc.cycle.run

        def recording_run(frames, t_rx, n, t_ns, **kw):
            if n:
                record_inputs.append((frames[:n].copy(), t_rx[:n].copy()))
            return run_cycle(frames, t_rx, n, t_ns, **kw)

        svc.cycle.run = recording_run
    listener = can.Bus(interface="virtual", channel=channel)
    svc.start()
    done = threading.Event()
    ready = threading.Event()
    th = threading.Thread(target=play, args=(trace, f"virtual:{channel}"), kwargs={"stop": done.is_set,
                                                                                  "ready": ready.set}, daemon=True)
    # the longest silence of the IMU message as the service received it (a loaded machine can stall the
    # player thread past the message's 10 ms timeout: the service then rightly goes INVALID, and the run
    # is no longer the trace's timing)
    last = [None]
    svc.max_imu_gap_ns = 0
    svc.imu_gaps = []  # silences longer than IMU_GAP_MAX_NS

    def watch(k, t, cy):
        t_rx = int(cy.cstate[cy.trigger, codec.MS_LAST_T_NS])
        if t_rx != codec.NEVER:
            if last[0] is not None and t_rx != last[0] and th.is_alive():
                svc.max_imu_gap_ns = max(svc.max_imu_gap_ns, t_rx - last[0])
                if t_rx - last[0] > IMU_GAP_MAX_NS:
                    svc.imu_gaps.append(t_rx - last[0])
            last[0] = t_rx
        if on_cycle is not None:
            on_cycle(k, t, cy)

    th.start()
    assert ready.wait(60)  # the player builds its messages first
    svc.run(duration_s=duration_s, on_cycle=watch)
    done.set()
    th.join(2)
    out = collect(listener)
    listener.shutdown()
    return svc, out


@pytest.fixture(scope="session")
def native_trace(tmp_path_factory):
    return write_native_trace(tmp_path_factory.mktemp("traces") / "braking_native.log")


# what explains a status: an INVALID wheel or road value needs one of these in the next health frame's
# ActiveFaults, a DEGRADED one an optional input missing (or anything that makes INVALID)
def _explains():
    from mufric_ecu.constants import (
        FAULT_BUS_DOWN,
        FAULT_CLOCK_JUMP,
        FAULT_COUNTER,
        FAULT_CRC,
        FAULT_INPUT_MISSING,
        FAULT_OPTIONAL_MISSING,
        FAULT_STEER_OFFSET,
        FAULT_WHEEL_MISSING,
    )

    invalid = FAULT_INPUT_MISSING | FAULT_WHEEL_MISSING | FAULT_CRC | FAULT_COUNTER | FAULT_BUS_DOWN | FAULT_CLOCK_JUMP
    return invalid, invalid | FAULT_OPTIONAL_MISSING | FAULT_STEER_OFFSET


def unexplained_statuses(table) -> tuple:
    """(INVALID/DEGRADED wheel and road samples in ``table`` (decoded output frames), how many of them the
    next health frame's ActiveFaults does not explain). Samples after the last health frame are not judged."""
    from mufric_ecu.constants import ID_HEALTH, ID_MU_ROAD, ID_MU_WHEEL, ST_DEGRADED, ST_INVALID

    why_invalid, why_degraded = _explains()
    cols = {n: i for i, n in enumerate(table.columns)}
    h = table.ids == ID_HEALTH
    t_h, faults = table.t_ns[h], table.values[h][:, cols["ActiveFaults"]].astype(np.int64)
    judged = bad = 0
    for ident, names in ((ID_MU_WHEEL, [f"Status_{w}" for w in ("FL", "FR", "RL", "RR")]),
                         (ID_MU_ROAD, ["MuRoadStatus"])):
        m = table.ids == ident
        j = np.searchsorted(t_h, table.t_ns[m], side="left")  # the health frame of the same cycle or the next
        ok = j < t_h.size
        f = np.where(ok, faults[np.minimum(j, t_h.size - 1)], 0)
        for name in names:
            st = table.values[m][:, cols[name]]
            inv = ok & (st == ST_INVALID)
            deg = ok & (st == ST_DEGRADED)
            judged += int(inv.sum() + deg.sum())
            bad += int(np.sum(inv & ((f & why_invalid) == 0)) + np.sum(deg & ((f & why_degraded) == 0)))
    return judged, bad
