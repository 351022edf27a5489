"""AUTOSAR E2E profile 5 (CAN FD): CRC-16/CCITT-FALSE, table-driven, njit.

Profile 5 parameters (AUTOSAR PRS E2E, profile 5; see docs/references.md):
polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR, computed over
the payload after the two CRC bytes (offset 0), then over the 16-bit data ID, low
byte first. The CRC is stored little-endian in bytes 0-1, the 8-bit counter in byte 2.
"""

import numpy as np

from ..jit import njit

CRC16_POLY = 0x1021
CRC16_INIT = 0xFFFF


def _make_table(poly: int) -> np.ndarray:
    table = np.zeros(256, dtype=np.uint16)
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ poly) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
        table[i] = crc
    return table


# A constant of the algorithm, not a tunable: numba freezing it into the cache is what we want.
CRC16_TABLE = _make_table(CRC16_POLY)


@njit
def crc16_update(crc, data, start, stop):
    """CRC-16/CCITT-FALSE over ``data[start:stop]`` continuing from ``crc``."""
    for i in range(start, stop):
        crc = ((crc << 8) & 0xFFFF) ^ CRC16_TABLE[((crc >> 8) ^ data[i]) & 0xFF]
    return crc


@njit
def crc16_byte(crc, b):
    return ((crc << 8) & 0xFFFF) ^ CRC16_TABLE[((crc >> 8) ^ b) & 0xFF]


@njit
def e2e_p5_crc(data, offset, length, data_id):
    """Profile 5 CRC of a payload held in ``data[offset:offset + length]``."""
    crc = crc16_update(np.int64(CRC16_INIT), data, offset + 2, offset + length)
    crc = crc16_byte(crc, data_id & 0xFF)
    crc = crc16_byte(crc, (data_id >> 8) & 0xFF)
    return crc


@njit
def e2e_p5_check(data, offset, length, data_id):
    stored = np.int64(data[offset]) | (np.int64(data[offset + 1]) << 8)
    return e2e_p5_crc(data, offset, length, data_id) == stored


@njit
def e2e_p5_protect(data, offset, length, data_id):
    crc = e2e_p5_crc(data, offset, length, data_id)
    data[offset] = crc & 0xFF
    data[offset + 1] = (crc >> 8) & 0xFF
