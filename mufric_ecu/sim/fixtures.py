"""The committed simulated fixtures: the verification scenarios as traces + truth in ``fixtures/sim/``.

Training sets (``song_t2_grid``) are regenerated, never committed. To regenerate the fixtures
deliberately (after a change to the plant, the sensors, the codec or a scenario) and review the diff:

    python -m mufric_ecu.sim.fixtures            # rewrite fixtures/sim/
    python -m mufric_ecu.sim.fixtures --check    # regenerate into a temporary directory and compare

Identity means: the decompressed trace text is byte-identical and every truth array is equal
(gzip headers carry a time stamp, so the compressed bytes are not compared).
"""

import argparse
import gzip
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..resources import data_dir
from .run import run_scenario
from .scenario import load_scenarios
from .truth import load_truth, truth_path

VERIFICATION = ("song_t3_1", "song_t3_2", "song_t3_3", "song_t3_4", "song_t3_5", "song_t3_6", "song_t3_7",
                "sixdof_40kmh_braking", "sixdof_60kmh_braking", "split_mu_braking", "mu_step_braking",
                "iso3888_mu04", "iso3888_mu08", "steady_cruise", "low_mu_acceleration")
# with the in-tire accelerometer modules' frames (sensors: {tire: true}; issue 9)
TIRE_FIXTURES = ("tire_cornering_mu03", "tire_cruise_mu09")
# the demo's drive (mufric-ecu demo, part 1): dry cruise, lane change, ABS stops, a wet and an icy patch
DEMO_FIXTURES = ("demo_drive",)
# low speed: a rolling start, creeping with steering, stop and go (issue 19)
LOW_SPEED_FIXTURES = ("creep_stop_go",)
ALL_FIXTURES = VERIFICATION + TIRE_FIXTURES + DEMO_FIXTURES + LOW_SPEED_FIXTURES


def fixture_dir() -> Path:
    return data_dir("fixtures") / "sim"


def fixture_trace(name: str) -> Path:
    return fixture_dir() / f"{name}.log.gz"


def generate(name: str, out_dir: Path) -> dict:
    (sc,) = load_scenarios(name)
    return run_scenario(sc, Path(out_dir) / f"{name}.log.gz")


def identical(a_trace: Path, b_trace: Path) -> list[str]:
    """Differences between two fixtures (trace text and truth arrays); empty when identical."""
    diffs = []
    with gzip.open(a_trace, "rb") as fa, gzip.open(b_trace, "rb") as fb:
        if fa.read() != fb.read():
            diffs.append("trace text differs")
    ta, ma = load_truth(truth_path(a_trace))
    tb, mb = load_truth(truth_path(b_trace))
    if set(ta) != set(tb):
        diffs.append(f"truth keys differ: {sorted(set(ta) ^ set(tb))}")
    for k in sorted(set(ta) & set(tb)):
        if ta[k].shape != tb[k].shape or not np.array_equal(ta[k], tb[k]):
            diffs.append(f"truth {k} differs")
    if ma != mb:
        diffs.append("truth meta differs")
    return diffs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Regenerate (or --check) the committed simulated fixtures.")
    ap.add_argument("--check", action="store_true", help="regenerate into a temporary directory and compare")
    ap.add_argument("names", nargs="*", help=f"scenarios (default: all {len(ALL_FIXTURES)})")
    args = ap.parse_args(argv)
    names = args.names or list(ALL_FIXTURES)
    if not args.check:
        fixture_dir().mkdir(parents=True, exist_ok=True)
        for n in names:
            info = generate(n, fixture_dir())
            print(f"{info['trace']}: {info['frames']} frames", file=sys.stderr)
        return 0
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for n in names:
            generate(n, Path(tmp))
            diffs = identical(fixture_trace(n), Path(tmp) / f"{n}.log.gz")
            print(f"{n}: {'identical' if not diffs else '; '.join(diffs)}", file=sys.stderr)
            bad += bool(diffs)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
