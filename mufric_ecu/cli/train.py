"""``mufric-ecu train``: train Song's network on simulated data and write the model file."""

import sys

from .common import err


def add_parser(sub):
    from ..config.vehicle import DEFAULT_VEHICLE

    p = sub.add_parser(
        "train", help="train Song's BP network (12-10-10-1, Levenberg-Marquardt) on simulated data",
        description="Simulate Song's Table 2 grid (or --scenario) for --vehicle, run every run's sensor signals "
                    "through the estimator's own step to get the network's 12 inputs, split 70/15/15 by run, "
                    "train with Levenberg-Marquardt and early stopping on the validation split, report R and "
                    "MSE per split, and write the model file the estimator loads (weights, normalisation, input "
                    "order, vehicle, simulator version, data hash). Deterministic for a seed.")
    p.add_argument("-o", "--output", required=True, help="model file to write (JSON)")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, help=f"vehicle configuration (default {DEFAULT_VEHICLE})")
    p.add_argument("--scenario", default="song_t2_grid", help="grid scenario to train on (default song_t2_grid)")
    p.add_argument("--seed", type=int, default=0, help="split and initial weights (default 0)")
    p.add_argument("--stride", type=int, default=20, help="take every Nth 1 ms sample of each run (default 20)")
    p.add_argument("--plants", choices=("project", "randomized"), default="project",
                   help="project: every run on the vehicle's own plant (default); randomized: each run on its own "
                        "drawn car and tires (the randomised suite's ranges, docs/generalisation.md), so that the "
                        "network does not learn one tire; the split by run is then by plant. Fix --seed before "
                        "looking at the test figures: a seed picked by its test score is tuned on the test set")
    p.add_argument("--all-samples", action="store_true",
                   help="train on every sample, not only where the estimator is excited (where the fusion uses "
                        "the network at all); for comparison: cruising samples carry no friction information")
    p.set_defaults(run=run)


def run(args):
    from ..config.vehicle import load_vehicle
    from ..offline.train import train

    vehicle = load_vehicle(args.vehicle)

    def progress(frac):
        if sys.stderr.isatty():
            print(f"\r  simulate + features [{'#' * int(frac * 30):<30}] {100 * frac:5.1f} %", end="",
                  file=sys.stderr, flush=True)

    r = train(vehicle, args.output, seed=args.seed, stride=args.stride, scenario=args.scenario, log=err,
              progress=progress, excited_only=not args.all_samples, plants=args.plants)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for k, s in r["stats"].items():
        err(f"{k:<10} R {s['R']:.4f}  MSE {s['MSE']:.5f}  ({s['samples']} samples, {s['runs']} runs)")
    err(f"{r['epochs']} epochs (best {r['best_epoch']}), {r['train_s']:.0f} s training; wrote {r['model']}")
    return 0
