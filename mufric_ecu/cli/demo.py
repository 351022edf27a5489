"""``mufric-ecu demo``: the main job on an embedded default.

A bundled trace replayed in real time through the full service over python-can's in-process
``virtual`` bus: a player thread sends the trace's frames on their original timing, the service
runs its 1 kHz loop on the same bus, and a listener collects the friction frames. Prints a
per-wheel friction table and the loop's timing.
"""

import threading

import can
import numpy as np

from ..canio.candump import read_candump
from ..canio.frames import FrameBuffer
from ..canio.player import play
from ..constants import ID_MU_WHEEL, OUTPUT_IDS, STATUS_NAMES
from ..offline.decode import decode_outputs
from ..resources import data_dir
from ..runtime.service import Service
from ..runtime.service_config import ServiceConfig

DEMO_TRACE = "real/ford_fusion_2017/acc_on_going_at_50km_per_hour.candump.gz"
DEMO_PROFILE = "ford_fusion_2017"
DEMO_VEHICLE = "ford_fusion_2017"  # the bundled log's own car


def add_parser(sub):
    p = sub.add_parser("demo", help="replay a bundled trace through the full service; print friction and timing",
                       description="Replay a bundled real trace (2017 Ford Fusion, 50 km/h, dry road, MIT licence) in "
                                   "real time through the full service over python-can's virtual bus, then print a "
                                   "per-wheel friction table and the loop's timing.")
    p.add_argument("--trace", help=f"candump trace (default: bundled {DEMO_TRACE})")
    p.add_argument("--profile", default=DEMO_PROFILE, help=f"signal profile (default: {DEMO_PROFILE})")
    p.add_argument("--vehicle", default=DEMO_VEHICLE, help=f"vehicle configuration (default: {DEMO_VEHICLE}, the car "
                                                           f"of the bundled log)")
    p.add_argument("--seconds", type=float, help="replay at most this long (default: the whole trace)")
    p.set_defaults(run=run)


def run(args):
    path = args.trace or str(data_dir("fixtures") / DEMO_TRACE)
    trace = read_candump(path)
    dur = (trace.frames.t_ns[trace.n - 1] - trace.frames.t_ns[0]) / 1e9 if trace.n > 1 else 0.0
    if args.seconds:
        dur = min(dur, args.seconds)
    channel = "mufric-demo"
    svc = Service(ServiceConfig(bus=f"virtual:{channel}", profile=args.profile, vehicle=args.vehicle))
    print(f"{path}\n{trace.summary()}, {dur:.1f} s; profile {svc.profile.name}, vehicle {svc.vehicle.name}")
    print("warming up (numba cache) ...", flush=True)
    listener = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    svc.start()
    done = threading.Event()
    player = threading.Thread(target=play, args=(trace, f"virtual:{channel}"),
                              kwargs={"stop": done.is_set, "ids": set(svc.profile.frame_ids)}, daemon=True)
    player.start()
    svc.run(duration_s=dur + 0.2)
    done.set()
    player.join(2.0)
    frames = _collect(listener)
    listener.shutdown()
    table = decode_outputs(frames)
    _print_table(table, svc)
    return 0


def _collect(bus):
    msgs = []
    while True:
        m = bus.recv(0)
        if m is None:
            break
        if m.arbitration_id in OUTPUT_IDS:
            msgs.append(m)
    buf = FrameBuffer(max(len(msgs), 1))
    for m in msgs:
        buf.append(int(m.timestamp * 1e9), m.arbitration_id, bytes(m.data), m.is_fd, m.bitrate_switch)
    from ..canio.candump import Trace

    return Trace(buf, [0] * buf.n, ["virtual"], lines=buf.n)


def _print_table(table, svc):
    cols = {n: i for i, n in enumerate(table.columns)}
    wheel_rows = table.ids == ID_MU_WHEEL
    v = table.values[wheel_rows]
    print(f"\n{int(wheel_rows.sum())} friction frames received (E2E and counters checked)")
    print("medians over the frames that carry a value:")
    print(f"{'wheel':<6}{'status (share of frames)':<44}{'MuEst':>7}{'MuLo':>7}{'MuHi':>7}{'MuUtilX':>9}")
    for w in ("FL", "FR", "RL", "RR"):
        st = v[:, cols[f"Status_{w}"]]
        shares = ", ".join(f"{STATUS_NAMES[int(s)]} {100 * np.mean(st == s):.0f}%"
                           for s in np.unique(st[~np.isnan(st)]))
        def med(name, w=w):
            x = v[:, cols[f"{name}_{w}"]]
            x = x[np.isfinite(x)]
            return "  n/a" if x.size == 0 else f"{np.median(x):.2f}"

        print(f"{w:<6}{shares:<44}{med('MuEst'):>7}{med('MuLo'):>7}{med('MuHi'):>7}{med('MuUtilX'):>9}")
    s = svc.summary()
    c = s.get("compute_us", {})
    j = s.get("jitter_us", {})
    print(f"\nloop: {s['cycles']} cycles at {svc.cfg.cycle_hz} Hz, {s['frames_in']} frames in, {s['frames_out']} out, "
          f"{s['deadline_misses']} deadline misses, {s['overruns']} overruns")
    if c:
        print(f"cycle compute: p50 {c['p50']:.1f} us, p99 {c['p99']:.1f} us, max {c['max']:.0f} us; "
              f"wake-up lateness p50 {j['p50']:.1f} us, p99 {j['p99']:.1f} us")
    print("(timings from a shared machine and python-can's in-process virtual bus: for orientation only)")
