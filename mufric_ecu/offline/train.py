"""Training Song's network (Song et al. 2017, Sec. 3) on simulated data (``mufric-ecu train``).

Data: the simulator's runs of Song's Table 2 grid (``song_t2_grid``: friction x steering-wheel angle x torque
per wheel x initial speed, 5 s each); every run's sensor signals go through the estimator's own step, and the
network's 12 inputs are taken where the step computes them (four wheel speeds, the step's slip ratios, its
filtered yaw rate, a_x, a_y and the offset-corrected steering-wheel angle), so the network learns on exactly
what it will see in the service. Target: the road friction (truth ``mu_peak_x``, mean of the four wheels).
Samples are taken every ``stride`` ms of each run (the paper: 12,348 samples in all), only where the
estimator is excited (the brush excitation at ``eps_min`` on a wheel): the fusion blends the network in only
there (kernels/fusion.py), and elsewhere the inputs carry no friction information - a cruising car's wheel
speeds, accelerations and steering are the same on ice and on asphalt, so those samples only teach the
network the grid's mean (R 0.75 on the test split with them, 0.99 without, ``--all-samples``). The paper's
samples come from braking and steering manoeuvres. The split is 70/15/15 *by run* (samples of one run are
near-duplicates). Training: Levenberg-Marquardt on the sum of squared errors
with MATLAB trainlm's defaults (mu 1e-3, x0.1 / x10, at most 1000 epochs, early stop after 6 epochs without a
better validation error), deterministic from the seed; R and MSE reported per split.
"""

import hashlib
import math
import time

import numpy as np

from ..config.inputs import N_INPUTS
from ..errors import ConfigError
from ..estimation.estimator import Estimator
from ..estimation.layout import O_EXC, S_NNX, SF_SCRATCH
from ..estimation.model import INPUTS, LAYERS, write_model
from ..estimation.params import P_EPS_MIN, P_W_NN
from ..kernels.mlp import mlp_unpack
from ..sim import SIM_VERSION
from ..sim.run import MS_NS, T0_NS, simulate
from ..sim.scenario import load_scenarios

NN_IN = len(INPUTS)
PLANTS = ("project", "randomized")  # the vehicle's own plant, or one drawn plant per run


def features_of_run(res, vehicle, mu, stride: int = 20, skip_s: float = 0.5, excited_only: bool = True):
    """(X, y) of one simulated run: the step's network inputs every ``stride`` samples after ``skip_s``
    (with ``excited_only``, those where a wheel's brush excitation reaches ``eps_min``), and the road
    friction ``mu`` (per sample) as the target."""
    est = Estimator(vehicle)
    est.params.f[P_W_NN] = 1e-12  # makes the step fill its network inputs; its share in the fusion is nil
    eps_min = est.params.p[P_EPS_MIN]
    exc = est.out[:4, O_EXC]
    sf = est.state.f
    u_t = np.zeros(N_INPUTS, np.int64)
    X, y = [], []
    for k in range(res.inputs.shape[0]):
        t = T0_NS + k * MS_NS
        u_t[:] = t
        sf[SF_SCRATCH + S_NNX:SF_SCRATCH + S_NNX + NN_IN] = np.nan
        est.step(t, res.inputs[k], u_t)
        if k % stride or k < skip_s * 1000:
            continue
        if excited_only and not np.any(exc >= eps_min):
            continue
        x = sf[SF_SCRATCH + S_NNX:SF_SCRATCH + S_NNX + NN_IN]
        if np.all(np.isfinite(x)):
            X.append(x.copy())
            y.append(mu[k])
    return np.array(X).reshape(-1, NN_IN), np.array(y)


def build_dataset(vehicle, scenario="song_t2_grid", stride=20, progress=None, excited_only=True, plants="project"):
    """Per run: (X, y). Returns the list and a hash of the data. ``plants`` "randomized": run i on its own drawn car
    and tires (sim/randomize.py, the ``train`` draws: none of them a plant of the evaluation suites), so that the
    network does not learn one tire; the split by run is then a split by plant too."""
    from ..sim.plant import TR_MUX
    from ..sim.randomize import base_tire, draw_plant

    if plants not in PLANTS:
        raise ConfigError(f"plants {plants!r} unknown (choose {', '.join(PLANTS)})")
    runs = load_scenarios(scenario)
    base = base_tire(vehicle)
    data = []
    h = hashlib.sha256()
    for i, sc in enumerate(runs):
        res = simulate(sc, vehicle, draw=draw_plant(i, base, "train") if plants == "randomized" else None)
        X, y = features_of_run(res, vehicle, res.truth[:, TR_MUX:TR_MUX + 4].mean(axis=1), stride,
                               excited_only=excited_only)
        data.append((X, y))
        h.update(X.tobytes())
        h.update(y.tobytes())
        if progress is not None:
            progress((i + 1) / len(runs))
    return data, h.hexdigest(), runs


# --- the network (numpy; the same arithmetic as kernels/mlp.py) ------------------------------------
def _unpack(theta):
    n, h1, h2, _ = LAYERS
    return mlp_unpack(theta, n, h1, h2)


def forward_jac(theta, Xn, want_jac=True):
    """Normalised output (N,) and its Jacobian w.r.t. theta (N x P) by back-propagation."""
    w1, b1, w2, b2, w3, b3 = _unpack(theta)
    a1 = np.tanh(Xn @ w1.T + b1)
    a2 = np.tanh(a1 @ w2.T + b2)
    out = a2 @ w3[0] + b3[0]
    if not want_jac:
        return out, None
    N = Xn.shape[0]
    d2 = w3[0] * (1 - a2 ** 2)  # N x h2
    d1 = (d2 @ w2) * (1 - a1 ** 2)  # N x h1
    J = np.concatenate([(d1[:, :, None] * Xn[:, None, :]).reshape(N, -1), d1,
                        (d2[:, :, None] * a1[:, None, :]).reshape(N, -1), d2, a2, np.ones((N, 1))], axis=1)
    return out, J


def _init(rng):
    """Nguyen-Widrow-like initial weights (MATLAB's initnw in spirit)."""
    n, h1, h2, _ = LAYERS
    parts = [rng.uniform(-1, 1, (h1, n)) * 0.7 * h1 ** (1 / n) / math.sqrt(n), rng.uniform(-1, 1, h1),
             rng.uniform(-1, 1, (h2, h1)) * 0.7 * h2 ** (1 / h1) / math.sqrt(h1), rng.uniform(-1, 1, h2),
             rng.uniform(-0.5, 0.5, h2), np.zeros(1)]
    return np.concatenate([p.ravel() for p in parts])


def train_lm(Xn_tr, yn_tr, Xn_va, yn_va, seed=0, max_epochs=1000, max_fail=6, mu=1e-3, progress=None):
    rng = np.random.default_rng(seed)
    theta = _init(rng)
    best = (np.inf, theta.copy(), 0)
    fails = 0
    P = theta.size
    for epoch in range(1, max_epochs + 1):
        out, J = forward_jac(theta, Xn_tr)
        e = yn_tr - out
        sse = float(e @ e)
        JtJ = J.T @ J
        g = J.T @ e
        while True:
            step = np.linalg.solve(JtJ + mu * np.eye(P), g)
            cand = theta + step
            e2 = yn_tr - forward_jac(cand, Xn_tr, want_jac=False)[0]
            if float(e2 @ e2) < sse:
                theta = cand
                mu = max(mu * 0.1, 1e-20)
                break
            mu *= 10.0
            if mu > 1e10:
                break
        va = forward_jac(theta, Xn_va, want_jac=False)[0] - yn_va
        va_mse = float(va @ va) / max(va.size, 1)
        if va_mse < best[0]:
            best, fails = (va_mse, theta.copy(), epoch), 0
        else:
            fails += 1
        if progress is not None:
            progress(epoch, sse / yn_tr.size, va_mse)
        if fails >= max_fail or mu > 1e10:
            break
    return best[1], best[2], epoch


def _norm(a, lo, hi):
    return 2.0 * (a - lo) / (hi - lo) - 1.0


def train(vehicle, out_path, seed=0, stride=20, scenario="song_t2_grid", log=print, progress=None,
          excited_only=True, plants="project") -> dict:
    t0 = time.monotonic()
    data, data_hash, runs = build_dataset(vehicle, scenario, stride, progress=progress, excited_only=excited_only,
                                          plants=plants)
    n_empty = sum(1 for _, y in data if y.size == 0)
    if n_empty == len(runs):
        raise ConfigError(f"scenario {scenario!r}: no run excites the tires enough to train on (brush "
                          f"excitation below eps_min throughout; add braking, traction or steering)")
    data = [d for d in data if d[1].size]  # the split is by run: a run without samples is no run
    t_data = time.monotonic() - t0
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(data))
    n_tr, n_va = int(0.7 * len(data)), int(0.15 * len(data))
    split = {"train": order[:n_tr], "validation": order[n_tr:n_tr + n_va], "test": order[n_tr + n_va:]}
    sets = {k: (np.concatenate([data[i][0] for i in v]), np.concatenate([data[i][1] for i in v]))
            for k, v in split.items()}
    Xtr, ytr = sets["train"]
    x_min, x_max = Xtr.min(axis=0), Xtr.max(axis=0)
    x_max = np.where(x_max > x_min, x_max, x_min + 1.0)
    y_range = (float(ytr.min()), float(ytr.max()))
    norm = {k: (_norm(X, x_min, x_max), _norm(y, *y_range)) for k, (X, y) in sets.items()}
    log(f"data: {len(data)} runs, {sum(len(d[1]) for d in data)} samples in {t_data:.0f} s "
        f"(train {len(ytr)}, validation {len(sets['validation'][1])}, test {len(sets['test'][1])})")
    t1 = time.monotonic()
    theta, best_epoch, epochs = train_lm(*norm["train"], *norm["validation"], seed=seed)
    t_train = time.monotonic() - t1
    stats = {}
    for k, (Xn, _yn) in norm.items():
        pred = (forward_jac(theta, Xn, want_jac=False)[0] + 1) / 2 * (y_range[1] - y_range[0]) + y_range[0]
        y = sets[k][1]
        stats[k] = {"R": float(np.corrcoef(pred, y)[0, 1]) if y.size > 1 else None,
                    "MSE": float(np.mean((pred - y) ** 2)), "samples": int(y.size), "runs": int(len(split[k]))}
    w1, b1, w2, b2, w3, b3 = _unpack(theta)
    meta = {"vehicle": vehicle.name, "vehicle_sha256": vehicle.sha256, "simulator_version": SIM_VERSION,
            "scenario": scenario, "plants": plants, "data_sha256": data_hash, "seed": seed, "stride_ms": stride,
            "samples": "excited only (brush excitation >= eps_min on a wheel)" if excited_only else "all",
            "runs_without_samples": n_empty,
            "epochs": epochs, "best_epoch": best_epoch, "training": "Levenberg-Marquardt (trainlm defaults)",
            "split": "70/15/15 by run" + (" (one drawn plant per run: by plant)" if plants == "randomized" else ""),
            "stats": stats}
    write_model(out_path, w1, b1, w2, b2, w3, b3, x_min, x_max, y_range, trained=True, **meta)
    return {**meta, "data_s": t_data, "train_s": t_train, "model": str(out_path)}

