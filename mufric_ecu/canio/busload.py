"""Worst-case CAN frame durations and bus load (bit stuffing included).

Classic CAN (docs/references.md, after Davis et al.): a frame of ``s``
data bytes takes ``g + 8s + 13 + floor((g + 8s - 1) / 4)`` bit times, with g = 34
(11-bit ID) or 54 (29-bit ID); this includes the 3-bit inter-frame space.

CAN FD (ISO 11898-1:2015): the arbitration phase (SOF, ID, RRS, IDE, FDF, res, BRS
for base frames; plus SRR and 18 ID bits for extended ones) and the end of frame
(ACK slot, ACK delimiter, 7 EOF, 3 IFS) run at the nominal rate; with BRS, ESI,
DLC, data, stuff count, CRC (17 bits up to 16 data bytes, 21 above) and the CRC
delimiter run at the data rate. Dynamic stuffing, worst case one bit per four
after the first, covers SOF to the end of the data field; the stuff count and CRC
carry fixed stuff bits, one per four bits. Without BRS everything runs nominal.
"""

import math
from dataclasses import dataclass


def classic_frame_bits(n_bytes: int, extended: bool = False) -> int:
    g = 54 if extended else 34
    return g + 8 * n_bytes + 13 + (g + 8 * n_bytes - 1) // 4


def fd_frame_time_s(n_bytes: int, arb_bps: float, data_bps: float, extended: bool = False, brs: bool = True) -> float:
    arb_bits = 17 + (20 if extended else 0)  # SOF..BRS
    data_bits = 1 + 4 + 8 * n_bytes  # ESI, DLC, data
    stuff_total = (arb_bits + data_bits - 1) // 4
    stuff_arb = (arb_bits - 1) // 4
    crc_len = 17 if n_bytes <= 16 else 21
    fixed = 4 + crc_len + math.ceil((4 + crc_len) / 4)  # stuff count, CRC, fixed stuff bits
    tail_nominal = 1 + 1 + 7 + 3  # ACK slot, ACK delimiter, EOF, IFS
    nominal = arb_bits + stuff_arb + tail_nominal
    fast = data_bits + (stuff_total - stuff_arb) + fixed + 1  # + CRC delimiter
    if not brs:
        return (nominal + fast) / arb_bps
    return nominal / arb_bps + fast / data_bps


def frame_time_s(n_bytes: int, fd: bool, arb_bps: float, data_bps: float, extended: bool = False) -> float:
    if fd:
        return fd_frame_time_s(n_bytes, arb_bps, data_bps, extended)
    return classic_frame_bits(n_bytes, extended) / arb_bps


@dataclass(frozen=True)
class LoadRow:
    name: str
    frame_id: int
    n_bytes: int
    fd: bool
    rate_hz: float
    frame_us: float

    @property
    def load(self) -> float:
        return self.rate_hz * self.frame_us * 1e-6


def bus_load(rows) -> float:
    return sum(r.load for r in rows)
