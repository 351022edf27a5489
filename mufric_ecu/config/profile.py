"""Signal profiles: how any car's DBC feeds the estimator's logical inputs.

A profile (YAML, shipped in ``config/profiles/`` or any path) names its DBC files,
the messages it reads with their expected rates, and for every logical input
(``config/inputs.py``) a message and signal, or ``absent``. Units convert from the
DBC signal's unit (or the profile's ``unit:`` override) to the input's unit;
``sign: -1`` flips an axis; ``relative: true`` marks a steering-wheel angle that counts from its
power-on position (its offset is learned). Message timeouts derive from the rate: a message is
stale after ``timeout_periods`` missed periods.

Loading validates everything a running service would otherwise trip over later:
unknown message or signal, multiplexed signals, missing required inputs,
unconvertible units, two inputs mapped onto the same bits.
"""

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dbc.codec import RATE_GAP
from ..dbc.database import get_message, get_signal, load_dbc
from ..dbc.layout import (
    E2E_FORD_SUM,
    Layout,
    MessageEntry,
    SignalEntry,
    build_layout,
    counter_signal,
    e2e_of,
    occupied_bits,
)
from ..errors import ConfigError, DbcError
from ..resources import resolve
from .inputs import INPUT_INDEX, INPUTS, N_INPUTS
from .rates import RATES
from .units import conversion_factor
from .vehicle import Vehicle, load_vehicle
from .yamlio import LineDict, check_keys, load_yaml, number

DEFAULT_PROFILE = "native"
_TOP_KEYS = {"name", "description", "dbc", "messages", "inputs", "timeout_periods"}
_MSG_KEYS = {"rate_hz", "timeout_periods", "counter", "e2e", "checksum", "defaults", "frame", "standstill_rate_hz",
             "on_change"}
CHECKSUM_KINDS = {"ford_sum": E2E_FORD_SUM}
_IN_KEYS = {"message", "signal", "unit", "sign", "relative"}


@dataclass(frozen=True)
class InputMap:
    name: str
    message: str
    signal: str
    k: float
    c: float
    relative: bool = False  # a steering angle relative to power-on: its straight-ahead offset is learned


@dataclass(frozen=True)
class MessageSpec:
    name: str
    frame_id: int
    rate_hz: float
    timeout_ns: int
    counter: str | None
    e2e: int  # dbc.layout E2E_* kind
    defaults: tuple  # ((signal, value), ...) used when encoding
    checksum: str | None = None  # signal of a non-AUTOSAR checksum (e2e == E2E_FORD_SUM)
    fd: bool | None = None  # frame format: None = the DBC's VFrameFormat
    standstill_rate_hz: float = 0.0  # the rate it may slow to while the car stands (0: none)
    on_change: bool = False  # also sent whenever a value changes: rate_hz is its heartbeat, the slowest it comes

    @property
    def still_period_ns(self) -> int:
        return int(1e9 / self.standstill_rate_hz) if self.standstill_rate_hz else 0

    @property
    def still_timeout_ns(self) -> int:
        """How long a standstill value of this message stays valid: its timeout at the standstill rate."""
        return self.still_period_ns * self.timeout_ns // max(int(1e9 / self.rate_hz), 1)


@dataclass(frozen=True)
class Profile:
    name: str
    source: str
    sha256: str
    dbc_files: tuple
    messages: tuple  # MessageSpec
    inputs: tuple  # InputMap or None per logical input, in INPUTS order
    _db_messages: dict  # message name -> cantools Message

    @property
    def present(self) -> np.ndarray:
        return np.array([m is not None for m in self.inputs], dtype=np.bool_)

    @property
    def frame_ids(self) -> list:
        return [m.frame_id for m in self.messages]

    def message(self, name):
        return self._db_messages[name]

    @property
    def steer_relative(self) -> bool:
        """The steering-wheel angle counts from its power-on position (its offset is unknown until learned)."""
        return any(m is not None and m.relative for m in self.inputs)

    def slot_timeout_ns(self) -> np.ndarray:
        """Per logical input: its message's timeout (0 where absent)."""
        by_name = {m.name: m for m in self.messages}
        return np.array([by_name[i.message].timeout_ns if i else 0 for i in self.inputs], dtype=np.int64)

    def slot_still_timeout_ns(self) -> np.ndarray:
        """Per logical input: how long its standstill value stays valid where its message declares a
        standstill rate (0 elsewhere)."""
        by_name = {m.name: m for m in self.messages}
        return np.array([by_name[i.message].still_timeout_ns if i else 0 for i in self.inputs], dtype=np.int64)

    def slot_period_ns(self) -> np.ndarray:
        by_name = {m.name: m for m in self.messages}
        return np.array([int(1e9 / by_name[i.message].rate_hz) if i else 0 for i in self.inputs], dtype=np.int64)

    def layout(self, encode: bool = False) -> Layout:
        """Codec tables: inputs in slots 0..N_INPUTS-1; with ``encode`` the per-message defaults
        follow in further slots (see :meth:`default_values`)."""
        entries = []
        extra = N_INPUTS
        for spec in self.messages:
            msg = self._db_messages[spec.name]
            sigs = [SignalEntry(get_signal(msg, i.signal), INPUT_INDEX[i.name], i.k, i.c)
                    for i in self.inputs if i is not None and i.message == spec.name]
            if encode:
                for sname, _ in spec.defaults:
                    sigs.append(SignalEntry(get_signal(msg, sname), extra))
                    extra += 1
            counter = get_signal(msg, spec.counter) if spec.counter else None
            checksum = get_signal(msg, spec.checksum) if spec.checksum else None
            _, data_id = e2e_of(msg)
            entries.append(MessageEntry(msg, tuple(sigs), counter, spec.e2e, data_id, spec.timeout_ns, self.source,
                                        checksum, spec.fd, int(1e9 / spec.rate_hz), spec.still_period_ns,
                                        spec.on_change))
        return build_layout(entries)

    def default_values(self) -> np.ndarray:
        return np.array([v for spec in self.messages for _, v in spec.defaults], dtype=np.float64)


def _fail(d: LineDict, key, msg):
    raise ConfigError(f"{d.where(key)}: {msg}")


def _load_dbcs(d: LineDict, base: Path):
    entries = d["dbc"]
    if isinstance(entries, (str, LineDict)):
        entries = [entries]
    if not isinstance(entries, list) or not entries:
        _fail(d, "dbc", "'dbc' must name a DBC file or a list of them")
    out = []
    for e in entries:
        if isinstance(e, str):
            name, strict = e, True
        elif isinstance(e, LineDict):
            check_keys(e, {"file", "strict"}, required=("file",), what="dbc entry")
            name, strict = e["file"], bool(e.get("strict", True))
        else:
            _fail(d, "dbc", f"bad dbc entry {e!r}")
        try:
            out.append((str(name), load_dbc(name, strict=strict, relative_to=base)))
        except DbcError as exc:
            _fail(d, "dbc", str(exc))
    return out


def _find_message(dbcs, name, d, key):
    found = []
    for fname, db in dbcs:
        try:
            found.append((fname, get_message(db, name)))
        except DbcError:
            pass
    if not found:
        _fail(d, key, f"unknown message {name!r} (not in {', '.join(f for f, _ in dbcs)})")
    # Several DBCs may define the same ID differently (Ford): the first listed wins.
    return found[0][1]


def load_profile(name_or_path: str | Path = DEFAULT_PROFILE, vehicle: Vehicle | None = None) -> Profile:
    path = resolve("profiles", name_or_path)
    vehicle = vehicle or load_vehicle()
    d = load_yaml(path)
    check_keys(d, _TOP_KEYS, required=("name", "dbc", "messages", "inputs"), what="profile")
    dbcs = _load_dbcs(d, path.parent)
    default_periods = number(d, "timeout_periods", 1, 1000, default=RATES.timeout_periods, integer=True)

    msgs_d = d["messages"]
    if not isinstance(msgs_d, LineDict) or not msgs_d:
        _fail(d, "messages", "'messages' must map message names to {rate_hz: ...}")
    specs, db_messages = [], {}
    for mname, md in msgs_d.items():
        if not isinstance(md, LineDict):
            _fail(msgs_d, mname, f"message {mname!r} needs a mapping with 'rate_hz'")
        check_keys(md, _MSG_KEYS, required=("rate_hz",), what=f"message {mname}")
        msg = _find_message(dbcs, mname, msgs_d, mname)
        if msg.is_multiplexed():
            _fail(msgs_d, mname, f"message {mname!r} is multiplexed; the codec does not support multiplexing")
        rate = number(md, "rate_hz", 0.1, 10000)
        periods = number(md, "timeout_periods", 1, 1000, default=default_periods, integer=True)
        e2e_dbc, _ = e2e_of(msg)
        e2e = md.get("e2e", e2e_dbc)
        if e2e not in (0, 5):
            _fail(md, "e2e", f"e2e must be 0 (none) or 5 (AUTOSAR profile 5), got {e2e!r}")
        cs_name = None
        if "checksum" in md:
            cs = md["checksum"]
            if not isinstance(cs, LineDict):
                _fail(md, "checksum", "checksum must be {signal: NAME, kind: ford_sum}")
            check_keys(cs, {"signal", "kind"}, required=("signal", "kind"), what=f"message {mname} checksum")
            if cs["kind"] not in CHECKSUM_KINDS:
                _fail(cs, "kind", f"unknown checksum kind {cs['kind']!r} (known: {', '.join(CHECKSUM_KINDS)})")
            try:
                get_signal(msg, str(cs["signal"]))
            except DbcError as exc:
                _fail(cs, "signal", str(exc))
            if e2e:
                _fail(md, "checksum", "a message has either an E2E profile or a checksum, not both")
            e2e = CHECKSUM_KINDS[cs["kind"]]
            cs_name = str(cs["signal"])
        cnt = md.get("counter", "auto")
        if cnt == "auto":
            c = counter_signal(msg)
            cnt = c.name if c is not None else None
        elif cnt in (None, "none"):
            cnt = None
        else:
            try:
                get_signal(msg, str(cnt))
            except DbcError as exc:
                _fail(md, "counter", str(exc))
        defaults = md.get("defaults") or LineDict()
        if not isinstance(defaults, dict):
            _fail(md, "defaults", "'defaults' must map signal names to values")
        for sname, val in defaults.items():
            try:
                get_signal(msg, str(sname))
            except DbcError as exc:
                _fail(defaults, sname, str(exc))
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                _fail(defaults, sname, f"default for {sname!r} must be a number")
        frame = md.get("frame")
        if frame not in (None, "classic", "fd"):
            _fail(md, "frame", f"frame must be 'classic' or 'fd', got {frame!r}")
        if frame == "classic" and msg.length > 8:
            _fail(md, "frame", f"message {mname!r} is {msg.length} bytes: too long for a classic frame")
        still = 0.0
        if "standstill_rate_hz" in md:
            still = number(md, "standstill_rate_hz", 0.01, 10000)
            if still * RATE_GAP * periods >= rate:
                _fail(md, "standstill_rate_hz", f"standstill_rate_hz {still:g} must be slower than the message's "
                                                f"timeout allows ({rate / (RATE_GAP * periods):g} Hz: rate_hz / "
                                                f"({RATE_GAP} x timeout_periods)), or it is no other rate")
        on_change = md.get("on_change", False)
        if not isinstance(on_change, bool):
            _fail(md, "on_change", f"on_change must be true or false, got {on_change!r}")
        if on_change and still:
            _fail(md, "on_change", "a message sent on change has a heartbeat (rate_hz), not a standstill rate")
        specs.append(MessageSpec(mname, msg.frame_id, float(rate), int(periods * 1e9 / rate), cnt, int(e2e),
                                 tuple((str(k), float(v)) for k, v in defaults.items()), cs_name,
                                 None if frame is None else frame == "fd", float(still), on_change))
        db_messages[mname] = msg

    ins = d["inputs"]
    if not isinstance(ins, LineDict):
        _fail(d, "inputs", "'inputs' must map logical inputs to {message, signal} or 'absent'")
    known = {i.name for i in INPUTS}
    for k in ins:
        if k not in known:
            _fail(ins, k, f"unknown logical input {k!r} (known: {', '.join(sorted(known))})")
    maps: list[InputMap | None] = []
    used_bits: dict[str, dict[str, tuple[str, set]]] = {}
    for idef in INPUTS:
        if idef.name not in ins:
            _fail(d, "inputs", f"input {idef.name!r} is not mapped: map it or declare it 'absent'")
        e = ins[idef.name]
        if e == "absent" or e is None:
            if idef.required:
                _fail(ins, idef.name, f"input {idef.name!r} is required and cannot be absent")
            maps.append(None)
            continue
        if not isinstance(e, LineDict):
            _fail(ins, idef.name, f"input {idef.name!r}: expected {{message, signal}} or 'absent'")
        check_keys(e, _IN_KEYS, required=("message", "signal"), what=f"input {idef.name}")
        if e["message"] not in db_messages:
            _fail(e, "message", f"input {idef.name!r}: message {e['message']!r} is not listed under 'messages'")
        msg = db_messages[e["message"]]
        try:
            sig = get_signal(msg, str(e["signal"]), source=str(path))
        except DbcError as exc:
            _fail(e, "signal", str(exc))
        if sig.multiplexer_ids or sig.is_multiplexer:
            _fail(e, "signal", f"signal {msg.name}.{sig.name} is multiplexed; the codec does not support it")
        unit = e.get("unit", sig.unit)
        k = conversion_factor(unit, idef.kind, vehicle.rolling_radius_m, f"{e.where('signal')}: input {idef.name!r}")
        sign = e.get("sign", 1)
        if sign not in (1, -1):
            _fail(e, "sign", "sign must be 1 or -1")
        bits = occupied_bits(sig)
        for _other, (oname, obits) in used_bits.get(msg.name, {}).items():
            if bits & obits:
                _fail(e, "signal", f"inputs {oname!r} and {idef.name!r} map to overlapping bits of {msg.name}")
        used_bits.setdefault(msg.name, {})[idef.name] = (idef.name, bits)
        relative = e.get("relative", False)
        if not isinstance(relative, bool):
            _fail(e, "relative", "relative must be true or false")
        if relative and idef.name != "steer_wheel_deg":
            _fail(e, "relative", f"input {idef.name!r}: only the steering-wheel angle may be relative to power-on")
        maps.append(InputMap(idef.name, msg.name, sig.name, float(k * sign), 0.0, relative))

    used_msgs = {m.message for m in maps if m is not None}
    for spec in specs:
        # a standstill rate keeps standstill values valid: only wheel speeds have one (0 rad/s)
        others = [m.name for m in maps if m is not None and m.message == spec.name and not m.name.startswith("w_")]
        if spec.standstill_rate_hz and others:
            _fail(msgs_d[spec.name], "standstill_rate_hz", f"message {spec.name!r} carries {', '.join(others)}: a "
                                                           f"standstill rate applies to wheel-speed messages only")
        # on change: held values that are current until they change; the IMU and the wheel speeds are sampled
        sampled = [m.name for m in maps if m is not None and m.message == spec.name and
                   INPUTS[INPUT_INDEX[m.name]].kind in ("accel", "rate", "wheel")]
        if spec.on_change and sampled:
            _fail(msgs_d[spec.name], "on_change", f"message {spec.name!r} carries {', '.join(sampled)}: sampled "
                                                  f"signals come periodically; on_change is for held ones (steering, "
                                                  f"torques)")
    specs = [s for s in specs if s.name in used_msgs or s.defaults]
    return Profile(
        name=str(d["name"]),
        source=str(path),
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
        dbc_files=tuple(f for f, _ in dbcs),
        messages=tuple(specs),
        inputs=tuple(maps),
        _db_messages=db_messages,
    )
