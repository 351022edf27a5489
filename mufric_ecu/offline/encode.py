"""CSV of timestamped logical signals -> candump trace through the codec (``mufric-ecu encode``).

The inverse of ``decode``: same columns (``t``, ``id``, logical inputs). A row with
an ``id`` encodes that message; a row without one encodes every message of the
profile whose signals it fills. Cells left empty keep the last value given (NaN,
i.e. the signal's "not available" raw value, before any). Counters and E2E CRCs
are filled in by the encoder; other signals of a message take the profile's
``defaults`` or 0.
"""

import csv
from pathlib import Path

import numpy as np

from ..canio.candump import CandumpWriter
from ..canio.frames import FRAME_BYTES, frame_fields
from ..config.inputs import INPUT_INDEX, N_INPUTS
from ..config.profile import Profile
from ..dbc import codec
from ..dbc.layout import SIG_MSG, SIG_SLOT
from ..errors import TraceError


def encode_csv(csv_path, profile: Profile, out_path, channel: str = "can0") -> int:
    """Returns the number of frames written."""
    csv_path = Path(csv_path)
    layout = profile.layout(encode=True)
    values = np.full(layout.n_slots if layout.n_slots > N_INPUTS else N_INPUTS, np.nan)
    values[N_INPUTS:N_INPUTS + len(profile.default_values())] = profile.default_values()
    cstate = codec.new_codec_state(layout.msg_i.shape[0])
    frame = np.zeros(FRAME_BYTES, dtype=np.uint8)
    slot_msgs: dict[int, set[int]] = {}
    for s in range(layout.sig_i.shape[0]):
        slot = int(layout.sig_i[s, SIG_SLOT])
        if 0 <= slot < N_INPUTS:
            slot_msgs.setdefault(slot, set()).add(int(layout.sig_i[s, SIG_MSG]))
    try:
        fh = open(csv_path, newline="", encoding="utf-8")
    except OSError as exc:
        raise TraceError(f"{csv_path}: {exc.strerror or exc}") from None
    with fh, CandumpWriter(out_path, channel) as out:
        reader = csv.reader(fh)
        header = next(reader, None)
        if not header or header[:2] != ["t", "id"]:
            raise TraceError(f"{csv_path}:1: header must start with 't,id'")
        cols = []
        for name in header[2:]:
            if name not in INPUT_INDEX:
                raise TraceError(f"{csv_path}:1: unknown column {name!r} (logical inputs: {', '.join(INPUT_INDEX)})")
            if profile.inputs[INPUT_INDEX[name]] is None:
                raise TraceError(f"{csv_path}:1: column {name!r} is absent in profile {profile.name!r}")
            cols.append(INPUT_INDEX[name])
        for lineno, row in enumerate(reader, 2):
            if not row:
                continue
            if len(row) != len(header):
                raise TraceError(f"{csv_path}:{lineno}: {len(row)} fields, header has {len(header)}")
            try:
                sec, _, frac = row[0].partition(".")
                t_ns = int(sec) * 1_000_000_000 + (int(frac.ljust(9, "0")[:9]) if frac else 0)
                filled = []
                for slot, cell in zip(cols, row[2:], strict=False):
                    if cell.strip():
                        values[slot] = float(cell)
                        filled.append(slot)
                ident = int(row[1], 16) if row[1].strip() else None
            except ValueError as exc:
                raise TraceError(f"{csv_path}:{lineno}: {exc}") from None
            if ident is not None:
                try:
                    targets = [layout.message_row(ident)]
                except ValueError:
                    raise TraceError(f"{csv_path}:{lineno}: id 0x{ident:X} is not a message of profile "
                                     f"{profile.name!r}") from None
            else:
                targets = sorted({m for slot in filled for m in slot_msgs.get(slot, ())})
            for m in targets:
                codec.encode_message(m, values, layout.sig_i, layout.sig_f, layout.msg_i, frame.reshape(1, -1), 0,
                                     cstate)
                ident_, data, fd, brs, ext, rtr, err = frame_fields(frame)
                out.write(t_ns, ident_, data, fd, brs, ext)
        return out.count
