"""Decoding whole traces into wide tables (``mufric-ecu decode``).

CSV format (stable; others check the codec with it): header ``t,id,<signal>...``;
one row per accepted frame of a decoded message; ``t`` is the trace's own
timestamp in seconds with six decimals, ``id`` is ``0x`` + upper-case hex, then one
column per signal, filled (shortest round-trip float text) where the frame
carries it and empty otherwise. Input signals are the profile's logical inputs in
SI units (except ``steer_wheel_deg``, ``steer_wheel_rate_degps``); output signals
are named as in dbc/mufric.dbc, statuses as their numeric codes.
"""

import csv
from dataclasses import dataclass

import numpy as np

from ..canio.candump import Trace
from ..config.inputs import INPUT_NAMES, N_INPUTS
from ..config.profile import Profile
from ..dbc import codec
from ..dbc.database import native_dbc
from ..dbc.layout import M_ID, MessageEntry, SignalEntry, build_layout, counter_signal, e2e_of

E2E_SIGNALS = ("CRC", "Counter")


@dataclass
class Table:
    columns: list  # signal column names, in slot order
    t_ns: np.ndarray
    ids: np.ndarray
    values: np.ndarray  # (rows, columns), NaN = empty
    cstate: np.ndarray  # codec state (counters per message, then global)
    message_names: list


def _decode(trace: Trace, layout, n_cols: int):
    n = trace.n
    rows = np.empty((n, n_cols), dtype=np.float64)
    row_msg = np.empty(n, dtype=np.int64)
    cstate = codec.new_codec_state(layout.msg_i.shape[0])
    codec.decode_rows(trace.frames.rows, trace.frames.t_ns, n, layout.sig_i, layout.sig_f, layout.msg_i, rows,
                      row_msg, cstate)
    keep = row_msg >= 0
    ids = layout.msg_i[row_msg[keep], M_ID]
    return rows[keep], trace.frames.t_ns[:n][keep], ids, cstate


def decode_inputs(trace: Trace, profile: Profile) -> Table:
    layout = profile.layout()
    rows, t_ns, ids, cstate = _decode(trace, layout, N_INPUTS)
    present = [i for i, m in enumerate(profile.inputs) if m is not None]
    return Table([INPUT_NAMES[i] for i in present], t_ns, ids, rows[:, present], cstate, list(layout.message_names))


def output_layout():
    """Every non-E2E signal of the product's output messages, one column each."""
    db = native_dbc()
    entries, names, slot = [], [], 0
    for msg in db.messages:
        if "MUFRIC_ECU" not in msg.senders:
            continue
        sigs = []
        for s in msg.signals:
            if s.name in E2E_SIGNALS:
                continue
            sigs.append(SignalEntry(s, slot))
            names.append(s.name)
            slot += 1
        prof, did = e2e_of(msg)
        entries.append(MessageEntry(msg, tuple(sigs), counter_signal(msg), prof, did))
    return build_layout(entries), names


def decode_outputs(trace: Trace) -> Table:
    layout, names = output_layout()
    rows, t_ns, ids, cstate = _decode(trace, layout, len(names))
    return Table(names, t_ns, ids, rows, cstate, list(layout.message_names))


def format_t(t_ns: int) -> str:
    sec, rem = divmod(int(t_ns), 1_000_000_000)
    return f"{sec}.{rem // 1000:06d}"


def write_csv(table: Table, fh):
    w = csv.writer(fh, lineterminator="\n")
    w.writerow(["t", "id", *table.columns])
    for i in range(table.values.shape[0]):
        w.writerow([format_t(table.t_ns[i]), f"0x{int(table.ids[i]):X}",
                    *(repr(float(v)) if v == v else "" for v in table.values[i])])


def health_lines(table: Table) -> list:
    """Human lines about frames that were not decoded (to stderr)."""
    s = codec.stats_of(table.cstate)
    out = [f"{table.values.shape[0]} frames decoded of {int(s[codec.CS_FRAMES])} read"]
    for name, row in zip(table.message_names, table.cstate[:-1], strict=False):
        bad = {k: int(row[c]) for k, c in (("crc", codec.MS_CRC_ERR), ("counter", codec.MS_CNT_ERR),
                                             ("length", codec.MS_LEN_ERR), ("rejected", codec.MS_REJECTED)) if row[c]}
        if bad:
            out.append(f"{name}: " + ", ".join(f"{k} {v}" for k, v in bad.items()))
    if s[codec.CS_NA_VALUES]:
        out.append(f"{int(s[codec.CS_NA_VALUES])} values marked not available by the DBC")
    if s[codec.CS_ERROR_FRAMES]:
        out.append(f"{int(s[codec.CS_ERROR_FRAMES])} error frames ignored")
    return out
