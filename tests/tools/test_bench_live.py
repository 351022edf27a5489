"""The live-loop measurement of the benchmark reports the service's own timing figures."""


def test_live_loop_reports_cycle_distribution_and_counters():
    from mufric_ecu.tools.bench_system import live_loop

    r = live_loop(seconds=1.0)
    assert r["cycles"] > 500  # a loaded machine may overrun, never stop
    c = r["cycle_us"]
    assert 0 < c["p50"] <= c["p99"] <= c["p999"] <= c["max"]
    assert r["frames_in"] > 500 and r["frames_out"] >= 2 * (r["cycles"] - 1)
    assert r["rss_mb_after"] > 50
