"""The tire identification (kernels/tireid.py, estimation/step.py stage_tire_id): the kernels against the textbook
Kalman step (reference/kernels.py), the step against the reference estimator while it learns, what it learns
against the plant's tire, and a tire change (rear slip stiffness x 1.4) between two drives."""

import math

import numpy as np
import pytest

from mufric_ecu.config.inputs import N_INPUTS
from mufric_ecu.constants import F_TIRE_CHANGED, FAULT_TIRE_CHANGED
from mufric_ecu.estimation import layout as L
from mufric_ecu.kernels.tireid import tireid_cap, tireid_changed, tireid_update
from mufric_ecu.reference import kernels as K
from mufric_ecu.sim.params import P_TIRE_REAR
from mufric_ecu.sim.tire import TIRE_COEFFS

from .conftest import lockstep

RNG = np.random.default_rng(3)


def _spd(rng, n=4):
    a = rng.normal(size=(n, n)) * 0.2
    return a @ a.T + np.diag([0.01, 0.02, 0.001, 0.001][:n])


@pytest.mark.parametrize("lam, q", [(1.0, 0.0), (1.0, 1e-6), (0.995, 0.0)])
def test_update_matches_the_textbook_kalman_step(lam, q):
    w = np.empty(4)
    for _ in range(200):
        th = RNG.normal(size=4)
        P = _spd(RNG)
        phi = RNG.normal(size=4) * RNG.choice([1e-3, 0.1, 1.0])
        y = float(RNG.normal())
        th_r, P_r, z_r = K.tireid_step(th.copy(), P.copy(), phi, y, 1e-4, lam, q, 2)
        th_k, P_k = th.copy(), P.ravel().copy()
        z = tireid_update(th_k, P_k, phi, y, 1e-4, lam, q, 2, w)
        assert np.allclose(th_k, th_r, rtol=1e-9, atol=1e-12)
        assert np.allclose(P_k.reshape(4, 4), P_r, rtol=1e-9, atol=1e-12)
        assert math.isclose(z, z_r, rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_sample_changes_nothing(bad):
    th, P = np.array([1.0, 1.2, 0.01, -0.02]), _spd(RNG).ravel()
    w = np.empty(4)
    for f, y in (([bad, 0.1, 1.0, 0.5], 0.2), ([0.1, bad, 1.0, 0.5], 0.2), ([0.1, 0.1, 1.0, bad], 0.2),
                 ([0.1, 0.1, 1.0, 0.5], bad)):
        t2, P2 = th.copy(), P.copy()
        assert math.isnan(tireid_update(t2, P2, np.array(f), y, 1e-4, 1.0, 1e-6, 2, w))
        assert np.array_equal(t2, th) and np.array_equal(P2, P)


def test_zero_excitation_teaches_only_the_offset():
    """No slip on either axle (cruise at one speed): the samples carry the offset and drag terms, the stiffness stays
    where it was and its variance only grows by the random walk."""
    v0 = 0.1
    th = np.array([1.0, 1.3, 0.0, 0.0])
    P = np.diag([v0, 0.004, L.TID_V_OFFSET, L.TID_V_OFFSET]).ravel()
    w = np.empty(4)
    for _ in range(500):
        tireid_update(th, P, np.array([0.0, 0.0, 1.0, 1.0]), -0.02, 1e-4, 1.0, 1e-7, 2, w)
    assert th[0] == 1.0 and th[1] == 1.3
    assert math.isclose(th[2] + th[3], -0.02, rel_tol=0.01)
    assert math.isclose(P[0], v0 + 500 * 1e-7, rel_tol=1e-9) and math.isclose(P[5], 0.004 + 500 * 1e-7, rel_tol=1e-9)


def test_cap_and_change_match_the_reference():
    for _ in range(200):
        P = _spd(RNG) * RNG.choice([0.1, 10.0])
        Pk = P.ravel().copy()
        tireid_cap(Pk, 4, 0.05, 2, 1e-3)
        Pr = K.tireid_cap(P, 0.05, 2, 1e-3)
        assert np.allclose(Pk.reshape(4, 4), Pr, rtol=1e-12)
        assert np.all(np.linalg.eigvalsh(Pr) >= -1e-12) and Pr[0, 0] <= 0.05 * (1 + 1e-12)
        assert Pr[3, 3] <= 1e-3 * (1 + 1e-12)
        th, ths = RNG.uniform(0.5, 2.0, 4), RNG.uniform(0.5, 2.0, 4)
        Ps = _spd(RNG) * RNG.choice([0.01, 1.0])
        for a in range(2):
            assert tireid_changed(th, P.ravel(), 4, ths, Ps.ravel(), a, 0.1, 4.0, 0.2) == \
                K.tireid_changed(th, P, ths, Ps, a, 0.1, 4.0, 0.2)


class _RearStiffness:
    """A plant draw (sim/randomize.py PlantDraw.apply) that scales the rear tires' slip stiffness p_kx1."""

    def __init__(self, factor):
        self.factor = factor

    def apply(self, p):
        q = p.copy()
        q[P_TIRE_REAR + TIRE_COEFFS.index("p_kx1")] *= self.factor
        return q


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    """The tire_learning scenario on the shipped car declared rear-driven with the identification on, on its own
    rear tires and on tires whose slip stiffness is 1.4 x theirs."""
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.resources import resolve
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.scenario import load_scenarios

    text = resolve("vehicles", "bmw_320i").read_text()
    anchor = "  model_file: song_mlp_bmw_320i.json\n"
    assert anchor in text and "driven_axle" not in text and "drivetrain: rwd" in text
    path = tmp_path_factory.mktemp("tid") / "car.yaml"
    path.write_text(text.replace(anchor, anchor + "  driven_axle: rear\n  tire_id: 1\n"))
    v = load_vehicle(path)
    (sc,) = load_scenarios("tire_learning")
    return v, {f: simulate(sc, v, draw=_RearStiffness(f)) for f in (1.0, 1.4)}


def _drive(v, res, learned=None, overrides=None, n=None):
    """The estimator over one drive (1 kHz rows); per cycle the axles' stiffness in use and the fault bits."""
    from mufric_ecu.estimation.estimator import Estimator

    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=overrides)
    a, b = L.TID_LEARNED
    if learned is not None:
        est.state.tire_id[a:b] = learned
    n = n or len(res.inputs)
    th = np.empty((n, 2))
    faults = np.zeros(n, np.int64)
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        faults[k] = est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
        th[k] = est.state.tire_id[L.TID_TH:L.TID_TH + 2]
    return est, th, faults


def test_the_step_matches_the_reference_while_it_learns(drives):
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, runs = drives
    res = runs[1.0]
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    ref = ReferenceEstimator(est.params)
    lockstep(est, ref, res.inputs, 9000)  # cruise, then the first acceleration (60 -> 100 km/h from 3 s)
    tid = est.state.tire_id
    assert tid[L.TID_UPDATES] > 100, "the identification hardly ran: this test would not see it broken"
    assert abs(tid[L.TID_TH + 1] - 1.0) > 0.02
    n = L.N_TID_PAR
    assert np.allclose(tid[L.TID_TH:L.TID_TH + n], ref.tid["th"], rtol=1e-9, atol=1e-12)
    assert np.allclose(tid[L.TID_P:L.TID_P + n * n], ref.tid["P"].ravel(), rtol=1e-9, atol=1e-15)


def test_what_it_learns_follows_the_plants_tire(drives):
    """Each drive from the prior: the rear stiffness learned on the 1.4 x tires is 1.4 x the other's (the plant's
    ratio), each converged; the rolling front axle is not identifiable from traction and keeps its prior."""
    v, runs = drives
    learned = {}
    for f, res in runs.items():
        est, th, faults = _drive(v, res)
        tid = est.state.tire_id
        assert not np.any(faults & F_TIRE_CHANGED), f"a change reported on a drive from the prior ({f})"
        assert math.sqrt(tid[L.TID_P + L.N_TID_PAR + 1]) < 0.02, tid[L.TID_P + L.N_TID_PAR + 1]
        assert th[-1, 0] == 1.0 and tid[L.TID_P] == pytest.approx(est.params.p[L.P_TID_V0])
        learned[f] = th[-1, 1]
    ratio = learned[1.4] / learned[1.0]
    assert 1.3 < ratio < 1.5, learned
    # against the plant's own initial slope (sim/tire.py p_kx1 per unit load): the secant over the gated range is
    # lower than the slope at zero slip, by the curve's shape (0.96 against 1.115; 0.94 before the drag term)
    true = 22.303 / 20.0  # the plant's p_kx1 over the estimator's nominal c_kappa
    assert 0.8 * true < learned[1.0] < 1.0 * true, learned


def test_a_tire_change_sets_its_fault_and_is_relearned(drives):
    from mufric_ecu.runtime.cycle import health_faults

    v, runs = drives
    est_a, th_a, _ = _drive(v, runs[1.0])
    a, b = L.TID_LEARNED
    old = est_a.state.tire_id[a:b].copy()
    _, th_fresh, _ = _drive(v, runs[1.4])  # what the new tires read learned from the prior
    _, th, faults = _drive(v, runs[1.4], learned=old)
    hit = np.flatnonzero(faults & F_TIRE_CHANGED)
    assert hit.size, "the 1.4 x tires were not noticed"
    t_det = hit[0] / 1000.0
    # the first acceleration starts at 3 s of the drive: detected within 6 s of driving that excites the tires
    assert t_det < 9.0, t_det
    assert health_faults(int(faults[hit[0]])) & FAULT_TIRE_CHANGED
    # re-learned: at detection within 10 % of what the new tires read from scratch, and at the end within 3 %
    assert abs(th[hit[0], 1] / th_fresh[-1, 1] - 1.0) < 0.10, (th[hit[0], 1], th_fresh[-1, 1])
    assert abs(th[-1, 1] / th_fresh[-1, 1] - 1.0) < 0.03
    # before, the old tires' value was in use (the long memory moves only slowly toward the new tires)
    assert abs(th[hit[0] - 1, 1] / old[1] - 1.0) < 0.06 and abs(th[hit[0], 1] / old[1] - 1.0) > 0.25
    # reported for TID_REPORT_S (10 s) without a gap, then cleared
    assert hit[-1] - hit[0] == hit.size - 1 and 9990 <= hit.size <= 10010, (hit[0], hit[-1], hit.size)
    assert not faults[-1] & F_TIRE_CHANGED
    # the same tires again: no change; switched off: neither learned nor noticed
    _, _, f_same = _drive(v, runs[1.0], learned=old)
    assert not np.any(f_same & F_TIRE_CHANGED)
    est_off, th_off, f_off = _drive(v, runs[1.4], learned=old, overrides={"tire_id": 0.0})
    assert not np.any(f_off & F_TIRE_CHANGED) and np.all(th_off[:, 1] == old[1])
    assert est_off.state.tire_id[L.TID_UPDATES] == 0


def test_the_reference_agrees_through_a_tire_change(drives):
    """The change branch (the long memory restarted from the short one, the fault bit) in the step and the
    reference, from the learned state of the first drive into the 1.4 x tires."""
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, runs = drives
    est_a, _, _ = _drive(v, runs[1.0])
    a, b = L.TID_LEARNED
    n = L.N_TID_PAR
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    est.state.tire_id[a:b] = est_a.state.tire_id[a:b]
    ref = ReferenceEstimator(est.params)
    ref.tid["th"] = est.state.tire_id[L.TID_TH:L.TID_TH + n].copy()
    ref.tid["P"] = est.state.tire_id[L.TID_P:L.TID_P + n * n].reshape(n, n).copy()
    changed = []
    lockstep(est, ref, runs[1.4].inputs, 9000, lambda k, f: changed.append(bool(f & F_TIRE_CHANGED)))
    assert sum(changed) > 500, "no change within the compared span: this test would not see the branch broken"
    assert np.allclose(est.state.tire_id[L.TID_TH:L.TID_TH + n], ref.tid["th"], rtol=1e-9, atol=1e-12)
