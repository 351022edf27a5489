"""In-tire accelerometer kernel (Hong et al.) on revolutions from the flexible-carcass sensor model
(sim/tiresensor.py, whose parameters differ from the kernel's nominal ones): patch detection, forces,
the brush solve, NOT_OBSERVABLE on the toe angle alone, and bad input."""

import dataclasses
import math

import numpy as np
import pytest

from mufric_ecu.kernels.intire import (
    IO_A,
    IO_FY,
    IO_MU,
    IO_N_PATCH,
    IO_STATUS,
    IT_BAD_INPUT,
    IT_BAD_PATCH,
    IT_NOT_OBSERVABLE,
    IT_OK,
    MODE_PAPER,
    MODE_PROFILE,
    N_MOM,
    trail_ratio_invert,
)
from mufric_ecu.offline.intire_eval import (  # nominal, not the model's
    C_BEND,
    ETA,
    N_FIT,
    R0,
    U_MIN,
    X_MIN,
    IntireKernel,
)
from mufric_ecu.sim.tiresensor import TireSensorModel, revolution

MODEL = TireSensorModel()


class Kernel(IntireKernel):
    """The kernel with its buffers; the mode is chosen per call, the output copied."""

    def __init__(self):
        super().__init__(MODE_PROFILE, MODEL.fs_hz)

    def __call__(self, a_r, a_y, fz, mode):
        st, out = self.process(a_r, a_y, fz, mode)
        return st, out.copy()


def run(mu, alpha_deg, v=17.0, fz=4000.0, mode=MODE_PROFILE, revs=15, seed=0):
    rng = np.random.default_rng(seed)
    k = Kernel()
    outs = []
    for i in range(revs):
        a_r, a_y, info = revolution(MODEL, fz, math.radians(alpha_deg), mu, v, rng)
        st, out = k(a_r, a_y, fz, mode)
        assert st == int(out[IO_STATUS])
        assert (st == IT_OK) == math.isfinite(out[IO_MU])  # a friction only with status OK
        if i >= N_FIT:
            outs.append(out)
    return np.array(outs), info


def test_trail_ratio_inversion_gives_the_paper_modes_factor():
    # paper mode: mu = |F_y| / F_z k(eta), k = 1 / (3 x (1 - x + x^2 / 3)); the issue quotes 2.9 and 1.24
    for eta, k_expected in ((0.25, 2.9), (0.1, 1.24)):
        x = trail_ratio_invert(eta)
        assert (1 - x) ** 3 / (3 * (1 - x + x * x / 3)) == pytest.approx(eta, abs=1e-9)
        assert 1.0 / (3 * x * (1 - x + x * x / 3)) == pytest.approx(k_expected, rel=0.02)
    assert trail_ratio_invert(0.34) == 0.0 and trail_ratio_invert(-0.1) == 1.0


@pytest.mark.parametrize("v", [9.0, 26.7, 36.1])
def test_patch_found_from_the_radial_jerk(v):
    r, info = run(1.0, 1.0, v=v)
    assert np.all(r[:, IO_STATUS] != IT_BAD_PATCH)
    assert np.median(r[:, IO_N_PATCH]) == pytest.approx(info["n_patch"], abs=2)
    assert np.median(r[:, IO_A]) == pytest.approx(info["a_m"], rel=0.05)


@pytest.mark.parametrize("mu,alpha_deg", [(1.0, 1.0), (1.0, 4.0), (0.1, 0.5), (0.1, 2.0)])
def test_profile_mode_lateral_force_despite_shift_compression_and_noise(mu, alpha_deg):
    global MODEL
    r, info = run(mu, alpha_deg)
    ideal = MODEL
    try:  # the same tire with an ideal sensor: no random shift, no compressive component, no noise
        MODEL = dataclasses.replace(MODEL, comp_defl_m=0.0, shift_std_mps2=0.0, noise_std_mps2=0.0)
        r0, _ = run(mu, alpha_deg)
    finally:
        MODEL = ideal
    assert np.mean(r[:, IO_FY]) == pytest.approx(np.mean(r0[:, IO_FY]), rel=0.03)  # the disturbances cancel
    # against the model's own force: the kernel's nominal bending stiffness is not the carcass's (+6..11 %)
    assert np.mean(r[:, IO_FY]) == pytest.approx(info["fy_n"], rel=0.15)


@pytest.mark.parametrize("alpha_deg", [1.0, 2.0, 4.0])
def test_profile_mode_reads_ice_when_the_tire_slides(alpha_deg):
    r, _ = run(0.1, alpha_deg)
    ok = r[:, IO_STATUS] == IT_OK
    assert ok.all() and np.mean(r[ok, IO_MU]) == pytest.approx(0.1, abs=0.02)


@pytest.mark.parametrize("mode", [MODE_PAPER, MODE_PROFILE])
@pytest.mark.parametrize("mu", [1.0, 0.1])
def test_toe_angle_alone_is_not_observable(mode, mu):
    r, _ = run(mu, 0.15, v=13.3, mode=mode)  # Hong Sec. 3.3: straight at 48 km/h on the 0.15 deg toe
    assert np.all(r[:, IO_STATUS] == IT_NOT_OBSERVABLE) and np.all(np.isnan(r[:, IO_MU]))


def test_bad_input_never_gives_a_friction():
    k = Kernel()
    a_r, a_y, _ = revolution(MODEL, 4000.0, math.radians(2.0), 1.0, 17.0, np.random.default_rng(1))
    bad = a_y.copy()
    bad[100] = np.nan
    assert k(a_r, bad, 4000.0, MODE_PROFILE)[0] == IT_BAD_INPUT
    assert k(np.full_like(a_r, -800.0), a_y, 4000.0, MODE_PROFILE)[0] == IT_BAD_PATCH  # no patch in the signal
    assert k(a_r[:10], a_y[:10], 4000.0, MODE_PROFILE)[0] == IT_BAD_INPUT
    assert k(a_r, a_y, 0.0, MODE_PROFILE)[0] == IT_BAD_INPUT  # no normal load
    for st, out in (k(a_r, bad, 4000.0, MODE_PAPER), k(np.zeros_like(a_r), a_y, 4000.0, MODE_PAPER)):
        assert st != IT_OK and math.isnan(out[IO_MU])


@pytest.mark.parametrize("mode", [MODE_PAPER, MODE_PROFILE])
def test_kernel_matches_the_numpy_reference_with_bad_revolutions_interleaved(mode):
    from mufric_ecu.reference.intire import IntireReference

    rng = np.random.default_rng(7)
    k = Kernel()
    ref = IntireReference(N_FIT)
    for i in range(40):
        mu, alpha, v, fz = rng.choice([0.1, 0.4, 1.0]), rng.uniform(-4, 4), rng.uniform(8, 36), rng.uniform(2500, 6000)
        a_r, a_y, _ = revolution(MODEL, fz, math.radians(alpha), mu, v, rng)
        if i % 9 == 4:
            a_y[rng.integers(len(a_y))] = np.inf  # discarded, not guessed
        if i % 11 == 6:
            a_r = np.full_like(a_r, -500.0) + rng.normal(0, 4, len(a_r))  # no patch to be found
        st, out = k(a_r, a_y, fz, mode)
        st_r, out_r = ref.step(a_r, a_y, MODEL.fs_hz, fz, R0, C_BEND, ETA, mode, U_MIN, X_MIN)
        assert st == st_r
        np.testing.assert_allclose(out, out_r, rtol=1e-9, atol=1e-12, equal_nan=True)


def test_buffers_of_the_wrong_shape_are_refused_not_overrun():
    k = Kernel()
    a_r, a_y, _ = revolution(MODEL, 4000.0, math.radians(2.0), 1.0, 17.0, np.random.default_rng(2))
    k.bufs = (k.bufs[0], k.bufs[1], np.zeros((N_FIT, N_MOM - 1)))  # one column short
    assert k(a_r, a_y, 4000.0, MODE_PROFILE)[0] == IT_BAD_INPUT
    k = Kernel()
    k.ring[1] = N_FIT  # a corrupt ring index
    assert k(a_r, a_y, 4000.0, MODE_PROFILE)[0] == IT_BAD_INPUT


def assemble_all(blks, cap=8192):
    from mufric_ecu.kernels.intire import AS_OUT_LEN, AS_READY, N_AS, intire_assemble

    st = np.zeros(N_AS)
    cur_r, cur_y, rev_r, rev_y = (np.zeros(cap) for _ in range(4))
    got = []
    for seq, start, br, by in blks:
        s = intire_assemble(seq, start, True, br, by, len(br), st, cur_r, cur_y, rev_r, rev_y)
        if s == AS_READY:
            n = int(st[AS_OUT_LEN])
            got.append((rev_r[:n].copy(), rev_y[:n].copy()))
        elif s != 0:
            got.append(None)
    return got


def test_blocks_reassemble_into_revolutions_and_gaps_discard_them():
    from mufric_ecu.sim.tiresensor import blocks

    rng = np.random.default_rng(4)
    revs = [revolution(MODEL, 4000.0, math.radians(1.0), 1.0, 20.0, rng)[:2] for _ in range(5)]
    blks = blocks(revs, seq0=65530)  # the sequence number wraps inside the run
    got = assemble_all(blks)
    assert len(got) == 4  # the last revolution closes only with the next start
    for (gr, gy), (a_r, a_y) in zip(got, revs, strict=False):
        n = len(a_r) // 14 * 14
        assert np.array_equal(gr, a_r[:n]) and np.array_equal(gy, a_y[:n])
    # a lost block in revolution 1 and two blocks swapped in revolution 3: both discarded, the rest kept
    per = len(revs[0][0]) // 14
    lost = [b for i, b in enumerate(blks) if i != per + 5]
    i3 = 3 * per + 2
    lost[i3 - 1], lost[i3] = lost[i3], lost[i3 - 1]
    got = assemble_all(lost)
    assert [g is None for g in got] == [False, True, False, True]
    # the kernel accepts the reassembled revolution
    k = Kernel()
    st, _ = k(got[0][0], got[0][1], 4000.0, MODE_PROFILE)
    assert st in (IT_OK, IT_NOT_OBSERVABLE)
