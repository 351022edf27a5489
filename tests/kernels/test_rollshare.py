"""roll_share in the step (kernels/corner.py; the kernel itself: test_corner.py): a rear-driven car pulling away
without wheel torques, calibration seed 1 of the randomised suite."""

import numpy as np
import pytest

from mufric_ecu.config.inputs import IN_TQ_FL, N_INPUTS
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.estimation import layout as Lay
from mufric_ecu.sim.plant import TR_FX, TR_FZ, TR_VX
from mufric_ecu.sim.randomize import suite_run
from mufric_ecu.sim.tire import BMW_320I_TIRE

from .conftest import lockstep


def _car(folder, drivetrain, driven_axle):
    """bmw_320i with another drivetrain in the plant and the estimator's driven_axle declared."""
    from mufric_ecu.resources import resolve

    text = resolve("vehicles", "bmw_320i").read_text()
    anchor = "  model_file: song_mlp_bmw_320i.json\n"
    assert "drivetrain: rwd" in text and anchor in text and "driven_axle" not in text
    text = text.replace("drivetrain: rwd", f"drivetrain: {drivetrain}")
    text = text.replace(anchor, anchor + f"  driven_axle: {driven_axle}\n")
    path = folder / f"car_{drivetrain}_{driven_axle}.yaml"
    path.write_text(text)
    return load_vehicle(path)


@pytest.fixture(scope="module")
def pull_away(tmp_path_factory):
    from mufric_ecu.sim.run import simulate

    v = _car(tmp_path_factory.mktemp("rs"), "rwd", "rear")
    run = suite_run(1, v, BMW_320I_TIRE)
    assert run.kind == "traction" and run.torques == "none"
    res = simulate(run.scenario, v, draw=run.draw)
    res.inputs[:, IN_TQ_FL:IN_TQ_FL + 4] = np.nan  # the run's profile carries no wheel torques
    return v, res


def _ux(v, res, overrides=None, n=5000):
    """Per cycle: the wheels' utilisation in use (O_UX) and whether roll_share moved force (S_RSU > 0)."""
    from mufric_ecu.estimation.estimator import Estimator

    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64), overrides=overrides)
    ux = np.full((n, 4), np.nan)
    moved = np.zeros(n, bool)
    tqu = Lay.SF_SCRATCH + Lay.S_RSU
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
        ux[k] = est.out[:4, Lay.O_UX]
        moved[k] = est.state.f[tqu + 2] > 0.0
    return ux, moved


def test_the_rears_carry_the_drive_force_and_switched_off_they_read_half(pull_away):
    v, res = pull_away
    on, moved = _ux(v, res)
    off, _ = _ux(v, res, {"roll_share": 0.0})
    T = res.truth[1:5001]
    true_ux = T[:, TR_FX + 2:TR_FX + 4] / T[:, TR_FZ + 2:TR_FZ + 4]
    # where the rears drive hard and the estimator has had its 0.2 s RLS window of it
    drive = np.convolve(true_ux[:, 0] > 0.2, np.ones(300), "same") >= 300
    drive &= T[:, TR_VX] > 3.0
    # until the spinning rears (kappa up to 8) turn the car: sideways the fronts' slips are no rolling evidence
    drive[3200:] = False
    assert drive.sum() > 500, f"only {drive.sum()} samples of hard driving: this test would not see the share"
    assert moved[drive].mean() > 0.7, moved[drive].mean()
    err_on = np.median(np.abs(on[drive, 2:] - true_ux[drive]))
    err_off = np.median(np.abs(off[drive, 2:] - true_ux[drive]))
    assert err_on < 0.08, f"with roll_share the rears read {err_on:.3f} off their utilisation (off: {err_off:.3f})"
    assert err_off > 2 * err_on + 0.05, f"switched off the rears should read their load share ({err_off:.3f})"
    # the fronts roll: with the share they carry no drive force
    assert np.median(np.abs(on[drive, :2])) < 0.03 < np.median(np.abs(off[drive, :2]))


def test_the_step_matches_the_reference_while_it_shares(pull_away):
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator

    v, res = pull_away
    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    ref = ReferenceEstimator(est.params)
    tqu = Lay.SF_SCRATCH + Lay.S_RSU
    moved = []
    lockstep(est, ref, res.inputs, 3000, lambda k, f: moved.append(est.state.f[tqu + 2] > 0.0))
    shared = sum(moved)
    assert shared > 500, f"roll_share moved force on {shared} cycles only: this test would not see it broken"


def _false_highs(v, res, n=5000):
    """VALID/DEGRADED cycles per wheel whose estimate or lower bound is above the tire's peak + 0.1, and the cycles
    on which roll_share moved force."""
    from mufric_ecu.constants import ST_DEGRADED, ST_VALID
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.sim.plant import TR_MUX, TR_MUY

    est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64))
    fh = np.zeros(4, int)
    moved = 0
    for k in range(n):
        t = 1_000_000_000 + k * 1_000_000
        est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
        peak = np.maximum(res.truth[k + 1, TR_MUX:TR_MUX + 4], res.truth[k + 1, TR_MUY:TR_MUY + 4])
        o = est.out[:4]
        answer = (o[:, Lay.O_STATUS] == ST_VALID) | (o[:, Lay.O_STATUS] == ST_DEGRADED)
        high = (np.nan_to_num(o[:, Lay.O_MU]) > peak + 0.1) | (np.nan_to_num(o[:, Lay.O_LO]) > peak + 0.1)
        fh += answer & high
        moved += bool(np.any(est.state.f[Lay.SF_SCRATCH + Lay.S_RSU:Lay.SF_SCRATCH + Lay.S_RSU + 4] > 0.0))
    return fh, moved


@pytest.mark.parametrize("drivetrain, declared, fires", [("awd", "all", False), ("awd", "unknown", False),
                                                         ("fwd", "front", True), ("rwd", "unknown", False)])
def test_no_false_high_on_other_drivetrains(tmp_path, drivetrain, declared, fires):
    """A cold review's case: on an all-wheel drive the velocity observer follows the less-slipping axle, which then
    reads no slip and passed for rolling - the other axle was credited with the whole force (a 0.8 road read 1.27).
    Declared all-wheel or unknown, the share does not run; a front-driven car shares to its fronts."""
    from mufric_ecu.sim.run import simulate

    v = _car(tmp_path, drivetrain, declared)
    run = suite_run(1, v, BMW_320I_TIRE)
    res = simulate(run.scenario, v, draw=run.draw)
    res.inputs[:, IN_TQ_FL:IN_TQ_FL + 4] = np.nan
    fh, moved = _false_highs(v, res)
    assert moved > 300 if fires else moved == 0, moved
    assert not fh.any(), f"false-high cycles per wheel {fh.tolist()}"


def test_on_a_front_driven_car_the_cap_is_the_rolling_rear_axles_stiffness(tmp_path):
    """A front-driven car (the same run's plant with its front axle driven) whose rear tires are softer than the
    front's (c_kappa_rear_ratio 0.5): the drive force a rolling rear may hide is capped by the rear's nominal slip
    stiffness, in the step as in the reference (the lockstep fails on a reference that caps with the front's)."""
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.reference.estimator import ReferenceEstimator
    from mufric_ecu.sim.run import simulate

    v = _car(tmp_path, "fwd", "front")
    run = suite_run(1, v, BMW_320I_TIRE)
    assert run.kind == "traction" and run.torques == "none"
    res = simulate(run.scenario, v, draw=run.draw)
    res.inputs[:, IN_TQ_FL:IN_TQ_FL + 4] = np.nan
    caps = {}
    tqu = Lay.SF_SCRATCH + Lay.S_RSU
    for ratio in (1.0, 0.5):
        est = Estimator(v, timeout_ns=np.full(N_INPUTS, 10_000_000, np.int64),
                        overrides={"c_kappa_rear_ratio": ratio})
        rsu = []
        if ratio == 0.5:
            lockstep(est, ReferenceEstimator(est.params), res.inputs, 3000,
                     lambda k, f, est=est, rsu=rsu: rsu.append(est.state.f[tqu:tqu + 2].copy()))
        else:
            for k in range(3000):
                t = 1_000_000_000 + k * 1_000_000
                est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
                rsu.append(est.state.f[tqu:tqu + 2].copy())
        caps[ratio] = np.array(rsu)
    shared = np.count_nonzero(caps[1.0][:, 0] > 0.0)
    assert shared > 200, f"roll_share moved force on {shared} cycles only: this test would not see the cap"
    # the softer rear hides less drive force: the fronts' uncertainty from it is smaller where it is capped
    assert np.count_nonzero(caps[0.5][:, 0] < caps[1.0][:, 0] - 1e-9) > 100
