"""Real-car replay: the four Ford Fusion logs through the service, as process-replay regression tests
against committed references, with plausibility checks for a dry public road."""

import gzip

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.constants import (
    F_AZ_MISSING,
    F_PITCH_MISSING,
    F_STEER_MISSING,
    ST_DEGRADED,
    ST_NOT_OBSERVABLE,
    ST_VALID,
)
from mufric_ecu.offline import regress
from mufric_ecu.runtime.offline import replay_offline


@pytest.fixture(scope="module")
def replays(ford_logs, tmp_path_factory):
    d = tmp_path_factory.mktemp("regress")
    return {log.name: regress.outputs_table(log, d) for log in ford_logs}


def test_outputs_match_the_committed_references(replays, ford_logs):
    for log in ford_logs:
        res, table = replays[log.name]
        assert regress.compare(table, regress.ref_path(log)) == []


def test_dry_road_plausibility(replays):
    for name, (_res, table) in replays.items():
        cols = {n: i for i, n in enumerate(table.columns)}
        wheel = table.values[table.ids == 0x180]
        for w in ("FL", "FR", "RL", "RR"):
            st = wheel[:, cols[f"Status_{w}"]]
            hi = wheel[:, cols[f"MuHi_{w}"]]
            est = wheel[:, cols[f"MuEst_{w}"]]
            usable = (st == ST_VALID) | (st == ST_DEGRADED)
            assert not np.any(hi[usable] < 0.7), name  # no false low-friction report
            assert np.mean(st == ST_NOT_OBSERVABLE) > 0.8, name  # steady driving: mostly not observable
            # a value on the bus only where the status carries one
            assert np.all(np.isnan(est[~usable])), name



def test_faults_only_those_the_data_contain(ford_logs):
    """After the first frames of every message have arrived (300 ms): the pitch rate this car lacks,
    and missing inputs only across the 50 km/h log's 0.7 s gap in the capture."""
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.constants import F_CORE_MISSING
    from mufric_ecu.runtime.cycle import Cycle

    for log in ford_logs:
        seen = []
        v = load_vehicle("ford_fusion_2017")
        c = Cycle(load_profile("ford_fusion_2017", v), v)
        replay_offline(read_candump(log), c, None,
                       on_cycle=lambda k, t, cy, seen=seen: seen.append(cy.faults) if k > 300 else 0)
        f = np.array(seen)
        assert np.all(f & F_PITCH_MISSING)
        missing = (f & (F_CORE_MISSING | F_AZ_MISSING | F_STEER_MISSING)) != 0
        if "50km" in log.name:
            assert 0 < missing.sum() < 800  # the capture's gap (counter jump of 73 frames)
        else:
            assert missing.sum() == 0, log.name


def test_regress_command_reports_ok(ford_logs, capsys):
    assert regress.main(["--logs", str(ford_logs[0].parent)]) == 0
    out = capsys.readouterr().out
    assert out.count(", OK") == len(ford_logs)


@pytest.mark.parametrize("damage", ["cut_mid_line", "binary_garbage", "time_backwards", "unknown_id_flood"])
def test_damaged_real_log_is_handled(ford_logs, tmp_path, damage):
    text = gzip.decompress(ford_logs[0].read_bytes()).decode("ascii")
    lines = text.splitlines()
    if damage == "cut_mid_line":
        body = text[: len(text) // 2 + 17]  # ends inside a line
    elif damage == "binary_garbage":
        body = "\n".join(lines[:3000]) + "\n\x00\xff\xfe garbage \x01\x02\n" * 50 + "\n".join(lines[3000:])
    elif damage == "time_backwards":
        lines[4000], lines[4001] = lines[4001], lines[4000]
        back = lines[5000].replace("(1487341", "(1487340", 1)  # one line a thousand seconds early
        body = "\n".join(lines[:5000] + [back] + lines[5001:])
    else:
        flood = [f"{ln.split()[0]} can0 6AB#0011223344556677" for ln in lines[2000:2500]]
        body = "\n".join(lines[:2000] + flood + lines[2000:])
    p = tmp_path / "damaged.candump"
    p.write_bytes(body.encode("latin-1"))
    tr = read_candump(p)  # lenient: never raises on content
    res, cycle = regress.replay(p)  # the service copes: no crash, no Inf
    assert res.cycles > 1000
    assert np.all(~np.isinf(cycle.est.out))
    if damage == "binary_garbage":
        assert tr.skipped == 50
    if damage == "time_backwards":
        assert tr.time_backwards >= 1
    if damage == "cut_mid_line":
        assert tr.skipped <= 1
