"""``mufric-ecu check``: validate a configuration without starting anything; with ``--trace``, hold a recorded
trace against the profile (rates, counters, checksums, timestamp resolution)."""

from ..estimation.params import build_params
from .common import err, load_configured


def add_parser(sub):
    p = sub.add_parser("check", help="validate a service configuration; with --trace, check a log against the profile",
                       description="Load and validate the service configuration, its signal profile and DBC files, "
                                   "the vehicle configuration and its model file, without opening a bus or compiling "
                                   "anything. Exit code 0 when everything is valid, 2 with one line naming the file, "
                                   "line or key at fault otherwise. With --trace: decode a recorded candump log "
                                   "through the profile and print, per message, the measured rate against the "
                                   "declared one, alive-counter and checksum errors and the longest gap, and the "
                                   "log's timestamp resolution; exit code 1 when a message does not match the "
                                   "profile (the service would refuse its inputs).")
    p.add_argument("--config", help="service configuration YAML (default: built-in defaults)")
    p.add_argument("--trace", help="a candump log of the car (.gz allowed) to hold against the profile")
    p.add_argument("--profile", help="signal profile instead of the configuration's")
    p.add_argument("--vehicle", help="vehicle instead of the configuration's")
    p.set_defaults(run=run)


def run(args):
    cfg, vehicle, profile = load_configured(args.config, profile=args.profile, vehicle=args.vehicle)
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
    if not args.trace:
        return 0
    return _check_trace(args.trace, profile)


def _fmt_hz(x):
    return "-" if x is None else f"{x:.1f}"


def _check_trace(path, profile) -> int:
    from ..canio.candump import read_candump
    from ..offline.trace_check import check_trace

    trace = read_candump(path)
    checks, res_ns, duration = check_trace(trace, profile)
    res = f"{res_ns / 1e6:g} ms" if res_ns >= 1_000_000 else f"{res_ns / 1e3:g} us"
    print(f"{path}: {trace.summary()}, {duration:.1f} s, timestamp resolution {res}")
    print(f"{'message':<28} {'id':>6} {'declared':>9} {'measured':>9} {'mean':>8} {'frames':>7} {'counter':>12} "
          f"{'checksum':>12} {'gap s':>6}  match")
    bad = 0
    for c in checks:
        cnt = f"{c.counter_errors} err" if c.counter == "checked" else "none"
        crc = f"{c.checksum_errors} err" if c.checksum == "checked" else "none"
        verdict = "yes" if c.matches else ("NO: not in the trace" if c.frames < 2 else
                                           "NO: rate" if not c.rate_ok else "NO: every frame rejected")
        if c.matches and not c.judged:
            verdict = "yes (too few frames to judge the rate)"
        bad += not c.matches
        declared = f">={c.declared_hz:g}" if c.on_change else f"{c.declared_hz:g}"  # on change: a heartbeat
        print(f"{c.name[:28]:<28} 0x{c.frame_id:03X} {declared:>8}  {_fmt_hz(c.measured_hz):>9} "
              f"{_fmt_hz(c.mean_hz):>8} {c.frames:>7} {cnt:>12} {crc:>12} {c.longest_gap_s:>6.2f}  {verdict}")
    print("every message matches the profile" if not bad else
          f"{bad} message(s) do not match the profile: the service would not use their inputs")
    return 1 if bad else 0
