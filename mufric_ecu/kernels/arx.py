"""Second-order ARX suspension filter per corner (6-DoF paper (12), identified by (20))."""

import math

from ..jit import njit

# state columns: u(k-1), u(k-2), y(k-1), y(k-2)
ARX_U1, ARX_U2, ARX_Y1, ARX_Y2 = 0, 1, 2, 3


@njit
def arx_step(coef, z, u, out):
    """y(k) = -a1 y(k-1) - a2 y(k-2) + b0 u(k) + b1 u(k-1) + b2 u(k-2), one row per corner.

    coef (n, 5): a1, a2, b0, b1, b2; z (n, 4): see ARX_*. A non-finite input holds the
    last output and leaves the state untouched.
    """
    for i in range(u.shape[0]):
        ui = u[i]
        if not math.isfinite(ui):
            out[i] = z[i, ARX_Y1]
            continue
        y = (-coef[i, 0] * z[i, ARX_Y1] - coef[i, 1] * z[i, ARX_Y2] + coef[i, 2] * ui
             + coef[i, 3] * z[i, ARX_U1] + coef[i, 4] * z[i, ARX_U2])
        z[i, ARX_U2] = z[i, ARX_U1]
        z[i, ARX_U1] = ui
        z[i, ARX_Y2] = z[i, ARX_Y1]
        z[i, ARX_Y1] = y
        out[i] = y
