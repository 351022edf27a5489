"""Accuracy metrics on synthetic channels with known answers, targets, and one end-to-end evaluation."""

import json

import numpy as np
import pytest

from mufric_ecu.constants import ST_DEGRADED, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.offline.evaluate import _events, channel_metrics, check_targets, oracle_excited_share


def test_event_counting():
    assert _events([0, 1, 1, 0, 1, 0, 0, 1]) == 3
    assert _events([1, 1]) == 1 and _events([]) == 0


def test_channel_metrics_known_answers():
    t = np.arange(400) * 0.01
    truth = np.where(t < 2.0, 0.8, 0.2)
    est = truth + 0.02
    est[(t >= 2.0) & (t < 2.3)] = 0.8  # lags the step by 0.3 s
    lo, hi = est - 0.1, est + 0.1
    status = np.full(t.size, ST_VALID)
    status[:50] = ST_NOT_OBSERVABLE
    status[50:60] = ST_DEGRADED
    m = channel_metrics(t, est, lo, hi, status, truth)
    assert m["share_valid"] == pytest.approx(340 / 400)
    assert m["share_not_observable"] == pytest.approx(50 / 400) and m["share_degraded"] == pytest.approx(10 / 400)
    assert m["step_settling_s"] == pytest.approx(0.3, abs=0.011)
    assert m["false_low_events"] == 0
    assert m["false_high_events"] == 1  # the lag: estimate 0.8 on a 0.2 road, one run
    assert m["false_high_longest_s"] == pytest.approx(0.3, abs=1e-9)  # 30 samples of 0.01 s
    assert m["coverage"] == pytest.approx((340 - 30) / 340)
    assert m["mean_bound_width"] == pytest.approx(0.2)


def test_oracle_excitation_of_a_brush_tire_at_known_sliding_shares():
    """A brush tire on 0.4 (its cornering stiffness 15 /rad per unit load, pure side slip) at sliding share
    s = 0.4 for 1 s, then 0.8 for 1 s: both excited (utilisation 78 % and 99 % of the peak), only the second at
    eps_min 0.55; the first 0.5 s are left out as in channel_metrics, and a 0.2 share (49 %) is not excited.
    The oracle reads the excitation from the true force against the true linear tire: given another tire's
    stiffness (the estimator's nominal one, say) it reads another excitation."""
    from mufric_ecu.offline.evaluate import true_excitation

    mu, c, fz = 0.4, 15.0, 4000.0
    t = np.arange(2500) * 1e-3
    s = np.where(t < 0.5, 0.8, np.where(t < 1.5, 0.4, np.where(t < 2.5, 0.8, 0.2)))
    s[2400:] = 0.2
    alpha = 3.0 * mu * s / c
    util = mu * (1.0 - (1.0 - s) ** 3)
    zero = np.zeros(t.size)
    fy = util * fz

    def oracle(u, k_y):
        return oracle_excited_share(u, np.full(t.size, mu), zero, u * fz, np.full(t.size, fz), zero, alpha, t, 20.0,
                                    k_y, 0.55)

    np.testing.assert_allclose(true_excitation(zero, fy, np.full(t.size, fz), zero, alpha, 20.0, c), s, atol=1e-9)
    share, med = oracle(util, c)
    assert share == pytest.approx(900 / 1900, abs=1e-3)  # 0.8 on [1.5, 2.4), 0.4 on [0.5, 1.5)
    assert med == pytest.approx(0.4, abs=1e-6)
    assert oracle(util * 0.5, c) == (None, None)
    stiffer = oracle(util, 1.5 * c)  # a linear tire 50 % stiffer sees the same force as more saturated
    assert stiffer[1] > 0.5 and stiffer[0] > share

def test_targets_expand_wheels_and_flag_misses():
    rep = {"scenario": "x", "wheels": {w: {"coverage": 0.95} for w in ("fl", "fr", "rl", "rr")},
           "road": {"rmse": 0.2}}
    rep["wheels"]["rr"]["coverage"] = 0.5
    res = check_targets(rep, {"all": [{"metric": "wheels.*.coverage", "min": 0.9}],
                              "x": [{"metric": "road.rmse", "max": 0.1}, {"metric": "road.missing", "max": 1}]})
    bad = {r["name"] for r in res if not r["pass"]}
    assert bad == {"wheels.rr.coverage", "road.rmse", "road.missing"}  # a metric that is absent never passes
    rep["wheels"]["rr"] = {"coverage": None, "n_valid": 0}  # never VALID: coverage over VALID samples is n/a
    res = check_targets(rep, {"all": [{"metric": "wheels.*.coverage", "min": 0.9}]})
    assert all(r["pass"] for r in res) and [r for r in res if r.get("note")][0]["name"] == "wheels.rr.coverage"

    # an error of 0.05 as the decoded float32 output makes it (song_t3_3: 0.0500000059604645) meets a 0.05
    # target; a step more does not
    for err, ok in ((0.05 + 6e-9, True), (0.06, False), (0.0501, False)):
        rep = {"scenario": "x", "road": {"max_abs_err_after_settle": err}}
        (r,) = check_targets(rep, {"x": [{"metric": "road.max_abs_err_after_settle", "max": 0.05}]})
        assert r["pass"] is ok, err


def _exit_code_of(report) -> int:
    """eval's exit code for one trace's report: 1 when a target was missed."""
    return 1 if any(not t["pass"] for t in report["targets"]) else 0


def test_eval_end_to_end_writes_report_summary_and_plots(tmp_path):
    from mufric_ecu.cli.main import main

    sc = tmp_path / "brake.yaml"
    sc.write_text("duration_s: 4\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                  "driver: {brake_torque_nm: [[1.0, 0], [1.2, 2500]], abs: true}\n")
    assert main(["sim", str(sc), "-o", str(tmp_path / "brake.log.gz")]) == 0
    code = main(["eval", str(tmp_path / "brake.log.gz"), "--report", str(tmp_path / "rep")])
    rep = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert rep["targets"] and code == _exit_code_of(rep)  # this scenario has only the 'all' targets
    assert rep["scenario"] == "brake" and set(rep["wheels"]) == {"fl", "fr", "rl", "rr"}
    fl = rep["wheels"]["fl"]
    assert 0.0 <= fl["share_valid"] <= 1.0 and "force_rel_l2_braking" in fl
    assert fl["force_rel_l2_braking"] < 1.0  # the estimator's braking force is in the truth's neighbourhood
    # ABS braking on 0.5: the RLS friction in use follows the truth's utilisation (0.5 on the road at most)
    assert abs(fl["util_median_err"]) < 0.1 and fl["util_p95_abs_err"] < 0.5
    assert {t["name"] for t in rep["targets"]} >= {"wheels.fl.coverage", "wheels.rr.false_high_events"}
    assert (tmp_path / "rep" / "friction.png").stat().st_size > 10_000
    assert "| fl |" in (tmp_path / "rep" / "summary.md").read_text()


def test_eval_set_overrides_a_tunable_and_rejects_unknown_keys(tmp_path, capsys):
    from mufric_ecu.cli.main import main
    from mufric_ecu.sim.fixtures import fixture_trace

    trace = str(fixture_trace("split_mu_braking"))
    code_a = main(["eval", trace, "--no-plots", "--report", str(tmp_path / "a")])
    code_b = main(["eval", trace, "--no-plots", "--set", "util_margin=0.4", "--report", str(tmp_path / "b")])
    err = capsys.readouterr().err
    assert "overrides {'util_margin': 0.4}" in err and "false-high" in err
    a, b = (json.loads((tmp_path / d / "report.json").read_text()) for d in "ab")
    assert a["targets"] and code_a == _exit_code_of(a)
    assert b["targets"] == [] and code_b == 0  # overridden tunables are not judged against the targets
    assert b["overrides"] == {"util_margin": 0.4}
    # a lower bound 0.35 further below the utilisation: wider bounds wherever a wheel is VALID
    assert b["wheels"]["fl"]["mean_bound_width"] > a["wheels"]["fl"]["mean_bound_width"] + 0.1
    assert main(["eval", trace, "--set", "nonesuch=1", "--report", str(tmp_path / "c")]) == 2
    assert main(["eval", trace, "--set", "eps_min=7", "--report", str(tmp_path / "c")]) == 2
    assert "eps_min must be in [0.0, 1.0]" in capsys.readouterr().err


def test_ablation_no_torque_share_shows_what_the_wheel_torques_contribute(tmp_path):
    """split_mu_braking (left 0.9, right 0.2, ABS): with the wheel torques each wheel's braking force is its
    own; without them (9)/(13) share each axle's force by load, and the 0.2 side is credited with the mean."""
    from mufric_ecu.cli.eval import ABLATION_NAMES
    from mufric_ecu.cli.main import main
    from mufric_ecu.offline.evaluate import ABLATIONS
    from mufric_ecu.sim.fixtures import fixture_trace

    assert set(ABLATION_NAMES) == set(ABLATIONS)
    trace = str(fixture_trace("split_mu_braking"))
    code_a = main(["eval", trace, "--no-plots", "--report", str(tmp_path / "a")])
    code_b = main(["eval", trace, "--no-plots", "--ablation", "no-torque-share", "--report", str(tmp_path / "b")])
    ra, rb = (json.loads((tmp_path / d / "report.json").read_text()) for d in "ab")
    assert code_a == _exit_code_of(ra) and rb["targets"] == [] and code_b == 0
    a, b = ra["wheels"], rb["wheels"]
    for w in ("fr", "rr"):  # the low side
        assert a[w]["force_rel_l2_braking"] < 0.3 < b[w]["force_rel_l2_braking"]
        assert a[w]["util_p95_abs_err"] < b[w]["util_p95_abs_err"]
