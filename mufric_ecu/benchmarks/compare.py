"""``mufric-ecu bench --compare OLD.json``: this run's figures against an earlier report, key by key.

Compares the medians (``p50``) and the scalar figures that both reports hold (ratios, x real time,
start-up, RSS), as new / old. Reports from different machines are compared but flagged: only ratios
measured side by side in one run are machine-independent.
"""

import json
from pathlib import Path

from ..errors import ConfigError

# leaf names that are figures (timings, throughputs, ratios); everything else (counts, versions) is skipped
FIGURES = ("p50", "x_realtime", "replay_x_realtime", "vs_baseline", "raw_vs_baseline", "raw_vs_baseline_raw",
           "vs_reference_step", "ratio_decode",
           "ratio_encode", "ratio_decode_e2e", "ratio_encode_e2e", "ratio_vs_reference", "step_in_njit_loop_us",
           "cold", "warm", "plant_x_realtime", "end_to_end_x_realtime")


def _leaves(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        yield prefix, float(d)


def load_report(path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not a bench JSON report: {exc}") from None


# a report without a "virtual_bus" section measured the live loop and the I/O ratio on python-can's virtual bus
# under these keys; they compare with the new report's virtual_bus figures, not with the raw path's
OLD_VIRTUAL_KEYS = {"cycle_us.p50": "virtual_bus.cycle_us.p50", "ratios.vs_baseline": "virtual_bus.vs_baseline",
                    "live_loop.cycle_us.p50": "virtual_bus.live_loop.cycle_us.p50"}


def compare(new: dict, old: dict) -> dict:
    a = {k: v for k, v in _leaves(old) if k.rsplit(".", 1)[-1] in FIGURES and not k.startswith("machine")}
    if "virtual_bus" not in old:
        a = {OLD_VIRTUAL_KEYS.get(k, k): v for k, v in a.items()}
    elif "baseline_raw" not in old.get("io_paths", {}):
        # between the stand-in and the baseline on the same link, ratios.vs_baseline was the raw path against
        # python-can's baseline: that is io_paths.raw_vs_baseline now
        a = {("io_paths.raw_vs_baseline" if k == "ratios.vs_baseline" else k): v for k, v in a.items()}
    b = {k: v for k, v in _leaves(new) if k.rsplit(".", 1)[-1] in FIGURES and not k.startswith("machine")}
    rows = {k: {"old": a[k], "new": b[k], "ratio": (b[k] / a[k]) if a[k] else None}
            for k in sorted(a.keys() & b.keys())}
    same = (old.get("machine", {}).get("cpu"), old.get("machine", {}).get("cores")) == \
        (new.get("machine", {}).get("cpu"), new.get("machine", {}).get("cores"))
    return {"same_machine": same, "figures": rows, "only_old": sorted(a.keys() - b.keys()),
            "only_new": sorted(b.keys() - a.keys())}
