"""cantools messages flattened into numpy layout tables for the njit codec.

Built once at start-up. Three tables, each row one signal or one message, columns
named by the index constants below:

* ``sig_i`` (int64): message row, bit position, length, byte order, signedness,
  float width, target slot, not-available raw values, integer-scaling flag;
* ``sig_f`` (float64): DBC scale and offset, then the unit conversion ``k``, ``c``
  applied after DBC scaling (``value = (raw * scale + offset) * k + c``), then the
  physical range of the field, then its raw range (as floats, for clamping on encode);
* ``msg_i`` (int64): frame ID, length, flags, E2E profile and data ID, counter
  signal row, timeout, the contiguous range of its signal rows, checksum signal row
  and nominal period (for the sample clock, codec.sample_clock_update).

Bit positions: a little-endian signal stores its least significant bit's index
(byte * 8 + bit, cantools' ``start``); a big-endian one stores its most
significant bit as a "linear big-endian" index (byte * 8 + 7 - bit), so that its
bits run upwards from there, MSB first.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import DbcError

# sig_i columns
SIG_MSG, SIG_POS, SIG_LEN, SIG_BE, SIG_SIGNED, SIG_FLOAT, SIG_SLOT, SIG_NNA, SIG_NA0, SIG_NA1, SIG_INTCONV = range(11)
SIG_I_COLS = 11
# sig_f columns
SIG_SCALE, SIG_OFFSET, SIG_K, SIG_C, SIG_MIN, SIG_MAX, SIG_RAW_LO, SIG_RAW_HI = range(8)
SIG_F_COLS = 8
# msg_i columns
# M_STILL_PERIOD_NS: the period the message may slow to while the car stands (0: none)
(M_ID, M_LEN, M_FLAGS, M_E2E, M_DATAID, M_CNT_SIG, M_TIMEOUT_NS, M_SIG0, M_NSIG, M_CS_SIG, M_PERIOD_NS,
 M_STILL_PERIOD_NS) = range(12)
MSG_I_COLS = 12
# M_E2E kinds: protection checked on receive and filled on send
E2E_NONE = 0
E2E_FORD_SUM = 2  # Ford: checksum = 0xFF - sum over the other signals of (raw low byte + raw high byte)
E2E_P5 = 5  # AUTOSAR E2E profile 5

# M_FLAGS bits
MF_FD = 1
MF_EXT = 2
MF_BRS = 4
MF_ON_CHANGE = 8  # also sent whenever a value changes: its rate is a heartbeat, the slowest it comes

# Names of DBC value-table entries that mean "no valid value" (Ford: Faulty, NoDataExists,
# Fault, Unknown; mufric: SNA). Not "invalid": a status enumeration's INVALID is a value.
_NA_WORDS = ("sna", "fault", "nodata", "unknown", "notavail")


@dataclass(frozen=True)
class SignalEntry:
    """One signal to decode/encode: where it goes (slot) and its unit conversion."""

    signal: object  # cantools Signal
    slot: int  # -1: decoded for the message's own use (counter), not stored
    k: float = 1.0
    c: float = 0.0


@dataclass(frozen=True)
class MessageEntry:
    message: object  # cantools Message
    signals: tuple  # of SignalEntry
    counter: object = None  # cantools Signal or None
    e2e_profile: int = 0  # E2E_NONE, E2E_FORD_SUM (needs ``checksum``) or E2E_P5
    data_id: int = 0
    timeout_ns: int = 0
    source: str = "DBC"
    checksum: object = None  # cantools Signal holding a non-AUTOSAR checksum (E2E_FORD_SUM)
    fd: bool | None = None  # frame format override (profile ``frame:``); None = the DBC's
    period_ns: int = 0  # nominal send period (profile rate); 0: no sample clock, sample time = receive time
    still_period_ns: int = 0  # the period it may slow to while the car stands (profile standstill_rate_hz)
    on_change: bool = False  # sent on change besides its heartbeat period_ns (profile on_change)


@dataclass
class Layout:
    sig_i: np.ndarray
    sig_f: np.ndarray
    msg_i: np.ndarray
    message_names: list
    signal_names: list  # per sig row: "Message.Signal"
    n_slots: int
    slot_of: dict = field(default_factory=dict)  # "Message.Signal" -> slot

    @property
    def frame_ids(self) -> list:
        return [int(x) for x in self.msg_i[:, M_ID]]

    def message_row(self, name_or_id) -> int:
        if isinstance(name_or_id, str):
            return self.message_names.index(name_or_id)
        return self.frame_ids.index(int(name_or_id))


def na_raw_values(signal) -> list:
    """Raw values a DBC value table marks as 'not available' (at most two are used)."""
    out = []
    for raw, label in (signal.choices or {}).items():
        word = str(label).lower().replace("_", "").replace(" ", "")
        if any(w in word for w in _NA_WORDS):
            out.append(int(raw))
    return out[:2]


def bit_position(signal) -> int:
    if signal.byte_order == "little_endian":
        return signal.start
    return (signal.start // 8) * 8 + 7 - (signal.start % 8)


def occupied_bits(signal) -> set:
    """Payload bit indices (byte * 8 + bit) a signal covers, for overlap checks."""
    pos = bit_position(signal)
    if signal.byte_order == "little_endian":
        return set(range(pos, pos + signal.length))
    return {(b // 8) * 8 + 7 - (b % 8) for b in range(pos, pos + signal.length)}


def _check_signal(sig, msg, source):
    if sig.multiplexer_ids or sig.is_multiplexer:
        raise DbcError(f"{source}: signal {msg.name}.{sig.name} is multiplexed; "
                       "the codec does not support multiplexing")
    if sig.length > 64 or sig.length < 1:
        raise DbcError(f"{source}: signal {msg.name}.{sig.name} has length {sig.length}")
    if sig.is_float and sig.length not in (32, 64):
        raise DbcError(f"{source}: float signal {msg.name}.{sig.name} has length {sig.length}")


INTCONV_NONE, INTCONV_EXACT, INTCONV_INT_SCALE = 0, 1, 2


def _integer_conversion(sig) -> int:
    """How cantools scales a signal, so that the codec rounds exactly as it does.

    EXACT: integer scale and offset (LinearIntegerConversion), exact integer arithmetic;
    INT_SCALE: an ``int`` scale with a float offset: ``raw * scale`` exact, then one float add;
    NONE: float arithmetic throughout.
    """
    if sig.is_float or abs(sig.scale) >= 2**31:
        return INTCONV_NONE
    if float(sig.scale).is_integer() and float(sig.offset).is_integer() and abs(sig.offset) < 2**62:
        return INTCONV_EXACT
    if isinstance(sig.conversion.scale, int):
        return INTCONV_INT_SCALE
    return INTCONV_NONE


def _raw_range(sig):
    if sig.is_float:
        return -np.inf, np.inf
    if sig.is_signed:
        return -(2 ** (sig.length - 1)), 2 ** (sig.length - 1) - 1
    return 0, 2**sig.length - 1


def build_layout(entries: list) -> Layout:
    """Flatten message entries (each with its signals) into the codec's tables."""
    sig_rows: list[list[int]] = []
    sigf_rows, msg_rows, sig_names, msg_names = [], [], [], []
    slot_of = {}
    for m_row, e in enumerate(entries):
        msg = e.message
        first = len(sig_rows)
        sigs = list(e.signals)
        if e.counter is not None and all(se.signal is not e.counter for se in sigs):
            sigs.append(SignalEntry(e.counter, -1))
        if e.e2e_profile == E2E_FORD_SUM:
            if e.checksum is None:
                raise DbcError(f"{e.source}: message {msg.name}: the Ford sum checksum needs its checksum signal")
            # the checksum covers every signal of the message: decode the unmapped ones for it alone
            have = {id(se.signal) for se in sigs}
            sigs += [SignalEntry(s, -1) for s in msg.signals if id(s) not in have]
        cnt_row = -1
        cs_row = -1
        for se in sigs:
            sig = se.signal
            _check_signal(sig, msg, e.source)
            na = na_raw_values(sig)
            lo, hi = _raw_range(sig)
            if sig.is_float:
                pmin, pmax = -np.inf, np.inf
            else:
                a = lo * sig.scale + sig.offset
                b = hi * sig.scale + sig.offset
                pmin, pmax = (min(a, b) * se.k + se.c, max(a, b) * se.k + se.c)
                pmin, pmax = min(pmin, pmax), max(pmin, pmax)
            if sig is e.counter:
                cnt_row = len(sig_rows)
            if e.checksum is not None and sig is e.checksum:
                cs_row = len(sig_rows)
            sig_rows.append([m_row, bit_position(sig), sig.length, int(sig.byte_order == "big_endian"),
                             int(sig.is_signed), sig.length if sig.is_float else 0, se.slot,
                             len(na), na[0] if na else 0, na[1] if len(na) > 1 else 0, int(_integer_conversion(sig))])
            sigf_rows.append([float(sig.scale), float(sig.offset), float(se.k), float(se.c), pmin, pmax,
                              float(lo), float(hi)])
            sig_names.append(f"{msg.name}.{sig.name}")
            if se.slot >= 0:
                slot_of[f"{msg.name}.{sig.name}"] = se.slot
        fd = msg.is_fd if e.fd is None else e.fd
        flags = ((MF_FD if fd else 0) | (MF_EXT if msg.is_extended_frame else 0) | (MF_BRS if fd else 0)
                 | (MF_ON_CHANGE if e.on_change else 0))
        if e.e2e_profile not in (E2E_NONE, E2E_FORD_SUM, E2E_P5):
            raise DbcError(f"{e.source}: message {msg.name}: E2E kind {e.e2e_profile} is not supported")
        if e.e2e_profile == 5 and msg.length < 4:
            raise DbcError(f"{e.source}: message {msg.name}: E2E profile 5 needs at least 4 bytes")
        msg_rows.append([msg.frame_id, msg.length, flags, e.e2e_profile, e.data_id, cnt_row, e.timeout_ns,
                         first, len(sig_rows) - first, cs_row, e.period_ns, e.still_period_ns])
        msg_names.append(msg.name)
    n_slots = max([r[SIG_SLOT] for r in sig_rows] + [-1]) + 1
    return Layout(
        sig_i=np.array(sig_rows, dtype=np.int64).reshape(-1, SIG_I_COLS),
        sig_f=np.array(sigf_rows, dtype=np.float64).reshape(-1, SIG_F_COLS),
        msg_i=np.array(msg_rows, dtype=np.int64).reshape(-1, MSG_I_COLS),
        message_names=msg_names,
        signal_names=sig_names,
        n_slots=n_slots,
        slot_of=slot_of,
    )


def e2e_of(message) -> tuple:
    """(profile, data_id) from the mufric DBC attributes, (0, 0) where absent."""
    attrs = message.dbc.attributes if message.dbc is not None else {}
    prof = attrs.get("MufricE2EProfile")
    did = attrs.get("MufricE2EDataID")
    return (int(prof.value) if prof is not None else 0, int(did.value) if did is not None else 0)


def counter_signal(message):
    """The message's alive counter signal by the mufric convention (named 'Counter')."""
    for s in message.signals:
        if s.name == "Counter":
            return s
    return None


def whole_messages_layout(messages: list, timeout_ns: int = 0, protect: bool = True) -> Layout:
    """Every signal of every message, one slot each in DBC order.

    With ``protect`` the mufric E2E attributes and counters apply; without, frames are decoded as they are.
    """
    entries, slot = [], 0
    for msg in messages:
        sigs = []
        for s in msg.signals:
            sigs.append(SignalEntry(s, slot))
            slot += 1
        prof, did = e2e_of(msg) if protect else (0, 0)
        cnt = counter_signal(msg) if protect else None
        entries.append(MessageEntry(msg, tuple(sigs), cnt, prof, did, timeout_ns))
    return build_layout(entries)
