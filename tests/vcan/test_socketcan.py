"""The daemon on real SocketCAN (vcan0): notify protocol, kernel filters, every cycle's frames with valid
E2E, agreement with the offline replay, error frames, interface down/up, latency on replayed traces.

One daemon serves the functional tests (the guest pays ~50 s per numba process). Judged by the daemon's
own counters and by what a recorder captured, not by wall-clock: the guest is 20-50x slower than a car's
gateway, so the daemon runs at 500 Hz there (RATE below), and can-utils play and record at real speed.
"""

import json
import os
import shutil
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
from mufric_ecu.constants import ID_IN
from mufric_ecu.vm import harness

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.vcan

# The guest's sustained rate, measured with canplayer playing the 1 kHz fixture slice decimated to each rate at
# real speed into a daemon at that rate (TCG on the 2-core host, one run each): 1000 Hz 1432 of 5372 cycles past
# their period; 500 Hz 0 of 2302 (29 deadline misses), 250 Hz 0 of 1298, 200 Hz 0 of 1046. So 500 Hz there; the
# native traces are re-encoded at the rate played and the profile declares it, so that the estimator steps on each
# IMU sample (step_on auto) and the sample clock and timeouts see a gateway's timing. Directly on real CAN: 1 kHz.
RATE = 500 if harness.in_guest() else 1000
# the Ford profile's cycle decodes a busier bus: at 500 Hz in the guest its compute p50 was 2.5 ms, past the 2 ms
# period (1134 of 1888 cycles overran); at 200 Hz it has twice that
FORD_RATE = 200 if harness.in_guest() else 1000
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


def native_at_rate(directory: Path) -> str:
    """The native profile with every message declared at RATE: the rate the re-encoded traces come at (a profile
    declaring 1 kHz for inputs played at 500 Hz would rightly refuse them as another rate's)."""
    import re

    from mufric_ecu.resources import data_dir

    text = (data_dir("profiles") / "native.yaml").read_text()
    path = directory / f"native_{RATE}hz.yaml"
    path.write_text(re.sub(r"rate_hz: \d+", f"rate_hz: {RATE}", text))
    return str(path)


def at_rate(src: Path, dst: Path, profile: str) -> Path:
    """``src`` (a native 1 kHz trace) with the samples of every 1000/RATE-th millisecond, re-encoded (counters
    and E2E CRCs consecutive again) with ``profile``; foreign and error frames are dropped. Kept on the time
    grid, not by each message's own count: a sample's IMU and torque frames stay together (counted per message,
    a slice that starts between the two pairs each IMU frame with the next millisecond's torques)."""
    import io

    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.offline.decode import decode_inputs, write_csv
    from mufric_ecu.offline.encode import encode_csv

    prof = load_profile(profile, load_vehicle())
    text = io.StringIO()
    write_csv(decode_inputs(read_candump(src), prof), text)
    lines = text.getvalue().splitlines()
    keep = [lines[0]]
    for ln in lines[1:]:
        sec, _, frac = ln.split(",", 1)[0].partition(".")
        ms = (int(sec) * 1_000_000 + int(frac.ljust(6, "0"))) // 1000
        if ms % (1000 // RATE) == 0:
            keep.append(ln)
    csv_path = dst.with_suffix(".csv")
    csv_path.write_text("\n".join(keep) + "\n")
    encode_csv(csv_path, prof, dst, channel=CHANNEL)
    return dst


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
        self.profile = native_at_rate(workdir)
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


def _ids(trace):
    return np.array([frame_fields(trace.frames.rows[i])[0] for i in range(trace.n)])


def test_ready_status_and_watchdog(daemon):
    time.sleep(6.0)  # WATCHDOG_USEC = 5 s: the daemon pings every 2.5 s while healthy
    text = "\n".join(daemon.messages)
    assert "READY=1" in text and "STATUS=" in text
    assert daemon.proc.poll() is None


# The guest's output rate is the host's, not the product's: a TCG guest on a busy host answers its inputs with
# fewer, longer cycles (the guest's 500 Hz daemon sent 375-487 friction frames a second in three runs, 211 in a
# CI run whose host was twice as slow). In sample mode each cycle steps every sample it drained, so its outputs
# still equal the offline cycle's after the same samples: the comparison below holds at any rate, and its window
# follows the daemon's own cycles (match_live_to_offline). A daemon that stopped answering sends nothing: after
# the interface came back (0.5 s of inputs) it must still answer some: 34 Hz of 500 with the host 4x slower
# than usual (two busy loops beside the VM on a 2-core host), 283-628 Hz in earlier runs.
MIN_ANSWERS_AFTER_REOPEN = 10
# Live frames compared at least: the 3 s slice gave 275 with the host 4x slower, 1106-1767 otherwise; fewer
# than this would leave the 1.5 % budget below one frame.
MIN_COMPARED = 100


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


def player_late_ms(trace, recd, rid) -> float:
    """How far the recorded input frames fell behind the played trace's schedule (anchored at the first), ms."""
    t_played = trace.frames.t_ns[: trace.n][np.isin(_ids(trace), PROFILE_IDS)]
    t_rec = recd.frames.t_ns[: recd.n][np.isin(rid, PROFILE_IDS)]
    if t_played.size == 0 or t_rec.size != t_played.size:
        return float("nan")
    return float(np.max((t_rec - t_rec[0]) - (t_played - t_played[0]))) / 1e6


def _report_rate(before, after, trace, recd, rid, what) -> str:
    """The daemon's rate in the guest (written to the log, and into a failure's message): cycles past their
    period, friction frames per second while the inputs came, how far canplayer fell behind the trace."""
    cycles = max(after["cycles"] - before["cycles"], 1)
    over = (after["overruns"] - before["overruns"]) / cycles
    late_ms = player_late_ms(trace, recd, rid)
    rate = _output_rate_hz(recd, rid)
    text = (f"{what}: {cycles} cycles, {over:.0%} past their period, output {rate:.0f} Hz while the inputs came "
            f"(rate {RATE} Hz), canplayer at most {late_ms:.1f} ms behind the trace, compute p50 "
            f"{after['compute_us']['p50']:.0f} us")
    sys.stderr.write(text + "\n")
    return text


def _lsb(columns) -> np.ndarray:
    """One step of each output signal's encoding (the DBC's scale): the tolerance of a frame-by-frame match."""
    from mufric_ecu.dbc.database import native_dbc

    scale = {sg.name: float(sg.scale) for m in native_dbc().messages for sg in m.signals}
    return np.array([scale[c] for c in columns])


def match_live_to_offline(live_t, live_v, rx_t, off_n, off_v, lsb, window):
    """Each live output frame (recorded at ``live_t``, values ``live_v``) against the offline cycles that had
    decoded between ``n_prev - window`` and ``n`` input frames, where ``n`` is the number of input frames
    recorded before it and ``n_prev`` the number recorded before the previous live frame (``rx_t``, sorted): the
    live cycle saw no more inputs than the bus had carried, and - since it drained its socket after the previous
    cycle had sent - about as many as the bus had carried when the previous frame went out, ``window`` frames
    fewer at most (receive times a few microseconds apart on the two sockets, a full receive buffer). The window
    follows the daemon's cycles, however long a slow host makes them. Matched: every signal equal (NaN to NaN),
    integer-coded ones exactly, scaled ones within one step (a receive time rounded to candump's microsecond can
    move a value across a step boundary). Each match is no earlier an offline cycle than the previous one's.
    Returns (lag in input frames of each matched live frame behind the
    bus at its previous frame, indices of the unmatched)."""
    integer = lsb >= 1.0
    lags, unmatched = [], []
    n_at = np.searchsorted(rx_t, live_t, side="left")
    last = 0  # the offline cycle the previous matched live frame equalled: the live state only moves forward
    for i in range(live_t.size):
        n = int(n_at[i])
        n_prev = int(n_at[i - 1]) if i else n
        lo, hi = np.searchsorted(off_n, n_prev - window, side="left"), np.searchsorted(off_n, n, side="right")
        lo = max(lo, last)
        found = None
        for j in range(hi - 1, lo - 1, -1):  # the most recent candidate first
            a, b = live_v[i], off_v[j]
            both_nan = np.isnan(a) & np.isnan(b)
            d = np.abs(a - b)
            ok = both_nan | np.where(integer, d == 0, d <= lsb * 1.0001)
            if ok.all():
                found = j
                break
        if found is None:
            unmatched.append(i)
        else:
            last = found
            lags.append(n_prev - int(off_n[found]))
    return np.array(lags, dtype=np.int64), unmatched


def player_stalls(recd, rid, profile) -> list:
    """(start, end) receive times of the gaps in the recorded IMU frames longer than the IMU message's timeout:
    a player that stalls that long (canplayer in a guest starved by its host: gaps up to 29 ms in a CI rehearsal,
    the timeout 20 ms at 500 Hz) makes the daemon time the IMU out and step at its own wall-clock time - the
    sample mode's only step not at a sample's time - which an offline replay over the same inputs, on its own
    cycle grid, cannot reproduce."""
    imu = next(m for m in profile.messages if m.frame_id == ID_IN)
    t = recd.frames.t_ns[: recd.n][rid == ID_IN]
    gaps = np.flatnonzero(np.diff(t) > imu.timeout_ns)
    return [(int(t[i]), int(t[i + 1])) for i in gaps]


# Live frames not compared after a stall: the state a timeout step left differs from the replay's until the
# filters forget it. After a 29 ms stall in a CI rehearsal 19 consecutive frames of 0x180 equalled no offline
# cycle, from 43 to 168 ms after the stall ended (0.5 s is three times that); every frame before and after matched.
STALL_SETTLE_NS = 500_000_000


# input frames a live frame may lag the bus at the previous live frame by: at 500 Hz two frames a sample, so 40
# frames are 20 samples (40 ms); the largest lags behind the bus at the frame itself were 3-7 frames, once 16, in
# seven guest runs.
MATCH_WINDOW = 40
# Live frames that may equal no offline cycle: a live cycle that drains one of a sample's two frames (IMU and
# torques) without the other sends a state that the replay, whose cycle grid splits the samples elsewhere, need
# not have (the suspected cause; the IMU frame comes 0.1 ms before the torques). With the traces decimated on
# the time grid: 2 of 1375, 0 of 1226 and 8 of 1243 frames of 0x180 in three guest runs; before, with each
# IMU frame paired with the next millisecond's torques by a per-message decimation, 4 of 1133 to 12 of 1767
# (0.7 %). Each was a step or a few apart in the utilisation and excitation. More than 1.5 % is a failure.
MAX_UNMATCHED_SHARE = 0.015


def test_replay_on_vcan_kernel_filters_e2e_and_offline_agreement(daemon, tmp_path):
    from mufric_ecu.canio.canutils import Candump, canplay
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.dbc import codec
    from mufric_ecu.dbc.database import native_dbc
    from mufric_ecu.offline.decode import decode_outputs
    from mufric_ecu.runtime.cycle import Cycle
    from mufric_ecu.runtime.offline import replay_offline

    _slice(FIXTURE, tmp_path / "raw.log", 8.5, 11.5)
    at_rate(tmp_path / "raw.log", tmp_path / "rate.log", daemon.profile)
    trace, n_err = _slice(tmp_path / "rate.log", tmp_path / "in.log", 0.0, 1e9, foreign=True, errors=5)
    ids = _ids(trace)
    n_profile = int(np.isin(ids, PROFILE_IDS).sum())
    n_foreign = int(np.isin(ids, FOREIGN_IDS).sum())
    before = daemon.snapshot()
    with Candump(CHANNEL, tmp_path / "rec.log") as dump:
        canplay(trace, CHANNEL)
        recd = read_candump(dump.stop())
    after = daemon.snapshot()
    rid = _ids(recd)
    rec_in = np.isin(rid, PROFILE_IDS)
    # the recorder saw every input frame played (candump's 8 MB socket buffer), so the inputs it recorded are
    # the daemon's inputs
    assert int(rec_in.sum()) == n_profile, (int(rec_in.sum()), n_profile)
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
    sys.stderr.write(f"{mu_rows.shape[0]} friction frames recorded, {cycles} cycles between the snapshots\n")
    assert mu_rows.shape[0] >= MIN_COMPARED, (mu_rows.shape[0], cycles)
    steps = np.diff(mu_rows[:, 8 + 2].astype(np.int64)) % 256
    assert np.all(steps == 1), np.unique(steps)
    outs = decode_outputs(recd)
    assert int(outs.cstate[:-1, codec.MS_CRC_ERR].sum()) == 0 and int(outs.cstate[:-1, codec.MS_CNT_ERR].sum()) == 0
    assert len(outs.t_ns) == int(np.isin(rid, (0x180, 0x181, 0x1F0)).sum())
    art = Path(os.environ.get("MUFRIC_VM_OUT") or ROOT / "build" / "vcan")  # the host reads them there
    art.mkdir(parents=True, exist_ok=True)
    shutil.copy(tmp_path / "rec.log", art / "replay-recording.log")
    rate_text = _report_rate(before, after, trace, recd, rid, "replay")
    # the same inputs, as the daemon received them (kernel time stamps), through the offline cycle at the same
    # rate; every offline cycle's count of decoded inputs kept to pair the frames
    inputs = tmp_path / "daemon_inputs.log"
    with CandumpWriter(inputs, CHANNEL) as w:
        for i in np.flatnonzero(rec_in):
            w.write_row(int(recd.frames.t_ns[i]), recd.frames.rows[i])
    v = load_vehicle()
    off = tmp_path / "offline.log"
    n_in: list[int] = []
    replay_offline(read_candump(inputs), Cycle(load_profile(daemon.profile, v), v, RATE), off,
                   on_cycle=lambda k, t, cy: n_in.append(int(cy.cstate[-1, codec.CS_FRAMES])))
    offd = decode_outputs(read_candump(off))
    rx_t = recd.frames.t_ns[: recd.n][rec_in]
    lsb = _lsb(outs.columns)
    stalls = player_stalls(recd, rid, load_profile(daemon.profile, v))
    sys.stderr.write(f"the player stalled past the IMU message's timeout {len(stalls)} times: "
                     f"{[(round((a - rx_t[0]) / 1e6), round((b - a) / 1e6, 1)) for a, b in stalls]} (ms in, ms)\n")
    for oid in (0x180, 0x181):
        cols = np.array([outs.columns.index(sg.name) for sg in native_dbc().get_message_by_frame_id(oid).signals
                         if sg.name in outs.columns])  # every signal of the message but its CRC and counter
        off_v = offd.values[offd.ids == oid][:, cols]
        assert off_v.shape[0] == len(n_in)  # one frame of each per offline cycle
        # the frames of the cycles while the inputs came: before them the daemon idled on its timer with its inputs
        # timed out, after them it times out again, neither of which the offline replay (from the first input
        # to the last) has
        live_v, live_t = outs.values[outs.ids == oid][:, cols], outs.t_ns[outs.ids == oid]
        # (from the second sample: the first frame answers the daemon's state after idling with its inputs timed
        # out, which a replay that starts at the first input has not, and differed in every run)
        during = (live_t > rx_t[3]) & (live_t <= rx_t[-1])
        for a, b in stalls:  # a timeout step at the daemon's own time: see player_stalls
            during &= ~((live_t >= a) & (live_t <= b + STALL_SETTLE_NS))
        live_v, live_t = live_v[during], live_t[during]
        lags, bad = match_live_to_offline(live_t, live_v, rx_t, np.array(n_in), off_v, lsb[cols], MATCH_WINDOW)
        names = [outs.columns[c] for c in cols]
        sys.stderr.write(f"0x{oid:X}: {lags.size} of {live_t.size} live frames equal an offline cycle's in all "
                         f"{len(names)} signals; lag in input frames p50 {np.median(lags) if lags.size else -1:.0f}, "
                         f"max {lags.max() if lags.size else -1}; unmatched {len(bad)}\n")
        assert live_t.size >= MIN_COMPARED, (live_t.size, rate_text)
        if len(bad) > MAX_UNMATCHED_SHARE * live_t.size:
            i = bad[0]
            n = int(np.searchsorted(rx_t, live_t[i]))
            j = int(np.clip(np.searchsorted(np.array(n_in), n, side="right") - 1, 0, len(n_in) - 1))
            diff = {nm: (float(a), float(b)) for nm, a, b in zip(names, live_v[i], off_v[j], strict=True)
                    if not (a == b or (a != a and b != b))}
            raise AssertionError(f"{rate_text}. 0x{oid:X}: {len(bad)} of {live_t.size} live frames (more than "
                                 f"{MAX_UNMATCHED_SHARE:.0%}) equal no offline cycle within "
                                 f"{MATCH_WINDOW} input frames (unmatched {bad[:10]}...); the first ({i}, after {n} "
                                 f"inputs) against the offline cycle after {n_in[j]}: (live, offline) {diff}")
    assert daemon.proc.poll() is None  # error frames did not hurt


def test_interface_down_and_up_survived_and_reported(daemon, tmp_path):
    from mufric_ecu.canio.canutils import Candump, canplay

    before = daemon.snapshot()
    subprocess.run(["ip", "link", "set", CHANNEL, "down"], check=True)
    time.sleep(3.0)
    subprocess.run(["ip", "link", "set", CHANNEL, "up"], check=True)
    time.sleep(2.0)
    _slice(FIXTURE, tmp_path / "raw.log", 1.0, 1.5)
    trace = read_candump(at_rate(tmp_path / "raw.log", tmp_path / "in.log", daemon.profile))
    with Candump(CHANNEL, tmp_path / "rec.log") as dump:
        canplay(trace, CHANNEL)
        recd = read_candump(dump.stop())
    after = daemon.snapshot()
    assert daemon.proc.poll() is None
    lk_b, lk_a = before["link"], after["link"]
    assert (lk_a["rx_errors"] + lk_a["tx_errors"]) > (lk_b["rx_errors"] + lk_b["tx_errors"])
    # output resumed after the interface came back: friction frames with intact E2E on the bus, one a cycle
    # while the inputs came
    from mufric_ecu.dbc import codec
    from mufric_ecu.offline.decode import decode_outputs

    rid = _ids(recd)
    rate = _output_rate_hz(recd, rid)
    n_mu = int((rid == 0x180).sum())
    sys.stderr.write(f"after the interface came back: {n_mu} friction frames recorded, output {rate:.0f} Hz while "
                     f"the inputs came (rate {RATE} Hz), canplayer at most {player_late_ms(trace, recd, rid):.1f} ms "
                     f"behind the trace\n")
    # after the interface came back the daemon answered (375 and 283 Hz of 500 in two guest runs); how many it
    # answered is the host's speed, that it answers at all is the product's
    t_in = recd.frames.t_ns[: recd.n][np.isin(rid, PROFILE_IDS)]
    assert t_in.size > 0, "the recorder saw none of the inputs played"
    t_mu = recd.frames.t_ns[: recd.n][rid == 0x180]
    answers = int(((t_mu >= t_in[0]) & (t_mu <= t_in[-1])).sum())
    assert answers >= MIN_ANSWERS_AFTER_REOPEN, (answers, rate)
    outs = decode_outputs(recd)
    assert int(outs.cstate[:-1, codec.MS_CRC_ERR].sum()) == 0
    assert int((outs.ids == 0x180).sum()) == n_mu  # every one decoded


def _fmt(x):
    return "none" if x is None else f"{x:.2f}"


# The latency budget, as ratios to the floor measured in the same run (absolute figures in an emulated guest say
# nothing about a gateway). Measured in the guest (CI-class 2-core host, TCG), canplayer at real speed, four
# runs: the fixture slice at 500 Hz (1047-1182 answers) p50 0.75x / 0.54x / 1.51x / 1.49x, p99 0.43x / 0.37x /
# 1.03x / 1.76x; the Ford log at 200 Hz (285-371 answers) p50 1.51x / 2.52x / 1.54x / 1.13x, p99 3.32x / 3.10x /
# 3.19x / 1.95x (the emulated Python responder is no faster than the daemon there). The budget, set on the
# earlier runs at a tenth of the speed (p99 up to 4.14x): p50 within 6x and p99 within 8x, 2.4 times the
# largest p99 since; a daemon that stopped answering on its input (a timer-only step, lost frames) answers a
# period late or more.
MAX_RATIO_P50 = 6.0
MAX_RATIO_P99 = 8.0


def _latency(trace, name, profile, vehicle, tmp_path, trigger, attach=False, rate=RATE):
    out = Path(os.environ.get("MUFRIC_VM_OUT") or ROOT / "build" / "vcan")  # the host reads the figures there
    out.mkdir(parents=True, exist_ok=True)
    js = out / f"latency-{name}.json"
    cmd = [sys.executable, "-m", "mufric_ecu.cli.main", "latency", str(trace), "--bus", f"socketcan:{CHANNEL}",
           "--profile", profile, "--vehicle", vehicle, "--rate", str(rate), "--trigger", hex(trigger),
           "--can-utils", "--json", str(js), "--workdir", str(out / f"work-{name}"),
           "--max-ratio-p50", str(MAX_RATIO_P50), "--max-ratio-p99", str(MAX_RATIO_P99)]
    cmd += ["--attach"] if attach else []
    # two phases of the slice at real speed plus a daemon start-up (about a minute in the guest)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert js.is_file(), r.stderr[-3000:]
    rep = json.loads(js.read_text())
    lat, fl = rep["latency_us"], rep["floor_us"]
    sys.stderr.write(f"latency {name} at {rate} Hz (canplayer): {rep['answered']} of {rep['triggers']} trigger "
                     f"frames answered, p50 {lat['p50']} us, p99 {lat['p99']} us, floor p50 {fl['p50']} us, p99 "
                     f"{fl['p99']} us ({rep['floor_answered']} answered), ratio p50 {_fmt(rep['ratio']['p50'])}, "
                     f"p99 {_fmt(rep['ratio']['p99'])}\n")
    assert rep["budget"]["violations"] == [], rep["budget"]
    assert r.returncode == 0, r.stderr[-3000:]
    assert lat["n"] > 20 and fl["n"] > 20
    assert rep["ratio"]["p50"] > 0
    return rep


def test_latency_on_a_verification_fixture(daemon, tmp_path):
    # attached to the shared daemon (native profile, input-synchronised): one numba process fewer in the guest
    _slice(FIXTURE, tmp_path / "raw.log", 8.5, 11.5)
    at_rate(tmp_path / "raw.log", tmp_path / "fixture3s.log", daemon.profile)
    _latency(tmp_path / "fixture3s.log", "sixdof_40kmh_braking", daemon.profile, "bmw_320i", tmp_path, 0x100,
             attach=True)
    assert daemon.proc.poll() is None


def test_latency_on_a_real_ford_log_with_classic_frames(tmp_path):
    # the whole log but its first half second, at real speed (about 1700 frames/s, 0x91 at 100 Hz) with the
    # shipped profile: its declared rates are the log's
    trace, _ = _slice(FORD, tmp_path / "ford.log", 0.5, 7.0)
    assert not any(frame_fields(trace.frames.rows[i])[2] for i in range(trace.n))  # classic CAN only
    _latency(tmp_path / "ford.log", "ford_fusion_2017_50kmh", "ford_fusion_2017", "ford_fusion_2017", tmp_path,
             0x91, rate=FORD_RATE)
