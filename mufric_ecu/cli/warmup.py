"""``mufric-ecu warmup``: compile (or load from the numba cache) every kernel of a configuration."""

import time

from ..runtime.cycle import Cycle
from .common import err, load_configured


def add_parser(sub):
    p = sub.add_parser("warmup", help="compile the numba kernels into the cache (install step / ExecStartPre)",
                       description="Load the configuration, profile, vehicle and model (failing with exit code 2 on "
                                   "any error) and compile every kernel of the cycle into numba's cache "
                                   "(NUMBA_CACHE_DIR), so that the service starts fast.")
    p.add_argument("--config", help="service configuration YAML")
    p.set_defaults(run=run)


def run(args):
    t0 = time.perf_counter()
    cfg, vehicle, profile = load_configured(args.config)
    Cycle(profile, vehicle, cfg.cycle_hz).warmup()
    err(f"warm-up done in {time.perf_counter() - t0:.1f} s")
    return 0
