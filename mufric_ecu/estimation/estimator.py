"""The estimator object: allocates parameters, state and outputs once; one njit call per cycle."""

import numpy as np

from ..config.inputs import N_INPUTS
from ..config.rates import RATES
from .layout import P_P0, P_TID_V0, TID_LEARNED, new_outputs, new_state, params_over, state_over
from .params import build_params
from .step import estimator_step


class Estimator:
    def __init__(self, vehicle, timeout_ns=None, cycle_hz: int = RATES.cycle_hz, overrides: dict | None = None,
                 still_timeout_ns=None, steer_relative: bool = False):
        self.vehicle = vehicle
        self.params = build_params(vehicle, timeout_ns, cycle_hz, overrides, still_timeout_ns, steer_relative)
        self.state = self._fresh()
        self.out, self.diag = new_outputs()

    def _fresh(self):
        return new_state(self.params.p[P_P0], self.params.p[P_TID_V0])

    def reset(self):
        """A fresh state and outputs, in the same buffers (they may live in the cycle's arena); what the tire
        identification has learned stays (it is the car's, not this drive's)."""
        fresh = self._fresh()
        a, b = TID_LEARNED
        fresh.tire_id[a:b] = self.state.tire_id[a:b]
        self.state.f[:] = fresh.f
        self.state.i[:] = fresh.i
        out, diag = new_outputs()
        self.out[:] = out
        self.diag[:] = diag

    def rehome(self, pf, pi, sf, si, out, diag):
        """Move parameters, state and outputs into the given buffers (the cycle's arena: runtime/arena.py),
        which must have their shapes; the estimator reads and writes them from then on."""
        for dst, src in ((pf, self.params.f), (pi, self.params.i), (sf, self.state.f), (si, self.state.i),
                         (out, self.out), (diag, self.diag)):
            if dst.shape != src.shape or dst.dtype != src.dtype:
                raise ValueError(f"estimator buffer {src.dtype}{src.shape} cannot move to {dst.dtype}{dst.shape}")
            dst[...] = src
        self.params = params_over(pf, pi)
        self.state = state_over(sf, si)
        self.out, self.diag = out, diag

    def step(self, t_ns: int, u: np.ndarray, u_t_ns: np.ndarray) -> int:
        """One cycle; results in ``self.out`` (rows FL, FR, RL, RR, road) and ``self.diag``."""
        P, S = self.params, self.state
        return estimator_step(np.int64(t_ns), u, u_t_ns, P.f, P.i, S.f, S.i, self.out, self.diag)

    def warmup(self):
        """Compile (or load from cache) the step with this estimator's types, on a copy of the state."""
        save = self.state
        self.state = self._fresh()
        self.step(0, np.full(N_INPUTS, np.nan), np.zeros(N_INPUTS, np.int64))
        self.state = save
        self.out[:] = np.nan

