"""The views without per-call cost (jit.py) against NumPy's own: same elements, same memory, and no reference
left behind or taken away."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from numba import njit
from numba.core.runtime import rtsys

from mufric_ecu.jit import borrowed, flat, view2d


@njit
def _view2d(a, off, r, c):
    return view2d(a, off, r, c)


@njit
def _flat(a):
    return flat(a)


@njit
def _write_through_borrowed(a, n):
    """Many views of a borrowed buffer, each written through; returns a sum read through them."""
    b = borrowed(a)
    s = 0.0
    for k in range(n):
        v = b[3:9]
        v[k % 6] += 1.0
        t = view2d(b, 12, 4, 3)
        t[k % 4, 1] += 0.5
        s += v.sum() + t[0, 0]
    return s


def test_view2d_is_the_reshaped_slice_in_place():
    for dtype in (np.float64, np.int64, np.uint8):
        a = np.arange(40).astype(dtype)
        v = _view2d(a, 7, 4, 5)
        np.testing.assert_array_equal(v, a[7:27].reshape(4, 5))
        assert v.flags.c_contiguous and v.shape == (4, 5)
        v[2, 3] = 9
        assert a[7 + 2 * 5 + 3] == 9  # the same memory, not a copy
        assert np.shares_memory(v, a)


def test_flat_is_the_raveled_array_in_place():
    a = np.arange(24, dtype=np.int64).reshape(2, 3, 4)
    f = _flat(a)
    np.testing.assert_array_equal(f, a.ravel())
    f[13] = -1
    assert a[1, 0, 1] == -1
    b = np.zeros((5, 72), np.uint8)
    assert _flat(b).shape == (360,)


def _borrowed_run() -> dict:
    """Runs in a process with numba's allocation statistics on (NUMBA_NRT_STATS=1, read at numba's import)."""
    _write_through_borrowed(np.zeros(40), 1)  # compiled (numba's runtime starts with the first compilation)
    a = np.zeros(40)
    refs = sys.getrefcount(a)
    before = rtsys.get_allocation_stats()
    n = 10_000
    s = _write_through_borrowed(a, n)
    after = rtsys.get_allocation_stats()
    return {"views": float(a[3:9].sum()), "view2d": float(a[12:24].reshape(4, 3)[:, 1].sum()), "sum": s,
            "nrt": [after.alloc - before.alloc, after.free - before.free, after.mi_alloc - before.mi_alloc,
                    after.mi_free - before.mi_free],
            "refs": [refs, sys.getrefcount(a)], "n": n, "kept": _view_keeps_its_buffer()}


def _view_keeps_its_buffer() -> list:
    """A view2d returned to Python holds its buffer: the buffer's meminfo is freed when the view goes, not
    before (a missing reference would free it at the return and leave the view dangling)."""
    _view2d(np.zeros(40), 0, 2, 2)
    b = np.arange(40.0)
    s0 = rtsys.get_allocation_stats().mi_free
    v = _view2d(b, 7, 4, 5)
    del b
    s1 = rtsys.get_allocation_stats().mi_free
    ok = bool(np.array_equal(v, np.arange(7.0, 27.0).reshape(4, 5)))
    del v
    s2 = rtsys.get_allocation_stats().mi_free
    return [s1 - s0, s2 - s1, ok]


def test_borrowed_views_write_through_and_leave_the_counts_alone():
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    r = subprocess.run([sys.executable, __file__], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr  # a view that took or dropped a reference would crash it at exit
    d = json.loads(r.stdout.strip().splitlines()[-1])
    n = d["n"]
    assert d["views"] == n and d["view2d"] == 0.5 * n  # every write went to the caller's array
    assert d["sum"] > 0
    # exactly the argument's boxing at the Python boundary, made and freed: none by the 20 000 views
    assert d["nrt"] == [1, 1, 1, 1]
    assert d["kept"] == [0, 1, True]
    assert d["refs"][0] == d["refs"][1]  # the caller's reference count unchanged


def test_the_allocation_counter_counts():
    """The positive control of the count above: a slice copied inside njit code allocates."""
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    code = ("import numpy as np; from numba import njit; from numba.core.runtime import rtsys\n"
            "f = njit(lambda a: a[3:9].copy().sum())\na = np.zeros(40); f(a)\n"
            "b = rtsys.get_allocation_stats(); f(a); e = rtsys.get_allocation_stats(); print(e.alloc - b.alloc)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.strip()) >= 1


def _is_borrow(node) -> bool:
    return isinstance(node, ast.Call) and getattr(node.func, "id", None) == "borrowed"


def _borrowed_uses(tree):
    """(function, argument names of its borrowed() calls, names bound to their results, its return values)."""
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef):
            continue
        args, bound = [], set()
        for node in ast.walk(fn):
            if _is_borrow(node):
                args.append(node.args[0].id if node.args and isinstance(node.args[0], ast.Name) else None)
            if isinstance(node, ast.Assign) and any(_is_borrow(c) for c in ast.walk(node.value)):
                for t in node.targets:
                    bound |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
        if args:
            returns = [r.value for r in ast.walk(fn) if isinstance(r, ast.Return) and r.value is not None]
            yield fn, args, bound, returns


def test_borrowed_only_on_parameters_and_never_returned():
    root = Path(__file__).resolve().parents[1] / "mufric_ecu"
    seen = []
    for path in sorted(root.rglob("*.py")):
        if path.name == "jit.py":
            continue
        for fn, args, bound, returns in _borrowed_uses(ast.parse(path.read_text())):
            params = {a.arg for a in fn.args.args}
            where = f"{path.relative_to(root)}:{fn.name}"
            seen.append(where)
            assert all(a in params for a in args), f"{where}: borrowed() of a non-parameter {args}"
            for r in returns:
                top = r.elts if isinstance(r, ast.Tuple) else [r]
                names = {e.id for e in top if isinstance(e, ast.Name)}
                assert not names & bound, f"{where}: returns a borrowed array {names & bound}"
    assert len(seen) >= 3, seen  # the step, the cycle and the offline block use it


def test_the_use_check_sees_a_returned_borrow():
    bad = ast.parse("def f(a, b):\n    a = borrowed(a)\n    return a\n"
                    "def g(a):\n    x = np.zeros(3)\n    y = borrowed(x)\n    return 0\n")
    uses = {fn.name: (args, bound, returns) for fn, args, bound, returns in _borrowed_uses(bad)}
    assert uses["f"][1] == {"a"} and isinstance(uses["f"][2][0], ast.Name)  # returned: the check would fail
    assert uses["g"][0] == ["x"]  # not a parameter of g: the check would fail


if __name__ == "__main__":
    print(json.dumps(_borrowed_run()))
