"""The SocketCAN stage: tests marked ``vcan`` run on real SocketCAN.

Where the host kernel has CAN (a real gateway), or inside the guest, they run directly. Elsewhere the
first vcan test of the session boots the qemu guest (mufric_ecu/vm/harness.py) once, runs every
selected vcan test in it, and each test reports the guest's outcome (with the guest's failure text).
When neither host CAN nor qemu is available the tests are skipped with a message that says so, unless
``MUFRIC_REQUIRE_VCAN=1`` (set by ``.ci/run``): then the stage never skips, and "not available" fails.
"""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mufric_ecu.vm import harness

ROOT = Path(__file__).resolve().parents[2]
REQUIRE_ENV = "MUFRIC_REQUIRE_VCAN"
RESULTS_ENV = "MUFRIC_VM_RESULTS"
OUT_ENV = "MUFRIC_VM_OUT"
# the guest ran 743-1034 s here and 1731 s once on a loaded host (CI allows 90 min in all; the host tests
# took 8-10 min of it in the rehearsals)
VM_TIMEOUT_S = 3000
_vm = {}


def _mode():
    if harness.in_guest() or harness.host_has_can():
        return "direct", ""
    ok, why = harness.availability()
    return ("vm", "") if ok else ("unavailable", why)


def _populate_numba_cache(cache: Path, work: Path):
    """Fill a CPU-independent numba cache on the host for everything the guest's processes compile."""
    env = dict(os.environ, NUMBA_CPU_NAME="generic", NUMBA_CACHE_DIR=str(cache))
    fixture = ROOT / "fixtures" / "sim" / "split_mu_braking.log.gz"
    cmds = [[sys.executable, "-m", "mufric_ecu.cli.main", "warmup"],
            [sys.executable, "-m", "mufric_ecu.cli.main", "warmup", "--config", str(work / "ford.yaml")],
            [sys.executable, "-m", "mufric_ecu.cli.main", "replay", str(fixture), "--offline", "--rate", "100",
             "-o", str(work / "warm.log")],
            [sys.executable, "-m", "mufric_ecu.cli.main", "decode", str(work / "warm.log"), "--outputs", "-o",
             str(work / "warm.csv")]]
    (work / "ford.yaml").write_text("profile: ford_fusion_2017\nvehicle: ford_fusion_2017\ncycle_hz: 100\n")
    for c in cmds:
        subprocess.run(c, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # matplotlib's font cache, so that the guest does not rebuild it
    subprocess.run([sys.executable, "-c", "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot"],
                   env=dict(os.environ, MPLCONFIGDIR=str(work / "mpl")), check=False)


def _run_vm(session) -> dict:
    items = [i for i in session.items if i.get_closest_marker("vcan") is not None]
    out = ROOT / "build" / "vcan-vm"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    t0 = time.monotonic()
    cache = out / "numba-host"
    _populate_numba_cache(cache, out)
    prep_s = time.monotonic() - t0
    node_ids = " ".join(f"'{i.nodeid}'" for i in items)
    require = f" {REQUIRE_ENV}=1" if os.environ.get(REQUIRE_ENV) == "1" else ""
    job = (f"export {RESULTS_ENV}={out}/results.jsonl {OUT_ENV}={out}/artefacts MPLCONFIGDIR={out}/mpl{require}\n"
           f"mkdir -p {out}/artefacts\n"
           f"{sys.executable} -m pytest -p no:cacheprovider -q --no-header -rA --durations=0 {node_ids}\n")
    res = harness.run(job, out, timeout_s=VM_TIMEOUT_S, cwd=ROOT, numba_cache=cache)
    results = {}
    rfile = out / "results.jsonl"
    if rfile.is_file():
        for line in rfile.read_text().splitlines():
            r = json.loads(line)
            results.setdefault(r["nodeid"], []).append(r)
    summary = (f"VM stage: cache {prep_s:.0f} s, guest {res.wall_s:.0f} s, job exit {res.rc}; "
               f"guest log {out / 'guest.log'}")
    sys.stderr.write(f"\n{summary}\n")
    return {"results": results, "log": res.guest_log, "serial": res.serial_log, "summary": summary}


def _report(item, phases):
    from _pytest.reports import TestReport

    item.ihook.pytest_runtest_logstart(nodeid=item.nodeid, location=item.location)
    for ph in phases:
        longrepr = ph["longrepr"]
        if ph["outcome"] == "skipped" and isinstance(longrepr, list):
            longrepr = tuple(longrepr)
        rep = TestReport(item.nodeid, item.location, {k: 1 for k in item.keywords}, ph["outcome"], longrepr,
                         ph["when"], sections=[], duration=ph["duration"], user_properties=[])
        item.ihook.pytest_runtest_logreport(report=rep)
    item.ihook.pytest_runtest_logfinish(nodeid=item.nodeid, location=item.location)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    if item.get_closest_marker("vcan") is None:
        return None
    mode, why = _mode()
    if mode == "direct":
        return None
    if mode == "unavailable":
        text = f"SocketCAN stage not run: no CAN in this kernel and no VM: {why}"
        if os.environ.get(REQUIRE_ENV) == "1":
            _report(item, [{"outcome": "failed", "when": "setup", "duration": 0.0,
                            "longrepr": f"{text} ({REQUIRE_ENV}=1: the stage must run)"}])
        else:
            _report(item, [{"outcome": "skipped", "when": "setup", "duration": 0.0,
                            "longrepr": [str(item.fspath), 0, text]}])
        return True
    if not _vm:
        _vm.update(_run_vm(item.session))
    phases = list(_vm["results"].get(item.nodeid, []))
    if not any(ph["when"] == "call" or ph["outcome"] != "passed" for ph in phases):
        # never started, or started and never finished (the guest timed out or died inside it)
        tail = "\n".join(_vm["log"].splitlines()[-60:]) or _vm["serial"][-3000:]
        what = "no call result" if phases else "no result"
        phases.append({"outcome": "failed", "when": "call", "duration": 0.0,
                       "longrepr": f"{what} from the guest for {item.nodeid} ({_vm['summary']}); guest log "
                                   f"tail:\n{tail}"})
    _report(item, phases)
    return True


def pytest_runtest_logreport(report):
    """In the guest: every phase's outcome as a JSON line for the host."""
    path = os.environ.get(RESULTS_ENV)
    if not path or not harness.in_guest():
        return
    if isinstance(report.longrepr, tuple):
        longrepr = list(report.longrepr)
    else:
        longrepr = str(report.longrepr) if report.longrepr else None
    with open(path, "a") as fh:
        fh.write(json.dumps({"nodeid": report.nodeid, "when": report.when, "outcome": report.outcome,
                             "longrepr": longrepr, "duration": report.duration}) + "\n")
