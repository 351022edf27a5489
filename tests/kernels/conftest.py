"""Shared by the kernel tests: the jitted step and the readable reference in lock step."""

import numpy as np

from mufric_ecu.config.inputs import N_INPUTS


def lockstep(est, ref, inputs, n, each=None):
    """``n`` cycles of 1 kHz rows ``inputs`` through the jitted estimator ``est`` and the reference ``ref``: the fault
    bits equal, every output equal within 1e-9 and NaN in the same places; ``each(k, faults)`` after every cycle."""
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        ut = np.full(N_INPUTS, t, np.int64)
        f1 = est.step(t, inputs[k], ut)
        f2, out, _ = ref.step(t, inputs[k], ut)
        assert f1 == f2, k
        assert np.array_equal(np.isnan(est.out), np.isnan(out)), k
        m = ~np.isnan(out)
        assert np.allclose(est.out[m], out[m], rtol=1e-9, atol=1e-9), k
        if each is not None:
            each(k, f1)
