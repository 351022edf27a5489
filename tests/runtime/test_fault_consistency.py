"""Statuses and faults agree, and bounds never claim low grip without cause: every bundled Ford log replayed
from ten offsets into it (a service restarted at speed) with its timestamps rounded to 10 ms (loggers that
write two decimals)."""

from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import Trace, read_candump
from mufric_ecu.canio.frames import FrameBuffer
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ID_MU_ROAD, ID_MU_WHEEL, ST_DEGRADED, ST_INVALID, ST_VALID
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline

from .conftest import unexplained_statuses

FORD = sorted((Path(__file__).resolve().parents[2] / "fixtures" / "real" / "ford_fusion_2017").glob("*.candump.gz"))
OFFSETS = 10
ROUND_NS = 10_000_000


def cut_and_round(trace, start_s, round_ns):
    t = trace.frames.t_ns[: trace.n]
    keep = np.flatnonzero(t >= t[0] + int(start_s * 1e9))
    fb = FrameBuffer(keep.size)
    fb.rows[:] = trace.frames.rows[keep]
    fb.t_ns[:] = (t[keep] // round_ns) * round_ns
    fb.n = keep.size
    return Trace(fb, [], [])


@pytest.fixture(scope="module")
def ford_cuts():
    assert len(FORD) == 4
    v = load_vehicle("ford_fusion_2017")
    out = []
    for log in FORD:
        tr = read_candump(log)
        dur = (tr.frames.t_ns[tr.n - 1] - tr.frames.t_ns[0]) / 1e9
        for off in np.linspace(0.0, 0.8 * dur, OFFSETS):
            res = replay_offline(cut_and_round(tr, off, ROUND_NS), Cycle(load_profile("ford_fusion_2017", v), v))
            assert res.outputs is not None
            out.append((f"{log.name} +{off:.1f} s", decode_outputs(res.outputs)))
    return out


def test_every_invalid_or_degraded_value_is_explained_by_the_next_health_frame(ford_cuts):
    judged_all = 0
    for name, table in ford_cuts:
        judged, bad = unexplained_statuses(table)
        judged_all += judged
        assert bad == 0, f"{name}: {bad} of {judged} INVALID/DEGRADED samples without a fault bit"
    assert judged_all > 1000  # start-up INVALID and the Ford's missing pitch rate: the set is not empty


def test_no_low_upper_bound_and_no_value_without_a_status_that_carries_one(ford_cuts):
    carrying = 0
    for name, table in ford_cuts:
        cols = {n: i for i, n in enumerate(table.columns)}
        wheels = [(f"Status_{w}", f"MuHi_{w}", f"MuEst_{w}") for w in ("FL", "FR", "RL", "RR")]
        for ident, pairs in ((ID_MU_WHEEL, wheels), (ID_MU_ROAD, [("MuRoadStatus", "MuRoadHi", "MuRoad")])):
            rows = table.values[table.ids == ident]
            for s, hi, est in pairs:
                st = rows[:, cols[s]]
                bounded = st != ST_INVALID  # NOT_OBSERVABLE frames carry bounds too
                carrying += int(bounded.sum())
                assert not np.any(rows[bounded, cols[hi]] < 0.7), f"{name}: {s} upper bound below 0.7 on a dry road"
                usable = (st == ST_VALID) | (st == ST_DEGRADED)
                assert np.all(np.isnan(rows[~usable, cols[est]])), f"{name}: {est} without a VALID/DEGRADED status"
    assert carrying > 10000
