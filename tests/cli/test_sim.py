"""``mufric-ecu sim``: list, one scenario, a grid, and clear errors."""

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.cli.main import main
from mufric_ecu.sim.truth import load_truth


def test_list_names_the_library(capsys):
    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out
    assert "song_t3_7" in out and "252 runs" in out


def test_one_scenario_writes_trace_and_truth(tmp_path, capsys):
    sc = tmp_path / "brake.yaml"
    sc.write_text("duration_s: 1.5\ninitial: {speed_kmh: 60}\nroad: {mu: 0.5}\n"
                  "driver: {brake_torque_nm: [[0.5, 0], [0.6, 5000]]}\n")
    out = tmp_path / "o" / "brake.log.gz"
    assert main(["sim", str(sc), "-o", str(out), "--seed", "5"]) == 0
    assert read_candump(out).n == 3000
    truth, meta = load_truth(tmp_path / "o" / "brake.truth.npz")
    assert meta["seed"] == 5 and meta["scenario"] == "brake"
    assert np.min(truth["ax"]) < -3.0  # it braked
    assert "real time" in capsys.readouterr().err


def test_grid_writes_one_trace_per_combination(tmp_path):
    sc = tmp_path / "g.yaml"
    sc.write_text("name: g\nduration_s: 0.2\ninitial: {speed_kmh: 20}\ngrid: {road.mu: [0.3, 0.9], "
                  "initial.speed_kmh: [10, 20]}\n")
    assert main(["sim", str(sc), "-o", str(tmp_path / "grid")]) == 0
    files = sorted(p.name for p in (tmp_path / "grid").glob("*.log.gz"))
    assert files == [f"g_{i:03d}.log.gz" for i in range(4)]
    mus = sorted(float(load_truth(tmp_path / "grid" / f"g_{i:03d}.truth.npz")[0]["mu_peak_x_fl"][0]) for i in range(4))
    assert mus == pytest.approx([0.3, 0.3, 0.9, 0.9])  # float32 truth


def test_errors_exit_2_with_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration_s: 1\nroad: {mu: -1}\n")
    assert main(["sim", str(bad), "-o", str(tmp_path / "x.log")]) == 2
    assert f"{bad}:2" in capsys.readouterr().err
    assert main(["sim", "no_such_scenario", "-o", str(tmp_path / "x.log")]) == 2
    assert "shipped:" in capsys.readouterr().err
    assert main(["sim"]) == 2
