"""``mufric-ecu decode`` / ``encode`` against cantools on the real Ford logs, and their round trip."""

import csv
import io

import numpy as np
import pytest

from mufric_ecu.canio.candump import CandumpWriter, read_candump
from mufric_ecu.canio.frames import FRAME_BYTES, frame_fields
from mufric_ecu.cli.main import main
from mufric_ecu.config.profile import load_profile
from mufric_ecu.dbc import codec
from mufric_ecu.dbc.database import load_dbc
from mufric_ecu.dbc.layout import whole_messages_layout


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def expected_from_cantools(log, profile):
    """(t, id, {logical: value}) per frame of the profile's messages, via cantools decode_message."""
    by_id = {profile.message(m.name).frame_id: profile.message(m.name) for m in profile.messages}
    out = []
    tr = read_candump(log, strict=True)
    for i in range(tr.n):
        ident, data, *_ = frame_fields(tr.frames.rows[i])
        msg = by_id.get(ident)
        if msg is None:
            continue
        d = msg.decode(data, decode_choices=False, scaling=True)
        vals = {im.name: float(d[im.signal]) * im.k + im.c if (im.k, im.c) != (1.0, 0.0) else float(d[im.signal])
                for im in profile.inputs if im is not None and im.message == msg.name}
        out.append((int(tr.frames.t_ns[i]), ident, vals))
    return out


def test_decode_each_ford_log_matches_cantools_exactly(ford_logs, tmp_path):
    profile = load_profile("ford_fusion_2017")
    for log in ford_logs:
        out = tmp_path / f"{log.stem}.csv"
        assert main(["decode", str(log), "--profile", "ford_fusion_2017", "-o", str(out)]) == 0
        header, rows = read_csv(out)
        assert header[:2] == ["t", "id"]
        expected = expected_from_cantools(log, profile)
        assert len(rows) == len(expected) > 1000
        for row, (t_ns, ident, vals) in zip(rows, expected, strict=False):
            assert row[0] == f"{t_ns // 10**9}.{(t_ns % 10**9) // 1000:06d}"
            assert row[1] == f"0x{ident:X}"
            cells = dict(zip(header[2:], row[2:], strict=False))
            for name, cell in cells.items():
                if name in vals:
                    assert float(cell) == vals[name], (log.name, name, cell, vals[name])
                else:
                    assert cell == ""


def test_decode_encode_decode_round_trip(ford_logs, tmp_path):
    log = ford_logs[0]
    a = tmp_path / "a.csv"
    assert main(["decode", str(log), "--profile", "ford_fusion_2017", "-o", str(a)]) == 0
    trace = tmp_path / "re.log"
    assert main(["encode", str(a), "--profile", "ford_fusion_2017", "-o", str(trace)]) == 0
    b = tmp_path / "b.csv"
    assert main(["decode", str(trace), "--profile", "ford_fusion_2017", "-o", str(b)]) == 0
    ha, ra = read_csv(a)
    hb, rb = read_csv(b)
    assert ha == hb and len(ra) == len(rb)
    for x, y in zip(ra, rb, strict=False):
        assert x[:2] == y[:2]
        assert [float(c) if c else None for c in x[2:]] == [float(c) if c else None for c in y[2:]]


def test_encode_native_fills_counter_and_crc(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text("t,id,ax,ay,yaw_rate,w_fl,w_fr,w_rl,w_rr\n"
                   "0.001000,,1.5,-0.25,0.1,40,40.5,39.75,40\n"
                   "0.002000,,1.6,,,,,,\n"
                   "0.003000,0x100,,,,,,,\n")
    out = tmp_path / "o.log"
    assert main(["encode", str(src), "--profile", "native", "-o", str(out)]) == 0
    tr = read_candump(out, strict=True)
    assert tr.n == 3
    msg = load_dbc("mufric.dbc").get_message_by_name("MUFRIC_IN")
    decoded = [msg.decode(frame_fields(tr.frames.rows[i])[1], decode_choices=False) for i in range(3)]
    assert [d["Counter"] for d in decoded] == [0, 1, 2]
    assert decoded[0]["Ax"] == pytest.approx(1.5) and decoded[1]["Ax"] == pytest.approx(1.6)
    assert decoded[2]["Ay"] == pytest.approx(-0.25)  # held from the first row
    assert decoded[0]["Az"] == -32768 * 0.002  # never given: the 'not available' raw value
    # and our decoder accepts all three (E2E CRC and counter valid)
    p = load_profile("native")
    lay = p.layout()
    vals = np.full(lay.n_slots, np.nan)
    cst = codec.new_codec_state(lay.msg_i.shape[0])
    acc = codec.decode_frames(tr.frames.rows, tr.frames.t_ns, tr.n, lay.sig_i, lay.sig_f, lay.msg_i, vals, cst)
    assert acc == 3


@pytest.mark.parametrize("body,match", [
    ("t,id,ax\nx,,1\n", ":2:"),
    ("t,id,nonsense\n", "unknown column 'nonsense'"),
    ("time,ax\n", "header must start"),
    ("t,id,ax\n0.1,0x555,1\n", "id 0x555 is not a message"),
    ("t,id,ax\n0.1,,1,2\n", ":2: 4 fields, header has 3"),
])
def test_encode_errors_name_line(tmp_path, capsys, body, match):
    src = tmp_path / "bad.csv"
    src.write_text(body)
    assert main(["encode", str(src), "--profile", "native", "-o", str(tmp_path / "o.log")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err and "bad.csv" in err


def test_decode_outputs_columns_are_dbc_signal_names(tmp_path):
    db = load_dbc("mufric.dbc")
    msg = db.get_message_by_name("MUFRIC_MU_WHEEL")
    lay = whole_messages_layout([msg])
    values = np.zeros(lay.n_slots)
    values[lay.slot_of["MUFRIC_MU_WHEEL.MuEst_FL"]] = 0.85
    values[lay.slot_of["MUFRIC_MU_WHEEL.Status_RR"]] = 1
    frame = np.zeros(FRAME_BYTES, np.uint8)
    codec.encode_message(0, values, lay.sig_i, lay.sig_f, lay.msg_i, frame.reshape(1, -1), 0, codec.new_codec_state(1))
    trace = tmp_path / "out.log"
    with CandumpWriter(trace) as w:
        w.write_row(5_000_000_000, frame)
        w.write(5_001_000_000, 0x100, bytes(32), fd=True)  # an input frame: not an output, not listed
    out = tmp_path / "o.csv"
    assert main(["decode", str(trace), "--outputs", "-o", str(out)]) == 0
    header, rows = read_csv(out)
    assert "MuEst_FL" in header and "Status_RR" in header and "MuRoad" in header and "CRC" not in header
    assert len(rows) == 1
    cells = dict(zip(header, rows[0], strict=False))
    assert cells["id"] == "0x180" and float(cells["MuEst_FL"]) == pytest.approx(0.85)
    assert cells["Status_RR"] == "1.0" and cells["MuRoad"] == ""


def test_decode_to_stdout(ford_logs, capsys):
    assert main(["decode", str(ford_logs[0]), "--profile", "ford_fusion_2017"]) == 0
    out = capsys.readouterr().out
    header = next(csv.reader(io.StringIO(out)))
    assert header == ["t", "id", "ax", "ay", "az", "roll_rate", "yaw_rate", "w_fl", "w_fr", "w_rl", "w_rr",
                      "steer_wheel_deg"]
