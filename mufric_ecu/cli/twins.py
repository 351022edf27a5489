"""``mufric-ecu twins``: a steady turn beside a twin plant with other slip angles or friction (offline/twins.py)."""

import json

from .common import err


def add_parser(sub):
    p = sub.add_parser(
        "twins", help="a steady turn and a twin plant with other slip angles: what tells them apart",
        description="Simulate randomised suite run SEED (project plant; its last 2 s must be a steady turn, e.g. "
                    "a steady_cornering seed: seed %% 8 == 2) and a twin plant whose cornering and slip "
                    "stiffness per axle are scaled so that, at that turn, each axle gives the same forces at slip "
                    "angles --slip-shift-deg larger (and the same slip ratios), on a road --friction-ratio times "
                    "as grippy. Prints how far apart "
                    "the two runs' inputs are (in units of their sensor noise), the a_x difference against "
                    "-delta(v_y r) (at a steady speed the accelerometer reads -v_y r: the one first-order channel "
                    "of the side-slip in a steady turn), their true slip angles, friction and utilisation, and the "
                    "estimator's outputs on both (docs/generalisation.md).")
    p.add_argument("seed", type=int, help="randomised suite seed (project plant)")
    p.add_argument("--slip-shift-deg", type=float, default=1.0,
                   help="the twin's slip angles are this much larger on both axles (default 1.0)")
    p.add_argument("--friction-ratio", type=float, default=1.0,
                   help="the twin's road friction over the run's (default 1.0: the same road)")
    p.add_argument("--no-estimator", action="store_true", help="compare the plants only (faster)")
    p.add_argument("--json", help="write the comparison as JSON here")
    p.add_argument("--plot", metavar="PNG", help="plot both runs over time, the steady window shaded (matplotlib)")
    p.set_defaults(run=run)


def run(args):
    from ..offline.twins import compare, plot

    if args.friction_ratio <= 0.0:
        err("--friction-ratio must be positive")
        return 2
    r = compare(args.seed, args.slip_shift_deg, args.friction_ratio, estimate=not args.no_estimator,
                series=bool(args.plot))
    if args.plot:
        plot(r, args.plot)
    r.pop("_series", None)
    w0, w1 = r["window_s"]
    print(f"seed {r['seed']} ({r['kind']}), steady window {w0:.2f}-{w1:.2f} s; twin: slip angles "
          f"{r['eps_deg']:+.2f} deg, road x {r['friction_ratio']:.2f}")
    for name, (f0, f1) in r["stiffness_factor"].items():
        print(f"  {name} factor {f0:.3f} -> {f1:.3f}")
    print("  the twin's peak-slip factors: " + ", ".join(
        f"{d} {axle} {v:.2f}" for axle, f in r["peak_slip_factor"].items() for d, v in f.items()))
    print(f"  twin inside the suite's drawn ranges: {'yes' if r['in_drawn_range'] else 'no'}")
    print("  inputs on the bus over the window, twin - plant: largest difference / sensor noise sigma, and the mean "
          "difference (IMU: / the sensor's bias sigma; the others: relative):")
    print("    " + ", ".join(f"{k} {v['max_over_sigma']:.2f}" for k, v in r["inputs"].items()
                             if v["max_over_sigma"] is not None))
    print("    " + ", ".join(f"{k} {v['mean_diff'] / v['bias_sigma']:+.2f}" if v["bias_sigma"] else
                             f"{k} {100 * v['mean_rel']:+.3f} %" for k, v in r["inputs"].items()))
    c = r["coriolis"]
    print(f"  a_x twin - plant {c['a_x_diff_mps2']:+.3f} m/s^2, -delta(v_y r) {c['minus_d_vy_r_mps2']:+.3f}, "
          f"delta(v_x') {c['d_vx_dot_mps2']:+.4f}")
    print("  wheel  true slip angle (deg)  true peak mu_x (scored) / mu_y   utilisation   "
          + ("estimated slip angle (deg)  estimated mu" if "estimator" in r else ""))
    for w, t in r["truth"].items():
        line = (f"  {w}     {t['alpha_deg'][0]:+6.2f} / {t['alpha_deg'][1]:+6.2f}      "
                f"{t['mu_peak_x'][0]:.3f} / {t['mu_peak_x'][1]:.3f}, {t['mu_peak_y'][0]:.3f} / "
                f"{t['mu_peak_y'][1]:.3f}   {t['utilisation'][0]:.2f} / {t['utilisation'][1]:.2f}")
        if "estimator" in r:
            e = r["estimator"][w]
            mu = " / ".join("-" if m is None else f"{m:.3f}" for m in e["mu_mean"])
            line += f"     {e['alpha_deg'][0]:+6.2f} / {e['alpha_deg'][1]:+6.2f}          {mu}"
        print(line)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(r, fh, indent=1)
    if args.plot:
        err(f"plot: {args.plot}")
    return 0
