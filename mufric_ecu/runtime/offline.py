"""Offline replay: the service's cycle over a trace on a simulated clock, as fast as possible.

Cycle k runs at t_k = t_first + (k + 1) / rate and consumes every frame received in
(t_{k-1}, t_k], as the live service would drain them; its output frames carry t_k. The input
frames and the output frames are written to one candump log in time order.
"""

from dataclasses import dataclass, field

import numpy as np

from ..canio.candump import CandumpWriter, Trace
from ..config.rates import RATES
from ..estimation.layout import O_HI, O_LO, O_MU, O_STATUS
from ..kernels.fusion import ST_INVALID
from .cycle import Cycle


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


def replay_offline(trace: Trace, cycle: Cycle, out_path=None, output_divisor: int = RATES.output_divisor,
                   health_hz: int = RATES.health_hz, channel_out: str = "can0", on_cycle=None,
                   progress=None) -> ReplayResult:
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
                cycle.set_health(Uptime=(t_k - t0) * 1e-9, ServiceState=1)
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

