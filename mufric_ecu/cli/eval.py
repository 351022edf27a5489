"""``mufric-ecu eval``: score the estimator against simulated ground truth, with plots."""

import sys
from pathlib import Path
from typing import Any

from .common import err, write_json

ABLATION_NAMES = ("no-load-transfer", "no-torque-share")  # offline/evaluate.py ABLATIONS (not imported here: numba)
SUITE_NAMES = ("randomized", "commonroad")  # offline/suite.py SUITE_PLANTS


def add_parser(sub):
    p = sub.add_parser(
        "eval", help="score the estimator against simulated ground truth (report, summary, plots)",
        description="Run the service's cycle offline over TRACE (the daemon's decode -> step -> encode on a "
                    "simulated clock), decode its output frames and compare them with the truth file (default: "
                    "the trace's .truth.npz): per wheel and road level, over VALID samples, RMSE, 95th "
                    "percentile error, error after settling, step settling time, share VALID, bound coverage "
                    "and width, false-low and false-high events, and the 6-DoF paper's tire-force error over "
                    "braking. Writes DIR/report.json, DIR/summary.md and PNG plots. With --fixtures: every "
                    "committed verification fixture against fixtures/targets.yaml, one sub-directory each. With "
                    "--suite: the randomised generalisation suite (plants, tires and scenarios drawn from their "
                    "seeds; the split's seeds and the targets in fixtures/targets.yaml under 'suites'), fanned out "
                    "over local processes or a Dask cluster, pooled into DIR/report.json (targets: name, value, "
                    "target, pass), DIR/summary.md and DIR/by_kind.png. Exit status 1 when a target is missed.")
    p.add_argument("trace", nargs="?", help="simulated candump trace")
    p.add_argument("--truth", help="truth file (default: next to the trace)")
    p.add_argument("--fixtures", action="store_true", help="evaluate every committed verification fixture")
    p.add_argument("--suite", choices=SUITE_NAMES, help="randomized: the project's plant with drawn cars and "
                   "tires; commonroad: CommonRoad's multi-body model with drawn tires")
    p.add_argument("--split", choices=("test", "calibration", "subset"), default="test",
                   help="which seeds of the suite (default test: the gate, never tuned on; calibration: the seeds "
                        "tunables may be fitted on; subset: the test suite's share)")
    p.add_argument("--seeds", metavar="FIRST:LAST", help="these seeds instead of the split's (inclusive)")
    p.add_argument("--jobs", type=int, default=0, metavar="N",
                   help="local worker processes for --suite (default: one per core; 1: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the suite's runs on a Dask distributed cluster (e.g. tcp://10.0.0.5:8786; needs the "
                        "[dask] extra and mufric-ecu installed on the workers)")
    p.add_argument("--keep-traces", action="store_true", help="--suite: keep each run's trace and truth in DIR/traces")
    p.add_argument("--profile", default="native", help="signal profile of the trace (default native)")
    p.add_argument("--vehicle", default="bmw_320i", help="vehicle configuration (default bmw_320i)")
    p.add_argument("--ablation", choices=ABLATION_NAMES, help="switch a model part off to see its share: "
                   "no-load-transfer (the 6-DoF paper's (8)-(10), (13)), no-torque-share (each wheel's own force "
                   "from its torque input; without it the corners share the body's force by load)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override an estimator tunable of the vehicle file for this run (repeatable; calibration: "
                        "compare the totals line of runs side by side)")
    p.add_argument("--tire", choices=["auto", "on", "off"], default="auto",
                   help="the in-tire source: auto = where the truth says the run had the modules (default)")
    p.add_argument("--stiffness-oracle", action="store_true",
                   help="--suite, evaluation only: give the estimator each drawn plant's own small-slip slip and "
                        "cornering stiffness per axle (the drawn tires' p_kx1, |p_ky1| as c_kappa, c_alpha and the "
                        "rear's over them, the rear axle's as c_alpha_rear_n_per_rad; on the run's first road where "
                        "the draw scales by similarity): what perfect tire identification would give")
    p.add_argument("--report", required=True, metavar="DIR", help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(run=run)


def run(args):
    from ..config.profile import load_profile
    from ..config.vehicle import load_vehicle
    from ..offline.evaluate import (
        ABLATIONS,
        check_targets,
        compare_known,
        evaluate,
        load_known_misses,
        load_targets,
        write_report,
    )
    from ..resources import data_dir
    from ..sim.fixtures import ALL_FIXTURES, fixture_trace

    vehicle = load_vehicle(args.vehicle)
    profile = load_profile(args.profile, vehicle)
    targets = load_targets(data_dir("fixtures") / "targets.yaml")
    known = load_known_misses(data_dir("fixtures") / "known_misses.yaml")
    over: dict[str, float] | None  # None: no overrides
    over = dict(ABLATIONS.get(args.ablation) or {}) if args.ablation else {}
    try:
        over.update(parse_overrides(args.set))
    except ValueError as e:
        err(f"mufric-ecu eval: error: {e}")
        return 2
    over = over or None
    if args.suite:
        if args.trace or args.fixtures:
            err("mufric-ecu eval: error: --suite takes no TRACE or --fixtures")
            return 2
        return run_suite_cli(args, over)
    if args.fixtures:
        jobs = [(n, fixture_trace(n), None) for n in ALL_FIXTURES]
    elif args.trace:
        jobs = [(Path(args.trace).name.split(".")[0], Path(args.trace), args.truth)]
    else:
        err("mufric-ecu eval: error: give TRACE or --fixtures")
        return 2
    failed = 0
    index: dict[str, dict[str, Any]] = {}
    totals: dict[str, Any] = {"false_high_events": 0, "false_low_events": 0, "coverage": [], "n_valid": 0,
                              "n_covered": 0.0}
    for i, (name, trace, truth) in enumerate(jobs):
        if sys.stderr.isatty():
            print(f"\r  eval [{'#' * int(30 * i / len(jobs)):<30}] {name:<28}", end="", file=sys.stderr, flush=True)
        rep = evaluate(trace, profile, vehicle, truth=truth, overrides=over, tire=args.tire)
        rep["targets"] = check_targets(rep, targets) if not over else []
        bad = [t for t in rep["targets"] if not t["pass"]]
        failed += bool(bad)
        out = Path(args.report) / name if len(jobs) > 1 else Path(args.report)
        write_report(rep, out, plots=not args.no_plots)
        new, _, worse = compare_known(rep["targets"], known.get(name, {}), rep)
        new = new + [f"{w} (known miss, worse)" for w in worse]
        index[name] = {"report": str(out / "report.json"), "targets": len(rep["targets"]), "missed": len(bad),
                       "new_misses": new}
        for m in rep["wheels"].values():
            totals["false_high_events"] += m["false_high_events"]
            totals["false_low_events"] += m["false_low_events"]
            if m["coverage"] is not None:
                totals["coverage"].append(m["coverage"])
                totals["n_valid"] += m["n_valid"]  # pooled: every VALID wheel sample of every trace counts once
                totals["n_covered"] += m["coverage"] * m["n_valid"]
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for name, v in index.items():
        known_n = v["missed"] - len(v["new_misses"])
        err(f"{name}: {v['targets'] - v['missed']}/{v['targets']} targets met"
            + (f", {known_n} known miss{'es' if known_n > 1 else ''}" if known_n else "")
            + "".join(f", NEW MISS {m}" for m in v["new_misses"]) + f" ({v['report']})")
    cov = totals["coverage"]
    totals["mean_coverage"] = sum(cov) / len(cov) if cov else None
    totals["pooled_coverage"] = totals["n_covered"] / totals["n_valid"] if totals["n_valid"] else None
    del totals["coverage"], totals["n_covered"]
    mc = f"{totals['mean_coverage']:.3f}" if cov else "n/a"
    pc = (f", truth inside the bounds on {100 * totals['pooled_coverage']:.2f} % of {totals['n_valid']} VALID wheel "
          f"samples" if totals["n_valid"] else "")
    err(f"total over {len(jobs)} trace(s), all wheels: {totals['false_high_events']} false-high and "
        f"{totals['false_low_events']} false-low events, mean coverage {mc}{pc}"
        + (f" (overrides {over})" if over else ""))
    if len(jobs) > 1:
        write_json(str(Path(args.report) / "index.json"), {"traces": index, "totals": totals, "overrides": over or {}})
    return 1 if failed else 0


def parse_overrides(items) -> dict:
    """``KEY=VALUE`` strings -> estimator overrides, checked against the tunables' table and ranges."""
    from ..estimation.tunables import DRIVEN_AXLES, SCALARS

    out = {}
    for it in items:
        key, sep, val = it.partition("=")
        if sep and key == "driven_axle":
            if val not in DRIVEN_AXLES:
                raise ValueError(f"--set {it!r}: driven_axle must be one of {', '.join(DRIVEN_AXLES)}")
            out[key] = float(DRIVEN_AXLES[val])
            continue
        if not sep or key not in SCALARS:
            raise ValueError(f"--set {it!r}: expected KEY=VALUE with KEY one of "
                             f"{', '.join(sorted(SCALARS))} or driven_axle")
        try:
            v = float(val)
        except ValueError:
            raise ValueError(f"--set {it!r}: {val!r} is not a number") from None
        lo, hi = SCALARS[key][1], SCALARS[key][2]
        if not lo <= v <= hi:
            raise ValueError(f"--set {it!r}: {key} must be in [{lo}, {hi}]")
        out[key] = v
    return out


def _parse_seeds(text: str) -> list[int]:
    a, sep, b = text.partition(":")
    try:
        lo, hi = int(a), int(b if sep else a)
    except ValueError:
        raise ValueError(f"--seeds {text!r}: expected FIRST:LAST (integers)") from None
    if lo < 0 or hi < lo:
        raise ValueError(f"--seeds {text!r}: need 0 <= FIRST <= LAST")
    return list(range(lo, hi + 1))


def run_suite_cli(args, overrides) -> int:
    from ..errors import ConfigError
    from ..offline.suite import STIFFNESS_ORACLE, load_suites, run_suite, suite_report, write_suite_report
    from ..resources import data_dir

    try:
        spec = load_suites(data_dir("fixtures") / "targets.yaml")[args.suite]
        seeds = _parse_seeds(args.seeds) if args.seeds else spec.seeds(args.split)
    except (ValueError, ConfigError) as e:
        err(f"mufric-ecu eval: error: {e}")
        return 2
    split = f"seeds {seeds[0]}-{seeds[-1]}" if args.seeds else args.split
    trace_dir = None
    if args.keep_traces:
        trace_dir = Path(args.report) / "traces"
        trace_dir.mkdir(parents=True, exist_ok=True)
    where = f"Dask cluster {args.scheduler}" if args.scheduler else f"{args.jobs or 'one per core'} local worker(s)"
    err(f"suite {spec.name} ({spec.plant} plant), {split}: {len(seeds)} runs on {where}"
        + (f", overrides {overrides}" if overrides else ""))
    if overrides and args.split == "test" and not args.seeds:
        err("  note: tunables are calibrated on --split calibration; the test split is the report, not the tuning set")
    tty = sys.stderr.isatty()

    def progress(done: int, total: int, elapsed: float):
        rate = done / max(elapsed, 1e-9)
        left = (total - done) / rate if rate > 0 else float("inf")
        line = f"  runs {done}/{total}, {rate:.2f} runs/s, {left:.0f} s left"
        if tty:
            print(f"\r{line:<60}", end="" if done < total else "\n", file=sys.stderr, flush=True)
        elif done == total or done % max(total // 10, 1) == 0:
            err(line)

    if args.stiffness_oracle:
        overrides = dict(overrides or {}) | {STIFFNESS_ORACLE: 1.0}
    try:
        runs = run_suite(spec.plant, seeds, args.vehicle, jobs=args.jobs or None, scheduler=args.scheduler,
                         trace_dir=str(trace_dir) if trace_dir else None, progress=progress, overrides=overrides)
    except ConfigError as e:
        err(f"mufric-ecu eval: error: {e}")
        return 2
    report = suite_report(spec, split, seeds, runs, overrides)
    out = write_suite_report(report, args.report, plots=not args.no_plots)
    for t in report["targets"]:
        v = t["value_text"] or ("-" if t["value"] is None else f"{t['value']:.4g}")
        err(f"  {'pass' if t['pass'] else 'MISS'}  {t['name']} = {v} (target {t['target']})")
    p = report["pooled"]
    err(f"  of the false lows, {p['false_low_events_at_rise']} begin within 20 ms of a friction rise that the "
        f"bounds right before it covered (road row: {p['road_false_low_events_at_rise']}); false highs inside the "
        f"20 ms after a friction step, not counted: {p['false_high_events_in_step_window']}; the counted false "
        f"highs last {p['false_high_s']:.3f} wheel-seconds in all")
    for r in report["runs"]:
        if "error" in r:
            err(f"  run {r['seed']} failed: {r['error']}")
    missed = sum(not t["pass"] for t in report["targets"])
    err(f"{len(report['targets']) - missed}/{len(report['targets'])} targets met ({out / 'report.json'})")
    return 1 if missed else 0
