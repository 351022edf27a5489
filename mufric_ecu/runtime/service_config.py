"""The service configuration file (YAML): bus, profile, vehicle and runtime options.

    bus: socketcan:can0          # INTERFACE:CHANNEL
    bus_options: {}              # further python-can options (e.g. bitrate for other interfaces)
    fd: true
    profile: native              # shipped name or path
    vehicle: bmw_320i            # shipped name or path
    cycle_hz: 1000
    output_divisor: 1            # friction frames every Nth cycle
    health_hz: 10
    input_sync: false            # start each cycle when an input frame arrives (timer as fallback)
    step_on: auto                # auto: one estimator step per IMU frame when the IMU comes at cycle_hz; timer
    tire_sensor: false           # the in-tire accelerometer modules (dbc/mufric_tire.dbc) as a friction source
    tire_bus: ""                 # their own CAN FD interface (INTERFACE:CHANNEL); empty: on the bus above
    tire_state: auto             # the learned tire stiffness across restarts: auto ($STATE_DIRECTORY/tire_state.json
                                 # under systemd, else not kept), off, or a file path
    realtime: {sched_fifo_priority: 0, cpu_affinity: [], mlockall: false, required: false}
"""

from dataclasses import dataclass, field
from pathlib import Path

from ..canio.buslink import parse_bus_spec
from ..config.rates import RATES
from ..config.yamlio import LineDict, check_keys, load_yaml, number
from ..errors import ConfigError

_KEYS = {"bus", "bus_options", "fd", "profile", "vehicle", "cycle_hz", "output_divisor", "health_hz", "realtime",
         "stats_path", "input_sync", "step_on", "tire_sensor", "tire_bus", "tire_state"}
STEP_ON = ("auto", "timer")  # how the estimator advances: runtime/cycle.py cycle_run
_RT_KEYS = {"sched_fifo_priority", "cpu_affinity", "mlockall", "required"}


@dataclass(frozen=True)
class RealtimeConfig:
    sched_fifo_priority: int = 0  # 0: keep the default scheduler
    cpu_affinity: tuple = ()
    mlockall: bool = False
    required: bool = False  # a failed real-time set-up ends start-up instead of being logged


@dataclass(frozen=True)
class ServiceConfig:
    bus: str = "virtual:mufric"
    bus_options: dict = field(default_factory=dict)
    fd: bool = True
    profile: str = "native"
    vehicle: str = "bmw_320i"
    cycle_hz: int = RATES.cycle_hz
    output_divisor: int = RATES.output_divisor
    health_hz: int = RATES.health_hz
    realtime: RealtimeConfig = RealtimeConfig()
    stats_path: str = ""  # SIGUSR1 writes the timing histogram here (JSON)
    input_sync: bool = False  # cycle on input arrival, the timer as fallback (raw SocketCAN only)
    step_on: str = "auto"  # runtime/cycle.py STEP_ON
    tire_sensor: bool = False
    tire_bus: str = ""
    tire_state: str = "auto"  # runtime/tirestate.py: auto, off or a path
    source: str = ""


def load_service_config(path=None, **overrides) -> ServiceConfig:
    vals = {}
    src = ""
    if path is not None:
        d = load_yaml(Path(path))
        src = str(path)
        check_keys(d, _KEYS, what="service configuration")
        vals.update({k: d[k] for k in ("bus", "profile", "vehicle", "stats_path", "tire_bus") if k in d})
        if "tire_state" in d:
            if not (isinstance(d["tire_state"], str) and d["tire_state"]):
                raise ConfigError(f"{d.where('tire_state')}: tire_state must be auto, off or a file path, "
                                  f"got {d['tire_state']!r}")
            vals["tire_state"] = d["tire_state"]
        if "step_on" in d:
            if d["step_on"] not in STEP_ON:
                raise ConfigError(f"{d.where('step_on')}: step_on must be one of {', '.join(STEP_ON)}, "
                                  f"got {d['step_on']!r}")
            vals["step_on"] = d["step_on"]
        if "bus_options" in d:
            if not isinstance(d["bus_options"], dict):
                raise ConfigError(f"{d.where('bus_options')}: bus_options must be a mapping")
            vals["bus_options"] = dict(d["bus_options"])
        for k in ("fd", "input_sync", "tire_sensor"):
            if k in d:
                if not isinstance(d[k], bool):
                    raise ConfigError(f"{d.where(k)}: {k} must be true or false, got {d[k]!r}")
                vals[k] = d[k]
        for k, lo, hi in (("cycle_hz", 1, 10000), ("output_divisor", 1, 1000), ("health_hz", 1, 100)):
            if k in d:
                vals[k] = number(d, k, lo, hi, integer=True)
        if "realtime" in d:
            rt = d["realtime"]
            if not isinstance(rt, LineDict):
                raise ConfigError(f"{d.where('realtime')}: realtime must be a mapping")
            check_keys(rt, _RT_KEYS, what="realtime")
            aff = rt.get("cpu_affinity", [])
            if not (isinstance(aff, list) and all(isinstance(c, int) and c >= 0 for c in aff)):
                raise ConfigError(f"{rt.where('cpu_affinity')}: cpu_affinity must be a list of CPU numbers")
            vals["realtime"] = RealtimeConfig(number(rt, "sched_fifo_priority", 0, 99, default=0, integer=True)
                                              if "sched_fifo_priority" in rt else 0, tuple(aff),
                                              bool(rt.get("mlockall", False)), bool(rt.get("required", False)))
    vals.update({k: v for k, v in overrides.items() if v is not None})
    cfg = ServiceConfig(**vals, source=src)
    parse_bus_spec(cfg.bus)  # fail fast on a malformed bus spec
    if cfg.tire_bus:
        if not isinstance(cfg.tire_bus, str):
            raise ConfigError(f"{src or 'configuration'}: tire_bus must be INTERFACE:CHANNEL, got {cfg.tire_bus!r}")
        parse_bus_spec(cfg.tire_bus)
        if not cfg.tire_sensor:
            raise ConfigError(f"{src or 'configuration'}: tire_bus is set but tire_sensor is false")
    if cfg.cycle_hz % cfg.health_hz:
        raise ConfigError(f"{src or 'configuration'}: health_hz {cfg.health_hz} must divide cycle_hz {cfg.cycle_hz}")
    if (cfg.cycle_hz // cfg.health_hz) % cfg.output_divisor:
        # a health frame is built on a cycle that sends: otherwise its faults would be cleared unsent
        raise ConfigError(f"{src or 'configuration'}: output_divisor {cfg.output_divisor} must divide the cycles per "
                          f"health frame ({cfg.cycle_hz // cfg.health_hz})")
    return cfg
