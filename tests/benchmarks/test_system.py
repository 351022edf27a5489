"""The live-loop measurement of the benchmark reports the service's own timing figures, from a process of
its own (so that the memory figures are the service's)."""

import os

import pytest


@pytest.mark.parametrize("link", ["seqpacket", "virtual"])
def test_live_loop_process_reports_cycle_distribution_counters_and_its_own_memory(link):
    """On the raw path's SOCK_SEQPACKET stand-in (the product's recvmsg_into / sendmsg path; bench's headline
    cycle_us) and on python-can's virtual bus (bench's virtual_bus section)."""
    from mufric_ecu.benchmarks.system import live_loop_process

    r = live_loop_process(seconds=1.0, link=link)
    assert r["link"] == link
    # a loaded machine overruns, and every 1 ms period of the run is either a cycle or a counted overrun (exactly
    # 1000 measured idle, 722 + 278, and with three busy loops on two cores, 377 + 623); the run ends with the first
    # cycle done past its second, so a stall across the end lengthens it (a loaded CI run counted 424 + 590)
    assert r["run_s"] >= 1.0
    assert abs(r["cycles"] + r["overruns"] - r["run_s"] * 1000) <= 2, (r["cycles"], r["overruns"], r["run_s"])
    assert r["cycles"] >= 100  # it never stops (a CI run on a loaded host: 414)
    c = r["cycle_us"]
    assert 0 < c["p50"] <= c["p99"] <= c["p999"] <= c["max"]
    assert r["frames_in"] > 100 and r["frames_out"] >= 2 * (r["cycles"] - 1)
    assert 50 < r["rss_mb_warm"] <= r["rss_mb_after"] + 1
    assert r["pid"] != os.getpid()  # measured in a process of its own, not pytest's


def test_the_soak_samples_rss_cycle_times_and_counters_per_stretch():
    """bench's soak section: the loop in stretches, one sample after each (here 3 of 1 s)."""
    from mufric_ecu.benchmarks.system import live_loop_process, soak_summary

    r = live_loop_process(seconds=3.0, sample_s=1.0)
    sm = r["samples"]
    assert [x["t_s"] for x in sm] == [1.0, 2.0, 3.0]
    assert all(x["cycle_us"] and 0 < x["cycle_us"]["p50"] <= x["cycle_us"]["p99"] for x in sm)
    cyc = [x["cycles"] for x in sm]
    assert cyc[0] > 100 and cyc[0] < cyc[1] < cyc[2] <= r["cycles"]  # counters so far, not per stretch
    assert all(x["crc_errors"] == 0 for x in sm)
    assert sm[0]["frames_in"] < sm[1]["frames_in"] < sm[2]["frames_in"]  # fed throughout
    s = soak_summary(r)
    assert s["samples"] == 3 and s["cycles"] == cyc[2] and s["minutes"] == 0.05
    assert s["rss_growth_mb"] == sm[-1]["rss_mb"] - sm[0]["rss_mb"]
    assert s["cycle_p99_us_max"] >= max(s["cycle_p99_us_first"], s["cycle_p99_us_last"])
    fed = [b["frames_in"] - a["frames_in"] for a, b in zip(sm, sm[1:], strict=False)]
    assert s["frames_in_min_per_stretch"] == min(fed) > 0
