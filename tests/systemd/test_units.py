"""The systemd unit: `systemd-analyze verify` and the security exposure quoted in docs/runtime.md."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
UNIT = ROOT / "systemd" / "mufric-ecu.service"


def unit_against_installed_script(tmp_path):
    """The unit with ExecStart/ExecStartPre pointing at the console script this install provides
    (verify checks that the executable exists)."""
    beside = Path(sys.executable).parent / "mufric-ecu"  # the running (virtual) environment's own script first
    exe = str(beside) if beside.is_file() else shutil.which("mufric-ecu")
    assert exe, "the mufric-ecu console script is not installed"
    p = tmp_path / "mufric-ecu.service"
    p.write_text(UNIT.read_text().replace("/usr/local/bin/mufric-ecu", exe))
    return p


def test_systemd_analyze_verify(tmp_path):
    if shutil.which("systemd-analyze") is None:
        pytest.fail("systemd-analyze not installed (Debian package systemd)")
    r = subprocess.run(["systemd-analyze", "verify", str(unit_against_installed_script(tmp_path))],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr.strip() == "", r.stderr


def test_security_exposure_matches_readme(tmp_path):
    r = subprocess.run(["systemd-analyze", "security", "--offline=yes", str(unit_against_installed_script(tmp_path))],
                       capture_output=True, text=True)
    m = re.search(r"Overall exposure level for mufric-ecu.service: ([0-9.]+)", r.stdout)
    assert m, r.stdout[-500:] + r.stderr
    exposure = float(m.group(1))
    assert exposure <= 3.0
    readme = (ROOT / "docs" / "runtime.md").read_text()
    assert f"exposure {exposure}" in readme, f"docs/runtime.md must quote the measured exposure {exposure}"


def test_unit_keeps_what_the_jit_and_sched_fifo_need():
    text = UNIT.read_text()
    settings = {ln.split("=", 1)[0] for ln in text.splitlines() if "=" in ln and not ln.startswith("#")}
    assert "MemoryDenyWriteExecute" not in settings and "RestrictRealtime" not in settings
    assert "PrivateNetwork" not in settings
    assert "Type=notify" in text and "WatchdogSec=" in text and "CacheDirectory=mufric-ecu/" in text
