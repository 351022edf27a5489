"""Estimator step benchmark: the jitted step called from Python (dispatch included), the same step
from an njit loop (pure compute), and the readable reference step, on the same synthetic inputs in
one run."""

import time

import numpy as np

from ..config.inputs import N_INPUTS
from ..config.vehicle import load_vehicle
from ..estimation.estimator import Estimator
from ..estimation.step import estimator_step
from ..jit import njit
from ..reference.estimator import ReferenceEstimator
from ..sim.synthetic import drive, torques_split
from .codec import _stats_us


@njit
def _loop(n, ts, us, uts, pf, pi, sf, si, out, diag):
    for k in range(n):
        j = k % ts.shape[0]
        estimator_step(ts[j] + (k // ts.shape[0]) * 10**9, us[j], uts[j] + (k // ts.shape[0]) * 10**9, pf, pi, sf,
                       si, out, diag)


def run(n: int = 20000, n_ref: int = 2000) -> dict:
    v = load_vehicle()
    runs = [(t, u.copy(), ut.copy()) for t, u, ut in drive(
        v, 2000, lambda k: -6.0 if k > 800 else 0.3, lambda k: 2.0, lambda k: -0.06 if k > 800 else 0.0, noise=0.02,
        wheel_period=10, steer_period=20, torque_fn=torques_split(800))]
    ts = np.array([r[0] for r in runs], dtype=np.int64)
    us = np.array([r[1] for r in runs])
    uts = np.array([r[2] for r in runs])
    timeouts = np.full(N_INPUTS, 100_000_000, np.int64)
    est = Estimator(v, timeout_ns=timeouts)
    est.warmup()
    P, S = est.params, est.state
    clock = time.perf_counter_ns
    samples = np.empty(n, dtype=np.int64)
    m = len(runs)
    for k in range(n):
        j = k % m
        off = (k // m) * 10**9
        t, u, ut = ts[j] + off, us[j], uts[j] + off
        t0 = clock()
        est.step(t, u, ut)
        samples[k] = clock() - t0
    _loop(10, ts, us, uts, P.f, P.i, S.f, S.i, est.out, est.diag)
    t0 = clock()
    _loop(n, ts, us, uts, P.f, P.i, S.f, S.i, est.out, est.diag)
    in_njit_us = (clock() - t0) / n / 1e3
    ref = ReferenceEstimator(Estimator(v, timeout_ns=timeouts).params)
    rs = np.empty(n_ref, dtype=np.int64)
    for k in range(n_ref):
        t, u, ut = runs[k % m]
        t0 = clock()
        ref.step(t, u, ut)
        rs[k] = clock() - t0
    jit = _stats_us(samples)
    refs = _stats_us(rs)
    return {"step_us": jit, "step_in_njit_loop_us": in_njit_us, "reference_step_us": refs,
            "ratio_vs_reference": refs["p50"] / jit["p50"], "dispatch_us": jit["p50"] - in_njit_us}
