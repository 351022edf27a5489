"""What the tire identification has learned, kept across restarts (issue 18, item 1).

A small JSON file under the service's state directory (systemd ``StateDirectory=mufric-ecu``: the unit's
``$STATE_DIRECTORY``), written atomically (a temporary file, fsync, rename):

    {"format": "mufric-ecu tire state", "version": 1, "vehicle": NAME, "vehicle_sha256": HEX,
     "saved_utc": ISO-8601, "learned": [12 floats: theta (3) and its covariance (9), estimation/layout.py TID_*],
     "sha256": HEX of the canonical JSON of every other key}

A file that is missing starts from the prior silently; one that is corrupt (not JSON, a checksum that does not match,
another format or version, values that are not finite or a covariance that is not one) or another vehicle's is
ignored with one log line, and the identification starts from the prior: a wrong stiffness must never be loaded.
"""

import datetime
import hashlib
import json
import logging
import math
import os
import threading
from pathlib import Path

import numpy as np

from ..estimation.layout import TID_LEARNED, TID_UPDATES

log = logging.getLogger(__name__)

FORMAT = "mufric-ecu tire state"
VERSION = 1
FILE_NAME = "tire_state.json"
N_LEARNED = TID_LEARNED[1] - TID_LEARNED[0]
THETA_RANGE = (0.2, 5.0)  # relative stiffness a file may carry (the step clips what it uses tighter)


def default_path() -> Path | None:
    """``$STATE_DIRECTORY/tire_state.json`` under systemd (its first directory), else None (not kept)."""
    d = os.environ.get("STATE_DIRECTORY", "")
    return Path(d.split(":")[0]) / FILE_NAME if d else None


def _digest(doc: dict) -> str:
    body = {k: v for k, v in doc.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def save(path, tire_id: np.ndarray, vehicle_name: str, vehicle_sha256: str) -> None:
    """Write the learned slice of ``tire_id`` (the estimator state's TID region) to ``path`` atomically."""
    a, b = TID_LEARNED
    doc = {"format": FORMAT, "version": VERSION, "vehicle": vehicle_name, "vehicle_sha256": vehicle_sha256,
           "saved_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
           "learned": [float(x) for x in tire_id[a:b]]}
    doc["sha256"] = _digest(doc)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(doc, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _problem(doc, vehicle_name: str, vehicle_sha256: str) -> str:
    if not isinstance(doc, dict):
        return "not a JSON object"
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        return f"format {doc.get('format')!r} version {doc.get('version')!r}, expected {FORMAT!r} {VERSION}"
    if doc.get("sha256") != _digest(doc):
        return "checksum does not match its content"
    if doc.get("vehicle") != vehicle_name or doc.get("vehicle_sha256") != vehicle_sha256:
        return f"learned on vehicle {doc.get('vehicle')!r} (sha256 {str(doc.get('vehicle_sha256'))[:12]}), not this one"
    v = doc.get("learned")
    if not (isinstance(v, list) and len(v) == N_LEARNED and all(isinstance(x, (int, float)) for x in v)
            and all(math.isfinite(x) for x in v)):
        return f"'learned' must be {N_LEARNED} finite numbers"
    th = np.asarray(v[:3])
    P = np.asarray(v[3:12]).reshape(3, 3)
    if not (THETA_RANGE[0] <= th[0] <= THETA_RANGE[1] and THETA_RANGE[0] <= th[1] <= THETA_RANGE[1]):
        return f"stiffness {th[:2].tolist()} outside {list(THETA_RANGE)}"
    if not (np.allclose(P, P.T) and np.all(np.linalg.eigvalsh(P) >= -1e-12)):
        return "covariance not symmetric positive semi-definite"
    return ""


def load(path, tire_id: np.ndarray, vehicle_name: str, vehicle_sha256: str) -> bool:
    """Fill the learned slice of ``tire_id`` from ``path``; True if loaded. Never raises on the file's content:
    a missing file is the prior (no log), a bad or foreign one is ignored with one warning."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        log.warning("tire state %s ignored (%s): the tire identification starts from its prior", path,
                    f"unreadable: {e}")
        return False
    why = _problem(doc, vehicle_name, vehicle_sha256)
    if why:
        log.warning("tire state %s ignored (%s): the tire identification starts from its prior", path, why)
        return False
    a, b = TID_LEARNED
    tire_id[a:b] = doc["learned"]
    return True


class TireStateKeeper:
    """The service's side: load once at start, save every ``every_s`` from a thread of its own (the 1 kHz loop never
    waits for a disk) while the identification has updated since the last save, and once at shutdown."""

    def __init__(self, path, tire_id: np.ndarray, vehicle_name: str, vehicle_sha256: str, every_s: float = 300.0):
        self.path = Path(path)
        self.tire_id = tire_id  # a view into the estimator's state
        self.vehicle = (vehicle_name, vehicle_sha256)
        self.every_s = every_s
        self._saved_updates = -1.0
        self._stop: threading.Event | None = None
        self._thread: threading.Thread | None = None

    def load(self) -> bool:
        ok = load(self.path, self.tire_id, *self.vehicle)
        if ok:
            log.info("tire state loaded from %s", self.path)
        return ok

    def save_if_learned(self) -> bool:
        n = float(self.tire_id[TID_UPDATES])
        if n == self._saved_updates:
            return False
        try:
            save(self.path, self.tire_id.copy(), *self.vehicle)
        except OSError as e:
            log.warning("tire state not saved to %s: %s", self.path, e)
            return False
        self._saved_updates = n
        return True

    def start(self):
        stop = self._stop = threading.Event()

        def loop():
            while not stop.wait(self.every_s):
                self.save_if_learned()

        self._thread = threading.Thread(target=loop, name="tire-state", daemon=True)
        self._thread.start()

    def stop(self):
        if self._stop is not None and self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
        self.save_if_learned()
