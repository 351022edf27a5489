"""The Magic Formula against commonroad-vehicle-models' own implementation, and Dugoff's limits."""

import math

import numpy as np
import pytest

from mufric_ecu.sim.tire import (
    BMW_320I_TIRE,
    T_PDX1,
    T_PKX1,
    T_PKY1,
    TIRE_DUGOFF,
    TIRE_MF,
    dugoff_forces,
    mf_forces,
    tire_forces,
    tire_vector,
)


def _their_tire():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    t = parameters_vehicle2().tire
    # the shipped set zeroes their pure-slip shifts (sim/tire.py says why); their formula also adds S_vx
    # inside the sine where MF adds it outside: with both shifts 0 the equations are the same
    t.p_vx1 = 0.0
    t.p_hx1 = 0.0
    return t


@pytest.mark.parametrize("fz", [1500.0, 3000.0, 6000.0])
def test_mf_matches_commonroad_combined_slip(fz):
    import vehiclemodels.utils.tire_model as tm

    p = _their_tire()
    tp = tire_vector(BMW_320I_TIRE)
    worst = 0.0
    for kappa in np.linspace(-1.0, 0.6, 33):
        for alpha in np.radians(np.linspace(-15, 15, 31)):
            # theirs: slip s = -kappa (braking positive) and slip angle a = -alpha
            s, a = -kappa, -alpha
            f0x = tm.formula_longitudinal(s, 0.0, fz, p)
            f0y, muy = tm.formula_lateral(a, 0.0, fz, p)
            fx_ref = tm.formula_longitudinal_comb(s, a, f0x, p)
            fy_ref = tm.formula_lateral_comb(s, a, 0.0, muy, fz, f0y, p)
            fx, fy, _ = mf_forces(kappa, alpha, fz, 1.0, tp)
            worst = max(worst, abs(fx - fx_ref), abs(fy - fy_ref))
    assert worst < 1e-9 * fz


def test_mf_slope_matches_finite_difference_in_pure_slip():
    tp = tire_vector(BMW_320I_TIRE)
    for kappa in (-0.3, -0.05, 0.0, 0.02, 0.2):
        _, _, d = mf_forces(kappa, 0.0, 4000.0, 1.0, tp)
        h = 1e-6
        num = (mf_forces(kappa + h, 0.0, 4000.0, 1.0, tp)[0] - mf_forces(kappa - h, 0.0, 4000.0, 1.0, tp)[0]) / (2 * h)
        assert d == pytest.approx(num, rel=1e-3, abs=1.0)


@pytest.mark.parametrize("model", [TIRE_MF, TIRE_DUGOFF])
@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0])
def test_force_never_above_peak(model, mu):
    tp = tire_vector(BMW_320I_TIRE)
    fz = 4000.0
    for kappa in np.linspace(-1.0, 1.0, 41):
        for alpha in np.radians(np.linspace(-20, 20, 41)):
            fx, fy, _, mux, muy = tire_forces(model, kappa, alpha, fz, mu, tp)
            assert (fx / (mux * fz)) ** 2 + (fy / (muy * fz)) ** 2 <= 1.0 + 1e-9


def test_friction_scaling_keeps_low_slip_stiffness_and_scales_peak():
    tp = tire_vector(BMW_320I_TIRE)
    fz = 4000.0
    hi = tire_forces(TIRE_MF, 0.001, 0.0, fz, 1.0, tp)
    lo = tire_forces(TIRE_MF, 0.001, 0.0, fz, 0.3, tp)
    assert lo[0] == pytest.approx(hi[0], rel=0.02)  # slip stiffness unchanged
    peak_hi = max(tire_forces(TIRE_MF, k, 0.0, fz, 1.0, tp)[0] for k in np.linspace(0, 0.5, 200))
    peak_lo = max(tire_forces(TIRE_MF, k, 0.0, fz, 0.3, tp)[0] for k in np.linspace(0, 0.5, 200))
    assert peak_lo / peak_hi == pytest.approx(0.3, rel=0.01)
    assert peak_hi / fz == pytest.approx(1.0, rel=0.01)  # mu_road is the peak longitudinal coefficient
    assert hi[3] == pytest.approx(1.0) and lo[3] == pytest.approx(0.3)
    assert hi[4] == pytest.approx(BMW_320I_TIRE["p_dy1"] / BMW_320I_TIRE["p_dx1"])


def test_dugoff_linear_range_and_saturation():
    tp = tire_vector(BMW_320I_TIRE)
    fz, mu = 4000.0, 0.8
    fx, fy = dugoff_forces(0.001, 0.0, fz, mu, tp[T_PKX1], abs(tp[T_PKY1]))
    assert fx == pytest.approx(tp[T_PKX1] * fz * 0.001 / 1.001, rel=1e-9) and fy == 0.0
    fx, fy = dugoff_forces(-0.999, 0.0, fz, mu, tp[T_PKX1], abs(tp[T_PKY1]))
    assert fx == pytest.approx(-mu * fz, rel=0.01)  # locked wheel slides at mu F_z
    fx, fy = dugoff_forces(0.0, math.radians(30), fz, mu, tp[T_PKX1], abs(tp[T_PKY1]))
    assert fy == pytest.approx(mu * fz, rel=0.02) and fy > 0  # positive alpha: leftward force, -> mu F_z
    assert dugoff_forces(0.1, 0.1, 0.0, mu, 20.0, 20.0) == (0.0, 0.0)
    assert tp[T_PDX1] > 0
