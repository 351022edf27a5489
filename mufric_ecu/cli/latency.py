"""``mufric-ecu latency``: input-to-output latency of the daemon on replayed traces, against a floor."""


from .common import err, write_json


def add_parser(sub):
    p = sub.add_parser(
        "latency", help="replay a trace onto SocketCAN and measure the daemon's input-to-output latency",
        description="Start the daemon (mufric-ecu run; or --attach to a running one), replay TRACE onto the "
                    "SocketCAN interface on its own timing, record inputs and the daemon's friction frames with "
                    "kernel time stamps, and report the latency of each friction frame since the newest trigger input "
                    "frame before it (default trigger: the trace's most frequent ID), and the output period "
                    "jitter. In the same run a minimal responder (one reply per trigger frame, as fast as "
                    "Python can) gives the floor; the report states the daemon's latency as a ratio to it, "
                    "which is what stays meaningful on an emulated or shared machine.")
    p.add_argument("trace", help="candump -L trace (.gz allowed)")
    p.add_argument("--bus", default="socketcan:vcan0", help="socketcan:CHANNEL (default socketcan:vcan0)")
    p.add_argument("--attach", action="store_true", help="measure a daemon that is already running on --bus")
    p.add_argument("--profile", default="native", help="the daemon's signal profile (default native)")
    p.add_argument("--vehicle", default="bmw_320i", help="the daemon's vehicle (default bmw_320i)")
    p.add_argument("--rate", type=int, default=1000, help="the daemon's cycle rate, Hz (default 1000)")
    p.add_argument("--timer", action="store_true", help="run the daemon on its timer instead of input-synchronised")
    p.add_argument("--speed", type=float, default=1.0, help="replay speed factor (default 1: the trace's timing)")
    p.add_argument("--trigger", type=lambda s: int(s, 0), help="trigger input frame ID (default: most frequent)")
    p.add_argument("--json", metavar="PATH", help="write the report as JSON ('-' for stdout)")
    p.add_argument("--png", metavar="PATH", help="latency histogram (default: next to --json, else none)")
    p.add_argument("--workdir", help="keep recordings and logs here (default: a temporary directory)")
    p.set_defaults(run=run)


def run(args):
    from ..benchmarks.latency import histogram_png, measure

    res = measure(args.trace, bus=args.bus, attach=args.attach, profile=args.profile, vehicle=args.vehicle,
                  rate_hz=args.rate, speed=args.speed, trigger=args.trigger, workdir=args.workdir,
                  input_sync=not args.timer, log=err)
    png = args.png or (str(args.json).rsplit(".", 1)[0] + ".png" if args.json and args.json != "-" else None)
    if png:
        res["histogram_png"] = png if histogram_png(res, png) else None
    report = {k: v for k, v in res.items() if not k.startswith("_")}
    lat, fl, r = report["latency_us"], report["floor_us"], report["ratio"]
    if lat["n"]:
        err(f"latency p50 {lat['p50']:.0f} us, p99 {lat['p99']:.0f}, p99.9 {lat['p999']:.0f}, max {lat['max']:.0f} "
            f"({report['answered']} of {report['triggers']} trigger frames answered)")
    else:
        err(f"no trigger frame was answered ({report['triggers']} sent)")
    if fl["n"]:
        err(f"floor   p50 {fl['p50']:.0f} us, p99 {fl['p99']:.0f}; ratio p50 {r['p50']:.1f}x, p99 {r['p99']:.1f}x")
    if args.json:
        write_json(args.json, report)
    return 0 if lat["n"] else 1
