"""The monitor's state: the product's output frames (any bus) decoded with the product's own codec (E2E CRC,
alive counter), the newest value of every signal, frame rates and the errors counted."""

import time
from dataclasses import dataclass, field

import numpy as np

from ..canio.frames import FRAME_BYTES, write_frame
from ..constants import FAULT_NAMES, ID_HEALTH, ID_MU_ROAD, ID_MU_WHEEL, SERVICE_STATE_NAMES, STATUS_NAMES
from ..dbc import codec
from ..dbc.layout import M_ID
from ..offline.decode import output_layout

WHEELS = ("FL", "FR", "RL", "RR")


def fault_words(bits: int) -> list[str]:
    """ActiveFaults as words, lowest bit first; unknown bits as "bit N"."""
    out = [name for bit, name in sorted(FAULT_NAMES.items()) if bits & bit]
    unknown = bits & ~sum(FAULT_NAMES)
    out += [f"bit {b}" for b in range(32) if unknown >> b & 1]
    return out


@dataclass
class WheelView:
    status: str = "-"
    est: float = float("nan")
    lo: float = float("nan")
    hi: float = float("nan")
    util: float = float("nan")
    exc: float = float("nan")


@dataclass
class Snapshot:
    wheels: dict = field(default_factory=dict)  # FL..RR, ROAD -> WheelView
    health: dict = field(default_factory=dict)  # signal -> value
    faults: list = field(default_factory=list)
    rates_hz: dict = field(default_factory=dict)  # message name -> frames/s over the last second
    crc_errors: int = 0
    counter_errors: int = 0
    frames: int = 0
    other_frames: int = 0
    age_s: float | None = None  # since the last friction frame


class MonitorModel:
    """Feed frames (``add``), read ``snapshot()``. Time is the receive time in ns, passed in."""

    def __init__(self, batch: int = 256):
        self.layout, self.names = output_layout()
        self.col = {n: i for i, n in enumerate(self.names)}
        self.cstate = codec.new_codec_state(self.layout.msg_i.shape[0])
        self.latest = np.full(len(self.names), np.nan)
        self.rows = np.zeros((batch, FRAME_BYTES), np.uint8)
        self.t = np.zeros(batch, np.int64)
        self.out = np.empty((batch, len(self.names)))
        self.row_msg = np.empty(batch, np.int64)
        self.n = 0
        self.seen: dict[int, list[int]] = {}  # ID -> receive times of the last second
        self.last_mu_ns: int | None = None
        self.frames = 0

    def add(self, t_ns: int, can_id: int, data: bytes, fd: bool = True, extended: bool = False):
        write_frame(self.rows[self.n], can_id, data, fd=fd, extended=extended)
        self.t[self.n] = t_ns
        self.n += 1
        self.frames += 1
        if self.n == self.rows.shape[0]:
            self.flush()

    def flush(self):
        if not self.n:
            return
        codec.decode_rows(self.rows, self.t, self.n, self.layout.sig_i, self.layout.sig_f, self.layout.msg_i,
                          self.out, self.row_msg, self.cstate)
        for i in range(self.n):
            m = self.row_msg[i]
            if m < 0:
                continue
            row = self.out[i]
            ok = ~np.isnan(row)
            self.latest[ok] = row[ok]
            ident = int(self.layout.msg_i[m, M_ID])
            if ident in (ID_MU_WHEEL, ID_MU_ROAD):
                # a value the frame left empty (not available) must not keep the previous one
                for j in np.flatnonzero(~ok):
                    if self.names[j] in self._signals_of(ident):
                        self.latest[j] = np.nan
                self.last_mu_ns = int(self.t[i])
            self.seen.setdefault(ident, []).append(int(self.t[i]))
        self.n = 0

    def _signals_of(self, ident):
        cache = getattr(self, "_sig_cache", None)
        if cache is None:
            from ..dbc.database import native_dbc

            db = native_dbc()
            cache = {i: {s.name for s in db.get_message_by_frame_id(i).signals} for i in (ID_MU_WHEEL, ID_MU_ROAD)}
            self._sig_cache = cache
        return cache[ident]

    def _v(self, name):
        return float(self.latest[self.col[name]]) if name in self.col else float("nan")

    def snapshot(self, now_ns: int | None = None) -> Snapshot:
        self.flush()
        now_ns = time.time_ns() if now_ns is None else now_ns
        s = Snapshot(frames=self.frames)
        for w in WHEELS:
            st = self._v(f"Status_{w}")
            s.wheels[w] = WheelView(STATUS_NAMES.get(int(st), "?") if st == st else "-", self._v(f"MuEst_{w}"),
                                    self._v(f"MuLo_{w}"), self._v(f"MuHi_{w}"),
                                    float(np.hypot(self._v(f"MuUtilX_{w}"), self._v(f"MuUtilY_{w}"))),
                                    self._v(f"Excitation_{w}"))
        st = self._v("MuRoadStatus")
        s.wheels["ROAD"] = WheelView(STATUS_NAMES.get(int(st), "?") if st == st else "-", self._v("MuRoad"),
                                     self._v("MuRoadLo"), self._v("MuRoadHi"))
        for name in ("SwVersionMajor", "SwVersionMinor", "SwVersionPatch", "CycleTimeMean", "CycleTimeMax",
                     "DeadlineMisses", "ActiveFaults", "ServiceState", "Uptime"):
            s.health[name] = self._v(name)
        af = s.health["ActiveFaults"]
        s.faults = fault_words(int(af)) if af == af else []
        sv = s.health["ServiceState"]
        s.health["ServiceStateName"] = SERVICE_STATE_NAMES.get(int(sv), "?") if sv == sv else "-"
        names = {ID_MU_WHEEL: "MUFRIC_MU_WHEEL", ID_MU_ROAD: "MUFRIC_MU_ROAD", ID_HEALTH: "MUFRIC_HEALTH"}
        for ident, ts in self.seen.items():
            recent = [t for t in ts if t > now_ns - 1_000_000_000]
            self.seen[ident] = recent
            s.rates_hz[names.get(ident, hex(ident))] = float(len(recent))
        s.crc_errors = int(self.cstate[:-1, codec.MS_CRC_ERR].sum())
        s.counter_errors = int(self.cstate[:-1, codec.MS_CNT_ERR].sum())
        s.other_frames = int(self.cstate[-1, codec.CS_UNKNOWN_ID])
        s.age_s = (now_ns - self.last_mu_ns) / 1e9 if self.last_mu_ns is not None else None
        return s

