"""Synthetic, kinematically consistent input sequences with known accelerations (no simulator):
the estimator's tests, benchmark and a quick convergence check use them.

``python -m mufric_ecu.sim.synthetic`` runs a braking manoeuvre and prints the per-wheel RLS
utilised friction against the truth a_x / g.
"""

import math

import numpy as np

from ..config.inputs import (
    IN_AX,
    IN_AY,
    IN_AZ,
    IN_PITCH_RATE,
    IN_ROLL_RATE,
    IN_STEER_DEG,
    IN_STEER_RATE,
    IN_TQ_FL,
    IN_W_FL,
    IN_YAW_RATE,
    N_INPUTS,
)
from ..config.units import G0

MS = 1_000_000
T0 = 10**12


def drive(vehicle, n, ax_fn, ay_fn=lambda k: 0.0, slip_fn=lambda k: 0.0, v0=20.0, seed=0, noise=0.0, jitter_ns=0,
          wheel_period=1, steer_period=1, present=None, inject=None, torque_fn=None):
    """Yield (t_ns, u, u_t_ns) of a flat-road run at 1 kHz: a_x, a_y given per cycle, yaw rate
    a_y / v_x, every wheel at (1 + slip) (v_x - y_c r) / R (its centre's speed: the inner wheels of a turn roll
    slower), steering from the kinematic single track.
    ``wheel_period``/``steer_period`` hold those inputs (production 100 / 50 Hz); ``present``
    masks absent inputs; ``inject(k, u, u_t_ns)`` corrupts cycle k; ``torque_fn(k)`` gives the four wheel
    torques (N m, with the wheel speeds' period; absent without it)."""
    rng = np.random.default_rng(seed)
    u = np.full(N_INPUTS, np.nan)
    ut = np.zeros(N_INPUTS, np.int64)
    R = vehicle.rolling_radius_m
    y_c = (0.5 * vehicle.track_front_m, -0.5 * vehicle.track_front_m, 0.5 * vehicle.track_rear_m,
           -0.5 * vehicle.track_rear_m)  # left positive
    vx = v0
    t = T0
    for k in range(n):
        t += MS + (int(rng.integers(-jitter_ns, jitter_ns)) if jitter_ns else 0)
        ax, ay = ax_fn(k), ay_fn(k)
        vx = max(vx + ax * 1e-3, 0.0)
        r = ay / vx if vx > 1.0 else 0.0
        imu = {IN_AX: ax, IN_AY: ay, IN_AZ: G0, IN_ROLL_RATE: 0.0, IN_PITCH_RATE: 0.0, IN_YAW_RATE: r}
        for s, val in imu.items():
            u[s] = val + (rng.normal(0, noise) if noise else 0.0)
            ut[s] = t
        if k % wheel_period == 0:
            for i in range(4):
                u[IN_W_FL + i] = (vx - y_c[i] * r) * (1.0 + slip_fn(k)) / R + (rng.normal(0, noise) if noise else 0.0)
                ut[IN_W_FL + i] = t
            if torque_fn is not None:
                u[IN_TQ_FL:IN_TQ_FL + 4] = torque_fn(k)
                ut[IN_TQ_FL:IN_TQ_FL + 4] = t
        if k % steer_period == 0:
            u[IN_STEER_DEG] = math.degrees(math.atan(vehicle.wheelbase_m * r / max(vx, 1.0))) * vehicle.steering_ratio
            u[IN_STEER_RATE] = 0.0
            ut[IN_STEER_DEG] = ut[IN_STEER_RATE] = t
        if present is not None:
            u[~present] = np.nan
        if inject is not None:
            inject(k, u, ut)
        yield t, u.copy(), ut.copy()  # copies: a caller keeping the cycles (list(drive(...))) gets each one


def torques_split(k0, shares=(0.3, 0.2, 0.3, 0.2), total_nm=-2400.0):
    """A ``torque_fn`` for ``drive``: from cycle k0 the total brake torque split unevenly between the sides
    (left 60 %), so that the benchmark's step runs the torque share with unequal wheels."""
    tq = total_nm * np.asarray(shares)
    zero = np.zeros(4)
    return lambda k: tq if k > k0 else zero


def slide_yaw(k0, k1, r_slide_radps, k_spin=None, r_spin_radps=0.0):
    """An ``inject`` for ``drive``: from cycle k0 to k1 the yaw rate reads ``r_slide_radps`` whatever a_y is, so
    that a_y - v_x r (the side-slip rate) is large: the body slides; from ``k_spin`` (to k1) it reads
    ``r_spin_radps``, a spin."""
    def inject(k, u, ut):
        if k0 <= k < k1:
            u[IN_YAW_RATE] = r_spin_radps if k_spin is not None and k >= k_spin else r_slide_radps
    return inject


def braking_check(decel=6.0, slip=-0.05, n=3000, start=1000, noise=0.02):
    """Per-wheel utilised friction after a braking run, and its truth a_x / g; with the load-transfer
    model off (equal utilisation at every wheel is then exact)."""
    from ..config.vehicle import load_vehicle
    from ..estimation.estimator import Estimator
    from ..estimation.layout import O_UX, O_UY

    v = load_vehicle()
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10 * MS, np.int64), overrides={"load_transfer": 0.0})
    settle = None
    for k, (t, u, ut) in enumerate(drive(v, n, lambda k: -decel if k > start else 0.0,
                                         slip_fn=lambda k: slip if k > start else 0.0, noise=noise)):
        est.step(t, u, ut)
        if settle is None and k > start and abs(est.out[0, O_UX] + decel / G0) < 0.02:
            settle = (k - start) * 1e-3
    return {"truth_mu_x": -decel / G0, "mu_x": est.out[:4, O_UX].tolist(), "mu_y": est.out[:4, O_UY].tolist(),
            "settling_s_to_0.02": settle}


if __name__ == "__main__":
    import json

    print(json.dumps(braking_check(), indent=1))
