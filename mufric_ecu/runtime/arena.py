"""The cycle's arena: every array the per-cycle njit call reads or writes, in two flat buffers laid out once.

Each array argument of a Python -> numba call is boxed and unboxed (about 70 ns each here), and the cycle
used to take 33 of them. The arena holds them all in one float64 buffer ``af`` and one int64 buffer ``ai``,
so that the call takes six arguments: the input frames, their receive times, their count, the time, ``af``
and ``ai`` (runtime/cycle.py ``cycle_run``). ``ai`` starts with a header: per region its offset, rows and
columns (written by ``build``), then the cycle's controls (``C_*``). The output frames (bytes) are an int64
region read as uint8. Python keeps numpy views of the regions (``Arena.view``), so that the service, the
offline replay and the tests read and write the same memory the kernels do.

The regions, by name (shape; unit where it has one):

float64 ``af``: ``u`` (N_INPUTS; SI units of config/inputs.py), ``pf`` (estimation/layout.py Params.f),
``sf`` (State.f), ``est_out`` (5, N_OUT), ``diag`` (N_DIAG), ``sig_f`` (signals, SF_* columns of
dbc/layout.py), ``o_sig_f``, ``o_values`` (output slots), ``t_sig_f``, ``tf`` (the in-tire source's floats);
int64 ``ai``: ``u_t_ns`` (N_INPUTS; ns), ``pi``, ``si``, ``cstate`` (messages + 1, codec state columns),
``slot_msg`` (N_INPUTS), ``sig_i``, ``msg_i``, ``o_sig_i``, ``o_msg_i``, ``o_cstate``, ``omap`` (rows, 4),
``o_frames`` (output messages, FRAME_BYTES; bytes), ``t_sig_i``, ``t_msg_i``, ``ti``.
"""

import numpy as np

from ..jit import njit, view2d

F_REGIONS = ("u", "pf", "sf", "est_out", "diag", "sig_f", "o_sig_f", "o_values", "t_sig_f", "tf")
I_REGIONS = ("u_t_ns", "pi", "si", "cstate", "slot_msg", "sig_i", "msg_i", "o_sig_i", "o_msg_i", "o_cstate", "omap",
             "o_frames", "t_sig_i", "t_msg_i", "ti")
BYTE_REGIONS = ("o_frames",)  # int64 words read as uint8
# the regions with two dimensions (the kernels read them with f2 / i2 / b2), the others with one (f1 / i1):
# build() refuses an array of the other kind, tests/runtime/test_arena.py holds cycle.py's accessors to it
TWO_D = ("est_out", "sig_f", "o_sig_f", "t_sig_f", "cstate", "sig_i", "msg_i", "o_sig_i", "o_msg_i", "o_cstate", "omap",
         "o_frames", "t_sig_i", "t_msg_i")

# header: three words (offset, rows, cols) per region, float regions first; then the controls
(A_U, A_PF, A_SF, A_EST_OUT, A_DIAG, A_SIG_F, A_O_SIG_F, A_O_VALUES, A_T_SIG_F, A_TF, A_U_T_NS, A_PI, A_SI, A_CSTATE,
 A_SLOT_MSG, A_SIG_I, A_MSG_I, A_O_SIG_I, A_O_MSG_I, A_O_CSTATE, A_OMAP, A_O_FRAMES, A_T_SIG_I, A_T_MSG_I,
 A_TI) = range(0, 3 * 25, 3)
N_REGIONS = len(F_REGIONS) + len(I_REGIONS)
# controls: the sample-mode trigger message row (-1: timer mode), the output messages to encode this cycle,
# 1 to send the friction outputs INVALID, 1 with the in-tire source
C_TRIG, C_N_OUT, C_INVALID, C_TIRE_ON = range(3 * N_REGIONS, 3 * N_REGIONS + 4)
N_HEADER = 3 * N_REGIONS + 4


def _check_header():
    """The header constants follow the region names: a region added without its constant (or out of order)
    fails here, at import, not as a kernel reading another region's memory."""
    names = F_REGIONS + I_REGIONS
    g = globals()
    for k, name in enumerate(names):
        const = g.get(f"A_{name.upper()}")
        if const != 3 * k:
            raise ImportError(f"runtime/arena.py: A_{name.upper()} is {const}, its region is number {k}")


_check_header()


class Arena:
    """The two buffers and their header; ``view(name)`` a numpy view of a region (its dtype and shape)."""

    def __init__(self, af: np.ndarray, ai: np.ndarray):
        self.af = af
        self.ai = ai

    def view(self, name: str) -> np.ndarray:
        names = F_REGIONS + I_REGIONS
        h = 3 * names.index(name)
        o, r, c = (int(x) for x in self.ai[h:h + 3])
        if name in BYTE_REGIONS:
            words = (r * c + 7) // 8
            return self.ai[o:o + words].view(np.uint8)[: r * c].reshape(r, c)
        buf = self.af if name in F_REGIONS else self.ai
        return buf[o:o + r * c].reshape(r, c) if c else buf[o:o + r]


def build(arrays: dict) -> Arena:
    """An arena holding a copy of every region in ``arrays`` (name -> array of 1 or 2 dimensions, float64 for
    the float regions, int64 for the int ones, uint8 for the byte ones). Raises ValueError naming a missing,
    unknown or mistyped region."""
    names = F_REGIONS + I_REGIONS
    if set(arrays) != set(names):
        raise ValueError(f"arena regions: missing {sorted(set(names) - set(arrays))}, "
                         f"unknown {sorted(set(arrays) - set(names))}")
    shapes, n_f, n_i = {}, 0, N_HEADER
    for name in names:
        a = np.asarray(arrays[name])
        want = np.uint8 if name in BYTE_REGIONS else (np.float64 if name in F_REGIONS else np.int64)
        ndim = 2 if name in TWO_D else 1
        if a.dtype != want or a.ndim != ndim:
            raise ValueError(f"arena region {name}: {a.dtype} with {a.ndim} dimensions, needs {np.dtype(want)} "
                             f"with {ndim}")
        r, c = (a.shape[0], a.shape[1]) if a.ndim == 2 else (a.shape[0], 0)
        if a.ndim == 2 and c == 0:
            raise ValueError(f"arena region {name}: no columns")
        size = (r * c + 7) // 8 if name in BYTE_REGIONS else r * max(c, 1)
        if name in F_REGIONS:
            shapes[name] = (n_f, r, c)
            n_f += size
        else:
            shapes[name] = (n_i, r, c)
            n_i += size
    arena = Arena(np.zeros(max(n_f, 1)), np.zeros(n_i, np.int64))
    for k, name in enumerate(names):
        arena.ai[3 * k:3 * k + 3] = shapes[name]
        arena.view(name)[...] = arrays[name]
    return arena


# --- the regions inside the kernels (one small view each; the header gives offset and shape) -------------
@njit(inline="always")
def f1(af, ai, h):
    o = ai[h]
    return af[o:o + ai[h + 1]]


@njit(inline="always")
def f2(af, ai, h):
    o = ai[h]
    return view2d(af, o, ai[h + 1], ai[h + 2])


@njit(inline="always")
def i1(ai, h):
    o = ai[h]
    return ai[o:o + ai[h + 1]]


@njit(inline="always")
def i2(ai, h):
    o = ai[h]
    return view2d(ai, o, ai[h + 1], ai[h + 2])


@njit(inline="always")
def b2(ai, h):
    o = ai[h]
    n = ai[h + 1] * ai[h + 2]
    return view2d(ai[o:o + (n + 7) // 8].view(np.uint8), 0, ai[h + 1], ai[h + 2])
