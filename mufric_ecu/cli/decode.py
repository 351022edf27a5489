"""``mufric-ecu decode``: a candump trace through a signal profile (or the output DBC) to CSV."""

from ..canio.candump import read_candump
from ..offline.decode import decode_inputs, decode_outputs, health_lines, write_csv
from .common import add_profile_args, err, output_stream, profile_from_args


def add_parser(sub):
    p = sub.add_parser(
        "decode", help="decode a candump trace to CSV (one row per frame)",
        description="Decode a candump -L trace through a signal profile into a wide CSV: columns t (trace "
                    "timestamp, s), id (0x + hex), then one column per logical input of the profile, in SI units "
                    "except steer_wheel_deg/steer_wheel_rate_degps; filled where the frame carries the signal. "
                    "With --outputs, decode the product's own output frames instead (columns named as the DBC "
                    "output signals, statuses as numeric codes). Frames failing length, E2E CRC or counter checks "
                    "are left out and counted on stderr.")
    p.add_argument("trace", help="candump -L file (.gz allowed)")
    add_profile_args(p)
    p.add_argument("--outputs", action="store_true", help="decode the product's output frames (dbc/mufric.dbc)")
    p.add_argument("--vss", action="store_true",
                   help="with --outputs: JSON lines of COVESA VSS paths and values (vss/mufric.vspec), one per "
                        "friction frame, instead of CSV - what a VSS data broker feeder consumes")
    p.add_argument("-o", "--output", default="-", help="CSV file to write ('-' for stdout, the default)")
    p.add_argument("--strict", action="store_true", help="fail on the first malformed trace line")
    p.set_defaults(run=run)


def run(args):
    if args.vss and not args.outputs:
        err("mufric-ecu decode: error: --vss maps the product's output frames: give --outputs too")
        return 2
    trace = read_candump(args.trace, strict=args.strict)
    table = decode_outputs(trace) if args.outputs else decode_inputs(trace, profile_from_args(args))
    with output_stream(args.output) as fh:
        if args.vss:
            from ..offline.vss import write_jsonl

            write_jsonl(table, fh)
        else:
            write_csv(table, fh)
    err(f"{args.trace}: {trace.summary()}")
    for line in trace.errors[:5]:
        err(f"  skipped {line}")
    for line in health_lines(table):
        err(f"  {line}")
    return 0
