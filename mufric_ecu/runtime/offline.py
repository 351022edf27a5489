"""Offline replay: the service's cycle over a trace on a simulated clock, as fast as possible.

Cycle k runs at t_k = t_first + (k + 1) / rate and consumes every frame received in
(t_{k-1}, t_k], as the live service would drain them; its output frames carry t_k. The input
frames and the output frames are written to one candump log in time order.

Without a per-cycle callback the cycles run in blocks inside one njit call each (``cycle_block``:
the same cycle, no interpreter between cycles); with ``on_cycle`` one call per cycle, so that the
callback sees every cycle's state. Both give the same frames.
"""

from dataclasses import dataclass, field

import numpy as np

from ..canio.candump import CandumpWriter, Trace
from ..config.rates import RATES
from ..constants import ST_INVALID, SVC_RUNNING
from ..estimation.layout import O_HI, O_LO, O_MU, O_STATUS
from .cycle import Cycle

BLOCK_CYCLES = 8192  # cycles per njit call of the block path (its buffers: 3 output frames per cycle)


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
    outputs: Trace | None = None  # the output frames (block path; also with an out_path)
    captured: np.ndarray | None = None  # (cycles, 5, len(capture_cols)): est.out[:, capture_cols] per cycle


def replay_offline(trace: Trace, cycle: Cycle, out_path=None, output_divisor: int = RATES.output_divisor,
                   health_hz: int = RATES.health_hz, channel_out: str = "can0", on_cycle=None,
                   progress=None, capture_cols=()) -> ReplayResult:
    """The cycle over ``trace``; ``capture_cols``: estimator output columns recorded per cycle (block path)."""
    if on_cycle is None:
        return _replay_blocks(trace, cycle, out_path, output_divisor, health_hz, channel_out, progress,
                              capture_cols)
    if capture_cols:
        raise ValueError("capture_cols is recorded by the block path: give on_cycle or capture_cols, not both")
    import time

    res = ReplayResult()
    n = trace.n
    if n == 0:
        return res
    rows, t_rx = trace.frames.rows[:n], trace.frames.t_ns[:n]
    order = np.argsort(t_rx, kind="stable")  # a trace with backward steps is replayed in time order
    rows, t_rx = rows[order], t_rx[order]
    period = 1_000_000_000 // cycle.cycle_hz
    health_every = max(cycle.cycle_hz // health_hz, 1)
    t0 = int(t_rx[0])
    t_end = int(t_rx[-1])
    writer = CandumpWriter(out_path, channel_out) if out_path else None
    chans = trace.channel_names
    in_chan = np.asarray(trace.channels, dtype=np.int64)[order] if trace.channels else np.zeros(n, np.int64)
    cycle.warmup()
    wall0 = time.perf_counter()
    i = 0
    k = 0
    status_fl: dict[int, int] = {}
    try:
        while True:
            t_k = t0 + (k + 1) * period
            j = i
            while j < n and t_rx[j] <= t_k:
                j += 1
            with_health = (k % health_every) == 0
            send = (k % output_divisor) == 0
            if with_health:
                cycle.set_health(Uptime=(t_k - t0) * 1e-9, ServiceState=SVC_RUNNING)
            cycle.run(rows[i:j], t_rx[i:j], j - i, t_k, with_health=with_health)
            res.faults_seen |= cycle.faults
            if writer is not None:
                for q in range(i, j):
                    writer.write_row(int(t_rx[q]), rows[q], chans[in_chan[q]] if chans else None)
                if send:
                    for q in range(cycle.n_out(with_health)):
                        writer.write_row(t_k, cycle.o_frames[q])
            if send:
                res.frames_out += cycle.n_out(with_health)
            st_fl = cycle.est.out[0, O_STATUS]
            st = int(st_fl) if st_fl == st_fl else ST_INVALID
            status_fl[st] = status_fl.get(st, 0) + 1
            if on_cycle is not None:
                on_cycle(k, t_k, cycle)
            res.frames_in += j - i
            i = j
            k += 1
            if progress is not None and k % 1000 == 0:
                progress(min(1.0, (t_k - t0) / max(t_end - t0, 1)))
            if i >= n:
                break
    finally:
        if writer is not None:
            writer.close()
    res.cycles = k
    res.wall_s = time.perf_counter() - wall0
    res.trace_s = (t_end - t0) * 1e-9
    res.per_wheel = [tuple(float(x) for x in cycle.est.out[w, [O_MU, O_LO, O_HI, O_STATUS]]) for w in range(5)]
    res.status_counts = status_fl
    return res



def _replay_blocks(trace, cycle, out_path, output_divisor, health_hz, channel_out, progress, capture_cols):
    import time

    from ..canio.frames import FrameBuffer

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
    chans = trace.channel_names
    in_chan = np.asarray(trace.channels, dtype=np.int64)[order] if trace.channels else np.zeros(n, np.int64)
    cap = np.asarray(capture_cols, dtype=np.int64)
    n_cyc = (t_end - t0) // period + 2  # the last frame falls into the cycle at or after it
    out = FrameBuffer(3 * n_cyc)
    cyc_end = np.zeros(n_cyc, np.int64)
    cyc_faults = np.zeros(n_cyc, np.int64)
    cyc_status = np.zeros(n_cyc, np.int64)
    cyc_cap = np.zeros((n_cyc, 5, cap.size))
    cycle.warmup()
    wall0 = time.perf_counter()
    i = k = n_o = 0
    while i < n and k < n_cyc:
        k_stop = min(k + BLOCK_CYCLES, n_cyc)
        # per-cycle views start at this block's first cycle; output frames append after those written
        i, k_new, m = cycle.run_block(rows, t_rx, n, i, k, t0, k_stop, health_every, output_divisor, cap,
                                      out.rows[n_o:], out.t_ns[n_o:], cyc_end[k:], cyc_faults[k:],
                                      cyc_status[k:], cyc_cap[k:])
        k, n_o = k_new, n_o + m
        if progress is not None:
            progress(min(1.0, (t0 + k * period - t0) / max(t_end - t0, 1)))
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
