"""Unit conversion of decoded DBC values to the logical inputs' units: value = dbc_value * k + c."""

import math
from collections.abc import Callable

from ..errors import ConfigError

G0 = 9.80665  # standard gravity, m/s^2 (ISO 80000-3)

_ALIASES = {
    "m/s^2": "m/s^2", "m/s2": "m/s^2", "m/s²": "m/s^2", "mps2": "m/s^2", "g": "g",
    "rad/s": "rad/s", "deg/s": "deg/s", "°/s": "deg/s", "dps": "deg/s",
    "rpm": "rpm", "m/s": "m/s", "km/h": "km/h", "kph": "km/h", "kmh": "km/h",
    "deg": "deg", "°": "deg", "rad": "rad",
    "nm": "Nm", "n.m": "Nm", "n*m": "Nm", "n m": "Nm", "knm": "kNm",
}

# per conversion family: unit -> k (or a callable of the rolling radius)
_FACTORS: dict[str, dict[str, float | Callable[[float], float]]] = {
    "accel": {"m/s^2": 1.0, "g": G0},
    "rate": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "wheel": {"rad/s": 1.0, "deg/s": math.pi / 180.0, "rpm": 2.0 * math.pi / 60.0,
              "m/s": lambda r: 1.0 / r, "km/h": lambda r: 1.0 / (3.6 * r)},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi},
    "angle_rate": {"deg/s": 1.0, "rad/s": 180.0 / math.pi},
    "torque": {"Nm": 1.0, "kNm": 1000.0},
}


def normalise_unit(unit: str) -> str:
    u = (unit or "").strip()
    return _ALIASES.get(u.lower(), _ALIASES.get(u, u))


def conversion_factor(unit: str, kind: str, rolling_radius_m: float, where: str) -> float:
    u = normalise_unit(unit)
    table = _FACTORS[kind]
    if u not in table:
        raise ConfigError(f"{where}: cannot convert unit {unit!r} for a {kind} input (known: {', '.join(table)})")
    f = table[u]
    return f(rolling_radius_m) if callable(f) else f
