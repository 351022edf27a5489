"""A wheel-speed message that slows down at standstill (the 2017 Fusion sends 0x217 at 1 Hz when it stands):
the bundled Ford logs with a 10 s standstill spliced in, its frames encoded with the profile's own codec
(counters and checksums filled in), the wheel-speed message at 1 Hz. Declared (`standstill_rate_hz`), the
wheels read as standing; undeclared, they are missing and the health frame says so."""

from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import Trace, read_candump
from mufric_ecu.canio.frames import FRAME_BYTES, FrameBuffer
from mufric_ecu.config.inputs import N_INPUTS
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import FAULT_WHEEL_MISSING, ID_HEALTH, ID_MU_ROAD, ID_MU_WHEEL, ST_INVALID, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.dbc.layout import M_ID
from mufric_ecu.errors import ConfigError
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline

from .conftest import unexplained_statuses

ROOT = Path(__file__).resolve().parents[2]
FORD = sorted((ROOT / "fixtures" / "real" / "ford_fusion_2017").glob("*.candump.gz"))
PROFILE = ROOT / "mufric_ecu" / "config" / "profiles" / "ford_fusion_2017.yaml"
STAND_S = 10.0


def _standstill_frames(profile, t0_ns, seconds):
    """Every profile message at its rate for ``seconds`` from ``t0_ns``, the wheel-speed message at its
    standstill rate (1 Hz) or, undeclared, at 1 Hz too: the car stands, level, wheels at 0."""
    layout = profile.layout()
    values = np.zeros(max(layout.n_slots, N_INPUTS))
    cstate = codec.new_codec_state(layout.msg_i.shape[0])
    out = []
    for m, spec in enumerate(profile.messages):
        rate = 1.0 if spec.name == "WheelSpeed" else spec.rate_hz
        for k in range(int(seconds * rate)):
            frame = np.zeros((1, FRAME_BYTES), np.uint8)
            codec.encode_message(m, values, layout.sig_i, layout.sig_f, layout.msg_i, frame, 0, cstate)
            out.append((t0_ns + int(k * 1e9 / rate) + m * 1000, frame[0]))
    assert int(layout.msg_i[[i for i, s in enumerate(profile.messages) if s.name == "WheelSpeed"][0], M_ID]) == 0x217
    return sorted(out, key=lambda x: x[0])


def splice(trace, profile, at_s):
    """The log up to ``at_s``, the standstill, then the rest of the log STAND_S later."""
    t = trace.frames.t_ns[: trace.n]
    cut = int(np.searchsorted(t, t[0] + int(at_s * 1e9)))
    still = _standstill_frames(profile, int(t[cut - 1]) + 10_000_000, STAND_S)
    shift = int(STAND_S * 1e9) + 20_000_000
    n = trace.n + len(still)
    fb = FrameBuffer(n)
    fb.rows[:cut] = trace.frames.rows[:cut]
    fb.t_ns[:cut] = t[:cut]
    fb.rows[cut:cut + len(still)] = np.array([f for _, f in still])
    fb.t_ns[cut:cut + len(still)] = [x for x, _ in still]
    fb.rows[cut + len(still):n] = trace.frames.rows[cut:trace.n]
    fb.t_ns[cut + len(still):n] = t[cut:] + shift
    fb.n = n
    window = (int(t[cut - 1]) + 10_000_000, int(t[cut - 1]) + 10_000_000 + int(STAND_S * 1e9))
    return Trace(fb, [], []), window


def _replay(trace, profile):
    v = load_vehicle("ford_fusion_2017")
    res = replay_offline(trace, Cycle(profile, v))
    assert res.outputs is not None
    return decode_outputs(res.outputs)


@pytest.fixture(scope="module")
def spliced():
    v = load_vehicle("ford_fusion_2017")
    declared = load_profile("ford_fusion_2017", v)
    assert any(s.standstill_rate_hz == 1.0 for s in declared.messages)
    out = []
    for log in FORD:
        tr = read_candump(log)
        dur = (tr.frames.t_ns[tr.n - 1] - tr.frames.t_ns[0]) / 1e9
        sp, window = splice(tr, declared, 0.5 * dur)
        out.append((log.name, sp, window, _replay(sp, declared)))
    return out


def _wheel_status(table, window, margin_ns=100_000_000):
    cols = {n: i for i, n in enumerate(table.columns)}
    rows = (table.ids == ID_MU_WHEEL) & (table.t_ns >= window[0] + margin_ns) & (table.t_ns <= window[1])
    return table.values[rows][:, [cols[f"Status_{w}"] for w in ("FL", "FR", "RL", "RR")]]


def test_declared_the_standing_wheels_are_not_missing(spliced):
    for name, _, window, table in spliced:
        st = _wheel_status(table, window)
        assert st.shape[0] > 9000, name  # the standstill's outputs (10 s at 1 kHz, less the margin)
        assert not np.any(st == ST_INVALID), f"{name}: a standing wheel read as missing"
        assert not np.any(st == ST_VALID), f"{name}: friction observed at standstill"


def test_undeclared_the_1_hz_wheels_are_missing_and_the_health_frame_says_so(tmp_path, spliced):
    v = load_vehicle("ford_fusion_2017")
    p = tmp_path / "ford_no_standstill.yaml"
    p.write_text(PROFILE.read_text().replace("standstill_rate_hz: 1, ", ""))
    undeclared = load_profile(p, v)
    assert not any(s.standstill_rate_hz for s in undeclared.messages)
    name, trace, window, _ = spliced[0]
    table = _replay(trace, undeclared)
    st = _wheel_status(table, window)
    assert np.mean(st == ST_INVALID) > 0.5, name
    cols = {n: i for i, n in enumerate(table.columns)}
    h = (table.ids == ID_HEALTH) & (table.t_ns >= window[0] + 200_000_000) & (table.t_ns <= window[1])
    faults = table.values[h][:, cols["ActiveFaults"]].astype(np.int64)
    assert faults.size > 50 and np.all(faults & FAULT_WHEEL_MISSING), name


def test_spliced_logs_keep_statuses_explained_and_no_low_bound(spliced):
    judged_all = 0
    for name, _, _, table in spliced:
        judged, bad = unexplained_statuses(table)
        judged_all += judged
        assert bad == 0, f"{name}: {bad} of {judged} INVALID/DEGRADED samples without a fault bit"
        cols = {n: i for i, n in enumerate(table.columns)}
        for ident, pairs in ((ID_MU_WHEEL, [(f"Status_{w}", f"MuHi_{w}") for w in ("FL", "FR", "RL", "RR")]),
                             (ID_MU_ROAD, [("MuRoadStatus", "MuRoadHi")])):
            rows = table.values[table.ids == ident]
            for s, hi in pairs:
                bounded = rows[:, cols[s]] != ST_INVALID
                assert bounded.sum() > 1000
                assert not np.any(rows[bounded, cols[hi]] < 0.7), f"{name}: {s} upper bound below 0.7"
    assert judged_all > 100


def test_a_standstill_rate_is_checked(tmp_path):
    v = load_vehicle("ford_fusion_2017")
    text = PROFILE.read_text()
    for bad, match in ((text.replace("standstill_rate_hz: 1,", "standstill_rate_hz: 20,"), "must be slower"),
                       (text.replace("rate_hz: 100, frame: classic, counter: VehRollYaw_No_Cnt",
                                     "rate_hz: 100, standstill_rate_hz: 1, frame: classic, counter: VehRollYaw_No_Cnt"),
                        "wheel-speed messages only")):
        p = tmp_path / "p.yaml"
        p.write_text(bad)
        with pytest.raises(ConfigError, match=match):
            load_profile(p, v)
