"""``mufric-ecu encode``: a CSV of logical signals to a candump trace through the codec."""

from ..offline.encode import encode_csv
from .common import add_profile_args, err, profile_from_args


def add_parser(sub):
    p = sub.add_parser(
        "encode", help="encode a CSV of logical signals into a candump trace",
        description="The inverse of 'decode': a CSV with columns t, id and logical inputs becomes a candump -L "
                    "trace through the profile's DBC, with alive counters and E2E CRCs filled in. A row with an "
                    "empty id feeds every message whose signals it fills; empty cells keep the last value.")
    p.add_argument("csv", help="input CSV (header: t,id,<logical inputs>...)")
    add_profile_args(p)
    p.add_argument("-o", "--output", required=True, help="candump -L file to write (.gz allowed)")
    p.add_argument("--channel", default="can0", help="channel name written in the trace (default: can0)")
    p.set_defaults(run=run)


def run(args):
    n = encode_csv(args.csv, profile_from_args(args), args.output, args.channel)
    err(f"{args.output}: {n} frames written")
    return 0
