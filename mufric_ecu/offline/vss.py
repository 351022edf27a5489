"""The product's output frames as COVESA VSS signals (the overlay ``vss/mufric.vspec`` on the standard
``Vehicle.ADAS.ESC.RoadFriction`` branch; docs/vss.md).

Percent = 100 x friction coefficient, clipped to [0, 100]. A number is published only where its status carries
one - MostProbable for VALID and DEGRADED, the bounds and the excitation for every status but INVALID - so a
consumer never reads an unknown friction as grip, high or low.
"""

import json
import math

from ..constants import ID_MU_ROAD, ID_MU_WHEEL, ST_DEGRADED, ST_INVALID, ST_VALID, STATUS_NAMES
from .decode import Table, format_t

ROAD = "Vehicle.ADAS.ESC.RoadFriction"
WHEEL_INSTANCES = {"FL": "Row1.Left", "FR": "Row1.Right", "RL": "Row2.Left", "RR": "Row2.Right"}


def percent(mu: float) -> float:
    return round(min(max(100.0 * mu, 0.0), 100.0), 2)


def _status(code: float) -> int:
    return int(code) if math.isfinite(code) and int(code) in STATUS_NAMES else ST_INVALID


def _values(prefix: str, status: int, est: float, lo: float, hi: float, exc: float | None) -> dict:
    out: dict[str, float | str] = {f"{prefix}.Status": STATUS_NAMES[status]}
    if status in (ST_VALID, ST_DEGRADED) and math.isfinite(est):
        out[f"{prefix}.MostProbable"] = percent(est)
    if status != ST_INVALID:
        for leaf, v in (("LowerBound", lo), ("UpperBound", hi)) + ((("Excitation", exc),) if exc is not None else ()):
            if math.isfinite(v):
                out[f"{prefix}.{leaf}"] = percent(v)
    return out


def vss_records(table: Table):
    """One record per friction frame of ``table`` (decode_outputs'): {"t", "frame", "values": {path: value}}.
    Health frames have no VSS nodes and give no record."""
    cols = {n: i for i, n in enumerate(table.columns)}
    for i in range(table.values.shape[0]):
        ident = int(table.ids[i])
        row = table.values[i]
        values: dict[str, float | str] = {}
        if ident == ID_MU_WHEEL:
            for w, inst in WHEEL_INSTANCES.items():
                values.update(_values(f"{ROAD}.Wheel.{inst}", _status(row[cols[f"Status_{w}"]]),
                                      row[cols[f"MuEst_{w}"]], row[cols[f"MuLo_{w}"]], row[cols[f"MuHi_{w}"]],
                                      row[cols[f"Excitation_{w}"]]))
        elif ident == ID_MU_ROAD:
            values.update(_values(ROAD, _status(row[cols["MuRoadStatus"]]), row[cols["MuRoad"]],
                                  row[cols["MuRoadLo"]], row[cols["MuRoadHi"]], None))
        else:
            continue
        yield {"t": format_t(int(table.t_ns[i])), "frame": f"0x{ident:X}", "values": values}


def write_jsonl(table: Table, fh) -> int:
    n = 0
    for rec in vss_records(table):
        fh.write(json.dumps(rec) + "\n")
        n += 1
    return n
