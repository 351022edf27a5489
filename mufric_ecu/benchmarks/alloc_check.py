"""Allocation check of the estimator step, in its two parts (docs/references.md):

1. inside the step: the step driven ``n`` times from an njit loop makes no NRT allocation;
2. at the Python boundary: each call boxes one NRT meminfo per array argument and frees every
   one (alloc == free), and Python's allocated blocks stay flat around the stepping loop.

Each part has a positive control that does allocate, so that a broken counter cannot pass.
NRT statistics exist only when NUMBA_NRT_STATS=1 is set before numba is imported: run this
module as its own process (``python -m mufric_ecu.benchmarks.alloc_check``), which sets it.
"""

import json
import os
import sys

os.environ.setdefault("NUMBA_NRT_STATS", "1")


def measure(n_inner: int = 100_000, n_calls: int = 20_000) -> dict:
    import gc

    import numpy as np
    from numba.core.runtime import rtsys

    from ..config.inputs import N_INPUTS
    from ..config.vehicle import load_vehicle
    from ..estimation.estimator import Estimator
    from ..estimation.step import estimator_step
    from ..jit import njit

    @njit
    def drive(n, t0, u, ut, pf, pi, sf, si, out, diag):
        for k in range(n):
            t = t0 + k * 1_000_000
            for j in range(ut.shape[0]):
                ut[j] = t
            estimator_step(t, u, ut, pf, pi, sf, si, out, diag)

    @njit
    def control(n):
        s = 0.0
        for k in range(n):
            a = np.empty(3)  # allocates every iteration
            a[0] = k
            s += a[0]
        return s

    est = Estimator(load_vehicle(), timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    u = np.zeros(N_INPUTS)
    u[0:6] = (-3.0, 1.0, 9.81, 0.0, 0.0, 0.05)
    u[6:10] = 55.0
    u[10] = 20.0
    ut = np.zeros(N_INPUTS, np.int64)
    P, S = est.params, est.state
    drive(10, 10**12, u, ut, P.f, P.i, S.f, S.i, est.out, est.diag)  # compile
    control(10)

    def stats():
        s = rtsys.get_allocation_stats()
        return s.alloc, s.free, s.mi_alloc, s.mi_free

    def total(a, b):
        return (b[0] - a[0]) + (b[2] - a[2])  # NRT allocations plus meminfo allocations

    res = {}
    # the same call with 1 and with n_inner inner steps: any difference is allocation inside the step
    a0 = stats()
    drive(1, 3 * 10**12, u, ut, P.f, P.i, S.f, S.i, est.out, est.diag)
    a1 = stats()
    drive(n_inner, 2 * 10**12, u, ut, P.f, P.i, S.f, S.i, est.out, est.diag)
    a2 = stats()
    res["in_step_allocations"] = total(a1, a2) - total(a0, a1)
    c0 = stats()
    control(1000)
    c1 = stats()
    res["control_allocations"] = (c1[0] - c0[0]) + (c1[2] - c0[2])

    t = 4 * 10**12
    for _ in range(100):  # settle caches
        t += 1_000_000
        ut[:] = t
        est.step(t, u, ut)
    gc.collect()
    b0 = stats()
    blocks0 = sys.getallocatedblocks()
    for _ in range(n_calls):
        t += 1_000_000
        ut[:] = t
        est.step(t, u, ut)
    blocks1 = sys.getallocatedblocks()
    b1 = stats()
    res["boxing_allocs_per_call"] = total(b0, b1) / n_calls
    res["boxing_unfreed"] = (b1[2] - b0[2]) - (b1[3] - b0[3]) + (b1[0] - b0[0]) - (b1[1] - b0[1])
    res["py_blocks_growth"] = blocks1 - blocks0
    junk = []
    blocks2 = sys.getallocatedblocks()
    for k in range(n_calls):
        junk.append((k, k))  # positive control: garbage that is kept
    res["control_py_blocks_growth"] = sys.getallocatedblocks() - blocks2
    res["n_inner"] = n_inner
    res["n_calls"] = n_calls
    return res


if __name__ == "__main__":
    print(json.dumps(measure()))
