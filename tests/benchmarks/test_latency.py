"""Latency pairing on synthetic recordings with known answers, and the command's refusal of non-SocketCAN buses."""

import numpy as np
import pytest

from mufric_ecu.benchmarks.latency import pair_latencies, stats_us, trigger_of
from mufric_ecu.canio.candump import CandumpWriter, read_candump
from mufric_ecu.cli.main import main

MS = 1_000_000


def _rec(tmp_path, events):
    p = tmp_path / "rec.log"
    with CandumpWriter(p, "vcan0") as w:
        for t, ident in sorted(events):
            w.write(t, ident, bytes(8))
    return read_candump(p)


def test_each_output_is_paired_with_the_newest_input_before_it(tmp_path):
    ev = []
    for k in range(10):  # inputs every 1 ms, an answer 300 us after every second input
        ev.append((10**9 + k * MS, 0x100))
        if k % 2 == 0:
            ev.append((10**9 + k * MS + 300_000, 0x180))
    ev.append((10**9 + 8 * MS + 500_000, 0x180))  # a second output after the same input: not a new answer
    ev += [(10**9 + k * MS + 50_000, 0x101) for k in range(10)]  # other traffic is ignored
    lat, periods, n = pair_latencies(_rec(tmp_path, ev), 0x100)
    assert n == 10
    assert lat.tolist() == [300_000] * 5
    assert trigger_of(_rec(tmp_path, ev)) in (0x100, 0x101)


def test_outputs_before_any_input_are_not_latencies(tmp_path):
    lat, _, _ = pair_latencies(_rec(tmp_path, [(10**9, 0x180), (10**9 + MS, 0x100), (10**9 + 3 * MS, 0x180)]), 0x100)
    assert lat.tolist() == [2 * MS]


def test_stats_in_microseconds():
    s = stats_us(np.array([1000, 2000, 3000]))
    assert s["p50"] == 2.0 and s["max"] == 3.0 and s["n"] == 3
    assert stats_us([])["n"] == 0


def test_latency_needs_socketcan(tmp_path, capsys):
    p = tmp_path / "t.log"
    with CandumpWriter(p, "vcan0") as w:
        w.write(10**9, 0x100, bytes(8))
    assert main(["latency", str(p), "--bus", "virtual:x"]) == 1
    assert "needs a SocketCAN interface" in capsys.readouterr().err


def test_cli_defaults_match_the_configuration_modules():
    from mufric_ecu.cli import common
    from mufric_ecu.config.profile import DEFAULT_PROFILE
    from mufric_ecu.config.vehicle import DEFAULT_VEHICLE

    assert (common.DEFAULT_PROFILE, common.DEFAULT_VEHICLE) == (DEFAULT_PROFILE, DEFAULT_VEHICLE)


def test_floor_replies_pair_with_the_trigger_they_echo(tmp_path):
    from mufric_ecu.benchmarks.latency import pair_echoes

    p = tmp_path / "floor.log"
    with CandumpWriter(p, "vcan0") as w:
        # a backlogged responder: each reply comes after the next trigger; pairing by payload still gives
        # the true 1.5 ms, where "newest trigger before" would claim 0.5 ms
        for k in range(5):
            w.write(10**9 + k * MS, 0x100, bytes([k]) * 8)
        for k in range(5):
            w.write(10**9 + k * MS + 1_500_000, 0x180, bytes([k]) * 8 + bytes(24), fd=True)
    rec = read_candump(p)
    lat, n = pair_echoes(rec, 0x100)
    assert n == 5 and lat.tolist() == [1_500_000] * 5
    assert pair_latencies(rec, 0x100)[0].tolist() != lat.tolist()


def _report(lat_p50, lat_p99, fl_p50, fl_p99, n=100, n_floor=100):
    # the shape of measure()'s report
    lat = {"p50": lat_p50, "p99": lat_p99, "p999": lat_p99, "max": lat_p99, "n": n}
    fl = {"p50": fl_p50, "p99": fl_p99, "p999": fl_p99, "max": fl_p99, "n": n_floor}
    ratio = {q: (lat[q] / fl[q] if lat[q] is not None and fl[q] else None) for q in ("p50", "p99")}
    return {"latency_us": lat, "floor_us": fl, "ratio": ratio}


def test_latency_budget_judges_ratios_and_microseconds():
    from mufric_ecu.cli.latency import over_budget

    ok = _report(500.0, 900.0, 250.0, 600.0)  # ratios 2.0 and 1.5
    assert over_budget(ok, max_ratio_p50=2.5, max_ratio_p99=2.0, max_us_p99=1000.0) == []
    assert over_budget(ok, max_ratio_p50=1.9) == ["latency p50 2.00x the floor, budget 1.9x"]
    assert over_budget(ok, max_ratio_p99=1.4) == ["latency p99 1.50x the floor, budget 1.4x"]
    assert over_budget(ok, max_us_p99=800.0) == ["latency p99 900 us, budget 800 us"]
    # too few answers, or no floor, never passes a budget that needs them
    few = _report(500.0, 900.0, 250.0, 600.0, n=5)
    assert over_budget(few) == ["5 latency samples, fewer than 20"]
    no_floor = _report(500.0, 900.0, None, None, n_floor=0)
    bad = over_budget(no_floor, max_ratio_p50=10.0)
    assert len(bad) == 2 and "no ratio to judge" in bad[0] and "not measured" in bad[1]


def test_canplayer_keeps_the_traces_timing_only():
    from mufric_ecu.benchmarks.latency import measure
    from mufric_ecu.errors import MufricError

    with pytest.raises(MufricError, match=r"canplayer plays a trace on its own timing only \(--speed 0.5"):
        measure("unused.log", can_utils=True, speed=0.5)
