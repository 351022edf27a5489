"""``mufric-ecu check --trace``: a recorded log held against a profile, the first command on a new car."""

import gzip
import re
from pathlib import Path

import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.cli.main import main
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.offline.trace_check import check_trace, timestamp_resolution_ns

ROOT = Path(__file__).resolve().parents[2]
FORD_50 = ROOT / "fixtures" / "real" / "ford_fusion_2017" / "acc_on_going_at_50km_per_hour.candump.gz"


def _round_to_10ms(src, dst):
    """The log as a logger with two decimals writes it."""
    out = []
    for line in gzip.decompress(src.read_bytes()).decode("ascii").splitlines():
        m = re.match(r"\((\d+)\.(\d{6})\)(.*)", line)
        out.append(f"({m.group(1)}.{m.group(2)[:2]}0000){m.group(3)}" if m else line)
    dst.write_text("\n".join(out) + "\n")
    return dst


def _row(out, name):
    (line,) = [ln for ln in out.splitlines() if ln.startswith(name)]
    return line.split()


def test_check_trace_on_a_ford_log(capsys):
    assert main(["check", "--profile", "ford_fusion_2017", "--vehicle", "ford_fusion_2017", "--trace",
                 str(FORD_50)]) == 0
    out = capsys.readouterr().out
    assert "timestamp resolution 1 us" in out and "every message matches the profile" in out
    yaw = _row(out, "Yaw_Data_FD1")  # name, id, declared, measured, mean, frames, counter(2), checksum(2), gap, match
    assert yaw[1] == "0x091" and yaw[2] == "100" and abs(float(yaw[3]) - 100.0) < 1.0
    assert yaw[6:8] == ["1", "err"]  # the capture's one gap: the alive counter jumps by 73 once
    assert yaw[8:10] == ["0", "err"]  # Ford's sum checksum holds on every frame
    assert 0.6 < float(yaw[10]) < 0.8 and yaw[11] == "yes"  # that gap: 0.7 s
    wheels = _row(out, "WheelSpeed")
    assert wheels[6] == "none" and wheels[7] == "none" and wheels[-1] == "yes"  # 0x217 has neither
    steer = _row(out, "Steering_Wheel_Data_CG1")
    assert steer[2] == "50" and abs(float(steer[3]) - 50.0) < 1.0


def test_check_trace_sees_a_coarse_timestamp_resolution_and_still_matches(tmp_path, capsys):
    log = _round_to_10ms(FORD_50, tmp_path / "coarse.candump")
    assert main(["check", "--profile", "ford_fusion_2017", "--vehicle", "ford_fusion_2017", "--trace", str(log)]) == 0
    out = capsys.readouterr().out
    assert "timestamp resolution 10 ms" in out and "every message matches the profile" in out


def test_check_trace_reports_a_declared_rate_the_log_does_not_have(capsys):
    """The Ford log read with the Ford profile's rates halved in a copy: the measured 100 Hz is twice that."""
    v = load_vehicle("ford_fusion_2017")
    p = load_profile("ford_fusion_2017", v)
    import dataclasses

    halved = dataclasses.replace(p, messages=tuple(dataclasses.replace(m, rate_hz=m.rate_hz / 2) for m in p.messages))
    checks, res_ns, duration = check_trace(read_candump(FORD_50), halved)
    assert res_ns == 1000 and 6.0 < duration < 6.2
    assert len(checks) == 4 and not any(c.matches for c in checks) and all(c.judged and not c.rate_ok for c in checks)
    checks, _, _ = check_trace(read_candump(FORD_50), p)
    assert all(c.matches and c.judged for c in checks)


def test_check_trace_shows_an_on_change_message_by_its_heartbeat(tmp_path, capsys):
    """The 1 kHz torques against a 100 Hz heartbeat (on change): they match, shown as '>=100'; declared
    periodic at 100 Hz they do not."""
    from mufric_ecu.resources import data_dir

    text = (data_dir("profiles") / "native.yaml").read_text()
    drive = str(ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz")
    for extra, declared, verdict, code in (("on_change: true", ">=100", "yes", 0), ("", "100", "NO: rate", 1)):
        prof = tmp_path / f"p{code}.yaml"
        prof.write_text(text.replace("MUFRIC_TORQUE: {rate_hz: 1000}", f"MUFRIC_TORQUE: {{rate_hz: 100, {extra}}}"))
        assert main(["check", "--profile", str(prof), "--trace", drive]) == code
        row = _row(capsys.readouterr().out, "MUFRIC_TORQUE")
        assert row[2] == declared and " ".join(row).endswith(verdict)


@pytest.mark.parametrize("t, res", [([1_000_000_000, 1_010_000_000], 10_000_000),
                                     ([1_000_000_000, 1_001_000_000], 1_000_000),
                                     ([1_000_000_000, 1_000_000_001], 1)])
def test_timestamp_resolution(t, res):
    import numpy as np

    assert timestamp_resolution_ns(np.array(t, np.int64)) == res
