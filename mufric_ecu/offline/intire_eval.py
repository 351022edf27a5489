"""The in-tire accelerometer method against the paper's experiments, on simulated sensor signals.

    python -m mufric_ecu.offline.intire_eval [--revs N]

1. Slow lane change (Hong Sec. 3.2, Table 4/5): steering wheel +-5 deg sine at 32-96 km/h on asphalt
   (mu 1.0) and ice (mu 0.1), the full-vehicle simulator's front-left wheel state (F_z, slip angle, speed)
   driving the sensor model each revolution; mean and sigma of the estimates per surface, speed and mode.
2. Straight driving on the 0.15 deg toe angle alone (Sec. 3.3): share NOT_OBSERVABLE.
3. Steady slip angles 0.5-4 deg on mu 0.1 ... 1.0 at 60 km/h: the profile mode's absolute error.

The sensor model (sim/tiresensor.py) has a flexible carcass the kernel does not assume; the kernel's
nominal parameters (below) are not fitted to it.
"""

import argparse
import math
import sys

import numpy as np

from ..estimation.tiresource import TireSourceConfig
from ..kernels.brush import brush_mu_from_share
from ..kernels.intire import (
    IO_MU,
    IO_X,
    IT_NOT_OBSERVABLE,
    IT_OK,
    MAXP,
    MODE_PAPER,
    MODE_PROFILE,
    N_IO,
    N_MOM,
    intire_revolution,
)
from ..sim.tiresensor import TireSensorModel, revolution

_NOMINAL = TireSourceConfig()  # the kernel's nominal parameters, as the service runs it
R0, C_BEND, ETA, N_FIT, U_MIN, X_MIN = (_NOMINAL.r0_m, _NOMINAL.c_bend, _NOMINAL.eta, _NOMINAL.n_fit, _NOMINAL.u_min,
                                        _NOMINAL.x_min)
MODES = {"paper": MODE_PAPER, "profile": MODE_PROFILE}


class IntireKernel:
    """The kernel with its preallocated buffers, for one wheel and mode."""

    def __init__(self, mode, fs):
        self.mode, self.fs = mode, fs
        self.bufs = (np.zeros((N_FIT, MAXP)), np.zeros((N_FIT, MAXP)), np.zeros((N_FIT, N_MOM)))
        self.blen = np.zeros(N_FIT)
        self.ring = np.zeros(2)
        self.out = np.zeros(N_IO)

    def process(self, a_r, a_y, fz, mode=None):
        """(status, out): one revolution through the kernel; ``out`` is this object's buffer (IO_* columns)."""
        st = intire_revolution(a_r, a_y, len(a_r), self.fs, fz, R0, C_BEND, ETA, self.mode if mode is None else mode,
                               N_FIT, U_MIN, X_MIN, *self.bufs, self.blen, self.ring, self.out)
        return st, self.out

    def step(self, a_r, a_y, fz):
        st, out = self.process(a_r, a_y, fz)
        return st, float(out[IO_MU])


def wheel_states_lane_change(speed_kmh, mu, duration_s=12.0) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                       np.ndarray, np.ndarray]:
    """(t, fz, alpha, v) of the front-left wheel in a +-5 deg steering-wheel sine at constant speed."""
    import tempfile
    from pathlib import Path

    import yaml

    from ..sim.run import simulate
    from ..sim.scenario import load_scenarios
    from ..sim.truth import truth_arrays

    d = {"duration_s": duration_s, "initial": {"speed_kmh": speed_kmh}, "road": {"mu": mu},
         "driver": {"speed_kmh": [[0, speed_kmh], [duration_s, speed_kmh]],
                    "steer_sine": {"amplitude_deg": 5.0, "frequency_hz": 0.25, "start_s": 1.0, "cycles": 2}}}
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / f"lane_change_{speed_kmh}_{mu}.yaml"
        f.write_text(yaml.safe_dump(d))
        res = simulate(load_scenarios(f)[0])
    tr = truth_arrays(res.truth, res.t_ns / 1e9)
    return tr["t"], tr["fz_fl"], tr["alpha_fl"], tr["vx"], tr["mu_peak_y_fl"]


def run_states(t, fz, alpha, v, mu_peak, model, mode, rng, t_from=1.5, fused=False):
    """Revolution by revolution along the wheel's state; returns statuses and estimates. ``fused``: the
    estimate the service's fusion uses instead (estimation/tiresource.py): the kernel's sliding share x with
    the utilisation the vehicle sensors would measure, here the sensor tire's own |F_y| / F_z."""
    k = IntireKernel(mode, model.fs_hz)
    ti = t_from
    st_all, mu_all = [], []
    while ti < t[-1]:
        j = int(np.searchsorted(t, ti))
        a_r, a_y, info = revolution(model, float(fz[j]), float(alpha[j]), float(mu_peak[j]), float(v[j]), rng)
        st, out = k.process(a_r, a_y, float(fz[j]))
        mu = float(out[IO_MU])
        if fused:
            mu = brush_mu_from_share(abs(info["fy_n"]) / float(fz[j]), float(out[IO_X])) if st == IT_OK else math.nan
        st_all.append(st)
        mu_all.append(mu)
        ti += len(a_r) / model.fs_hz
    return np.array(st_all[N_FIT:]), np.array(mu_all[N_FIT:])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mufric_ecu.offline.intire_eval", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--parts", default="1,2,3", help="which cases: 1 lane change, 2 toe angle, 3 steady slip")
    args = ap.parse_args(argv)
    parts = {int(x) for x in args.parts.split(",") if x.strip()}
    model = TireSensorModel()
    rng = np.random.default_rng(args.seed)
    if 1 in parts:
        print("1. slow lane change (steering wheel +-5 deg, 0.25 Hz), front left: "
              "mean / sigma of mu over OK revolutions")
        print("   (share OK in brackets)")
        print(f"   {'km/h':>5} {'mode':>8} {'asphalt 1.0':>22} {'ice 0.1':>22}  "
              "separated (no overlap of mean +- 2 sigma)")
        for kmh in (32, 48, 64, 80, 96):
            states = {mu: wheel_states_lane_change(kmh, mu) for mu in (1.0, 0.1)}
            for name, mode in MODES.items():
                cells, stats = [], {}
                for mu in (1.0, 0.1):
                    st, est = run_states(*states[mu], model, mode, rng)
                    ok = st == IT_OK
                    m, s = (float(np.mean(est[ok])), float(np.std(est[ok]))) if ok.any() else (math.nan, math.nan)
                    stats[mu] = (m, s)
                    cells.append(f"{m:6.3f} / {s:5.3f} ({ok.mean():4.0%})")
                (ma, sa), (mi, si) = stats[1.0], stats[0.1]
                sep = "yes" if (ma - 2 * sa) > (mi + 2 * si) else "no"
                print(f"   {kmh:>5} {name:>8} {cells[0]:>22} {cells[1]:>22}  {sep}")
    if 2 in parts:
        rng = np.random.default_rng(args.seed + 1)  # each part its own stream: --parts picks any
        print("2. straight on the 0.15 deg toe angle, 48 km/h, F_z 4 kN: share NOT_OBSERVABLE / share OK")
        for name, mode in MODES.items():
            for mu in (1.0, 0.1):
                n = 400
                t = np.linspace(0, 10, n)
                st, est = run_states(t, np.full(n, 4000.0), np.full(n, math.radians(0.15)), np.full(n, 13.3),
                                     np.full(n, mu), model, mode, rng, t_from=0.0)
                print(f"   {name:>8} mu {mu}: {np.mean(st == IT_NOT_OBSERVABLE):.0%} / {np.mean(st == IT_OK):.0%}")
    if 3 in parts:
        rng = np.random.default_rng(args.seed + 2)
        alphas = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
        for fz, fused in ((4000.0, False), (2200.0, False), (4000.0, True), (2200.0, True)):
            what = "the fused value (kernel's x, measured utilisation)" if fused else "the kernel's own mu"
            print(f"3. steady slip angle, 60 km/h, F_z {fz / 1000:.1f} kN, profile mode, {what}: mean error, signed "
                  "(share OK)")
            print("   mu \\ alpha " + " ".join(f"{a:>14.1f}" for a in alphas))
            for mu in (0.1, 0.3, 0.6, 1.0):
                row = []
                for a in alphas:
                    n = 200
                    t = np.linspace(0, 4, n)
                    st, est = run_states(t, np.full(n, fz), np.full(n, math.radians(a)), np.full(n, 16.7),
                                         np.full(n, mu), model, MODE_PROFILE, rng, t_from=0.0, fused=fused)
                    ok = st == IT_OK
                    row.append(f"{np.mean(est[ok] - mu):+7.3f} ({ok.mean():3.0%})" if ok.any()
                               else f"{'n/o':>7} ({0:3.0%})")
                print(f"   {mu:>11} " + " ".join(f"{c:>14}" for c in row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
