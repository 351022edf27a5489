"""The constants module against the DBC it mirrors, the version against the installed metadata, and the numba
cache's key against the DBC."""

import importlib.metadata
import shutil
from pathlib import Path

import mufric_ecu
from mufric_ecu import constants as C
from mufric_ecu import jit
from mufric_ecu.dbc.database import native_dbc


def test_message_ids_are_the_dbcs():
    db = native_dbc()
    ids = {m.name: m.frame_id for m in db.messages}
    assert ids["MUFRIC_IN"] == C.ID_IN and ids["MUFRIC_TORQUE"] == C.ID_TORQUE
    assert (ids["MUFRIC_MU_WHEEL"], ids["MUFRIC_MU_ROAD"], ids["MUFRIC_HEALTH"]) == C.OUTPUT_IDS


def test_status_and_service_state_codes_are_the_dbcs_value_tables():
    db = native_dbc()
    wheel = db.get_message_by_name("MUFRIC_MU_WHEEL")
    tables = [wheel.get_signal_by_name(f"Status_{w}").choices for w in ("FL", "FR", "RL", "RR")]
    tables.append(db.get_message_by_name("MUFRIC_MU_ROAD").get_signal_by_name("MuRoadStatus").choices)
    for t in tables:
        assert {int(k): str(v) for k, v in t.items()} == C.STATUS_NAMES
    state = db.get_message_by_name("MUFRIC_HEALTH").get_signal_by_name("ServiceState").choices
    assert {int(k): str(v) for k, v in state.items()} == C.SERVICE_STATE_NAMES


def test_fault_bits_are_distinct_single_bits_and_all_named():
    health = [v for k, v in vars(C).items() if k.startswith("FAULT_") and isinstance(v, int)]
    est = [v for k, v in vars(C).items() if k.startswith("F_") and isinstance(v, int)]
    for bits in (health, est):
        assert len(bits) >= 10 and len(set(bits)) == len(bits)
        assert all(b > 0 and b & (b - 1) == 0 for b in bits)
    assert set(C.FAULT_NAMES) == set(health)
    # ActiveFaults is a 32-bit signal
    assert max(health) < 2**32


def test_version_is_written_once():
    assert mufric_ecu.__version__ == importlib.metadata.version("mufric-ecu")


def test_numba_cache_key_covers_the_product_dbc(tmp_path):
    src = Path(jit.__file__).resolve().parent
    dbc = tmp_path / "dbc"
    dbc.mkdir()
    shutil.copy(jit._dbc_dir() / "mufric.dbc", dbc / "mufric.dbc")
    a = jit._source_hash(src, dbc)
    assert jit._source_hash(src, dbc) == a  # deterministic
    (dbc / "mufric.dbc").write_text((dbc / "mufric.dbc").read_text().replace('0 "VALID"', '0 "OK"'))
    assert jit._source_hash(src, dbc) != a
    assert jit.CACHE_DIR.name == jit._source_hash()


def test_numba_cache_key_covers_every_package_source(tmp_path):
    """numba's own cache notices only a function's own file: the cache directory is named after all sources,
    so an edit of a layout constant that a kernel in another module reads moves to a fresh cache."""
    src = Path(jit.__file__).resolve().parent
    root = tmp_path / "mufric_ecu"
    shutil.copytree(src, root, ignore=shutil.ignore_patterns("__pycache__"))
    dbc = jit._dbc_dir()
    a = jit._source_hash(root, dbc)
    assert a == jit._source_hash(src, dbc)
    layout = root / "estimation" / "layout.py"
    layout.write_text(layout.read_text().replace("NN_IN = 12", "NN_IN = 12  # edited"))
    assert jit._source_hash(root, dbc) != a
