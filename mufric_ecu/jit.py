"""The one place where numba JIT flags are set.

``cache=True`` keeps start-up short (numba's cache is keyed by CPU model; set
``NUMBA_CACHE_DIR`` to relocate it). ``error_model="numpy"`` makes a division by
zero return inf/nan instead of raising: kernels guard their divisions anyway, but
nothing in the hot loop may raise. ``fastmath`` stays off so that kernels match
their NumPy references bit for bit where the algebra is the same.
"""

import numba

JIT_OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath=False, boundscheck=False)


def njit(fn=None, **overrides):
    """``numba.njit`` with the project's flags; usable bare or with overrides."""
    options = {**JIT_OPTIONS, **overrides}
    if fn is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(fn)
