"""The in-tire sensor model: its tread forces against the textbook brush model (stiff carcass limit),
saturation, and the sampled revolution."""

import dataclasses
import math

import numpy as np
import pytest

from mufric_ecu.kernels.brush import brush_lateral
from mufric_ecu.sim.tiresensor import TireSensorModel, patch_half_length, revolution, tread_forces


@pytest.mark.parametrize("mu,alpha_deg", [(1.0, 0.5), (1.0, 2.0), (0.3, 1.0), (0.3, 3.0)])
def test_stiff_carcass_tends_to_the_rigid_brush_model(mu, alpha_deg):
    m = dataclasses.replace(TireSensorModel(), tension_n=1e9, foundation_npm2=1e12)
    x, q, v, fy, mz = tread_forces(m, 4000.0, math.tan(math.radians(alpha_deg)), mu, n=400)
    a = patch_half_length(m, 4000.0)
    fy_b, mz_b = brush_lateral(mu, 4000.0, m.c_py * a * a, a, math.tan(math.radians(alpha_deg)))
    assert fy == pytest.approx(fy_b, rel=0.01)
    assert mz == pytest.approx(mz_b, rel=0.03, abs=0.2)


def test_flexible_carcass_softens_and_saturates_at_mu_fz():
    m = TireSensorModel()
    a = patch_half_length(m, 4000.0)
    fy, _ = tread_forces(m, 4000.0, math.tan(math.radians(1.0)), 1.0)[3:]
    assert fy < brush_lateral(1.0, 4000.0, m.c_py * a * a, a, math.tan(math.radians(1.0)))[0]
    assert tread_forces(m, 4000.0, math.tan(math.radians(6.0)), 0.2)[3] == pytest.approx(0.2 * 4000.0, rel=1e-3)


def test_revolution_sampling_and_shape():
    m = TireSensorModel()
    a_r, a_y, info = revolution(m, 4000.0, math.radians(1.0), 1.0, 20.0, np.random.default_rng(0))
    n = len(a_r)
    assert n == round(2 * math.pi * m.r0_m / 20.0 * m.fs_hz)
    assert info["n_patch"] == pytest.approx(2 * info["a_m"] / 20.0 * m.fs_hz, abs=2)
    # outside the patch the centripetal acceleration -r omega^2, inside near zero
    assert np.median(a_r[: n // 4]) == pytest.approx(-m.r0_m * (20.0 / m.r0_m) ** 2, rel=0.01)
    assert abs(a_r[n // 2]) < 0.2 * m.r0_m * (20.0 / m.r0_m) ** 2
