"""Cross-check of the plant against an independent model: the multi-body model of
commonroad-vehicle-models (Althoff & Wuersching, "CommonRoad: Vehicle Models", 2020; PyPI
``commonroad-vehicle-models``, import ``vehiclemodels``), BMW 320i parameter set 2.

Both models get the same parameters (``bmw_320i.yaml`` and ``params.py`` take theirs), uniform friction
(p_dx1, p_dy1 as shipped = our mu_road 1.1739), no drag or rolling resistance (their model has neither),
and the same inputs: their acceleration input converted to wheel torques exactly as their model does
(T = m R_w u; engine torque to the rear, T_se = 0; brake torque 0.66 front, T_sb), and our road-wheel angle
set to their steering state. Theirs is integrated with classical RK4 at 1 ms.

Their wheel "LF" is at y = -T_f/2 in ISO axes (its speed is v_x + T_f r / 2): it is compared with our fr.

``python -m mufric_ecu.sim.crosscheck`` prints the agreement table the README quotes.
"""

import math

import numpy as np

from ..config.vehicle import load_vehicle
from .params import P_R, plant_params, static_loads
from .plant import N_TRUTH, TR_AY, TR_R, TR_VX, initial_state, sim_run

DT = 1e-3
# quantity: (bound as a fraction of the reference signal's range)
BOUNDS = {"vx": 0.02, "wheel_speeds": 0.02, "yaw_rate": 0.10, "ay": 0.10}


def commonroad_params():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    return parameters_vehicle2()


CASES = {
    # name: (duration s, v0 m/s, acceleration input u2(t), steering angle delta(t) in rad)
    "straight_braking": (3.5, 25.0, lambda t: -6.0 if t >= 0.5 else 0.0, lambda t: 0.0),
    "steady_cornering": (6.0, 15.0, lambda t: 0.0, lambda t: 0.04 * min(t / 1.0, 1.0)),
    "sine_steer": (6.0, 20.0, lambda t: 0.0, lambda t: 0.03 * math.sin(2 * math.pi * 0.5 * t)),
}


def run_commonroad(case):
    """Their states sampled at 1 ms: t, v_x, yaw rate, a_y, wheel speeds (ISO order fl, fr, rl, rr), delta."""
    from vehiclemodels.init_mb import init_mb
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    dur, v0, acc, steer = CASES[case]
    p = commonroad_params()
    n = int(round(dur / DT))
    x = np.array(init_mb([0.0, 0.0, steer(0.0), v0, 0.0, 0.0, 0.0], p), dtype=float)

    def f(xs, u):
        return np.array(vehicle_dynamics_mb(list(xs), u, p))

    out = np.zeros((n, 9))
    for k in range(n):
        t = k * DT
        # steering velocity that makes their steering state follow delta(t)
        u = [(steer(t + DT) - x[2]) / DT, acc(t)]
        k1 = f(x, u)
        k2 = f(x + 0.5 * DT * k1, u)
        k3 = f(x + 0.5 * DT * k2, u)
        k4 = f(x + DT * k3, u)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        d = f(x, u)
        ay = d[10] + x[5] * x[3]  # sprung-mass lateral acceleration in the yaw frame
        out[k] = (t + DT, x[3], x[5], ay, x[24], x[23], x[26], x[25], x[2])
    return out, p


def run_ours(case, cr_out, p_cr):
    dur, v0, acc, _ = CASES[case]
    v = load_vehicle("bmw_320i")
    p = plant_params(v, {"drag_area_m2": 0.0, "rolling_resistance": 0.0, "drivetrain": "rwd",
                         "brake_front_share": p_cr.T_sb})
    n = cr_out.shape[0]
    t = np.arange(n) * DT
    u2 = np.array([acc(tk) for tk in t])
    torque = p_cr.m * p_cr.R_w * u2
    drive = np.zeros((n, 4))
    brake = np.zeros((n, 4))
    drive[:, 2:] = 0.5 * np.where(torque > 0, torque, 0.0)[:, None]
    b = np.where(torque < 0, -torque, 0.0)
    brake[:, :2] = 0.5 * p_cr.T_sb * b[:, None]
    brake[:, 2:] = 0.5 * (1 - p_cr.T_sb) * b[:, None]
    steer = cr_out[:, 8].copy()
    truth = np.zeros((n, N_TRUTH))
    sens = np.zeros((n, 16))
    x = initial_state(p, v0)
    road_x = np.tile([0.0, 1.0], (4, 1))
    road_mu = np.full((4, 2), p[P_R] * 0 + 1.1739)  # mu_road = p_dx1: lambda_mu = 1, CommonRoad's curves
    sim_run(p, static_loads(p), x, n, 2, steer, np.full(n, np.nan), drive, brake, False, False, 0, road_x, road_mu,
            np.array([0.0, 1.0]), np.zeros(2), truth, sens)
    return np.column_stack([truth[:, TR_VX], truth[:, TR_R], truth[:, TR_AY], sens[:, 6:10]])


def compare_all() -> dict:
    """Per case and quantity: RMS difference, the case's own range, and the fraction of the quantity's range
    over all cases (what BOUNDS limits: a straight run has almost no yaw-rate range of its own)."""
    runs = {}
    for case in CASES:
        cr, p = run_commonroad(case)
        ours = run_ours(case, cr, p)
        runs[case] = ({"vx": cr[:, 1], "yaw_rate": cr[:, 2], "ay": cr[:, 3], "wheel_speeds": cr[:, 4:8]},
                      {"vx": ours[:, 0], "yaw_rate": ours[:, 1], "ay": ours[:, 2], "wheel_speeds": ours[:, 3:7]})
    span = {q: float(max(np.max(r[q]) for r, _ in runs.values()) - min(np.min(r[q]) for r, _ in runs.values()))
            for q in BOUNDS}
    res: dict[str, dict[str, dict[str, float]]] = {}
    for case, (ref, got) in runs.items():
        res[case] = {}
        for q in BOUNDS:
            rms = float(np.sqrt(np.mean((ref[q] - got[q]) ** 2)))
            own = float(np.max(ref[q]) - np.min(ref[q]))
            res[case][q] = {"rms": rms, "own_range": own, "range": span[q], "rel": rms / span[q],
                            "rel_own": rms / own if own > 0 else float("inf")}
    return res


if __name__ == "__main__":
    for case, r in compare_all().items():
        print(f"{case:17s}", "  ".join(f"{q}: {v['rel'] * 100:.2f} % ({v['rel_own'] * 100:.1f} % of own range)"
                                       for q, v in r.items()))
