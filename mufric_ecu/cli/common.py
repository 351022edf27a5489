"""Arguments and helpers shared by subcommands."""

import contextlib
import sys

from ..resources import list_names

# not imported from config.profile / config.vehicle: those load cantools, which numba-free light commands
# (latency) must not pay for in the test VM
DEFAULT_PROFILE = "native"
DEFAULT_VEHICLE = "bmw_320i"


def add_profile_args(p, profile_required=False):
    p.add_argument("--profile", default=None if profile_required else DEFAULT_PROFILE, required=profile_required,
                   help=f"signal profile: a shipped name ({', '.join(list_names('profiles'))}) or a YAML path"
                        + ("" if profile_required else f" (default: {DEFAULT_PROFILE})"))
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE,
                   help=f"vehicle configuration: a shipped name ({', '.join(list_names('vehicles'))}) or a YAML path "
                        f"(default: {DEFAULT_VEHICLE})")


def profile_from_args(args):
    from ..config.profile import load_profile
    from ..config.vehicle import load_vehicle

    return load_profile(args.profile, load_vehicle(args.vehicle))


@contextlib.contextmanager
def output_stream(path, mode="w"):
    """A text stream for ``path``; '-' or None means stdout."""
    if path in (None, "-"):
        yield sys.stdout
        sys.stdout.flush()
    else:
        with open(path, mode, encoding="utf-8", newline="") as fh:
            yield fh


def write_json(path, obj):
    """``obj`` as indented JSON to ``path`` ('-' for stdout)."""
    import json

    with output_stream(path) as fh:
        json.dump(obj, fh, indent=2)
        fh.write("\n")


def load_configured(config_path, profile=None, vehicle=None):
    """(service configuration, vehicle, profile) of a configuration file (None: built-in defaults);
    ``profile``/``vehicle`` override the file's."""
    from ..config.profile import load_profile
    from ..config.vehicle import load_vehicle
    from ..runtime.service_config import load_service_config

    cfg = load_service_config(config_path, profile=profile, vehicle=vehicle)
    vehicle = load_vehicle(cfg.vehicle)
    return cfg, vehicle, load_profile(cfg.profile, vehicle)


def err(msg: str):
    print(msg, file=sys.stderr)
