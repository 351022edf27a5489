"""mufric_ecu: real-time per-wheel tire-road friction estimation on a CAN gateway.

Data flow: frames in (canio) -> decode (dbc) -> estimate (estimation, kernels) -> encode (dbc) -> frames out.
"""

__version__ = "0.1.0"
