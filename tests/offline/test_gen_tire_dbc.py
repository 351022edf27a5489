"""The in-tire sensor message set: committed file equals the generator's, parses with cantools, fits its bus."""

from pathlib import Path

import cantools

from mufric_ecu.offline import gen_tire_dbc
from mufric_ecu.offline.busload_report import report
from mufric_ecu.sim.tiresensor import TireSensorModel

DBC = Path(__file__).resolve().parents[2] / "dbc" / "mufric_tire.dbc"


def test_committed_dbc_is_the_generators():
    assert DBC.read_text() == gen_tire_dbc.dbc_text()  # regenerate: python -m mufric_ecu.offline.gen_tire_dbc


def test_blocks_carry_the_sensor_models_rate_and_fit_the_bus():
    db = cantools.database.load_file(str(DBC))
    m = db.get_message_by_name("TIRE_ACC_RR")
    assert m.is_fd and m.length == 64 and m.frame_id == 0x303
    n = sum(1 for s in m.signals if s.name.startswith("AccRadial"))
    assert n == gen_tire_dbc.N_SAMPLES and 1000.0 / m.cycle_time * n == TireSensorModel().fs_hz
    # a sample survives the round trip within its resolution
    data = {s.name: 0 for s in m.signals}
    data.update(AccRadial03=-3791.3, AccLateral03=212.37, BlockSeq=65535, RevStart=1, WheelId=3)
    back = db.decode_message(m.frame_id, db.encode_message(m.frame_id, data))
    assert abs(back["AccRadial03"] + 3791.3) <= 0.125 and abs(back["AccLateral03"] - 212.37) <= 0.025
    rep = report(db, DBC.name)
    assert rep["arb_bitrate"] == 1_000_000 and rep["data_bitrate"] == 8_000_000
    assert rep["scenarios"]["as_sent"]["load"] <= 0.70  # the budget for this interface
