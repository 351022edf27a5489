import json
import subprocess
import sys

import pytest

from mufric_ecu.cli.main import COMMANDS, main


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_every_subcommand_has_help(cmd, capsys):
    with pytest.raises(SystemExit) as ei:
        main([cmd, "--help"])
    assert ei.value.code == 0
    assert "usage: mufric-ecu " + cmd in capsys.readouterr().out


def test_usage_error_exits_2():
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.cli.main", "decode"], capture_output=True, text=True)
    assert r.returncode == 2 and "required" in r.stderr


def test_config_error_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ndbc: mufric.dbc\nmessages: {}\ninputs: {}\nbogus: 1\n")
    log = tmp_path / "t.log"
    log.write_text("(1.000000) can0 100##0" + "00" * 32 + "\n")
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.cli.main", "decode", str(log), "--profile", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{bad}:5: unknown key 'bogus'" in lines[0]


def test_runtime_error_exits_1(tmp_path, capsys):
    assert main(["decode", str(tmp_path / "missing.log")]) == 1
    assert "missing.log" in capsys.readouterr().err


def test_busload_native_within_budget(capsys):
    assert main(["busload", "--json", "-"]) == 0
    rep = json.loads(capsys.readouterr().out)
    as_sent = rep["scenarios"]["as_sent"]
    assert as_sent["load"] <= 0.60 and as_sent["output_hz"] == 1000
    names = {m["name"]: m for m in as_sent["messages"]}
    assert names["MUFRIC_IN"]["rate_hz"] == 1000 and names["MUFRIC_HEALTH"]["rate_hz"] == 10
    assert rep["scenarios"]["outputs_100hz"]["load"] < as_sent["load"]


def test_busload_at_2mbps_data_phase_is_over_budget(capsys):
    # the reason the DBC chooses 5 Mbit/s: at 2 Mbit/s the 1 kHz set exceeds 60 %
    assert main(["busload", "--data-bitrate", "2000000", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["scenarios"]["as_sent"]["load"] > 0.60


def test_demo_part2_runs_the_ford_log_and_says_why_it_is_not_observable(capsys):
    assert main(["demo", "--part", "2", "--seconds", "1.5"]) == 0
    out = capsys.readouterr().out
    import re

    n = int(re.search(r"(\d+) friction frames received", out).group(1))
    loop = re.search(r"^loop: (\d+) cycles at 1000 Hz, .* (\d+) overruns", out, re.M)
    cycles, overruns = int(loop.group(1)), int(loop.group(2))
    # every cycle the loop ran sent its friction frame, and the listener heard each (a loaded host runs fewer cycles:
    # the schedule skips the periods it overran, counted, so cycles and overruns together span the 1.5 s)
    assert n >= cycles and cycles + overruns >= 1400, (n, cycles, overruns)
    for w in ("FL", "FR", "RL", "RR"):
        assert re.search(rf"^{w} +NOT_OBSERVABLE", out, re.M)  # steady driving on a dry road
    assert "cycle compute: p50" in out
    assert "vehicle ford_fusion_2017" in out  # the bundled log's own car, not the estimator's default
    assert "Why NOT_OBSERVABLE" in out


def test_demo_refuses_a_trace_without_a_part(capsys):
    assert main(["demo", "--trace", "x.log"]) == 2
    assert "--trace needs --part" in capsys.readouterr().err


def test_bench_json_has_the_stable_keys(capsys):
    assert main(["bench", "--sections", "codec,step", "-n", "300", "--json", "-"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert {"machine", "codec", "step"} <= set(rep)
    assert rep["codec"]["rejected_frames"] == 0
    assert rep["step"]["step_us"]["p50"] > 0 and rep["step"]["ratio_vs_reference"] > 1
    assert main(["bench", "--sections", "nope"]) == 2


def test_bench_io_paths_runs_the_five_paths():
    from mufric_ecu.benchmarks.system import io_paths, rss_mb

    r = io_paths(200)
    names = ("project", "project_raw", "project_raw_recvmsg", "baseline", "baseline_raw")
    assert [r[k]["n"] for k in names] == [100] * 5
    # bench's ratios.vs_baseline is the raw path against the baseline on the same link
    assert r["vs_baseline"] > 0 and r["raw_vs_baseline"] > 0 and r["raw_vs_baseline_raw"] > 0
    assert rss_mb() > 10


def test_bench_compare_reports_new_over_old(tmp_path, capsys):
    old = {"machine": {"cpu": "other", "cores": 8}, "step": {"step_us": {"p50": 4.0, "p99": 9.0}, "samples": 10},
           "replay_x_realtime": 100.0, "gone": {"p50": 1.0}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert main(["bench", "--sections", "step", "-n", "200", "--compare", str(tmp_path / "old.json"),
                 "--json", str(tmp_path / "new.json")]) == 0
    rep = json.loads((tmp_path / "new.json").read_text())
    c = rep["compare"]
    assert c["same_machine"] is False and "another machine" in capsys.readouterr().out
    row = c["figures"]["step.step_us.p50"]
    assert row["old"] == 4.0 and row["ratio"] == pytest.approx(rep["step"]["step_us"]["p50"] / 4.0)
    assert "step.step_us.p99" not in c["figures"]  # only medians and named figures are compared
    assert "gone.p50" in c["only_old"]
    assert main(["bench", "--compare", str(tmp_path / "missing.json")]) == 2


def test_bench_compare_maps_an_old_reports_virtual_bus_figures():
    """A report from before the raw-path stand-in measured cycle_us and ratios.vs_baseline on python-can's
    virtual bus: they compare with the new report's virtual_bus figures, not with the raw path's."""
    from mufric_ecu.benchmarks.compare import compare

    old = {"cycle_us": {"p50": 120.0}, "ratios": {"vs_baseline": 2.0}}
    new = {"cycle_us": {"p50": 30.0}, "ratios": {"vs_baseline": 6.0},
           "virtual_bus": {"cycle_us": {"p50": 100.0}, "vs_baseline": 2.2},
           "io_paths": {"baseline_raw": {"p50": 130.0}, "raw_vs_baseline": 24.0}}
    f = compare(new, old)["figures"]
    assert f["virtual_bus.cycle_us.p50"]["ratio"] == pytest.approx(100.0 / 120.0)
    assert f["virtual_bus.vs_baseline"]["ratio"] == pytest.approx(1.1)
    assert "cycle_us.p50" not in f and "ratios.vs_baseline" not in f
    same = compare(new, new)["figures"]  # two new reports: key for key
    assert same["cycle_us.p50"]["ratio"] == 1.0 and same["virtual_bus.cycle_us.p50"]["ratio"] == 1.0
    assert same["ratios.vs_baseline"]["ratio"] == 1.0
    # a report from between the stand-in and the same-link baseline: its ratios.vs_baseline was the raw path
    # against python-can's baseline, io_paths.raw_vs_baseline now
    mid = {"cycle_us": {"p50": 40.0}, "ratios": {"vs_baseline": 6.0}, "virtual_bus": {"vs_baseline": 2.0},
           "io_paths": {"raw_vs_baseline": 6.0}}
    g = compare(new, mid)["figures"]
    assert g["io_paths.raw_vs_baseline"]["ratio"] == pytest.approx(4.0) and "ratios.vs_baseline" not in g
