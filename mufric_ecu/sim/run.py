"""Run a scenario: plant + sensors -> SimResult; write it as a candump trace and its truth file."""

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..canio.candump import CandumpWriter
from ..canio.frames import FRAME_BYTES
from ..config.inputs import N_INPUTS
from ..config.profile import load_profile
from ..config.vehicle import Vehicle, load_vehicle
from ..dbc import codec
from ..errors import ConfigError
from . import SIM_VERSION
from .driver import driver_inputs, lead_in_distance_m
from .params import plant_params, static_loads
from .plant import N_TRUTH, ROAD_DISTANCE, ROAD_TIME, initial_state, sim_run
from .scenario import Scenario
from .sensors import apply_sensors
from .tireframes import TIRE_CHANNEL, TireFrames
from .truth import save_truth, truth_arrays, truth_path

SUBSTEPS = 2  # 0.5 ms plant step: the unsprung heave mode (~12 Hz) and the slip dynamics stay well resolved
T0_NS = 1_000_000_000  # the trace clock starts at 1 s: 0 would read as "never received" to some tools
MS_NS = 1_000_000


@dataclass
class SimResult:
    scenario: Scenario
    vehicle: Vehicle
    truth: np.ndarray  # n x N_TRUTH (plant.TR_*)
    true_inputs: np.ndarray  # n x 16 logical inputs as the plant has them
    inputs: np.ndarray  # n x 16 as the sensors report them
    plant_s: float  # wall time of the plant loop
    note: str = ""  # a run cut short says why (sim/commonroad.py: a spin its model cannot go on from)

    @property
    def t_ns(self) -> np.ndarray:
        return T0_NS + np.arange(self.truth.shape[0], dtype=np.int64) * MS_NS


def road_tables(sc):
    k = max(len(b.x) for b in sc.road_mu)
    xs = np.zeros((4, k))
    ys = np.zeros((4, k))
    # the scenario's times and distances count from the end of the lead-in
    shift = lead_in_distance_m(sc) if sc.road_along == "distance" else sc.lead_in_s
    for i, b in enumerate(sc.road_mu):
        m = len(b.x)
        xs[i, :m], ys[i, :m] = np.asarray(b.x) + shift, b.y
        xs[i, m:] = xs[i, m - 1] + np.arange(1, k - m + 1)  # padding keeps x increasing, value held
        ys[i, m:] = b.y[-1]
    return (ROAD_DISTANCE if sc.road_along == "distance" else ROAD_TIME), xs, ys


_warmed: list[bool] = []


def _warm_up(p, steer, speed, drive, brake, sc, basis, rx, ry, path_x, path_y):
    """Load (or compile) the plant loop once per process on a 1-sample run, so that the timed run measures
    the plant only."""
    if _warmed:
        return
    _warmed.append(True)
    sim_run(p, static_loads(p), initial_state(p, 0.0), 1, SUBSTEPS, steer[:1], speed[:1], drive[:1], brake[:1],
            sc.abs, sc.tcs, basis, rx, ry, path_x, path_y, np.zeros((1, N_TRUTH)), np.zeros((1, N_INPUTS)))


def simulate(sc, vehicle=None, plant_overrides=None, draw=None) -> SimResult:
    """The project's plant over scenario ``sc``; ``draw`` (sim/randomize.py PlantDraw) changes the car and tires."""
    vehicle = vehicle or load_vehicle(sc.vehicle)
    p = plant_params(vehicle, plant_overrides)
    if draw is not None:
        p = draw.apply(p)
    n = sc.n_samples
    steer, speed, drive, brake, path_x, path_y = driver_inputs(sc, p)
    basis, rx, ry = road_tables(sc)
    x = initial_state(p, sc.speed0_kmh / 3.6)
    truth = np.zeros((n, N_TRUTH))
    sens = np.zeros((n, N_INPUTS))
    _warm_up(p, steer, speed, drive, brake, sc, basis, rx, ry, path_x, path_y)
    t0 = time.perf_counter()
    sim_run(p, static_loads(p), x, n, SUBSTEPS, steer, speed, drive, brake, sc.abs, sc.tcs, basis, rx, ry,
            path_x, path_y, truth, sens)
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(truth)):
        raise ConfigError(f"{sc.source or sc.name}: the simulation diverged (non-finite state); check the plant "
                          "parameters and the driver inputs")
    return SimResult(sc, vehicle, truth, sens, apply_sensors(sens, sc.seed, sc.noise, sc.torque_gain), wall)


def write_trace(res: SimResult, profile, path, channel: str = "vcan0", jitter_us: float = 20.0, progress=None) -> int:
    """Frames of ``profile`` at their rates, encoded with the project's codec; returns the frame count.

    Message j of the profile is stamped 100 us x j into its millisecond, plus uniform jitter of
    +-``jitter_us`` (seeded); a message at rate f is sent every round(1000 / f) samples."""
    lay = profile.layout(encode=True)
    nmsg = lay.msg_i.shape[0]
    cst = codec.new_codec_state(nmsg)
    frame = np.zeros((1, FRAME_BYTES), np.uint8)
    vals = np.full(max(lay.n_slots, N_INPUTS), np.nan)
    defaults = profile.default_values()
    vals[N_INPUTS:N_INPUTS + len(defaults)] = defaults
    periods = [max(1, int(round(1000.0 / m.rate_hz))) for m in profile.messages]
    rng = np.random.default_rng(res.scenario.seed + 7919)
    u = res.inputs
    t_ns = res.t_ns
    count = 0
    tire = TireFrames(res.scenario.seed) if res.scenario.tire_sensor else None
    with CandumpWriter(path, channel) as w:
        for k in range(u.shape[0]):
            if progress is not None and k % 1000 == 0:
                progress(k / u.shape[0])
            vals[:N_INPUTS] = u[k]
            for j in range(nmsg):
                if k % periods[j]:
                    continue
                codec.encode_message(j, vals, lay.sig_i, lay.sig_f, lay.msg_i, frame, 0, cst)
                jit = int(rng.uniform(-jitter_us, jitter_us) * 1000) if jitter_us else 0
                w.write_row(int(t_ns[k]) + 100_000 * j + 50_000 + jit, frame[0])
                count += 1
            if tire is not None:  # the modules' bus: 4 frames per ms after the vehicle's
                for wheel in range(4):
                    row = tire.frame_at(wheel, res.truth[k])
                    if row is not None:
                        w.write_row(int(t_ns[k]) + 500_000 + 100_000 * wheel, row, TIRE_CHANNEL)
                        count += 1
    return count


def write_outputs(res: SimResult, profile, out_path, channel: str = "vcan0", progress=None,
                  extra_meta: dict | None = None) -> dict:
    """Trace at ``out_path`` (.log or .log.gz) and its truth file; returns a summary. ``extra_meta`` goes into
    the truth's meta (a drawn plant's, which the evaluation's oracle reads)."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    frames = write_trace(res, profile, out_path, channel, progress=progress)
    sc = res.scenario
    src = Path(sc.source) if sc.source and Path(sc.source).is_file() else None
    meta = {"scenario": sc.name, "description": sc.description, "vehicle": res.vehicle.name,
            "vehicle_sha256": res.vehicle.sha256, "profile": profile.name, "seed": sc.seed,
            "simulator_version": SIM_VERSION, "duration_s": sc.duration_s,
            "scenario_sha256": hashlib.sha256(src.read_bytes()).hexdigest() if src else ""}
    if sc.tire_sensor:  # only then: the fixtures without the modules keep their meta
        meta["tire_sensor"] = True
    if sc.lead_in_s:
        meta["lead_in_s"] = sc.lead_in_s
    meta.update(extra_meta or {})
    tp = truth_path(out_path)
    save_truth(tp, truth_arrays(res.truth, res.t_ns / 1e9), meta)
    return {"trace": str(out_path), "truth": tp, "frames": frames, "samples": res.truth.shape[0],
            "x_realtime": res.truth.shape[0] / 1000 / max(res.plant_s, 1e-9), "meta": meta}


def run_scenario(sc, out_path, vehicle=None, profile=None, channel="vcan0", progress=None) -> dict:
    vehicle = vehicle or load_vehicle(sc.vehicle)
    profile = profile or load_profile(sc.profile, vehicle)
    return write_outputs(simulate(sc, vehicle), profile, out_path, channel, progress)


def summary_line(info: dict) -> str:
    return (f"{info['trace']}: {info['meta']['scenario']}, {info['samples'] / 1000:.1f} s, {info['frames']} frames, "
            f"plant {info['x_realtime']:.0f}x real time")

