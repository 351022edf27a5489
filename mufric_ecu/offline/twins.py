"""Twin plants: what tells two steady turns with different slip angles apart.

In a steady turn (yaw rate and steering at rest) the body's side-slip velocity v_y leaves a_y, the rates and the
steering angle alone - they are fixed by the axle forces, the speed and the path, and the axles' slip-angle
difference delta - L r / v_x is fixed too. A second plant whose tires give the same axle forces at slip angles
shifted by ``eps`` on both axles (and, with ``friction_ratio``, on a road of another peak friction) then reads the
same in those inputs while its slip angles are not the same. What is left to tell them apart is the longitudinal
equation of motion, a_x = v_x' - v_y r (at a steady speed the accelerometer reads -v_y r), and second-order terms
of the wheel speeds (cos alpha of the wheel plane; the combined-slip coupling of a driven wheel).

``twin_draw`` builds the twin from a randomised suite run's own plant (sim/randomize.py): each axle's cornering
stiffness p_ky1 is scaled so that the axle's lateral force, by the plant's own tire model (sim/tire.py) at the
run's steady operating point, is unchanged; ``compare`` simulates both with the same scenario and sensor seed and
reports the inputs' differences in units of their noise, the a_x difference against -delta(v_y r), the truths'
differences and the estimator's outputs on both (docs/generalisation.md). The oracle is the plant's truth.
"""

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ConfigError

WHEELS = ("fl", "fr", "rl", "rr")
STEADY_S = 2.0  # the run's last seconds are its steady window: the steering ramp has long settled by then
STEADY_R_SPREAD = 0.01  # rad/s: a yaw rate moving more than this over the window is not a steady turn
K_LO, K_HI, K_STEPS = 0.2, 5.0, 80  # the stiffness scale's scan (geometric) for the first root on the rising branch
FX_MIN = 50.0  # N: an axle's longitudinal force below this keeps its slip stiffness (nothing to match)


def scaled_tire(tp, d: str, s: float):
    """``tp`` (sim/tire.py TIRE_COEFFS vector) with direction ``d``'s ('x' or 'y') slip stiffness scaled by ``s``
    and its E re-solved so that the pure-slip peak stays at the same slip, as the suite draws its tires
    (sim/randomize.py ``_axle_tire``: the peak's slip is a factor of its own); E is clipped as there. Returns
    (vector, the peak's slip over the original's: 1 unless the clip moved it)."""
    from ..sim.randomize import peak_bx, solve_e
    from ..sim.tire import T_PCX1, T_PCY1, T_PDX1, T_PDY1, T_PEX1, T_PEY1, T_PKX1, T_PKY1

    pc, pd, pk, pe = (T_PCX1, T_PDX1, T_PKX1, T_PEX1) if d == "x" else (T_PCY1, T_PDY1, T_PKY1, T_PEY1)
    q = tp.copy()
    if s == 1.0:
        return q, 1.0
    b = abs(tp[pk]) / (tp[pc] * tp[pd])
    x_peak = peak_bx(tp[pc], tp[pe]) / b
    q[pk] = tp[pk] * s
    q[pe] = solve_e(tp[pc], b * s * x_peak)
    return q, peak_bx(q[pc], q[pe]) / (b * s) / x_peak


def _axle_forces(tp, alphas, fzs, kappas, mu, similarity, sx, sy, eps):
    """The axle's (F_x, F_y) on the tire scaled by ``sx``, ``sy`` (``scaled_tire``), slip angles ``eps`` larger."""
    from ..sim.tire import TIRE_MF, tire_forces

    q = scaled_tire(scaled_tire(tp, "x", sx)[0], "y", sy)[0]
    fx = fy = 0.0
    for a, fz, k, m in zip(alphas, fzs, kappas, mu, strict=True):
        f = tire_forces(TIRE_MF, k, a + eps, fz, m, q, similarity)
        fx += f[0]
        fy += f[1]
    return fx, fy


def _root(f, what: str) -> float:
    """The smallest scale in [K_LO, K_HI] where ``f`` (negative at K_LO) turns positive: the rising branch's root.
    Beyond the peak f falls again towards the sliding force, so the scan goes up from the bottom."""
    lo = K_LO
    if not f(lo) < 0.0:
        raise ConfigError(f"no {what} factor in [{K_LO}, {K_HI}] matches the axle's force: even {K_LO} x the "
                          "stiffness gives more")
    for j in range(1, K_STEPS + 1):
        hi = K_LO * (K_HI / K_LO) ** (j / K_STEPS)
        if f(hi) >= 0.0:
            break
        lo = hi
    else:
        raise ConfigError(f"no {what} factor in [{K_LO}, {K_HI}] matches the axle's force: the axle is at or past "
                          "its peak")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _direction(tp, alphas, fzs, kappas, mu, similarity) -> float:
    """+1 or -1: the sign of the axle's lateral force, the direction in which its slip angles grow by eps."""
    return 1.0 if _axle_forces(tp, alphas, fzs, kappas, mu, similarity, 1.0, 1.0, 0.0)[1] >= 0.0 else -1.0


def stiffness_scale(tp, alphas, fzs, kappas, mu_a, mu_b, similarity, eps, sx: float = 1.0) -> float:
    """The factor on p_ky1 (``scaled_tire``) that gives the axle (its wheels' slip angles, loads, slip ratios) the
    same lateral force at slip angles ``eps`` larger in magnitude on friction ``mu_b`` (p_kx1 scaled by ``sx``) as
    the tire ``tp`` has at ``alphas`` on ``mu_a``. Raises ConfigError where no factor in [K_LO, K_HI] does."""
    target = _axle_forces(tp, alphas, fzs, kappas, mu_a, similarity, 1.0, 1.0, 0.0)[1]
    sign = _direction(tp, alphas, fzs, kappas, mu_a, similarity)
    return _root(lambda s: sign * (_axle_forces(tp, alphas, fzs, kappas, mu_b, similarity, sx, s, sign * eps)[1]
                                   - target), "cornering-stiffness")


def slip_stiffness_scale(tp, alphas, fzs, kappas, mu_a, mu_b, similarity, eps, sy: float) -> float:
    """The factor on p_kx1 that gives the axle the same longitudinal force at the same slip ratios on the twin's
    tire (p_ky1 scaled by ``sy``, slip angles ``eps`` larger as in ``stiffness_scale``): a driven wheel then turns
    as fast on both. 1.0 where the axle's force is below FX_MIN."""
    target = _axle_forces(tp, alphas, fzs, kappas, mu_a, similarity, 1.0, 1.0, 0.0)[0]
    if abs(target) < FX_MIN:
        return 1.0
    sign = 1.0 if target >= 0.0 else -1.0
    e = _direction(tp, alphas, fzs, kappas, mu_a, similarity) * eps
    return _root(lambda s: sign * (_axle_forces(tp, alphas, fzs, kappas, mu_b, similarity, s, sy, e)[0]
                                   - target), "slip-stiffness")


def steady_index(truth: dict, t_s: np.ndarray) -> tuple[int, int]:
    """The run's steady window [i0, i1) (its last STEADY_S seconds); ConfigError where the turn is not steady."""
    i1 = t_s.size
    i0 = int(np.searchsorted(t_s, t_s[-1] - STEADY_S))
    r = truth["yaw_rate"][i0:i1]
    if np.ptp(r) > STEADY_R_SPREAD or np.abs(r).mean() < 0.05:
        raise ConfigError(f"the run's last {STEADY_S:.0f} s are not a steady turn (yaw rate "
                          f"{r.min():+.3f}..{r.max():+.3f} rad/s): twins need one")
    return i0, i1


def twin_draw(draw, truth: dict, i: int, eps_rad: float, friction_ratio: float = 1.0):
    """(twin PlantDraw, per-axle scales {"y", "x"}, per-axle peak-slip factors {"y", "x"}): ``draw``'s plant with each
    axle's cornering stiffness scaled (``scaled_tire``: the peak's slip kept) so that, at the steady operating point
    of sample ``i`` of its ``truth`` on a road ``friction_ratio`` times as grippy, the axle's lateral force is the
    same at slip angles ``eps_rad`` larger, and its slip stiffness so that its longitudinal force is the same at the
    same slip ratio (a driven axle's wheels turn alike). The peak-slip factors are the suite's (its drawn factor
    times what E's clip moved the peak)."""
    from ..sim.tire import TIRE_COEFFS, tire_vector

    out = {}
    scales = {}
    peak_f = {}
    peak = dict(draw.peak_slip)
    for axle, wheels, key in (("front", ("fl", "fr"), "tire_front"), ("rear", ("rl", "rr"), "tire_rear")):
        tp = tire_vector(getattr(draw, key))
        a = [float(truth[f"alpha_{w}"][i]) for w in wheels]
        fz = [float(truth[f"fz_{w}"][i]) for w in wheels]
        k = [float(truth[f"slip_{w}"][i]) for w in wheels]
        mu = [float(truth[f"mu_road_{w}"][i]) for w in wheels]
        mu_b = [m * friction_ratio for m in mu]
        sy = stiffness_scale(tp, a, fz, k, mu, mu_b, draw.similarity, eps_rad)
        sx = slip_stiffness_scale(tp, a, fz, k, mu, mu_b, draw.similarity, eps_rad, sy)
        sy = stiffness_scale(tp, a, fz, k, mu, mu_b, draw.similarity, eps_rad, sx)
        qx, mx = scaled_tire(tp, "x", sx)
        q, my = scaled_tire(qx, "y", sy)
        out[key] = dict(zip(TIRE_COEFFS, q.tolist(), strict=True))
        scales[axle] = {"y": sy, "x": sx}
        peak_f[axle] = {"x": draw.factors["peak_slip_x"] * mx, "y": draw.factors["peak_slip_y"] * my}
        peak[f"x_{axle}"] = draw.peak_slip[f"x_{axle}"] * mx
        peak[f"y_{axle}_rad"] = draw.peak_slip[f"y_{axle}_rad"] * my
    f = dict(draw.factors)
    for axle in ("front", "rear"):
        f[f"stiffness_y_{axle}"] *= scales[axle]["y"]
        f[f"stiffness_x_{axle}"] *= scales[axle]["x"]
    return dataclasses.replace(draw, factors=f, peak_slip=peak, **out), scales, peak_f


def _scaled_road(sc, friction_ratio: float):
    from ..sim.scenario import Breakpoints

    road = tuple(Breakpoints(b.x, tuple(y * friction_ratio for y in b.y)) for b in sc.road_mu)
    return dataclasses.replace(sc, road_mu=road, name=f"{sc.name}_twin")


def _estimate(res, profile, vehicle, overrides: dict):
    """The estimator over a simulated run: per cycle (time s, slip angle rad x4, friction x4, status x4)."""
    from ..canio.candump import read_candump
    from ..estimation.layout import O_ALPHA, O_MU, O_STATUS
    from ..runtime.cycle import Cycle
    from ..runtime.offline import replay_offline
    from ..sim.run import write_outputs

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.log.gz"
        write_outputs(res, profile, out)
        trace = read_candump(out)
    cycle = Cycle(profile, vehicle, 1000, overrides=overrides)
    rep = replay_offline(trace, cycle, capture_cols=(O_ALPHA, O_MU, O_STATUS))
    assert rep.captured is not None
    t_first = int(trace.frames.t_ns[: trace.n].min())
    t = (t_first + (np.arange(rep.captured.shape[0]) + 1) * (1_000_000_000 // cycle.cycle_hz)) / 1e9
    return t, rep.captured[:, :4, 0], rep.captured[:, :4, 1], rep.captured[:, :4, 2]


def compare(seed: int, eps_deg: float = 1.0, friction_ratio: float = 1.0, vehicle_name: str = "bmw_320i",
            estimate: bool = True, series: bool = False) -> dict:
    """Suite run ``seed`` (project plant; a steady turn) and its twin, side by side (see the module's text).
    ``series``: the whole runs' signals under ``_series`` too (for ``plot``; not JSON)."""
    from ..config.inputs import INPUT_NAMES
    from ..config.profile import load_profile
    from ..config.vehicle import load_vehicle
    from ..sim.params import P_TIRE_MODEL, plant_params
    from ..sim.randomize import PLANT_RANGES, base_tire, suite_run
    from ..sim.run import simulate
    from ..sim.sensors import FS_HZ, SENSOR_SPEC
    from ..sim.tire import TIRE_MF
    from ..sim.truth import truth_arrays
    from .suite import suite_driven_axle

    vehicle = load_vehicle(vehicle_name)
    run = suite_run(seed, vehicle, base_tire(vehicle), "project")
    a = simulate(run.scenario, vehicle, draw=run.draw)
    t_s = a.t_ns / 1e9
    ta = truth_arrays(a.truth, t_s)
    i0, i1 = steady_index(ta, t_s)
    if not (friction_ratio > 0.0 and math.isfinite(friction_ratio) and math.isfinite(eps_deg)):
        raise ConfigError(f"twins: the friction ratio must be positive and the slip shift finite, not "
                          f"{friction_ratio} and {eps_deg}")
    if int(plant_params(vehicle)[P_TIRE_MODEL]) != TIRE_MF:
        raise ConfigError(f"twins: {vehicle_name}'s plant tire is not the Magic Formula (the twin scales its "
                          "coefficients)")
    twin, scales, peak_f = twin_draw(run.draw, ta, (i0 + i1) // 2, math.radians(eps_deg), friction_ratio)
    b = simulate(_scaled_road(run.scenario, friction_ratio), vehicle, draw=twin)
    tb = truth_arrays(b.truth, t_s)
    # the measured inputs share the sensor seed: their difference is the true signals' (then quantised: a step of
    # one quantum shows as one quantum)
    fam = {"ax": "accel", "ay": "accel", "az": "accel", "roll_rate": "gyro", "pitch_rate": "gyro",
           "yaw_rate": "gyro", "steer_wheel_deg": "steer"}
    on_bus = load_profile(run.scenario.profile, vehicle).present
    inputs = {}
    for c, name in enumerate(INPUT_NAMES):
        if not on_bus[c]:
            continue
        family = fam.get(name, "wheel" if name.startswith("w_") else None)
        d = b.inputs[i0:i1, c] - a.inputs[i0:i1, c]
        # a constant difference averages out of no noise: it is hidden only below what the estimator does not know
        # of the sensor anyway, its bias (drawn per run with this sigma; the wheel speeds have none, their common
        # scale is the rolling radius's, drawn within +-3 %; a reported torque's, its gain error's, where drawn)
        sigma = SENSOR_SPEC[family][0] * math.sqrt(FS_HZ / 2.0) if family else None
        inputs[name] = {"max_abs_diff": float(np.abs(d).max()), "noise_sigma": sigma,
                        "max_over_sigma": float(np.abs(d).max() / sigma) if sigma else None,
                        "mean_diff": float(d.mean()), "bias_sigma": SENSOR_SPEC[family][1] if family else 0.0,
                        "mean_rel": float(d.mean() / max(abs(float(a.inputs[i0:i1, c].mean())), 1e-9))}
    # at a steady speed the accelerometer's x reads -v_y r: the one first-order channel of v_y in a steady turn
    ax = INPUT_NAMES.index("ax")
    coriolis = {"a_x_diff_mps2": float(np.mean(b.inputs[i0:i1, ax] - a.inputs[i0:i1, ax])),
                "minus_d_vy_r_mps2": float(np.mean(-(tb["vy"][i0:i1] * tb["yaw_rate"][i0:i1]
                                                     - ta["vy"][i0:i1] * ta["yaw_rate"][i0:i1]))),
                "d_vx_dot_mps2": float(np.mean(np.gradient(tb["vx"][i0:i1] - ta["vx"][i0:i1], t_s[i0:i1])))}

    def mean(tr, k):
        return float(tr[k][i0:i1].mean())

    def ellipse(tr, w):  # the utilisation of the friction ellipse of the tire's two peaks (sim/tire.py's cap)
        ux = tr[f"fx_{w}"] / (tr[f"mu_peak_x_{w}"] * tr[f"fz_{w}"])
        uy = tr[f"fy_{w}"] / (tr[f"mu_peak_y_{w}"] * tr[f"fz_{w}"])
        return float(np.sqrt(ux * ux + uy * uy)[i0:i1].mean())

    truth = {w: {"alpha_deg": [math.degrees(mean(ta, f"alpha_{w}")), math.degrees(mean(tb, f"alpha_{w}"))],
                 "mu_peak_x": [mean(ta, f"mu_peak_x_{w}"), mean(tb, f"mu_peak_x_{w}")],
                 "mu_peak_y": [mean(ta, f"mu_peak_y_{w}"), mean(tb, f"mu_peak_y_{w}")],
                 "utilisation": [ellipse(ta, w), ellipse(tb, w)]}
             for w in WHEELS}
    ranged = [f"stiffness_{d}_{k}" for d in "xy" for k in ("front", "rear")]
    lo_p, hi_p = PLANT_RANGES["peak_slip_y"]
    rep = {"seed": seed, "kind": run.kind, "eps_deg": eps_deg, "friction_ratio": friction_ratio,
           "window_s": [float(t_s[i0]), float(t_s[i1 - 1])], "stiffness_scale": scales,
           "stiffness_factor": {k: [run.draw.factors[k], twin.factors[k]] for k in ranged},
           "peak_slip_factor": peak_f,
           "in_drawn_range": (all(PLANT_RANGES[k][0] <= twin.factors[k] <= PLANT_RANGES[k][1] for k in ranged)
                              and all(lo_p <= v <= hi_p for f in peak_f.values() for v in f.values())),
           "inputs": inputs, "coriolis": coriolis, "truth": truth}
    if series:
        iy, iw = INPUT_NAMES.index("ay"), INPUT_NAMES.index("w_rl")
        rep["_series"] = {"t": t_s, "window": (i0, i1),
                          **{f"{k}_{g}": v for g, (res, tr) in (("plant", (a, ta)), ("twin", (b, tb)))
                             for k, v in (("ay", res.inputs[:, iy]), ("ax", res.inputs[:, ax]),
                                          ("w_rl", res.inputs[:, iw]), ("alpha_rl", np.degrees(tr["alpha_rl"])),
                                          ("mu_rl", tr["mu_peak_x_rl"]))}}
    if estimate:
        profile = load_profile(run.scenario.profile, vehicle)
        drv = suite_driven_axle(vehicle)
        est = {}
        for tag, res in (("plant", a), ("twin", b)):
            tk, alpha, mu, st = _estimate(res, profile, vehicle, drv)
            m = (tk >= t_s[i0]) & (tk <= t_s[i1 - 1])
            est[tag] = (alpha[m], mu[m], st[m])
            if series:
                rep["_series"][f"t_est_{tag}"] = tk
                rep["_series"][f"alpha_rl_est_{tag}"] = np.degrees(alpha[:, 2])
        rep["estimator"] = {w: {
            "alpha_deg": [float(np.degrees(np.nanmean(est[g][0][:, i]))) for g in ("plant", "twin")],
            "max_abs_alpha_diff_deg": float(np.degrees(np.nanmax(np.abs(est["plant"][0][:, i]
                                                                        - est["twin"][0][:, i])))),
            "mu_mean": [float(np.nanmean(est[g][1][:, i])) if np.isfinite(est[g][1][:, i]).any() else None
                        for g in ("plant", "twin")],
            "same_status_share": float(np.mean(est["plant"][2][:, i] == est["twin"][2][:, i]))}
            for i, w in enumerate(WHEELS)}
    return rep


def plot(rep: dict, path) -> None:
    """The two runs of ``compare(..., series=True)`` over time, the steady window shaded: a_y, a_x, the rear-left
    wheel speed as measured, its true slip angle (and the estimator's) and its true peak friction. Needs
    matplotlib (the ``plot`` extra)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise ConfigError("twins --plot needs matplotlib: pip install 'mufric-ecu[plot]'") from e
    sr = rep["_series"]
    t = sr["t"]
    i0, i1 = sr["window"]
    panels = (("ay", "a_y measured (m/s^2)"), ("ax", "a_x measured (m/s^2)"), ("w_rl", "RL wheel speed (rad/s)"),
              ("alpha_rl", "RL slip angle (deg)"), ("mu_rl", "RL peak friction mu_x"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 11), sharex=True)
    for axp, (key, label) in zip(axes, panels, strict=True):
        for g, colour in (("plant", "tab:blue"), ("twin", "tab:orange")):
            axp.plot(t, sr[f"{key}_{g}"], color=colour, lw=0.8, label=f"{g}, true" if key.startswith(
                ("alpha", "mu")) else g)
            if key == "alpha_rl" and f"alpha_rl_est_{g}" in sr:
                axp.plot(sr[f"t_est_{g}"], sr[f"alpha_rl_est_{g}"], color=colour, lw=0.8, ls="--",
                         label=f"{g}, estimated")
        axp.axvspan(t[i0], t[i1 - 1], color="0.9", zorder=0)
        axp.set_ylabel(label, fontsize=8)
        axp.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time (s); shaded: the steady window compared")
    fig.suptitle(f"seed {rep['seed']} and its twin: slip angles {rep['eps_deg']:+.2f} deg, road x "
                 f"{rep['friction_ratio']:.2f}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
