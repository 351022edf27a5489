"""Offline replay: the service's cycle over a trace on a simulated clock, as fast as possible.

Cycle k runs at t_k = t_first + (k + 1) / rate and consumes every frame received in
(t_{k-1}, t_k], as the live service would drain them; its output frames carry t_k. The input
frames and the output frames are written to one candump log in time order.

The cycles run in blocks inside one njit call each (``cycle.cycle_block``: the service's cycle, no
interpreter between cycles). With ``on_cycle`` the blocks are one cycle long, so that the callback
sees every cycle's state; the frames are the same.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..canio.candump import CandumpWriter, Trace
from ..canio.frames import FrameBuffer
from ..config.rates import RATES
from ..errors import TraceError
from ..estimation.layout import O_HI, O_LO, O_MU, O_STATUS
from .cycle import Cycle

BLOCK_CYCLES = 8192  # cycles per njit call without a callback
MAX_SILENCE_NS = 3_600_000_000_000  # a longer gap between two frames is refused (TraceError)


@dataclass
class ReplayResult:
    cycles: int = 0
    frames_in: int = 0
    frames_out: int = 0
    faults_seen: int = 0  # OR of the estimator's fault bits over the run
    wall_s: float = 0.0
    trace_s: float = 0.0
    per_wheel: list = field(default_factory=list)  # final per-wheel (mu, lo, hi, status)
    status_counts: dict = field(default_factory=dict)  # status -> cycles, per wheel FL
    outputs: Trace | None = None  # the output frames the cycles sent, in order
    captured: np.ndarray | None = None  # (cycles, 5, len(capture_cols)): est.out[:, capture_cols] per cycle


def replay_offline(trace: Trace, cycle: Cycle, out_path=None, output_divisor: int = RATES.output_divisor,
                   health_hz: int = RATES.health_hz, channel_out: str = "can0", on_cycle=None,
                   progress=None, capture_cols=()) -> ReplayResult:
    """The cycle over ``trace``. ``on_cycle(k, t_k, cycle)`` after every cycle; ``capture_cols``: estimator
    output columns recorded per cycle (``res.captured``); ``progress(share)`` now and then."""
    res = ReplayResult()
    n = trace.n
    if n == 0:
        return res
    rows, t_rx = trace.frames.rows[:n], trace.frames.t_ns[:n]
    order = np.argsort(t_rx, kind="stable")  # a trace with backward steps is replayed in time order
    rows, t_rx = np.ascontiguousarray(rows[order]), np.ascontiguousarray(t_rx[order])
    period = 1_000_000_000 // cycle.cycle_hz
    health_every = max(cycle.cycle_hz // health_hz, 1)
    t0, t_end = int(t_rx[0]), int(t_rx[-1])
    gap = int(np.diff(t_rx).max()) if n > 1 else 0
    if gap > MAX_SILENCE_NS:  # one cycle per period through it: hours of memory and time for nothing
        k = int(np.argmax(np.diff(t_rx)))
        raise TraceError(f"trace has {gap / 3.6e12:.1f} h without a frame (between {t_rx[k] / 1e9:.6f} and "
                         f"{t_rx[k + 1] / 1e9:.6f} s): a stray timestamp? cut the trace")
    cap = np.asarray(capture_cols, dtype=np.int64)
    n_cyc = (t_end - t0) // period + 2  # the last frame falls into the cycle at or after it
    out = FrameBuffer(3 * n_cyc)
    cyc_end = np.zeros(n_cyc, np.int64)
    cyc_faults = np.zeros(n_cyc, np.int64)
    cyc_status = np.zeros(n_cyc, np.int64)
    cyc_cap = np.zeros((n_cyc, 5, cap.size))
    block = 1 if on_cycle is not None else BLOCK_CYCLES
    cycle.warmup()
    wall0 = time.perf_counter()
    i = k = n_o = 0
    while i < n and k < n_cyc:
        k_stop = min(k + block, n_cyc)
        # per-cycle records start at this block's first cycle; output frames append after those written
        i, k_new, m = cycle.run_block(rows, t_rx, n, i, k, t0, k_stop, health_every, output_divisor, cap,
                                      out.rows[n_o:], out.t_ns[n_o:], cyc_end[k:], cyc_faults[k:],
                                      cyc_status[k:], cyc_cap[k:])
        k, n_o = k_new, n_o + m
        if on_cycle is not None:
            cycle.faults = int(cyc_faults[k - 1])
            on_cycle(k - 1, t0 + k * period, cycle)
        if progress is not None and (k // block) % max(1, 1000 // block) == 0:
            progress(min(1.0, k * period / max(t_end - t0, 1)))
    res.wall_s = time.perf_counter() - wall0
    out.n = n_o
    res.cycles = k
    res.frames_in = int(cyc_end[k - 1])
    res.frames_out = n_o
    res.faults_seen = int(np.bitwise_or.reduce(cyc_faults[:k]))
    cycle.faults = int(cyc_faults[k - 1])
    res.trace_s = (t_end - t0) * 1e-9
    res.per_wheel = [tuple(float(x) for x in cycle.est.out[w, [O_MU, O_LO, O_HI, O_STATUS]]) for w in range(5)]
    sts, counts = np.unique(cyc_status[:k], return_counts=True)
    res.status_counts = {int(a): int(b) for a, b in zip(sts, counts, strict=True)}
    res.outputs = Trace(out, [], [])
    res.captured = cyc_cap[:k]
    if out_path is not None:
        chans = trace.channel_names
        in_chan = np.asarray(trace.channels, dtype=np.int64)[order] if trace.channels else np.zeros(n, np.int64)
        _write_log(out_path, channel_out, rows, t_rx, chans, in_chan, cyc_end[:k], out, output_divisor,
                   health_every, cycle)
    return res


def _write_log(path, channel_out, rows, t_rx, chans, in_chan, cyc_end, out, output_divisor, health_every, cycle):
    """The replay's candump log: each cycle's input frames, then its output frames (at the cycle's time)."""
    with CandumpWriter(path, channel_out) as writer:
        i = o = 0
        for k, j in enumerate(cyc_end.tolist()):
            for q in range(i, j):
                writer.write_row(int(t_rx[q]), rows[q], chans[in_chan[q]] if chans else None)
            i = j
            if k % output_divisor == 0:
                n_out = cycle.n_out(k % health_every == 0)
                for q in range(o, o + n_out):
                    writer.write_row(int(out.t_ns[q]), out.rows[q])
                o += n_out
