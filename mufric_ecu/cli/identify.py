"""``mufric-ecu identify``: fit the 6-DoF paper's suspension ARX (12) and eta_x, eta_y (10) per corner."""

import json

from .common import err


def add_parser(sub):
    from ..config.vehicle import DEFAULT_VEHICLE

    p = sub.add_parser(
        "identify", help="identify the suspension ARX model and load-transfer weights from a simulated run",
        description="Simulate --fit (the 6-DoF paper: 40 km/h then braking) for --vehicle, run its sensor signals "
                    "through the estimator's step, and fit per corner the second-order ARX suspension model (12) "
                    "with eta_x, eta_y (10) against the truth's normal forces (output error); validate on "
                    "--validate (60 km/h). Prints the validation error and writes the estimator-section YAML "
                    "fragment for the vehicle file (-o) and the full result as JSON (--json).")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, help=f"vehicle configuration (default {DEFAULT_VEHICLE})")
    p.add_argument("--fit", default="sixdof_40kmh_braking", help="scenario to fit on")
    p.add_argument("--validate", default="sixdof_60kmh_braking", help="scenario to validate on")
    p.add_argument("-o", "--output", help="write the YAML fragment (estimator: arx, eta_x, eta_y) here")
    p.add_argument("--json", help="write the full result as JSON")
    p.set_defaults(run=run)


def run(args):
    from ..config.vehicle import load_vehicle
    from ..offline.identify import identify, yaml_fragment

    r = identify(load_vehicle(args.vehicle), args.fit, args.validate)
    for w, c in r["corners"].items():
        err(f"{w}: f_n {c['fn_hz']:.2f} Hz, zeta {c['zeta']:.2f}, gain {c['gain']:.2f}, eta_x {c['eta_x']:+.2f}, "
            f"eta_y {c['eta_y']:+.2f}; validation RMS {c['validation_rms']:.3f} m/s^2 "
            f"({100 * c['validation_rms_rel']:.0f} % of the output's spread), max {c['validation_inf']:.2f}")
    frag = yaml_fragment(r)
    if args.output:
        with open(args.output, "w") as fh:
            fh.write("estimator:\n" + frag)
    else:
        print("estimator:\n" + frag, end="")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(r, fh, indent=1)
    return 0
