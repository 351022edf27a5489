"""The in-tire source in the cycle: the modules' frames assembled into revolutions, bad frames discarding
theirs, and the fusion never raising what the vehicle sensors say (estimation/tiresource.py)."""

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.canio.frames import FrameBuffer
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.estimation.layout import O_HI, O_LO, O_MU, O_STATUS
from mufric_ecu.estimation.tiresource import TS_DISCARDED, TS_OK, TS_REVS, TireSourceConfig
from mufric_ecu.kernels.fusion import TF_ESTIMATE, TF_NARROWED
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline
from mufric_ecu.sim.fixtures import fixture_trace
from mufric_ecu.sim.plant import N_TRUTH, TR_ALPHA, TR_FZ, TR_MUY, TR_VX
from mufric_ecu.sim.tireframes import TireFrames


def module_frames(seconds=1.0):
    """Every wheel's module at a steady state (54 km/h, 3 kN, 2 deg, friction 0.3), a frame per ms."""
    row = np.zeros(N_TRUTH)
    row[TR_VX] = 15.0
    row[TR_FZ:TR_FZ + 4] = 3000.0
    row[TR_ALPHA:TR_ALPHA + 4] = 0.035
    row[TR_MUY:TR_MUY + 4] = 0.3
    tf = TireFrames(seed=1)
    n = int(seconds * 1000)
    buf = FrameBuffer(4 * n)
    for k in range(n):
        for w in range(4):
            buf.rows[buf.n] = tf.frame_at(w, row)
            buf.t_ns[buf.n] = 10**9 + k * 1_000_000 + 500_000 + 100_000 * w
            buf.n += 1
    return buf


def run(buf, tire=True):
    v = load_vehicle()
    c = Cycle(load_profile("native", v), v, tire=TireSourceConfig() if tire else None)
    c.warmup()
    for k in range(0, buf.n, 4):  # the four wheels' frames of one millisecond per cycle
        c.run(buf.rows[k:k + 4], buf.t_ns[k:k + 4], 4, int(buf.t_ns[k]) + 500_000)
    return c


def test_frames_assemble_into_revolutions_and_are_not_unknown_to_the_vehicle_codec():
    c = run(module_frames())
    # 2 pi x 0.3443 m / 15 m/s = 144 ms a revolution (2014 samples, 143 whole blocks): 6 complete per wheel
    # in 1 s (the first start opens the first)
    assert c.tire.ts[TS_REVS] == 24 and c.tire.ts[TS_DISCARDED] == 0
    assert codec.stats_of(c.cstate)[codec.CS_UNKNOWN_ID] == 0
    assert int(c.tire.cstate[:-1, codec.MS_REJECTED].sum()) == 0


@pytest.mark.parametrize("damage", ["lost", "crc", "wheel_id"])
def test_a_lost_corrupted_or_misaddressed_frame_discards_its_revolution(damage):
    buf = module_frames()
    k = 4 * 300  # FL's frame of ms 300: inside its third revolution
    if damage == "lost":
        keep = np.ones(buf.n, bool)
        keep[k] = False
        b2 = FrameBuffer(buf.n)
        b2.rows[:buf.n - 1], b2.t_ns[:buf.n - 1] = buf.rows[:buf.n][keep], buf.t_ns[:buf.n][keep]
        b2.n = buf.n - 1
        b2.rows[b2.n] = b2.rows[b2.n - 1]  # keep whole milliseconds: the last frame twice (a repeat: discarded too)
        b2.t_ns[b2.n] = b2.t_ns[b2.n - 1]
        b2.n += 1
        buf = b2
    elif damage == "crc":
        buf.rows[k, 8 + 40] ^= 0x01
    else:
        buf.rows[k + 1] = buf.rows[k]  # FL's frame on FR's ID: the module's wheel ID does not match
        buf.rows[k + 1, 0] = 0x01  # 0x301
    c = run(buf)
    assert c.tire.ts[TS_DISCARDED] >= 1
    assert c.tire.ts[TS_REVS] <= 23


def test_on_the_cornering_fixture_the_source_caps_and_answers_only_where_the_vehicle_cannot():
    """Against the vehicle sensors alone on the cornering fixture: where the source is the estimate the
    vehicle said NOT_OBSERVABLE, the wheel is VALID within mu_t -+ 0.15 and inside the vehicle's bounds,
    and the truth (0.3) within 0.1; elsewhere status and lower bound are the vehicle's, the upper bound
    never above it."""
    v = load_vehicle()
    trace = read_candump(fixture_trace("tire_cornering_mu03"))
    rec = {}
    for on in (True, False):
        c = Cycle(load_profile("native", v), v, tire=TireSourceConfig() if on else None)
        rows = []
        replay_offline(trace, c, None, on_cycle=lambda k, t, cy, rows=rows: rows.append(
            (cy.est.out[:4, [O_MU, O_LO, O_HI, O_STATUS]].copy(), cy.tire.use[:4].copy() if cy.tire_on else None,
             cy.tire.mu_t.copy() if cy.tire_on else None)))
        rec[on] = rows
    narrowed = estimated = 0
    for (a, use, mu_t), (b, _, _) in zip(rec[True], rec[False], strict=False):
        e = use == TF_ESTIMATE
        estimated += int(e.sum())
        assert np.all(b[e, 3] == ST_NOT_OBSERVABLE) and np.all(a[e, 3] == ST_VALID)
        assert np.all((a[e, 1] >= b[e, 1] - 1e-12) & (a[e, 2] <= b[e, 2] + 1e-12))
        assert np.all((a[e, 0] >= a[e, 1]) & (a[e, 0] <= a[e, 2]) & (a[e, 2] <= mu_t[e] + 0.15 + 1e-12))
        assert np.all(np.abs(a[e, 0] - 0.3) < 0.1)
        np.testing.assert_array_equal(a[~e, 3], b[~e, 3])
        np.testing.assert_array_equal(a[~e, 1], b[~e, 1])
        assert np.all((a[:, 2] <= b[:, 2] + 1e-12) | np.isnan(b[:, 2]))
        n = use == TF_NARROWED
        narrowed += int(n.sum())
        assert np.all(a[n, 2] <= mu_t[n] + 0.15 + 1e-12)
    assert estimated > 1000  # the source did act


def test_garbage_on_the_tire_ids_never_crashes_nor_reaches_the_outputs():
    """Random payloads, lengths and flags on the modules' IDs, mixed into the cornering fixture's first
    second: every cycle runs, the friction outputs stay what the vehicle sensors alone give (the source
    needs OK revolutions, and garbage makes none), and the codec counts the rejects."""
    from mufric_ecu.canio.frames import FRAME_BYTES, frame_fields, write_frame

    v = load_vehicle()
    trace = read_candump(fixture_trace("tire_cornering_mu03"))
    n = int(np.searchsorted(trace.frames.t_ns[:trace.n], trace.frames.t_ns[0] + 1_000_000_000))
    keep = [i for i in range(n) if frame_fields(trace.frames.rows[i])[0] in (0x100, 0x101)]  # vehicle frames only
    rng = np.random.default_rng(7)
    rows, times = [], []
    for i in keep:
        rows.append(trace.frames.rows[i].copy())
        times.append(int(trace.frames.t_ns[i]))
        if rng.random() < 0.8:
            r = np.zeros(FRAME_BYTES, np.uint8)
            write_frame(r, int(rng.choice([0x300, 0x301, 0x302, 0x303])), bytes(rng.integers(0, 256, 64, np.uint8)),
                        fd=bool(rng.random() < 0.9))
            r[4] = int(rng.choice([0, 8, 12, 64]))  # wrong lengths too
            rows.append(r)
            times.append(int(trace.frames.t_ns[i]) + 1)
    buf = FrameBuffer(len(rows))
    buf.rows[:], buf.t_ns[:] = np.array(rows), np.array(times, np.int64)
    buf.n = len(rows)
    from mufric_ecu.canio.candump import Trace

    mixed = Trace(buf, [0] * buf.n, ["vcan0"], lines=buf.n)
    outs = {}
    for on in (True, False):
        c = Cycle(load_profile("native", v), v, tire=TireSourceConfig() if on else None)
        rec = []
        replay_offline(mixed, c, None, on_cycle=lambda k, t, cy, rec=rec: rec.append(
            cy.est.out[:5, [O_MU, O_LO, O_HI, O_STATUS]].copy()))
        outs[on] = np.array(rec)
        if on:
            assert c.tire.ts[TS_OK] == 0
            assert int(c.tire.cstate[:-1, codec.MS_REJECTED].sum()) > 100  # CRC and length failures, counted
    np.testing.assert_array_equal(outs[True], outs[False])
