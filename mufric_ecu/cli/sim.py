"""``mufric-ecu sim``: run a scenario of the simulator, write a candump trace and its truth file."""

import sys
from pathlib import Path

from ..config.profile import load_profile
from ..config.vehicle import load_vehicle
from .common import err


def add_parser(sub):
    from ..sim.scenario import list_scenarios

    p = sub.add_parser(
        "sim", help="simulate a scenario: CAN trace (candump -L) plus ground truth (.truth.npz)",
        description="Run SCENARIO (a shipped name or a YAML path; see mufric_ecu/sim/scenario.py for the format) "
                    "on the full-vehicle simulator and write the CAN traffic the service would read, encoded "
                    "with the profile's DBC through the project's codec, as a candump -L log (.gz compresses), "
                    "and OUT.truth.npz beside it (format: mufric_ecu/sim/truth.py). A scenario with a grid "
                    "writes one trace per combination into the directory given by -o.",
        epilog=f"shipped scenarios: {', '.join(list_scenarios())}")
    p.add_argument("scenario", nargs="?", help="scenario name or YAML file")
    p.add_argument("-o", "--output", help="trace file (.log or .log.gz); for a grid scenario: a directory")
    p.add_argument("--vehicle", help="vehicle configuration (default: the scenario's, else bmw_320i)")
    p.add_argument("--profile", help="signal profile to encode with (default: the scenario's, else native)")
    p.add_argument("--seed", type=int, help="override the scenario's seed (sensor noise, frame jitter)")
    p.add_argument("--channel", default="vcan0", help="channel name written into the trace (default: vcan0)")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    p.set_defaults(run=run)


def _bar(label):
    def progress(frac):
        if sys.stderr.isatty():
            print(f"\r  {label} [{'#' * int(frac * 30):<30}] {100 * frac:5.1f} %", end="", file=sys.stderr,
                  flush=True)
    return progress


def run(args):
    from dataclasses import replace

    from ..sim.run import run_scenario, summary_line
    from ..sim.scenario import list_scenarios, load_scenarios

    if args.list:
        from ..sim.scenario import resolve_scenario

        for name in list_scenarios():
            scs = load_scenarios(resolve_scenario(name))
            extra = f" ({len(scs)} runs)" if len(scs) > 1 else ""
            print(f"{name:24s} {scs[0].description or ''}{extra}")
        return 0
    if not args.scenario or not args.output:
        err("mufric-ecu sim: error: give SCENARIO and -o OUTPUT (or --list)")
        return 2
    runs = load_scenarios(args.scenario)
    vehicle = load_vehicle(args.vehicle or runs[0].vehicle)
    profile = load_profile(args.profile or runs[0].profile, vehicle)
    if args.seed is not None:
        runs = [replace(sc, seed=args.seed + i) for i, sc in enumerate(runs)]
    out = Path(args.output)
    if len(runs) > 1:
        out.mkdir(parents=True, exist_ok=True)
        total = len(runs)
        for i, sc in enumerate(runs):
            info = run_scenario(sc, out / f"{sc.name}.log.gz", vehicle, profile, args.channel)
            _bar(f"{total} runs")((i + 1) / total)
        if sys.stderr.isatty():
            print(file=sys.stderr)
        err(f"{out}: {total} traces with truth files ({runs[0].name} .. {runs[-1].name})")
        return 0
    info = run_scenario(runs[0], out, vehicle, profile, args.channel, progress=_bar("encode"))
    if sys.stderr.isatty():
        print(file=sys.stderr)
    err(summary_line(info))
    err(f"truth: {info['truth']}")
    return 0
