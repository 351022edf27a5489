"""``mufric-ecu demo``: the product's story on its embedded defaults, in about a minute.

Part 1: a bundled simulated drive (the project's simulator, fixtures/sim/demo_drive: dry cruise, lane
change, ABS stops on dry asphalt and onto a wet patch, a pull-away onto ice) replayed in real time through
the full service over python-can's in-process ``virtual`` bus, watched live, then scored against the
simulator's truth (offline/drive_summary.py) with a PNG of estimate and bounds against the truth.
Part 2: a real log (2017 Ford Fusion, 50 km/h on a dry road) through the same service with its own vehicle.

Three threads share the bus: a player sends the trace's frames on their original timing, the service runs
its 1 kHz loop, a viewer collects the friction frames and draws them.
"""

import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

from .common import err

DRIVE = "demo_drive"  # fixtures/sim
DRIVE_PROFILE = "native"
DRIVE_VEHICLE = "bmw_320i"  # the simulated car
FORD_TRACE = "real/ford_fusion_2017/acc_on_going_at_50km_per_hour.candump.gz"
FORD_PROFILE = FORD_VEHICLE = "ford_fusion_2017"  # the bundled log's own car
PATCH_NAMES = ((0.7, "dry"), (0.35, "wet"), (0.0, "icy"))  # friction at least -> word


def add_parser(sub):
    p = sub.add_parser("demo", help="watch friction being estimated: a simulated drive against its truth, then "
                                    "a real car's log",
                       description="Part 1 replays a bundled simulated drive (dry road, a lane change, ABS stops, a "
                                   "wet patch, an icy patch) in real time through the full service, shows the "
                                   "per-wheel friction live, then scores it against the simulator's truth and writes "
                                   "a PNG of estimate and bounds against the truth. Part 2 replays a real log (2017 "
                                   "Ford Fusion at 50 km/h, MIT licence) through the same service with its own "
                                   "vehicle. Plain lines when stdout is not a terminal.")
    p.add_argument("--part", type=int, choices=(1, 2), help="run only this part (default: both)")
    p.add_argument("--trace", help="part 1: a simulated trace with its truth file next to it (default: the bundled "
                                   f"{DRIVE}); part 2: any candump log (default: the bundled Ford log)")
    p.add_argument("--vehicle", help=f"vehicle configuration (default: part 1 {DRIVE_VEHICLE}, part 2 "
                                     f"{FORD_VEHICLE})")
    p.add_argument("--profile", help=f"signal profile (default: part 1 {DRIVE_PROFILE}, part 2 {FORD_PROFILE})")
    p.add_argument("--seconds", type=float, help="replay at most this long (default: the whole trace)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG (part 1)")
    p.add_argument("--out", default="mufric-demo", help="directory for the PNG and summary.json (default: "
                                                        "./mufric-demo)")
    p.add_argument("--plain", action="store_true", help="plain lines even on a terminal")
    p.set_defaults(run=run)


def run(args):
    from ..canio.candump import read_candump
    from ..errors import MufricError
    from ..resources import data_dir

    parts = (args.part,) if args.part else (1, 2)
    if args.trace and len(parts) == 2:
        err("mufric-ecu demo: error: --trace needs --part (a simulated trace with truth is part 1, a log part 2)")
        return 2
    rc = 0
    for part in parts:
        try:
            if part == 1:
                from ..offline.drive_summary import TRUTH_KEYS
                from ..sim.fixtures import fixture_trace
                from ..sim.truth import load_truth, truth_path

                path = Path(args.trace) if args.trace else fixture_trace(DRIVE)
                trace = read_candump(path)
                tp = truth_path(path)
                if not Path(tp).is_file():
                    err(f"mufric-ecu demo: error: {path}: no truth file {tp} (part 1 scores against the truth)")
                    return 1
                truth, meta = load_truth(tp)
                missing = [k for k in TRUTH_KEYS if k not in truth]
                if missing:
                    err(f"mufric-ecu demo: error: {tp}: the truth lacks {', '.join(missing)} (a simulator truth "
                        f"file, mufric-ecu sim)")
                    return 1
                rc |= _part1(args, path, trace, truth, meta)
            else:
                path = Path(args.trace) if args.trace else data_dir("fixtures") / FORD_TRACE
                rc |= _part2(args, path, read_candump(path))
        except MufricError as exc:
            err(f"mufric-ecu demo: error: {exc}")
            return 1
    return rc


def _live(trace, profile, vehicle, seconds, view):
    """Replay ``trace`` through the service in real time; ``view(snapshot, t_trace_s, t_rel_s)`` while it runs
    (the trace's own clock and the time since its first frame).
    Returns (service, output messages, offset from a frame's receive time to the trace's clock in s)."""
    import can

    from ..canio.player import play
    from ..constants import OUTPUT_IDS
    from ..errors import TraceError
    from ..monitor.model import MonitorModel
    from ..runtime.service import Service
    from ..runtime.service_config import ServiceConfig

    dur = (trace.frames.t_ns[trace.n - 1] - trace.frames.t_ns[0]) / 1e9 if trace.n > 1 else 0.0
    if seconds:
        dur = min(dur, seconds)
    channel = f"mufric-demo-{os.getpid()}-{time.monotonic_ns()}"
    svc = Service(ServiceConfig(bus=f"virtual:{channel}", profile=profile, vehicle=vehicle))
    # only the product's frames reach the viewer (python-can filters them before they are handed out)
    listener = can.Bus(interface="virtual", channel=channel, receive_own_messages=False,
                       can_filters=[{"can_id": i, "can_mask": 0x1FFFFFFF} for i in sorted(OUTPUT_IDS)])
    t_first = trace.frames.t_ns[0] / 1e9
    start: list[float] = []
    ready = threading.Event()
    done = threading.Event()
    msgs: list = []
    failed: list = []
    model = MonitorModel()

    def on_ready():
        start.append(time.time())
        ready.set()

    def replay():
        try:
            play(trace, f"virtual:{channel}", stop=done.is_set, ids=set(svc.profile.frame_ids), ready=on_ready)
        except Exception as exc:  # reported by the main thread: the player's own traceback would be lost
            failed.append(exc)
            ready.set()

    def watch():
        next_draw = 0.0
        try:
            while not done.is_set():
                m = listener.recv(timeout=0.02)
                if m is not None and not m.is_error_frame:
                    msgs.append(m)
                    model.add(int(m.timestamp * 1e9), m.arbitration_id, bytes(m.data), m.is_fd, m.is_extended_id)
                now = time.time()
                if start and now >= next_draw:
                    view(model.snapshot(), now - start[0] + t_first, now - start[0])
                    next_draw = now + 0.2
            while (m := listener.recv(0)) is not None:
                msgs.append(m)
        except Exception as exc:
            failed.append(exc)

    player = threading.Thread(target=replay, daemon=True)
    viewer = threading.Thread(target=watch, daemon=True)
    try:
        print("warming up (numba cache; the first run compiles, about a minute) ...", flush=True)
        svc.start()
        viewer.start()
        player.start()
        # the loop's duration counts from the first frame: building the player's messages takes a while
        if not ready.wait(60.0) or failed:
            raise TraceError(f"the player did not start: {failed[0] if failed else 'no frame after 60 s'}")
        svc.run(duration_s=dur + 0.2)
    finally:
        done.set()
        player.join(5.0)
        viewer.join(5.0)
        listener.shutdown()
    if failed:
        raise TraceError(f"the replay failed: {failed[0]}")
    return svc, list(msgs), t_first - start[0]


def _outputs(msgs):
    from ..canio.candump import Trace
    from ..canio.frames import FrameBuffer
    from ..constants import OUTPUT_IDS
    from ..offline.decode import decode_outputs

    keep = [m for m in msgs if m.arbitration_id in OUTPUT_IDS]
    buf = FrameBuffer(max(len(keep), 1))
    for m in keep:
        buf.append(int(m.timestamp * 1e9), m.arbitration_id, bytes(m.data), m.is_fd, m.bitrate_switch)
    return decode_outputs(Trace(buf, [0] * buf.n, ["virtual"], lines=buf.n))


class _View:
    """The live view: a rich screen updated in place on a terminal, else one plain line a second."""

    def __init__(self, title, truth=None, plain=False):
        self.title = title
        self.truth = truth
        self.live = None
        self.last_plain = -1.0
        if not plain and sys.stdout.isatty():
            try:
                from rich.live import Live

                self.live = Live(refresh_per_second=5, auto_refresh=False)
                self.live.start()
            except ImportError:
                err("mufric-ecu demo: rich is not installed (pip install 'mufric-ecu[monitor]'): plain lines")

    def _road(self, t_s):
        if self.truth is None:
            return ""
        tt = self.truth["t"]
        k = int(np.clip(round((t_s - tt[0]) * 1000.0), 0, tt.size - 1))
        mu = float(np.mean([self.truth[f"mu_peak_x_{w}"][k] for w in ("fl", "fr", "rl", "rr")]))
        return f"  road truth {mu:.2f} ({_patch(mu)}), {3.6 * float(self.truth['vx'][k]):.0f} km/h"

    def __call__(self, snap, t_trace_s, t_rel_s):
        from ..monitor.view import _f, rich_renderable

        # a simulated drive on its truth's clock (the PNG's), a log from its start
        t_s = t_trace_s if self.truth is not None else t_rel_s
        head = f"{self.title}  t = {t_s:5.1f} s{self._road(t_s)}"
        if self.live is not None:
            self.live.update(rich_renderable(snap, head), refresh=True)
            return
        if t_s - self.last_plain < 1.0:
            return
        self.last_plain = t_s
        wheels = "  ".join(f"{w} {snap.wheels[w].status[:5]:<5} {_f(snap.wheels[w].est)} "
                           f"[{_f(snap.wheels[w].lo)}-{_f(snap.wheels[w].hi)}]" for w in ("FL", "FR", "RL", "RR"))
        print(f"t {t_s:5.1f} s{self._road(t_s)} | {wheels}", flush=True)

    def close(self):
        if self.live is not None:
            self.live.stop()


def _patch(mu):
    return next(name for lo, name in PATCH_NAMES if mu >= lo)


def _part1(args, path, trace, truth, meta) -> int:
    from ..offline.drive_summary import plot, summarize

    vehicle = args.vehicle or meta.get("vehicle") or DRIVE_VEHICLE
    profile = args.profile or meta.get("profile") or DRIVE_PROFILE
    print(f"Part 1: a simulated drive through the live service, against the simulator's truth\n"
          f"{path}: {meta.get('description', '')}\n{trace.summary()}; profile {profile}, vehicle {vehicle}")
    view = _View("mufric-ecu demo, part 1", truth, plain=args.plain)
    try:
        svc, msgs, offset = _live(trace, profile, vehicle, args.seconds, view)
    finally:
        view.close()
    table = _outputs(msgs)
    s = summarize(table, truth, offset)
    _print_summary(s)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from .common import write_json

    write_json(out / "summary.json", s)
    if not args.no_plot:
        png = out / f"{path.name.split('.')[0]}.png"
        try:
            plot(table, truth, offset, png, f"mufric-ecu demo: {meta.get('description', path.name)}")
            print(f"plot: {png.resolve()}")
        except ImportError:
            err("mufric-ecu demo: matplotlib is not installed (pip install 'mufric-ecu[plot]'): no plot")
    print(f"summary: {(out / 'summary.json').resolve()}")
    _print_timing(svc)
    return 0


def _print_summary(s):
    if s.get("n_valid") is None:
        print("summary: too few friction frames received to score")
        return
    print(f"\nsummary against the truth ({s['duration_s']:.1f} s, {s['n_outputs']} friction frames):")
    for p in s["patches"]:
        print(f"  {_patch(p['mu'])} patch (friction {p['mu']:.2f}): VALID {p['valid_wheel_s']:.1f} wheel-seconds")
    if s["abs_err_p50"] is not None:
        print(f"  error of the VALID estimates: median {s['abs_err_p50']:.3f}, 95th percentile {s['abs_err_p95']:.3f}")
    cov = "n/a" if s["coverage"] is None else f"{100 * s['coverage']:.1f} %"
    print(f"  coverage: truth inside the bounds on {cov} of {s['n_valid']} VALID wheel outputs")
    print(f"  false high: {s['false_high']} (estimate or lower bound above the truth by more than 0.1; not "
          f"counted: {s['false_high_at_steps']} within 20 ms of a friction step)")
    print(f"  false low: {s['false_low']} (upper bound below the truth by more than 0.1)")
    print(f"  low estimates: {s['valid_low_wheel_s']:.2f} wheel-seconds VALID more than 0.1 under the truth (the "
          f"bounds above)")
    for d in s["drops"]:
        caught = "not caught" if d["caught_s"] is None else \
            f"caught in {d['caught_s']:.2f} s ({d['wheel']}, from the step under that wheel)"
        print(f"  friction drop {d['from']:.2f} -> {d['to']:.2f} at {d['t_s']:.2f} s: {caught}")
    no = "n/a" if s["cruise_not_observable"] is None else f"{100 * s['cruise_not_observable']:.0f} %"
    print(f"  cruise: NOT_OBSERVABLE {no} of {s['cruise_s']:.1f} s of steady driving")


def _part2(args, path, trace) -> int:
    from ..constants import ID_MU_WHEEL, ST_INVALID, ST_NOT_OBSERVABLE, STATUS_NAMES

    vehicle = args.vehicle or FORD_VEHICLE
    profile = args.profile or FORD_PROFILE
    print(f"\nPart 2: a real car's log through the same service\n{path}\n{trace.summary()}; profile {profile}, "
          f"vehicle {vehicle}")
    view = _View("mufric-ecu demo, part 2", plain=args.plain)
    try:
        svc, msgs, _ = _live(trace, profile, vehicle, args.seconds, view)
    finally:
        view.close()
    table = _outputs(msgs)
    cols = {n: i for i, n in enumerate(table.columns)}
    v = table.values[table.ids == ID_MU_WHEEL]
    print(f"\n{len(v)} friction frames received (E2E and counters checked)")
    print(f"{'wheel':<6}{'status (share of frames)':<44}{'MuEst':>7}{'MuLo':>7}{'MuHi':>7}{'utilised':>10}")
    util = []
    for w in ("FL", "FR", "RL", "RR"):
        st = v[:, cols[f"Status_{w}"]]
        shares = ", ".join(f"{STATUS_NAMES[int(x)]} {100 * np.mean(st == x):.0f}%"
                           for x in np.unique(st[~np.isnan(st)]))
        u = np.hypot(v[:, cols[f"MuUtilX_{w}"]], v[:, cols[f"MuUtilY_{w}"]])
        util.append(u[np.isfinite(u)])

        def med(x):
            x = x[np.isfinite(x)]
            return "  n/a" if x.size == 0 else f"{np.median(x):.2f}"

        print(f"{w:<6}{shares:<44}{med(v[:, cols[f'MuEst_{w}']]):>7}{med(v[:, cols[f'MuLo_{w}']]):>7}"
              f"{med(v[:, cols[f'MuHi_{w}']]):>7}{med(u):>10}")
    u_all = np.concatenate(util) if util else np.zeros(0)
    st_all = v[:, [cols[f"Status_{w}"] for w in ("FL", "FR", "RL", "RR")]]
    answered = st_all[np.isfinite(st_all) & (st_all != ST_INVALID)]
    if u_all.size and answered.size and np.mean(answered == ST_NOT_OBSERVABLE) > 0.5:
        print(f"\nWhy NOT_OBSERVABLE: on this log the tires use a friction of {np.percentile(u_all, 95):.2f} at most "
              f"(95th percentile) - far from any road's limit, so their slip says nothing about how much more the "
              f"road would give. The bounds stay honest ([lower, upper] = what is in use, what any road could "
              f"offer) until a wheel works near its limit, as in part 1.")
    _print_timing(svc)
    return 0


def _print_timing(svc):
    s = svc.summary()
    c = s.get("compute_us", {})
    j = s.get("jitter_us", {})
    print(f"loop: {s['cycles']} cycles at {svc.cfg.cycle_hz} Hz, {s['frames_in']} frames in, {s['frames_out']} out, "
          f"{s['deadline_misses']} deadline misses, {s['overruns']} overruns")
    if c:
        print(f"cycle compute: p50 {c['p50']:.1f} us, p99 {c['p99']:.1f} us, max {c['max']:.0f} us; "
              f"wake-up lateness p50 {j['p50']:.1f} us, p99 {j['p99']:.1f} us")
    print("(timings from a shared machine and python-can's in-process virtual bus: for orientation only)")
