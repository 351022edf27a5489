"""What the tire identification has learned, kept across restarts (issue 18, item 1).

A small JSON file under the service's state directory (systemd ``StateDirectory=mufric-ecu``: the unit's
``$STATE_DIRECTORY``), written atomically (a temporary file, fsync, rename):

    {"format": "mufric-ecu tire state", "version": 1, "vehicle": NAME, "vehicle_sha256": HEX,
     "saved_utc": ISO-8601, "learned": [20 floats: theta (4) and its covariance (16), estimation/layout.py TID_*],
     "sha256": HEX of the canonical JSON of every other key}

A file that is missing starts from the prior silently; one that is corrupt (not JSON, a checksum that does not match,
another format or version, values that are not finite numbers, a stiffness outside what the step uses, variances
above the prior's or a covariance that is not one, a rolling axle that is not at its prior) or another vehicle's is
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

from ..estimation.layout import N_TID_PAR, TID_LEARNED, TID_UPDATES, TID_V_OFFSET
from ..estimation.step import TID_THETA_MAX, TID_THETA_MIN

log = logging.getLogger(__name__)

FORMAT = "mufric-ecu tire state"
VERSION = 1
FILE_NAME = "tire_state.json"
N_LEARNED = TID_LEARNED[1] - TID_LEARNED[0]
N = N_TID_PAR


def default_path() -> Path | None:
    """``$STATE_DIRECTORY/tire_state.json`` under systemd (its first directory), else None (not kept)."""
    d = os.environ.get("STATE_DIRECTORY", "")
    return Path(d.split(":")[0]) / FILE_NAME if d else None


def _digest(doc: dict) -> str:
    body = {k: v for k, v in doc.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def save(path, learned: np.ndarray, vehicle_name: str, vehicle_sha256: str) -> None:
    """Write ``learned`` (the estimator state's TID_LEARNED slice) to ``path`` atomically: a temporary file, fsync,
    rename, fsync of the directory (so that the rename survives a power cut)."""
    doc = {"format": FORMAT, "version": VERSION, "vehicle": vehicle_name, "vehicle_sha256": vehicle_sha256,
           "saved_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
           "learned": [float(x) for x in learned]}
    doc["sha256"] = _digest(doc)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(doc, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _problem(doc, vehicle_name: str, vehicle_sha256: str, prior_var: float, driven: int) -> str:
    if not isinstance(doc, dict):
        return "not a JSON object"
    ver = doc.get("version")
    if doc.get("format") != FORMAT or type(ver) is not int or ver != VERSION:
        return f"format {doc.get('format')!r} version {ver!r}, expected {FORMAT!r} {VERSION}"
    if doc.get("sha256") != _digest(doc):
        return "checksum does not match its content"
    if doc.get("vehicle") != vehicle_name or doc.get("vehicle_sha256") != vehicle_sha256:
        return f"learned on vehicle {doc.get('vehicle')!r} (sha256 {str(doc.get('vehicle_sha256'))[:12]}), not this one"
    v = doc.get("learned")
    if not (isinstance(v, list) and len(v) == N_LEARNED and all(type(x) in (int, float) for x in v)
            and all(math.isfinite(float(x)) for x in v)):
        return f"'learned' must be {N_LEARNED} finite numbers"
    th = np.asarray(v[:N], float)
    P = np.asarray(v[N:N + N * N], float).reshape(N, N)
    if not all(TID_THETA_MIN <= th[a] <= TID_THETA_MAX for a in range(2)):
        return f"stiffness {th[:2].tolist()} outside [{TID_THETA_MIN}, {TID_THETA_MAX}] x nominal"
    caps = [prior_var, prior_var] + [TID_V_OFFSET] * (N - 2)
    if not all(0.0 < P[a, a] <= caps[a] * (1 + 1e-9) for a in range(N)):
        return "variances outside (0, the prior's]"
    if not (np.allclose(P, P.T, rtol=1e-12, atol=0.0) and np.all(np.linalg.eigvalsh(P) > 0.0)):
        return "covariance not symmetric positive definite"
    if driven in (1, 2):  # the rolling axle is never learned: a file that says otherwise was not written by us
        other = 1 if driven == 1 else 0
        if th[other] != 1.0 or not math.isclose(P[other, other], prior_var, rel_tol=1e-9):
            return f"the rolling axle's stiffness {th[other]} is not the prior's"
    return ""


def load(path, tire_id: np.ndarray, vehicle_name: str, vehicle_sha256: str, prior_var: float,
         driven: int = 0) -> bool:
    """Fill the learned slice of ``tire_id`` from ``path``; True if loaded. Never raises: a missing file is the prior
    (no log), a bad or foreign one is ignored with one warning. ``prior_var``: the stiffness prior's variance;
    ``driven``: the driven axle's code (1 front, 2 rear; 0 not checked)."""
    path = Path(path)
    try:
        if not path.exists():
            return False
        doc = json.loads(path.read_text())
        why = _problem(doc, vehicle_name, vehicle_sha256, prior_var, driven)
    except (OSError, UnicodeDecodeError, ValueError, RecursionError, OverflowError, TypeError) as e:
        why = f"unreadable: {type(e).__name__}: {e}"
    if why:
        log.warning("tire state %s ignored (%s): the tire identification starts from its prior", path, why)
        return False
    a, b = TID_LEARNED
    tire_id[a:b] = doc["learned"]
    return True


class TireStateKeeper:
    """The service's side: load once at start; every ``every_s`` a writer thread asks the loop for a snapshot (the
    step runs without the interpreter lock, so only the loop's thread copies the state: ``poll`` between cycles) and
    writes it while the identification has updated since the last save; once more at shutdown."""

    def __init__(self, path, tire_id: np.ndarray, vehicle_name: str, vehicle_sha256: str, prior_var: float,
                 driven: int, every_s: float = 300.0):
        self.path = Path(path)
        self.tire_id = tire_id  # a view into the estimator's state (the cycle's arena)
        self.vehicle = (vehicle_name, vehicle_sha256)
        self.prior = (prior_var, driven)
        self.every_s = every_s
        self.due = False  # set by the writer thread, served by poll() in the loop
        self._buf = np.empty(N_LEARNED)
        self._updates = np.zeros(1)
        self._saved_updates = -1.0
        self._taken = threading.Event()
        self._stop: threading.Event | None = None
        self._thread: threading.Thread | None = None

    def load(self) -> bool:
        ok = load(self.path, self.tire_id, *self.vehicle, *self.prior)
        if ok:
            log.info("tire state loaded from %s", self.path)
        return ok

    def poll(self) -> None:
        """In the loop's thread, between cycles: the snapshot a due save waits for (no allocation)."""
        if self.due:
            a, b = TID_LEARNED
            self._buf[:] = self.tire_id[a:b]
            self._updates[0] = self.tire_id[TID_UPDATES]
            self.due = False
            self._taken.set()

    def _write(self) -> bool:
        n = float(self._updates[0])
        if n == self._saved_updates:
            return False
        try:
            save(self.path, self._buf, *self.vehicle)
        except OSError as e:
            log.warning("tire state not saved to %s: %s", self.path, e)
            return False
        self._saved_updates = n
        return True

    def start(self):
        stop = self._stop = threading.Event()

        def loop():
            while not stop.wait(self.every_s):
                self._taken.clear()
                self.due = True
                if self._taken.wait(5.0) and not stop.is_set():
                    self._write()

        self._thread = threading.Thread(target=loop, name="tire-state", daemon=True)
        self._thread.start()

    def stop(self):
        """After the loop has ended: the last snapshot, written."""
        if self._stop is not None and self._thread is not None:
            self._stop.set()
            self._taken.set()
            self._thread.join(timeout=5.0)
        self.due = True
        self.poll()
        self._write()
