import numpy as np
from cantools.autosar.end_to_end import compute_profile5_crc
from hypothesis import given, settings
from hypothesis import strategies as st

from mufric_ecu.dbc.e2e import crc16_update, e2e_p5_check, e2e_p5_crc, e2e_p5_protect


def test_crc16_ccitt_false_check_value():
    # Published check value of CRC-16/CCITT-FALSE (Greg Cook's CRC catalogue): "123456789" -> 0x29B1
    data = np.frombuffer(b"123456789", dtype=np.uint8)
    assert crc16_update(0xFFFF, data, 0, 9) == 0x29B1


def test_crc16_empty_is_init():
    assert crc16_update(0xFFFF, np.zeros(4, np.uint8), 2, 2) == 0xFFFF


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=4, max_size=64), st.integers(0, 0xFFFF))
def test_profile5_crc_matches_cantools(payload, data_id):
    data = np.frombuffer(payload, dtype=np.uint8).copy()
    assert e2e_p5_crc(data, 0, len(payload), data_id) == compute_profile5_crc(payload, data_id)


@settings(max_examples=100, deadline=None)
@given(st.binary(min_size=4, max_size=64), st.integers(0, 0xFFFF), st.integers(0, 63), st.integers(0, 7))
def test_protect_then_check_and_single_bit_flip_detected(payload, data_id, byte, bit):
    buf = np.zeros(8 + 64, dtype=np.uint8)
    buf[8:8 + len(payload)] = np.frombuffer(payload, dtype=np.uint8)
    e2e_p5_protect(buf, 8, len(payload), data_id)
    assert e2e_p5_check(buf, 8, len(payload), data_id)
    assert not e2e_p5_check(buf, 8, len(payload), data_id ^ 1)
    byte %= len(payload)
    buf[8 + byte] ^= 1 << bit
    assert not e2e_p5_check(buf, 8, len(payload), data_id)
