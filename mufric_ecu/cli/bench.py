"""``mufric-ecu bench``: the timing benchmark (reports; never fails on noise)."""

import platform

import numba
import numpy as np

from .. import __version__
from ..benchmarks import codec as bench_codec
from ..benchmarks import replay as bench_replay
from ..benchmarks import sim as bench_sim
from ..benchmarks import step as bench_step
from ..benchmarks import system as bench_system
from .common import write_json

SECTIONS = ("codec", "step", "native", "replay", "system", "sim", "intire", "soak")
DEFAULT_SECTIONS = tuple(s for s in SECTIONS if s != "soak")  # the soak runs for --soak-minutes: asked for by name


def add_parser(sub):
    p = sub.add_parser(
        "bench", help="timing benchmark: project vs the obvious alternative, side by side",
        description="Timing benchmark. Every figure is a distribution (median, p99, max) over many calls measured "
                    "in one run, interleaved in blocks so that machine noise hits each variant alike; compare "
                    "ratios, not absolute numbers. Section 'codec': one cycle's native input frames decoded and "
                    "one cycle's output frames encoded by the njit codec (one call from Python each) next to "
                    "cantools decode_message/encode_message on the same frames, with and without the E2E CRC. "
                    "Section 'step': the estimator step called from Python (dispatch included), from an njit "
                    "loop (pure compute) and the readable NumPy reference step, on the same synthetic inputs. "
                    "Section 'replay': offline replay of the Ford Fusion logs through the service cycle "
                    "(throughput in multiples of real time, per-cycle time including the Python loop). "
                    "Section 'system': start-up to the first output frame (cold and warm numba cache), resident "
                    "memory, the allocation check, and the project's I/O path (its raw SocketCAN code over an "
                    "AF_UNIX SOCK_SEQPACKET stand-in, and on python-can's virtual bus) against the baseline a user "
                    "would write first (python-can recv per frame + cantools + the same step + cantools encode + "
                    "send), and the service's own loop for --live-seconds with a fixture played in, on the "
                    "stand-in (cycle_us, ratios.vs_baseline) and on the virtual bus (virtual_bus) (cycle time, "
                    "wake-up lateness, deadline misses, RSS after). Section 'sim': the simulator's "
                    "plant loop in multiples of real time on one core over the verification "
                    "scenarios (median of 3 runs each), and end to end with sensors, trace encoding and truth file. "
                    "Section 'native': the estimator step against its C port (mufric_ecu/benchmarks/step_ref.c) "
                    "compiled with the system compiler at -O2, outputs checked to 1e-9, both driven by a compiled "
                    "loop (skipped with a message without a compiler). Section 'intire': the in-tire accelerometer "
                    "kernel, one revolution per call at 32, 96 and 130 km/h, next to its NumPy reference.")
    p.add_argument("--sections", default=",".join(DEFAULT_SECTIONS),
                   help=f"comma-separated ({', '.join(SECTIONS)}; default all but soak)")
    p.add_argument("--soak-minutes", type=float, default=30.0,
                   help="section 'soak': the service this long on the looping fixture over the raw path's stand-in, "
                        "sampled every --soak-sample-seconds (RSS, cycle time, deadline misses, counter and CRC "
                        "errors, input frames fed, active faults; default 30)")
    p.add_argument("--soak-sample-seconds", type=float, default=30.0, help="the soak's sampling interval (default 30)")
    p.add_argument("-n", "--iterations", type=int, default=20000, help="calls per variant (default 20000)")
    p.add_argument("--json", metavar="PATH", help="write the figures as JSON ('-' for stdout)")
    p.add_argument("--live-seconds", type=float, default=10.0,
                   help="duration of the live-loop measurement in the system section (default 10 s)")
    p.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                   help="system section: run the live loop a second time under SCHED_FIFO at this priority (1-99), "
                        "side by side with the default scheduler")
    p.add_argument("--compare", metavar="OLD.json", help="compare this run's figures with an earlier --json report")
    p.set_defaults(run=run)


def machine_info() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import os

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numba": numba.__version__,
            "numpy": np.__version__, "mufric_ecu": __version__, "platform": platform.platform()}


def run(args):
    wanted = [s.strip() for s in args.sections.split(",") if s.strip()]
    for s in wanted:
        if s not in SECTIONS:
            from ..errors import ConfigError

            raise ConfigError(f"--sections: unknown section {s!r} (known: {', '.join(SECTIONS)})")
    old = None
    if args.compare:
        from ..benchmarks.compare import load_report

        old = load_report(args.compare)  # fail before the long run, not after it
    report = {"machine": machine_info()}
    if "codec" in wanted:
        c = bench_codec.run(args.iterations)
        report["codec"] = c
        if args.json != "-":
            print(f"codec, one 1 kHz cycle ({c['frames_per_cycle']['decode']} input frames decoded, "
                  f"{c['frames_per_cycle']['encode']} output frames encoded), us per call:")
            print(f"  {'variant':<26}{'p50':>9}{'p99':>9}{'max':>9}")
            for k in ("decode_ours", "decode_cantools", "decode_cantools_e2e", "encode_ours", "encode_cantools",
                      "encode_cantools_e2e"):
                v = c[k]
                print(f"  {k:<26}{v['p50']:>9.2f}{v['p99']:>9.2f}{v['max']:>9.1f}")
            print(f"  decode: {c['ratio_decode']:.1f}x faster than cantools ({c['ratio_decode_e2e']:.1f}x with E2E)")
            print(f"  encode: {c['ratio_encode']:.1f}x faster than cantools ({c['ratio_encode_e2e']:.1f}x with E2E)")
    if "step" in wanted:
        st = bench_step.run(args.iterations)
        report["step"] = st
        report["step_us"] = {k: st["step_us"][k] for k in ("p50", "p99")}  # the stable top-level key
        if args.json != "-":
            j, r = st["step_us"], st["reference_step_us"]
            print("estimator step (four wheels, one call from Python), us:")
            print(f"  jitted      p50 {j['p50']:8.2f}  p99 {j['p99']:8.2f}  max {j['max']:8.1f}")
            print(f"  in njit loop    {st['step_in_njit_loop_us']:8.2f}  (dispatch {st['dispatch_us']:.2f})")
            print(f"  reference   p50 {r['p50']:8.1f}  p99 {r['p99']:8.1f}")
            print(f"  jitted step {st['ratio_vs_reference']:.0f}x faster than the reference")
    if "replay" in wanted:
        rp = bench_replay.run()
        report["replay"] = rp
        report["replay_x_realtime"] = rp["replay_x_realtime"]
        if args.json != "-":
            print("offline replay of real traffic (Ford Fusion logs, 1 kHz cycle on 100/50 Hz inputs):")
            for name, r in rp["logs"].items():
                c = r["per_call"]["cycle_us"]
                print(f"  {name[:44]:<44} {r['x_realtime']:6.0f}x real time ({r['us_per_cycle']:.1f} us a cycle); "
                      f"one call a cycle {r['per_call']['x_realtime']:.0f}x, p50 {c['p50']:.1f} us "
                      f"p99 {c['p99']:.1f} us")
            print(f"  all logs: {rp['replay_x_realtime']:.0f}x real time (one call a cycle: "
                  f"{rp['per_call_x_realtime']:.0f}x)")
    if "system" in wanted:
        io = bench_system.io_paths()
        report["io_paths"] = io
        # the headline figures are the product's own path (the raw SocketCAN path over its stand-in); python-can's
        # virtual bus, which an earlier report measured under the same keys, moves under virtual_bus
        # against the baseline on the same link (a user's Python on the raw socket: recv, struct, cantools, send)
        report["ratios"] = {**report.get("ratios", {}), "vs_baseline": io["raw_vs_baseline_raw"]}
        if "step" in report:
            report["ratios"]["vs_reference_step"] = report["step"]["ratio_vs_reference"]
        report["startup_s"] = bench_system.startup_s()
        report["allocations"] = bench_system.allocations()
        # the service's own process (the loop and its player thread): its RSS is the service's, not the bench's
        live = bench_system.live_loop_process(args.live_seconds, link="seqpacket")
        live_v = bench_system.live_loop_process(args.live_seconds, link="virtual")
        report["live_loop"] = live
        report["cycle_us"] = live["cycle_us"]
        report["virtual_bus"] = {"cycle_us": live_v["cycle_us"], "vs_baseline": io["vs_baseline"],
                                 "live_loop": live_v}
        report["rss_mb"] = {"warm": live["rss_mb_warm"], "after_live": live["rss_mb_after"],
                            "bench_process": bench_system.rss_mb()}
        if args.live_seconds >= 600:  # the "after a 10-minute run"
            report["rss_mb"]["after_run"] = live["rss_mb_after"]
        lives = [live, live_v]
        if args.fifo:
            live_f = bench_system.live_loop_process(args.live_seconds, fifo_priority=args.fifo, link="seqpacket")
            report["live_loop_fifo"] = live_f
            lives.append(live_f)
        if args.json != "-":
            p, r, b = io["project"], io["project_raw"], io["baseline"]
            rp_ = io["project_raw_recvmsg"]
            print("I/O path per cycle (2 frames in, 2 out), us:")
            br = io["baseline_raw"]
            print(f"  project, raw path (seqpacket stand-in)  p50 {r['p50']:7.1f}  p99 {r['p99']:7.1f}   "
                  f"({io['raw_vs_baseline_raw']:.1f}x the baseline on the same link, "
                  f"{io['raw_vs_baseline']:.1f}x python-can's)")
            print(f"    the same, drained from Python         p50 {rp_['p50']:7.1f}  p99 {rp_['p99']:7.1f}   "
                  f"({io['raw_recvmsg_vs_baseline']:.1f}x)")
            print(f"  project, virtual bus                    p50 {p['p50']:7.1f}  p99 {p['p99']:7.1f}   "
                  f"({io['vs_baseline']:.1f}x)")
            print(f"  baseline python-can + cantools, virtual  p50 {b['p50']:7.1f}  p99 {b['p99']:7.1f}")
            print(f"  baseline socket + cantools, stand-in     p50 {br['p50']:7.1f}  p99 {br['p99']:7.1f}")
            st = report["startup_s"]
            print(f"start-up to first output frame, as installed (runtime dependencies only): cold {st['cold']:.1f} s, "
                  f"warm {st['warm']:.2f} s; warm with this environment's extras {st['warm_with_extras']:.2f} s")
            print(f"allocations: {report['allocations']}; service process RSS after warm-up "
                  f"{report['rss_mb']['warm']:.0f} MB (bench process {report['rss_mb']['bench_process']:.0f} MB)")
            for lv in lives:
                c, lw = lv["cycle_us"], lv["wake_late_us"]
                sched = f"SCHED_FIFO {lv['sched_fifo_priority']}" if lv["sched_fifo_priority"] else "default scheduler"
                where = "the raw path's seqpacket stand-in" if lv["link"] == "seqpacket" else "python-can's virtual bus"
                print(f"live loop {lv['seconds']:.0f} s at {lv['rate_hz']} Hz on {where} ({lv['fixture']}, "
                      f"{sched}): cycle p50 {c['p50']:.1f} us p99 {c['p99']:.1f} p99.9 {c['p999']:.1f} max "
                      f"{c['max']:.0f}; wake-up late p50 {lw['p50']:.1f} us p99 {lw['p99']:.1f} max {lw['max']:.0f}; "
                      f"{lv['deadline_misses']} deadline misses in {lv['cycles']} cycles; service RSS "
                      f"{lv['rss_mb_warm']:.0f} MB warm, {lv['rss_mb_after']:.0f} MB after")
                ms = lv.get("misses")
                if ms and ms["logged"]:
                    print(f"  misses: {ms['previous_cycle']} after a cycle that ran into the deadline, "
                          f"{ms['late_wake_up']} woken late while waiting (of {ms['logged']} logged; lateness p50 "
                          f"{ms['late_us_p50']:.0f} us, max {ms['late_us_max']:.0f}); the loop's thread preempted "
                          f"{ms['involuntary_switches']} times, {ms['host_steal_s']:.2f} s of CPU stolen by the "
                          f"host during the run")
    if "sim" in wanted:
        sm = bench_sim.run()
        report["sim"] = sm
        if args.json != "-":
            print(f"simulator, one core: plant {sm['plant_x_realtime']:.0f}x real time over the verification scenarios "
                  f"(per-scenario median {sm['plant_x_realtime_median']:.0f}x); end to end with trace and truth "
                  f"{sm['end_to_end_x_realtime']:.0f}x ({sm['end_to_end_scenario']})")
    if "native" in wanted:
        from ..benchmarks import native as bench_native

        nt = bench_native.run()
        report["native"] = nt
        if nt["available"] and not nt["stale"]:  # a stale port times another step: no ratio of this one
            report["ratios"] = {**report.get("ratios", {}), "vs_c_reference": nt["jit_vs_c"]}
        if args.json != "-":
            if not nt["available"]:
                print(f"native reference: {nt['reason']}")
            elif nt["stale"]:
                print(f"estimator step against its C port: STALE (the step's sources hash {nt['source_hash']}, the "
                      f"port was written for {nt['ported_hash']}): C {nt['c_step_us_mean']:.2f} us, jitted "
                      f"{nt['jit_step_in_njit_loop_us_mean']:.2f} us per step, not compared; port the change and "
                      f"run python -m mufric_ecu.benchmarks.native --stamp")
            else:
                print(f"estimator step against its C port ({nt['compiler']} -O2, {nt['steps']} steps x "
                      f"{nt['repeats']}, both driven by a compiled loop): C {nt['c_step_us_mean']:.2f} us, jitted "
                      f"{nt['jit_step_in_njit_loop_us_mean']:.2f} us per step ({nt['jit_vs_c']:.1f}x); outputs "
                      f"{'match' if nt['match_1e9'] else 'DIFFER'} "
                      f"(largest relative difference {nt['max_rel_diff']:.1e})")
    if "intire" in wanted:
        from ..benchmarks import (
            intire as bench_intire,  # imported here: the system section's RSS is the service's, not the bench's
        )

        it = bench_intire.run()
        report["intire"] = it
        if args.json != "-":
            print("in-tire kernel, one revolution per call from Python (profile mode), us:")
            for k, r in it.items():
                c = r["kernel_us"]
                print(f"  {k:>7} ({r['samples_per_rev']:4d} samples)  p50 {c['p50']:6.1f}  p99 {c['p99']:6.1f}  "
                      f"max {c['max']:7.1f}   reference p50 {r['reference_us_p50']:7.1f}")
    if "soak" in wanted:
        if not (0 < args.soak_sample_seconds <= args.soak_minutes * 60):
            from ..errors import ConfigError

            raise ConfigError(f"--soak-sample-seconds must be above 0 and at most the soak's length "
                              f"({args.soak_minutes * 60:g} s), got {args.soak_sample_seconds:g}")
        if args.json != "-":
            print(f"soak: the service {args.soak_minutes:g} min on the looping fixture (raw path's stand-in), a sample "
                  f"every {args.soak_sample_seconds:g} s:", flush=True)
        live = bench_system.live_loop_process(args.soak_minutes * 60, link="seqpacket",
                                              sample_s=args.soak_sample_seconds)
        sk = bench_system.soak_summary(live)
        report["soak"] = {**sk, "live_loop": live}
        if args.json != "-":
            print(f"  RSS {sk['rss_mb_first']:.1f} -> {sk['rss_mb_last']:.1f} MB (max {sk['rss_mb_max']:.1f}); "
                  f"cycle p99 {sk['cycle_p99_us_first']:.0f} us in the first sample, {sk['cycle_p99_us_last']:.0f} in "
                  f"the last (max {sk['cycle_p99_us_max']:.0f}); {sk['deadline_misses']} deadline misses in "
                  f"{sk['cycles']} cycles; "
                  f"{sk['counter_errors']} counter errors ({sk['trace_loops_played']} loops of the trace, whose alive "
                  f"counters jump where it restarts), {sk['crc_errors']} CRC errors; at least "
                  f"{sk['frames_in_min_per_stretch']} input frames a stretch; active faults seen "
                  f"{[hex(f) for f in sk['faults_active_seen']]}")
    if old is not None:
        from ..benchmarks.compare import compare

        cmp = compare(report, old)
        report["compare"] = {"against": args.compare, **cmp}
        if args.json != "-":
            print(f"against {args.compare}" + ("" if cmp["same_machine"] else
                                               " (another machine: only the ratio figures compare)") + ":")
            for k, r in cmp["figures"].items():
                ratio = f"{r['ratio']:.2f}x" if r["ratio"] is not None else "-"
                print(f"  {k:<44} {r['old']:>10.3g} -> {r['new']:>10.3g}  {ratio}")
    if args.json:
        write_json(args.json, report)
    return 0
