"""The in-tire accelerometer modules' frames for a simulated run (dbc/mufric_tire.dbc, Hong et al.).

Each wheel's module samples one revolution at a time from the wheel's state when the revolution starts
(normal force, lateral force, lateral friction peak, speed: sim/tiresensor.py, at the slip angle where the
sensor's tire makes the plant's force) and sends it as 14-sample
blocks, one frame per millisecond, with its wheel ID, block sequence number, counter and E2E CRC. Below
MIN_SPEED_MPS it sends nothing (a revolution would outlast the receiver's buffer: estimation/tiresource.py
REV_CAP).
"""

import math
from collections import deque

import numpy as np

from ..canio.frames import FRAME_BYTES
from ..dbc import codec
from ..estimation.tiresource import N_BLOCK, TM_R0, TM_REV_START, TM_SEQ, TM_WHEEL, TM_Y0, tire_layout, tire_slot_map
from .plant import TR_ALPHA, TR_FY, TR_FZ, TR_MUY, TR_VX
from .tiresensor import TireSensorModel, blocks, revolution, tread_forces

MIN_SPEED_MPS = 3.0
TIRE_CHANNEL = "vcan1"


def matching_slip_angle(model: TireSensorModel, fz: float, mu: float, fy_n: float, alpha_plant: float) -> float:
    """The slip angle at which the sensor's tire (brush on a string carcass) makes the plant tire's lateral
    force |fy_n| at this load and friction (bisection; its force rises monotonically to mu F_z), signed as
    the plant's. The two tire models differ in shape: driven by the plant's slip angle the sensor tire would
    make another force, and the vehicle's measured utilisation would not be the sensor tire's."""
    target = min(abs(fy_n), 0.999 * mu * fz) if fz > 0 and mu > 0 else 0.0
    if target <= 0.0:
        return 0.0
    lo, hi = 0.0, 0.35  # tan(alpha): 0 .. ~19 deg
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        if tread_forces(model, fz, mid, mu, iters=100)[3] < target:
            lo = mid
        else:
            hi = mid
    return math.copysign(math.atan(0.5 * (lo + hi)), alpha_plant if alpha_plant != 0.0 else fy_n)


class TireFrames:
    """Frame by frame, per millisecond and wheel, from the run's truth."""

    def __init__(self, seed: int, model: TireSensorModel | None = None):
        self.model = model or TireSensorModel()
        self.layout = tire_layout()
        self.tmap = tire_slot_map(self.layout)
        self.cst = codec.new_codec_state(4)
        self.vals = np.zeros(self.layout.n_slots)
        self.frame = np.zeros((1, FRAME_BYTES), np.uint8)
        self.queues: list[deque[tuple[int, bool, np.ndarray, np.ndarray]]] = [deque() for _ in range(4)]
        self.seq = [0] * 4
        self.rng = np.random.default_rng(seed + 104729)

    def frame_at(self, w: int, truth_row):
        """The frame wheel ``w``'s module sends in this millisecond (``self.frame[0]``), or None."""
        q = self.queues[w]
        if not q:
            v = abs(float(truth_row[TR_VX]))
            if v < MIN_SPEED_MPS:
                return None
            fz, mu = float(truth_row[TR_FZ + w]), float(truth_row[TR_MUY + w])
            alpha = matching_slip_angle(self.model, fz, mu, float(truth_row[TR_FY + w]), float(truth_row[TR_ALPHA + w]))
            a_r, a_y, _ = revolution(self.model, fz, alpha, mu, v, self.rng)
            bl = blocks([(a_r, a_y)], N_BLOCK, self.seq[w])
            self.seq[w] = (self.seq[w] + len(bl)) % 65536
            q.extend(bl)
        seq, start, a_r, a_y = q.popleft()
        tm = self.tmap[w]
        self.vals[tm[TM_WHEEL]] = w
        self.vals[tm[TM_REV_START]] = 1.0 if start else 0.0
        self.vals[tm[TM_SEQ]] = seq
        self.vals[tm[TM_R0:TM_R0 + N_BLOCK]] = a_r
        self.vals[tm[TM_Y0:TM_Y0 + N_BLOCK]] = a_y
        codec.encode_message(w, self.vals, self.layout.sig_i, self.layout.sig_f, self.layout.msg_i, self.frame, 0,
                             self.cst)
        return self.frame[0]
