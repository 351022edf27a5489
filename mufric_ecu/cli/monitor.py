"""``mufric-ecu monitor``: a live terminal view of the mufric output frames on any bus."""

import sys
import time

from .common import err


def add_parser(sub):
    p = sub.add_parser("monitor", help="live view of the friction and health frames on a bus (or a recorded trace)",
                       description="Show the product's output frames as they arrive: per wheel and for the road the "
                                   "status, estimate, bounds (as a gauge), utilised friction and excitation; the "
                                   "health frame (version, cycle time, deadline misses, service state, active faults "
                                   "in words); E2E CRC and alive-counter errors counted; frame rates. A rich live "
                                   "screen on a terminal where rich is installed (pip install 'mufric-ecu[monitor]'), "
                                   "plain lines otherwise. Ctrl-C ends it.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--bus", default="virtual:mufric", help="INTERFACE:CHANNEL to listen on (default virtual:mufric)")
    src.add_argument("--trace", help="play a recorded trace (candump -L, e.g. replay --offline's output) into the view "
                                     "at its own timing")
    p.add_argument("--speed", type=float, default=1.0, help="with --trace: replay speed factor (default 1)")
    p.add_argument("--seconds", type=float, help="stop after this long (default: until Ctrl-C, or the trace's end)")
    p.add_argument("--plain", action="store_true", help="plain lines even on a terminal")
    p.add_argument("--refresh-hz", type=float, default=10.0, help="screen refreshes per second (default 10)")
    p.set_defaults(run=run)


def run(args):
    import threading

    import can

    from ..canio.buslink import parse_bus_spec
    from ..monitor.model import MonitorModel
    from ..monitor.view import plain_line, rich_renderable

    model = MonitorModel()
    done = threading.Event()
    player = None
    if args.trace:
        from ..canio.candump import read_candump
        from ..canio.player import play

        trace = read_candump(args.trace)
        chan = f"monitor-{id(model)}"
        bus = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
        player = threading.Thread(target=play, args=(trace, f"virtual:{chan}"),
                                  kwargs={"speed": args.speed, "stop": done.is_set}, daemon=True)
        player.start()
        title = f"mufric-ecu monitor: {args.trace}"
    else:
        spec = parse_bus_spec(args.bus)
        try:
            bus = can.Bus(interface=spec.interface, channel=spec.channel, fd=True)
        except Exception as exc:  # python-can raises interface-specific types
            err(f"mufric-ecu monitor: error: bus {args.bus}: cannot open: {exc}")
            return 1
        title = f"mufric-ecu monitor: {args.bus}"
    use_rich = not args.plain and sys.stdout.isatty()
    if use_rich:
        try:
            from rich.live import Live
        except ImportError:
            err("mufric-ecu monitor: rich is not installed (pip install 'mufric-ecu[monitor]'): plain lines")
            use_rich = False
    period = 1.0 / max(args.refresh_hz, 0.5) if use_rich else 1.0
    t_end = time.monotonic() + args.seconds if args.seconds else None
    trace_done_at = None
    live = Live(rich_renderable(model.snapshot(), title), refresh_per_second=args.refresh_hz,
                auto_refresh=False) if use_rich else None
    try:
        if live is not None:
            live.start()
        next_draw = time.monotonic()
        while True:
            msg = bus.recv(timeout=0.02)
            if msg is not None and not msg.is_error_frame:
                model.add(int(msg.timestamp * 1e9), msg.arbitration_id, bytes(msg.data), msg.is_fd,
                          msg.is_extended_id)
            now = time.monotonic()
            if now >= next_draw:
                snap = model.snapshot()
                if live is not None:
                    live.update(rich_renderable(snap, title), refresh=True)
                else:
                    print(plain_line(snap), flush=True)
                next_draw = now + period
            if t_end is not None and now >= t_end:
                break
            if player is not None and not player.is_alive():
                trace_done_at = trace_done_at or now
                if now - trace_done_at > 2.0:
                    break
    except KeyboardInterrupt:
        pass
    finally:
        done.set()
        if live is not None:
            live.stop()
        bus.shutdown()
    return 0
