"""Simulator speed: the plant loop in multiples of real time on one core, per verification scenario
(median of ``repeats`` runs), and end to end (plant, sensors, trace encoding and truth file) for one."""

import tempfile
import time
from pathlib import Path

import numpy as np

from ..config.profile import load_profile
from ..config.vehicle import load_vehicle
from ..sim.fixtures import VERIFICATION
from ..sim.run import simulate, write_outputs
from ..sim.scenario import load_scenarios


def run(repeats: int = 3) -> dict:
    vehicle = load_vehicle()
    per = {}
    sim_s = wall_s = 0.0
    for name in VERIFICATION:
        (sc,) = load_scenarios(name)
        walls = [simulate(sc, vehicle).plant_s for _ in range(repeats)]
        med = float(np.median(walls))
        per[name] = sc.duration_s / med
        sim_s += sc.duration_s
        wall_s += med
    (sc,) = load_scenarios("song_t3_1")
    prof = load_profile(sc.profile, vehicle)
    with tempfile.TemporaryDirectory() as tmp:
        write_outputs(simulate(sc, vehicle), prof, Path(tmp) / "warm.log.gz")  # loads the codec's kernels
        t0 = time.perf_counter()
        write_outputs(simulate(sc, vehicle), prof, Path(tmp) / "t.log.gz")
        e2e = time.perf_counter() - t0
    return {"plant_x_realtime": sim_s / wall_s, "plant_x_realtime_median": float(np.median(list(per.values()))),
            "per_scenario": per, "end_to_end_x_realtime": sc.duration_s / e2e, "end_to_end_scenario": sc.name}
