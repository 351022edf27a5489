"""Offline replay throughput on real traffic: the bundled Ford Fusion logs through the service's cycle on a
simulated clock, no output file, in multiples of real time.

The figure is the block path's (``replay_offline`` without a callback: blocks of cycles in one njit call each,
as ``replay --offline`` and ``eval`` run), the median of REPEATS runs of each log. The per-call path (a
callback after every cycle: blocks of one cycle, one Python -> njit call each) is timed beside it on the same
log, which also gives per-cycle percentiles."""

import time

import numpy as np

from ..canio.candump import read_candump
from ..config.profile import load_profile
from ..config.vehicle import load_vehicle
from ..offline import regress
from ..runtime.cycle import Cycle
from ..runtime.offline import replay_offline

REPEATS = 5


def run() -> dict:
    logs = regress.logs()
    v = load_vehicle("ford_fusion_2017")
    per_log = {}
    total_trace = total_wall = total_wall_calls = 0.0
    for log in logs:
        trace = read_candump(log)
        replay_offline(trace, Cycle(load_profile("ford_fusion_2017", v), v), None)  # warm-up: compiles the block
        # a shared machine's noise moves single runs by up to 2x: the median of REPEATS runs
        runs = [replay_offline(trace, Cycle(load_profile("ford_fusion_2017", v), v), None) for _ in range(REPEATS)]
        walls = sorted(r.wall_s for r in runs)
        res = runs[0]
        wall = float(np.median(walls))
        cycle = Cycle(load_profile("ford_fusion_2017", v), v)
        cycle.warmup()
        times: list[int] = []
        last = [time.perf_counter_ns()]

        def tick(k, t, c, times=times, last=last):
            now = time.perf_counter_ns()
            times.append(now - last[0])
            last[0] = now

        calls = replay_offline(trace, cycle, None, on_cycle=tick)
        a = np.array(times[1:], dtype=np.float64) / 1e3
        per_log[regress.log_name(log) + ".candump"] = {
            "trace_s": res.trace_s, "wall_s": wall, "x_realtime": res.trace_s / wall,
            "wall_s_min": walls[0], "repeats": REPEATS,
            "cycles": res.cycles, "frames_in": res.frames_in, "us_per_cycle": wall / res.cycles * 1e6,
            "per_call": {"wall_s": calls.wall_s, "x_realtime": calls.trace_s / calls.wall_s,
                         "cycle_us": {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)),
                                      "p999": float(np.percentile(a, 99.9)), "max": float(a.max())}}}
        total_trace += res.trace_s
        total_wall += wall
        total_wall_calls += calls.wall_s
    return {"logs": per_log, "replay_x_realtime": total_trace / total_wall,
            "per_call_x_realtime": total_trace / total_wall_calls}
