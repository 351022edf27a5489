"""The njit codec against cantools as the oracle: real frames, generated payloads, generated signals."""

import math

import numpy as np
import pytest
from cantools.autosar.end_to_end import apply_profile5_crc
from cantools.database.can import Message, Signal
from cantools.database.conversion import BaseConversion
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import FRAME_BYTES, FrameBuffer, frame_fields
from mufric_ecu.dbc import codec
from mufric_ecu.dbc.database import load_dbc
from mufric_ecu.dbc.layout import (
    MessageEntry,
    SignalEntry,
    build_layout,
    counter_signal,
    e2e_of,
    na_raw_values,
    whole_messages_layout,
)
from mufric_ecu.errors import DbcError

DBCS = [("mufric.dbc", True), ("abs.dbc", True), ("ford_lincoln_base_pt.dbc", False),
        ("ford_fusion_2018_pt.dbc", False)]


def plain_messages(db):
    return [m for m in db.messages if not m.is_multiplexed()]


def cantools_raw(msg, sig, data):
    return msg.decode(data, decode_choices=False, scaling=False)[sig.name]


def decode_one(layout, data: bytes, frame_id: int, fd=False, extended=False):
    buf = FrameBuffer(1)
    buf.append(0, frame_id, data, fd=fd, extended=extended)
    rows = np.empty((1, layout.n_slots))
    row_msg = np.empty(1, np.int64)
    cst = codec.new_codec_state(layout.msg_i.shape[0])
    codec.decode_rows(buf.rows, buf.t_ns, 1, layout.sig_i, layout.sig_f, layout.msg_i, rows, row_msg, cst)
    return rows[0], int(row_msg[0]), cst


def assert_same_as_cantools(layout, msg, data, ours_row):
    ref = msg.decode(data, decode_choices=False, scaling=True)
    for s in msg.signals:
        ours = ours_row[layout.slot_of[f"{msg.name}.{s.name}"]]
        if math.isnan(ours) and not s.is_float:
            assert cantools_raw(msg, s, data) in na_raw_values(s), (msg.name, s.name)
        elif isinstance(ref[s.name], float) and math.isnan(ref[s.name]):
            assert math.isnan(ours)
        elif abs(cantools_raw(msg, s, data) * s.scale) >= 2**62:
            # beyond int64 the codec scales in float (documented in codec.py); cantools in big integers
            assert ours == pytest.approx(float(ref[s.name]), rel=1e-15)
        else:
            assert ours == float(ref[s.name]), (msg.name, s.name, ours, ref[s.name])


# --- every frame of the four real Ford logs ------------------------------------------------------------

def test_every_frame_of_the_ford_logs_decodes_as_cantools(ford_logs):
    base = load_dbc("ford_lincoln_base_pt.dbc", strict=False)
    old = load_dbc("ford_fusion_2018_pt.dbc", strict=False)
    by_id = {m.frame_id: m for m in plain_messages(old)}
    by_id.update({m.frame_id: m for m in plain_messages(base)})  # the base file wins where both define an ID
    msgs = list(by_id.values())
    layout = whole_messages_layout(msgs, protect=False)
    compared = 0
    for path in ford_logs:
        tr = read_candump(path, strict=True)
        n = tr.n
        rows = np.empty((n, layout.n_slots))
        row_msg = np.empty(n, np.int64)
        cst = codec.new_codec_state(len(msgs))
        codec.decode_rows(tr.frames.rows, tr.frames.t_ns, n, layout.sig_i, layout.sig_f, layout.msg_i, rows,
                          row_msg, cst)
        for i in range(n):
            ident, data, *_ = frame_fields(tr.frames.rows[i])
            msg = by_id.get(ident)
            if msg is None:
                assert row_msg[i] == -1
                continue
            if len(data) < msg.length:
                assert row_msg[i] == -1
                continue
            assert row_msg[i] == layout.message_row(msg.name)
            assert_same_as_cantools(layout, msg, data, rows[i])
            compared += 1
    assert compared > 50_000


# --- generated payloads for every plain message of the four DBCs -------------------------------------

@pytest.mark.parametrize("dbc_name,strict", DBCS)
def test_generated_payloads_decode_as_cantools(dbc_name, strict):
    db = load_dbc(dbc_name, strict=strict)
    msgs = plain_messages(db)
    layout = whole_messages_layout(msgs, protect=False)

    @settings(max_examples=60 if len(msgs) > 50 else 200, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(msgs), st.data())
    def check(msg, data):
        payload = data.draw(st.binary(min_size=msg.length, max_size=msg.length))
        row, m, _ = decode_one(layout, payload, msg.frame_id, fd=msg.is_fd, extended=msg.is_extended_frame)
        assert m == layout.message_row(msg.name)
        assert_same_as_cantools(layout, msg, payload, row)

    check()


def test_every_signal_of_every_dbc_is_covered():
    # Each plain message's signals all land in the layout (no silent drops)
    for name, strict in DBCS:
        db = load_dbc(name, strict=strict)
        msgs = plain_messages(db)
        layout = whole_messages_layout(msgs, protect=False)
        assert len(layout.signal_names) == sum(len(m.signals) for m in msgs)


# --- generated signal layouts: both byte orders, signed, float, odd lengths, byte crossings -----------

@st.composite
def signal_message(draw):
    length_bytes = draw(st.sampled_from([8, 12, 32, 64]))
    is_float = draw(st.booleans()) and draw(st.booleans())
    nbits = draw(st.sampled_from([32, 64])) if is_float else draw(st.integers(1, 64))
    be = draw(st.booleans())
    p = draw(st.integers(0, length_bytes * 8 - nbits))
    if be:
        start = (p // 8) * 8 + 7 - (p % 8)  # cantools' start for big-endian is the MSB (sawtooth numbering)
    else:
        start = p
    signed = (not is_float) and draw(st.booleans())
    if is_float:
        scale, offset = 1, 0
    else:
        scale = draw(st.sampled_from([1, 0.5, 0.01, 0.0002, 3, 1 / 3]))
        offset = draw(st.sampled_from([0, -40, 1.5, 1000]))
    sig = Signal("S", start, nbits, "big_endian" if be else "little_endian", signed,
                 conversion=BaseConversion.factory(scale, offset, None, is_float))
    msg = Message(0x123, "M", length_bytes, [sig], strict=True, is_fd=length_bytes > 8)
    return msg, sig


@settings(max_examples=400, deadline=None)
@given(signal_message(), st.data())
def test_generated_signals_decode_as_cantools(ms, data):
    msg, sig = ms
    layout = build_layout([MessageEntry(msg, (SignalEntry(sig, 0),))])
    payload = data.draw(st.binary(min_size=msg.length, max_size=msg.length))
    row, m, _ = decode_one(layout, payload, msg.frame_id, fd=msg.is_fd)
    assert m == 0
    assert_same_as_cantools(layout, msg, payload, row)


@settings(max_examples=400, deadline=None)
@given(signal_message(), st.data())
def test_generated_signals_encode_as_cantools(ms, data):
    msg, sig = ms
    layout = build_layout([MessageEntry(msg, (SignalEntry(sig, 0),))])
    if sig.is_float:
        if sig.length == 32:
            value = float(data.draw(st.floats(width=32, allow_nan=False)))
        else:
            value = data.draw(st.floats(allow_nan=False))
    else:
        lo = -(2 ** (sig.length - 1)) if sig.is_signed else 0
        hi = 2 ** (sig.length - 1) - 1 if sig.is_signed else 2**sig.length - 1
        raw = data.draw(st.integers(lo, hi))
        value = raw * sig.scale + sig.offset
        if abs(raw) > 2**52 or not math.isfinite(value) or abs(value) >= 2**53:
            # beyond float64's exact integers the physical value cannot name one raw value (raw 3002399751580331
            # times 3 is an exact int to cantools, one float64 lower to the codec's double)
            return
    values = np.array([value])
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0,
                         codec.new_codec_state(1))
    ours = bytes(frame[8:8 + msg.length])
    ref = msg.encode({"S": value}, scaling=True, padding=False, strict=False)
    assert ours == bytes(ref), (value, ours.hex(), bytes(ref).hex())


@settings(max_examples=400, deadline=None)
@given(signal_message(), st.data())
def test_values_between_two_raw_values_encode_as_cantools(ms, data):
    # halfway between two raw values (and a hair either side): cantools rounds the quotient half to even; a
    # rounding of the half up, or a product with 1 / scale in place of the quotient, gives other bits here
    msg, sig = ms
    if sig.is_float:
        return
    layout = build_layout([MessageEntry(msg, (SignalEntry(sig, 0),))])
    lo = -(2 ** (sig.length - 1)) if sig.is_signed else 0
    hi = 2 ** (sig.length - 1) - 1 if sig.is_signed else 2**sig.length - 1
    raw = data.draw(st.integers(lo, max(hi - 1, lo)))
    if abs(raw) > 2**40:
        return  # a half is still a float64 apart from its neighbours only well below 2**52
    value = (raw + 0.5) * sig.scale + sig.offset
    value = data.draw(st.sampled_from([value, math.nextafter(value, math.inf), math.nextafter(value, -math.inf)]))
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, np.array([value]), layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0,
                         codec.new_codec_state(1))
    ref = msg.encode({"S": value}, scaling=True, padding=False, strict=False)
    assert bytes(frame[8:8 + msg.length]) == bytes(ref), (value, sig.scale, sig.offset)


# --- the native message set: encode every message as cantools, E2E and counter included --------------

@settings(max_examples=200, deadline=None)
@given(st.data())
def test_native_messages_encode_as_cantools_with_e2e(data):
    db = load_dbc("mufric.dbc")
    msg = data.draw(st.sampled_from(db.messages))
    layout = whole_messages_layout([msg], protect=True)
    values = np.zeros(layout.n_slots)
    phys = {}
    counter = data.draw(st.integers(0, 255))
    for s in msg.signals:
        if s.name == "CRC":
            phys[s.name] = 0
            continue
        lo = -(2 ** (s.length - 1)) if s.is_signed else 0
        hi = 2 ** (s.length - 1) - 1 if s.is_signed else 2**s.length - 1
        raw = counter if s.name == "Counter" else data.draw(st.integers(lo, hi))
        v = raw * s.scale + s.offset
        phys[s.name] = v
        values[layout.slot_of[f"{msg.name}.{s.name}"]] = v
    cst = codec.new_codec_state(1)
    cst[0, codec.MS_TX_CNT] = counter
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0, cst)
    ref = bytes(msg.encode(phys, scaling=True, padding=False, strict=False))
    ref = bytes(apply_profile5_crc(ref, e2e_of(msg)[1]))
    assert bytes(frame[8:8 + msg.length]) == ref
    assert cst[0, codec.MS_TX_CNT] == (counter + 1) % 256
    # and our decoder accepts what we encoded, giving the same values back
    row, m, _ = decode_one(layout, ref, msg.frame_id, fd=True)
    assert m == 0
    for s in msg.signals:
        if s.name not in ("CRC",):
            assert row[layout.slot_of[f"{msg.name}.{s.name}"]] == pytest.approx(phys[s.name], abs=1e-12) or \
                math.isnan(row[layout.slot_of[f"{msg.name}.{s.name}"]])


# --- validity rules ---------------------------------------------------------------------------------

def native_in():
    db = load_dbc("mufric.dbc")
    msg = db.get_message_by_name("MUFRIC_IN")
    return msg, whole_messages_layout([msg], protect=True)


def encoded_frames(msg, layout, n, counter0=0):
    values = np.zeros(layout.n_slots)
    values[layout.slot_of["MUFRIC_IN.Ax"]] = 1.25
    buf = FrameBuffer(n)
    cst = codec.new_codec_state(1)
    cst[0, codec.MS_TX_CNT] = counter0
    for i in range(n):
        codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, buf.rows, i, cst)
        buf.t_ns[i] = i * 1_000_000
    buf.n = n
    return buf


def run_decode(layout, buf):
    values = np.full(layout.n_slots, np.nan)
    cst = codec.new_codec_state(layout.msg_i.shape[0])
    acc = codec.decode_frames(buf.rows, buf.t_ns, buf.n, layout.sig_i, layout.sig_f, layout.msg_i, values, cst)
    return acc, values, cst


def test_crc_failure_rejects_frame_and_counts():
    msg, layout = native_in()
    buf = encoded_frames(msg, layout, 3)
    buf.rows[1, 8 + 5] ^= 0x10
    acc, values, cst = run_decode(layout, buf)
    assert acc == 2
    assert cst[0, codec.MS_CRC_ERR] == 1 and cst[0, codec.MS_REJECTED] == 1
    assert values[layout.slot_of["MUFRIC_IN.Ax"]] == 1.25
    assert cst[0, codec.MS_LAST_T_NS] == 2_000_000  # the last accepted frame's time


def test_short_frame_rejected():
    msg, layout = native_in()
    buf = encoded_frames(msg, layout, 1)
    buf.rows[0, 4] = 16
    acc, _, cst = run_decode(layout, buf)
    assert acc == 0 and cst[0, codec.MS_LEN_ERR] == 1


def test_counter_debounce_rejects_after_five_bad_and_recovers():
    msg, layout = native_in()
    # 1 good, then 6 frames each repeating the same counter (bad), then a run of good ones
    good = encoded_frames(msg, layout, 20, counter0=0)
    rows = [good.rows[0]] + [good.rows[0]] * 6 + [good.rows[i] for i in range(1, 13)]
    buf = FrameBuffer(len(rows))
    for i, r in enumerate(rows):
        buf.rows[i] = r
        buf.t_ns[i] = i
    buf.n = len(rows)
    values = np.full(layout.n_slots, np.nan)
    cst = codec.new_codec_state(1)
    accepted = []
    for i in range(buf.n):
        accepted.append(codec.decode_frames(buf.rows[i:i + 1], buf.t_ns[i:i + 1], 1, layout.sig_i, layout.sig_f,
                                            layout.msg_i, values, cst))
    # frames 1..4 are bad but accepted (fail count 1..4); frame 5 reaches 5 -> rejected; frame 6 stays rejected
    assert accepted[:5] == [1, 1, 1, 1, 1]
    assert accepted[5:7] == [0, 0]
    assert cst[0, codec.MS_CNT_ERR] >= 6
    # recovery: good counters decrement the fail count; accepted again once below 5
    assert accepted[-1] == 1


def test_error_rtr_and_unknown_frames_counted_not_decoded():
    msg, layout = native_in()
    buf = FrameBuffer(4)
    buf.append(1, 0x100, b"\0" * 32, fd=True, rtr=True)
    buf.append(2, 0x004, b"\0" * 8, error=True)
    buf.append(3, 0x555, b"\0" * 8)
    buf.append(4, 0x100, b"\0" * 32, fd=True, extended=True)  # same number, extended: another ID
    acc, values, cst = run_decode(layout, buf)
    stats = codec.stats_of(cst)
    assert acc == 0
    assert stats[codec.CS_RTR] == 1 and stats[codec.CS_ERROR_FRAMES] == 1 and stats[codec.CS_UNKNOWN_ID] == 2
    assert np.isnan(values).all()


def test_not_available_raw_is_not_stored():
    msg, layout = native_in()
    values = np.zeros(layout.n_slots)
    values[layout.slot_of["MUFRIC_IN.Ax"]] = np.nan  # encodes as the SNA raw (-32768)
    buf = FrameBuffer(1)
    codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, buf.rows, 0, codec.new_codec_state(1))
    buf.n = 1
    data = bytes(buf.rows[0, 8:40])
    assert msg.decode(data, decode_choices=False, scaling=False)["Ax"] == -32768
    acc, out, cst = run_decode(layout, buf)
    assert acc == 1 and np.isnan(out[layout.slot_of["MUFRIC_IN.Ax"]])
    assert codec.stats_of(cst)[codec.CS_NA_VALUES] == 1


def test_nan_friction_encodes_to_non_positive_value():
    db = load_dbc("mufric.dbc")
    msg = db.get_message_by_name("MUFRIC_MU_WHEEL")
    layout = whole_messages_layout([msg])
    values = np.full(layout.n_slots, np.nan)
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0,
                         codec.new_codec_state(1))
    dec = msg.decode(bytes(frame[8:40]), decode_choices=False)
    for w in ("FL", "FR", "RL", "RR"):
        for name in ("MuEst", "MuLo", "MuHi", "MuUtilX", "MuUtilY"):
            assert dec[f"{name}_{w}"] <= 0.0


def test_encode_clamps_out_of_range():
    db = load_dbc("mufric.dbc")
    msg = db.get_message_by_name("MUFRIC_MU_WHEEL")
    layout = whole_messages_layout([msg])
    values = np.zeros(layout.n_slots)
    values[layout.slot_of["MUFRIC_MU_WHEEL.MuEst_FL"]] = 7.0
    cst = codec.new_codec_state(1)
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, values, layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0, cst)
    assert msg.decode(bytes(frame[8:40]), decode_choices=False)["MuEst_FL"] == pytest.approx(2.54)
    assert codec.stats_of(cst)[codec.CS_ENC_CLAMPED] == 1


def test_multiplexed_signal_is_refused():
    db = load_dbc("abs.dbc")
    msg = db.get_message_by_name("BREMSE_52")
    with pytest.raises(DbcError, match="multiplex"):
        whole_messages_layout([msg])


def test_ford_sum_checksum_accepts_every_real_frame_and_rejects_a_flipped_bit(ford_logs):
    from mufric_ecu.config.profile import load_profile

    p = load_profile("ford_fusion_2017")
    lay = p.layout()
    for log in ford_logs:
        tr = read_candump(log)
        cst = codec.new_codec_state(lay.msg_i.shape[0])
        codec.decode_frames(tr.frames.rows, tr.frames.t_ns, tr.n, lay.sig_i, lay.sig_f, lay.msg_i,
                            np.zeros(lay.n_slots), cst)
        assert int(cst[:-1, codec.MS_CRC_ERR].sum()) == 0
        assert cst[lay.message_row("Yaw_Data_FD1"), codec.MS_RX] > 500
    # one frame of 0x91 with one bit flipped in the yaw rate: rejected
    tr = read_candump(ford_logs[0])
    i = next(i for i in range(tr.n) if frame_fields(tr.frames.rows[i])[0] == 0x91)
    rows = tr.frames.rows[i:i + 1].copy()
    rows[0, 8 + 3] ^= 0x04
    cst = codec.new_codec_state(lay.msg_i.shape[0])
    acc = codec.decode_frames(rows, tr.frames.t_ns[i:i + 1], 1, lay.sig_i, lay.sig_f, lay.msg_i,
                              np.zeros(lay.n_slots), cst)
    assert acc == 0 and cst[lay.message_row("Yaw_Data_FD1"), codec.MS_CRC_ERR] == 1


# --- the sample clock (codec.sample_clock_update) ---------------------------------------------------------

def clocked_in(period_ns=1_000_000, counter=True):
    msg, _ = native_in()
    sigs = tuple(SignalEntry(s, i) for i, s in enumerate(msg.signals))
    prof, did = e2e_of(msg)
    return msg, build_layout([MessageEntry(msg, sigs, counter_signal(msg) if counter else None, prof, did,
                                           period_ns=period_ns)])


def sample_times(layout, buf, t_rx):
    """Decode frame by frame at the receive times ``t_rx``; the sample time after each."""
    values = np.full(layout.n_slots, np.nan)
    cst = codec.new_codec_state(1)
    out = np.zeros(len(t_rx), np.int64)
    for i, t in enumerate(t_rx):
        codec.decode_frames(buf.rows[i:i + 1], np.array([t], np.int64), 1, layout.sig_i, layout.sig_f,
                            layout.msg_i, values, cst)
        out[i] = cst[0, codec.MS_SAMPLE_T_NS]
    return out


def test_sample_clock_removes_bus_jitter_and_follows_the_mean_latency():
    msg, layout = clocked_in()
    n = 400
    buf = encoded_frames(msg, layout, n)
    rng = np.random.default_rng(3)
    t_rx = np.arange(n, dtype=np.int64) * 1_000_000 + rng.uniform(0, 300_000, n).astype(np.int64)
    ts = sample_times(layout, buf, t_rx)
    # intervals: receive times spread by the jitter (sd ~120 us), sample times by a few us
    assert np.std(np.diff(t_rx)) > 100_000
    assert np.std(np.diff(ts[100:])) < 0.1 * np.std(np.diff(t_rx))
    # phase: the sample times settle on the mean latency (150 us) within a fraction of the jitter
    assert abs(np.mean(ts[200:] - np.arange(200, n) * 1_000_000) - 150_000) < 40_000


def test_sample_clock_counts_lost_frames_and_restarts_after_a_gap():
    msg, layout = clocked_in()
    buf = encoded_frames(msg, layout, 40)  # counters 0..39 (8-bit counter)
    keep = list(range(10)) + list(range(13, 20)) + list(range(30, 40))  # 3 lost; then 10 lost, rx late
    rows = FrameBuffer(len(keep))
    rows.rows[:] = buf.rows[keep]
    t_rx = [k * 1_000_000 for k in keep[:17]] + [k * 1_000_000 + 9_000_000 for k in keep[17:]]
    ts = sample_times(layout, rows, np.array(t_rx, np.int64))
    assert ts[10] - ts[9] == 4_000_000 - 0  # counter 9 -> 13: four periods, on time
    # counter 19 -> 30: 11 periods by the counter but 20 ms by the receive time: the clock restarts
    assert ts[17] == t_rx[17]
    assert ts[-1] - ts[17] == 9 * 1_000_000


def test_sample_clock_without_counter_rounds_the_interval_and_without_period_is_the_receive_time():
    msg, layout = clocked_in(counter=False)
    buf = encoded_frames(msg, layout, 6)
    t_rx = np.array([0, 1_200_000, 2_100_000, 4_050_000, 4_300_000, 5_000_000], np.int64)
    ts = sample_times(layout, buf, t_rx)
    # 0 -> 1 period (+1/32 of 0.2 ms) -> 2 -> 4 (two periods by rounding) -> bunched (one period) -> 5
    assert ts[1] == 1_000_000 + 200_000 // 32
    assert ts[3] - ts[2] == 2_000_000 + (4_050_000 - ts[2] - 2_000_000) // 32
    assert ts[4] - ts[3] == 1_000_000 + (4_300_000 - ts[3] - 1_000_000) // 32
    _, plain = clocked_in(period_ns=0, counter=False)
    assert list(sample_times(plain, buf, t_rx)) == list(t_rx)


def test_sample_clock_counts_in_a_coarse_resolution_of_the_receive_times():
    """A 1 kHz message logged with 10 ms timestamps (ten frames on one stamp): the sample clock neither restarts
    on the sawtooth (up to nine periods of error) nor follows it: its intervals stay within 5 % of the period.
    Counting in periods, it restarted within every stamp (intervals of -4 to +1 periods)."""
    msg, layout = clocked_in()
    n = 600
    buf = encoded_frames(msg, layout, n)
    t_exact = np.arange(n, dtype=np.int64) * 1_000_000 + 37_000
    t_rx = (t_exact // 10_000_000) * 10_000_000
    ts = sample_times(layout, buf, t_rx)
    d = np.diff(ts[20:])
    assert np.all(np.abs(d - 1_000_000) <= 50_000), (d.min(), d.max())
    assert np.all(np.abs(ts[20:] - t_exact[20:]) < 10_000_000)  # within the resolution of the exact times
