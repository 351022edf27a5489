"""Accuracy against ground truth: the service's cycle offline over a simulated trace, its decoded output
frames compared with the truth file (``mufric-ecu eval``).

The same decode -> step -> encode code as the daemon runs on a simulated clock (runtime/offline.py); the
output frames are decoded as a consumer would decode them (quantisation and "not available" included).
The road-friction label is the truth's ``mu_peak_x_w`` (the road level: their mean). Metrics are over the
samples whose status is VALID, DEGRADED counted separately; event counts are runs of consecutive
offending samples. Targets (``fixtures/targets.yaml``) are checked where given.
"""

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..canio.candump import read_candump
from ..config.vehicle import load_vehicle
from ..config.yamlio import load_yaml
from ..constants import ID_MU_ROAD, ID_MU_WHEEL, ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from ..dbc import codec
from ..errors import ConfigError, TraceError
from ..estimation.layout import O_ALPHA, O_FX, P_EPS_MIN, P_VMIN
from ..estimation.tiresource import TS_DISCARDED, TS_OK, TS_REVS
from ..kernels.fusion import TF_CONFLICT, TF_ESTIMATE, TF_NARROWED
from ..runtime.offline import replay_offline
from ..sim.params import P_TIRE, plant_params
from ..sim.tire import TIRE_COEFFS
from ..sim.truth import WHEELS, load_truth, truth_path
from .decode import decode_outputs

MARGIN = 0.1  # false-low / false-high: beyond the truth by more than this
SETTLE_S = 1.0
EXCITED_UTIL = 0.7  # "excited": utilised friction >= 70 % of the peak
SLIP_ANGLE_AY = 2.0  # m/s^2: the slip-angle error is scored where the car corners at least this hard
# model parts an evaluation can switch off (--ablation) to show their share
ABLATIONS = {"no-load-transfer": {"load_transfer": 0.0},  # (8)-(10), (13) of the 6-DoF paper
             "no-torque-share": {"torque_share": 0.0}}  # the wheels' own forces from their torques


def _events(mask) -> int:
    m = np.asarray(mask, bool)
    return int(np.count_nonzero(m[1:] & ~m[:-1]) + (1 if m.size and m[0] else 0))


def _longest_s(mask, t) -> float:
    """Duration of the longest run of True in ``mask`` (s; 0 without one), one sample period per sample."""
    m = np.asarray(mask, bool)
    if not m.any():
        return 0.0
    edges = np.diff(np.concatenate(([0], m.view(np.int8), [0])))
    run = int(np.max(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return run * dt


def _steps(mu, t, thr=0.1):
    d = np.abs(np.diff(mu))
    return [float(t[i + 1]) for i in np.flatnonzero(d > thr)]


def channel_metrics(t, est, lo, hi, status, truth, util=None, peak=None, t_settle=None):
    """Metrics of one estimate channel (a wheel or the road) against its truth, all arrays per cycle."""
    valid = status == ST_VALID
    err = est - truth
    m: dict[str, float | None] = {
        "share_valid": float(valid.mean()), "share_degraded": float((status == ST_DEGRADED).mean()),
        "share_not_observable": float((status == ST_NOT_OBSERVABLE).mean()), "n_valid": int(valid.sum())}
    if valid.any():
        e = np.abs(err[valid])
        m.update(rmse=float(np.sqrt(np.mean(e ** 2))), p95_abs_err=float(np.percentile(e, 95)),
                 coverage=float(np.mean((lo[valid] <= truth[valid] + 1e-9) & (truth[valid] <= hi[valid] + 1e-9))),
                 mean_bound_width=float(np.mean(hi[valid] - lo[valid])))
        late = valid & (t >= (t_settle if t_settle is not None else t[0] + SETTLE_S))
        if late.any():
            m["p95_abs_err_after_settle"] = float(np.percentile(np.abs(err[late]), 95))
            m["max_abs_err_after_settle"] = float(np.max(np.abs(err[late])))
    else:
        m.update(rmse=None, p95_abs_err=None, coverage=None, mean_bound_width=None)
    # the bounds on every sample that has them (VALID, DEGRADED and NOT_OBSERVABLE): what a consumer can use
    # where no estimate is claimed
    bnd = (status != ST_INVALID) & np.isfinite(lo) & np.isfinite(hi)
    m["n_bounded"] = int(bnd.sum())
    m["coverage_bounded"] = float(np.mean((lo[bnd] <= truth[bnd] + 1e-9) & (truth[bnd] <= hi[bnd] + 1e-9))) \
        if bnd.any() else None
    m["mean_bound_width_bounded"] = float(np.mean(hi[bnd] - lo[bnd])) if bnd.any() else None
    m["false_low_events_bounded"] = _events(bnd & (hi < truth - MARGIN))
    m["false_low_events"] = _events(valid & (hi < truth - MARGIN))
    high = valid & ((lo > truth + MARGIN) | (est > truth + MARGIN))
    m["false_high_events"] = _events(high)
    m["false_high_longest_s"] = _longest_s(high, t)  # a 6 ms detection lag is not a 2 s held value
    steps = _steps(truth, t)
    if steps:
        # settled: the first VALID sample within the margin after which no VALID sample leaves it
        ts = steps[0]
        after = t >= ts
        ok = valid & (np.abs(err) <= MARGIN)
        bad = np.flatnonzero(after & valid & ~ok)
        last_bad = bad[-1] if bad.size else -1
        cand = np.flatnonzero(after & ok & (np.arange(t.size) > last_bad))
        m["step_t_s"] = ts
        m["step_settling_s"] = float(t[cand[0]] - ts) if cand.size else None
    if util is not None and peak is not None:
        exc = (util >= EXCITED_UTIL * peak) & (t >= t[0] + 0.5)
        rate = len(t) / max(t[-1] - t[0], 1e-9)
        m["excited_s"] = float(exc.sum() / rate)
        m["share_valid_when_excited"] = float(valid[exc].mean()) if exc.any() else None
    return m


def true_excitation(fx, fy, fz, kappa, alpha, k_x, k_y):
    """The excitation the plant's own tire shows: how far its true force falls below its true linear tire
    (slip stiffness k_x, cornering stiffness k_y per unit load, the slopes at zero slip), r = |F| / |F_lin|,
    on the brush model's scale (kernels/brush.py: r = 1 - e + e^2 / 3 for the sliding share e), so that it
    compares with eps_min. Nothing of the estimator's nominal tire goes in. NaN where there is no slip."""
    lin = fz * np.hypot(k_x * kappa, k_y * alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(lin > 0.0, np.hypot(fx, fy) / lin, np.nan)
    # r from 1 (linear) down to 1/3 (full sliding): e = (3 - sqrt(12 r - 3)) / 2; below 1/3 the tire is past it
    return np.where(np.isfinite(r), np.clip((3.0 - np.sqrt(np.clip(12.0 * r - 3.0, 0.0, None))) / 2.0, 0.0, 1.0),
                    np.nan)


def oracle_excited_share(util, peak, fx, fy, fz, kappa, alpha, t, k_x, k_y, eps_min):
    """(share, median excitation) over the excited samples (as channel_metrics counts them) of the plant's true
    excitation (true_excitation): an oracle with perfect sensors and the true tire. Where it stays far below
    eps_min the tire's force-slip curve shows too little saturation for any slip-based estimate that inverts a
    brush-like curve to bound the friction from above. (None, None) without an excited sample."""
    exc = (util >= EXCITED_UTIL * peak) & (t >= t[0] + 0.5)
    if not exc.any():
        return None, None
    k_x, k_y = np.broadcast_to(k_x, exc.shape)[exc], np.broadcast_to(k_y, exc.shape)[exc]
    eps = true_excitation(fx[exc], fy[exc], fz[exc], kappa[exc], alpha[exc], k_x, k_y)
    eps = np.where(np.isfinite(eps), eps, 0.0)
    return float(np.mean(eps >= eps_min)), float(np.median(eps))


def plant_stiffness(vehicle) -> tuple[float, float]:
    """The simulated plant's slip and cornering stiffness per unit load (its tire's p_kx1, |p_ky1|): the true
    linear tire of the oracle. The truth files come from the vehicle's own plant."""
    pp = plant_params(vehicle)
    return float(pp[P_TIRE + TIRE_COEFFS.index("p_kx1")]), abs(float(pp[P_TIRE + TIRE_COEFFS.index("p_ky1")]))


def true_stiffness(meta, vehicle, mu_road) -> tuple[np.ndarray, np.ndarray]:
    """Per wheel (4 x n) true slip and cornering stiffness per unit load at each sample: a drawn plant's
    (sim/randomize.py: its meta carries k_x, k_y per wheel and the friction scaling convention; under similarity
    scaling the stiffness scales with lambda_mu = mu_road / p_dx1), else the vehicle's own plant's."""
    n = mu_road.shape[1]
    if "k_x" not in meta:
        kx0, ky0 = plant_stiffness(vehicle)
        return np.full((4, n), kx0), np.full((4, n), ky0)
    kx = np.asarray(meta["k_x"], float)[:, None] * np.ones(n)
    ky = np.asarray(meta["k_y"], float)[:, None] * np.ones(n)
    if meta.get("similarity"):
        pdx = np.array([meta["tire_front"]["p_dx1"]] * 2 + [meta["tire_rear"]["p_dx1"]] * 2)[:, None]
        lam = mu_road / pdx
        kx, ky = kx * lam, ky * lam
    return kx, ky


def _plant_vehicle(meta, vehicle):
    """The vehicle whose plant wrote the truth (its meta names it), else the one the estimator runs."""
    name = meta.get("vehicle")
    if name and name != vehicle.name:
        try:
            return load_vehicle(name)
        except ConfigError:
            return vehicle
    return vehicle


def _truth_at(truth, t_out):
    tt = truth["t"]
    idx = np.clip(np.round((t_out - tt[0]) * 1000.0).astype(np.int64), 0, tt.size - 1)
    return idx


def evaluate(trace_path, profile, vehicle, truth=None, cycle_hz: int = 1000, overrides=None, tire="auto") -> dict:
    """Offline cycle over the trace, scored against the truth. ``tire``: the in-tire source on, off, or
    ``auto`` (on where the truth's meta says the run had the modules)."""
    from ..estimation.tiresource import TireSource, TireSourceConfig
    from ..runtime.cycle import Cycle

    trace_path = Path(trace_path)
    tp = truth or truth_path(trace_path)
    if not Path(tp).is_file():
        raise TraceError(f"{trace_path}: no truth file {tp} (give --truth)")
    tru, meta = load_truth(tp)
    trace = read_candump(trace_path)
    tire_on = tire == "on" or (tire == "auto" and bool(meta.get("tire_sensor")))
    lead_s = float(meta.get("lead_in_s", 0.0))  # a simulated lead-in: the manoeuvre, and its settling, start after it
    k_x, k_y = true_stiffness(meta, _plant_vehicle(meta, vehicle),
                              np.array([tru[f"mu_road_{w}"] for w in WHEELS], dtype=np.float64))
    cycle = Cycle(profile, vehicle, cycle_hz, overrides=overrides, tire=TireSourceConfig() if tire_on else None)
    tire_use = []
    if tire_on:  # the in-tire source's per-cycle use is read between cycles
        fx_rows = []

        def on_cycle(k, t_k, c):
            fx_rows.append(c.est.out[:4, [O_FX, O_ALPHA]].copy())
            tire_use.append(c.tire.use.copy())

        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out.log"
            res = replay_offline(trace, cycle, out, on_cycle=on_cycle)
            outs = decode_outputs(read_candump(out))
        cap = np.array(fx_rows).reshape(-1, 4, 2)
    else:  # one njit call per block of cycles, the output frames decoded from memory
        res = replay_offline(trace, cycle, capture_cols=(O_FX, O_ALPHA))
        assert res.outputs is not None and res.captured is not None
        outs = decode_outputs(res.outputs)
        cap = res.captured[:, :4, :]
    fx_cycles, alpha_cycles = cap[:, :, 0], cap[:, :, 1]
    cols = {c: i for i, c in enumerate(outs.columns)}
    W = [w.upper() for w in WHEELS]
    mw = outs.ids == ID_MU_WHEEL
    mr = outs.ids == ID_MU_ROAD
    t_w = outs.t_ns[mw] / 1e9
    vw = outs.values[mw]
    idx = _truth_at(tru, t_w)
    series = {"t": t_w, "wheels": {}, "truth": {k: tru[k][idx] for k in ("vx", "ax", "ay")}}
    report: dict[str, Any] = {"trace": str(trace_path), "truth": str(tp), "scenario": meta.get("scenario"),
                              "cycles": res.cycles, "x_realtime": res.trace_s / max(res.wall_s, 1e-9),
                              "wheels": {}, "overrides": overrides or {}, "tire_source": tire_on}
    if tire_on:
        tu = np.array(tire_use)
        tire_src = cycle.tire
        assert isinstance(tire_src, TireSource)  # tire_on: the cycle was built with the source
        ts = tire_src.ts
        report["tire"] = {"revolutions": int(ts[TS_REVS]), "revolutions_ok": int(ts[TS_OK]),
                          "revolutions_discarded": int(ts[TS_DISCARDED]),
                          "frames_rejected": int(tire_src.cstate[:-1, codec.MS_REJECTED].sum()),
                          "share_narrowed": {w: float(np.mean(tu[:, i] == TF_NARROWED)) for i, w in enumerate(WHEELS)},
                          "share_conflict": {w: float(np.mean(tu[:, i] == TF_CONFLICT)) for i, w in enumerate(WHEELS)},
                          "share_estimate": {w: float(np.mean(tu[:, i] == TF_ESTIMATE)) for i, w in enumerate(WHEELS)}}
    for i, w in enumerate(WHEELS):
        est, lo, hi = (vw[:, cols[f"{n}_{W[i]}"]] for n in ("MuEst", "MuLo", "MuHi"))
        st = vw[:, cols[f"Status_{W[i]}"]]
        st = np.where(np.isfinite(st), st, ST_INVALID).astype(np.int64)
        mu_t = tru[f"mu_peak_x_{w}"][idx].astype(np.float64)
        util = tru[f"mu_util_{w}"][idx]
        peak = np.maximum(tru[f"mu_peak_x_{w}"][idx], tru[f"mu_peak_y_{w}"][idx])
        m = channel_metrics(t_w, est, lo, hi, st, mu_t, util, peak, t_settle=t_w[0] + lead_s + SETTLE_S)
        p = cycle.est.params.p
        # below v_min nothing slip-based is observable: no friction value may be claimed there
        slow = tru["vx"][idx] < p[P_VMIN]
        m["answered_below_v_min"] = int(np.count_nonzero(slow & ((st == ST_VALID) | (st == ST_DEGRADED))))
        m["s_below_v_min"] = float(slow.sum()) / max(len(t_w) / max(t_w[-1] - t_w[0], 1e-9), 1.0)
        m["excited_oracle_share"], m["excited_oracle_excitation_median"] = oracle_excited_share(
            util, peak, tru[f"fx_{w}"][idx], tru[f"fy_{w}"][idx], tru[f"fz_{w}"][idx], tru[f"slip_{w}"][idx],
            tru[f"alpha_{w}"][idx], t_w, k_x[i][idx], k_y[i][idx], p[P_EPS_MIN])
        # the 6-DoF method's own output: the RLS friction in use against the truth's utilisation, moving
        u_hat = np.hypot(vw[:, cols[f"MuUtilX_{W[i]}"]], vw[:, cols[f"MuUtilY_{W[i]}"]])
        mov = np.isfinite(u_hat) & (tru["vx"][idx] > 3.0) & (t_w >= t_w[0] + lead_s + SETTLE_S)
        if mov.sum() > 10:
            du = u_hat[mov] - util[mov]
            m["util_median_err"] = float(np.median(du))
            m["util_p95_abs_err"] = float(np.percentile(np.abs(du), 95))
        series["wheels"][w] = {"est": est, "lo": lo, "hi": hi, "status": st, "truth": mu_t, "util": util,
                               "peak": peak, "u_hat": u_hat}
        report["wheels"][w] = m
    # the 6-DoF paper's tire-force error over the braking window (a_x < -2 m/s^2 above 1 m/s)
    if fx_cycles.shape[0]:
        # cycle k runs at t_first + (k + 1) period (runtime/offline.py)
        period = 1_000_000_000 // cycle.cycle_hz
        t_first = int(trace.frames.t_ns[: trace.n].min())
        tk = (t_first + (np.arange(fx_cycles.shape[0], dtype=np.int64) + 1) * period) / 1e9
        fxh = fx_cycles
        j = _truth_at(tru, tk)
        # the slip-angle estimate against the plant's, cornering (|a_y| >= 2 m/s^2) and moving
        turning = (np.abs(tru["ay"][j]) >= SLIP_ANGLE_AY) & (tru["vx"][j] > 3.0)
        series["slip_angle_err_deg"] = {}
        for i, w in enumerate(WHEELS):
            a_hat = alpha_cycles[turning, i]
            ok = np.isfinite(a_hat)
            e = np.degrees(np.abs(a_hat[ok] - tru[f"alpha_{w}"][j][turning][ok]))
            series["slip_angle_err_deg"][w] = e
            report["wheels"][w]["slip_angle_p95_abs_err_deg"] = float(np.percentile(e, 95)) if e.size else None
        brake = (tru["ax"][j] < -2.0) & (tru["vx"][j] > 1.0)
        if brake.sum() > 10:
            for i, w in enumerate(WHEELS):
                fx = tru[f"fx_{w}"][j][brake].astype(np.float64)
                fh = fxh[brake, i]
                ok = np.isfinite(fh)
                if ok.sum() > 10 and np.linalg.norm(fx[ok]) > 0:
                    report["wheels"][w]["force_rel_l2_braking"] = float(np.linalg.norm(fh[ok] - fx[ok]) /
                                                                        np.linalg.norm(fx[ok]))
    if mr.any():
        vr = outs.values[mr]
        t_r = outs.t_ns[mr] / 1e9
        jr = _truth_at(tru, t_r)
        mu_road = np.mean([tru[f"mu_peak_x_{w}"][jr] for w in WHEELS], axis=0).astype(np.float64)
        st = vr[:, cols["MuRoadStatus"]]
        st = np.where(np.isfinite(st), st, ST_INVALID).astype(np.int64)
        report["road"] = channel_metrics(t_r, vr[:, cols["MuRoad"]], vr[:, cols["MuRoadLo"]], vr[:, cols["MuRoadHi"]],
                                         st, mu_road, t_settle=t_r[0] + lead_s + SETTLE_S)
        series["road"] = {"t": t_r, "est": vr[:, cols["MuRoad"]], "lo": vr[:, cols["MuRoadLo"]],
                          "hi": vr[:, cols["MuRoadHi"]], "truth": mu_road, "status": st}
    report["_series"] = series
    return report


def _lookup(report, path):
    node = report
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def load_targets(path) -> dict:
    d = load_yaml(Path(path))
    out = {}
    for scen, items in d.items():
        if scen == "suites":  # the randomised suites' splits and targets (offline/suite.py reads them)
            continue
        if not isinstance(items, list):
            raise ConfigError(f"{d.where(scen)}: targets of {scen!r} must be a list")
        for t in items:
            if not isinstance(t, dict) or "metric" not in t or not ({"min", "max"} & set(t)):
                raise ConfigError(f"{d.where(scen)}: each target needs 'metric' and 'min' or 'max', got {t!r}")
        out[scen] = items
    return out


@dataclass(frozen=True)
class KnownMiss:
    """One entry of fixtures/known_misses.yaml: why the target is missed, and how badly it may be missed."""

    why: str
    bound: float | None  # the worst value accepted (direction: the target's); None: the metric has no value
    longest_s: float | None = None  # false_high_events: the longest event accepted


def load_known_misses(path) -> dict[str, dict[str, KnownMiss]]:
    """fixtures/known_misses.yaml: {fixture: {metric path: KnownMiss}}, the targets missed today."""
    d = load_yaml(Path(path))
    out = {}
    for scen, items in d.items():
        if not isinstance(items, dict) or not all(isinstance(k, str) for k in items):
            raise ConfigError(f"{d.where(scen)}: known misses of {scen!r} must map metric paths to entries")
        entries = {}
        for k, v in items.items():
            where = items.where(k) if hasattr(items, "where") else d.where(scen)
            if not isinstance(v, dict) or "why" not in v or "bound" not in v or set(v) - {"why", "bound", "longest_s"}:
                raise ConfigError(f"{where}: known miss {scen}.{k} needs 'why' and 'bound' (and optionally "
                                  f"'longest_s'), got {v!r}")
            for key in ("bound", "longest_s"):
                x = v.get(key)
                if x is not None and (isinstance(x, bool) or not isinstance(x, (int, float))):
                    raise ConfigError(f"{where}: {scen}.{k}: {key} must be a number or null, got {x!r}")
            if "longest_s" in v and not k.endswith("false_high_events"):
                raise ConfigError(f"{where}: {scen}.{k}: longest_s applies to false_high_events only")
            lg = v.get("longest_s")
            entries[k] = KnownMiss(str(v["why"]), None if v["bound"] is None else float(v["bound"]),
                                   None if lg is None else float(lg))
        out[scen] = entries
    return out


def _beyond_bound(r, km: KnownMiss, report) -> str | None:
    """Why the missed target ``r`` (a check_targets row) is worse than its known miss ``km``; None: within."""
    v = r["value"]
    if km.bound is None:
        if v is not None:
            return f"has a value ({v}) where the known miss has none: re-measure its entry"
    elif v is None:
        return "has no value (the known miss bounds one)"
    elif "max" in r["target"] and v > km.bound + TARGET_TOL:
        return f"{v} beyond its bound {km.bound} (at most)"
    elif "min" in r["target"] and v < km.bound - TARGET_TOL:
        return f"{v} beyond its bound {km.bound} (at least)"
    if km.longest_s is not None:
        path = r["name"].removesuffix("_events") + "_longest_s"
        lg = _lookup(report, path) if report is not None else None
        if lg is None or lg > km.longest_s + 1e-9:
            return f"longest event {lg} s beyond its bound {km.longest_s} s"
    return None


def compare_known(targets_result, known_for_fixture, report=None) -> tuple[list, list, list]:
    """(new, fixed, worse) of one fixture's check_targets result against its known misses: missed and not
    listed (a regression), listed and met (an improvement to record), listed and missed beyond the entry's
    bound ("name: why" lines; ``report`` supplies the longest events)."""
    new = [r["name"] for r in targets_result if not r["pass"] and r["name"] not in known_for_fixture]
    fixed = [r["name"] for r in targets_result if r["pass"] and r["name"] in known_for_fixture]
    worse = []
    for r in targets_result:
        km = known_for_fixture.get(r["name"])
        if km is not None and not r["pass"]:
            why = _beyond_bound(r, km, report)
            if why:
                worse.append(f"{r['name']}: {why}")
    return new, fixed, worse


VALID_STATISTICS = ("rmse", "p95_abs_err", "coverage", "mean_bound_width")


# the outputs are quantised to 0.01 and decoded through float32 (dbc/mufric.dbc): an error of exactly a
# target's value (0.35 against 0.30) reads up to ~1e-8 above it
TARGET_TOL = 1e-6


def check_targets(report, targets: dict) -> list:
    """[{name, value, target, pass}] for the report's scenario ('all' applies to every scenario);
    ``wheels.*.x`` expands to each wheel. A statistic over VALID samples of a channel that had none is
    not applicable (passes, value None, noted); any other absent metric fails."""
    res = []
    for t in list(targets.get("all", [])) + list(targets.get(report.get("scenario"), [])):
        paths = [t["metric"].replace("*", w) for w in WHEELS] if "*" in t["metric"] else [t["metric"]]
        for p in paths:
            v = _lookup(report, p)
            bound = {k: t[k] for k in ("min", "max") if k in t}
            chan = _lookup(report, p.rsplit(".", 1)[0])
            if v is None and p.rsplit(".", 1)[-1] in VALID_STATISTICS and isinstance(chan, dict) \
                    and chan.get("n_valid") == 0:
                res.append({"name": p, "value": None, "target": bound, "pass": True, "note": "no VALID samples"})
                continue
            ok = v is not None and ("min" not in t or v >= t["min"] - TARGET_TOL) \
                and ("max" not in t or v <= t["max"] + TARGET_TOL)
            res.append({"name": p, "value": v, "target": bound, "pass": bool(ok)})
    return res


def _longest_txt(m) -> str:
    d = m.get("false_high_longest_s") or 0.0
    return f" (longest {d * 1000:.0f} ms)" if m["false_high_events"] and d else ""


def write_report(report, out_dir, plots=True):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    series = report.pop("_series", None)
    (out / "report.json").write_text(json.dumps(report, indent=1, default=float))
    lines = [f"# {report.get('scenario') or report['trace']}", "",
             "| channel | VALID | RMSE | p95 err | coverage | width | false low | false high | force err "
             "| util p95 err | excited | VALID when excited | oracle excitation >= eps_min |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def f(v, fmt="{:.3f}"):
        return "-" if v is None else fmt.format(v)

    for name, m in list(report["wheels"].items()) + ([("road", report["road"])] if "road" in report else []):
        lines.append(f"| {name} | {f(m['share_valid'], '{:.0%}')} | {f(m.get('rmse'))} | {f(m.get('p95_abs_err'))} | "
                     f"{f(m.get('coverage'), '{:.0%}')} | {f(m.get('mean_bound_width'))} | {m['false_low_events']} | "
                     f"{m['false_high_events']}{_longest_txt(m)} | {f(m.get('force_rel_l2_braking'), '{:.1%}')} | "
                     f"{f(m.get('util_p95_abs_err'))} | "
                     f"{f(m.get('excited_s'), '{:.2f} s')} | {f(m.get('share_valid_when_excited'), '{:.0%}')} | "
                     f"{f(m.get('excited_oracle_share'), '{:.0%}')} |")
    if report.get("targets"):
        lines += ["", "| target | value | bound | pass |", "|---|---|---|---|"]
        lines += [f"| {t['name']} | {f(t['value'])} | {t['target']} | {'yes' if t['pass'] else '**NO**'} |"
                  for t in report["targets"]]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    if plots and series is not None:
        _plots(series, out, report.get("scenario") or "")
    return out


def _plots(s, out, title):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, axes = plt.subplots(5 if "road" in s else 4, 1, figsize=(9, 11), sharex=True)
    for ax, (w, d) in zip(axes, s["wheels"].items(), strict=False):
        ax.fill_between(s["t"], d["lo"], d["hi"], color="tab:blue", alpha=0.2, label="bounds")
        ax.plot(s["t"], d["est"], color="tab:blue", lw=1, label="estimate")
        ax.plot(s["t"], d["truth"], color="k", lw=1.2, label="truth mu_peak_x")
        ax.plot(s["t"], d["util"], color="tab:orange", lw=0.8, alpha=0.7, label="utilised (truth)")
        ax.set_ylabel(w)
        ax.set_ylim(-0.05, 1.4)
    if "road" in s:
        r = s["road"]
        axes[-1].fill_between(r["t"], r["lo"], r["hi"], color="tab:green", alpha=0.2)
        axes[-1].plot(r["t"], r["est"], color="tab:green", lw=1, label="road estimate")
        axes[-1].plot(r["t"], r["truth"], color="k", lw=1.2)
        axes[-1].set_ylabel("road")
        axes[-1].set_ylim(-0.05, 1.4)
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[0].set_title(f"{title}: friction estimate and bounds against truth")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "friction.png", dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax[0].plot(s["t"], s["truth"]["vx"] * 3.6)
    ax[0].set_ylabel("speed (km/h)")
    ax[1].plot(s["t"], s["truth"]["ax"], label="a_x")
    ax[1].plot(s["t"], s["truth"]["ay"], label="a_y")
    ax[1].set_ylabel("m/s^2")
    ax[1].legend(fontsize=7)
    ax[1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "motion.png", dpi=90)
    plt.close(fig)
