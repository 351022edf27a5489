"""Vehicle configuration: YAML -> validated frozen dataclass.

Geometry and masses shared by estimator and simulator. Shipped files live in
``config/vehicles/`` and are selectable by name (``--vehicle bmw_320i``) or path.
"""

import hashlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..resources import resolve
from .yamlio import check_keys, load_yaml, number

DEFAULT_VEHICLE = "bmw_320i"
CORNERS = ("fl", "fr", "rl", "rr")

_KEYS = {"name", "description", "mass_kg", "sprung_mass_kg", "unsprung_mass_kg", "lf_m", "lr_m", "track_front_m",
         "track_rear_m", "cg_height_m", "rolling_radius_m", "steering_ratio", "imu_position_m", "estimator", "plant"}
_OPTIONAL = {"description", "estimator", "plant"}


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass_kg: float
    sprung_mass_kg: float
    unsprung_mass_kg: tuple  # fl, fr, rl, rr
    lf_m: float
    lr_m: float
    track_front_m: float
    track_rear_m: float
    cg_height_m: float
    rolling_radius_m: float
    steering_ratio: float
    imu_position_m: tuple  # x, y, z from the centre of mass, ISO 8855
    # Sections owned by other layers, kept as read (LineDicts, with line numbers for errors): the estimator
    # validates ``estimator:`` (estimation/tunables.py: estimator_config), the simulator ``plant:`` (sim/params.py)
    estimator: dict | None = None
    plant: dict | None = None
    source: str = ""
    sha256: str = ""

    @property
    def wheelbase_m(self) -> float:
        return self.lf_m + self.lr_m

    @property
    def sprung_corner_kg(self) -> tuple:
        """Sprung mass over each corner (fl, fr, rl, rr) from the static axle load split."""
        L = self.wheelbase_m
        front = self.sprung_mass_kg * self.lr_m / L / 2.0
        rear = self.sprung_mass_kg * self.lf_m / L / 2.0
        return (front, front, rear, rear)


def load_vehicle(name_or_path: str | Path = DEFAULT_VEHICLE) -> Vehicle:
    path = resolve("vehicles", name_or_path)
    d = load_yaml(path)
    check_keys(d, _KEYS, required=_KEYS - _OPTIONAL, what="vehicle configuration")
    um = d["unsprung_mass_kg"]
    if not hasattr(um, "lines"):
        raise ConfigError(f"{d.where('unsprung_mass_kg')}: 'unsprung_mass_kg' must map fl/fr/rl/rr to kg")
    check_keys(um, set(CORNERS), required=CORNERS, what="unsprung_mass_kg")
    imu = d["imu_position_m"]
    if not (isinstance(imu, list) and len(imu) == 3 and all(isinstance(x, (int, float)) for x in imu)):
        raise ConfigError(f"{d.where('imu_position_m')}: 'imu_position_m' must be [x, y, z] in metres")
    v = Vehicle(
        name=str(d["name"]),
        mass_kg=number(d, "mass_kg", 100, 60000),
        sprung_mass_kg=number(d, "sprung_mass_kg", 50, 60000),
        unsprung_mass_kg=tuple(number(um, c, 1, 2000) for c in CORNERS),
        lf_m=number(d, "lf_m", 0.1, 10),
        lr_m=number(d, "lr_m", 0.1, 10),
        track_front_m=number(d, "track_front_m", 0.5, 4),
        track_rear_m=number(d, "track_rear_m", 0.5, 4),
        cg_height_m=number(d, "cg_height_m", 0.05, 4),
        rolling_radius_m=number(d, "rolling_radius_m", 0.1, 2),
        steering_ratio=number(d, "steering_ratio", 1, 40),
        imu_position_m=tuple(float(x) for x in imu),
        estimator=d.get("estimator"),
        plant=d.get("plant") or {},
        source=str(path),
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
    )
    if v.sprung_mass_kg + sum(v.unsprung_mass_kg) > v.mass_kg * 1.05 or v.sprung_mass_kg >= v.mass_kg:
        raise ConfigError(f"{d.where('sprung_mass_kg')}: sprung + unsprung masses exceed mass_kg")
    return v
