"""``mufric-ecu demo --part 1``: the bundled drive through the live service, judged from what it prints
(plain mode: stdout is a pipe here), against issue 23's story."""

import re
import subprocess
import sys


def test_demo_part1_tells_the_story_against_the_truth(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.cli.main", "demo", "--part", "1", "--no-plot",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert re.search(r"^t +\d+\.\d s  road truth", out, re.M), "no live lines in plain mode"
    patches = dict(re.findall(r"^  (\w+) patch \(friction [\d.]+\): VALID ([\d.]+) wheel-seconds", out, re.M))
    assert set(patches) == {"dry", "wet", "icy"}, out
    for name, s in patches.items():
        assert float(s) >= 0.2, f"{name} patch: VALID only {s} wheel-seconds"
    n_valid = int(re.search(r"of (\d+) VALID wheel outputs", out).group(1))
    cov = float(re.search(r"coverage: truth inside the bounds on ([\d.]+) %", out).group(1))
    assert n_valid > 1000 and cov >= 95.0
    assert re.search(r"error of the VALID estimates: median 0\.\d+, 95th percentile \d\.\d+", out), out
    assert re.search(r"^  false high: 0 ", out, re.M), out
    drops = re.findall(r"friction drop ([\d.]+) -> ([\d.]+) at [\d.]+ s: caught in ([\d.]+) s", out)
    assert {(a, b) for a, b, _ in drops} == {("0.90", "0.50"), ("0.50", "0.15")}, out
    # the live run's catch time moves with the machine (the player thread and the loop share it): 0.27-0.29 s
    # on a quiet machine, 0.31 s in a CI rehearsal beside other work; the offline fixtures' step settling is
    # judged exactly by eval's targets. 0.4 s: a third over the largest seen
    for a, b, c in drops:
        assert float(c) <= 0.4, f"drop {a} -> {b} caught only after {c} s"
    m = re.search(r"cruise: NOT_OBSERVABLE (\d+) % of ([\d.]+) s", out)
    assert m and float(m.group(2)) >= 1.0 and int(m.group(1)) >= 95, out
    assert (tmp_path / "summary.json").is_file() and not list(tmp_path.glob("*.png"))
