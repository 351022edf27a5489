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
from typing import Any

import numba
from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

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


# Views without per-call cost. Inside the step a view made by slicing increments and decrements its buffer's
# reference count (an atomic operation each), and a reshape calls into numba's C runtime (~20-30 ns); the cycle
# makes dozens of each. These three build the array structure in place instead. They are only used on buffers
# that the caller holds for the whole call, and their results never leave it.
@intrinsic
def _borrowed(typingctx, a):
    """``a`` without its reference count: the views taken of it inside the call cost no atomic operations.

    Only for a parameter of the calling function (its caller holds the buffer for the whole call), and never
    returned or stored: a borrowed array outlives nothing (on a local array numba may free the buffer after its
    last use while the borrowed one still reads it). tests/test_jit.py holds every use to this."""
    if not isinstance(a, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, args[0])
        dst = make_array(sig.return_type)(context, builder)
        populate_array(dst, data=src.data, shape=src.shape, strides=src.strides, itemsize=src.itemsize,
                       meminfo=None, parent=None)
        return dst._getvalue()

    return a(a), codegen


@intrinsic
def _view2d(typingctx, a, off, rows, cols):
    """``a[off:off + rows * cols].reshape((rows, cols))`` of a contiguous 1-D ``a``, without the reshape's call."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"):
        return None
    ret = a.copy(ndim=2, layout="C")

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, args[0])
        dst = make_array(sig.return_type)(context, builder)
        o, r, c = (context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], sig.args[1:], strict=True))
        shape = cgutils.pack_array(builder, [r, c])
        strides = cgutils.pack_array(builder, [builder.mul(c, src.itemsize), src.itemsize])
        populate_array(dst, data=builder.gep(src.data, [o]), shape=shape, strides=strides, itemsize=src.itemsize,
                       meminfo=src.meminfo, parent=src.parent)
        res = dst._getvalue()
        context.nrt.incref(builder, sig.return_type, res)  # a new reference, as a slice is
        return res

    return ret(a, off, rows, cols), codegen


@intrinsic
def _flat(typingctx, a):
    """The 1-D view of a C-contiguous ``a`` (``a.reshape(a.size)`` without the reshape's call)."""
    if not (isinstance(a, types.Array) and a.layout == "C"):
        return None
    ret = a.copy(ndim=1, layout="C")

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, args[0])
        dst = make_array(sig.return_type)(context, builder)
        n = context.get_constant(types.intp, 1)
        for d in cgutils.unpack_tuple(builder, src.shape, sig.args[0].ndim):
            n = builder.mul(n, d)
        populate_array(dst, data=src.data, shape=cgutils.pack_array(builder, [n]),
                       strides=cgutils.pack_array(builder, [src.itemsize]), itemsize=src.itemsize,
                       meminfo=src.meminfo, parent=src.parent)
        res = dst._getvalue()
        context.nrt.incref(builder, sig.return_type, res)
        return res

    return ret(a), codegen


# called from njit code only (numba supplies the typing context): typed for the checker as what they are there
borrowed: Any = _borrowed
view2d: Any = _view2d
flat: Any = _flat
