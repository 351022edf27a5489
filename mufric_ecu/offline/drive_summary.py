"""A drive's friction outputs against its truth, as a person would check them (``mufric-ecu demo``).

Input: the decoded output frames (offline/decode.py) and the simulator's truth, with the offset that maps
an output frame's time onto the truth's clock. Per wheel, the truth is the tire's peak friction
(``mu_peak_x_<wheel>``, what the road offers); a *patch* is one friction level of the drive. Reported:

* per patch, the VALID time summed over the wheels on it (wheel-seconds);
* error: the VALID estimates' absolute error against the truth (median and 95th percentile);
* coverage: the share of VALID wheel outputs whose bounds hold the truth;
* false high: a VALID or DEGRADED output whose estimate or lower bound is above the truth by more than
  ``MARGIN``, counted as events (runs of samples) apart from the samples within ``STEP_GRACE_S`` after a
  friction step on that wheel (no causal estimator sees a step before the contact: counted separately);
* false low: any output with bounds whose upper bound is below the truth by more than ``MARGIN``;
* low estimates: VALID estimates more than ``MARGIN`` under the truth (the bounds may still hold them);
* each friction drop (the wheels' n-th downward steps are the road's n-th drop) caught: per wheel, the
  time from its own step to its first VALID estimate within ``MARGIN`` of the new friction before its next
  friction change; the drop's figure is the quickest wheel's. A wheel whose estimate already read that
  close to the new friction just before the step (``PRE_S``: an estimate still rising from a low start,
  counted under low estimates) caught nothing and is left out;
* the cruise: outputs of steady driving (truth |a_x|, |a_y| under ``STEADY_MPS2``) with no tire working
  near its limit (truth utilisation under ``EXCITED`` of its peak) for ``cruise_after_s``, after the
  service's start-up (its first output that is not INVALID): the share reading NOT_OBSERVABLE.
"""

import numpy as np

from ..constants import ID_MU_WHEEL, ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from ..sim.truth import WHEELS

MARGIN = 0.1
STEP_GRACE_S = 0.02
STEADY_MPS2 = 0.5
STEP_MIN = 0.1  # a truth change larger than this between two samples is a friction step
TRUTH_KEYS = ("t", "ax", "ay", *(f"{k}_{w}" for k in ("mu_peak_x", "mu_peak_y", "mu_util") for w in WHEELS))
PRE_S = 0.05
EXCITED = 0.5  # a tire using this share of its peak friction works near its limit: no cruise


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the runs of True (end exclusive)."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    d = np.diff(m.view(np.int8))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def wheel_series(table, truth, offset_s: float) -> dict:
    """Per wheel the output series on the truth's clock: t, est, lo, hi, status (int), truth mu, and the
    truth's a_x, a_y at the same samples."""
    cols = {c: i for i, c in enumerate(table.columns)}
    rows = table.ids == ID_MU_WHEEL
    v = table.values[rows]
    t = table.t_ns[rows] / 1e9 + offset_s
    tt = truth["t"]
    idx = np.clip(np.round((t - tt[0]) * 1000.0).astype(np.int64), 0, tt.size - 1)
    inside = (t >= tt[0] - 0.0005) & (t <= tt[-1] + 0.0005)  # within half a truth sample
    out = {"t": t[inside], "ax": truth["ax"][idx][inside], "ay": truth["ay"][idx][inside], "wheels": {}}
    peak = {w: np.maximum(truth[f"mu_peak_x_{w}"], truth[f"mu_peak_y_{w}"])[idx][inside] for w in WHEELS}
    out["excited"] = np.any([truth[f"mu_util_{w}"][idx][inside] >= EXCITED * peak[w] for w in WHEELS], axis=0)
    for w in WHEELS:
        W = w.upper()
        st = v[:, cols[f"Status_{W}"]]
        st = np.where(np.isfinite(st), st, ST_INVALID).astype(np.int64)
        out["wheels"][w] = {"est": v[:, cols[f"MuEst_{W}"]][inside], "lo": v[:, cols[f"MuLo_{W}"]][inside],
                            "hi": v[:, cols[f"MuHi_{W}"]][inside], "status": st[inside],
                            "truth": truth[f"mu_peak_x_{w}"][idx][inside].astype(np.float64)}
    return out


def summarize(table, truth, offset_s: float, cruise_after_s: float = 2.0) -> dict:
    """The checks of the module docstring over one drive. ``cruise_after_s``: steady driving counts as the
    cruise after this long (the estimator's hold of an observed value, tunables ``hold_s``)."""
    s = wheel_series(table, truth, offset_s)
    t = s["t"]
    if t.size < 2:
        return {"n_outputs": int(t.size)}
    dt = float(np.median(np.diff(t)))
    levels = sorted({round(float(x), 3) for w in WHEELS for x in np.unique(s["wheels"][w]["truth"])}, reverse=True)
    patches = {mu: 0.0 for mu in levels}
    n_valid = n_cov = 0
    fh = fh_step = fl = 0
    drops: dict[int, dict] = {}
    low_n = 0
    errs = []
    steady = (np.abs(s["ax"]) < STEADY_MPS2) & (np.abs(s["ay"]) < STEADY_MPS2) & ~s["excited"]
    started = np.any([s["wheels"][w]["status"] != ST_INVALID for w in WHEELS], axis=0)
    if started.any():
        steady[: int(np.argmax(started))] = False
    # and cruise_after_s after the last excited sample (an observed value is held that long)
    k_exc = np.maximum.accumulate(np.where(s["excited"], np.arange(t.size), -1))
    cruise = steady & ((k_exc < 0) | (t - t[np.maximum(k_exc, 0)] >= cruise_after_s))
    cruise_n = 0
    cruise_no = 0
    for w in WHEELS:
        d = s["wheels"][w]
        mu, est, lo, hi, st = d["truth"], d["est"], d["lo"], d["hi"], d["status"]
        valid = st == ST_VALID
        for lvl in levels:
            patches[lvl] += float(np.count_nonzero(valid & (np.abs(mu - lvl) < 1e-3))) * dt
        n_valid += int(valid.sum())
        low_n += int(np.count_nonzero(valid & (est < mu - MARGIN)))
        errs.append(np.abs(est[valid] - mu[valid]))
        n_cov += int(np.count_nonzero(valid & (lo <= mu + 1e-9) & (mu <= hi + 1e-9)))
        steps = np.flatnonzero(np.abs(np.diff(mu)) > STEP_MIN) + 1
        t_steps = t[steps]
        answer = (st == ST_VALID) | (st == ST_DEGRADED)
        high = answer & ((lo > mu + MARGIN) | (est > mu + MARGIN))
        grace = np.zeros(t.size, bool)
        for ts in t_steps:
            grace |= (t >= ts) & (t <= ts + STEP_GRACE_S)
        fh += len(_runs(high & ~grace))
        fh_step += len(_runs(high & grace))
        bounded = (st != ST_INVALID) & np.isfinite(lo) & np.isfinite(hi)
        fl += len(_runs(bounded & (hi < mu - MARGIN)))
        changes = np.flatnonzero(np.diff(mu) != 0) + 1  # the end of each level's run
        ordinal = 0
        for k in steps:
            if mu[k] >= mu[k - 1]:
                continue
            d_k = drops.setdefault(ordinal, {"from": round(float(mu[k - 1]), 3), "to": round(float(mu[k]), 3),
                                             "t_s": float(t[k]), "caught_s": None, "wheel": None})
            ordinal += 1
            d_k["t_s"] = min(d_k["t_s"], float(t[k]))  # where the first wheel meets it
            near_new = valid & (np.abs(est - mu[k]) <= MARGIN)
            if np.any(near_new[:k] & (t[:k] >= t[k] - PRE_S)):
                continue
            nxt = changes[changes > k]
            end = int(nxt[0]) if nxt.size else t.size  # this patch only
            after = k + np.flatnonzero(near_new[k:end])
            caught = float(t[after[0]] - t[k]) if after.size else None
            if caught is not None and (d_k["caught_s"] is None or caught < d_k["caught_s"]):
                d_k["caught_s"] = caught
                d_k["wheel"] = w.upper()
        cruise_n += int(cruise.sum())
        cruise_no += int(np.count_nonzero(cruise & (st == ST_NOT_OBSERVABLE)))
    return {"n_outputs": int(t.size), "duration_s": float(t[-1] - t[0]),
            "patches": [{"mu": lvl, "valid_wheel_s": patches[lvl]} for lvl in levels],
            "n_valid": n_valid, "coverage": n_cov / n_valid if n_valid else None,
            "abs_err_p50": float(np.median(np.concatenate(errs))) if n_valid else None,
            "abs_err_p95": float(np.percentile(np.concatenate(errs), 95)) if n_valid else None,
            "valid_low_wheel_s": low_n * dt,
            "false_high": fh, "false_high_at_steps": fh_step, "false_low": fl,
            "drops": sorted(drops.values(), key=lambda x: x["t_s"]),
            "cruise_s": float(cruise.sum()) * dt,
            "cruise_not_observable": cruise_no / cruise_n if cruise_n else None}


def plot(table, truth, offset_s: float, path, title: str) -> None:
    """Estimate and bounds against the truth per wheel, the status as a colour band (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = wheel_series(table, truth, offset_s)
    t = s["t"]
    colours = {ST_VALID: "tab:green", ST_DEGRADED: "gold", ST_NOT_OBSERVABLE: "lightsteelblue",
               ST_INVALID: "tab:red"}
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for ax, w in zip(axes, WHEELS, strict=True):
        d = s["wheels"][w]
        ax.fill_between(t, d["lo"], d["hi"], color="tab:blue", alpha=0.2, lw=0, label="bounds")
        ax.plot(t, d["est"], color="tab:blue", lw=1.2, label="estimate")
        ax.plot(t, d["truth"], color="black", lw=1.2, label="truth (peak friction)")
        for code, c in colours.items():
            for a, b in _runs(d["status"] == code):
                ax.axvspan(t[a], t[b - 1], ymin=0.0, ymax=0.04, color=c, lw=0)
        ax.set_ylim(0, 1.35)
        ax.set_ylabel(f"{w.upper()} friction")
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[0].set_title(title + "\n(status band at the bottom: green VALID, blue NOT_OBSERVABLE, red INVALID)",
                      fontsize=10)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
