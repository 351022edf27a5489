"""The randomised suites: the pooled metrics on constructed series (each can be wrong in a way a test sees), the
seed split's rules, the fan-out (a local pool and a Dask cluster give the in-process results), and the gate: the
test split's seeded subset of both plants against fixtures/known_misses.yaml."""

import math

import numpy as np
import pytest

from mufric_ecu.constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.errors import ConfigError
from mufric_ecu.offline.evaluate import compare_known, load_known_misses
from mufric_ecu.offline.suite import (
    _after_onset,
    _hist_quantile,
    check,
    load_suites,
    pool,
    run_counts,
    run_seed,
    run_suite,
)
from mufric_ecu.resources import data_dir
from mufric_ecu.sim.randomize import KINDS

TARGETS = data_dir("fixtures") / "targets.yaml"


def _series(n=3000, truth=0.8, est=0.8, lo=0.7, hi=0.9, status=ST_VALID, util=0.0, peak=0.8):
    t = 1.0 + np.arange(n) / 1000.0

    def arr(v, dt=float):
        return np.broadcast_to(np.asarray(v, dt), (n,)).copy()

    w = {"est": arr(est), "lo": arr(lo), "hi": arr(hi), "status": arr(status, np.int64), "truth": arr(truth),
         "util": arr(util), "peak": arr(peak)}
    return {"t": t, "wheels": {"fl": w}}


def test_after_onset_drops_the_first_samples_of_every_run():
    m = np.array([0, 1, 1, 1, 1, 0, 1, 1, 0, 1, 1, 1], bool)
    got = _after_onset(m, 2)
    assert got.tolist() == [0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 1]
    assert not _after_onset(np.zeros(5, bool), 1).any()


def test_histogram_quantile_is_never_below_the_sample_quantile():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 0.5, 10000)
    from mufric_ecu.offline.suite import ERR_BIN, ERR_BINS, _hist

    q = _hist_quantile(_hist(x, ERR_BIN, ERR_BINS), ERR_BIN, 0.95)
    assert np.percentile(x, 95) <= q <= np.percentile(x, 95) + ERR_BIN + 1e-12
    assert _hist_quantile(np.zeros(4), ERR_BIN, 0.95) is None


def test_excited_share_counts_after_half_a_second_of_each_interval():
    s = _series(n=3000, util=0.0)
    w = s["wheels"]["fl"]
    w["util"][1000:2000] = 0.7 * 0.8  # excited for 1 s: 0.5 s of it counts
    w["status"][:1700] = ST_NOT_OBSERVABLE  # VALID from 0.7 s into the interval: 300 of the 500 counted samples
    c = run_counts(s, "braking")
    assert c["n_exc"] == 500
    assert c["n_exc_valid"] == 300


def test_an_abs_dip_does_not_restart_the_onset_but_a_pause_does():
    s = _series(n=4000, util=0.0)
    w = s["wheels"]["fl"]
    w["util"][1000:3000] = 0.7 * 0.8
    w["util"][1600:1630] = 0.0  # a 30 ms ABS dip: the interval goes on
    assert run_counts(s, "braking")["n_exc"] == 1500 - 30
    w["util"][1600:1800] = 0.0  # a 200 ms pause: a new interval, its own 0.5 s left out
    assert run_counts(s, "braking")["n_exc"] == 100 + 700


def test_the_road_row_is_scored_too():
    s = _series(truth=0.3, est=0.3, lo=0.25, hi=0.35)
    t = s["t"]
    s["road"] = {"t": t, "est": np.full(t.size, 0.5), "lo": np.full(t.size, 0.45), "hi": np.full(t.size, 0.6),
                 "truth": np.full(t.size, 0.3), "status": np.full(t.size, ST_VALID)}
    c = run_counts(s, "braking")
    assert c["false_high_events"] == 0 and c["road_false_high_events"] == 1
    s["road"]["status"][:] = ST_NOT_OBSERVABLE
    s["road"]["hi"][:] = 0.1  # an upper bound 0.2 under the truth on a NOT_OBSERVABLE road row
    c = run_counts(s, "braking")
    assert c["road_false_high_events"] == 0 and c["road_false_low_events"] == 1


def test_a_lower_bound_above_the_truth_on_a_not_observable_output_is_reported():
    s = _series(status=ST_NOT_OBSERVABLE, truth=0.3, lo=0.45, hi=1.3, est=np.nan)
    c = run_counts(s, "braking")
    assert c["false_high_events"] == 0 and c["false_high_events_bounded"] == 1


def test_false_high_inside_the_step_window_is_counted_apart():
    s = _series(n=3000, truth=0.8, est=0.8, lo=0.7, hi=0.9)
    w = s["wheels"]["fl"]
    w["truth"][1500:] = 0.3  # a step down at sample 1500
    w["est"][1500:1510], w["lo"][1500:1510] = 0.8, 0.7  # still the old value for 10 ms: inside the window
    w["est"][1510:], w["lo"][1510:], w["hi"][1510:] = 0.3, 0.2, 0.4
    c = run_counts(s, "friction_step")
    assert (c["false_high_events"], c["false_high_events_in_step_window"]) == (0, 1)
    w["est"][1510:1560] = 0.8  # the old value held 60 ms: beyond the window it is a false high
    c = run_counts(s, "friction_step")
    assert c["false_high_events"] == 1
    assert c["false_high_s"] == pytest.approx(0.039)  # its samples past the window's 21 (1521-1559, at 1 kHz)
    w["est"][1510:1560] = 0.3
    w["status"][1510:1560] = ST_DEGRADED  # DEGRADED answers count too
    w["lo"][1510:1560] = 0.5
    assert run_counts(s, "friction_step")["false_high_events"] == 1
    w["status"][1510:1560] = ST_INVALID  # an INVALID output claims nothing
    assert run_counts(s, "friction_step")["false_high_events"] == 0


def test_false_low_counts_on_not_observable_outputs_with_bounds():
    s = _series(status=ST_NOT_OBSERVABLE, truth=0.9, lo=0.2, hi=0.75)  # upper bound 0.15 below the truth
    assert run_counts(s, "cruise")["false_low_events"] == 1
    s["wheels"]["fl"]["hi"][:] = np.nan  # no bounds: nothing claimed
    assert run_counts(s, "cruise")["false_low_events"] == 0


def test_false_low_at_a_rise_is_counted_and_told_apart():
    s = _series(n=3000, truth=0.3, est=0.3, lo=0.2, hi=0.5)
    w = s["wheels"]["fl"]
    w["truth"][1500:] = 0.9  # a step up at sample 1500: the bound 0.5, right before it, is 0.4 under the new road
    w["hi"][1530:] = 1.0  # lifted 30 ms later
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (1, 1)
    w["hi"][1600:1650] = 0.6  # 100 ms after the rise the bound falls under the road again: not the rise's
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (2, 1)
    w["hi"][1400:1500] = 0.1  # already under the old road before the step (one run on through it): not the rise's
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (2, 0)
    w["hi"][:] = 0.5
    w["truth"][1500:] = 0.8  # a step down 0.9 -> 0.8 onto a road above the bound: a false low, but not at a rise
    w["truth"][:1500] = 0.9
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (1, 0)
    w["truth"][:1500] = 0.3
    w["status"][:1500] = ST_INVALID  # no bounds right before the rise: they covered nothing
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (1, 0)


def test_a_false_low_after_two_close_rises_is_one_event_at_a_rise():
    s = _series(n=3000, truth=0.3, est=0.3, lo=0.2, hi=0.42)
    w = s["wheels"]["fl"]
    w["truth"][1500:], w["truth"][1505:] = 0.45, 0.6  # two rises 5 ms apart; the bound falls under at the second
    c = run_counts(s, "friction_patch")
    assert (c["false_low_events"], c["false_low_events_at_rise"]) == (1, 1)
    t = s["t"]
    s["road"] = {"t": t, "est": np.full(t.size, 0.3), "lo": np.full(t.size, 0.2), "hi": np.full(t.size, 0.42),
                 "truth": w["truth"].copy(), "status": np.full(t.size, ST_VALID)}
    c = run_counts(s, "friction_patch")
    assert (c["road_false_low_events"], c["road_false_low_events_at_rise"]) == (1, 1)


def test_settling_after_an_excited_step():
    s = _series(n=3000, truth=0.8, est=0.8, util=0.7 * 0.8 + 0.01)
    w = s["wheels"]["fl"]
    w["truth"][1000:] = 0.3
    w["est"][1000:1200] = 0.8  # 200 ms at the old value, then right
    w["est"][1200:] = 0.32
    c = run_counts(s, "friction_step")
    assert len(c["steps"]) == 1 and c["steps"][0]["settling_s"] == pytest.approx(0.2, abs=2e-3)
    w["est"][2500] = 0.6  # leaves the band later: settled only after it
    assert run_counts(s, "friction_step")["steps"][0]["settling_s"] == pytest.approx(1.501, abs=2e-3)
    w["util"][:] = 0.0  # not excited after the step: not a settling case
    assert run_counts(s, "friction_step")["steps"] == []


def test_pool_and_check():
    a = {"seed": 1, "kind": "cruise", "counts": run_counts(_series(status=ST_NOT_OBSERVABLE, lo=np.nan,
                                                                    hi=np.nan), "cruise")}
    b = {"seed": 2, "kind": "braking", "counts": run_counts(_series(est=0.83, util=0.7), "braking")}
    p = pool([a, b, {"seed": 3, "error": "boom"}])
    assert p["runs"] == 3 and p["runs_failed"] == 1
    assert p["cruise_not_observable_share"] == 1.0
    assert 0.030 <= p["valid_p95_abs_err"] <= 0.030 + 0.001 + 1e-12  # every error 0.03: at most one bin high
    assert p["valid_coverage"] == 1.0 and p["valid_mean_bound_width"] == pytest.approx(0.2)
    res = {r["name"]: r for r in check(p, [{"metric": "valid_p95_abs_err", "max": 0.05},
                                           {"metric": "step_settling_max_s", "max": 0.3},
                                           {"metric": "runs_failed", "max": 0}])}
    assert res["valid_p95_abs_err"]["pass"]
    assert not res["step_settling_max_s"]["pass"], "no step measured is not a pass"
    assert not res["runs_failed"]["pass"]
    never = pool([{"seed": 4, "kind": "friction_step", "counts": {**b["counts"], "steps": [{"settling_s": None}]}}])
    assert never["step_settling_max_s"] == math.inf


def test_the_split_is_checked(tmp_path):
    suites = load_suites(TARGETS)
    assert set(suites) == {"randomized", "commonroad"}
    r = suites["randomized"]
    assert len(r.seeds("test")) >= 200
    assert not set(r.seeds("calibration")) & set(r.seeds("test"))
    assert set(r.seeds("subset")) <= set(r.seeds("test"))
    assert "calibration" not in suites["commonroad"].splits, "no tunable is calibrated on CommonRoad runs"
    p = tmp_path / "t.yaml"
    p.write_text("suites:\n  randomized: {calibration: [0, 10], test: [5, 20]}\n  targets: [{metric: x, max: 1}]\n")
    with pytest.raises(ConfigError, match="overlap"):
        load_suites(p)
    p.write_text("suites:\n  randomised: {test: [5, 20]}\n  targets: [{metric: x, max: 1}]\n")
    with pytest.raises(ConfigError, match="unknown suite"):
        load_suites(p)
    p.write_text("suites:\n  randomized: {test: [5, 20], subset: [0, 7]}\n  targets: [{metric: x, max: 1}]\n")
    with pytest.raises(ConfigError, match="inside the test"):
        load_suites(p)
    p.write_text("suites:\n  randomized: {test: [5, 20]}\n  targets: []\n")
    with pytest.raises(ConfigError, match="targets"):
        load_suites(p)
    spec = suites["randomized"]
    res = {r["name"]: r for r in check(pool([]), spec.targets)}
    assert not res["steps_excited"]["pass"], "a split that measured no friction step must not pass settling"


def _same(a: dict, b: dict):
    ca, cb = a["counts"], b["counts"]
    assert set(ca) == set(cb)
    for k in ca:
        if isinstance(ca[k], np.ndarray):
            assert np.array_equal(ca[k], cb[k]), k
        else:
            assert ca[k] == cb[k], k


def test_braking_off_a_low_road_onto_a_high_one_reads_no_false_low():
    """Calibration seed 12 brakes off 0.32 onto 0.97 with every wheel VALID: an upper bound still standing on the low
    road's slips at the rise is below the new friction - 0.1 (with the slip margin at half, 4 events, one per
    wheel, all at the rise)."""
    r = run_seed("project", 12)
    assert "error" not in r, r.get("error")
    c = r["counts"]
    assert c["n_valid"] > 1000  # the wheels answer through the run: a bound that is never narrow proves nothing
    assert c["false_low_events"] == 0
    assert c["false_high_events"] == 0


def test_a_driven_inner_rear_slipping_in_a_bend_reads_no_false_low():
    """Calibration seed 83 accelerates out of a bend on 0.95: the open differential gives the unloaded inner rear the
    outer's force, so it slips far more and the axle split guard withholds it - an upper bound from its slip against
    the axle's shared utilisation read 0.70 for 0.2 s."""
    r = run_seed("project", 83)
    assert "error" not in r, r.get("error")
    c = r["counts"]
    assert c["n_valid"] > 200
    assert c["false_low_events"] == 0


def test_a_local_pool_gives_the_in_process_results():
    seeds = [1002, 1004]
    here = [run_seed("project", s) for s in seeds]
    pooled = run_suite("project", seeds, jobs=2)
    assert [r["seed"] for r in pooled] == seeds
    for a, b in zip(here, pooled, strict=True):
        assert "error" not in a, a.get("error")
        _same(a, b)


def test_a_dask_cluster_gives_the_in_process_results():
    from dask import distributed  # a test extra (pyproject [test]): absent, the install is broken - a failure
    seeds = [1001]
    here = run_seed("project", seeds[0])
    seen = []
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as lc:
        got = run_suite("project", seeds, scheduler=lc.scheduler_address, progress=lambda d, n, t: seen.append((d, n)))
    _same(here, got[0])
    assert seen == [(1, 1)]


@pytest.fixture(scope="module")
def subsets():
    suites = load_suites(TARGETS)
    out = {}
    for name in ("randomized", "commonroad"):
        spec = suites[name]
        runs = run_suite(spec.plant, spec.seeds("subset"), jobs=2)
        out[name] = (spec, runs)
    return out


def test_the_subset_covers_every_kind_on_both_plants(subsets):
    total = 0
    for name, (_spec, runs) in subsets.items():
        assert {r.get("kind") for r in runs} >= set(KINDS), f"{name}: a scenario kind is missing"
        total += len(runs)
    assert total >= 24


@pytest.mark.parametrize("name", ["randomized", "commonroad"])
def test_the_subset_meets_its_targets_but_the_listed_misses(subsets, name):
    spec, runs = subsets[name]
    failed = [f"seed {r['seed']}: {r['error']}" for r in runs if "error" in r]
    assert not failed, "runs failed:\n" + "\n".join(failed)
    res = check(pool(runs), spec.targets)
    assert res
    known = load_known_misses(data_dir("fixtures") / "known_misses.yaml").get(f"suite:{name}:subset", {})
    value = {r["name"]: (r["value_text"] or r["value"], r["target"]) for r in res}
    new, fixed, worse = compare_known(res, known, None)
    assert not new, "targets newly missed (regressions):\n" + "\n".join(f"{m} = {value[m]}" for m in new)
    assert not worse, "known misses beyond their bounds (regressions):\n" + "\n".join(worse)
    assert not fixed, "targets now met: delete them from fixtures/known_misses.yaml:\n" + "\n".join(fixed)


def test_the_summary_lists_the_runs_with_false_highs_longest_first(tmp_path):
    from mufric_ecu.offline.suite import suite_report, write_suite_report

    spec = load_suites(TARGETS)["randomized"]
    base = {"plant": "project", "torques": "none", "name": "x", "note": "", "similarity": False, "factors": {},
            "oracle": {}, "estimator_overrides": {}, "wall_s": 0.1}
    # seeds 3 and 5 read 0.4 above the truth on a VALID wheel for 0.3 s and 1.2 s; seed 7 reads it right
    wrong = {s: _series(est=1.0, truth=0.6, lo=0.5, hi=1.0, n=n) for s, n in ((3, 300), (5, 1200))}
    runs = [base | {"seed": s, "kind": "braking", "counts": run_counts(wrong.get(s) or _series(), "braking")}
            for s in (3, 5, 7)]
    rep = suite_report(spec, "test", [3, 7], runs)
    assert [r["false_high_s"] for r in rep["runs"]] == pytest.approx([0.3, 1.2, 0.0], abs=0.002)
    text = (write_suite_report(rep, tmp_path, plots=False) / "summary.md").read_text()
    table = text.split("## runs with false highs or false lows")[1]
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert [ln.split("|")[1].strip() for ln in rows] == ["5", "3"]  # the longest first, the clean run left out
    assert "--seeds 5:5" in table


def test_the_report_is_strict_json_with_a_step_that_never_settled(tmp_path):
    import json

    from mufric_ecu.offline.suite import suite_report, write_suite_report

    spec = load_suites(TARGETS)["randomized"]
    b = {"seed": 2, "plant": "project", "kind": "friction_step", "torques": "none", "name": "x", "note": "",
         "similarity": False,
         "factors": {}, "oracle": {}, "estimator_overrides": {"driven_axle": 2.0}, "wall_s": 0.1,
         "counts": {**run_counts(_series(est=0.83, util=0.7), "friction_step"), "steps": [{"settling_s": None}]}}
    rep = suite_report(spec, "test", [2], [b])
    assert rep["pooled"]["step_settling_max_s"] == math.inf
    out = write_suite_report(rep, tmp_path, plots=False)
    text = (out / "report.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    assert json.loads(text)["pooled"]["step_settling_max_s"] is None
    assert "| step_settling_max_s | inf |" in (out / "summary.md").read_text()


def test_the_suite_declares_the_plants_drivetrain_unless_the_car_or_the_caller_does(tmp_path, monkeypatch):
    from mufric_ecu.offline import evaluate as ev
    from mufric_ecu.offline import suite as su
    from mufric_ecu.resources import resolve

    seen = []

    def fake_evaluate(out, profile, vehicle, overrides=None):
        seen.append(dict(overrides or {}))
        raise RuntimeError("stop after the call")

    monkeypatch.setattr(ev, "evaluate", fake_evaluate)
    text = resolve("vehicles", "bmw_320i").read_text()
    assert "drivetrain: rwd" in text and "driven_axle" not in text
    fwd = tmp_path / "fwd.yaml"
    fwd.write_text(text.replace("drivetrain: rwd", "drivetrain: fwd"))
    own = tmp_path / "own.yaml"
    own.write_text(text.replace("  model_file: song_mlp_bmw_320i.json\n",
                                "  model_file: song_mlp_bmw_320i.json\n  driven_axle: unknown\n"))
    for name, over in (("bmw_320i", None), (str(fwd), None), (str(own), None), ("bmw_320i", {"driven_axle": 0.0})):
        r = su.run_seed("project", 7, name, overrides=over)  # seed 7: cruise, the shortest run
        assert "stop after the call" in r["error"]
    assert seen[0]["driven_axle"] == 2.0  # rwd plant: rear
    assert seen[1]["driven_axle"] == 1.0  # fwd plant: front
    assert "driven_axle" not in seen[2]  # the file's own declaration stands
    assert seen[3]["driven_axle"] == 0.0  # the caller's override stands


def test_the_stiffness_oracle_gives_each_run_its_plants_stiffness(monkeypatch):
    """eval --stiffness-oracle: the estimator of each run gets its drawn plant's small-slip stiffness per axle (the
    drawn tires' p_kx1, |p_ky1| per unit load, the front's and the rear's over it; the rear axle's in N/rad at the
    vehicle file's static rear load), on the run's first road where the draw scales by similarity, not the
    estimator's nominal values scaled (docs/generalisation.md measures what perfect tire identification would give)."""
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline import evaluate as ev
    from mufric_ecu.offline import suite as su
    from mufric_ecu.sim.plant import TR_MUROAD
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    seen = []

    def fake_evaluate(out, profile, vehicle, overrides=None):
        seen.append(dict(overrides or {}))
        raise RuntimeError("stop after the call")

    monkeypatch.setattr(ev, "evaluate", fake_evaluate)
    seeds = (6, 8)  # stiffness kept, similarity scaling
    for seed in seeds:
        r = su.run_seed("project", seed, overrides={su.STIFFNESS_ORACLE: 1.0, "nn_weight": 0.0})
        assert "stop after the call" in r["error"]
    v = load_vehicle("bmw_320i")
    for seed, over in zip(seeds, seen, strict=True):
        run = suite_run(seed, v, BMW_320I_TIRE)
        d = run.draw
        assert su.STIFFNESS_ORACLE not in over and over["nn_weight"] == 0.0
        assert d.similarity == (seed == 8)  # one run of each convention
        lam = np.ones(4)
        if d.similarity:  # the curves shrink with the road: the stiffness on the first one
            mu0 = simulate(run.scenario, v, draw=d).truth[0, TR_MUROAD:TR_MUROAD + 4]
            lam = mu0 / BMW_320I_TIRE["p_dx1"]
            assert np.all(lam < 0.95), lam  # a road below the tire's own peak: the scaling shows
        kx_f, kx_r = d.tire_front["p_kx1"] * lam[:2].mean(), d.tire_rear["p_kx1"] * lam[2:].mean()
        ky_f, ky_r = abs(d.tire_front["p_ky1"]) * lam[:2].mean(), abs(d.tire_rear["p_ky1"]) * lam[2:].mean()
        assert over["c_kappa"] == pytest.approx(kx_f)
        assert over["c_alpha"] == pytest.approx(ky_f)
        assert over["c_kappa_rear_ratio"] == pytest.approx(kx_r / kx_f)
        assert over["c_alpha_rear_ratio"] == pytest.approx(ky_r / ky_f)
        # the v_y model's rear slip angle m l_F a_y / (L C_r) is then a_y / (g |p_ky1,R|), the plant's linear tire's
        assert v.mass_kg * v.lf_m / (v.wheelbase_m * over["c_alpha_rear_n_per_rad"]) == pytest.approx(
            1.0 / (9.80665 * ky_r))
    # the draws' axles differ (0.6-1.6 x each), and per run: not one value
    assert max(abs(o["c_kappa_rear_ratio"] - 1.0) for o in seen) > 0.05
    assert seen[0]["c_kappa"] != seen[1]["c_kappa"]


def _on_off(seed, kind, off, min_valid):
    """The project plant's run ``seed`` with the shipped tunables and with ``off``: both complete, are of ``kind``
    and answer VALID for more than ``min_valid`` samples."""
    runs = run_seed("project", seed), run_seed("project", seed, overrides=off)
    for r in runs:
        assert "error" not in r, r.get("error")
        assert r["kind"] == kind
        assert r["counts"]["n_valid"] > min_valid
    return runs


def test_the_side_slip_observer_follows_a_car_sliding_out():
    """Calibration seed 98: a steady turn on 0.58 whose rear (cornering stiffness 0.72 x nominal) lets the car slide
    out over seconds, a_y - v_x r near -1.2 m/s^2, below the slide monitor. With the linear tires as a bound and the
    slow pull from its slip side (kernels/observer.py) the median slip-angle error where |a_y| >= 2 m/s^2 is below
    4.5 deg; switched off (the front's bound out of reach, the drift gain the full one) it is above (6.9 deg
    measured against 3.1; here it is the drift gain's: both axles pass their peaks, and the front's bound alone
    leaves it at 3.1 - the kernel tests cover the bound)."""
    from mufric_ecu.offline.suite import ALPHA_BIN_DEG

    on = run_seed("project", 98)
    off = run_seed("project", 98, overrides={"vy_front_tol_rad": 1.0, "tau_vy_drift_s": 1.0})
    for r in (on, off):
        assert "error" not in r, r.get("error")
        assert r["kind"] == "steady_cornering"
        assert np.sum(r["counts"]["alpha_hist"]) > 10_000  # the turn is scored (|a_y| >= 2 m/s^2 for seconds)
    p50_on = _hist_quantile(on["counts"]["alpha_hist"], ALPHA_BIN_DEG, 0.5)
    p50_off = _hist_quantile(off["counts"]["alpha_hist"], ALPHA_BIN_DEG, 0.5)
    assert p50_on < 4.5 < p50_off, (p50_on, p50_off)


def test_a_turn_in_s_slip_angle_is_carried_where_the_lateral_acceleration_is_high():
    """Calibration seed 106: a steady 0.43 g turn on a drawn road the tires reach 85-95 % of. The linear tires pull v_y
    toward their slip angle, a third of the truth's there; with the pull's time constant rising from 1 s at 0.1 g to
    8 s from 0.3 g (tau_vy_turn_s 8, kernels/observer.py vy_pull_gain; shipped off) the integration keeps the
    turn-in's slip angle: the median slip-angle error where |a_y| >= 2 m/s^2 is below 2.4 deg (1.40 measured) and
    every wheel is VALID for more than three quarters of its excited time (0.83-0.88); with the 1 s pull at every
    |a_y| (the default) the error is above (3.38) and a wheel is VALID for less than 0.65 of it (0.36-0.60). No false
    high or false low either way."""
    from mufric_ecu.offline.suite import ALPHA_BIN_DEG

    off, on = _on_off(106, "steady_cornering", {"tau_vy_turn_s": 8.0}, min_valid=5000)
    for r in (on, off):
        assert r["counts"]["false_high_events"] == 0 and r["counts"]["false_low_events"] == 0
        assert np.sum(r["counts"]["alpha_hist"]) > 10_000  # the turn is scored (|a_y| >= 2 m/s^2 for seconds)
    p50_on = _hist_quantile(on["counts"]["alpha_hist"], ALPHA_BIN_DEG, 0.5)
    p50_off = _hist_quantile(off["counts"]["alpha_hist"], ALPHA_BIN_DEG, 0.5)
    assert p50_on < 2.4 < p50_off, (p50_on, p50_off)
    share_on = [w["share_valid_when_excited"] for w in on["counts"]["wheels"].values()]
    share_off = [w["share_valid_when_excited"] for w in off["counts"]["wheels"].values()]
    assert len(share_on) == 4 and min(share_on) > 0.75, share_on
    assert min(share_off) < 0.65, share_off


def test_the_peak_passed_is_the_estimate_of_a_wheel_past_its_force_peak():
    """Calibration seed 112 brakes into ABS on a drawn tire whose sliding friction is 0.73 of its peak: past the peak
    the inversion reads the sliding friction. With the peak the sweep passed as the estimate's floor (kernels/fusion.py
    peak_track) the VALID p95 error of the run is below 0.2 (0.118 measured); switched off it is above 0.3 (0.378),
    the VALID time the same and no false high either way. The 5 ms utilisation's check of an observation
    (observed_refute_margin) withholds part of those sliding-read answers too (the peak off alone: p95 0.158, 6793
    VALID samples against 7590), so the case without the peak has it off as well."""
    from mufric_ecu.offline.suite import ERR_BIN

    off_both = {"peak_estimate": 0.0, "observed_refute_margin": 2.0}
    on, off = _on_off(112, "braking", off_both, min_valid=5000)  # the stop is scored
    for r in (on, off):
        assert r["counts"]["false_high_events"] == 0
    p95_on = _hist_quantile(np.asarray(on["counts"]["err_hist"]), ERR_BIN, 0.95)
    p95_off = _hist_quantile(np.asarray(off["counts"]["err_hist"]), ERR_BIN, 0.95)
    assert p95_on < 0.2 and p95_off > 0.3, (p95_on, p95_off)


def test_a_held_estimates_upper_bound_widens_past_a_patch_it_left():
    """Calibration seed 37: a gentle bend leaves a 0.26 patch for a 0.86 road; the front right, last observed at the
    patch's exit (0.24), holds that value while the tire, at 0.2 utilisation on the new road, shows nothing. With the
    held upper bound widening at 1/s (widen_per_s) the run has no false low; at the 0.1/s it had before, the front
    right's upper bound stayed 0.1-0.2 under the new road for 1.5 s (measured: two false-low events, the front right's
    and its left partner's; a calibration seed, so a regression check of the choice, not a measure of it). The
    hold's refutation by the tire's 5 ms utilisation (held_refute) ends that hold too, so the case without widening
    has it off as well: the test is of the two together, each of which avoids the false lows here."""
    # (with held_refute the front right's tire, once it uses more than the held value, ends the hold too: off here)
    # (saturation_soft_tire also takes VALID answers off this patch: 449 left of 800, still answered)
    on, off = _on_off(37, "friction_patch", {"widen_per_s": 0.1, "held_refute": 0.0}, min_valid=300)
    assert on["counts"]["false_low_events"] == 0
    assert off["counts"]["false_low_events"] >= 1



def test_a_held_estimate_the_tire_now_exceeds_is_not_kept():
    """Calibration seed 53: a bend over a 0.21 patch for a 0.85 road. The fronts, observed on the patch (0.13), held it
    after the exit while their 5 ms utilisation read 0.37 at once: without held_refute VALID 0.13 for 0.85, 0.72 off,
    for 0.25 s on both (a calibration seed, so a regression check of the choice, not a measure of it). With it the
    samples 0.5 off are a few cycles' (the 5 ms utilisation's rise), and the patch is still answered."""
    from mufric_ecu.offline.suite import ERR_BIN

    on, off = _on_off(53, "friction_patch", {"held_refute": 0.0}, min_valid=500)
    far = [int(np.asarray(r["counts"]["err_hist"])[int(round(0.5 / ERR_BIN)):].sum()) for r in (on, off)]
    assert far[0] <= 20 and far[1] >= 200, far


def test_a_tire_read_saturated_only_with_the_nominal_stiffness_is_not_observed():
    """Calibration seed 115, a slalom with torque gain errors on a drawn tire: without the softer-tire check
    (saturation_soft_tire 1) 2212 of 4964 VALID samples read more than 0.2 off the peak (low: slips of a tire softer
    than the nominal one read as saturation); with it (0.95) 119 of 2082 (measured; a calibration seed, so a
    regression check of the choice, not a measure of it)."""
    from mufric_ecu.offline.suite import ERR_BIN

    on, off = _on_off(115, "transient_cornering", {"saturation_soft_tire": 1.0}, min_valid=1000)
    far = [int(np.asarray(r["counts"]["err_hist"])[int(round(0.2 / ERR_BIN)):].sum()) for r in (on, off)]
    assert far[0] <= 300 and far[1] >= 1500, far


def test_an_observation_the_tire_now_exceeds_is_not_made():
    """Calibration seed 12, braking off 0.32 onto 0.97: the RLS utilisation and the inversion lag the rising force (0.57
    after 0.1 s while the tire used 0.9). Without the 5 ms utilisation's check (observed_refute_margin 2) 1378 of 14456
    VALID samples read more than 0.2 off; with it (0.15) 223 of 13293 (measured; a calibration seed, a regression
    check of the choice)."""
    from mufric_ecu.offline.suite import ERR_BIN

    on, off = _on_off(12, "friction_step", {"observed_refute_margin": 2.0}, min_valid=5000)
    far = [int(np.asarray(r["counts"]["err_hist"])[int(round(0.2 / ERR_BIN)):].sum()) for r in (on, off)]
    assert far[0] <= 500 and far[1] >= 1000, far
