"""The one table of rates and bus timing the whole product uses.

Inputs and friction outputs run at the cycle rate; the health frame at HEALTH_HZ.
Bitrates: 500 kbit/s arbitration, 5 Mbit/s CAN FD data phase (see dbc/README.md for
the bus-load arithmetic that chose 5 over 2 Mbit/s).
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Rates:
    cycle_hz: int = 1000
    health_hz: int = 10
    output_divisor: int = 1  # friction frames every Nth cycle
    input_hz: int = 1000  # native input rate
    arb_bitrate: int = 500_000
    data_bitrate: int = 5_000_000
    timeout_periods: int = 10  # a message times out after this many missed periods (opendbc rule)

    @property
    def cycle_ns(self) -> int:
        return 1_000_000_000 // self.cycle_hz

    @property
    def output_hz(self) -> float:
        return self.cycle_hz / self.output_divisor


RATES = Rates()
