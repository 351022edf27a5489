"""The randomised evaluation suites: seeded runs on drawn plants, fanned out, pooled and scored against the
generalisation targets (``mufric-ecu eval --suite randomized|commonroad``).

A run (``run_seed``) rebuilds its plant and scenario from its seed (sim/randomize.py), simulates it on the suite's
plant (the project's, or CommonRoad's multi-body model), encodes it with the scenario's profile, runs the service's
cycle offline over the trace with the vehicle file's *nominal* values (``evaluate``) and reduces the outputs
to counts and histograms, which pool over runs without shipping samples between processes. The seed ranges
(the calibration split the tunables may be fitted on, the test split that is reported, the test suite's subset)
and the targets are in ``fixtures/targets.yaml`` under ``suites``.

Pooled metrics (every wheel of every run of the split; "excited": utilised friction >= 70 % of the tire's
peak, the first 0.5 s of each excited interval left out):

- ``excited_valid_share``: VALID share of the excited samples;
- ``valid_p95_abs_err``, ``valid_coverage``, ``valid_mean_bound_width``: over VALID samples, against the tire's
  peak friction (the truth's mu_peak_x);
- ``false_high_events``: runs of VALID or DEGRADED samples whose estimate or lower bound is above the truth
  + 0.1, beyond the first 20 ms after a truth step (those inside: ``false_high_events_in_step_window``;
  ``false_high_s``: the seconds of wheel samples in those events, summed over the wheels);
- ``false_low_events``: runs of samples that carry bounds (NOT_OBSERVABLE included) whose upper bound is below
  the truth - 0.1 (of them, ``false_low_events_at_rise`` begin within 20 ms of a truth step up whose old value
  the bounds right before it covered: no output before a rise can know of it, so a bound narrower than the rise
  meets one; ``road_false_low_events_at_rise`` the road row's);
- ``slip_angle_p95_abs_err_deg``: the estimator's per-wheel slip angle against the plant's where |a_y| >= 2 m/s^2;
- ``cruise_not_observable_share``: NOT_OBSERVABLE share over the cruise runs;
- ``step_settling_max_s``: over friction steps after which the wheel is excited (at least half of the 0.3 s
  after it), the time to the first VALID sample within 0.1 of the new friction after which none leaves it
  (a step that never settles counts as infinite);
- ``runs_failed``: runs that raised (the message is in the report);
- reported besides: ``false_high_events_bounded`` (the lower bound above the truth + 0.1 on any output with
  bounds, NOT_OBSERVABLE included), ``road_false_high_events`` and ``road_false_low_events`` (the road row, as
  the wheels'), ``steps_excited`` (how many steps the settling target saw: none is no pass).
"""

import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config.yamlio import LineDict, load_yaml
from ..constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from ..errors import ConfigError
from ..estimation.tunables import DRIVEN_AXLES
from .evaluate import EXCITED_UTIL, MARGIN, TARGET_TOL, _events

SUITE_PLANTS = {"randomized": "project", "commonroad": "commonroad"}
SPLITS = ("test", "calibration", "subset")
ONSET_S = 0.5  # excited time counts after the first 0.5 s of each excited interval ...
GAP_S = 0.1  # ... an interval going on through dips of at most this (ABS cycles at 5-10 Hz)
STEP_WINDOW_S = 0.02  # false-high events this soon after a truth step are counted apart
SETTLE_WINDOW_S = 0.3
ERR_BIN, ERR_BINS = 0.001, 2000  # |error| histogram: 0-2 in 0.001
ALPHA_BIN_DEG, ALPHA_BINS = 0.005, 6000  # slip-angle |error| histogram: 0-30 deg in 0.005


@dataclass(frozen=True)
class SuiteSpec:
    name: str
    plant: str
    splits: dict  # split -> (first seed, last seed), inclusive
    targets: tuple  # ({metric, min|max}, ...)

    def seeds(self, split: str) -> list[int]:
        if split not in self.splits:
            raise ConfigError(f"suite {self.name!r} has no {split!r} split (it has {', '.join(self.splits)})")
        lo, hi = self.splits[split]
        return list(range(lo, hi + 1))


def load_suites(path) -> dict[str, SuiteSpec]:
    """The ``suites`` section of fixtures/targets.yaml: per suite its plant and seed ranges, and the targets."""
    d = load_yaml(Path(path))
    sec = d.get("suites")
    if not isinstance(sec, LineDict):
        raise ConfigError(f"{d.where()}: no 'suites' section")
    targets = sec.get("targets")
    if not isinstance(targets, list) or not targets or not all(
            isinstance(t, dict) and "metric" in t and {"min", "max"} & set(t) for t in targets):
        raise ConfigError(f"{sec.where('targets')}: suites.targets must be a list of {{metric, min|max}}")
    out = {}
    for name, s in sec.items():
        if name == "targets":
            continue
        if name not in SUITE_PLANTS or not isinstance(s, LineDict):
            raise ConfigError(f"{sec.where(name)}: unknown suite {name!r} (known: {', '.join(SUITE_PLANTS)})")
        splits = {}
        for split in SPLITS:
            r = s.get(split)
            if r is None:
                continue
            if not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, int) and x >= 0 for x in r)
                    and r[0] <= r[1]):
                raise ConfigError(f"{s.where(split)}: {name}.{split} must be [first seed, last seed]")
            splits[split] = (r[0], r[1])
        if "test" not in splits:
            raise ConfigError(f"{s.where()}: suite {name!r} needs a test split")
        if "subset" in splits and not (splits["test"][0] <= splits["subset"][0] and
                                       splits["subset"][1] <= splits["test"][1]):
            raise ConfigError(f"{s.where('subset')}: {name}: the subset must lie inside the test seeds")
        if "calibration" in splits:  # tune on one set, report on another: the ranges must not meet
            (a, b), (c, e) = splits["calibration"], splits["test"]
            if a <= e and c <= b:
                raise ConfigError(f"{s.where('calibration')}: {name}: the calibration seeds overlap the test seeds")
        out[name] = SuiteSpec(name, SUITE_PLANTS[name], splits, tuple(targets))
    return out


def _bridged(mask: np.ndarray, n_gap: int) -> np.ndarray:
    """``mask`` with its gaps of at most ``n_gap`` samples between two runs filled."""
    m = np.asarray(mask, bool).copy()
    idx = np.flatnonzero(m)
    if idx.size < 2:
        return m
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if 1 < b - a <= n_gap + 1:
            m[a + 1:b] = True
    return m


def _after_onset(mask: np.ndarray, n_skip: int, n_gap: int = 0) -> np.ndarray:
    """``mask`` without the first ``n_skip`` samples of each of its runs; runs apart by at most ``n_gap`` samples
    are one (an ABS cycle's dip does not start a new excited interval)."""
    m = np.asarray(mask, bool)
    if not m.any():
        return m.copy()
    b = _bridged(m, n_gap) if n_gap > 0 else m
    idx = np.arange(b.size)
    starts = np.flatnonzero(b & ~np.concatenate(([False], b[:-1])))
    run_start = np.maximum.accumulate(np.where(np.isin(idx, starts), idx, 0))
    return m & (idx - run_start >= n_skip)


def _hist(x: np.ndarray, bin_w: float, n_bins: int) -> np.ndarray:
    i = np.minimum((np.asarray(x, float) / bin_w).astype(np.int64), n_bins - 1)
    return np.bincount(i[i >= 0], minlength=n_bins)


def _hist_quantile(h, bin_w: float, q: float) -> float | None:
    h = np.asarray(h, float)
    tot = h.sum()
    if tot <= 0:
        return None
    k = int(np.searchsorted(np.cumsum(h), q * tot))
    return (k + 1) * bin_w  # the bin's upper edge: never below the quantile


def _step_times(truth: np.ndarray, thr: float = MARGIN) -> list[int]:
    return [int(i + 1) for i in np.flatnonzero(np.abs(np.diff(truth)) > thr)]


def _events_at_rise(low: np.ndarray, bnd: np.ndarray, hi: np.ndarray, truth: np.ndarray, steps: list[int],
                    n_win: int) -> int:
    """Runs of ``low`` that begin within ``n_win`` samples of a step up of ``truth`` whose sample before carried
    bounds that covered the old truth (each run once, however many such steps its start follows)."""
    start = low & ~np.r_[False, low[:-1]]
    near = np.zeros(low.size, bool)
    for k in steps:
        if k > 0 and truth[k] > truth[k - 1] and bnd[k - 1] and hi[k - 1] >= truth[k - 1] - 1e-9:
            near[k:k + n_win + 1] = True
    return int(np.count_nonzero(start & near))


def _settling(t, est, status, truth, exc, steps) -> list[dict]:
    """Per step of the truth after which the wheel is excited: the settling time (None: never settled)."""
    out = []
    rate = (t.size - 1) / max(t[-1] - t[0], 1e-9)
    win = int(round(SETTLE_WINDOW_S * rate))
    bounds = steps + [t.size]
    for j, k in enumerate(steps):
        end = bounds[j + 1]
        if k + win > t.size or exc[k:k + win].mean() < 0.5:  # not excited after it (or too near the end)
            continue
        valid = status[k:end] == ST_VALID
        ok = valid & (np.abs(est[k:end] - truth[k:end]) <= MARGIN)
        bad = np.flatnonzero(valid & ~ok)
        last_bad = bad[-1] if bad.size else -1
        cand = np.flatnonzero(ok & (np.arange(end - k) > last_bad))
        out.append({"t_s": float(t[k]), "settling_s": float(t[k + cand[0]] - t[k]) if cand.size else None})
    return out


def run_counts(series: dict, kind: str) -> dict:
    """A run's evaluation series reduced to what pools over runs (counts, sums, histograms)."""
    t = series["t"]
    rate = (t.size - 1) / max(t[-1] - t[0], 1e-9)
    c: dict[str, Any] = {"n_exc": 0, "n_exc_valid": 0, "n_valid": 0, "n_covered": 0, "width_sum": 0.0,
                         "n_bounded": 0, "false_low_events": 0, "false_high_events": 0,
                         "false_high_events_in_step_window": 0, "false_high_events_bounded": 0, "false_high_s": 0.0,
                         "false_low_events_at_rise": 0, "road_false_low_events_at_rise": 0,
                         "road_false_high_events": 0, "road_false_low_events": 0, "n_samples": 0, "n_not_observable": 0,
                         "steps": [], "err_hist": np.zeros(ERR_BINS, np.int64),
                         "alpha_hist": np.zeros(ALPHA_BINS, np.int64), "wheels": {}}
    for w, d in series["wheels"].items():
        est, lo, hi, st, tr = d["est"], d["lo"], d["hi"], d["status"], d["truth"]
        exc_raw = d["util"] >= EXCITED_UTIL * d["peak"]
        exc = _after_onset(exc_raw, int(round(ONSET_S * rate)), int(round(GAP_S * rate)))
        valid = st == ST_VALID
        c["n_exc"] += int(exc.sum())
        c["n_exc_valid"] += int((exc & valid).sum())
        e = np.abs(est[valid] - tr[valid])
        c["n_valid"] += int(valid.sum())
        c["n_covered"] += int(np.sum((lo[valid] <= tr[valid] + 1e-9) & (tr[valid] <= hi[valid] + 1e-9)))
        c["width_sum"] += float(np.sum(hi[valid] - lo[valid]))
        c["err_hist"] += _hist(e, ERR_BIN, ERR_BINS)
        bnd = (st != ST_INVALID) & np.isfinite(lo) & np.isfinite(hi)
        c["n_bounded"] += int(bnd.sum())
        low = bnd & (hi < tr - MARGIN)
        c["false_low_events"] += _events(low)
        answered = valid | (st == ST_DEGRADED)
        high = answered & ((lo > tr + MARGIN) | (est > tr + MARGIN))
        steps = _step_times(tr)
        near = np.zeros(t.size, bool)
        for k in steps:
            near[k:k + int(round(STEP_WINDOW_S * rate)) + 1] = True
        c["false_high_events"] += _events(high & ~near)
        c["false_high_s"] += float(np.count_nonzero(high & ~near)) / rate
        c["false_high_events_in_step_window"] += _events(high & near)
        c["false_high_events_bounded"] += _events(bnd & (lo > tr + MARGIN) & ~near)  # NOT_OBSERVABLE's lo too
        c["false_low_events_at_rise"] += _events_at_rise(low, bnd, hi, tr, steps, int(round(STEP_WINDOW_S * rate)))
        c["n_samples"] += int(t.size)
        c["n_not_observable"] += int(np.sum(st == ST_NOT_OBSERVABLE))
        c["steps"] += [{"wheel": w, **s} for s in _settling(t, est, st, tr, exc_raw, steps)]
        ea = series.get("slip_angle_err_deg", {}).get(w)
        if ea is not None:
            c["alpha_hist"] += _hist(ea, ALPHA_BIN_DEG, ALPHA_BINS)
        c["wheels"][w] = {"excited_s": float(exc.sum() / rate),
                          "share_valid_when_excited": float(valid[exc].mean()) if exc.any() else None,
                          "share_valid": float(valid.mean()),
                          "p95_abs_err": float(np.percentile(e, 95)) if e.size else None}
    road = series.get("road")
    if road is not None:  # the road row is on the bus too
        est, lo, hi, st, tr = road["est"], road["lo"], road["hi"], road["status"], road["truth"]
        tr_t = road["t"]
        near = np.zeros(tr_t.size, bool)
        r_rate = (tr_t.size - 1) / max(tr_t[-1] - tr_t[0], 1e-9) if tr_t.size > 1 else 1.0
        for k in _step_times(tr):
            near[k:k + int(round(STEP_WINDOW_S * r_rate)) + 1] = True
        answered = (st == ST_VALID) | (st == ST_DEGRADED)
        c["road_false_high_events"] = _events(answered & ((lo > tr + MARGIN) | (est > tr + MARGIN)) & ~near)
        bnd = (st != ST_INVALID) & np.isfinite(lo) & np.isfinite(hi)
        low = bnd & (hi < tr - MARGIN)
        c["road_false_low_events"] = _events(low)
        c["road_false_low_events_at_rise"] = _events_at_rise(low, bnd, hi, tr, _step_times(tr),
                                                             int(round(STEP_WINDOW_S * r_rate)))
    c["kind"] = kind
    return c


def run_seed(plant: str, seed: int, vehicle_name: str = "bmw_320i", trace_dir: str | None = None,
             overrides: dict | None = None) -> dict:
    """One run of a suite, end to end; never raises (a failed run carries its ``error``). ``overrides``: estimator
    tunables for this run (calibration on the calibration split)."""
    t0 = time.perf_counter()
    try:
        return _run_seed(plant, seed, vehicle_name, trace_dir, overrides) | {"wall_s": time.perf_counter() - t0}
    except Exception as e:  # a run that breaks is a finding of the suite, not the end of it
        return {"seed": seed, "plant": plant, "error": f"{type(e).__name__}: {e}", "wall_s": time.perf_counter() - t0}


PLANT_DRIVEN_AXLE = {"fwd": "front", "rwd": "rear", "awd": "all"}  # sim/params.py DRIVETRAINS -> driven_axle
# an overrides key, not a tunable: each run's estimator gets its drawn plant's true small-slip stiffness (eval
# --stiffness-oracle; the ceiling of tire identification, docs/generalisation.md)
STIFFNESS_ORACLE = "stiffness_oracle"


def suite_driven_axle(vehicle) -> dict:
    """The estimator override the suite gives a run: the plant's drivetrain as ``driven_axle``, unless the vehicle
    file declares one ({} then)."""
    if isinstance(vehicle.estimator, dict) and "driven_axle" in vehicle.estimator:
        return {}
    return {"driven_axle": float(DRIVEN_AXLES[PLANT_DRIVEN_AXLE[(vehicle.plant or {}).get("drivetrain", "rwd")]])}


def _stiffness_oracle(vehicle, draw, mu_road0) -> dict:
    """The plant's own small-slip stiffness as the estimator's nominal values, per axle: the drawn tires' p_kx1 and
    |p_ky1| (per unit load) for c_kappa and c_alpha at the front and their rear-over-front ratios, and the rear
    axle's cornering stiffness as the N/rad that make the v_y model's rear slip angle the plant's, a_y / (g k_y,R),
    with the vehicle file's mass. Where the draw scales the curves by similarity its stiffness moves with the road:
    each axle's is taken on ``mu_road0`` (fl, fr, rl, rr: the run's first road), lambda_mu = mu / p_dx1."""
    from ..config.units import G0

    kx, ky = draw.stiffness()
    lam = np.ones(4)
    if draw.similarity:
        p_dx1 = [draw.tire_front["p_dx1"]] * 2 + [draw.tire_rear["p_dx1"]] * 2
        lam = np.asarray(mu_road0, dtype=float) / np.array(p_dx1)
    kx, ky = np.asarray(kx) * lam, np.asarray(ky) * lam
    kf, kr = 0.5 * (kx[0] + kx[1]), 0.5 * (kx[2] + kx[3])
    af, ar = 0.5 * (ky[0] + ky[1]), 0.5 * (ky[2] + ky[3])
    c_ar = vehicle.mass_kg * G0 * vehicle.lf_m / vehicle.wheelbase_m * ar
    return {"c_kappa": float(kf), "c_alpha": float(af), "c_kappa_rear_ratio": float(kr / kf),
            "c_alpha_rear_ratio": float(ar / af), "c_alpha_rear_n_per_rad": float(c_ar)}


def _run_seed(plant, seed, vehicle_name, trace_dir, overrides) -> dict:
    from ..config.profile import load_profile
    from ..config.vehicle import load_vehicle
    from ..sim.randomize import base_tire, suite_run
    from ..sim.run import simulate, write_outputs
    from .evaluate import evaluate

    vehicle = load_vehicle(vehicle_name)
    run = suite_run(seed, vehicle, base_tire(vehicle), plant)
    if plant == "commonroad":
        from ..sim.commonroad import simulate_commonroad

        res = simulate_commonroad(run.scenario, vehicle, run.draw)
    else:
        res = simulate(run.scenario, vehicle, draw=run.draw)
    profile = load_profile(run.scenario.profile, vehicle)
    meta = run.draw.meta() | {"suite_plant": plant, "kind": run.kind, "torques": run.torques}
    # the car's owner declares its drivetrain (estimator.driven_axle, off when not given): the suite declares the
    # plant's, unless the vehicle file or the caller's overrides already say
    est_over = dict(overrides or {})
    if est_over.pop(STIFFNESS_ORACLE, 0.0):
        from ..sim.plant import TR_MUROAD

        est_over.update(_stiffness_oracle(vehicle, run.draw, res.truth[0, TR_MUROAD:TR_MUROAD + 4]))
    if "driven_axle" not in est_over:
        est_over.update(suite_driven_axle(vehicle))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(trace_dir or tmp) / f"{run.scenario.name}.log.gz"
        write_outputs(res, profile, out, extra_meta=meta)
        rep = evaluate(out, profile, vehicle, overrides=est_over)
    counts = run_counts(rep.pop("_series"), run.kind)
    return {"seed": seed, "plant": plant, "kind": run.kind, "torques": run.torques, "name": run.scenario.name,
            "note": res.note,
            "description": run.scenario.description, "factors": run.draw.factors,
            "similarity": run.draw.similarity, "counts": counts,
            "oracle": {w: m.get("excited_oracle_share") for w, m in rep["wheels"].items()},
            "estimator_overrides": est_over}


def pool(runs: list[dict]) -> dict:
    """Pooled metrics (module docstring) over the runs that completed."""
    ok = [r for r in runs if "error" not in r]
    tot: dict[str, Any] = {k: 0 for k in ("n_exc", "n_exc_valid", "n_valid", "n_covered", "n_bounded",
                                          "false_low_events", "false_high_events",
                                          "false_high_events_in_step_window", "false_high_events_bounded",
                                          "false_low_events_at_rise", "road_false_low_events_at_rise",
                                          "road_false_high_events", "road_false_low_events")}
    tot["width_sum"] = 0.0
    tot["false_high_s"] = 0.0
    err = np.zeros(ERR_BINS, np.int64)
    alpha = np.zeros(ALPHA_BINS, np.int64)
    cruise_n = cruise_no = 0
    settle: list[float] = []
    for r in ok:
        c = r["counts"]
        for k in tot:
            tot[k] += c[k]
        err += np.asarray(c["err_hist"])
        alpha += np.asarray(c["alpha_hist"])
        if r["kind"] == "cruise":
            cruise_n += c["n_samples"]
            cruise_no += c["n_not_observable"]
        settle += [math.inf if s["settling_s"] is None else s["settling_s"] for s in c["steps"]]
    m = {"runs": len(runs), "runs_failed": len(runs) - len(ok),
         "excited_s": tot["n_exc"] / 1000.0,
         "excited_valid_share": tot["n_exc_valid"] / tot["n_exc"] if tot["n_exc"] else None,
         "n_valid": tot["n_valid"],
         "valid_p95_abs_err": _hist_quantile(err, ERR_BIN, 0.95),
         "valid_coverage": tot["n_covered"] / tot["n_valid"] if tot["n_valid"] else None,
         "valid_mean_bound_width": tot["width_sum"] / tot["n_valid"] if tot["n_valid"] else None,
         "false_high_events": tot["false_high_events"],
         "false_high_events_in_step_window": tot["false_high_events_in_step_window"],
         "false_high_s": tot["false_high_s"],
         "false_low_events": tot["false_low_events"], "false_low_events_at_rise": tot["false_low_events_at_rise"],
         "n_bounded": tot["n_bounded"],
         "false_high_events_bounded": tot["false_high_events_bounded"],
         "road_false_high_events": tot["road_false_high_events"], "road_false_low_events": tot["road_false_low_events"],
         "road_false_low_events_at_rise": tot["road_false_low_events_at_rise"],
         "slip_angle_p95_abs_err_deg": _hist_quantile(alpha, ALPHA_BIN_DEG, 0.95),
         "n_slip_angle": int(alpha.sum()),
         "cruise_not_observable_share": cruise_no / cruise_n if cruise_n else None,
         "steps_excited": len(settle),
         "step_settling_max_s": max(settle) if settle else None,
         "steps_settled_in_time": sum(s <= SETTLE_WINDOW_S + 1e-9 for s in settle)}
    return m


def check(pooled: dict, targets) -> list[dict]:
    """[{name, value, target, pass}] of the pooled metrics; a metric without a value fails (nothing measured
    is not a pass)."""
    out = []
    for t in targets:
        v = pooled.get(t["metric"])
        bound = {k: t[k] for k in ("min", "max") if k in t}
        ok = v is not None and not (isinstance(v, float) and math.isnan(v)) \
            and ("min" not in t or v >= t["min"] - TARGET_TOL) and ("max" not in t or v <= t["max"] + TARGET_TOL)
        out.append({"name": t["metric"], "value": None if v is None or v == math.inf else v,
                    "value_text": "inf" if v == math.inf else None, "target": bound, "pass": bool(ok)})
    return out


def by_kind(runs: list[dict]) -> dict:
    out = {}
    for kind in sorted({r["kind"] for r in runs if "kind" in r}):
        out[kind] = pool([r for r in runs if r.get("kind") == kind])
    return out


Progress = Callable[[int, int, float], None]  # (runs done, runs in all, seconds since start)


def run_suite(plant: str, seeds: list[int], vehicle_name: str = "bmw_320i", jobs: int | None = None,
              scheduler: str | None = None, trace_dir: str | None = None,
              progress: Progress | None = None, overrides: dict | None = None) -> list[dict]:
    """Every seed's run, in seed order: over a Dask cluster at ``scheduler``, else a local process pool of
    ``jobs`` workers (default: the machine's cores; 1: in this process)."""
    n = len(seeds)
    t0 = time.perf_counter()
    results: dict[int, dict] = {}

    def done(r):
        results[r["seed"]] = r
        if progress is not None:
            progress(len(results), n, time.perf_counter() - t0)

    if scheduler:
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise ConfigError("--scheduler needs Dask: pip install 'mufric-ecu[dask]'") from None
        with Client(scheduler) as client:
            futures = client.map(run_seed, [plant] * n, seeds, [vehicle_name] * n, [trace_dir] * n,
                                 [overrides] * n, pure=False)
            for f in as_completed(futures):
                done(f.result())
    else:
        jobs = max(1, min(jobs or os.cpu_count() or 1, n))
        if jobs == 1:
            for s in seeds:
                done(run_seed(plant, s, vehicle_name, trace_dir, overrides))
        else:
            import concurrent.futures as cf
            import multiprocessing as mp

            # spawn: a fresh interpreter per worker (numba's compiled code and LLVM do not survive a fork well)
            with cf.ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as ex:
                futs = [ex.submit(run_seed, plant, s, vehicle_name, trace_dir, overrides) for s in seeds]
                for f in cf.as_completed(futs):
                    done(f.result())
    return [results[s] for s in seeds]


def suite_report(spec: SuiteSpec, split: str, seeds: list[int], runs: list[dict], overrides=None) -> dict:
    pooled = pool(runs)
    return {"suite": spec.name, "plant": spec.plant, "split": split, "seeds": [seeds[0], seeds[-1]] if seeds else [],
            "overrides": overrides or {},
            "pooled": pooled, "targets": check(pooled, spec.targets), "by_kind": by_kind(runs),
            "by_torques": {tq: pool([r for r in runs if r.get("torques") == tq])
                           for tq in sorted({r["torques"] for r in runs if "torques" in r})},
            "runs": [_run_row(r) for r in runs]}


def _run_row(r: dict) -> dict:
    if "error" in r:
        return r
    c = r["counts"]
    return {k: r[k] for k in ("seed", "plant", "kind", "torques", "name", "note", "similarity", "factors",
                              "oracle", "estimator_overrides", "wall_s")} | {
        "wheels": c["wheels"], "false_high_events": c["false_high_events"], "false_high_s": c["false_high_s"],
        "false_low_events": c["false_low_events"], "false_low_events_at_rise": c["false_low_events_at_rise"],
        "road_false_high_events": c["road_false_high_events"], "road_false_low_events": c["road_false_low_events"],
        "steps": c["steps"]}


def _wrong_runs(report: dict) -> list[str]:
    """summary.md's list of the runs with false-high or false-low events (the wheels' or the road row's), the
    longest false highs first, and how to replay one."""
    keys = ("false_high_events", "false_low_events", "road_false_high_events", "road_false_low_events")
    bad = [r for r in report["runs"] if "error" not in r and any(r.get(k) for k in keys)]
    if not bad:
        return []
    bad.sort(key=lambda r: (-r.get("false_high_s", 0.0), -r.get("false_high_events", 0), r["seed"]))
    lines = ["", "## runs with false highs or false lows", "",
             "| seed | kind | torques | false highs (wheel-s) | false lows (at a rise) | road row false highs / lows |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {r['kind']} | {r['torques']} | {r['false_high_events']} "
              f"({r.get('false_high_s', 0.0):.3f}) | {r['false_low_events']} ({r['false_low_events_at_rise']}) | "
              f"{r.get('road_false_high_events', 0)} / {r.get('road_false_low_events', 0)} |" for r in bad]
    s = bad[0]["seed"]
    lines += ["", f"One run again, with its trace and truth kept: `mufric-ecu eval --suite {report['suite']} --seeds "
                  f"{s}:{s} --keep-traces --report DIR`"]
    return lines


def _fmt(v, spec="{:.3f}") -> str:
    if v is None:
        return "-"
    if v == math.inf:
        return "inf"
    return spec.format(v) if isinstance(v, float) else str(v)


def write_suite_report(report: dict, out_dir, plots: bool = True) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # a step that never settled pools as inf: JSON has no infinity, the file says null (summary.md: "inf")
    (out / "report.json").write_text(json.dumps(_finite(report), indent=1, default=_json_default, allow_nan=False))
    p = report["pooled"]
    lines = [f"# suite {report['suite']} ({report['plant']} plant), {report['split']} split, seeds "
             f"{report['seeds'][0]}-{report['seeds'][-1]}: {p['runs']} runs, {p['runs_failed']} failed", "",
             "| target | value | bound | pass |", "|---|---|---|---|"]
    lines += [f"| {t['name']} | {t['value_text'] or _fmt(t['value'])} | {t['target']} | "
              f"{'yes' if t['pass'] else '**NO**'} |" for t in report["targets"]]
    lines += ["", "| kind | runs | excited s | VALID when excited | p95 err | coverage | width | false high | "
              "false low | settling max s |", "|---|---|---|---|---|---|---|---|---|---|"]
    for kind, k in list(report["by_kind"].items()) + [(f"torques {a}", b) for a, b in report["by_torques"].items()]:
        lines.append(f"| {kind} | {k['runs']} | {_fmt(k['excited_s'], '{:.1f}')} | "
                     f"{_fmt(k['excited_valid_share'], '{:.0%}')} | {_fmt(k['valid_p95_abs_err'])} | "
                     f"{_fmt(k['valid_coverage'], '{:.1%}')} | {_fmt(k['valid_mean_bound_width'])} | "
                     f"{k['false_high_events']} | {k['false_low_events']} "
                     f"({k['false_low_events_at_rise']} at a rise) | "
                     f"{_fmt(k['step_settling_max_s'], '{:.2f}')} |")
    lines += _wrong_runs(report)
    cut = [r for r in report["runs"] if r.get("note")]
    if cut:
        lines += ["", "## runs cut short", ""] + [f"- seed {r['seed']} ({r['kind']}): {r['note']}" for r in cut]
    failed = [r for r in report["runs"] if "error" in r]
    if failed:
        lines += ["", "## failed runs", ""] + [f"- seed {r['seed']}: {r['error']}" for r in failed]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    if plots:
        _plots(report, out)
    return out


def _finite(o):
    """``o`` with every non-finite float as None (strict JSON)."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _json_default(o):
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    if isinstance(o, np.generic):
        return _finite(o.item())
    raise TypeError(f"not JSON: {type(o).__name__}")


def _plots(report: dict, out: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    kinds = list(report["by_kind"])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    share = [report["by_kind"][k]["excited_valid_share"] or 0.0 for k in kinds]
    ax[0].barh(kinds, share, color="tab:blue")
    ax[0].axvline(0.6, color="k", ls="--", lw=1, label="target 0.6")
    ax[0].set_xlim(0, 1)
    ax[0].set_xlabel("VALID share of the excited time")
    ax[0].legend(fontsize=7)
    p95 = [report["by_kind"][k]["valid_p95_abs_err"] or 0.0 for k in kinds]
    ax[1].barh(kinds, p95, color="tab:orange")
    ax[1].axvline(0.05, color="k", ls="--", lw=1, label="target 0.05")
    ax[1].set_xlabel("p95 |estimate - peak friction| over VALID")
    ax[1].legend(fontsize=7)
    fig.suptitle(f"suite {report['suite']}, {report['split']} split: by scenario kind")
    fig.tight_layout()
    fig.savefig(out / "by_kind.png", dpi=90)
    plt.close(fig)
