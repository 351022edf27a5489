"""The Song network's model file: weights, normalisation, input order and provenance (JSON).

Format ``mufric-song-mlp`` version 1 (keys below). A missing, malformed or mismatched file
is a start-up :class:`ModelError` naming the file and the key at fault.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..kernels.mlp import mlp_size

FORMAT = "mufric-song-mlp"
FORMAT_VERSION = 1
# Song et al. (2017), Sec. 3.2: four wheel speeds, four slip ratios, yaw rate, a_x, a_y, steering-wheel angle
INPUTS = ("w_fl", "w_fr", "w_rl", "w_rr", "kappa_fl", "kappa_fr", "kappa_rl", "kappa_rr", "yaw_rate", "ax", "ay",
          "steer_wheel_deg")
LAYERS = (12, 10, 10, 1)
ACTIVATIONS = ("tansig", "tansig", "purelin")


@dataclass(frozen=True)
class MlpModel:
    path: str
    trained: bool
    flat: np.ndarray  # kernels/mlp.py layout
    shape: tuple  # n_in, h1, h2
    meta: dict


def _arr(d, key, shape, path):
    if key not in d:
        raise ModelError(f"{path}: model file lacks {key!r}")
    try:
        a = np.asarray(d[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(f"{path}: {key!r} is not numeric") from None
    if a.shape != shape:
        raise ModelError(f"{path}: {key!r} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{path}: {key!r} holds non-finite values")
    return a


def _listed(v) -> tuple | None:
    """A list field as a tuple; None for anything else (null, a number, text: no match, a clear error)."""
    return tuple(v) if isinstance(v, list) else None


def load_model(path) -> MlpModel:
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelError(f"{path}: model file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: cannot read model file: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ModelError(f"{path}: not a {FORMAT} model file "
                         f"(format={d.get('format') if isinstance(d, dict) else None!r})")
    if d.get("format_version") != FORMAT_VERSION:
        raise ModelError(f"{path}: format_version {d.get('format_version')!r} not supported (need {FORMAT_VERSION})")
    if _listed(d.get("layers")) != LAYERS:
        raise ModelError(f"{path}: layers {d.get('layers')!r} do not match the estimator's {list(LAYERS)}")
    if _listed(d.get("activations")) != ACTIVATIONS:
        raise ModelError(f"{path}: activations {d.get('activations')!r}, expected {list(ACTIVATIONS)}")
    if _listed(d.get("inputs")) != INPUTS:
        raise ModelError(f"{path}: input order {d.get('inputs')!r} does not match the estimator's {list(INPUTS)}")
    n, h1, h2, _ = LAYERS
    w1 = _arr(d, "W1", (h1, n), path)
    b1 = _arr(d, "b1", (h1,), path)
    w2 = _arr(d, "W2", (h2, h1), path)
    b2 = _arr(d, "b2", (h2,), path)
    w3 = _arr(d, "W3", (1, h2), path)
    b3 = _arr(d, "b3", (1,), path)
    xmin = _arr(d, "x_min", (n,), path)
    xmax = _arr(d, "x_max", (n,), path)
    y = _arr(d, "y_range", (2,), path)
    if np.any(xmax <= xmin) or not y[1] > y[0]:
        raise ModelError(f"{path}: normalisation ranges must have max > min")
    flat = np.concatenate([w1.ravel(), b1, w2.ravel(), b2, w3.ravel(), b3, xmin, xmax, y])
    assert flat.size == mlp_size(n, h1, h2)
    trained = d.get("trained")
    if not isinstance(trained, bool):
        raise ModelError(f"{path}: 'trained' must be true or false")
    meta = {k: v for k, v in d.items() if k not in ("W1", "b1", "W2", "b2", "W3", "b3")}
    return MlpModel(str(path), trained, flat, (n, h1, h2), meta)


def write_model(path, w1, b1, w2, b2, w3, b3, x_min, x_max, y_range, trained: bool, **meta):
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, "trained": bool(trained), "inputs": list(INPUTS),
           "layers": list(LAYERS), "activations": list(ACTIVATIONS), **meta,
           "x_min": list(map(float, x_min)), "x_max": list(map(float, x_max)), "y_range": list(map(float, y_range)),
           "W1": np.asarray(w1).tolist(), "b1": np.asarray(b1).tolist(), "W2": np.asarray(w2).tolist(),
           "b2": np.asarray(b2).tolist(), "W3": np.asarray(w3).tolist(), "b3": np.asarray(b3).tolist()}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


def write_provisional(path, vehicle: str, seed: int = 0):
    """An UNTRAINED network (Nguyen-Widrow-scaled random weights, fixed seed): a placeholder
    with the right shape and normalisation, never used for estimates (``trained: false``)."""
    rng = np.random.default_rng(seed)
    n, h1, h2, _ = LAYERS
    scale1 = 0.7 * h1 ** (1.0 / n)
    scale2 = 0.7 * h2 ** (1.0 / h1)
    x_min = [0.0] * 4 + [-1.0] * 4 + [-1.0, -12.0, -12.0, -540.0]
    x_max = [120.0] * 4 + [1.0] * 4 + [1.0, 12.0, 12.0, 540.0]
    write_model(path, rng.uniform(-1, 1, (h1, n)) * scale1 / math.sqrt(n), rng.uniform(-scale1, scale1, h1),
                rng.uniform(-1, 1, (h2, h1)) * scale2 / math.sqrt(h1), rng.uniform(-scale2, scale2, h2),
                rng.uniform(-0.5, 0.5, (1, h2)), [0.0], x_min, x_max, [0.0, 1.2], trained=False,
                vehicle=vehicle, provisional="UNTRAINED placeholder: replace with `mufric-ecu train`", seed=seed)
