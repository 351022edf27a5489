"""``mufric-ecu demo``: the main job on an embedded default.

Until the runtime service exists this runs the most complete path there is: a
bundled real Ford Fusion log decoded through its signal profile and shown as a
per-signal table (frames, rate, range).
"""

import numpy as np

from ..canio.candump import read_candump
from ..config.inputs import INPUT_INDEX, INPUTS
from ..resources import data_dir
from ..tools.decode import decode_inputs, health_lines
from .common import add_profile_args, profile_from_args

DEMO_TRACE = "real/ford_fusion_2017_50kmh.candump.gz"
DEMO_PROFILE = "ford_fusion_2017"


def add_parser(sub):
    p = sub.add_parser("demo", help="decode a bundled real trace and print a signal table",
                       description="Decode a bundled real trace (2017 Ford Fusion, 50 km/h, MIT licence) through "
                                   "its signal profile and print one line per logical signal.")
    p.add_argument("--trace", help=f"candump trace (default: bundled {DEMO_TRACE})")
    add_profile_args(p)
    p.set_defaults(profile=DEMO_PROFILE, vehicle="bmw_320i", run=run)


def run(args):
    path = args.trace or str(data_dir("fixtures") / DEMO_TRACE)
    trace = read_candump(path)
    profile = profile_from_args(args)
    table = decode_inputs(trace, profile)
    dur = (trace.frames.t_ns[trace.n - 1] - trace.frames.t_ns[0]) / 1e9 if trace.n > 1 else 0.0
    print(f"{path}\n{trace.summary()}, {dur:.1f} s, profile {profile.name}")
    print(f"{'signal':<24}{'unit':<7}{'frames':>7}{'rate Hz':>9}{'min':>11}{'mean':>11}{'max':>11}")
    for name, col in zip(table.columns, table.values.T):
        ok = ~np.isnan(col)
        vals = col[ok]
        unit = INPUTS[INPUT_INDEX[name]].unit
        rate = (ok.sum() - 1) / dur if dur > 0 and ok.sum() > 1 else 0.0
        if vals.size:
            print(f"{name:<24}{unit:<7}{vals.size:>7}{rate:>9.1f}{vals.min():>11.4f}{vals.mean():>11.4f}"
                  f"{vals.max():>11.4f}")
        else:
            print(f"{name:<24}{unit:<7}{0:>7}{'':>9}{'no value':>11}")
    absent = [i.name for i, m in zip(INPUTS, profile.inputs) if m is None]
    print(f"absent in this profile: {', '.join(absent) or 'none'}")
    for line in health_lines(table):
        print(line)
    return 0
