"""Scenario YAML -> validated frozen ``Scenario``; grids expand into one scenario per combination.

Format (every key but ``duration_s`` optional; see ``sim/scenarios/`` for the library)::

    name: song_t3_1                 # default: the file's stem
    description: ...
    duration_s: 10
    vehicle: bmw_320i               # shipped name or path; --vehicle overrides
    profile: native                 # signal profile the trace is encoded with; --profile overrides
    seed: 1                         # sensor noise and frame jitter (the plant is deterministic)
    initial: {speed_kmh: 77.1, lead_in_s: 1}   # lead_in_s: cruise at the initial speed first (straight, speed
                                    #   held, no torque profile): the service has run before the manoeuvre,
                                    #   as on a car; every time and distance below counts from its end
    road:                           # peak longitudinal friction at nominal load (the truth label)
      along: time                   # or distance (m along the path; 0 = where the rear axle starts)
      mu: 0.8                       # a number, or breakpoints [[x, mu], ...] (linear between, held
      left: ...  right: ...         #   at the ends; a repeated x is a step); split by side or
      fl: ...                       #   per wheel (fl, fr, rl, rr) instead of mu
    driver:
      speed_kmh: [[0, 40], [9, 40]]     # PI speed control on the target (off where brake_torque_nm > 0)
      torque_per_wheel_nm: 150          # open-loop drive torque on every wheel (Song 2017 Tables 2, 3)
      drive_torque_nm: [[0, 0], ...]    # total open-loop drive torque, split by the plant's drivetrain
      brake_torque_nm: [[9.5, 0], [9.6, 3000]]  # total brake torque, split by brake_front_share
      steer_wheel_deg: 90               # number or breakpoints [[t, deg], ...], positive left
      steer_ramp_s: 0.3                 # fade steer_wheel_deg in from 0 over this time (default 0)
      steer_sine: {amplitude_deg: 60, frequency_hz: 0.5, start_s: 1, cycles: 1}
      path: iso3888_1                   # pure-pursuit path following instead of a steering profile
                                        # (none of the three: the driver keeps a straight lane)
      abs: true                         # slip limiters (plant.slip_limit)
      tcs: false
    sensors: {noise: true}              # false: ideal sensors (the DBC's resolution still applies)
                                        # torque_gain: [1.1, 1.0, 1.1, 1.0] scales the reported wheel
                                        # torques (a brake-pressure estimate's pad-friction error)
                                        # tire: true adds the in-tire accelerometer modules' frames
                                        # (dbc/mufric_tire.dbc, channel vcan1; sim/tireframes.py)
    grid:                               # optional: one run per combination, named <name>_<index>
      road.mu: [0.2, 0.5]
      driver.steer_wheel_deg: [0, 90, -90]
"""

import copy
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config.yamlio import LineDict, check_keys, load_yaml, number
from ..errors import ConfigError
from ..resources import data_dir

_TOP = {"name", "description", "duration_s", "vehicle", "profile", "seed", "initial", "road", "driver", "sensors",
        "grid"}
_ROAD = {"along", "mu", "left", "right", "fl", "fr", "rl", "rr"}
_DRIVER = {"speed_kmh", "torque_per_wheel_nm", "drive_torque_nm", "brake_torque_nm", "steer_wheel_deg",
           "steer_ramp_s", "steer_sine", "path", "abs", "tcs"}
_SINE = {"amplitude_deg", "frequency_hz", "start_s", "cycles"}
PATHS = ("iso3888_1",)
MAX_DURATION_S = 3600.0


@dataclass(frozen=True)
class Breakpoints:
    """A piecewise-linear profile: x strictly increasing after step nudging, held beyond the ends."""
    x: tuple
    y: tuple

    def sample(self, xq: np.ndarray) -> np.ndarray:
        return np.interp(xq, np.asarray(self.x), np.asarray(self.y))


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration_s: float
    vehicle: str
    profile: str
    seed: int
    speed0_kmh: float
    road_along: str
    road_mu: tuple  # Breakpoints per wheel fl, fr, rl, rr
    speed_kmh: Breakpoints | None
    torque_per_wheel_nm: Breakpoints | None
    drive_torque_nm: Breakpoints | None
    brake_torque_nm: Breakpoints | None
    steer_wheel_deg: Breakpoints | None
    steer_ramp_s: float
    steer_sine: tuple | None  # (amplitude_deg, frequency_hz, start_s, cycles)
    path: str | None
    abs: bool
    tcs: bool
    noise: bool
    source: str = ""
    tire_sensor: bool = False
    torque_gain: tuple = (1.0, 1.0, 1.0, 1.0)  # reported / true wheel torque, fl, fr, rl, rr
    lead_in_s: float = 0.0  # cruise before the manoeuvre (the trace is this much longer)

    @property
    def n_samples(self) -> int:
        return int(round((self.lead_in_s + self.duration_s) * 1000))


def breakpoints(d: LineDict, key, lo, hi) -> Breakpoints:
    v = d[key]
    where = d.where(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if not lo <= v <= hi:
            raise ConfigError(f"{where}: {key!r} = {v} out of range [{lo}, {hi}]")
        return Breakpoints((0.0,), (float(v),))
    if not isinstance(v, list) or not v:
        raise ConfigError(f"{where}: {key!r} must be a number or a list of [x, value] pairs")
    xs: list[float] = []
    ys: list[float] = []
    for pair in v:
        if (not isinstance(pair, list) or len(pair) != 2
                or any(isinstance(e, bool) or not isinstance(e, (int, float)) for e in pair)):
            raise ConfigError(f"{where}: {key!r}: each breakpoint must be [x, value], got {pair!r}")
        x, y = float(pair[0]), float(pair[1])
        if not lo <= y <= hi:
            raise ConfigError(f"{where}: {key!r}: value {y} out of range [{lo}, {hi}]")
        if xs and x < xs[-1]:
            raise ConfigError(f"{where}: {key!r}: breakpoints must not go back ({x} after {xs[-1]})")
        if xs and x == xs[-1]:
            x = xs[-1] + 1e-9  # a step: np.interp needs increasing x
        xs.append(x)
        ys.append(y)
    return Breakpoints(tuple(xs), tuple(ys))


def _road(d: LineDict) -> tuple:
    check_keys(d, _ROAD, what="road")
    along = d.get("along", "time")
    if along not in ("time", "distance"):
        raise ConfigError(f"{d.where('along')}: road.along must be 'time' or 'distance', got {along!r}")
    given = [k for k in ("mu", "left", "right", "fl", "fr", "rl", "rr") if k in d]
    wheels = {}
    if "mu" in d:
        if len(given) > 1:
            raise ConfigError(f"{d.where('mu')}: give road.mu, or left/right, or fl/fr/rl/rr, not both")
        wheels = dict.fromkeys(("fl", "fr", "rl", "rr"), breakpoints(d, "mu", 0.0, 2.0))
    elif "left" in d or "right" in d:
        for side, ws in (("left", ("fl", "rl")), ("right", ("fr", "rr"))):
            if side not in d:
                raise ConfigError(f"{d.where()}: road has {'left' if side == 'right' else 'right'} but not {side}")
            for w in ws:
                wheels[w] = breakpoints(d, side, 0.0, 2.0)
        if any(k in d for k in ("fl", "fr", "rl", "rr")):
            raise ConfigError(f"{d.where()}: give left/right or fl/fr/rl/rr, not both")
    else:
        for w in ("fl", "fr", "rl", "rr"):
            if w not in d:
                raise ConfigError(f"{d.where()}: road needs mu, left/right, or all of fl, fr, rl, rr")
            wheels[w] = breakpoints(d, w, 0.0, 2.0)
    return along, tuple(wheels[w] for w in ("fl", "fr", "rl", "rr"))


def _flag(d, key, default):
    v = d.get(key, default)
    if not isinstance(v, bool):
        raise ConfigError(f"{d.where(key)}: {key!r} must be true or false, got {v!r}")
    return v


def _mapping(d, key):
    v = d.get(key)
    if v is None:
        e = LineDict()
        e.lines, e.source, e.line = {}, d.source, d.lines.get(key)
        return e
    if not isinstance(v, dict):
        raise ConfigError(f"{d.where(key)}: {key!r} must be a mapping")
    return v


def _driver(d: LineDict) -> dict:
    check_keys(d, _DRIVER, what="driver")
    out: dict[str, Any] = {}
    for key, lo, hi in (("speed_kmh", 0.0, 300.0), ("torque_per_wheel_nm", 0.0, 5000.0),
                        ("drive_torque_nm", 0.0, 20000.0), ("brake_torque_nm", 0.0, 40000.0),
                        ("steer_wheel_deg", -1080.0, 1080.0)):
        out[key] = breakpoints(d, key, lo, hi) if key in d else None
    steering = [k for k in ("steer_wheel_deg", "steer_sine", "path") if k in d]
    if len(steering) > 1:
        raise ConfigError(f"{d.where(steering[1])}: give one of steer_wheel_deg, steer_sine, path")
    out["steer_ramp_s"] = number(d, "steer_ramp_s", 0.0, 60.0, default=0.0)
    out["steer_sine"] = None
    if "steer_sine" in d:
        s = _mapping(d, "steer_sine")
        check_keys(s, _SINE, required=("amplitude_deg", "frequency_hz"), what="driver.steer_sine")
        out["steer_sine"] = (number(s, "amplitude_deg", -1080, 1080), number(s, "frequency_hz", 0.01, 20),
                             number(s, "start_s", 0, MAX_DURATION_S, default=0.0),
                             number(s, "cycles", 0.25, 1000, default=1.0))
    path = d.get("path")
    if path is not None and path not in PATHS:
        raise ConfigError(f"{d.where('path')}: unknown path {path!r} (available: {', '.join(PATHS)})")
    out["path"] = path
    out["abs"] = _flag(d, "abs", True)
    out["tcs"] = _flag(d, "tcs", False)
    return out


def scenario_from_dict(d: LineDict, name: str) -> Scenario:
    check_keys(d, _TOP, required=("duration_s",), what="scenario")
    initial = _mapping(d, "initial")
    check_keys(initial, {"speed_kmh", "lead_in_s"}, what="initial")
    sensors = _mapping(d, "sensors")
    check_keys(sensors, {"noise", "tire", "torque_gain"}, what="sensors")
    along, mu = _road(_mapping(d, "road")) if "road" in d else ("time", (Breakpoints((0.0,), (1.0,)),) * 4)
    drv = _driver(_mapping(d, "driver"))
    for key in ("vehicle", "profile", "name", "description"):
        if key in d and not isinstance(d[key], str):
            raise ConfigError(f"{d.where(key)}: {key!r} must be a string")
    return Scenario(
        name=str(d.get("name", name)), description=str(d.get("description", "")),
        duration_s=number(d, "duration_s", 0.01, MAX_DURATION_S), vehicle=d.get("vehicle", "bmw_320i"),
        profile=d.get("profile", "native"), seed=int(number(d, "seed", 0, 2**31, default=0, integer=True)),
        speed0_kmh=number(initial, "speed_kmh", 0, 300, default=0.0), road_along=along, road_mu=mu,
        steer_sine=drv.pop("steer_sine"), **drv, noise=_flag(sensors, "noise", True), source=d.source,
        tire_sensor=_flag(sensors, "tire", False), torque_gain=_torque_gain(sensors),
        lead_in_s=number(initial, "lead_in_s", 0, 60, default=0.0))


def _torque_gain(sensors) -> tuple:
    g = sensors.get("torque_gain", 1.0)
    vals = g if isinstance(g, list) else [g]
    if len(vals) not in (1, 4) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0.1 <= v <= 10.0
                                          for v in vals):
        raise ConfigError(f"{sensors.where('torque_gain')}: torque_gain must be a number or four numbers "
                          f"(fl, fr, rl, rr), each in [0.1, 10]")
    return tuple(float(v) for v in (vals * 4 if len(vals) == 1 else vals))


def _set_path(d: LineDict, dotted: str, value, where: str):
    keys = dotted.split(".")
    node = d
    for k in keys[:-1]:
        if k not in node:
            sub = LineDict()
            sub.lines, sub.source = {}, d.source
            node[k] = sub
        node = node[k]
        if not isinstance(node, dict):
            raise ConfigError(f"{where}: grid key {dotted!r}: {k!r} is not a mapping")
    node[keys[-1]] = value
    if hasattr(node, "lines"):
        node.lines.setdefault(keys[-1], None)


def load_scenarios(name_or_path) -> list[Scenario]:
    """The scenario(s) of one file: one, or one per combination of its ``grid``."""
    path = resolve_scenario(name_or_path)
    d = load_yaml(path)
    stem = path.stem
    grid = d.pop("grid", None)
    if grid is None:
        return [scenario_from_dict(d, stem)]
    if not isinstance(grid, LineDict) or not grid:
        raise ConfigError(f"{path}: 'grid' must map dotted keys to lists of values")
    keys = list(grid)
    for k in keys:
        if not isinstance(grid[k], list) or not grid[k]:
            raise ConfigError(f"{grid.where(k)}: grid values of {k!r} must be a non-empty list")
    base_name = str(d.get("name", stem))
    runs = []
    for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
        di = copy.deepcopy(d)
        for k, v in zip(keys, combo, strict=False):
            _set_path(di, k, v, grid.where(k))
        di["name"] = f"{base_name}_{i:03d}"
        di.lines.setdefault("name", None)
        runs.append(scenario_from_dict(di, stem))
    return runs


def scenario_dir() -> Path:
    return data_dir("scenarios")


def list_scenarios() -> list[str]:
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def resolve_scenario(name_or_path) -> Path:
    p = Path(name_or_path)
    if p.suffix or p.parent != Path("."):
        if not p.is_file():
            raise ConfigError(f"{p}: no such file")
        return p
    c = scenario_dir() / f"{name_or_path}.yaml"
    if c.is_file():
        return c
    raise ConfigError(f"unknown scenario {name_or_path!r} (shipped: {', '.join(list_scenarios()) or 'none'})")
