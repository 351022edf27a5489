"""``mufric-ecu demo --part 1``: the bundled drive through the live service, judged from what it prints
(plain mode: stdout is a pipe here), against issue 23's story."""

import re
import subprocess
import sys

import pytest

ATTEMPTS = 3  # live runs tried before a host that overloads every one is declared too slow for the catch times
# deadline misses per cycle under which the live timing is the trace's: a quiet run of this machine misses 470 of
# 17413 (0.027; the player thread and the loop share one interpreter), the failed CI rehearsal 2167
MISS_SHARE_MAX = 0.06


def _demo(out_dir):
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.cli.main", "demo", "--part", "1", "--no-plot",
                        "--out", str(out_dir)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    m = re.search(r"^loop: (\d+) cycles at \d+ Hz, .* (\d+) deadline misses", r.stdout, re.M)
    assert m, r.stdout
    return r.stdout, int(m.group(2)) / max(int(m.group(1)), 1)


def test_demo_part1_tells_the_story_against_the_truth(tmp_path):
    """Everything the timing cannot change is judged on every run; the drops' catch times only on a run whose
    loop kept its schedule (a CI rehearsal beside other work missed 2167 deadlines and caught 0.90 -> 0.50
    late): such a run is repeated, and after ATTEMPTS of them the catch times are skipped, saying so."""
    shares = []
    for attempt in range(ATTEMPTS):
        out, miss_share = _demo(tmp_path / str(attempt))
        _judge_untimed(out, tmp_path / str(attempt))
        shares.append(miss_share)
        if miss_share <= MISS_SHARE_MAX:
            _judge_drops(out)
            return
    pytest.skip(f"this host cannot keep the demo's schedule: deadline misses per cycle {shares} in {ATTEMPTS} runs")


def _judge_untimed(out, out_dir):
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
    m = re.search(r"cruise: NOT_OBSERVABLE (\d+) % of ([\d.]+) s", out)
    assert m and float(m.group(2)) >= 1.0 and int(m.group(1)) >= 95, out
    assert (out_dir / "summary.json").is_file() and not list(out_dir.glob("*.png"))


def _judge_drops(out):
    drops = re.findall(r"friction drop ([\d.]+) -> ([\d.]+) at [\d.]+ s: caught in ([\d.]+) s", out)
    assert {(a, b) for a, b, _ in drops} == {("0.90", "0.50"), ("0.50", "0.15")}, out
    # the live run's catch time moves with the machine (the player thread and the loop share it): 0.07 s on a
    # quiet run today (0.27-0.31 s when this bound was set); the offline fixtures'
    # step settling is judged exactly by eval's targets. 0.4 s: what it was held to before
    for a, b, c in drops:
        assert float(c) <= 0.4, f"drop {a} -> {b} caught only after {c} s"
