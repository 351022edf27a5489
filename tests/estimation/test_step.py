"""The jitted estimator step: against the readable reference, properties, closed-form convergence,
input handling (missing, stale, held, standstill)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mufric_ecu.config.inputs import IN_AX, IN_AY, IN_AZ, IN_STEER_DEG, IN_TQ_FL, IN_W_FL, IN_YAW_RATE, N_INPUTS
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import F_BODY_SLIDING, ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.estimation.estimator import Estimator
from mufric_ecu.estimation.layout import (
    D_PHI,
    D_VX,
    D_VY,
    O_FX,
    O_FZ,
    O_HI,
    O_LO,
    O_MU,
    O_MU_A,
    O_STATUS,
    O_UX,
    O_UY,
    ROAD,
    W_FL,
    W_RL,
)
from mufric_ecu.reference.estimator import ReferenceEstimator
from mufric_ecu.sim.synthetic import drive as synthetic_drive
from mufric_ecu.sim.synthetic import slide_yaw

G = 9.80665
VEH = load_vehicle("bmw_320i")
MS = 1_000_000


def drive(n, ax_fn, *args, **kw):
    return synthetic_drive(VEH, n, ax_fn, *args, **kw)


def estimator(timeouts=None, **over):
    to = timeouts if timeouts is not None else np.full(N_INPUTS, 10 * MS, np.int64)
    return Estimator(VEH, timeout_ns=to, overrides=over)


def started(**over):
    """An estimator that needs no start-up alignment: these drives start level, at the attitude it starts from
    (zero), and brake or slide within the alignment time (start-up has its own tests below)."""
    return estimator(att_align_s=0.0, **over)


MU_A_ILL = 1000.0  # the brush inversion's raw mu beyond which it is the linear range's singularity, not a friction


def assert_matches_reference(est, runs):
    ref = ReferenceEstimator(est.params)
    worst = 0.0
    for k, (t, u, ut) in enumerate(runs):
        f1 = est.step(t, u, ut)
        f2, out, diag = ref.step(t, u, ut)
        assert f1 == f2, k
        a, b = est.out.copy(), out.copy()
        assert np.array_equal(np.isnan(a), np.isnan(b)), (k, np.argwhere(np.isnan(a) != np.isnan(b)))
        # the brush inversion's raw mu is lin / (3 s): at the linear range's edge (s -> 0) it grows without bound and
        # carries the rounding of its inputs times 1 / s^2 (a difference of 3e-9 at 1.8e5); above MU_A_ILL both agree
        # on the regime, and the fusion clamps it to the bounds anyway
        ill = (np.abs(a[:4, O_MU_A]) > MU_A_ILL) | (np.abs(b[:4, O_MU_A]) > MU_A_ILL)
        assert np.all(np.abs(a[:4, O_MU_A])[ill] > MU_A_ILL / 2), k
        assert np.all(np.abs(b[:4, O_MU_A])[ill] > MU_A_ILL / 2), k
        a[:4, O_MU_A][ill] = b[:4, O_MU_A][ill] = 0.0
        m = ~np.isnan(a)
        err = np.abs(a[m] - b[m]) / np.maximum(1.0, np.abs(b[m]))
        worst = max(worst, float(err.max(initial=0.0)))
        assert np.allclose(est.diag[: diag.size], diag, rtol=1e-9, atol=1e-9, equal_nan=True), k  # the step's own
    assert worst <= 1e-9, worst


def test_step_matches_reference_long_run_with_noise_jitter_nan_inf():
    def inject(k, u, ut):
        if k in (777, 778):
            u[IN_AY] = np.nan
        if k == 1500:
            u[IN_AZ] = np.inf
        if k == 2500:
            u[IN_W_FL + 2] = -np.inf
        if 3000 <= k < 3050:
            ut[IN_YAW_RATE] -= 50 * MS  # stale yaw rate: timed out

    runs = drive(6000, lambda k: -6.0 if 2000 < k < 3500 else 0.4 * math.sin(k / 200),
                 lambda k: 3.0 * math.sin(k / 400), lambda k: -0.07 if 2000 < k < 3500 else 0.0, noise=0.02,
                 jitter_ns=200_000, inject=inject)
    assert_matches_reference(estimator(), runs)


def test_step_matches_reference_production_rates_and_absent_inputs():
    # 100 Hz IMU and wheels, 50 Hz steering relative to power-on, no pitch rate
    ford = load_profile("ford_fusion_2017", VEH)
    assert ford.steer_relative
    present = ford.present
    runs = drive(4000, lambda k: -4.0 if k > 2000 else 0.0, lambda k: 1.5, lambda k: -0.05 if k > 2000 else 0.0,
                 noise=0.01, wheel_period=10, steer_period=20, present=present)
    assert_matches_reference(Estimator(VEH, timeout_ns=ford.slot_timeout_ns(), steer_relative=ford.steer_relative),
                             runs)


def test_step_matches_reference_with_network_weight_and_ablations():
    runs = list(drive(1500, lambda k: -7.0 if k > 500 else 0.0, lambda k: 2.0, lambda k: -0.1 if k > 500 else 0.0))
    est = estimator(load_transfer=0.0, coriolis_paper=1.0)
    est.params.p[:]  # same arrays feed the reference
    from mufric_ecu.estimation.layout import P_W_NN

    est.params.p[P_W_NN] = 0.5  # exercise the network path (its answer is meaningless: untrained)
    assert_matches_reference(est, runs)


def _suite_trace_runs(tmp_path, seed, kind, n):
    """The project plant's suite run ``seed`` (of ``kind``), its trace decoded as the suite does, in the timer mode:
    each cycle steps at its own time on the inputs it decoded (what the runs record). Returns (runs, profile,
    vehicle, the suite's overrides, the run)."""
    from mufric_ecu.canio.candump import read_candump
    from mufric_ecu.config.profile import load_profile
    from mufric_ecu.offline.suite import suite_driven_axle
    from mufric_ecu.runtime.cycle import Cycle
    from mufric_ecu.runtime.offline import replay_offline
    from mufric_ecu.sim.randomize import base_tire, suite_run
    from mufric_ecu.sim.run import simulate, write_outputs

    veh = load_vehicle("bmw_320i")
    run = suite_run(seed, veh, base_tire(veh), "project")
    assert run.kind == kind
    res = simulate(run.scenario, veh, draw=run.draw)
    prof = load_profile(run.scenario.profile, veh)
    trace = tmp_path / "run.log.gz"  # as the suite writes it
    write_outputs(res, prof, trace, extra_meta=run.draw.meta() | {"suite_plant": "project", "kind": run.kind,
                                                                  "torques": run.torques})
    over = suite_driven_axle(veh)
    runs = []
    replay_offline(read_candump(trace), Cycle(prof, veh, overrides=over, step_on="timer"), None,
                   on_cycle=lambda k, t, c: runs.append((t, c.u.copy(), c.u_t_ns.copy())))
    return runs[:n], prof, veh, over, run


def test_step_matches_reference_where_the_estimate_is_floored_at_the_utilisation(tmp_path):
    """Randomised calibration seed 161 (traction on 0.46 with exact wheel torques), its trace decoded as the suite does:
    Song's network pulls the driven rears' observed estimate under their utilisation (0.25 for 0.31), which the floor
    (estimate_util_floor, the load's error allowed) lifts; the step and the reference agree through it, and switched
    off the estimates are lower (the floor fires and only lifts)."""
    from mufric_ecu.estimation.layout import O_MU, O_STATUS
    from mufric_ecu.runtime.cycle import Cycle

    runs, prof, veh, over, run = _suite_trace_runs(tmp_path, 161, "traction", 4500)
    assert run.torques == "exact"
    c_on, c_off = Cycle(prof, veh, overrides=over), Cycle(prof, veh, overrides=over | {"estimate_util_floor": 0.0})
    on, off = c_on.est, c_off.est
    lifted = 0
    for t, u, ut in runs:
        on.step(t, u.copy(), ut.copy())
        off.step(t, u.copy(), ut.copy())
        valid = on.out[:4, O_STATUS] == ST_VALID
        lifted += int(np.sum(valid & (on.out[:4, O_MU] > off.out[:4, O_MU] + 0.02)))
        assert not np.any(valid & (on.out[:4, O_MU] < off.out[:4, O_MU] - 1e-9))  # a floor only lifts
    assert lifted > 500, lifted
    c_ref = Cycle(prof, veh, overrides=over)
    assert_matches_reference(c_ref.est, runs)


def test_step_matches_reference_where_the_rolling_radius_is_learned_in_a_bend(tmp_path):
    """Randomised calibration seed 21: a bend (with a low patch) on tires of 1.020 x the nominal rolling radius, the
    car rear-driven. With radius_id on (shipped off), the free-rolling fronts' speed difference against the yaw rate
    (kernels/observer.py radius_learn) takes the radius in use to within 0.005 of the plant's by the end of the run
    (1.018 measured; the nominal is 0.020 off); off it stays the nominal; the step and the reference agree through
    the bend's learning, with the turn's slower v_y pull (tau_vy_turn_s 8) on too."""
    from mufric_ecu.canio.candump import read_candump
    from mufric_ecu.estimation.layout import V_R
    from mufric_ecu.runtime.cycle import Cycle
    from mufric_ecu.runtime.offline import replay_offline

    runs, prof, veh, over, run = _suite_trace_runs(tmp_path, 21, "friction_patch", 5500)
    truth = run.draw.factors["rolling_radius"]
    assert abs(truth - 1.0) > 0.015
    r_nom = veh.rolling_radius_m
    learned = {}
    over = over | {"tau_vy_turn_s": 8.0}
    for name, extra in (("on", {"radius_id": 1.0}), ("off", {})):  # replayed as the suite does
        c = Cycle(prof, veh, overrides=over | extra)
        replay_offline(read_candump(tmp_path / "run.log.gz"), c, None)
        learned[name] = c.est.state.f[V_R] / r_nom
    assert abs(learned["on"] - truth) < 0.005, learned
    assert learned["off"] == 1.0
    c_ref = Cycle(prof, veh, overrides=over | {"radius_id": 1.0})
    assert_matches_reference(c_ref.est, runs[:5500])  # through the bend's entry and learning


def _split_torques(decel, shares, slip=-0.05, k0=500, noise=0.0, seed=1):
    """Wheel torques that make wheel i carry shares[i] of the braking force m a (from cycle k0), with the
    spin term J w' of wheels decelerating at (1 + slip) a: T = R F + J w'."""
    from mufric_ecu.estimation.tunables import SCALARS

    rng = np.random.default_rng(seed)
    R, J, m = VEH.rolling_radius_m, SCALARS["wheel_inertia_kgm2"][0], VEH.mass_kg
    w_dot = -(1.0 + slip) * decel / R
    forces = -m * decel * np.asarray(shares)

    def fn(k):
        if k <= k0:
            return np.zeros(4)
        return R * forces + J * w_dot + (rng.normal(0, noise, 4) if noise else 0.0)
    return fn, forces


def test_step_matches_reference_with_torque_inputs_locked_wheel_and_gaps():
    fn, _ = _split_torques(5.0, (0.4, 0.2, 0.25, 0.15), noise=20.0)

    def inject(k, u, ut):
        if 1200 <= k < 1300:
            u[IN_W_FL + 1] = 0.0  # FR locked: its brake torque is not its force
        if k == 1700:
            u[IN_TQ_FL + 3] = np.nan  # torque RR missing one cycle
        if 2000 <= k < 2040:
            ut[IN_TQ_FL] -= 50 * MS  # torque FL stale

    runs = drive(3000, lambda k: -5.0 if k > 500 else 0.0, lambda k: 1.0, lambda k: -0.05 if k > 500 else 0.0,
                 noise=0.02, jitter_ns=200_000, inject=inject, torque_fn=fn)
    assert_matches_reference(estimator(), runs)


def test_step_matches_reference_through_a_slide_its_window_and_a_spin():
    # slide from cycle 1000 (a_y 2, v_x r 6 m/s^2), past its 2 s window at 3000, a spin (0.8 rad/s) from 3800
    runs = drive(4600, lambda k: 0.0, lambda k: 2.0, lambda k: 0.3 if k > 500 else 0.0, noise=0.02,
                 jitter_ns=200_000, inject=slide_yaw(1000, 4300, 0.4, k_spin=3800, r_spin_radps=0.8))
    assert_matches_reference(estimator(), runs)


SLIDE_AX = 0.6  # m/s^2: the spinning wheels' drive accelerates the car (every wheel spinning with a_x = 0 reads as
# the prediction's drift to the velocity observer, kernels/observer.py ROLL_AGREE)


def _slide_vx(k):
    return 20.0 + SLIDE_AX * max(k - 200, 0) * 1e-3


def _slide_run(inject, n=4000):
    """Spinning wheels (+30 % slip, driving at SLIDE_AX) and a_y 2 m/s^2 from 20 m/s; the yaw rate as ``inject``
    sets it."""
    est = started()
    rows = []
    for t, u, ut in drive(n, lambda k: SLIDE_AX if k > 200 else 0.0, lambda k: 2.0,
                          lambda k: 0.3 if k > 200 else 0.0, inject=inject):
        f = est.step(t, u, ut)
        rows.append((f, est.diag[D_VY], est.diag[D_PHI], est.out[:4, O_STATUS].copy(), est.out[:4, O_LO].copy()))
    return rows


def test_in_a_slide_v_y_integrates_and_friction_stays_observable_for_the_window():
    """The yaw rate reads 0.3 rad/s while a_y = 2 m/s^2 at about 20 m/s: the side-slip rate a_y - v_x r ~ -4 m/s^2.
    Within the 2 s slide window v_y follows its integral (the single-track model would hold it near 0), the
    roll estimate is not pulled toward asin(-4 / g) (the gentle-driving reference a_y = v_x r is wrong there),
    and the past-peak wheels stay observed; after the window nothing is."""
    rows = _slide_run(slide_yaw(1000, 4000, 0.3))
    assert all(r[0] & F_BODY_SLIDING for r in rows[1010:4000])
    vy0 = rows[1000][1]
    expected = sum(2.0 - 0.3 * _slide_vx(k) for k in range(1000, 2000)) * 1e-3  # -4.23 m/s
    assert rows[2000][1] - vy0 == pytest.approx(expected, rel=0.1)
    assert abs(rows[2000][2] - rows[1000][2]) < 0.01
    # (the yaw rate's step at 1000 differentiates into a yaw-acceleration spike: a friction drop, held)
    within = [r[3] for r in rows[1500:2900]]
    assert np.mean([np.all(s == ST_VALID) for s in within]) > 0.9
    # a lower bound, not a spin's 0 (u 0.2; the unlearned gyro bias's attitude error takes 0.035 more off it)
    assert all(np.all(r[4] > 0.05) for r in rows[1500:2900])
    after = rows[3100:4000]
    assert all(np.all(r[3] == ST_NOT_OBSERVABLE) and np.all(r[4] == 0.0) for r in after)


def test_a_spin_is_not_observable_at_once():
    """The same slide at 0.8 rad/s, above slide_yaw_rate_max: no wheel is observed, no lower bound."""
    rows = _slide_run(slide_yaw(1000, 4000, 0.8), n=1600)
    assert all(np.all(r[3] == ST_NOT_OBSERVABLE) and np.all(r[4] == 0.0) for r in rows[1010:1600])


def test_torque_inputs_give_each_wheel_its_own_force_on_split_friction():
    """Braking at 5 m/s^2 with the left wheels carrying 65 % of the force (split friction): (9)/(13)
    alone share each axle's force by load (left = right); with the wheel torques every corner's force
    is its own (T - J w') / R, within 4 % of the axle's force, and the left wheels' utilisation is the higher."""
    from mufric_ecu.estimation.layout import P_TQ_TOL

    shares = (0.4, 0.2, 0.25, 0.15)
    fn, forces = _split_torques(5.0, shares)
    runs = list(drive(2500, lambda k: -5.0 if k > 500 else 0.0, slip_fn=lambda k: -0.05 if k > 500 else 0.0,
                      noise=0.02, torque_fn=fn))
    fx = {}
    for split in (1.0, 0.0):
        est = estimator(torque_share=split, torque_rel_tol=0.0)  # exact torques: no tolerance needed
        for t, u, ut in runs:
            est.step(t, u, ut)
        fx[split] = est.out[:4, O_FX].copy()
        ux = est.out[:4, O_UX].copy()
    axle = (forces[0] + forces[1], forces[2] + forces[3])
    for i in range(4):
        assert fx[1.0][i] == pytest.approx(forces[i], abs=0.04 * abs(axle[i // 2]))
    for a in (0, 1):  # by load (torque_share=0): the sides differ by under 10 % of the axle's force, truly by 23-33 %
        assert abs(fx[0.0][2 * a] - fx[0.0][2 * a + 1]) < 0.1 * abs(axle[a])
        true_d = forces[2 * a] - forces[2 * a + 1]
        assert abs(fx[1.0][2 * a] - fx[1.0][2 * a + 1] - true_d) < 0.05 * abs(axle[a])
    assert ux[0] == pytest.approx(ux[1], abs=0.05)  # one utilisation per axle
    est = estimator()  # the default tolerance of a torque signal's gain error shrinks the difference a little
    for t, u, ut in runs:
        est.step(t, u, ut)
    tol = est.params.p[P_TQ_TOL]
    d = est.out[W_FL, O_FX] - est.out[W_FL + 1, O_FX]
    assert forces[0] - forces[1] < d < forces[0] - forces[1] + 2 * tol * (abs(forces[0]) + abs(forces[1]))
    assert est.out[W_FL, O_UX] < est.out[W_FL + 1, O_UX] - 0.2  # braking: more negative on the high side


def test_wheel_torques_of_the_wrong_sign_are_refused_and_reported():
    """A profile mapping brake torque with the wrong sign: the torques' total opposes the 6-DoF braking force,
    so they are not used (fault F_TORQUE_IMPLAUSIBLE), the corners keep the load share and the axle's split
    guard; with the right sign no fault."""
    from mufric_ecu.constants import F_TORQUE_IMPLAUSIBLE

    fn, _ = _split_torques(5.0, (0.4, 0.2, 0.25, 0.15))
    runs = list(drive(2500, lambda k: -5.0 if k > 500 else 0.0, slip_fn=lambda k: -0.05 if k > 500 else 0.0,
                      noise=0.02, torque_fn=fn))
    flipped = [(t, np.where(np.arange(N_INPUTS) >= IN_TQ_FL, -u, u), ut) for t, u, ut in runs]
    est, load_share = estimator(), estimator(torque_share=0.0)
    faults = []
    for (t, u, ut), (_, uf, _) in zip(runs, flipped, strict=False):
        load_share.step(t, u, ut)
        faults.append(est.step(t, uf, ut))
    assert all(f & F_TORQUE_IMPLAUSIBLE for f in faults[700:])  # braking: clearly opposed
    assert np.allclose(est.out[:4, O_FX], load_share.out[:4, O_FX], equal_nan=True)
    est = estimator()
    faults = [est.step(t, u, ut) for t, u, ut in runs]
    # (the synthetic slip steps at k = 500 within one cycle: J w' spikes the torque forces for ~10 ms)
    assert not any(f & F_TORQUE_IMPLAUSIBLE for f in faults[550:])


def test_rls_converges_to_true_utilised_friction_in_braking():
    """Uniform braking at 6 m/s^2: with equal utilisation at every wheel the true utilised friction is
    a_x / g; with the load-transfer model off (eta = 0) the per-wheel RLS must find it exactly."""
    est = estimator(load_transfer=0.0)
    for t, u, ut in drive(3000, lambda k: -6.0 if k > 1000 else 0.0, slip_fn=lambda k: -0.05 if k > 1000 else 0.0,
                          noise=0.02):
        est.step(t, u, ut)
    assert est.out[:4, O_UX] == pytest.approx([-6.0 / G] * 4, abs=0.01)
    assert est.out[:4, O_UY] == pytest.approx([0.0] * 4, abs=0.01)
    # the force estimate the evaluation scores: the corner mass times its effective acceleration ((9)/(13)-(14),
    # before the RLS), here the braking deceleration: -6 m/s^2 x m_corner
    from mufric_ecu.estimation.layout import P_MC

    assert est.out[W_FL, O_FX] == pytest.approx(-6.0 * est.params.p[P_MC + W_FL], rel=0.03)


def test_rls_with_load_transfer_and_matching_eta_converges_and_loads_the_front():
    """With eta chosen so that (10)-(12) reproduce this car's load transfer (dF / (m_corner a_x)), the
    normal forces move to the front and the utilised friction is still a_x / g at every wheel."""
    from mufric_ecu.estimation.layout import P_ETAX, P_MC

    est = estimator()
    p = est.params.p
    m, h, L = VEH.mass_kg, VEH.cg_height_m, VEH.wheelbase_m
    dF_front = 0.5 * m * h / L  # per unit of deceleration
    for i in range(4):
        p[P_ETAX + i] = (-dF_front if i < 2 else dF_front) / p[P_MC + i]
    for t, u, ut in drive(3000, lambda k: -6.0 if k > 1000 else 0.0, slip_fn=lambda k: -0.05 if k > 1000 else 0.0):
        est.step(t, u, ut)
    assert est.out[:4, O_UX] == pytest.approx([-6.0 / G] * 4, abs=0.01)
    assert est.out[W_FL, O_FZ] > p[P_MC] * G + 0.9 * 6.0 * dF_front > est.out[W_RL, O_FZ] + 2 * 0.9 * 6 * dF_front


def test_lateral_utilisation_in_steady_cornering():
    est = estimator(load_transfer=0.0)
    for t, u, ut in drive(3000, lambda k: 0.0, lambda k: 4.0):
        est.step(t, u, ut)
    assert est.out[:4, O_UY] == pytest.approx([4.0 / G] * 4, abs=0.02)


def test_steady_cruising_is_not_observable_with_wide_bounds():
    est = estimator()
    for t, u, ut in drive(3000, lambda k: 0.0, noise=0.02):
        est.step(t, u, ut)
    assert list(est.out[:4, O_STATUS]) == [ST_NOT_OBSERVABLE] * 4
    assert np.all(np.isnan(est.out[:4, O_MU]))
    assert np.all(est.out[:4, O_HI] >= 1.2) and np.all(est.out[:4, O_LO] <= 0.1)
    assert est.out[ROAD, O_STATUS] == ST_NOT_OBSERVABLE


def test_standstill_and_moving_off_again():
    est = estimator()
    seq = drive(4000, lambda k: 0.0 if k < 2000 else 2.0, v0=0.0)
    for t, u, ut in seq:
        est.step(t, u, ut)
        assert np.all(np.isfinite(est.out[:4, O_LO])) and np.all(np.isfinite(est.out[:4, O_HI]))
        if t < 10**12 + 2000 * MS:
            assert list(est.out[:4, O_STATUS]) == [ST_NOT_OBSERVABLE] * 4
    assert est.diag[D_VX] == pytest.approx(4.0, abs=0.3)  # 2 m/s^2 for 2 s


def test_locked_wheels_are_not_standstill():
    """Wheels locked at 7 m/s^2 from 20 m/s read 0 while the car slides on: no standstill fault, and no
    standstill learning (it pulled the pitch toward a_x / g: 0.2 rad in sixdof_40kmh_braking)."""
    from mufric_ecu.constants import F_STANDSTILL
    from mufric_ecu.estimation.layout import D_THETA

    est = estimator()
    faults = []
    for t, u, ut in drive(2500, lambda k: -7.0 if k > 1000 else 0.0, slip_fn=lambda k: -1.0 if k > 1050 else 0.0):
        faults.append(est.step(t, u, ut))
    assert not any(f & F_STANDSTILL for f in faults[1100:])
    assert abs(est.diag[D_THETA]) < 0.01
    assert est.diag[D_VX] > 3.0  # still carried by a_x (truth 9.5; the locked wheels pull at tau_vx_slip_s)


def test_friction_drop_while_braking_stops_observing_until_the_rear_axle_has_crossed():
    """ABS braking at 8 m/s^2 (slip -0.1) onto a low-friction road: the deceleration drops to 2.7 m/s^2
    with the slip held (a saturated tire giving less): no wheel is observed for wheelbase / v_x + drop_hold_s
    (the 6-DoF method credits the front with the rears' grip meanwhile), then it is VALID on the new road.
    A brake release (deceleration and slip both to zero) is no drop: the held estimate stays."""
    from mufric_ecu.estimation.layout import P_DROP_HOLD, P_L, X_DROP_S

    def run(ax_after, slip_after):
        est = started()
        st, xs = [], []
        for t, u, ut in drive(3000, lambda k: 0.0 if k < 500 else (-8.0 if k < 2000 else ax_after),
                              slip_fn=lambda k: 0.0 if k < 500 else (-0.1 if k < 2000 else slip_after), noise=0.01):
            est.step(t, u, ut)
            st.append(est.out[:4, O_STATUS].copy())
            xs.append((est.state.x[X_DROP_S], est.diag[D_VX], est.out[W_FL, O_MU]))
        return est, np.array(st), xs

    est, st, xs = run(-2.7, -0.1)
    assert np.all(st[1900:2000] == ST_VALID)
    hold = est.params.p[P_L] / xs[2000][1] + est.params.p[P_DROP_HOLD]
    k_drop = next(k for k in range(2000, 2100) if xs[k][0] < 0.01)
    assert k_drop < 2030  # detected within 30 ms
    assert np.all(st[k_drop:k_drop + int(hold * 1000) - 5] == ST_NOT_OBSERVABLE)
    assert np.all(st[2600:] == ST_VALID)
    assert xs[-1][2] < 0.4  # on the new road (2.7 / g = 0.28 utilised)
    est, st, xs = run(0.0, 0.0)
    assert all(x[0] > 1.0 for x in xs[1900:])  # no drop
    assert np.all(st[2000:2500, :] == ST_VALID)  # the held estimate (hold_s 2 s)


def test_friction_drop_with_wheel_torques_observes_while_the_rear_axle_crosses():
    """The drop above with each wheel's torque given (forces by static load, as on a uniform road): a wheel's
    longitudinal force is then its own, not the body's shared by load, so the front is not credited with the
    rears' grip and need not wait for them: every wheel reads the new road while the rears cross (without
    torques: NOT_OBSERVABLE throughout, the test above)."""
    from mufric_ecu.estimation.layout import P_DROP_HOLD, P_L, X_DROP_S
    from mufric_ecu.estimation.tunables import SCALARS

    R, J, m = VEH.rolling_radius_m, SCALARS["wheel_inertia_kgm2"][0], VEH.mass_kg

    def ax(k):
        return 0.0 if k < 500 else (-8.0 if k < 2000 else -2.7)

    def slip(k):  # ABS's slip, and a 30 ms release at 2200, inside the crossing: the tire off its steady state
        return 0.0 if k < 500 else (-0.02 if 2200 <= k < 2230 else -0.1)

    v = [20.0, 20.0 / R]  # the drive's v_x and the wheels' speed

    def torques(k):  # the forces by the loads the deceleration gives, plus J w' of the wheels' speed
        v[0] = max(v[0] + ax(k) * 1e-3, 0.0)
        w, v[1] = v[1], v[0] * (1.0 + slip(k)) / R
        d = -ax(k) / 9.81 * VEH.cg_height_m
        shares = np.array([VEH.lr_m + d, VEH.lr_m + d, VEH.lf_m - d, VEH.lf_m - d]) / VEH.wheelbase_m / 2.0
        return R * m * ax(k) * shares + J * (v[1] - w) / 1e-3

    est = started()
    st, xs, mu, held = [], [], [], []
    for t, u, ut in drive(3000, ax, slip_fn=slip, noise=0.01, torque_fn=torques):
        est.step(t, u, ut)
        st.append(est.out[:4, O_STATUS].copy())
        mu.append(est.out[:4, O_MU].copy())
        held.append(est.state.held.copy())
        xs.append((est.state.x[X_DROP_S], est.diag[D_VX]))
    st, mu, held = np.array(st), np.array(mu), np.array(held)
    assert np.all(st[1900:2000] == ST_VALID)
    k_drop = next(k for k in range(2000, 2100) if xs[k][0] < 0.01)
    hold = int((est.params.p[P_L] / xs[2000][1] + est.params.p[P_DROP_HOLD]) * 1000)
    assert hold > 300  # the load-shared wait would be this long
    grace = int(est.params.p[P_DROP_HOLD] * 1000)
    assert np.all(st[k_drop:k_drop + grace - 2] == ST_NOT_OBSERVABLE)  # while the fast utilisation follows the drop
    assert np.all(np.isnan(held[k_drop:k_drop + grace - 2]))  # the old road's held value gone
    win = slice(k_drop + 100, k_drop + hold - 5)  # the fast utilisation has followed the drop
    assert np.all(st[win] == ST_VALID)  # every wheel observed while the rears cross
    assert np.all(np.abs(mu[win] - 2.7 / 9.81) < 0.1)  # on the new road (2.7 / g = 0.28 utilised)
    assert np.all(np.abs(held[win] - 2.7 / 9.81) < 0.1)  # and held as ever: the release keeps it VALID
    v[:] = [20.0, 20.0 / R]
    assert_matches_reference(started(), drive(3000, ax, slip_fn=slip, noise=0.01, torque_fn=torques))


def test_the_slip_dead_band_grows_as_the_speed_falls():
    """At 2.5 m/s, the fronts reading 3 % slower than the rears: the observer puts v_x between them, each axle
    1.5 % off. kappa_dead (0.01) alone leaves 0.5 % of slip, a linear-model utilisation of 0.1 that a tiny
    utilisation inverts to a sliding tire; the velocity observer's absolute error over v_x (vx_err_mps 0.05: 0.02
    here) removes it."""
    from mufric_ecu.estimation.layout import O_KAPPA, S_LIN, SF_SCRATCH

    def run(**over):
        est = started(**over)

        def inject(k, u, ut):
            u[IN_W_FL:IN_W_FL + 2] *= 0.97

        for t, u, ut in drive(3000, lambda k: 0.0, v0=2.5, inject=inject):
            est.step(t, u, ut)
        assert np.all(np.abs(np.abs(est.out[:4, O_KAPPA]) - 0.015) < 0.002)  # each axle 1.5 % off
        return est.state.f[SF_SCRATCH + S_LIN:SF_SCRATCH + S_LIN + 4].copy()

    assert np.all(run() == 0.0)
    assert np.all(run(vx_err_mps=0.0) > 0.05)


def test_missing_and_stale_inputs():
    def kill(slot, start, stop):
        def inject(k, u, ut):
            if start <= k < stop:
                u[slot] = np.nan

        return inject

    # steering missing: front wheels DEGRADED while excited, rear stay VALID
    est = started()
    for t, u, ut in drive(2500, lambda k: -6.0 if k > 500 else 0.0, slip_fn=lambda k: -0.08 if k > 500 else 0.0,
                          inject=kill(IN_STEER_DEG, 0, 10**9)):
        est.step(t, u, ut)
    st_ = list(est.out[:4, O_STATUS])
    assert st_[0] == st_[1] == ST_DEGRADED and st_[2] == st_[3] == ST_VALID
    # core input (yaw rate) lost: every wheel INVALID with NaN values; back within a few cycles after recovery
    est = started()
    seen_invalid = False
    for k, (t, u, ut) in enumerate(drive(2000, lambda k: -6.0, slip_fn=lambda k: -0.08,
                                         inject=kill(IN_YAW_RATE, 1000, 1100))):
        est.step(t, u, ut)
        if 1000 <= k < 1100:
            seen_invalid = True
            assert list(est.out[:, O_STATUS]) == [ST_INVALID] * 5
            assert np.all(np.isnan(est.out[:4, O_MU])) and np.all(np.isnan(est.out[:4, O_HI]))
        if k == 1150:
            assert ST_INVALID not in est.out[:4, O_STATUS]
    assert seen_invalid
    # a wheel speed going stale (its frames stop): that wheel INVALID after the timeout, others unaffected
    est = started()

    def freeze(k, u, ut):
        if k >= 1000:
            ut[IN_W_FL + 1] = 10**12 + 1000 * MS

    for k, (t, u, ut) in enumerate(drive(1030, lambda k: 0.0, inject=freeze)):
        est.step(t, u, ut)
        if k == 1008:
            assert est.out[1, O_STATUS] != ST_INVALID  # within its 10 ms timeout
    assert est.out[1, O_STATUS] == ST_INVALID and est.out[0, O_STATUS] != ST_INVALID


EXTREME = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e6, 1e6),
                    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(EXTREME, min_size=N_INPUTS, max_size=N_INPUTS), min_size=1, max_size=40),
       st.integers(-5 * MS, 5 * MS))
def test_no_inf_ever_and_valid_outputs_are_ordered(frames, dt_jitter):
    est = estimator()
    t = 10**12
    # a sane start, then arbitrary garbage
    for tt, u, ut in drive(50, lambda k: -3.0, slip_fn=lambda k: -0.05):
        est.step(tt, u, ut)
        t = tt
    ut = np.full(N_INPUTS, t, np.int64)
    for vals in frames:
        t += MS + dt_jitter
        ut[:] = t
        est.step(t, np.array(vals, dtype=np.float64), ut)
        o = est.out
        assert not np.any(np.isinf(o)) and not np.any(np.isinf(est.diag))
        for w in range(5):
            stw = o[w, O_STATUS]
            assert stw in (ST_VALID, ST_NOT_OBSERVABLE, ST_DEGRADED, ST_INVALID)
            # NaN is the 'not available' marker (the encoder sends the signal's SNA raw value): it may
            # appear only where the status says a value is not available
            if stw in (ST_VALID, ST_DEGRADED):
                assert 0.0 <= o[w, O_LO] <= o[w, O_MU] <= o[w, O_HI] <= 1.3
                if w < 4:
                    assert np.all(np.isfinite(o[w, [O_UX, O_UY, O_FX, O_FZ]]))
            elif stw == ST_NOT_OBSERVABLE:
                assert math.isnan(o[w, O_MU]) and 0.0 <= o[w, O_LO] <= o[w, O_HI] <= 1.3
            else:
                assert np.all(np.isnan(o[w, [O_MU, O_LO, O_HI]]))


def test_the_rolling_radius_is_learned_on_the_axle_the_car_does_not_drive():
    """radius_id on: a rear-driven car learns on the front (1), a front-driven one on the rear (2), an all-wheel or
    undeclared drive nowhere (0); off, nowhere. The turn's pull: 0 is off (the same gain as tau_vy_s), a time constant
    its own gain."""
    from mufric_ecu.estimation.layout import P_KVY, P_KVY_TURN, P_RID
    from mufric_ecu.estimation.params import build_params
    from mufric_ecu.estimation.tunables import DRIVEN_AXLES

    veh = load_vehicle()
    for axle, expect in (("rear", 1.0), ("front", 2.0), ("all", 0.0), ("unknown", 0.0)):
        over = {"driven_axle": float(DRIVEN_AXLES[axle])}
        assert build_params(veh, overrides=over | {"radius_id": 1.0}).p[P_RID] == expect, axle
        assert build_params(veh, overrides=over).p[P_RID] == 0.0
    p = build_params(veh).p
    assert p[P_KVY_TURN] == p[P_KVY]
    p = build_params(veh, overrides={"tau_vy_turn_s": 8.0}).p
    assert p[P_KVY_TURN] == pytest.approx(p[P_KVY] / 8.0)


def test_estimator_config_errors(tmp_path):
    import re

    from mufric_ecu.errors import ConfigError
    from mufric_ecu.estimation.tunables import estimator_config
    from mufric_ecu.resources import data_dir

    base = re.sub(r"  arx:\n(    .*\n)+", "", (data_dir("vehicles") / "bmw_320i.yaml").read_text())  # its own ARX
    assert "arx:" not in base
    for extra, match in (("  forgetting_factor: 1.5\n", "forgetting_factor"), ("  bogus_gain: 1\n", "unknown key"),
                         ("  arx: {fl: [0, 0, 1, 0, 0]}\n", "arx must map"),
                         ("  arx: {fl: [-2.5, 1.2, 1, 0, 0], fr: [0, 0, 1, 0, 0], rl: [0, 0, 1, 0, 0], "
                          "rr: [0, 0, 1, 0, 0]}\n", "not stable"),
                         ("  driven_axle: middle\n", "driven_axle"), ("  driven_axle: [rear]\n", "driven_axle"),
                         ("  driven_axle: 2\n", "driven_axle"),
                         ("  vy_turn_ay_lo_g: 0.3\n  vy_turn_ay_hi_g: 0.2\n", "vy_turn_ay_hi_g = 0.2 must be above")):
        p = tmp_path / "v.yaml"
        p.write_text(base + extra)
        v = load_vehicle(p)  # the vehicle layer keeps the section as read; the estimator validates it
        with pytest.raises(ConfigError, match=match):
            estimator_config(v)
    p = tmp_path / "v.yaml"
    p.write_text(base.replace("model_file: song_mlp_bmw_320i.json", "model_file: missing_model.json"))
    from mufric_ecu.errors import ModelError

    with pytest.raises(ModelError, match="missing_model.json"):
        Estimator(load_vehicle(p))
    # an override is the axle's code (the suites', tests'): anything else refused, not truncated to a code
    for bad in (5.0, 1.7, float("nan"), -0.5):
        with pytest.raises(ConfigError, match="driven_axle"):
            Estimator(load_vehicle(), overrides={"driven_axle": bad})


def test_steering_offset_learned_when_driving_straight():
    """A relative steering angle (power-on zero) 25 deg off centre: learned within 1 deg in 20 s of
    straight driving, then a curve is seen with its true steering angle."""
    from mufric_ecu.estimation.layout import X_STEER_OFF

    def offset(k, u, ut):
        u[IN_STEER_DEG] += 25.0

    est = estimator()
    for t, u, ut in drive(20000, lambda k: 0.0, noise=0.01, inject=offset):
        est.step(t, u, ut)
    assert est.state.x[X_STEER_OFF] == pytest.approx(25.0, abs=1.0)


def test_vertical_offset_learned_in_steady_driving():
    """An accelerometer reading 9.74 instead of 9.81 m/s^2 level (as in the Ford logs): learned while
    cruising, so that the regressor a_z + g of (15) is not biased."""
    from mufric_ecu.estimation.layout import X_BAZ

    def offset(k, u, ut):
        u[IN_AZ] -= 0.07

    est = estimator()
    for t, u, ut in drive(30000, lambda k: 0.0, noise=0.01, inject=offset):
        est.step(t, u, ut)
    assert est.state.x[X_BAZ] == pytest.approx(-0.07, abs=0.01)


def test_no_slip_below_v_min_so_moving_off_starts_the_slip_average_clean():
    """Pulling away at 2 m/s^2 with rolling wheels: below v_min the slips divided by v_min would read near -1
    (full sliding), and their window average carried that past the gate at v_min (every wheel VALID at the
    utilisation it used: 0.1 on a 0.9 road in a simulated pull-away). The slips start at v_min instead."""
    from mufric_ecu.estimation.layout import O_KAPPA, S_LIN, SF_SCRATCH

    est = estimator()
    seq = drive(3000, lambda k: 0.0 if k < 500 else 2.0, v0=0.0)
    crossed = []
    for t, u, ut in seq:
        est.step(t, u, ut)
        vx = est.diag[D_VX]
        if vx < 1.9:
            assert np.all(np.isnan(est.out[:4, O_KAPPA]))  # no slip computed below v_min
        elif vx > 2.05 and not crossed:
            crossed.append(est.state.f[SF_SCRATCH + S_LIN:SF_SCRATCH + S_LIN + 4].copy())
        assert not np.any(est.out[:4, O_STATUS] == ST_VALID)
    assert crossed, "the drive did not reach v_min"
    assert np.all(np.abs(crossed[0]) < 0.1), crossed[0]


def _on_a_grade(theta0):
    """A road pitched nose-down by theta0 (rad): gravity leaks into f_x (f_x = a_x - g sin theta) and f_z."""
    def inject(k, u, ut):
        u[IN_AX] -= G * math.sin(theta0)
        u[IN_AZ] -= G * (1.0 - math.cos(theta0))
    return inject


def test_start_at_speed_on_a_grade_aligns_the_attitude_before_anything_slip_based_answers():
    """A restart at 20 m/s on a 5 % grade (theta 0.05 rad: 0.49 m/s^2 of gravity in f_x, 0.05 of utilisation),
    braking from 1.5 s. The attitude starts from the gravity over the first att_align_s (the wheels' speed change
    against f_x), not from zero: within 0.005 rad then (the tau_att correction alone would have 0.006 of 0.05 by
    then). Before, every wheel is NOT_OBSERVABLE with no lower bound and mu_max above: unknown, never low or high
    grip."""
    from mufric_ecu.estimation.layout import P_ATT_ALIGN, P_MU_MAX, X_ALIGNED, X_THETA

    theta0 = 0.05
    est = estimator()
    align_s = est.params.p[P_ATT_ALIGN]
    before, aligned_at, st = [], None, []
    for k, (t, u, ut) in enumerate(drive(3000, lambda k: -6.0 if k >= 1500 else 0.0, noise=0.01,
                                         slip_fn=lambda k: -0.08 if k >= 1500 else 0.0, inject=_on_a_grade(theta0))):
        est.step(t, u, ut)
        if est.state.x[X_ALIGNED] == 0.0:
            before.append(est.out[:4, [O_STATUS, O_LO, O_HI]].copy())
        elif aligned_at is None:
            aligned_at = (k, est.state.x[X_THETA])
        st.append(est.out[:4, O_STATUS].copy())
    assert len(before) >= int(align_s * 1000)
    before = np.array(before)
    assert np.all(before[:, :, 0] == ST_NOT_OBSERVABLE)
    assert np.all(before[:, :, 1] == 0.0) and np.all(before[:, :, 2] == est.params.p[P_MU_MAX])
    assert aligned_at is not None and aligned_at[0] <= int(align_s * 1000) + 1
    assert aligned_at[1] == pytest.approx(theta0, abs=0.005)
    assert np.all(np.array(st[2200:]) == ST_VALID)  # aligned, the braking is estimated


def test_an_unlearned_gyro_bias_widens_the_bounds_until_standstill_learns_it():
    """A start while rolling has no standstill to learn the gyro biases: a bias b of up to gyro_bias_max tilts the
    attitude by b tau_att against its correction, b per second more while it is off (roll/pitch rate) and v_x b / g
    (yaw rate, through the roll reference a_y = v_x r), and the lower bound sits that much lower than with a known
    bias; after 3 tau_bias standing, 5 % of it is left."""
    from mufric_ecu.estimation.layout import P_DT, P_G, P_GYRO_BIAS, P_KATT, V_BIAS_UNC

    def braking():
        return drive(3000, lambda k: -6.0 if k >= 1000 else 0.0, slip_fn=lambda k: -0.08 if k >= 1000 else 0.0)

    rolling, known = estimator(), estimator(gyro_bias_max_radps=0.0)
    lo = []
    for (t, u, ut) in braking():
        rolling.step(t, u, ut)
        known.step(t, u, ut)
        if np.all(rolling.out[:4, O_STATUS] == ST_VALID) and np.all(known.out[:4, O_STATUS] == ST_VALID):
            lo.append((known.out[:4, O_LO] - rolling.out[:4, O_LO]).copy())
    assert len(lo) > 500
    p = rolling.params.p
    b, tau = p[P_GYRO_BIAS], p[P_DT] / p[P_KATT]
    # the attitude bound: from power-on (zero) toward b tau while the first second's correction runs, then b per
    # second through the 2 s of braking at 6 m/s^2, where the correction is off
    e_att = b * (tau * (1.0 - math.exp(-1.0 / tau)) + 2.0) + b * rolling.diag[D_VX] / p[P_G]
    assert e_att > b * (tau + rolling.diag[D_VX] / p[P_G]) + 0.005  # the margin of the correction's steady state
    assert np.array(lo)[-100:] == pytest.approx(e_att, abs=0.002)
    standing = estimator()
    for (t, u, ut) in drive(15000, lambda k: 0.0, v0=0.0):  # 3 tau_bias (5 s) standing
        standing.step(t, u, ut)
    assert standing.state.f[V_BIAS_UNC] == pytest.approx(p[P_GYRO_BIAS] * math.exp(-3.0), rel=0.05)


def test_a_relative_steering_angle_is_not_used_until_its_offset_is_learned():
    """A steering angle relative to power-on (the Ford profile's relative: true) 360 deg off: used as it is, the
    fronts' cos(delta) read as slip on every wheel (cruising, all four VALID at 0.06 in a review's run). Until
    straight driving has learned the offset to within the slip angle's dead band, the angle is not used (the
    kinematic single track's from the yaw rate instead), F_STEER_UNLEARNED says so, and no wheel answers; then it
    is used again."""
    from mufric_ecu.constants import F_STEER_UNLEARNED
    from mufric_ecu.estimation.layout import P_ALPHA_DEAD, P_STEER_UNC0, X_STEER_OFF

    def offset(k, u, ut):
        u[IN_STEER_DEG] += 360.0

    est = Estimator(VEH, timeout_ns=np.full(N_INPUTS, 10 * MS, np.int64), steer_relative=True)
    p = est.params.p
    assert p[P_STEER_UNC0] == pytest.approx(math.radians(540.0) / VEH.steering_ratio)
    # learned once 540 deg's share exp(-t / 5 s) is within alpha_dead: 17 s of straight driving
    t_learn = 5.0 * math.log(p[P_STEER_UNC0] / p[P_ALPHA_DEAD])
    flags, answered = [], 0
    for t, u, ut in drive(25000, lambda k: 0.0, noise=0.01, inject=offset):
        f = est.step(t, u, ut)
        flags.append(bool(f & F_STEER_UNLEARNED))
        answered += int(np.isin(est.out[:4, O_STATUS], (ST_VALID, ST_DEGRADED)).sum())
    flags = np.array(flags)
    assert 16.0 < t_learn < 18.0
    assert flags[: int(t_learn * 1000) - 200].all() and not flags[int(t_learn * 1000) + 200:].any()
    assert answered == 0
    assert est.state.x[X_STEER_OFF] == pytest.approx(360.0, abs=3.0)  # within the dead band's 17 deg
    absolute = Estimator(VEH, timeout_ns=np.full(N_INPUTS, 10 * MS, np.int64))
    assert absolute.params.p[P_STEER_UNC0] == 0.0
    for t, u, ut in drive(100, lambda k: 0.0, inject=offset):
        assert not absolute.step(t, u, ut) & F_STEER_UNLEARNED


def test_an_attitude_steeper_than_any_road_is_refused_at_start_up():
    """A start on a 0.15 rad slope reads as an attitude no road gives with its body pitch (ALIGN_MAX_RAD 0.12): the
    window is refused again and again, and nothing answers: wheels that spin up read the same way (the wheels'
    acceleration against f_x)."""
    from mufric_ecu.estimation.layout import X_ALIGNED

    est = estimator()
    for t, u, ut in drive(3000, lambda k: -6.0 if k >= 1500 else 0.0, noise=0.01,
                          slip_fn=lambda k: -0.08 if k >= 1500 else 0.0, inject=_on_a_grade(0.15)):
        est.step(t, u, ut)
        assert est.state.x[X_ALIGNED] == 0.0
        assert np.all(est.out[:4, O_STATUS] == ST_NOT_OBSERVABLE) and np.all(est.out[:4, O_LO] == 0.0)
        assert np.all(np.isnan(est.out[:4, O_UX]))  # the utilisation holds an unknown share of gravity


def test_start_on_a_banked_road_aligns_the_roll():
    """A 0.04 rad bank (f_y = a_y + g sin(phi)): the window's mean of f_y - v_x r gives the roll."""
    from mufric_ecu.estimation.layout import X_ALIGNED, X_PHI

    phi0 = 0.04

    def bank(k, u, ut):
        u[IN_AY] += G * math.sin(phi0)
        u[IN_AZ] -= G * (1.0 - math.cos(phi0))

    est = estimator()
    for t, u, ut in drive(400, lambda k: 0.0, lambda k: 1.0, noise=0.01, inject=bank):
        est.step(t, u, ut)
    assert est.state.x[X_ALIGNED] == 1.0
    assert est.state.x[X_PHI] == pytest.approx(phi0, abs=0.005)


def test_the_attitude_error_of_an_unlearned_pitch_rate_bias_is_within_its_bound():
    """A pitch-rate bias of 0.008 rad/s (under gyro_bias_max_radps) and no standstill to learn it: the pitch settles
    b tau_att off (0.016 rad, 0.16 m/s^2 of gravity in f_x), within the gyro_bias_max tau_att the bounds carry."""
    from mufric_ecu.config.inputs import IN_PITCH_RATE
    from mufric_ecu.estimation.layout import P_DT, P_GYRO_BIAS, P_KATT, X_THETA

    def bias(k, u, ut):
        u[IN_PITCH_RATE] += 0.008

    est = estimator()
    for t, u, ut in drive(15000, lambda k: 0.0, noise=0.01, inject=bias):
        est.step(t, u, ut)
    p = est.params.p
    err = abs(est.state.x[X_THETA])
    assert 0.5 * 0.008 * p[P_DT] / p[P_KATT] < err <= p[P_GYRO_BIAS] * p[P_DT] / p[P_KATT]


def test_the_attitude_error_bound_grows_while_the_correction_is_off():
    """The same pitch-rate bias through 5 s of braking at 3 m/s^2 (|f_x| above ATT_AX_MAX: no correction): the pitch
    integrates the bias, 0.008 rad/s more per second, past b_max tau_att (0.017 rad), the bound the steady state of
    the correction gives. The bound the margins carry (X_ATT_E) grows with it and holds the error at every cycle."""
    from mufric_ecu.config.inputs import IN_PITCH_RATE
    from mufric_ecu.estimation.layout import P_DT, P_GYRO_BIAS, P_KATT, X_ATT_E, X_THETA

    def bias(k, u, ut):
        u[IN_PITCH_RATE] += 0.008

    est = estimator()
    p = est.params.p
    steady = p[P_GYRO_BIAS] * p[P_DT] / p[P_KATT]
    worst = 0.0
    for k, (t, u, ut) in enumerate(drive(9000, lambda k: -3.0 if 3000 <= k < 8000 else 0.0, v0=25.0, noise=0.01,
                                         inject=bias)):
        est.step(t, u, ut)
        if k >= 3000:  # the bound starts at zero and covers the error once the correction has settled
            err = abs(est.state.x[X_THETA])
            assert err <= max(est.state.x[X_ATT_E], steady), k
            worst = max(worst, err)
    assert worst > 1.5 * steady  # the braking took the error past the correction's steady state


def test_the_side_slip_gate_does_not_lock_the_correction_out():
    """In straight driving the side-slip-rate monitor reads g x the roll's own error: a roll-rate bias of 0.008 rad/s
    through 5 s of braking (no correction) leaves 0.05 rad, 0.5 m/s^2 on the monitor, and a gate without its time
    limit (the slide window) never opened again - the roll drifted to 0.16 rad in 15 s. With the limit the correction
    runs again 2 s later and the roll and its bound are back at b tau_att."""
    from mufric_ecu.config.inputs import IN_ROLL_RATE
    from mufric_ecu.estimation.layout import P_DT, P_GYRO_BIAS, P_KATT, X_ATT_E, X_PHI

    def bias(k, u, ut):
        u[IN_ROLL_RATE] += 0.008

    ends = {}
    for window in (None, 1e6):
        est = estimator() if window is None else estimator(slide_window_s=window)
        for t, u, ut in drive(23000, lambda k: -3.0 if 3000 <= k < 8000 else 0.0, v0=30.0, noise=0.01, inject=bias):
            est.step(t, u, ut)
        p = est.params.p
        ends[window] = (abs(est.state.x[X_PHI]), est.state.x[X_ATT_E], p[P_GYRO_BIAS] * p[P_DT] / p[P_KATT])
    phi, bound, steady = ends[None]
    assert phi < 1.2 * steady and bound < 1.2 * steady, ends
    assert ends[1e6][0] > 0.1, ends  # without the limit: locked out, drifting


def test_a_bank_reaches_the_roll_through_the_side_slip_gate():
    """A 0.08 rad bank from 3 s on (f_y gains g sin 0.08, 0.78 m/s^2): the monitor reads it as a side-slip rate above
    att_sideslip_max_mps2 until the roll has learned it; past the slide window the correction runs and does (within
    0.01 rad 9 s later), where a gate without the limit kept the roll at zero."""
    from mufric_ecu.estimation.layout import X_PHI

    def bank(k, u, ut):
        if k >= 3000:
            u[IN_AY] += G * math.sin(0.08)
            u[IN_AZ] -= G * (1.0 - math.cos(0.08))

    phi = {}
    for window in (None, 1e6):
        est = estimator() if window is None else estimator(slide_window_s=window)
        for t, u, ut in drive(12000, lambda k: 0.0, v0=25.0, noise=0.01, inject=bank):
            est.step(t, u, ut)
        phi[window] = est.state.x[X_PHI]
    assert phi[None] == pytest.approx(0.08, abs=0.01), phi
    assert abs(phi[1e6]) < 0.01, phi


def test_step_matches_reference_at_start_up_refused_windows_relative_steering_and_a_restart():
    """The start-up paths against the readable reference: a steep grade's refused windows, then a flatter one;
    a relative steering angle 360 deg off; the wheel signal restarting at speed inside a window."""
    def inject(k, u, ut):
        _on_a_grade(0.15 if k < 1500 else 0.03)(k, u, ut)
        u[IN_STEER_DEG] += 360.0
        if 2000 <= k < 2100:
            u[IN_W_FL:IN_W_FL + 4] = 0.0

    runs = drive(4000, lambda k: -3.0 if k > 3000 else 0.0, lambda k: 1.0, lambda k: -0.05 if k > 3000 else 0.0,
                 noise=0.02, jitter_ns=200_000, inject=inject)
    assert_matches_reference(Estimator(VEH, timeout_ns=np.full(N_INPUTS, 10 * MS, np.int64), steer_relative=True),
                             runs)


def _suite_trace(tmp_path, seed, kind):
    """(vehicle, profile, trace) of the randomised suite's project-plant run ``seed``, simulated into tmp_path."""
    from mufric_ecu.sim.randomize import base_tire, suite_run
    from mufric_ecu.sim.run import simulate, write_outputs

    vehicle = load_vehicle("bmw_320i")
    run = suite_run(seed, vehicle, base_tire(vehicle), "project")
    assert run.kind == kind
    res = simulate(run.scenario, vehicle, draw=run.draw)
    profile = load_profile(run.scenario.profile, vehicle)
    trace = tmp_path / "run.log.gz"
    write_outputs(res, profile, trace, extra_meta=run.draw.meta())
    return vehicle, profile, trace


def test_an_upper_bound_the_tire_now_exceeds_is_dropped(tmp_path):
    """Calibration seed 12 of the randomised suite brakes off a 0.32 road onto 0.97 (exact wheel torques): the
    tires' force rises within 5 ms while the upper bound, from the inversion over the utilisation window, still says
    0.77. The 5 ms utilisation above the bound contradicts it: it goes to mu_max at once. The bound below the new
    friction - 0.1 then lasts at most 20 ms on each wheel (about 15 measured; 87 without the rule)."""
    from mufric_ecu.offline.evaluate import evaluate
    from mufric_ecu.offline.suite import suite_driven_axle

    vehicle, profile, trace = _suite_trace(tmp_path, 12, "friction_step")
    s = evaluate(trace, profile, vehicle, overrides=suite_driven_axle(vehicle))["_series"]
    t = s["t"]
    dt = float(np.median(np.diff(t)))
    rises = 0
    for w, d in s["wheels"].items():
        k = int(np.argmax(np.diff(d["truth"]) > 0.5)) + 1  # the rise
        assert d["truth"][k] - d["truth"][k - 1] > 0.5, w
        rises += 1
        after = slice(k, k + int(0.5 / dt))
        bounded = (d["status"][after] != ST_INVALID) & np.isfinite(d["hi"][after])
        assert bounded.all(), w
        low = d["hi"][after] < d["truth"][after] - 0.1
        assert low.sum() * dt <= 0.020, (w, low.sum() * dt)
    assert rises == 4


def test_a_tire_saturated_below_any_road_friction_gives_no_estimate(tmp_path):
    """Calibration seed 115 (a slalom on a drawn plant, then a gentle bend): after each steering reversal the
    utilisation falls faster than the slip angle the side-slip estimate carries, and the inversion called the front
    wheels saturated at 0.06-0.10 on a road of 0.47 while they used less than 0.05 of their load. Below any road's
    friction (mu_road_min, 0.05) no estimate is observed: VALID samples below 0.15 where the truth is above 0.4
    and the tire uses less than 0.05 were 1010 / 893 (front left / right) with the floor at 0 (880 / 893 since a
    refuted hold ends) and 680 / 690 with it - what is left are values observed just above the floor and held.
    The wrong slip angle came from the roll correction running through the slalom (the gate of
    test_a_side_slip_rate_stops_the_roll_correction): it is opened here (att_sideslip_max_mps2 beyond any side-slip
    rate) to give the floor wrong slips to catch; with the gate no front answer is below 0.15 there at all."""
    from mufric_ecu.offline.evaluate import evaluate
    from mufric_ecu.offline.suite import suite_driven_axle

    vehicle, profile, trace = _suite_trace(tmp_path, 115, "transient_cornering")
    low = {}
    for floor in (None, 0.0):
        over = suite_driven_axle(vehicle) | {"att_sideslip_max_mps2": 20.0} | ({} if floor is None else
                                                                             {"mu_road_min": floor})
        s = evaluate(trace, profile, vehicle, overrides=over)["_series"]
        for w in ("fl", "fr"):
            d = s["wheels"][w]
            assert np.count_nonzero(d["status"] == ST_VALID) > 2000, w  # the slalom is answered either way
            low[floor, w] = np.count_nonzero((d["status"] == ST_VALID) & (d["est"] < 0.15) & (d["truth"] > 0.4)
                                             & (d["util"] < 0.05))
    for w in ("fl", "fr"):
        assert low[0.0, w] > 800 and low[None, w] < 750, low
    s = evaluate(trace, profile, vehicle, overrides=suite_driven_axle(vehicle))["_series"]
    for w in ("fl", "fr"):
        d = s["wheels"][w]
        assert not np.any((d["status"] == ST_VALID) & (d["est"] < 0.15) & (d["truth"] > 0.4)), w


@pytest.fixture(scope="module")
def sine_steer_soft_rear():
    """Randomised calibration seed 115: a two-cycle sine steer at 70 km/h on 0.47 with a rear cornering stiffness of
    0.68 x nominal - the car yaws ahead of its lateral acceleration, a side-slip rate a_y - v_x r of up to 2.4 m/s^2
    while |f_y| stays under the attitude's 4 m/s^2."""
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    run = suite_run(115, VEH, BMW_320I_TIRE)
    assert run.kind == "transient_cornering"
    return simulate(run.scenario, VEH, draw=run.draw)


def _attitude_through(res, **over):
    from mufric_ecu.estimation.layout import O_ALPHA, X_PHI
    from mufric_ecu.sim.plant import TR_ALPHA, TR_AY, TR_PHI

    est = estimator(driven_axle=2.0, **over)
    n = min(len(res.inputs), len(res.truth) - 1)  # truth row k + 1 is the state after input row k
    phi_err = np.zeros(n)
    alpha_err = np.full(n, np.nan)
    for k in range(n):
        t = 1_000_000_000 + k * MS
        est.step(t, res.inputs[k], np.full(N_INPUTS, t, np.int64))
        tr = res.truth[k + 1]
        phi_err[k] = math.degrees(abs(est.state.x[X_PHI] - tr[TR_PHI]))
        if abs(tr[TR_AY]) >= 2.0:
            alpha_err[k] = math.degrees(np.max(np.abs(est.out[:4, O_ALPHA] - tr[TR_ALPHA:TR_ALPHA + 4])))
    turning = np.isfinite(alpha_err)
    assert turning.sum() > 1000  # the sine steer reaches 2 m/s^2 for over a second
    return phi_err.max(), np.percentile(alpha_err[turning], 95)


def test_a_side_slip_rate_stops_the_roll_correction(sine_steer_soft_rear):
    """The roll reference f_y - v_x r = g sin(phi) holds only while v_y is steady: with the correction running
    through the sine steer (att_sideslip_max_mps2 beyond any side-slip rate) the roll read 3.4 deg off, gravity
    left a_y 0.5 m/s^2 low and v_y integrated it (the slip angles 3 deg off at the 95th percentile); gated on the
    side-slip-rate monitor (for at most 2 s of the time it alone holds the correction off: the steer holds the monitor
    above 0.5 m/s^2 for 4.5 s, part of it a slide) the roll stays within 1.2 deg and the slip angles within 0.24 deg."""
    phi_on, alpha_on = _attitude_through(sine_steer_soft_rear)
    phi_off, alpha_off = _attitude_through(sine_steer_soft_rear, att_sideslip_max_mps2=20.0)
    assert phi_off > 3.0 and alpha_off > 2.5, (phi_off, alpha_off)
    assert phi_on < 1.5 and alpha_on < 0.35, (phi_on, alpha_on)


def test_step_matches_reference_through_a_sine_steer_that_stops_the_roll_correction(sine_steer_soft_rear):
    from mufric_ecu.estimation.layout import P_ATT_SS, X_SIDESLIP

    res = sine_steer_soft_rear
    from mufric_ecu.estimation.layout import P_SLIDE_WINDOW, X_ATT_SHUT

    runs = [(1_000_000_000 + k * MS, res.inputs[k], np.full(N_INPUTS, 1_000_000_000 + k * MS, np.int64))
            for k in range(6500)]  # the steer starts at 2 s
    est = estimator(driven_axle=2.0)
    gated = limited = 0
    for t, u, ut in runs:
        est.step(t, u, ut)
        gated += est.state.x[X_SIDESLIP] > est.params.p[P_ATT_SS]
        limited += est.state.x[X_ATT_SHUT] > est.params.p[P_SLIDE_WINDOW]
    assert 200 < gated < len(runs) - 1000, gated  # the gate closes in the steer and is open before it
    assert limited > 100, limited  # and its time limit opens it again
    assert_matches_reference(estimator(driven_axle=2.0), runs)


def test_waiting_for_the_first_frames_does_not_grow_the_attitude_bound():
    """A service started before the bus carries anything: 5 s without inputs tilt no attitude (the bound would have
    grown b_max per second, and a live replay on vcan read its lower bounds 0.18 below the same trace offline)."""
    from mufric_ecu.estimation.layout import P_GYRO_BIAS, X_ATT_E
    from mufric_ecu.sim.synthetic import T0

    est = estimator()
    u = np.full(N_INPUTS, np.nan)
    for k in range(5000):  # the 5 s before the drive's first frames
        est.step(T0 - 5_000_000_000 + k * MS, u, np.zeros(N_INPUTS, np.int64))
    assert est.state.x[X_ATT_E] == 0.0
    for t, u2, ut in drive(1000, lambda k: 0.0, v0=20.0):
        est.step(t, u2, ut)
    assert 0.0 < est.state.x[X_ATT_E] < est.params.p[P_GYRO_BIAS] * 1.0  # 1 s of driving: under b_max x 1 s


def test_step_matches_reference_where_the_attitude_bound_reaches_its_ceiling():
    """The largest gyro bias the configuration allows (0.2 rad/s) through 6 s of braking: the attitude bound passes
    ATT_E_MAX and is clamped there, in the step and the reference alike."""
    from mufric_ecu.estimation.layout import X_ATT_E
    from mufric_ecu.estimation.step import ATT_E_MAX

    runs = list(drive(8000, lambda k: -3.0 if k >= 1000 else 0.0, v0=30.0, noise=0.01))
    est = estimator(gyro_bias_max_radps=0.2)
    for t, u, ut in runs:
        est.step(t, u, ut)
    assert est.state.x[X_ATT_E] == ATT_E_MAX
    assert_matches_reference(estimator(gyro_bias_max_radps=0.2), runs)


@pytest.mark.parametrize("answering, road_answers", [((1,), False), ((0, 2), False), ((1, 3), False),
                                                     ((0, 1), True), ((2, 1), True), ((0, 1, 2, 3), True)])
def test_the_road_row_needs_an_estimate_on_each_side(answering, road_answers):
    """The road row is the mean of the wheels with an estimate; of one side only it would be that
    side's road (test seed 1038, a split road's high side alone: 0.74 for the wheels' mean 0.56), so it is
    NOT_OBSERVABLE then, between the lowest lower bound and mu_max."""
    from mufric_ecu.estimation.layout import N_OUT, O_ROAD_SPLIT
    from mufric_ecu.estimation.step import road_fuse

    out = np.full((5, N_OUT), np.nan)
    out[:4, O_STATUS] = ST_NOT_OBSERVABLE
    out[:4, O_LO] = [0.3, 0.4, 0.35, 0.45]
    out[:4, O_HI] = 1.3
    out[ROAD, O_ROAD_SPLIT] = 0.0
    for i in answering:
        out[i, O_STATUS] = ST_VALID
        out[i, O_MU] = 0.7
        out[i, O_HI] = 0.8
    road_fuse(out, 1.3)
    r = out[ROAD]
    if road_answers:
        assert r[O_STATUS] == ST_VALID and r[O_MU] == pytest.approx(0.7)
    else:
        assert r[O_STATUS] == ST_NOT_OBSERVABLE and np.isnan(r[O_MU])
        assert r[O_LO] == pytest.approx(0.3) and r[O_HI] == 1.3
