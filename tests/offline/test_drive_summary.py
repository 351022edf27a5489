"""offline/drive_summary.py on a hand-made drive: a truth with a friction drop and outputs written to show
each check's case (what counts, what is excused, what is left out)."""

import numpy as np

from mufric_ecu.constants import ID_MU_WHEEL, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.offline.decode import Table, output_layout
from mufric_ecu.offline.drive_summary import plot, summarize

W = ("fl", "fr", "rl", "rr")
N = 4000  # 4 s at 1 kHz


def _truth(drop_at=2000):
    t = 1.0 + np.arange(N) / 1000.0
    tru = {"t": t, "ax": np.zeros(N), "ay": np.zeros(N)}
    for w in W:
        mu = np.where(np.arange(N) < drop_at, 0.9, 0.3)
        tru[f"mu_peak_x_{w}"] = mu
        tru[f"mu_peak_y_{w}"] = mu
        tru[f"mu_util_{w}"] = np.full(N, 0.02)
    return tru


def _table(outputs, t0=1.0):
    """outputs: {wheel: (est, lo, hi, status)} arrays of N; a MU_WHEEL frame per ms from t0."""
    _, names = output_layout()
    col = {n: i for i, n in enumerate(names)}
    vals = np.full((N, len(names)), np.nan)
    for w, (est, lo, hi, st) in outputs.items():
        W_ = w.upper()
        vals[:, col[f"MuEst_{W_}"]] = est
        vals[:, col[f"MuLo_{W_}"]] = lo
        vals[:, col[f"MuHi_{W_}"]] = hi
        vals[:, col[f"Status_{W_}"]] = st
    t_ns = ((t0 + np.arange(N) / 1000.0) * 1e9).astype(np.int64)
    return Table(names, t_ns, np.full(N, ID_MU_WHEEL), vals, None, [])


def _quiet():
    """Every wheel NOT_OBSERVABLE with wide bounds after a 0.3 s INVALID start-up."""
    st = np.full(N, float(ST_NOT_OBSERVABLE))
    st[:300] = ST_INVALID
    return {w: (np.full(N, np.nan), np.zeros(N), np.full(N, 1.3), st.copy()) for w in W}


def test_a_quiet_drive_is_all_cruise_and_has_no_events():
    s = summarize(_table(_quiet()), _truth(), 0.0)
    assert s["n_valid"] == 0 and s["coverage"] is None
    assert s["false_high"] == s["false_low"] == s["false_high_at_steps"] == 0
    assert s["cruise_not_observable"] == 1.0
    assert abs(s["cruise_s"] - 3.7) < 0.01  # everything after the start-up
    assert [d["caught_s"] for d in s["drops"]] == [None]  # the drop is there, nobody reported it


def test_the_drop_is_caught_when_the_new_friction_is_reported_and_the_step_grace_excuses_the_lag():
    out = _quiet()
    est = np.full(N, 0.9)
    est[2150:] = 0.32  # reports the new road 150 ms after the step
    st = np.full(N, float(ST_VALID))
    lo, hi = est - 0.05, est + 0.2
    lo[2000:2010] = 0.85  # 10 ms of the old lower bound after the step: a detection lag (excused)
    out["fl"] = (est, lo, hi, st)
    s = summarize(_table(out), _truth(), 0.0)
    (d,) = s["drops"]
    assert d["from"] == 0.9 and d["to"] == 0.3 and d["wheel"] == "FL"
    assert abs(d["caught_s"] - 0.150) < 0.002
    assert s["false_high_at_steps"] == 1 and s["false_high"] >= 1  # 2010-2150: the estimate itself is 0.9


def test_a_value_already_near_the_new_friction_before_the_step_caught_nothing():
    out = _quiet()
    est = np.full(N, 0.35)  # reads low all along (rising from a low start, say): no catch
    out["fl"] = (est, est - 0.05, np.full(N, 1.3), np.full(N, float(ST_VALID)))
    s = summarize(_table(out), _truth(), 0.0)
    assert s["drops"][0]["caught_s"] is None


def test_false_low_counts_on_any_bounded_output_and_coverage_only_on_valid():
    out = _quiet()
    hi = np.full(N, 1.3)
    hi[500:700] = 0.7  # NOT_OBSERVABLE, upper bound 0.2 under the truth: false low
    out["rr"] = (out["rr"][0], out["rr"][1], hi, out["rr"][3])
    est = np.full(N, 0.88)
    st = np.full(N, float(ST_NOT_OBSERVABLE))
    st[1000:1100] = ST_VALID
    hi2 = np.full(N, 1.3)
    hi2[1000:1050] = 0.85  # VALID, truth 0.9 above the bound by 0.05: not covered, not false low
    out["rl"] = (est, np.full(N, 0.8), hi2, st)
    s = summarize(_table(out), _truth(), 0.0)
    assert s["false_low"] == 1
    assert s["n_valid"] == 100 and abs(s["coverage"] - 0.5) < 1e-9
    assert abs(s["abs_err_p50"] - 0.02) < 1e-9  # 0.88 against 0.9
    assert abs(next(p for p in s["patches"] if p["mu"] == 0.9)["valid_wheel_s"] - 0.1) < 0.002


def test_the_cruise_waits_for_the_hold_after_an_excited_tire():
    tru = _truth()
    tru["mu_util_rl"][1000:1200] = 0.8  # near its limit for 0.2 s
    s = summarize(_table(_quiet()), tru, 0.0, cruise_after_s=1.0)
    # 3.7 s after the start-up, less the excited 0.2 s and the 1.0 s after it
    assert abs(s["cruise_s"] - 2.5) < 0.01


def test_the_offset_maps_receive_times_onto_the_truth_clock(tmp_path):
    out = _quiet()
    s = summarize(_table(out, t0=1001.0), _truth(), -1000.0)
    assert s["n_outputs"] == N
    assert summarize(_table(out, t0=1001.0), _truth(), 0.0)["n_outputs"] == 0  # no overlap: nothing scored
    plot(_table(out), _truth(), 0.0, tmp_path / "p.png", "test")
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_two_drops_to_the_same_friction_are_two_drops_and_a_catch_counts_on_its_patch_only():
    """0.9 -> 0.5 at 1.0 s, back to 0.9 at 2.0 s, 0.5 again at 3.0 s; the wheel answers 0.5 only on the
    second wet patch, and reads 0.55 VALID on the dry stretch between (a low estimate, no catch)."""
    tru = _truth()
    mu = np.full(N, 0.9)
    mu[1000:2000] = 0.5
    mu[3000:] = 0.5
    for w in W:
        tru[f"mu_peak_x_{w}"] = mu
        tru[f"mu_peak_y_{w}"] = mu
    out = _quiet()
    est = np.full(N, np.nan)
    st = np.full(N, float(ST_NOT_OBSERVABLE))
    est[2500:2600] = 0.55  # dry, VALID, low
    st[2500:2600] = ST_VALID
    est[3100:] = 0.5  # the second wet patch, caught 0.1 s in
    st[3100:] = ST_VALID
    out["fl"] = (est, est - 0.05, est + 0.3, st)
    s = summarize(_table(out), tru, 0.0)
    first, second = s["drops"]
    assert first["caught_s"] is None  # the dry stretch's 0.55 is not a catch of the first wet patch
    assert abs(second["caught_s"] - 0.1) < 0.002 and second["wheel"] == "FL"
    assert abs(s["valid_low_wheel_s"] - 0.1) < 0.002
