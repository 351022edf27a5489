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
    p.add_argument("--can-utils", action="store_true",
                   help="play with can-utils' canplayer and record with candump -L (compiled: they keep a 1 kHz "
                        "trace's timing on a slow or emulated machine; the trace's own timing only)")
    p.add_argument("--trigger", type=lambda s: int(s, 0), help="trigger input frame ID (default: most frequent)")
    p.add_argument("--json", metavar="PATH", help="write the report as JSON ('-' for stdout)")
    p.add_argument("--png", metavar="PATH", help="latency histogram (default: next to --json, else none)")
    p.add_argument("--workdir", help="keep recordings and logs here (default: a temporary directory)")
    p.add_argument("--max-ratio-p50", type=float, metavar="R",
                   help="budget: exit 1 when the median latency exceeds R times the floor's median")
    p.add_argument("--max-ratio-p99", type=float, metavar="R",
                   help="budget: exit 1 when the 99th percentile exceeds R times the floor's")
    p.add_argument("--max-us-p99", type=float, metavar="US",
                   help="budget in microseconds for the 99th percentile (direct runs on real CAN, not in an emulator)")
    p.add_argument("--min-answered", type=int, default=20, metavar="N",
                   help="fail when fewer than N trigger frames were answered (default 20: too few for percentiles)")
    p.set_defaults(run=run)


def over_budget(report, max_ratio_p50=None, max_ratio_p99=None, max_us_p99=None, min_answered=20) -> list:
    """The budget's violations in ``report`` (measure()'s result) as one line each; empty: within budget.
    A figure a budget needs but the run could not measure (no answers, no floor) is a violation too."""
    lat, fl, r = report["latency_us"], report["floor_us"], report["ratio"]
    out = []
    if lat["n"] < min_answered:
        out.append(f"{lat['n']} latency samples, fewer than {min_answered}")
    if (max_ratio_p50 is not None or max_ratio_p99 is not None) and fl["n"] < min_answered:
        out.append(f"{fl['n']} floor samples, fewer than {min_answered}: no ratio to judge")
    for q, limit in (("p50", max_ratio_p50), ("p99", max_ratio_p99)):
        if limit is not None and (r[q] is None or r[q] > limit):
            got = "not measured" if r[q] is None else f"{r[q]:.2f}x"
            out.append(f"latency {q} {got} the floor, budget {limit:g}x")
    if max_us_p99 is not None and (lat["p99"] is None or lat["p99"] > max_us_p99):
        got = "not measured" if lat["p99"] is None else f"{lat['p99']:.0f} us"
        out.append(f"latency p99 {got}, budget {max_us_p99:g} us")
    return out


def run(args):
    from ..benchmarks.latency import histogram_png, measure

    res = measure(args.trace, bus=args.bus, attach=args.attach, profile=args.profile, vehicle=args.vehicle,
                  rate_hz=args.rate, speed=args.speed, trigger=args.trigger, workdir=args.workdir,
                  input_sync=not args.timer, can_utils=args.can_utils, log=err)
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
    bad = over_budget(report, args.max_ratio_p50, args.max_ratio_p99, args.max_us_p99, args.min_answered)
    report["budget"] = {"max_ratio_p50": args.max_ratio_p50, "max_ratio_p99": args.max_ratio_p99,
                        "max_us_p99": args.max_us_p99, "min_answered": args.min_answered, "violations": bad}
    if args.json:
        write_json(args.json, report)
    for line in bad:
        err(f"over budget: {line}")
    return 1 if bad else 0
