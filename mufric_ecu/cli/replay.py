"""``mufric-ecu replay``: a trace onto a bus on its original timing, or through the service offline."""

import sys

from ..canio.candump import read_candump
from ..canio.player import play
from ..config.rates import RATES
from ..runtime.cycle import Cycle
from ..runtime.offline import replay_offline
from .common import add_profile_args, err, load_configured, profile_from_args


def add_parser(sub):
    p = sub.add_parser(
        "replay", help="play a candump trace onto a bus, or run it through the service offline",
        description="Without --offline: play TRACE onto --bus on its original timing (absolute schedule). With "
                    "--offline: run the service's cycle over TRACE on a simulated clock as fast as possible and "
                    "write the input and output frames to a candump log (-o). Offline and live runs share the "
                    "cycle code.")
    p.add_argument("trace", help="candump -L file (.gz allowed); malformed lines are skipped and counted")
    p.add_argument("--bus", help="INTERFACE:CHANNEL to play onto (live mode)")
    p.add_argument("--loop", type=int, default=1, help="play the trace this many times (live mode)")
    p.add_argument("--offline", action="store_true", help="run the service cycle offline instead of playing")
    p.add_argument("-o", "--output", help="candump log of input and output frames (offline mode)")
    p.add_argument("--config", help="service configuration YAML (offline mode: profile, vehicle, rates)")
    add_profile_args(p)
    p.add_argument("--rate", type=int, default=RATES.cycle_hz, help="cycle rate of the offline service, Hz")
    p.set_defaults(run=run)


def run(args):
    trace = read_candump(args.trace)
    if trace.skipped or trace.time_backwards:
        err(f"{args.trace}: {trace.summary()}")
    if not args.offline:
        if not args.bus:
            err("mufric-ecu replay: error: give --bus INTERFACE:CHANNEL, or --offline")
            return 2
        r = play(trace, args.bus, loop=args.loop)
        err(f"{args.trace}: {r['sent']} frames sent, {r['dropped']} dropped, latest {r['late_max_us']:.0f} us late")
        return 0
    rates = {}
    if args.config:
        # the service's own cycle: its rate, step mode, in-tire source and output rates, as the daemon runs it
        from ..estimation.tiresource import TireSourceConfig

        cfg, vehicle, profile = load_configured(args.config)
        cycle = Cycle(profile, vehicle, cfg.cycle_hz, step_on=cfg.step_on,
                      tire=TireSourceConfig() if cfg.tire_sensor else None)
        rates = {"output_divisor": cfg.output_divisor, "health_hz": cfg.health_hz}
    else:
        profile = profile_from_args(args)
        from ..config.vehicle import load_vehicle

        vehicle = load_vehicle(args.vehicle)
        cycle = Cycle(profile, vehicle, args.rate)

    def progress(frac):
        if sys.stderr.isatty():
            bar = "#" * int(frac * 30)
            print(f"\r  replay [{bar:<30}] {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

    res = replay_offline(trace, cycle, args.output, progress=progress, **rates)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    err(f"{args.trace}: {res.cycles} cycles, {res.frames_in} frames in, {res.frames_out} out, "
        f"{res.trace_s / max(res.wall_s, 1e-9):.0f}x real time")
    return 0
