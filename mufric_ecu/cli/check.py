"""``mufric-ecu check``: validate a configuration without starting anything."""

from ..estimation.params import build_params
from .common import err, load_configured


def add_parser(sub):
    p = sub.add_parser("check", help="validate a service configuration (profile, vehicle, model, DBC)",
                       description="Load and validate the service configuration, its signal profile and DBC files, "
                                   "the vehicle configuration and its model file, without opening a bus or compiling "
                                   "anything. Exit code 0 when everything is valid, 2 with one line naming the file, "
                                   "line or key at fault otherwise.")
    p.add_argument("--config", help="service configuration YAML (default: built-in defaults)")
    p.set_defaults(run=run)


def run(args):
    cfg, vehicle, profile = load_configured(args.config)
    build_params(vehicle, profile.slot_timeout_ns(), cfg.cycle_hz)  # model file and tunables
    absent = [m for m, i in zip(("ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate"), profile.inputs[:6],
                                strict=False)
              if i is None]
    tire = ""
    if cfg.tire_sensor:
        from ..estimation.tiresource import TIRE_DBC, tire_layout

        tire_layout()  # the modules' DBC loads and flattens
        tire = f"; in-tire modules ({TIRE_DBC}) on {cfg.tire_bus or cfg.bus}"
    err(f"ok: bus {cfg.bus}, profile {profile.name} ({', '.join(profile.dbc_files)}; "
        f"{len(profile.messages)} messages), vehicle {vehicle.name}, {cfg.cycle_hz} Hz"
        + (f"; absent IMU inputs: {', '.join(absent)}" if absent else "") + tire)
    return 0
