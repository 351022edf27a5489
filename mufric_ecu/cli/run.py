"""``mufric-ecu run``: the 1 kHz service (the systemd unit's ExecStart)."""

import json
import logging
import sys

from ..runtime.service import Service
from ..runtime.service_config import load_service_config


def add_parser(sub):
    p = sub.add_parser(
        "run", help="run the friction service on a CAN bus",
        description="Run the 1 kHz friction service: drain input frames, decode through the profile, estimate, "
                    "send per-wheel friction frames every cycle and a health frame at 10 Hz. Speaks systemd's "
                    "notify protocol when NOTIFY_SOCKET is set (READY after warm-up, WATCHDOG while healthy, "
                    "STATUS, STOPPING); SIGTERM ends the cycle and sends final INVALID frames; SIGUSR1 writes "
                    "a timing histogram (JSON). Logs go to stderr (journald).")
    p.add_argument("--config", help="service configuration YAML (bus, profile, vehicle, rates, real-time options)")
    p.add_argument("--bus", help="INTERFACE:CHANNEL, overrides the configuration (e.g. socketcan:can0)")
    p.add_argument("--profile", help="signal profile (name or path), overrides the configuration")
    p.add_argument("--vehicle", help="vehicle configuration (name or path), overrides the configuration")
    p.add_argument("--rate", type=int, dest="cycle_hz", help="cycle rate, Hz (default 1000)")
    p.add_argument("--input-sync", action="store_true", default=None,
                   help="start each cycle when an input frame arrives, the timer as fallback (raw SocketCAN)")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until SIGTERM)")
    p.add_argument("--summary", metavar="PATH", help="write the run's counters and timing as JSON at exit")
    p.set_defaults(run=run)


def run(args):
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    cfg = load_service_config(args.config, bus=args.bus, profile=args.profile, vehicle=args.vehicle,
                              cycle_hz=args.cycle_hz, input_sync=args.input_sync)
    svc = Service(cfg)
    svc.start()
    svc.run(duration_s=args.duration)
    s = svc.summary()
    print(json.dumps(s), file=sys.stderr)
    if args.summary:
        with open(args.summary, "w") as fh:
            json.dump(s, fh, indent=1)
    return 0
