"""runtime/arena.py: the cycle's two buffers, their header, and the views Python and the kernels take."""

import numpy as np
import pytest

from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.jit import njit
from mufric_ecu.runtime import arena as A
from mufric_ecu.runtime.cycle import Cycle


def _regions(**override):
    rng = np.random.default_rng(1)
    out = {}
    for name in A.F_REGIONS + A.I_REGIONS:
        shape = (3, 5) if name in A.TWO_D else (7,)
        if name in A.BYTE_REGIONS:
            out[name] = rng.integers(0, 256, (3, 72)).astype(np.uint8)
        elif name in A.F_REGIONS:
            out[name] = rng.normal(size=shape)
        else:
            out[name] = rng.integers(-1000, 1000, shape).astype(np.int64)
    out.update(override)
    return out


@njit
def _kernel_reads(af, ai, which):
    """What the kernels see of a region (flattened, as float), through the header."""
    if which == 0:
        return A.f1(af, ai, A.A_U).astype(np.float64)
    if which == 1:
        return A.f2(af, ai, A.A_EST_OUT).ravel().astype(np.float64)
    if which == 2:
        return A.i2(ai, A.A_CSTATE).ravel().astype(np.float64)
    if which == 3:
        return A.i1(ai, A.A_U_T_NS).astype(np.float64)
    return A.b2(ai, A.A_O_FRAMES).ravel().astype(np.float64)


def test_every_region_reads_back_as_written_from_python_and_from_a_kernel():
    arrays = _regions()
    a = A.build(arrays)
    for name, x in arrays.items():
        v = a.view(name)
        assert v.dtype == x.dtype and v.shape == x.shape and np.array_equal(v, x), name
    for which, name in enumerate(("u", "est_out", "cstate", "u_t_ns", "o_frames")):
        assert np.array_equal(_kernel_reads(a.af, a.ai, which), arrays[name].ravel().astype(np.float64)), name
    # a view is the memory: a write from Python is what the kernel reads next
    a.view("o_frames")[1, 5] = 255 - arrays["o_frames"][1, 5]
    assert _kernel_reads(a.af, a.ai, 4)[72 + 5] == 255 - arrays["o_frames"][1, 5]
    # regions do not overlap: writing one leaves every other as it was
    a.view("sf")[...] = -1.0
    for name, x in arrays.items():
        if name not in ("sf", "o_frames"):
            assert np.array_equal(a.view(name), x), name


def test_a_mistyped_missing_or_unknown_region_is_refused_by_name():
    with pytest.raises(ValueError, match="region u: int64"):
        A.build(_regions(u=np.zeros(4, np.int64)))
    with pytest.raises(ValueError, match="region sf: float64 with 2 dimensions, needs float64 with 1"):
        A.build(_regions(sf=np.zeros((2, 3))))
    with pytest.raises(ValueError, match="region o_frames"):
        A.build(_regions(o_frames=np.zeros((3, 72), np.int64)))
    bad = _regions()
    del bad["ti"]
    with pytest.raises(ValueError, match=r"missing \['ti'\]"):
        A.build(bad)
    with pytest.raises(ValueError, match=r"unknown \['extra'\]"):
        A.build(_regions(extra=np.zeros(1)))


def test_the_header_constants_follow_the_region_names(monkeypatch):
    A._check_header()  # as at import
    monkeypatch.setattr(A, "A_SF", A.A_DIAG)
    with pytest.raises(ImportError, match="A_SF"):
        A._check_header()


def test_the_cycle_lives_in_its_arena_and_takes_six_arguments():
    """Python's views (estimator state, codec state, output frames) are the arena's memory, and the per-cycle
    call takes six arguments: frames, receive times, count, time and the two buffers."""
    import inspect

    from mufric_ecu.runtime.cycle import cycle_run

    v = load_vehicle()
    c = Cycle(load_profile("native", v), v)
    for arr in (c.u, c.u_t_ns, c.cstate, c.o_values, c.o_frames, c.est.params.f, c.est.state.f, c.est.state.i,
                c.est.out, c.est.diag, c.est.state.rls, c.est.params.p):
        assert np.shares_memory(arr, c.arena.af) or np.shares_memory(arr, c.arena.ai)
    assert len(inspect.signature(cycle_run.py_func).parameters) == 6
    c.run(np.zeros((1, 72), np.uint8), np.zeros(1, np.int64), 0, 10**9, with_health=True)
    assert c.o_frames[2].any()  # the health frame was encoded into the arena, seen through the Python view


def test_the_cycle_reads_each_region_with_the_accessor_of_its_dimensions():
    """A 2-D region read with f1 would see its first row only, a 1-D one read with f2 an empty array (and
    numba checks no bounds): every accessor in runtime/cycle.py matches TWO_D."""
    import re
    from pathlib import Path

    src = Path(A.__file__).with_name("cycle.py").read_text()
    uses = re.findall(r"A\.(f1|f2|i1|i2|b2)\((?:af, )?ai, A\.A_(\w+)\)", src)
    assert len({n for _, n in uses}) == len(A.F_REGIONS + A.I_REGIONS)  # every region is read
    for acc, name in uses:
        region = name.lower()
        assert (acc[1] == "2") == (region in A.TWO_D), f"{acc} on {region}"
        assert (acc[0] == "f") == (region in A.F_REGIONS), f"{acc} on {region}"
