"""The ground-truth file beside every simulated trace: ``<trace stem>.truth.npz``.

This docstring is the format's one description. Arrays sampled at 1 kHz on the trace's own clock:

- ``t``: seconds (float64; everything else float32), same origin as the trace's timestamps (sample k is the
  plant state at ``t[k]``; the frames stamped in the millisecond that starts at ``t[k]`` carry the sensor
  values of sample k).
- per wheel w in fl, fr, rl, rr:
  ``mu_peak_x_w``, ``mu_peak_y_w``: peak longitudinal / lateral friction coefficient the tire can deliver on
  that surface at its current normal load (Magic Formula: the friction-scaled curve's D / F_z). ``mu_peak_x_w``
  is the road-friction label the estimator's MuEst/MuLo/MuHi are scored against.
  ``fx_w``, ``fy_w``, ``fz_w``: tire forces in N, tire frame (x along the wheel heading, y left, z up).
  ``slip_w``: slip ratio (R omega - v_x,w) / |v_x,w| (ISO, traction positive). ``alpha_w``: slip angle in rad,
  -atan(v_y,w / |v_x,w|), positive when it produces a leftward force (the estimator's sign).
  ``mu_util_w``: utilised friction sqrt(F_x^2 + F_y^2) / F_z. ``torque_w``: applied drive (+) / brake (-) torque
  in N m. ``mu_road_w``: the scenario's road friction under the wheel.
- vehicle: ``vx``, ``vy`` (m/s, yaw frame at the CG), ``yaw_rate`` (rad/s), ``ax``, ``ay`` (m/s^2, yaw frame),
  ``x``, ``y``, ``psi`` (m, m, rad; ground frame), ``roll``, ``pitch`` (rad, ISO), ``delta`` (road-wheel angle, rad).
- ``meta``: a JSON string: scenario, vehicle, profile, seed, simulator version, scenario file hash.
"""

import json

import numpy as np

from ..errors import TraceError
from .plant import (
    TR_ALPHA,
    TR_AX,
    TR_AY,
    TR_DELTA,
    TR_FX,
    TR_FY,
    TR_FZ,
    TR_MUROAD,
    TR_MUUTIL,
    TR_MUX,
    TR_MUY,
    TR_PHI,
    TR_PSI,
    TR_PX,
    TR_PY,
    TR_R,
    TR_SLIP,
    TR_THETA,
    TR_TORQUE,
    TR_VX,
    TR_VY,
)

WHEELS = ("fl", "fr", "rl", "rr")
PER_WHEEL = {"mu_peak_x": TR_MUX, "mu_peak_y": TR_MUY, "fx": TR_FX, "fy": TR_FY, "fz": TR_FZ, "slip": TR_SLIP,
             "alpha": TR_ALPHA, "mu_util": TR_MUUTIL, "torque": TR_TORQUE, "mu_road": TR_MUROAD}
VEHICLE = {"vx": TR_VX, "vy": TR_VY, "yaw_rate": TR_R, "ax": TR_AX, "ay": TR_AY, "x": TR_PX, "y": TR_PY,
           "psi": TR_PSI, "roll": TR_PHI, "pitch": TR_THETA, "delta": TR_DELTA}


def truth_arrays(truth: np.ndarray, t_s: np.ndarray) -> dict:
    out = {"t": t_s}
    for name, col in VEHICLE.items():
        out[name] = truth[:, col].copy()
    for name, col in PER_WHEEL.items():
        for i, w in enumerate(WHEELS):
            out[f"{name}_{w}"] = truth[:, col + i].copy()
    return out


def truth_path(trace_path) -> str:
    s = str(trace_path)
    for suffix in (".log.gz", ".log", ".gz"):
        if s.endswith(suffix):
            return s[: -len(suffix)] + ".truth.npz"
    return s + ".truth.npz"


def save_truth(path, arrays: dict, meta: dict):
    """float32 except ``t`` (float64: a float32 second count loses the millisecond after ~2 hours);
    7 significant digits are far below any sensor's resolution and halve the committed fixtures."""
    out = {k: (v if k == "t" else v.astype(np.float32)) for k, v in arrays.items()}
    np.savez_compressed(path, meta=np.array(json.dumps(meta, sort_keys=True)), **out)


def load_truth(path) -> tuple[dict, dict]:
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "meta"}
            meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
    except (OSError, ValueError) as exc:
        raise TraceError(f"{path}: not a truth file: {exc}") from None
    missing = [k for k in ("t", "mu_peak_x_fl", "vx") if k not in arrays]
    if missing:
        raise TraceError(f"{path}: truth file lacks {', '.join(missing)}")
    return arrays, meta
