"""The one place where numba JIT flags are set, and where numba's cache lives.

``cache=True`` keeps start-up short. numba's cache is keyed by CPU model and by the timestamp
of the function's own source file only: it does not notice changes in other files, so a kernel
that calls another (or reads a layout constant from another module) can load stale machine code
after an edit or an upgrade. The cache therefore lives in a directory named after a hash of all
of this package's sources and of the product's own DBCs (``mufric*.dbc``: the message layouts and the
value tables that ``constants.py`` mirrors): ``$NUMBA_CACHE_DIR/<hash>`` when the variable is set (the systemd unit
sets it), else ``~/.cache/mufric-ecu/numba/<hash>``.

``error_model="numpy"`` makes a division by zero return inf/nan instead of raising: kernels guard
their divisions anyway, but nothing in the hot loop may raise. ``fastmath`` stays off so that
kernels match their NumPy references where the algebra is the same.
"""

import hashlib
import os
from importlib import resources
from pathlib import Path

import numba

JIT_OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath=False, boundscheck=False)


def _dbc_dir() -> Path | None:
    try:
        return Path(str(resources.files("mufric_ecu.data.dbc")))
    except ModuleNotFoundError:  # a source tree without the data mapping: the sources alone
        return None


def _source_hash(root: Path | None = None, dbc_dir: Path | None = None) -> str:
    h = hashlib.sha256()
    root = root or Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    dbc_dir = dbc_dir or _dbc_dir()
    if dbc_dir is not None:
        for p in sorted(dbc_dir.glob("mufric*.dbc")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "mufric-ecu", "numba")
    return Path(base) / _source_hash()


CACHE_DIR = cache_dir()
numba.config.CACHE_DIR = str(CACHE_DIR)  # type: ignore[attr-defined]  # numba.config sets its names at run time


def njit(fn=None, **overrides):
    """``numba.njit`` with the project's flags; usable bare or with overrides."""
    options = {**JIT_OPTIONS, **overrides}
    if fn is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(fn)
