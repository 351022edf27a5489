"""The estimator object: allocates parameters, state and outputs once; one njit call per cycle."""

import numpy as np

from ..config.inputs import N_INPUTS
from ..config.rates import RATES
from .layout import P_P0, new_outputs, new_state
from .params import build_params
from .step import estimator_step


class Estimator:
    def __init__(self, vehicle, timeout_ns=None, cycle_hz: int = RATES.cycle_hz, overrides: dict | None = None):
        self.vehicle = vehicle
        self.params = build_params(vehicle, timeout_ns, cycle_hz, overrides)
        self.state = new_state(self.params.p[P_P0])
        self.out, self.diag = new_outputs()

    def reset(self):
        self.state = new_state(self.params.p[P_P0])
        self.out, self.diag = new_outputs()

    def step(self, t_ns: int, u: np.ndarray, u_t_ns: np.ndarray) -> int:
        """One cycle; results in ``self.out`` (rows FL, FR, RL, RR, road) and ``self.diag``."""
        P, S = self.params, self.state
        return estimator_step(np.int64(t_ns), u, u_t_ns, P.f, P.i, S.f, S.i, self.out, self.diag)

    def warmup(self):
        """Compile (or load from cache) the step with this estimator's types, on a copy of the state."""
        save = self.state
        self.state = new_state(self.params.p[P_P0])
        self.step(0, np.full(N_INPUTS, np.nan), np.zeros(N_INPUTS, np.int64))
        self.state = save
        self.out[:] = np.nan

