"""Property-based fuzzing of everything that reads outside input: frames through the codec and the whole cycle,
candump lines, the CSV reader of `encode`, and the profile, vehicle and model loaders. The properties: nothing
crashes; a rejection is the package's own error (MufricError) with a one-line message; nothing non-finite
and no friction value without a status that carries one ever reaches the output frames.

Examples per target: MUFRIC_FUZZ_EXAMPLES (default 200, CI), or per target MUFRIC_FUZZ_<TARGET> (CODEC, CYCLE,
CANDUMP, CSV, PROFILE, VEHICLE, MODEL). The opt-in run (`scripts/fuzz-long`, docs/testing.md) sets them high.
"""

import json
import math
import os
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import FRAME_BYTES, write_frame
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ID_IN, ID_MU_ROAD, ID_MU_WHEEL, ID_TORQUE, ST_DEGRADED, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.errors import MufricError
from mufric_ecu.estimation.model import load_model
from mufric_ecu.estimation.tunables import estimator_config
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.offline.encode import encode_csv
from mufric_ecu.resources import data_dir

from ..canio.candump_reference import _same, read_candump_reference

N = int(os.environ.get("MUFRIC_FUZZ_EXAMPLES", "200"))


def fuzz(target: str) -> settings:
    """The settings of one target: its example count, derandomised at CI's count (the same examples each run)."""
    n = int(os.environ.get(f"MUFRIC_FUZZ_{target.upper()}", N))
    return settings(max_examples=n, deadline=None, derandomize=n <= 200, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large])


V = load_vehicle()
NATIVE = load_profile("native", V)
FORD_V = load_vehicle("ford_fusion_2017")
FORD = load_profile("ford_fusion_2017", FORD_V)
LAYOUTS = (NATIVE.layout(), FORD.layout())


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """One directory for the module's file targets (each writes its own file names): each example overwrites its
    files (a directory per example was most of the cost of the long run)."""
    return tmp_path_factory.mktemp("fz")
IDS = [ID_IN, ID_TORQUE, 0x091, 0x092, 0x217, 0x076, 0x123, 0x7FF]


def _one_line_error(exc):
    msg = str(exc)
    assert isinstance(exc, MufricError), f"{type(exc).__name__}: {msg}"
    assert msg and "\n" not in msg.strip(), msg


frames_st = st.lists(st.tuples(st.sampled_from(IDS), st.binary(min_size=0, max_size=64), st.booleans(),
                               st.integers(0, 3_000_000)), min_size=1, max_size=60)


def _rows(frames):
    rows = np.zeros((len(frames), FRAME_BYTES), np.uint8)
    t = np.zeros(len(frames), np.int64)
    now = 1_000_000_000
    for i, (ident, data, fd, dt) in enumerate(frames):
        write_frame(rows[i], ident, data[: 64 if fd else 8], fd=fd)
        now += dt
        t[i] = now
    return rows, t


@fuzz("codec")
@given(frames_st)
def test_codec_decodes_any_frames_without_inf(frames):
    rows, t = _rows(frames)
    for lay in LAYOUTS:
        out = np.empty((len(frames), max(lay.n_slots, 1)))
        row_msg = np.empty(len(frames), np.int64)
        cs = codec.new_codec_state(lay.msg_i.shape[0])
        codec.decode_rows(rows, t, len(frames), lay.sig_i, lay.sig_f, lay.msg_i, out, row_msg, cs)
        assert not np.isinf(out).any()
        assert (cs[:-1, codec.MS_RX] >= 0).all() and cs[-1, codec.CS_FRAMES] == len(frames)


@fuzz("cycle")
@given(frames_st, st.integers(0, 5))
def test_the_cycle_never_sends_inf_or_a_value_without_its_status(frames, seed):
    from mufric_ecu.canio.candump import Trace
    from mufric_ecu.canio.frames import FrameBuffer
    from mufric_ecu.runtime.cycle import Cycle
    from mufric_ecu.runtime.offline import replay_offline

    rows, t = _rows(frames)
    fb = FrameBuffer(len(frames))
    fb.rows[:] = rows
    fb.t_ns[:] = t
    fb.n = len(frames)
    profile, vehicle = (NATIVE, V) if seed % 2 == 0 else (FORD, FORD_V)
    res = replay_offline(Trace(fb, [], []), Cycle(profile, vehicle))
    table = decode_outputs(res.outputs)
    assert table.values.shape[0] == res.frames_out  # every frame the cycle sent decodes (CRC, counter)
    assert not np.isinf(table.values).any()
    cols = {n: i for i, n in enumerate(table.columns)}
    wheel = table.values[table.ids == ID_MU_WHEEL]
    for w in ("FL", "FR", "RL", "RR"):
        st_w = wheel[:, cols[f"Status_{w}"]]
        est = wheel[:, cols[f"MuEst_{w}"]]
        assert np.all(np.isnan(est[~np.isin(st_w, (ST_VALID, ST_DEGRADED))]))
    road = table.values[table.ids == ID_MU_ROAD]
    assert np.all(np.isnan(road[~np.isin(road[:, cols["MuRoadStatus"]], (ST_VALID, ST_DEGRADED)),
                                cols["MuRoad"]]))


def _valid_lines():
    text = (data_dir("fixtures") / "real" / "ford_fusion_2017" / "acc_on_going_at_50km_per_hour.candump.gz")
    return read_candump(text), text


_TRACE, _TRACE_PATH = _valid_lines()
_LINES = [f"(1487341883.{i:06d}) can0 091#7F247EDD7388F000" for i in range(40)]


@fuzz("candump")
@given(st.lists(st.one_of(st.sampled_from(_LINES), st.text(max_size=80),
                          st.builds(lambda a, b: a[: len(a) // 2] + b, st.sampled_from(_LINES), st.text(max_size=20))),
                min_size=1, max_size=40), st.booleans())
def test_candump_reader_is_lenient_or_names_the_line(scratch, lines, strict):
    p = scratch / "t.log"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8", errors="surrogateescape")
    try:
        tr = read_candump(p, strict=strict)
    except MufricError as exc:
        assert strict
        _one_line_error(exc)
        assert re.search(r":\d+:", str(exc)), str(exc)  # file:line
        with pytest.raises(MufricError) as ref:  # the line-at-a-time reader names the same line and fault
            read_candump_reference(p, strict=strict)
        assert str(ref.value) == str(exc)
        return
    assert tr.n + tr.skipped <= tr.lines  # every line read is a frame or a counted skip, none twice
    assert np.all(tr.frames.t_ns[: tr.n] >= 0) or tr.n == 0
    _same(tr, read_candump_reference(p, strict=strict))  # the njit scan reads what the line parser reads


_CSV_HEAD = "t,id,ax,ay,az,roll_rate,pitch_rate,yaw_rate,w_fl,w_fr,w_rl,w_rr,steer_wheel_deg,steer_wheel_rate_degps"
_CSV_ROW = "1.000044,0x100,-0.05,-0.044,9.908,0.0057,0.0027,-0.0026,64.59,64.66,64.58,64.62,0.1,0.0"
cell = st.one_of(st.sampled_from(["", "nan", "inf", "-inf", "1e400", "0x100", "0x7FF", "abc", "1.5", "-3"]),
                 st.text(max_size=8), st.floats(allow_nan=True, allow_infinity=True).map(repr))


@fuzz("csv")
@given(st.lists(st.lists(cell, min_size=0, max_size=16).map(",".join), max_size=8), st.booleans())
def test_encode_csv_reader_rejects_with_a_clear_error(scratch, rows, with_header):
    d = scratch
    (d / "out.log").unlink(missing_ok=True)  # what an earlier example wrote must not read as this one's
    p = d / "in.csv"
    p.write_text("\n".join(([_CSV_HEAD] if with_header else []) + [_CSV_ROW] + rows) + "\n")
    try:
        encode_csv(p, NATIVE, d / "out.log")
    except MufricError as exc:
        _one_line_error(exc)
        return
    tr = read_candump(d / "out.log", strict=True)  # what it wrote reads back
    assert tr.n >= 1


def _mutated_yaml(base: str, data) -> str:
    lines = base.splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["drop", "dup", "value", "key", "garbage", "indent"]))
        ln = lines[i]
        if op == "drop":
            lines.pop(i)
        elif op == "dup":
            lines.insert(i, ln)
        elif op == "value" and ":" in ln:
            k = ln.split(":", 1)[0]
            lines[i] = k + ": " + data.draw(st.sampled_from(["-1", "1e9", "nan", "[]", "{}", "''", "x", "0", "true",
                                                              "[1, 2]", "null"]))
        elif op == "key" and ":" in ln:
            lines[i] = data.draw(st.sampled_from(["  bogus", "bogus", "  fl"])) + ":" + ln.split(":", 1)[1]
        elif op == "garbage":
            lines[i] = data.draw(st.text(max_size=20))
        else:
            lines[i] = " " + ln
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def _load_profile(p):
    load_profile(p, V).layout()


def _load_vehicle(p):
    estimator_config(load_vehicle(p))


def _loader_test(kind, name, load, target):
    base = (data_dir(kind) / f"{name}.yaml").read_text()

    @fuzz(target)
    @given(data=st.data())
    def run(scratch, data):
        p = scratch / f"{name}.yaml"
        p.write_text(_mutated_yaml(base, data))
        try:
            load(p)
        except MufricError as exc:
            _one_line_error(exc)

    return run


test_profile_loader_rejects_with_a_clear_error = _loader_test("profiles", "native", _load_profile, "profile")
test_vehicle_loader_rejects_with_a_clear_error = _loader_test("vehicles", "bmw_320i", _load_vehicle, "vehicle")


_MODEL = (data_dir("models") / "song_mlp_bmw_320i.json").read_text()


@fuzz("model")
@given(st.data())
def test_model_loader_rejects_with_a_clear_error(scratch, data):
    d = json.loads(_MODEL)
    key = data.draw(st.sampled_from(sorted(d)))
    d[key] = data.draw(st.one_of(st.none(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
                                 st.text(max_size=5), st.lists(st.floats(allow_nan=True), max_size=3),
                                 st.just([[math.nan] * 3] * 2)))
    p = scratch / "m.json"
    p.write_text(json.dumps(d) if data.draw(st.booleans()) else json.dumps(d)[: data.draw(st.integers(0, 200))])
    try:
        m = load_model(p)
    except MufricError as exc:
        _one_line_error(exc)
        return
    assert np.all(np.isfinite(m.flat))
