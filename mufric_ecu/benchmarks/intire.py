"""In-tire kernel speed: one revolution per call from Python (dispatch included), at three speeds, next to
the NumPy reference on the same revolutions (issue goal: at most 50 us per revolution)."""

import math
import time

import numpy as np

from ..kernels.intire import MODE_PROFILE
from ..offline.intire_eval import C_BEND, ETA, N_FIT, R0, U_MIN, X_MIN, IntireKernel
from ..reference.intire import IntireReference
from ..sim.tiresensor import TireSensorModel, revolution


def run(calls: int = 2000) -> dict:
    m = TireSensorModel()
    rng = np.random.default_rng(0)
    res = {}
    for kmh in (32, 96, 130):
        revs = [revolution(m, 4000.0, math.radians(2.0), 1.0, kmh / 3.6, rng)[:2] for _ in range(8)]
        k = IntireKernel(MODE_PROFILE, m.fs_hz)
        k.step(*revs[0], 4000.0)  # compiled / loaded from the cache
        ts = np.empty(calls)
        for i in range(calls):
            a_r, a_y = revs[i % len(revs)]
            t0 = time.perf_counter_ns()
            k.step(a_r, a_y, 4000.0)
            ts[i] = time.perf_counter_ns() - t0
        ref = IntireReference(N_FIT)
        tr = np.empty(200)
        for i in range(tr.size):
            a_r, a_y = revs[i % len(revs)]
            t0 = time.perf_counter_ns()
            ref.step(a_r, a_y, m.fs_hz, 4000.0, R0, C_BEND, ETA, MODE_PROFILE, U_MIN, X_MIN)
            tr[i] = time.perf_counter_ns() - t0
        res[f"{kmh}kmh"] = {"samples_per_rev": len(revs[0][0]), "kernel_us": {
            "p50": float(np.median(ts) / 1e3), "p99": float(np.percentile(ts, 99) / 1e3), "max": float(ts.max() / 1e3)},
            "reference_us_p50": float(np.median(tr) / 1e3)}
    return res
