"""The outputs as COVESA VSS signals: the overlay validates with vss-tools over the repository's base tree, and
`decode --outputs --vss` publishes only paths of that tree, in percent, and a number only where the status
carries one."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mufric_ecu.cli.main import main
from mufric_ecu.resources import data_dir

VSS = data_dir("vss")
ROOT = Path(__file__).resolve().parents[2]


def _vspec():
    exe = Path(sys.executable).parent / "vspec"
    assert exe.is_file(), "vss-tools is a test dependency (pyproject [test])"
    return str(exe)


@pytest.fixture(scope="module")
def leaves(tmp_path_factory):
    out = tmp_path_factory.mktemp("vss") / "tree.json"
    r = subprocess.run([_vspec(), "export", "json", "--vspec", str(VSS / "base.vspec"), "-l", str(VSS / "mufric.vspec"),
                        "-u", str(VSS / "units.yaml"), "-q", str(VSS / "quantities.yaml"), "--strict", "-o", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    found = {}

    def walk(node, path):
        for name, child in node.get("children", {}).items():
            if "children" in child:
                walk(child, f"{path}.{name}")
            else:
                found[f"{path}.{name}"] = child
    walk(json.loads(out.read_text())["Vehicle"], "Vehicle")
    return found


def test_the_overlay_validates_and_keeps_the_standard_nodes(leaves):
    for leaf in ("MostProbable", "LowerBound", "UpperBound"):
        node = leaves[f"Vehicle.ADAS.ESC.RoadFriction.{leaf}"]
        assert node["datatype"] == "float" and node["unit"] == "percent" and node["type"] == "sensor"
    wheel = [p for p in leaves if ".Wheel." in p]
    assert len(wheel) == 20  # 4 wheels x MostProbable, bounds, Status, Excitation


def test_vss_strict_mode_rejects_a_broken_overlay(tmp_path):
    bad = tmp_path / "bad.vspec"
    bad.write_text((VSS / "mufric.vspec").read_text().replace("unit: percent", "unit: furlong", 1))
    r = subprocess.run([_vspec(), "export", "json", "--vspec", str(VSS / "base.vspec"), "-l", str(bad),
                        "-u", str(VSS / "units.yaml"), "-q", str(VSS / "quantities.yaml"), "--strict",
                        "-o", str(tmp_path / "x.json")], capture_output=True, text=True)
    assert r.returncode != 0


def _vss_records(trace, tmp_path, *extra):
    out_log, jl = tmp_path / f"{trace.name}.out.log", tmp_path / f"{trace.name}.jsonl"
    assert main(["replay", str(trace), "--offline", *extra, "-o", str(out_log)]) == 0
    assert main(["decode", str(out_log), "--outputs", "--vss", "-o", str(jl)]) == 0
    return [json.loads(line) for line in jl.read_text().splitlines()]


def test_decode_outputs_as_vss_json_lines(leaves, tmp_path):
    records = _vss_records(ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz", tmp_path)  # VALID, braking
    assert len(records) > 10000  # one per friction frame (wheel and road)
    ford = ROOT / "fixtures" / "real" / "ford_fusion_2017" / "acc_on_going_at_50km_per_hour.candump.gz"
    records += _vss_records(ford, tmp_path, "--profile", "ford_fusion_2017", "--vehicle", "ford_fusion_2017")
    statuses = {"VALID": 0, "NOT_OBSERVABLE": 0, "DEGRADED": 0, "INVALID": 0}
    for rec in records:
        vals = rec["values"]
        assert set(vals) <= set(leaves)
        for path, v in vals.items():
            node = leaves[path]
            if node["datatype"] == "float":
                assert 0.0 <= v <= 100.0
            else:
                assert v in node["allowed"]
        for prefix in {p.rsplit(".", 1)[0] for p in vals}:
            st = vals[f"{prefix}.Status"]
            statuses[st] += 1
            has = {p.rsplit(".", 1)[1] for p in vals if p.rsplit(".", 1)[0] == prefix}
            if st not in ("VALID", "DEGRADED"):
                assert "MostProbable" not in has, (rec["t"], prefix, st)
            else:
                assert "MostProbable" in has
            if st == "INVALID":
                assert has == {"Status"}, (rec["t"], prefix)  # no number that could read as grip
    # estimated (split friction), bounds only (cruising), nothing (the Ford log's start and 0.7 s capture gap)
    assert statuses["VALID"] > 1000 and statuses["NOT_OBSERVABLE"] > 1000 and statuses["INVALID"] > 10, statuses


def test_vss_needs_outputs(capsys):
    assert main(["decode", str(ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz"), "--vss"]) == 2
    assert "--outputs" in capsys.readouterr().err
