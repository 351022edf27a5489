"""Loggers that write fewer decimals: the same trace with its timestamps rounded to 1 ms or to 10 ms gives the same
statuses on at least 99 % of wheel-cycles and VALID estimates within 0.05 (the tolerance stated before measuring;
since 2026-12-24 at the same frame or, where an estimate steps, within the rounding of its time), on every simulated
fixture and Ford log. On the 1 kHz fixtures 10 ms stamps put ten frames on one stamp: the sample clock counts in the
receive times' resolution there (dbc/codec.py sample_clock_update; before, its restarts on the sawtooth gave 77-99 %
same statuses and VALID values up to 0.23 apart)."""

from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import Trace, read_candump
from mufric_ecu.canio.frames import FrameBuffer
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ID_MU_WHEEL, ST_VALID
from mufric_ecu.estimation.tiresource import TireSourceConfig
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline
from mufric_ecu.sim.fixtures import ALL_FIXTURES, fixture_trace
from mufric_ecu.sim.truth import load_truth, truth_path

ROOT = Path(__file__).resolve().parents[2]
FORD = sorted((ROOT / "fixtures" / "real" / "ford_fusion_2017").glob("*.candump.gz"))
W = ("FL", "FR", "RL", "RR")
TOL = 0.05


def _rounded(tr, r):
    fb = FrameBuffer(tr.n)
    fb.rows[:] = tr.frames.rows[: tr.n]
    fb.t_ns[:] = (tr.frames.t_ns[: tr.n] // r) * r
    fb.n = tr.n
    return Trace(fb, [], [])


def _wheels(tr, profile, vehicle, tire):
    v = load_vehicle(vehicle)
    res = replay_offline(tr, Cycle(load_profile(profile, v), v, tire=TireSourceConfig() if tire else None))
    t = decode_outputs(res.outputs)
    cols = {n: i for i, n in enumerate(t.columns)}
    sel = t.ids == ID_MU_WHEEL
    rows = t.values[sel]
    return rows[:, [cols[f"Status_{w}"] for w in W]], rows[:, [cols[f"MuEst_{w}"] for w in W]], t.t_ns[sel]


def _jobs():
    jobs = [(p, "ford_fusion_2017", "ford_fusion_2017", False, (1_000_000, 10_000_000)) for p in FORD]
    for n in ALL_FIXTURES:
        _, meta = load_truth(truth_path(fixture_trace(n)))
        jobs.append((fixture_trace(n), "native", "bmw_320i", bool(meta.get("tire_sensor")), (1_000_000, 10_000_000)))
    return jobs


@pytest.fixture(scope="module")
def compared():
    assert len(FORD) == 4
    out = []
    for path, profile, vehicle, tire, roundings in _jobs():
        tr = read_candump(path)
        s0, e0, t0 = _wheels(tr, profile, vehicle, tire)
        for r in roundings:
            s1, e1, _ = _wheels(_rounded(tr, r), profile, vehicle, tire)
            k = min(len(s0), len(s1))
            out.append((f"{Path(path).name} at {r // 1_000_000} ms", s0[:k], e0[:k], s1[:k], e1[:k], t0[:k], r))
    return out


def test_statuses_agree_on_99_percent_of_wheel_cycles(compared):
    for name, s0, _, s1, _, _, _ in compared:
        assert np.mean(s0 == s1) >= 0.99, (name, float(np.mean(s0 == s1)))


def test_valid_estimates_agree_within_the_stated_tolerance(compared):
    """Within TOL of the other trace's VALID estimate at the same output frame, or of one it gave within the
    rounding of the frame's time: a rounded stamp moves a sample by up to that much, and an estimate that steps
    (a held value replaced by a new observation: demo_drive's RR 0.81 -> 0.91 at an ABS stop's onset, 7 ms apart
    at 10 ms) steps as much later or earlier."""
    n = 0
    for name, s0, e0, s1, e1, t0, r in compared:
        both = (s0 == ST_VALID) & (s1 == ST_VALID) & np.isfinite(e0) & np.isfinite(e1)
        n += int(both.sum())
        moved = np.argwhere(both & (np.abs(e0 - e1) > TOL + 1e-9))
        for j, w in moved:
            near = (np.abs(t0 - t0[j]) <= r) & (s0[:, w] == ST_VALID)
            assert np.any(np.abs(e0[near, w] - e1[j, w]) <= TOL + 1e-9), (name, W[w], int(t0[j]), e0[j, w], e1[j, w])
        assert len(moved) <= 0.001 * max(int(both.sum()), 1), (name, len(moved))  # a step moved is the exception
    assert n > 100_000  # the fixtures' VALID estimates: the set is not empty
