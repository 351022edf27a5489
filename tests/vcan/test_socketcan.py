"""The daemon on real SocketCAN (vcan0): notify protocol, kernel filters, every cycle's frames with valid
E2E, agreement with the offline replay, error frames, interface down/up, latency on replayed traces.

One daemon serves the functional tests (the guest pays ~50 s per numba process). Judged by the daemon's
own counters and by what a recorder captured, not by wall-clock: the guest is 20-50x slower than a car's
gateway, so the daemon runs at 100 Hz there.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import CandumpWriter, read_candump
from mufric_ecu.canio.frames import frame_fields
from mufric_ecu.vm import harness

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.vcan

RATE = 100 if harness.in_guest() else 1000
# the guest's daemon runs at 100 Hz: the traces played at a tenth of their speed give it the cycles per
# trace second of a 1 kHz gateway, and the guest's Python player 400 frames/s instead of 4000 (at full speed
# it fell 1.0-3.5 s behind a 3 s slice in every CI run: the comparison below was then skipped; the latency
# tests' attached daemon answered 83 of 2443 trigger frames at full speed in a passing run, and a count of
# 17 failed their n > 20 check in a CI run)
SPEED = RATE / 1000
CHANNEL = "vcan0"
FIXTURE = ROOT / "fixtures" / "sim" / "sixdof_40kmh_braking.log.gz"
FORD = ROOT / "fixtures" / "real" / "ford_fusion_2017" / "acc_on_going_at_50km_per_hour.candump.gz"
PROFILE_IDS = (0x100, 0x101)
FOREIGN_IDS = (0x123, 0x7E0)


def _slice(src, dst, t_from, t_to, foreign=False, errors=0):
    """Frames of ``src`` in [t_from, t_to) s, optionally with foreign-ID and error frames interleaved."""
    tr = read_candump(src)
    t0 = int(tr.frames.t_ns[0])
    n_err = 0
    with CandumpWriter(dst, CHANNEL) as w:
        for i in range(tr.n):
            t = int(tr.frames.t_ns[i])
            if not (t_from <= (t - t0) / 1e9 < t_to):
                continue
            w.write_row(t, tr.frames.rows[i])
            if foreign and i % 2 == 0:
                fid = FOREIGN_IDS[(i // 2) % 2]
                w.write(t + 20_000, fid, bytes(8))
                w.write(t + 30_000, fid, bytes(32), fd=True, brs=True)
            if n_err < errors and i % 97 == 0:
                w.write(t + 40_000, 0x004, bytes(8), error=True)  # CAN_ERR_CRTL: controller problems
                n_err += 1
    return read_candump(dst), n_err


def profile_at_speed(name: str, directory: Path) -> str:
    """The shipped profile with every declared rate times SPEED: the rates the player sends at (a profile
    that declared 1 kHz for inputs played at 100 Hz would rightly refuse them as another rate's)."""
    import re

    from mufric_ecu.resources import data_dir

    text = (data_dir("profiles") / f"{name}.yaml").read_text()
    path = directory / f"{name}_x{SPEED:g}.yaml"
    path.write_text(re.sub(r"rate_hz: (\d+)", lambda m: f"rate_hz: {int(m.group(1)) * SPEED:g}", text))
    return str(path)


class Daemon:
    """``mufric-ecu run`` on vcan0 with a test-provided NOTIFY_SOCKET read continuously."""

    def __init__(self, workdir: Path):
        self.dir = Path(tempfile.mkdtemp(prefix="mufric-vcan-"))
        self.notify_path = str(self.dir / "notify.sock")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.notify_path)
        self.sock.settimeout(0.2)
        self.messages = []
        self._stop = False
        threading.Thread(target=self._read, daemon=True).start()
        self.stats = workdir / "stats.json"
        self.summary = workdir / "summary.json"
        cfg = workdir / "service.yaml"
        self.profile = profile_at_speed("native", workdir)
        cfg.write_text(f"bus: socketcan:{CHANNEL}\nprofile: {self.profile}\nvehicle: bmw_320i\ncycle_hz: {RATE}\n"
                       f"input_sync: true\nstats_path: {self.stats}\n")
        env = dict(os.environ, NOTIFY_SOCKET=self.notify_path, WATCHDOG_USEC="5000000")
        self.log = open(workdir / "daemon.log", "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "mufric_ecu.cli.main", "run", "--config", str(cfg),
                                      "--summary", str(self.summary)], env=env, stderr=self.log)

    def _read(self):
        while not self._stop:
            try:
                self.messages.append(self.sock.recv(4096).decode())
            except (TimeoutError, OSError):
                continue

    def wait_ready(self, timeout_s=400):
        t0 = time.monotonic()
        while not any("READY=1" in m for m in self.messages):
            assert self.proc.poll() is None, "daemon exited before READY=1"
            assert time.monotonic() - t0 < timeout_s, "no READY=1"
            time.sleep(0.2)

    def snapshot(self, timeout_s=60) -> dict:
        """SIGUSR1 -> the stats file's summary (counters, link counters)."""
        self.stats.unlink(missing_ok=True)
        self.proc.send_signal(signal.SIGUSR1)
        t0 = time.monotonic()
        while not self.stats.is_file():
            assert time.monotonic() - t0 < timeout_s, "SIGUSR1 wrote no stats"
            time.sleep(0.1)
        time.sleep(0.2)
        return json.loads(self.stats.read_text())["summary"]

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(120)
        self._stop = True
        self.log.close()


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(tmp_path_factory.mktemp("daemon"))
    d.wait_ready()
    yield d
    d.stop()


class Recorder:
    def __init__(self, path):
        self.path = path
        ready = Path(str(path) + ".ready")
        self.proc = subprocess.Popen([sys.executable, "-m", "mufric_ecu.canio.recorder", CHANNEL, str(path),
                                      "--ready", str(ready)])
        t0 = time.monotonic()
        while not ready.exists():
            assert self.proc.poll() is None and time.monotonic() - t0 < 60, "recorder did not start"
            time.sleep(0.05)

    def stop(self):
        time.sleep(0.5)
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(60)
        return read_candump(self.path)


def _ids(trace):
    return np.array([frame_fields(trace.frames.rows[i])[0] for i in range(trace.n)])


def test_ready_status_and_watchdog(daemon):
    time.sleep(6.0)  # WATCHDOG_USEC = 5 s: the daemon pings every 2.5 s while healthy
    text = "\n".join(daemon.messages)
    assert "READY=1" in text and "STATUS=" in text
    assert daemon.proc.poll() is None


OVERLOAD_SHARE = 0.25  # share of the daemon's cycles missing or past their period: the guest cannot keep its rate


def _output_rate_hz(recd, rid) -> float:
    """Friction frames per second the recorder saw while the inputs came (input-synchronised: one cycle per
    input sample, RATE when the daemon keeps up; a starved daemon runs fewer, longer cycles that its overrun
    counter does not see, because each starts at once on the queued input). ``rid``: ``_ids(recd)``."""
    t = recd.frames.t_ns[: recd.n]
    t_in = t[np.isin(rid, PROFILE_IDS)]
    if t_in.size < 2:
        return 0.0
    t_mu = t[rid == 0x180]
    n = int(((t_mu >= t_in[0]) & (t_mu <= t_in[-1])).sum())
    return n / ((t_in[-1] - t_in[0]) / 1e9)


def _skip_if_overloaded(before, after, played, recd, rid, what):
    """The TCG guest on a host several times slower than usual cannot keep the daemon's rate: its cycles then
    run late and see inputs past their timeout, which the offline cycle over the same inputs does not, so the
    comparison would measure the host, not the product. Called after the checks that do not depend on timing.
    A late player is no reason: the comparison replays the inputs the recorder captured. With
    MUFRIC_REQUIRE_VCAN=1 (CI) an overloaded daemon fails with its figures instead of skipping.
    The figures are always written to the guest log."""
    cycles = max(after["cycles"] - before["cycles"], 1)
    over = (after["overruns"] - before["overruns"]) / cycles
    late_s = played.get("late_max_us", 0.0) / 1e6
    rate = _output_rate_hz(recd, rid)
    sys.stderr.write(f"{what}: {cycles} cycles, {over:.0%} past their period, output {rate:.0f} Hz while the "
                     f"inputs came (rate {RATE} Hz), player at most {late_s * 1e3:.0f} ms late\n")
    if over > OVERLOAD_SHARE or rate < (1 - OVERLOAD_SHARE) * RATE:
        text = (f"the guest cannot keep real time ({what}: {over:.0%} of {cycles} cycles past their period, "
                f"output {rate:.0f} Hz of {RATE}, player {late_s * 1e3:.0f} ms late; limit {OVERLOAD_SHARE:.0%})")
        if os.environ.get("MUFRIC_REQUIRE_VCAN") == "1":
            pytest.fail(text)
        pytest.skip(text)


def test_replay_on_vcan_kernel_filters_e2e_and_offline_agreement(daemon, tmp_path):
    from mufric_ecu.canio.player import play
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline.decode import decode_outputs
    from mufric_ecu.runtime.cycle import Cycle
    from mufric_ecu.runtime.offline import replay_offline

    trace, n_err = _slice(FIXTURE, tmp_path / "in.log", 8.5, 11.5, foreign=True, errors=5)
    ids = _ids(trace)
    n_profile = int(np.isin(ids, PROFILE_IDS).sum())
    n_foreign = int(np.isin(ids, FOREIGN_IDS).sum())
    before = daemon.snapshot()
    rec = Recorder(tmp_path / "rec.log")
    played = play(trace, f"socketcan:{CHANNEL}", speed=SPEED)
    recd = rec.stop()
    after = daemon.snapshot()
    assert played["sent"] == trace.n and played["dropped"] == 0
    rid = _ids(recd)
    # kernel filters in effect: the raw-socket drain saw the profile's frames (and error frames), never the
    # foreign IDs it filters (python-can would silently filter in Python had the kernel filters failed)
    drained = after["link"]["rx_frames"] - before["link"]["rx_frames"]
    # a guest starved by a busy host lets the socket's queue overflow: the kernel drops frames, and the link
    # reports them (SO_RXQ_OVFL); none may go missing uncounted
    kdrop = after["link"]["rx_kernel_dropped"] - before["link"]["rx_kernel_dropped"]
    sys.stderr.write(f"{drained} profile frames drained, {kdrop} dropped by the kernel, {n_profile} sent\n")
    assert n_foreign > 1000
    assert n_profile <= drained + kdrop <= n_profile + n_err
    # every cycle that ran produced its friction frames (two per cycle, plus a health frame every
    # RATE/10 cycles), and every one reached the bus: the alive counter (byte 2, E2E profile 5) of the
    # recorded friction frames never skips
    cycles = after["cycles"] - before["cycles"]
    sent = after["frames_out"] - before["frames_out"]
    assert sent >= 2 * cycles and sent <= 2 * cycles + cycles // (RATE // 10) + 2, (sent, cycles)
    assert after["link"]["tx_full"] == before["link"]["tx_full"]
    mu_rows = recd.frames.rows[: recd.n][rid == 0x180]
    # the TCG guest's throughput varies with the host's load (in this window one CI run recorded 47 friction
    # frames, a quiet host 302): enough rows for the braking comparison below is what matters, every one counted
    sys.stderr.write(f"{mu_rows.shape[0]} friction frames recorded, {cycles} cycles between the snapshots\n")
    assert mu_rows.shape[0] > 30, (mu_rows.shape[0], cycles)
    steps = np.diff(mu_rows[:, 8 + 2].astype(np.int64)) % 256
    assert np.all(steps == 1), np.unique(steps)
    outs = decode_outputs(recd)
    from mufric_ecu.dbc import codec

    assert int(outs.cstate[:-1, codec.MS_CRC_ERR].sum()) == 0 and int(outs.cstate[:-1, codec.MS_CNT_ERR].sum()) == 0
    assert len(outs.t_ns) == int(np.isin(rid, (0x180, 0x181, 0x1F0)).sum())
    _skip_if_overloaded(before, after, played, recd, rid, "replay")
    # the same inputs, as the daemon received them, through the offline cycle at the same rate
    inputs = tmp_path / "daemon_inputs.log"
    with CandumpWriter(inputs, CHANNEL) as w:
        for i in np.flatnonzero(np.isin(rid, PROFILE_IDS)):
            w.write_row(int(recd.frames.t_ns[i]), recd.frames.rows[i])
    v = load_vehicle()
    off = tmp_path / "offline.log"
    replay_offline(read_candump(inputs), Cycle(load_profile(daemon.profile, v), v, RATE), off)
    live = outs.values[outs.ids == 0x180]
    t_live = outs.t_ns[outs.ids == 0x180]
    offd = decode_outputs(read_candump(off))
    offl, t_off = offd.values[offd.ids == 0x180], offd.t_ns[offd.ids == 0x180]
    col = outs.columns.index("MuUtilX_FL")
    live_b, off_b = live[:, col], offl[:, col]
    # braking (from ~9.5 s of the run): the utilised friction the two see agrees
    lb, ob = live_b[np.isfinite(live_b) & (live_b < -0.2)], off_b[np.isfinite(off_b) & (off_b < -0.2)]
    sys.stderr.write(f"braking utilisation FL median: live {np.median(lb):.3f} ({lb.size} frames), offline "
                     f"{np.median(ob):.3f} ({ob.size})\n")
    assert lb.size > 10 and ob.size > 10
    # compared at the same instants: each live frame against the offline frame of the nearest cycle (both on
    # the recorder's clock). The slow guest sends fewer frames, unevenly over the stop (29 of a rehearsal's
    # braking frames against 46 offline: the two medians differed by 0.07, the paired difference is the test)
    j = np.clip(np.searchsorted(t_off, t_live), 1, t_off.size - 1)
    j = np.where(np.abs(t_off[j - 1] - t_live) < np.abs(t_off[j] - t_live), j - 1, j)
    near = np.abs(t_off[j] - t_live) < 2 * 1_000_000_000 // RATE
    pair = near & np.isfinite(live_b) & np.isfinite(off_b[j]) & (live_b < -0.2)
    d = live_b[pair] - off_b[j][pair]
    sys.stderr.write(f"paired live - offline: median {np.median(d):+.3f} over {d.size} frames\n")
    assert d.size > 10
    assert abs(np.median(d)) <= 0.08
    assert daemon.proc.poll() is None  # error frames did not hurt


def test_interface_down_and_up_survived_and_reported(daemon, tmp_path):
    from mufric_ecu.canio.player import play

    before = daemon.snapshot()
    subprocess.run(["ip", "link", "set", CHANNEL, "down"], check=True)
    time.sleep(3.0)
    subprocess.run(["ip", "link", "set", CHANNEL, "up"], check=True)
    time.sleep(2.0)
    trace, _ = _slice(FIXTURE, tmp_path / "in.log", 1.0, 1.5)
    rec = Recorder(tmp_path / "rec.log")
    played = play(trace, f"socketcan:{CHANNEL}", speed=SPEED)
    recd = rec.stop()
    after = daemon.snapshot()
    assert daemon.proc.poll() is None
    lk_b, lk_a = before["link"], after["link"]
    assert (lk_a["rx_errors"] + lk_a["tx_errors"]) > (lk_b["rx_errors"] + lk_b["tx_errors"])
    # output resumed after the interface came back: friction frames with intact E2E on the bus. How many
    # depends on the guest's speed (a CI run recorded 17 in a second, a quiet host 200): reported, not judged
    from mufric_ecu.dbc import codec
    from mufric_ecu.offline.decode import decode_outputs

    rid = _ids(recd)
    rate = _output_rate_hz(recd, rid)
    n_mu = int((rid == 0x180).sum())
    sys.stderr.write(f"after the interface came back: {n_mu} friction frames recorded, output {rate:.0f} Hz while "
                     f"the inputs came (rate {RATE} Hz), player at most {played['late_max_us'] / 1e3:.0f} ms late\n")
    assert n_mu >= 5
    outs = decode_outputs(recd)
    assert int(outs.cstate[:-1, codec.MS_CRC_ERR].sum()) == 0
    assert int((outs.ids == 0x180).sum()) == n_mu  # every one decoded


def _fmt(x):
    return "none" if x is None else f"{x:.2f}"


# The latency budget, as ratios to the floor measured in the same run (absolute figures in an emulated guest say
# nothing about a gateway). Measured in the guest (CI-class 2-core host, TCG), three runs: the fixture slice
# (~2900 answers) p50 1.92x / 2.18x / 3.58x, p99 1.45x / 0.79x / 1.24x; the Ford slice (113 answers: its p99
# is the second largest) p50 1.68x / 2.50x / 1.33x, p99 1.72x / 4.14x / 0.96x. The floor's own median moved
# between 1.0 and 2.8 ms across the runs, which moves the ratios. The budget: p50 within 6x and p99 within 8x
# (about 1.7 and 1.9 times the largest seen); a daemon that stopped answering on its input (a timer-only step,
# lost frames) answers a 10 ms period late or more at the guest's 100 Hz.
MAX_RATIO_P50 = 6.0
MAX_RATIO_P99 = 8.0


def _latency(trace, name, profile, vehicle, tmp_path, trigger, attach=False):
    out = Path(os.environ.get("MUFRIC_VM_OUT") or ROOT / "build" / "vcan")  # the host reads the figures there
    out.mkdir(parents=True, exist_ok=True)
    js = out / f"latency-{name}.json"
    cmd = [sys.executable, "-m", "mufric_ecu.cli.main", "latency", str(trace), "--bus", f"socketcan:{CHANNEL}",
           "--profile", profile, "--vehicle", vehicle, "--rate", str(RATE), "--trigger", hex(trigger),
           "--speed", str(SPEED), "--json", str(js), "--workdir", str(tmp_path / "work"),
           "--max-ratio-p50", str(MAX_RATIO_P50), "--max-ratio-p99", str(MAX_RATIO_P99)]
    cmd += ["--attach"] if attach else []
    # two phases of the slice at a tenth of its speed plus a daemon start-up: the Ford test took 289-489 s in
    # the guest this session
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert js.is_file(), r.stderr[-3000:]
    rep = json.loads(js.read_text())
    lat, fl = rep["latency_us"], rep["floor_us"]
    sys.stderr.write(f"latency {name} at speed {SPEED:g}: {rep['answered']} of {rep['triggers']} trigger frames "
                     f"answered, p50 {lat['p50']} us, floor p50 {fl['p50']} us ({rep['floor_answered']} answered), "
                     f"ratio p50 {_fmt(rep['ratio']['p50'])}, p99 {_fmt(rep['ratio']['p99'])}; player at most "
                     f"{rep['played']['late_max_us'] / 1e3:.0f} ms late\n")
    assert rep["budget"]["violations"] == [], rep["budget"]
    assert r.returncode == 0, r.stderr[-3000:]
    assert lat["n"] > 20 and fl["n"] > 20
    assert rep["ratio"]["p50"] > 0
    return rep


def test_latency_on_a_verification_fixture(daemon, tmp_path):
    # attached to the shared daemon (native profile, input-synchronised): one numba process fewer in the guest
    trace, _ = _slice(FIXTURE, tmp_path / "fixture3s.log", 8.5, 11.5)
    rep = _latency(tmp_path / "fixture3s.log", "sixdof_40kmh_braking", daemon.profile, "bmw_320i", tmp_path, 0x100,
                   attach=True)
    assert rep["played"]["dropped"] == 0
    assert daemon.proc.poll() is None


def test_latency_on_a_real_ford_log_with_classic_frames(tmp_path):
    trace, _ = _slice(FORD, tmp_path / "ford.log", 5.0, 12.0)
    assert not any(frame_fields(trace.frames.rows[i])[2] for i in range(trace.n))  # classic CAN only
    _latency(tmp_path / "ford.log", "ford_fusion_2017_50kmh", profile_at_speed("ford_fusion_2017", tmp_path),
             "ford_fusion_2017", tmp_path,
             0x91)
