"""Process-replay regression on the real Ford Fusion logs.

Each log runs through the service offline (``mufric-ecu replay LOG --offline --profile
ford_fusion_2017 --vehicle ford_fusion_2017``); its output frames, decoded signal by signal, are
compared with the committed reference ``fixtures/replay/ford_fusion_2017/<log>.outputs.csv.gz``.
Tolerance rule: equal within one unit of each signal's DBC resolution (its scale), empty where the
reference is empty; same frames in the same order.

A deliberate change regenerates the references with one command, and the diff is reviewed like code:

    python -m mufric_ecu.offline.regress --update
"""

import argparse
import csv
import gzip
import io
import sys
from pathlib import Path

import numpy as np

from ..canio.candump import read_candump
from ..config.profile import load_profile
from ..config.vehicle import load_vehicle
from ..dbc.database import native_dbc
from ..resources import data_dir
from ..runtime.cycle import Cycle
from ..runtime.offline import replay_offline
from .decode import decode_outputs, format_t, write_csv

PROFILE = VEHICLE = "ford_fusion_2017"
REPO = Path(__file__).resolve().parents[2]
REF_DIR = REPO / "fixtures" / "replay" / "ford_fusion_2017"
LOGS_DIR = data_dir("fixtures") / "real" / "ford_fusion_2017"


def logs(logs_dir=LOGS_DIR) -> list:
    """The Ford logs of a folder (``.candump`` or ``.candump.gz``), sorted by name."""
    d = Path(logs_dir)
    return sorted(list(d.glob("*.candump")) + list(d.glob("*.candump.gz")))


def log_name(log) -> str:
    """A log's name without ``.gz`` and ``.candump``: the key of its reference."""
    name = Path(log).name
    for suffix in (".gz", ".candump"):
        name = name.removesuffix(suffix)
    return name


def replay(log, out_log=None):
    v = load_vehicle(VEHICLE)
    cycle = Cycle(load_profile(PROFILE, v), v)
    res = replay_offline(read_candump(log), cycle, out_log)
    return res, cycle


def outputs_table(log, tmp_dir):
    out = Path(tmp_dir) / (log_name(log) + ".out.log")
    res, _ = replay(log, out)
    return res, decode_outputs(read_candump(out))


def resolution() -> dict:
    return {s.name: float(s.scale) for m in native_dbc().messages for s in m.signals}


def ref_path(log) -> Path:
    return REF_DIR / (log_name(log) + ".outputs.csv.gz")


def write_reference(table, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    write_csv(table, buf)
    with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0) as gz:
        gz.write(buf.getvalue().encode("ascii"))  # mtime 0: the same output gives the same bytes


def read_reference(path):
    with gzip.open(path, "rt", encoding="ascii") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def compare(table, ref_file) -> list:
    """Differences beyond the tolerance rule, as human lines (empty: identical within tolerance)."""
    header, rows = read_reference(ref_file)
    res = resolution()
    problems = []
    if header[2:] != table.columns:
        return [f"{ref_file.name}: columns differ"]
    if len(rows) != table.values.shape[0]:
        problems.append(f"{ref_file.name}: {table.values.shape[0]} output frames, reference has {len(rows)}")
    for i, row in enumerate(rows[: table.values.shape[0]]):
        if row[1] != f"0x{int(table.ids[i]):X}" or row[0] != format_t(table.t_ns[i]):
            problems.append(f"{ref_file.name}: frame {i}: id {row[1]} vs 0x{int(table.ids[i]):X}")
            break
        for name, cell, v in zip(table.columns, row[2:], table.values[i], strict=False):
            if cell == "":
                if not np.isnan(v):
                    problems.append(f"{ref_file.name}: frame {i} {name}: reference empty, now {v}")
            elif np.isnan(v) or abs(float(cell) - v) > res.get(name, 0.0) + 1e-9:
                problems.append(f"{ref_file.name}: frame {i} {name}: reference {cell}, now {v}")
        if len(problems) > 20:
            problems.append("... (more)")
            break
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mufric_ecu.offline.regress", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--update", action="store_true", help="regenerate the committed references")
    ap.add_argument("--logs", default=str(LOGS_DIR), help="folder of the Ford logs (default: the bundled ones)")
    args = ap.parse_args(argv)
    import tempfile

    found = logs(args.logs)
    if not found:
        print(f"no logs under {args.logs}", file=sys.stderr)
        return 1
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for log in found:
            res, table = outputs_table(log, tmp)
            if args.update:
                write_reference(table, ref_path(log))
                print(f"{ref_path(log)}: {table.values.shape[0]} frames written")
                continue
            problems = compare(table, ref_path(log))
            print(f"{log.name}: {res.cycles} cycles, {'OK' if not problems else f'{len(problems)} differences'}")
            for p in problems:
                print("  " + p)
            bad += bool(problems)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
