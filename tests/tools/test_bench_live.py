"""The live-loop measurement of the benchmark reports the service's own timing figures, from a process of
its own (so that the memory figures are the service's)."""

import os


def test_live_loop_process_reports_cycle_distribution_counters_and_its_own_memory():
    from mufric_ecu.tools.bench_system import live_loop_process

    r = live_loop_process(seconds=1.0)
    assert r["cycles"] > 500  # a loaded machine may overrun, never stop
    c = r["cycle_us"]
    assert 0 < c["p50"] <= c["p99"] <= c["p999"] <= c["max"]
    assert r["frames_in"] > 500 and r["frames_out"] >= 2 * (r["cycles"] - 1)
    assert 50 < r["rss_mb_warm"] <= r["rss_mb_after"] + 1
    assert r["pid"] != os.getpid()  # measured in a process of its own, not pytest's
