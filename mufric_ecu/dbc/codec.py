"""njit decode/encode over the layout tables (see ``layout.py``) and the frame buffer (``canio/frames.py``).

Decoding checks each frame as a production parser does (length, E2E CRC, alive
counter with the +1/-1 debounce, see docs/references.md) and writes the
values of accepted frames into preallocated arrays: the latest value per slot
(``decode_frames``, the hot path; a value's age is its message's last receive
time) or one row per frame (``decode_rows``, for tools). A value whose raw pattern
the DBC marks as "not available" becomes NaN and is counted. Nothing here
allocates or raises.

All counters live in one int64 array, the codec state (``new_codec_state``): one
row per message (``MS_*`` columns), then one row of global counters (``ST_*``). One
array instead of several keeps the Python->numba call cheap (each array argument
costs a boxing step, see field-facts.md).
"""

import math

import numpy as np

from ..canio.frames import (
    CAN_EFF_FLAG,
    CAN_EFF_MASK,
    CAN_ERR_FLAG,
    CAN_RTR_FLAG,
    CAN_SFF_MASK,
    CANFD_BRS,
    CANFD_FDF,
    OFF_DATA,
    OFF_FLAGS,
    OFF_LEN,
)
from ..jit import flat, njit
from .e2e import e2e_p5_check, e2e_p5_protect
from .layout import (
    E2E_FORD_SUM,
    E2E_P5,
    INTCONV_EXACT,
    INTCONV_NONE,
    M_CNT_SIG,
    M_CS_SIG,
    M_DATAID,
    M_E2E,
    M_FLAGS,
    M_ID,
    M_LEN,
    M_NSIG,
    M_PERIOD_NS,
    M_SIG0,
    M_STILL_PERIOD_NS,
    M_TIMEOUT_NS,
    MF_EXT,
    MF_FD,
    MF_ON_CHANGE,
    SIG_BE,
    SIG_C,
    SIG_FLOAT,
    SIG_INTCONV,
    SIG_K,
    SIG_LEN,
    SIG_NA0,
    SIG_NA1,
    SIG_NNA,
    SIG_OFFSET,
    SIG_POS,
    SIG_RAW_HI,
    SIG_RAW_LO,
    SIG_SCALE,
    SIG_SIGNED,
    SIG_SLOT,
)

# codec state, message rows: receive side, then the transmit counter
# (MS_RES_NS: the shortest non-zero receive interval seen, the receive times' resolution: a trace with 10 ms
# timestamps stamps ten 1 kHz frames alike)
(MS_LAST_T_NS, MS_RX, MS_LAST_CNT, MS_CNT_FAIL, MS_CNT_ERR, MS_CRC_ERR, MS_LEN_ERR, MS_REJECTED, MS_TX_CNT,
 MS_SAMPLE_T_NS, MS_PERIOD_AVG_NS, MS_RATE_N, MS_RATE_BAD, MS_RATE_T0, MS_RES_NS) = range(15)
CODEC_STATE_COLS = 15
# codec state, last row: frames seen, frames not decoded by cause, encoder events
CS_FRAMES, CS_UNKNOWN_ID, CS_ERROR_FRAMES, CS_RTR, CS_NA_VALUES, CS_ENC_NAN, CS_ENC_CLAMPED = range(7)

# Production rule (opendbc): a message is rejected while its counter has failed this often
# (+1 per bad counter, -1 per good one).
MAX_BAD_COUNTER = 5
ENC_OK, ENC_NAN, ENC_CLAMPED = 0, 1, 2
NEVER = np.iinfo(np.int64).min
# Sample clock: the receive-time error's share taken per frame, and the error (in periods) that restarts it
SAMPLE_CLOCK_SHIFT = 5  # 1/32: bus jitter of sigma gives sample-time steps of ~sigma/23
SAMPLE_CLOCK_RESTART = 4
# Declared vs measured rate: frames counted over windows of RATE_MIN_N declared periods, at least
# RATE_WINDOW_MIN_NS (so that 10 ms timestamps, which bunch ten 1 kHz frames on one stamp, err by at most a
# tenth); the window's mean period judged against the declared one: beyond RATE_TOL either way the message's
# rate is not the profile's, and time constants derived from the declared rate would be wrong (a 100 Hz
# message read as 1 kHz: dt ten times too short). An interval beyond RATE_GAP timeouts is a silence (its
# inputs time out, reported as missing), not a rate: the window restarts after it (a message ten times slower
# than declared comes at about one timeout: it is judged; a 0.7 s capture gap is not; two silences in a row
# with no frame between are a rate far below the declared one: judged so at once).
RATE_GAP = 2
RATE_MIN_N = 32
RATE_WINDOW_MIN_NS = 100_000_000
RATE_TOL_NUM, RATE_TOL_DEN = 3, 2  # 1.5


def new_codec_state(n_messages: int) -> np.ndarray:
    st = np.zeros((n_messages + 1, CODEC_STATE_COLS), dtype=np.int64)
    st[:n_messages, MS_LAST_CNT] = -1
    st[:n_messages, MS_LAST_T_NS] = NEVER
    st[:n_messages, MS_SAMPLE_T_NS] = NEVER
    return st


def stats_of(cstate: np.ndarray) -> np.ndarray:
    """The global counters row (a view)."""
    return cstate[-1]


U64_ONE = np.uint64(1)
U64_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
INT_SCALE_LIMIT = 2**62  # |raw * scale| below this is exact in int64


@njit
def _mask(n):
    if n >= 64:
        return U64_ALL
    return (U64_ONE << np.uint64(n)) - U64_ONE


@njit(inline="always")
def bits_extract(buf, base, pos, length, be):
    """Raw bits of one signal as uint64 from the frame at ``buf[base:]`` (``pos`` as in layout.py)."""
    raw = np.uint64(0)
    got = 0
    p = pos
    while got < length:
        byte = np.uint64(buf[base + OFF_DATA + (p >> 3)])
        if be:
            avail = 8 - (p & 7)
            take = min(avail, length - got)
            chunk = (byte >> np.uint64(avail - take)) & _mask(take)
            raw = (raw << np.uint64(take)) | chunk
        else:
            bit = p & 7
            take = min(8 - bit, length - got)
            chunk = (byte >> np.uint64(bit)) & _mask(take)
            raw = raw | (chunk << np.uint64(got))
        got += take
        p += take
    return raw


@njit(inline="always")
def bits_insert(buf, base, pos, length, be, raw):
    """Write the low ``length`` bits of ``raw`` (uint64) into one signal's place."""
    if not be and (pos | length) & 7 == 0:
        # whole bytes, little-endian (most of the product's own signals): no masks
        idx = base + OFF_DATA + (pos >> 3)
        for b in range(length >> 3):
            buf[idx + b] = np.uint8((raw >> np.uint64(8 * b)) & np.uint64(0xFF))
        return
    got = 0
    p = pos
    while got < length:
        idx = base + OFF_DATA + (p >> 3)
        byte = np.uint64(buf[idx])
        if be:
            avail = 8 - (p & 7)
            take = min(avail, length - got)
            shift = np.uint64(avail - take)
            chunk = (raw >> np.uint64(length - got - take)) & _mask(take)
            byte = (byte & ~(_mask(take) << shift)) | (chunk << shift)
        else:
            bit = p & 7
            take = min(8 - bit, length - got)
            chunk = (raw >> np.uint64(got)) & _mask(take)
            byte = (byte & ~(_mask(take) << np.uint64(bit))) | (chunk << np.uint64(bit))
        buf[idx] = np.uint8(byte & np.uint64(0xFF))
        got += take
        p += take


@njit
def f64_from_bits(u):
    sign = (u >> np.uint64(63)) & U64_ONE
    e = np.int64((u >> np.uint64(52)) & np.uint64(0x7FF))
    m = u & _mask(52)
    if e == 0x7FF:
        if m != 0:
            return np.nan
        return -np.inf if sign else np.inf
    if e == 0:
        v = math.ldexp(float(m), -1074)
    else:
        v = math.ldexp(float(m | (U64_ONE << np.uint64(52))), e - 1075)  # type: ignore[arg-type]  # np.int64 exponent
    return -v if sign else v


@njit
def f32_from_bits(u):
    sign = (u >> np.uint64(31)) & U64_ONE
    e = np.int64((u >> np.uint64(23)) & np.uint64(0xFF))
    m = u & _mask(23)
    if e == 0xFF:
        if m != 0:
            return np.nan
        return -np.inf if sign else np.inf
    if e == 0:
        v = math.ldexp(float(m), -149)
    else:
        v = math.ldexp(float(m | (U64_ONE << np.uint64(23))), e - 150)  # type: ignore[arg-type]  # np.int64 exponent
    return -v if sign else v


@njit
def f64_to_bits(v):
    if math.isnan(v):
        return np.uint64(0x7FF8000000000000)
    sign = np.uint64(1) if math.copysign(1.0, v) < 0 else np.uint64(0)
    a = abs(v)
    if math.isinf(a):
        return (sign << np.uint64(63)) | (np.uint64(0x7FF) << np.uint64(52))
    if a == 0.0:
        return sign << np.uint64(63)
    mant, ex = math.frexp(a)
    e = ex + 1022
    if e <= 0:
        return (sign << np.uint64(63)) | np.uint64(math.ldexp(a, 1074))
    m = np.uint64(math.ldexp(mant, 53)) & _mask(52)
    return (sign << np.uint64(63)) | (np.uint64(e) << np.uint64(52)) | m


@njit
def f32_to_bits(v):
    if math.isnan(v):
        return np.uint64(0x7FC00000)
    f = float(np.float32(v))  # round to single precision first, as a float32 signal does
    sign = np.uint64(1) if math.copysign(1.0, f) < 0 else np.uint64(0)
    a = abs(f)
    if math.isinf(a):
        return (sign << np.uint64(31)) | (np.uint64(0xFF) << np.uint64(23))
    if a == 0.0:
        return sign << np.uint64(31)
    mant, ex = math.frexp(a)
    e = ex + 126
    if e <= 0:
        return (sign << np.uint64(31)) | np.uint64(math.ldexp(a, 149))
    m = np.uint64(math.ldexp(mant, 24)) & _mask(23)
    return (sign << np.uint64(31)) | (np.uint64(e) << np.uint64(23)) | m


@njit
def raw_to_value(raw, length, fw, signed, nna, na0, na1, mode, scale, offset, k, c):
    """(ok, value) of a signal's raw bits; ok is False for a 'not available' raw value.

    Scalars only: an njit helper called per signal that takes arrays pays an NRT
    incref/decref per array and call (measured here: about 5x the rest of its cost).
    """
    if fw == 32:
        return True, _convert(f32_from_bits(raw) * scale + offset, k, c)
    if fw == 64:
        return True, _convert(f64_from_bits(raw) * scale + offset, k, c)
    if signed:
        if length < 64 and (raw >> np.uint64(length - 1)) & U64_ONE:
            r = np.int64(raw | ~_mask(length))  # sign-extend
        else:
            r = np.int64(raw)
    else:
        if raw > np.uint64(0x7FFFFFFFFFFFFFFF):
            # beyond int64: float arithmetic (cantools' exact big-integer result may differ in the last bit)
            return True, _convert(float(raw) * scale + offset, k, c)
        r = np.int64(raw)
    if (nna > 0 and r == na0) or (nna > 1 and r == na1):
        return False, np.nan
    if mode != INTCONV_NONE:
        # integer scale: exact integer product (and sum), one rounding to float, as cantools
        si = np.int64(scale)
        if abs(r) <= INT_SCALE_LIMIT // max(abs(si), 1):  # type: ignore[operator]  # max of np.int64 and int
            if mode == INTCONV_EXACT:
                return True, _convert(float(r * si + np.int64(offset)), k, c)
            return True, _convert(float(r * si) + offset, k, c)
    return True, _convert(float(r) * scale + offset, k, c)


@njit
def _convert(v, k, c):
    """Unit conversion after DBC scaling (profile ``k``, ``c``); skipped when it is the identity."""
    if k != 1.0 or c != 0.0:
        return v * k + c
    return v


@njit(inline="always")
def signal_decode(buf, base, s, sig_i, sig_f):
    """(ok, value) of signal row ``s`` in the frame at ``buf[base:]`` (inlined: see raw_to_value)."""
    raw = bits_extract(buf, base, sig_i[s, SIG_POS], sig_i[s, SIG_LEN], sig_i[s, SIG_BE])
    return raw_to_value(raw, sig_i[s, SIG_LEN], sig_i[s, SIG_FLOAT], sig_i[s, SIG_SIGNED], sig_i[s, SIG_NNA],
                        sig_i[s, SIG_NA0], sig_i[s, SIG_NA1], sig_i[s, SIG_INTCONV], sig_f[s, SIG_SCALE],
                        sig_f[s, SIG_OFFSET], sig_f[s, SIG_K], sig_f[s, SIG_C])


@njit
def frame_id_word(buf, base):
    """``can_id`` with its flag bits (little-endian u32 at the start of the frame)."""
    return (np.int64(buf[base]) | (np.int64(buf[base + 1]) << 8) | (np.int64(buf[base + 2]) << 16)
            | (np.int64(buf[base + 3]) << 24))


@njit
def frame_message(cid, msg_i):
    """Message row of a frame by its ``can_id`` word, or -1."""
    ext = (cid & CAN_EFF_FLAG) != 0
    if ext:
        ident = cid & CAN_EFF_MASK
    else:
        ident = cid & CAN_SFF_MASK
    for m in range(msg_i.shape[0]):
        if msg_i[m, M_ID] == ident and ((msg_i[m, M_FLAGS] & MF_EXT) != 0) == ext:
            return m
    return -1


@njit
def frame_accept(buf, base, t_ns, sig_i, sig_f, msg_i, cstate):
    """Validate the frame at ``buf[base:]``; message row if accepted, else -1 (with the cause counted)."""
    top = cstate.shape[0] - 1  # the global counters row
    cstate[top, CS_FRAMES] += 1
    cid = frame_id_word(buf, base)
    if cid & CAN_ERR_FLAG:
        cstate[top, CS_ERROR_FRAMES] += 1
        return -1
    if cid & CAN_RTR_FLAG:
        cstate[top, CS_RTR] += 1
        return -1
    m = frame_message(cid, msg_i)
    if m < 0:
        cstate[top, CS_UNKNOWN_ID] += 1
        return -1
    length = msg_i[m, M_LEN]
    if np.int64(buf[base + OFF_LEN]) < length:
        cstate[m, MS_LEN_ERR] += 1
        cstate[m, MS_REJECTED] += 1
        return -1
    kind = msg_i[m, M_E2E]
    if kind == E2E_P5 and not e2e_p5_check(buf, base + OFF_DATA, length, msg_i[m, M_DATAID]):
        cstate[m, MS_CRC_ERR] += 1
        cstate[m, MS_REJECTED] += 1
        return -1
    if kind == E2E_FORD_SUM:
        cs = msg_i[m, M_CS_SIG]
        stored = np.int64(bits_extract(buf, base, sig_i[cs, SIG_POS], sig_i[cs, SIG_LEN], sig_i[cs, SIG_BE]))
        if stored != ford_sum_checksum(buf, base, m, sig_i, msg_i):
            cstate[m, MS_CRC_ERR] += 1
            cstate[m, MS_REJECTED] += 1
            return -1
    cs = msg_i[m, M_CNT_SIG]
    periods = np.int64(0)  # frames since the last one by the counter; 0: unknown
    if cs >= 0:
        cnt = np.int64(bits_extract(buf, base, sig_i[cs, SIG_POS], sig_i[cs, SIG_LEN], sig_i[cs, SIG_BE]))
        last = cstate[m, MS_LAST_CNT]
        if last >= 0:
            modulus = np.int64(1) << sig_i[cs, SIG_LEN]
            periods = (cnt - last) % modulus
            if (last + 1) % modulus != cnt:
                cstate[m, MS_CNT_ERR] += 1
                cstate[m, MS_CNT_FAIL] = min(cstate[m, MS_CNT_FAIL] + 1, MAX_BAD_COUNTER)
            elif cstate[m, MS_CNT_FAIL] > 0:
                cstate[m, MS_CNT_FAIL] -= 1
        cstate[m, MS_LAST_CNT] = cnt
        if cstate[m, MS_CNT_FAIL] >= MAX_BAD_COUNTER:
            cstate[m, MS_REJECTED] += 1
            return -1
    on_change = (msg_i[m, M_FLAGS] & MF_ON_CHANGE) != 0
    rate_update(cstate, m, t_ns, msg_i[m, M_PERIOD_NS], msg_i[m, M_TIMEOUT_NS], msg_i[m, M_STILL_PERIOD_NS], on_change)
    last_t = cstate[m, MS_LAST_T_NS]
    if last_t != NEVER and t_ns > last_t and (cstate[m, MS_RES_NS] == 0 or t_ns - last_t < cstate[m, MS_RES_NS]):
        cstate[m, MS_RES_NS] = t_ns - last_t
    cstate[m, MS_LAST_T_NS] = t_ns
    cstate[m, MS_RX] += 1
    # an on-change message's sends are no clock: its sample time is its receive time
    sample_clock_update(cstate, m, t_ns, periods, 0 if on_change else msg_i[m, M_PERIOD_NS])
    return m


@njit
def sample_clock_update(cstate, m, t_ns, periods, period_ns):
    """The accepted frame's sample time (``cstate[m, MS_SAMPLE_T_NS]``), free of bus jitter.

    Receive times carry the bus's arbitration delays and the receiver's scheduling: differentiated
    directly (the gyro rates), 0.1 ms of jitter on a 1 ms period is 10 % of noise. A sender
    samples on its own clock, so the sample time advances by ``periods`` nominal periods (from
    the alive counter; without one, the receive interval rounded, at least one), corrected by
    1/32 of the receive-time error so that it follows the sender's clock drift and the mean
    latency. It restarts at the receive time on the first frame, with no period configured, and
    when the error reaches SAMPLE_CLOCK_RESTART periods (a gap, a stalled sender, a clock jump).
    Receive times coarser than the period (at least two: 10 ms timestamps on a 1 kHz message, a sawtooth error
    of up to ten periods) count in their resolution instead: the restart at SAMPLE_CLOCK_RESTART resolutions, the
    correction period / resolution times smaller (the sawtooth would otherwise move dt by a third of a period).
    """
    ts = cstate[m, MS_SAMPLE_T_NS]
    if period_ns <= 0 or ts == NEVER:
        cstate[m, MS_SAMPLE_T_NS] = t_ns
        return
    if periods <= 0:
        periods = max((t_ns - ts + period_ns // 2) // period_ns, np.int64(1))
    pred = ts + periods * period_ns
    err = t_ns - pred
    res = cstate[m, MS_RES_NS]
    q = res if res >= 2 * period_ns else period_ns  # coarse only when clearly so (not a jittered interval)
    if abs(err) >= SAMPLE_CLOCK_RESTART * q:
        cstate[m, MS_SAMPLE_T_NS] = t_ns
    else:
        cstate[m, MS_SAMPLE_T_NS] = pred + ((err * period_ns // q) >> SAMPLE_CLOCK_SHIFT)


@njit(inline="always")
def rate_update(cstate, m, t_ns, period_ns, timeout_ns, still_period_ns, on_change=False):
    """The accepted frame's receive interval into its message's rate estimate (MS_PERIOD_AVG_NS) and verdict
    (MS_RATE_BAD: 1 while the measured period is off the declared one by more than RATE_TOL either way).
    ``still_period_ns`` > 0: the message may also come at that period (a wheel-speed message at standstill):
    an interval within RATE_TOL of it is legal, a silence neither judged nor counted. ``on_change``: the
    declared period is a heartbeat (sends on change come between): only slower than it is off."""
    if period_ns <= 0:
        return
    last = cstate[m, MS_LAST_T_NS]
    if last == NEVER or t_ns < last:
        cstate[m, MS_RATE_T0] = t_ns  # the first frame, or time went back: a new window
        cstate[m, MS_RATE_N] = 0
        return
    gap = t_ns - last
    if still_period_ns > 0 and gap * RATE_TOL_NUM > still_period_ns * RATE_TOL_DEN and \
            gap * RATE_TOL_DEN < still_period_ns * RATE_TOL_NUM:
        cstate[m, MS_RATE_BAD] = 0  # its declared slow rate: a new window when it speeds up again
        cstate[m, MS_RATE_T0] = t_ns
        cstate[m, MS_RATE_N] = 0
        return
    if timeout_ns > 0 and gap > RATE_GAP * timeout_ns:
        # a silence: a new window; two in a row (no frame between) is no capture gap but a rate far below
        # the declared one, which no window would ever close on
        if cstate[m, MS_RATE_N] == -1 and cstate[m, MS_RATE_T0] == last:
            cstate[m, MS_RATE_BAD] = 1
        cstate[m, MS_RATE_T0] = t_ns
        cstate[m, MS_RATE_N] = -1  # the window opened after a silence (not after a first frame)
        return
    n = max(cstate[m, MS_RATE_N], 0) + 1
    span = t_ns - cstate[m, MS_RATE_T0]
    if span < max(RATE_MIN_N * period_ns, RATE_WINDOW_MIN_NS):
        cstate[m, MS_RATE_N] = n
        return
    avg = span // n
    cstate[m, MS_PERIOD_AVG_NS] = avg
    slow = avg * RATE_TOL_DEN > RATE_TOL_NUM * period_ns
    fast = not on_change and avg * RATE_TOL_NUM < RATE_TOL_DEN * period_ns
    cstate[m, MS_RATE_BAD] = 1 if (slow or fast) else 0
    cstate[m, MS_RATE_T0] = t_ns
    cstate[m, MS_RATE_N] = 0


@njit
def ford_sum_checksum(buf, base, m, sig_i, msg_i):
    """Ford's checksum (checked on every frame of 0x91 and 0x92 in the shared Fusion logs):
    0xFF minus the sum, over every other signal of the message, of its raw value's low and high byte."""
    cs = msg_i[m, M_CS_SIG]
    total = np.int64(0)
    for s in range(msg_i[m, M_SIG0], msg_i[m, M_SIG0] + msg_i[m, M_NSIG]):
        if s == cs:
            continue
        raw = np.int64(bits_extract(buf, base, sig_i[s, SIG_POS], sig_i[s, SIG_LEN], sig_i[s, SIG_BE]) & _mask(16))
        total += (raw & 0xFF) + (raw >> 8)
    return (0xFF - total) & 0xFF


@njit
def decode_frames(frames, t_ns, n, sig_i, sig_f, msg_i, values, cstate):
    """Hot path: decode ``n`` frames into the latest value per slot (NaN: not available).

    Returns the number of frames accepted.
    """
    buf = flat(frames)  # flat view: rows are addressed by offset, no per-frame view objects
    width = frames.shape[1]
    accepted = 0
    for i in range(n):
        if decode_frame(buf, i * width, t_ns[i], sig_i, sig_f, msg_i, values, cstate) >= 0:
            accepted += 1
    return accepted


@njit
def decode_frame(buf, base, t_ns, sig_i, sig_f, msg_i, values, cstate):
    """Decode the frame at ``buf[base:]`` into its slots; its message row if accepted, else -1."""
    m = frame_accept(buf, base, t_ns, sig_i, sig_f, msg_i, cstate)
    if m < 0:
        return m
    top = cstate.shape[0] - 1
    for s in range(msg_i[m, M_SIG0], msg_i[m, M_SIG0] + msg_i[m, M_NSIG]):
        slot = sig_i[s, SIG_SLOT]
        if slot < 0:
            continue
        ok, v = signal_decode(buf, base, s, sig_i, sig_f)
        values[slot] = v
        if not ok:
            cstate[top, CS_NA_VALUES] += 1
    return m


@njit
def decode_rows(frames, t_ns, n, sig_i, sig_f, msg_i, rows, row_msg, cstate):
    """Tools path: one output row per frame (NaN where the frame carries no value for a slot).

    ``row_msg[i]`` is the accepted message row of frame i, or -1.
    """
    top = cstate.shape[0] - 1
    buf = flat(frames)
    width = frames.shape[1]
    for i in range(n):
        base = i * width
        for j in range(rows.shape[1]):
            rows[i, j] = np.nan
        m = frame_accept(buf, base, t_ns[i], sig_i, sig_f, msg_i, cstate)
        row_msg[i] = m
        if m < 0:
            continue
        for s in range(msg_i[m, M_SIG0], msg_i[m, M_SIG0] + msg_i[m, M_NSIG]):
            slot = sig_i[s, SIG_SLOT]
            if slot < 0:
                continue
            ok, v = signal_decode(buf, base, s, sig_i, sig_f)
            if ok:
                rows[i, slot] = v
            else:
                cstate[top, CS_NA_VALUES] += 1


@njit(inline="always")
def value_to_raw(v, length, fw, signed, nna, na0, scale, offset, k, c, lo, hi):
    """(raw bits as uint64, event) for physical value ``v`` of a signal (scalars only, see raw_to_value).

    NaN becomes the signal's 'not available' raw value (0 where it has none), event
    ENC_NAN; out-of-range values are clamped to the raw range [lo, hi], event
    ENC_CLAMPED. Rounding is half-to-even, as cantools'.
    """
    if fw == 0 and math.isnan(v):
        # Note: numba compiled `a if c else 0` here into a much slower path (measured 10x); statements instead.
        r = np.int64(0)
        if nna > 0:
            r = na0
        return np.uint64(r) & _mask(length), ENC_NAN
    if k != 1.0 or c != 0.0:
        v = (v - c) / k
    x = (v - offset) / scale
    if fw == 32:
        return f32_to_bits(x), ENC_OK
    if fw == 64:
        return f64_to_bits(x), ENC_OK
    x = np.rint(x)
    event = ENC_OK
    if x < lo:
        event = ENC_CLAMPED
        x = lo
    elif x > hi:
        event = ENC_CLAMPED
        x = hi
    if signed:
        return np.uint64(np.int64(x)) & _mask(length), event
    return np.uint64(x) & _mask(length), event


@njit(inline="always")
def signal_raw(v, s, sig_i, sig_f):
    """value_to_raw for signal row ``s`` (inlined: see raw_to_value)."""
    return value_to_raw(v, sig_i[s, SIG_LEN], sig_i[s, SIG_FLOAT], sig_i[s, SIG_SIGNED], sig_i[s, SIG_NNA],
                        sig_i[s, SIG_NA0], sig_f[s, SIG_SCALE], sig_f[s, SIG_OFFSET], sig_f[s, SIG_K], sig_f[s, SIG_C],
                        sig_f[s, SIG_RAW_LO], sig_f[s, SIG_RAW_HI])


@njit
def encode_message(m, values, sig_i, sig_f, msg_i, frames, i, cstate):
    """Fill row ``i`` of ``frames`` (a frame buffer) with message row ``m``: signals from ``values``
    by slot, the alive counter from ``cstate[m, MS_TX_CNT]`` (then advanced), E2E CRC last."""
    buf = flat(frames)
    width = frames.shape[1]
    base = i * width
    message_encode(m, values, sig_i, sig_f, msg_i, buf, base, width, cstate)


@njit(inline="always")
def message_encode(m, values, sig_i, sig_f, msg_i, buf, base, width, cstate):
    """``encode_message`` on the flat frame buffer."""
    top = cstate.shape[0] - 1
    length = msg_i[m, M_LEN]
    for j in range(width):
        buf[base + j] = 0
    ident = msg_i[m, M_ID]
    flags = msg_i[m, M_FLAGS]
    cid = ident
    if flags & MF_EXT:
        cid |= CAN_EFF_FLAG
    buf[base] = cid & 0xFF
    buf[base + 1] = (cid >> 8) & 0xFF
    buf[base + 2] = (cid >> 16) & 0xFF
    buf[base + 3] = (cid >> 24) & 0xFF
    buf[base + OFF_LEN] = length
    if flags & MF_FD:
        buf[base + OFF_FLAGS] = CANFD_FDF | CANFD_BRS
    cs = msg_i[m, M_CNT_SIG]
    for s in range(msg_i[m, M_SIG0], msg_i[m, M_SIG0] + msg_i[m, M_NSIG]):
        if s == cs:
            raw = np.uint64(cstate[m, MS_TX_CNT]) & _mask(sig_i[s, SIG_LEN])
        else:
            slot = sig_i[s, SIG_SLOT]
            if slot < 0:
                continue
            raw, event = signal_raw(values[slot], s, sig_i, sig_f)
            if event == ENC_NAN:
                cstate[top, CS_ENC_NAN] += 1
            elif event == ENC_CLAMPED:
                cstate[top, CS_ENC_CLAMPED] += 1
        bits_insert(buf, base, sig_i[s, SIG_POS], sig_i[s, SIG_LEN], sig_i[s, SIG_BE], raw)
    if cs >= 0:
        cstate[m, MS_TX_CNT] = (cstate[m, MS_TX_CNT] + 1) % (np.int64(1) << sig_i[cs, SIG_LEN])
    if msg_i[m, M_E2E] == E2E_P5:
        e2e_p5_protect(buf, base + OFF_DATA, length, msg_i[m, M_DATAID])
    elif msg_i[m, M_E2E] == E2E_FORD_SUM:
        cs = msg_i[m, M_CS_SIG]
        bits_insert(buf, base, sig_i[cs, SIG_POS], sig_i[cs, SIG_LEN], sig_i[cs, SIG_BE],
                    np.uint64(ford_sum_checksum(buf, base, m, sig_i, msg_i)))


@njit
def encode_frames(first, n, values, sig_i, sig_f, msg_i, frames, cstate):
    """Encode message rows ``first .. first + n - 1`` into ``frames[:n]``."""
    buf = flat(frames)
    width = frames.shape[1]
    for i in range(n):
        message_encode(first + i, values, sig_i, sig_f, msg_i, buf, i * width, width, cstate)
