
import can
import numpy as np
import pytest

from mufric_ecu.canio.candump import CandumpWriter, format_line, parse_frame, parse_timestamp_ns, read_candump
from mufric_ecu.canio.frames import frame_fields
from mufric_ecu.errors import TraceError

from .candump_reference import _same, read_candump_reference

LINES = [
    "(1487341883.960499) can0 091#7F247EDD7388F000",
    "(1487341883.961494) can0 12345678#DEADBEEF",
    "(1487341883.962000) vcan1 100##1" + "00112233445566778899AABBCCDDEEFF" * 2,
    "(1487341883.963000) can0 123#R",
    "(1487341883.964000) can0 20000004#0000000000000000",
    "(1487341883.965000) can0 7FF#",
]


def test_timestamp_parses_exactly_to_ns():
    assert parse_timestamp_ns("(1487341883.960499)") == 1487341883_960499000
    assert parse_timestamp_ns("(12.5)") == 12_500_000_000  # older logs with fewer decimals
    with pytest.raises(ValueError):
        parse_timestamp_ns("1487341883.960499")


def test_parse_frame_kinds():
    assert parse_frame("091#7F24")[:2] == (0x91, b"\x7f\x24")
    cid, data, fd, brs, esi, ext, rtr, err = parse_frame("100##3" + "00" * 12)
    assert (cid, len(data), fd, brs, esi, ext) == (0x100, 12, True, True, True, False)
    assert parse_frame("12345678#")[5] is True
    assert parse_frame("123#R")[6] is True
    e = parse_frame("20000004#0000000000000000")
    assert e[7] is True and e[5] is False and e[0] == 4


@pytest.mark.parametrize("bad", ["091#7F2", "XYZ#00", "091#" + "00" * 9, "100##1" + "00" * 9, "1234#00", "800#00",
                                 "091", "100##G00"])
def test_parse_frame_rejects(bad):
    with pytest.raises(ValueError):
        parse_frame(bad)


def test_round_trip_lines_exactly(tmp_path):
    p = tmp_path / "in.log"
    p.write_text("\n".join(LINES) + "\n")
    tr = read_candump(p, strict=True)
    assert tr.n == len(LINES)
    out = tmp_path / "out.log"
    with CandumpWriter(out) as w:
        for i in range(tr.n):
            w.write_row(int(tr.frames.t_ns[i]), tr.frames.rows[i], tr.channel_names[tr.channels[i]])
    assert out.read_text().splitlines() == LINES


def test_lenient_skips_and_counts_strict_names_line(tmp_path):
    p = tmp_path / "bad.log"
    p.write_text(LINES[0] + "\n(1487341883.9) can0 091#ZZ\ngarbage\x00\xff\n" + LINES[1] + "\n(1487341883.96150")
    tr = read_candump(p)
    assert tr.n == 2 and tr.skipped == 3
    assert f"{p}:2:" in tr.errors[0]
    with pytest.raises(TraceError, match=rf"{p}:2:"):
        read_candump(p, strict=True)


def test_time_going_backwards_counted(tmp_path):
    p = tmp_path / "back.log"
    p.write_text("(2.000000) can0 091#00\n(1.000000) can0 091#00\n(3.000000) can0 091#00\n")
    assert read_candump(p).time_backwards == 1
    with pytest.raises(TraceError, match="backwards"):
        read_candump(p, strict=True)


def test_gzip_read_write_and_truncated_gzip(tmp_path):
    p = tmp_path / "t.log.gz"
    with CandumpWriter(p) as w:
        w.write(1_000_000_000, 0x91, b"\x01\x02")
    tr = read_candump(p)
    assert tr.n == 1 and frame_fields(tr.frames.rows[0])[1] == b"\x01\x02"
    raw = p.read_bytes()
    (tmp_path / "cut.log.gz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TraceError, match="cut.log.gz"):
        read_candump(tmp_path / "cut.log.gz")


def test_missing_file_is_trace_error(tmp_path):
    with pytest.raises(TraceError, match="nope.log"):
        read_candump(tmp_path / "nope.log")


def test_python_can_reads_what_we_write(tmp_path):
    p = tmp_path / "w.log"
    with CandumpWriter(p, "vcan0") as w:
        w.write(1_500_000_123_000, 0x100, bytes(range(32)), fd=True, brs=True)
        w.write(1_500_000_124_000, 0x91, b"\x7f\x24", fd=False)
        w.write(1_500_000_125_000, 0x1ABCDEF0, b"\x01", extended=True)
    msgs = list(can.LogReader(str(p)))
    assert [m.arbitration_id for m in msgs] == [0x100, 0x91, 0x1ABCDEF0]
    assert msgs[0].is_fd and msgs[0].bitrate_switch and bytes(msgs[0].data) == bytes(range(32))
    assert msgs[2].is_extended_id and not msgs[1].is_fd
    assert msgs[1].timestamp == pytest.approx(1500.000124, abs=1e-9)


def test_can_utils_parses_what_we_write(tmp_path):
    """can-utils' own parser (lib.c, shared by canplayer) via log2long, which needs no CAN socket."""
    import shutil
    import subprocess

    exe = shutil.which("log2long")
    if exe is None:
        pytest.fail("can-utils is not installed (the README's test command installs it)")
    p = tmp_path / "w.log"
    with CandumpWriter(p, "can0") as w:
        w.write(1_000_000, 0x100, bytes(range(16)), fd=True, brs=True)
        w.write(2_000_000, 0x091, b"\xde\xad", fd=False)
    out = subprocess.run([exe], input=p.read_text(), capture_output=True, text=True, check=True).stdout
    lines = out.strip().splitlines()
    assert len(lines) == 2
    assert "100" in lines[0] and "00 01 02 03" in lines[0].replace("  ", " ")
    assert "091" in lines[1] and "DE AD" in lines[1].upper()


def test_format_line_six_decimals():
    assert format_line(1_000_000_001_999, "can0", 0x91, b"\x01") == "(1000.000001) can0 091#01"


def test_big_trace_fills_buffer_rows(tmp_path):
    p = tmp_path / "n.log"
    p.write_text("".join(f"({i}.000000) can0 091#{i % 256:02X}\n" for i in range(1000)))
    tr = read_candump(p)
    assert tr.n == 1000
    assert np.all(tr.frames.rows[:1000, 8] == np.arange(1000) % 256)


# --- the njit fast path (canio/candump_scan.py) against the line-at-a-time reader it replaced --------------
def test_every_bundled_trace_reads_as_the_line_parser_reads_it():
    from mufric_ecu.resources import data_dir


    paths = sorted(data_dir("fixtures").rglob("*.log.gz")) + sorted(data_dir("fixtures").rglob("*.candump.gz"))
    assert len(paths) >= 20, paths  # the simulated fixtures and the Ford logs
    frames = 0
    for p in paths:
        a = read_candump(p)
        _same(a, read_candump_reference(p))
        frames += a.n
    assert frames > 500_000


EDGE_LINES = [
    "(1.000001) can0 123#DEADBEEF",
    "(2) can0 123#",  # no fraction, no data
    "(3.5) vcan1 1FFFFFFF#0102",  # extended
    "(4.000000001) can0 20000004#0000000000000000",  # error frame (CAN_ERR_FLAG in the ID)
    "(5.1) can0 123##3" + "AB" * 12,  # FD, BRS and ESI, 12 bytes
    "(5.2) can0 123##2" + "CD" * 8,  # FD, ESI alone (not kept: the buffer has no place for it)
    "(5.3) can0 1ABCDEF0##1" + "EF" * 64,  # FD, extended, BRS, 64 bytes
    "(6.1) can0 123##1" + "AB" * 13,  # FD with an invalid length
    "(7.1) can0 123#R",
    "(7.2) can0 123#r8",  # remote, a length after it
    "(8.1) can0 123#DE.AD.BE.EF",  # separators some tools write
    "(9.1) can0 123#DEADBEEF R",  # python-can's direction
    "(9.2) can0 123#DEADBEEF X",
    "(9.3)\tcan0\t123#00\r",
    "   (9.4) can0 123#00   ",
    "(10.1) can0 800#00",  # a standard ID out of range
    "(11.1) can0 12#00",
    "(12.1) can0 123#0",  # odd hex
    "(13.1) can0 123#0102030405060708090A",  # classic, too long
    "(14.) can0 123#00",
    "(15.1234567890) can0 123#00",  # ten fraction digits
    "(123456789012.5) can0 123#00",  # more seconds than int64 nanoseconds hold in the scan
    "(1.5) c\u00e4n0 123#00",  # non-ASCII channel
    "(1.6) can\x1f0 123#00",  # a separator character Python's split knows
    "(1.7) can\x000 123#00",  # a NUL inside the channel name
    "(0.5) can0 123#00",  # backwards
    "",
    "   ",
    "garbage",
    "(16.1) ch2 123#00", "(16.2) ch3 123#00", "(16.3) ch4 123#00",
] + [f"(17.{i}) bus{i} 7FF#FF" for i in range(20)]  # more channels than the scan's table holds


@pytest.mark.parametrize("strict", [False, True])
def test_edge_lines_read_as_the_line_parser_reads_them(tmp_path, strict):

    p = tmp_path / "edge.log"
    p.write_bytes(("\n".join(EDGE_LINES) + "\n").encode("utf-8"))
    try:
        ref = read_candump_reference(p, strict=strict)
    except TraceError as exc:
        with pytest.raises(TraceError) as got:
            read_candump(p, strict=strict)
        assert str(got.value) == str(exc)
        assert strict
        return
    assert not strict
    got = read_candump(p)
    _same(got, ref)
    assert got.skipped >= 10 and got.n >= 30 and len(got.channel_names) > 16  # the set exercised both paths


def test_strict_reports_the_first_fault_in_line_order(tmp_path):

    for lines in (["(2.0) can0 123#00", "(1.0) can0 123#00", "bad"], ["(2.0) can0 123#00", "bad", "(1.0) can0 123#00"],
                  ["(1.0) can0 123#00", "(2.0) can0 123#0.0", "(1.5) can0 123#00"]):
        p = tmp_path / "s.log"
        p.write_text("\n".join(lines) + "\n")
        with pytest.raises(TraceError) as ref:
            read_candump_reference(p, strict=True)
        with pytest.raises(TraceError) as got:
            read_candump(p, strict=True)
        assert str(got.value) == str(ref.value)


def test_a_given_capacity_holds_or_is_named(tmp_path):

    p = tmp_path / "c.log"
    p.write_text("\n".join([f"(1.{i:06d}) can0 123#00" for i in range(10)] + ["bad"] * 5) + "\n")
    _same(read_candump(p, capacity=10), read_candump_reference(p, capacity=10))
    with pytest.raises(TraceError, match="more than 9 frames"):
        read_candump(p, capacity=9)
    for third in ("bad", "(0) can0 123#00"):  # strict: the capacity ran out before the malformed or backward line
        p.write_text(f"(1) can0 123#00\n(2) can0 123#00\n{third}\n")
        with pytest.raises(TraceError) as ref:
            read_candump_reference(p, strict=True, capacity=1)
        with pytest.raises(TraceError) as got:
            read_candump(p, strict=True, capacity=1)
        assert str(got.value) == str(ref.value) == f"{p}: more than 1 frames"
