"""Issue 5's accuracy gate: every committed fixture against fixtures/targets.yaml, through the same
evaluate() as `mufric-ecu eval --fixtures`. The misses of today are listed, with why, in
fixtures/known_misses.yaml with their bounds: a miss not listed is a regression, a listed miss beyond its
bound is one too, a listed target that is met must be deleted from the list (so the list is the truth about
the estimator, and targets.yaml is never loosened)."""

import numpy as np
import pytest

from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ST_VALID
from mufric_ecu.offline.evaluate import check_targets, compare_known, evaluate, load_known_misses, load_targets
from mufric_ecu.resources import data_dir
from mufric_ecu.sim.fixtures import ALL_FIXTURES, fixture_trace


@pytest.fixture(scope="module")
def results():
    v = load_vehicle()
    p = load_profile("native", v)
    targets = load_targets(data_dir("fixtures") / "targets.yaml")
    out = {}
    for n in ALL_FIXTURES:
        rep = evaluate(fixture_trace(n), p, v)
        out[n] = (check_targets(rep, targets), rep)
    return out


def test_every_fixture_meets_its_targets_but_the_listed_misses(results):
    known = load_known_misses(data_dir("fixtures") / "known_misses.yaml")
    known = {k: v for k, v in known.items() if not k.startswith("suite:")}  # tests/offline/test_suite.py's
    assert set(known) <= set(ALL_FIXTURES), "known_misses.yaml names a fixture that does not exist"
    new, fixed, worse = [], [], []
    for name, (res, rep) in results.items():
        assert res, f"{name}: no targets checked"
        names = {r["name"] for r in res}
        listed = known.get(name, {})
        assert set(listed) <= names, f"{name}: known_misses.yaml lists targets that do not exist: {set(listed) - names}"
        value = {r["name"]: (r["value"], r["target"]) for r in res}
        n, f, w = compare_known(res, listed, rep)
        new += [f"{name}: {m} = {value[m][0]} (target {value[m][1]})" for m in n]
        fixed += [f"{name}: {m} = {value[m][0]}" for m in f]
        worse += [f"{name}: {m}" for m in w]
    assert known, "no known misses loaded"
    assert not new, "targets newly missed (regressions):\n" + "\n".join(new)
    assert not worse, "known misses beyond their bounds (regressions):\n" + "\n".join(worse)
    assert not fixed, "targets now met: delete them from fixtures/known_misses.yaml:\n" + "\n".join(fixed)


def test_the_known_misses_file_is_checked(tmp_path):
    from mufric_ecu.errors import ConfigError

    p = tmp_path / "k.yaml"
    p.write_text("song_t3_7: [wheels.fl.coverage]\n")
    with pytest.raises(ConfigError, match="must map metric paths"):
        load_known_misses(p)
    p.write_text("song_t3_7:\n  wheels.fl.false_high_events: detection lag\n")  # a reason without a bound
    with pytest.raises(ConfigError, match="needs 'why' and 'bound'"):
        load_known_misses(p)
    p.write_text("song_t3_7:\n  wheels.fl.coverage: {why: x, bound: 0.5, longest_s: 1}\n")
    with pytest.raises(ConfigError, match="false_high_events only"):
        load_known_misses(p)


def test_a_known_miss_that_gets_worse_fails(results):
    """song_t3_7 FL is listed for one 6 ms false-high event: 40 events lasting 2 s are a regression, as is a
    longer single event; the measured run itself is within its bound."""
    known = load_known_misses(data_dir("fixtures") / "known_misses.yaml")
    res, rep = results["song_t3_7"]
    listed = known["song_t3_7"]
    name = "wheels.fl.false_high_events"
    assert name in listed
    assert compare_known(res, listed, rep)[2] == []
    inflated = [dict(r, value=40, **{"pass": False}) if r["name"] == name else r for r in res]
    rep40 = dict(rep, wheels=dict(rep["wheels"], fl=dict(rep["wheels"]["fl"], false_high_events=40,
                                                          false_high_longest_s=2.0)))
    worse = compare_known(inflated, listed, rep40)[2]
    assert len(worse) == 1 and worse[0].startswith(name) and "40" in worse[0]
    one_long = [dict(r, value=1, **{"pass": False}) if r["name"] == name else r for r in res]
    rep_long = dict(rep, wheels=dict(rep["wheels"], fl=dict(rep["wheels"]["fl"], false_high_longest_s=2.0)))
    worse = compare_known(one_long, listed, rep_long)[2]
    assert len(worse) == 1 and "longest event 2.0 s" in worse[0]
    # a miss with no value today (iso3888_mu04: no excited sample) that gains one must be re-measured
    res_i, rep_i = results["iso3888_mu04"]
    gained = [dict(r, value=0.1, **{"pass": False}) if r["name"] == "wheels.fl.share_valid_when_excited" else r
              for r in res_i]
    worse = compare_known(gained, known["iso3888_mu04"], rep_i)[2]
    assert len(worse) == 1 and "re-measure" in worse[0]


def _rear_low_valid_s(rep, below=0.3):
    """Seconds per rear wheel of VALID estimates more than ``below`` under the truth (1 kHz series)."""
    s = rep["_series"]
    dt = float(np.median(np.diff(s["t"])))
    return [float(np.sum((s["wheels"][w]["status"] == ST_VALID)
                         & (s["wheels"][w]["est"] < s["wheels"][w]["truth"] - below))) * dt for w in ("rl", "rr")]


def test_the_steady_state_guard_keeps_a_brake_release_from_reading_low_grip(results):
    """demo_drive's first ABS stop on 0.9: at the release the slip collapses while its window average still reads
    saturated, and the inversion reads a low friction VALID, held through the pull-away after it (the rears 0.45 on
    0.9 for 2.5 s). The guard (steady_ratio) stops it: switched off (a ratio no transient reaches), the rears read
    more than 0.3 low for over 1.5 s each; on, 0.27 s (the stop's own ABS onset). Its other case, the lane change's
    steering reversal (the RLS lagging through zero), is also kept by the inversion's one time span since
    2026-12-24: with the guard, the road floor and the bias widening off it no longer reads low."""
    _, rep = results["demo_drive"]
    assert [rep["wheels"][w]["false_low_events_bounded"] for w in ("fl", "fr", "rl", "rr")] == [0, 0, 0, 0]
    v = load_vehicle()
    off = evaluate(fixture_trace("demo_drive"), load_profile("native", v), v, overrides={"steady_ratio": 100.0})
    assert all(x <= 0.5 for x in _rear_low_valid_s(rep)), _rear_low_valid_s(rep)
    assert all(x >= 1.5 for x in _rear_low_valid_s(off)), _rear_low_valid_s(off)


def test_pulling_away_while_steering_reads_no_low_grip(results):
    """creep_stop_go pulls away at about 1 m/s^2 while steering. Its inner wheels roll slower than the centre of
    mass: taken at the centre of mass's v_x (the paper's (19)) they read 1-6 % braked at 2 m/s, which the inversion
    read as tires sliding at their tiny utilisation (VALID 0.0-0.1 on 0.9 for 2 s, three wheels; then the slip's dead
    band vx_err_mps / v_x covered it). The slips at each wheel's own centre (kernels/slip.py) read none, and no wheel
    reads VALID more than 0.2 under the truth, with the dead band (its own test: tests/estimation/test_step.py) or
    without it."""
    _, rep = results["creep_stop_go"]
    assert [rep["wheels"][w]["false_low_events_bounded"] for w in ("fl", "fr", "rl", "rr")] == [0, 0, 0, 0]
    assert all(rep["wheels"][w]["s_below_v_min"] > 3.0 for w in ("fl", "fr", "rl", "rr"))  # it does go slow
    v = load_vehicle()
    off = evaluate(fixture_trace("creep_stop_go"), load_profile("native", v), v, overrides={"vx_err_mps": 0.0})

    def low_valid_s(r):
        s = r["_series"]
        dt = float(np.median(np.diff(s["t"])))
        return sum(float(np.sum((d["status"] == ST_VALID) & (d["est"] < d["truth"] - 0.2))) * dt
                   for d in s["wheels"].values())

    assert low_valid_s(rep) == 0.0
    assert low_valid_s(off) == 0.0
