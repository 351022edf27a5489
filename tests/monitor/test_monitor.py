"""`mufric-ecu monitor` as a person uses it: started in tmux with a recorded trace playing into it, its screen
captured and read; and its model fed frames directly."""

import gzip
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import frame_fields
from mufric_ecu.cli.main import main
from mufric_ecu.constants import FAULT_INPUT_MISSING, FAULT_OPTIONAL_MISSING, ID_IN
from mufric_ecu.monitor.model import MonitorModel, fault_words

ROOT = Path(__file__).resolve().parents[2]
DRIVE = ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz"  # VALID from ~1.1 s (braking on split friction)
OUTAGE_S = 3.5  # the injected fault: the IMU message stops here


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """The service's output frames for the drive with its IMU message cut at OUTAGE_S, and two friction
    frames with a corrupted payload (their E2E CRC fails)."""
    d = tmp_path_factory.mktemp("monitor")
    lines = gzip.decompress(DRIVE.read_bytes()).decode("ascii").splitlines()
    t0 = float(lines[0][1:].split(")")[0])
    keep = [ln for ln in lines if not (float(ln[1:].split(")")[0]) - t0 > OUTAGE_S and f" {ID_IN:03X}#" in ln)]
    cut = d / "cut.log"
    cut.write_text("\n".join(keep) + "\n")
    out = d / "out.log"
    assert main(["replay", str(cut), "--offline", "-o", str(out)]) == 0
    text = out.read_text().splitlines()
    bad = 0
    for i, ln in enumerate(text):
        if " 180##" in ln and bad < 2 and i > len(text) // 3:
            text[i] = ln[:-2] + ("00" if ln[-2:] != "00" else "11")  # last payload byte: the CRC no longer holds
            bad += 1
    out.write_text("\n".join(text) + "\n")
    return out


def test_model_shows_statuses_faults_and_counts_e2e_errors(outputs):
    m = MonitorModel()
    tr = read_candump(outputs)
    t_valid = None
    for i in range(tr.n):
        ident, data, fd, _, ext, _, _ = frame_fields(tr.frames.rows[i])
        m.add(int(tr.frames.t_ns[i]), ident, data, fd, ext)
        if i % 500 == 0:
            s = m.snapshot(int(tr.frames.t_ns[i]))
            if t_valid is None and "VALID" in [w.status for w in s.wheels.values()]:
                t_valid = i
    s = m.snapshot(int(tr.frames.t_ns[tr.n - 1]))
    assert t_valid is not None  # the braking's VALID wheels were shown
    assert all(s.wheels[w].status == "INVALID" for w in ("FL", "FR", "RL", "RR"))  # after the IMU stopped
    assert "input missing" in s.faults
    assert s.crc_errors == 2 and s.counter_errors >= 0
    assert s.health["ServiceStateName"] == "RUNNING"


def test_fault_words():
    assert fault_words(FAULT_INPUT_MISSING | FAULT_OPTIONAL_MISSING) == ["input missing", "optional input missing"]
    assert fault_words(1 << 20) == ["bit 20"]
    assert fault_words(0) == []


def _tmux(*args):
    return subprocess.run(["tmux", *args], capture_output=True, text=True)


def _screen_until(session, want, timeout_s):
    t0 = time.monotonic()
    text = ""
    while time.monotonic() - t0 < timeout_s:
        text = _tmux("capture-pane", "-p", "-t", session).stdout
        if all(w in text for w in want):
            return text
        time.sleep(0.2)
    raise AssertionError(f"not on the screen after {timeout_s} s: {want}\n{text}")


def test_monitor_in_tmux_shows_the_drive_and_the_injected_fault_in_words(outputs):
    assert shutil.which("tmux"), "tmux is installed by scripts/test-all"
    session = f"mufric-monitor-{int(time.time() * 1000) % 100000}"
    cmd = f"{sys.executable} -m mufric_ecu.cli.main monitor --trace {outputs} --refresh-hz 5"
    r = _tmux("new-session", "-d", "-s", session, "-x", "160", "-y", "40", cmd)
    assert r.returncode == 0, r.stderr
    try:
        # while the car brakes on split friction: VALID wheels with their gauges, the health panel
        during = _screen_until(session, ["VALID", "health", "active faults: none", "MUFRIC_MU_WHEEL"], 90)
        assert "█" in during and "|" in during
        # after the IMU message stopped: every wheel INVALID, the fault in words, the corrupted frames counted
        after = _screen_until(session, ["INVALID", "input missing", "CRC 2"], 30)
        for w in ("FL", "FR", "RL", "RR"):
            row = [ln for ln in after.splitlines() if ln.strip("│ ").startswith(w)]
            assert row and "INVALID" in row[0], (w, after)
    finally:
        _tmux("kill-session", "-t", session)
