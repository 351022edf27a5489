"""``mufric-ecu twins``: the report, its JSON and its plot."""

import json

from mufric_ecu.cli.main import main


def test_twins_prints_writes_json_and_plots(tmp_path, capsys):
    js, png = tmp_path / "t.json", tmp_path / "t.png"
    assert main(["twins", "90", "--slip-shift-deg", "0", "--friction-ratio", "1.25", "--no-estimator",
                 "--json", str(js), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "twin inside the suite's drawn ranges: yes" in out
    r = json.loads(js.read_text())
    assert "_series" not in r and r["friction_ratio"] == 1.25 and len(r["truth"]) == 4
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_twins_refuses_a_non_positive_friction_ratio(capsys):
    assert main(["twins", "90", "--friction-ratio", "0"]) == 2
    assert "--friction-ratio must be positive" in capsys.readouterr().err


def test_twins_refuses_a_run_without_a_steady_turn(capsys):
    assert main(["twins", "0", "--no-estimator"]) == 2  # seed 0: braking
    assert "not a steady turn" in capsys.readouterr().err
