"""What a recorded trace says about a profile: per message of the profile, the measured rate against the
declared one, the alive counter's and the checksum's health, and the trace's timestamp resolution
(``mufric-ecu check --trace``: the first command to run on a new car's log).

The rate verdict is the codec's own (``codec.rate_update``, the one the service applies): a message whose
measured period is off the declared one by more than 1.5x either way has its inputs refused by the
estimator, with FAULT_RATE_MISMATCH in the health frame.
"""

from dataclasses import dataclass

import numpy as np

from ..canio.candump import Trace
from ..canio.frames import CAN_EFF_MASK, CAN_ERR_FLAG, CAN_RTR_FLAG
from ..dbc import codec
from ..dbc.layout import E2E_NONE, M_CNT_SIG, M_E2E


@dataclass
class MessageCheck:
    name: str
    frame_id: int
    declared_hz: float
    frames: int  # frames of this ID in the trace
    accepted: int
    measured_hz: float | None  # 1 / median receive interval; None with fewer than two frames
    mean_hz: float | None  # frames per second over the message's own span
    longest_gap_s: float
    counter: str  # "checked", "none"
    counter_errors: int
    checksum: str  # "checked", "none"
    checksum_errors: int
    rejected: int
    rate_ok: bool  # the codec's verdict: within RATE_TOL of the declared rate (or not enough frames to judge)
    judged: bool  # enough intervals for the verdict
    on_change: bool = False  # the profile declares it sent on change: declared_hz is its heartbeat

    @property
    def matches(self) -> bool:
        return self.frames > 1 and self.rate_ok and self.accepted > 0


def timestamp_resolution_ns(t_ns: np.ndarray) -> int:
    """The coarsest power-of-ten step (1 ns .. 1 s) that every timestamp is a multiple of."""
    res = 1
    for step in (10**k for k in range(1, 10)):
        if np.any(t_ns % step):
            break
        res = step
    return res


def check_trace(trace: Trace, profile) -> tuple[list[MessageCheck], int, float]:
    """(per profile message, the trace's timestamp resolution in ns, its duration in s)."""
    n = trace.n
    layout = profile.layout()
    cstate = codec.new_codec_state(layout.msg_i.shape[0])
    rows = np.empty((max(n, 1), max(layout.n_slots, 1)))
    row_msg = np.full(max(n, 1), -1, np.int64)
    t = trace.frames.t_ns[:n]
    order = np.argsort(t, kind="stable")
    frames, t = np.ascontiguousarray(trace.frames.rows[:n][order]), np.ascontiguousarray(t[order])
    codec.decode_rows(frames, t, n, layout.sig_i, layout.sig_f, layout.msg_i, rows, row_msg, cstate)
    word = (frames[:, 0].astype(np.int64) | (frames[:, 1].astype(np.int64) << 8)
            | (frames[:, 2].astype(np.int64) << 16) | (frames[:, 3].astype(np.int64) << 24))
    ids = np.where((word & (CAN_ERR_FLAG | CAN_RTR_FLAG)) == 0, word & CAN_EFF_MASK, -1)  # error/remote: none
    out = []
    for m, spec in enumerate(profile.messages):
        mine = t[ids == spec.frame_id]
        d = np.diff(mine)
        cs = cstate[m]
        out.append(MessageCheck(
            name=spec.name, frame_id=spec.frame_id, declared_hz=float(spec.rate_hz), frames=int(mine.size),
            accepted=int(cs[codec.MS_RX]),
            measured_hz=float(1e9 / np.median(d)) if d.size and np.median(d) > 0 else None,
            mean_hz=float((mine.size - 1) / ((mine[-1] - mine[0]) / 1e9)) if mine.size > 1 and mine[-1] > mine[0]
            else None,
            longest_gap_s=float(d.max() / 1e9) if d.size else 0.0,
            counter="checked" if layout.msg_i[m, M_CNT_SIG] >= 0 else "none",
            counter_errors=int(cs[codec.MS_CNT_ERR]),
            checksum="checked" if layout.msg_i[m, M_E2E] != E2E_NONE else "none",
            checksum_errors=int(cs[codec.MS_CRC_ERR]), rejected=int(cs[codec.MS_REJECTED]),
            rate_ok=cs[codec.MS_RATE_BAD] == 0, judged=cs[codec.MS_PERIOD_AVG_NS] > 0, on_change=spec.on_change))
    duration = float((t[-1] - t[0]) / 1e9) if n > 1 else 0.0
    return out, timestamp_resolution_ns(t) if n else 0, duration
