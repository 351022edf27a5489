"""Velocity observer (kernels/observer.py): v_x carried through wheel slip, v_y on the linear tires' bound, against
the reference."""

import math

import numpy as np
import pytest

from mufric_ecu.kernels.observer import RID_HI, RID_LO, radius_learn, radius_ratio, velocity_observer_step, vy_pull_gain
from mufric_ecu.reference.kernels import radius_learn as ref_radius_learn
from mufric_ecu.reference.kernels import radius_ratio as ref_radius_ratio
from mufric_ecu.reference.kernels import velocity_observer
from mufric_ecu.reference.kernels import vy_pull_gain as ref_vy_pull_gain

DT = 1e-3
# m, lf, L, c_alpha_r; k_vx (tau 50 ms), k_vx_slip (5 s), slip_tol, k_vy, v_min, a_thr, a_tol
CAR = (1093.0, 1.16, 2.58, 80000.0)
GAINS = (DT / 0.05, DT / 5.0, 0.04, DT / 0.3, 2.0, 0.5, 1.0)
# the front road-wheel angle (NaN: none), the front's a_y per rad of slip angle g c_alpha, the bound's tolerance (rad)
# and the drift gain (tau 3.3 s)
CA_F = 9.81 * 15.0
NO_FRONT = (math.nan, CA_F, 0.02, DT / 0.3)


def _shipped_gains():
    """GAINS with the shipped braking/driving allowance a_tol (vx_accel_tol_mps2)."""
    from mufric_ecu.estimation.tunables import SCALARS

    return GAINS[:-1] + (SCALARS["vx_accel_tol_mps2"][0],)


def _abs_stop(slip_of_t, decel=8.0, v0=25.0, n=2500, a_err=0.0, gains=None):
    """Straight braking at ``decel``; every wheel (1 + slip) times the true speed. Returns (v_true, v_est)."""
    gains = gains or _shipped_gains()
    vx, vy, v = v0, 0.0, v0
    out = []
    for k in range(n):
        v = max(v - decel * DT, 0.0)
        w = v * (1.0 + slip_of_t(k * DT))
        vx, vy, _, _ = velocity_observer_step(vx, vy, w, w, w, w, 4, -decel + a_err, 0.0, 0.0, *CAR, DT, *gains,
                                              *NO_FRONT)
        out.append((v, vx))
    return np.array(out)


def test_abs_slip_building_up_over_200_ms_does_not_take_the_speed_along():
    """Wheels sliding into 10 % ABS slip over 0.2 s: each step stays inside slip_tol, so without the
    a_tol limit the observer followed them (mu_step_braking: 8 % low). Now 0.1 m/s at most (what a_tol
    lets through while the slip is inside slip_tol), from 25 m/s to the stop."""
    r = _abs_stop(lambda t: -0.1 * min(max((t - 0.3) / 0.2, 0.0), 1.0))
    moving = r[:, 0] > 1.0
    assert np.max(np.abs(r[moving, 1] - r[moving, 0])) < 0.1


def _abs_cycling_error(a_tol, a_err=0.0):
    """Braking at 8 m/s^2 from 20 m/s, a_x read ``a_err`` off; from 0.3 s ABS cycles every wheel between 3 % and
    12 % slip at 6 Hz, the sides in antiphase (the fastest wheel never rolls). The observer's largest error above
    3 m/s (m/s)."""
    gains = GAINS[:-1] + (a_tol,)
    vx, vy, v = 20.0, 0.0, 20.0
    err = 0.0
    for k in range(2300):
        t = k * DT
        v = max(v - 8.0 * DT, 0.0)
        w = [v * (1.0 - (0.075 + 0.045 * math.sin(2 * math.pi * 6 * (t - 0.3) + math.pi * (i % 2))) * (t > 0.3))
             for i in range(4)]
        vx, vy, _, _ = velocity_observer_step(vx, vy, *w, 4, -8.0 + a_err, 0.0, 0.0, *CAR, DT, *gains, *NO_FRONT)
        if v > 3.0:
            err = max(err, abs(vx - v))
    return err


def test_abs_cycling_wheels_do_not_take_the_speed_along():
    """Every wheel in ABS slip: a_tol is the only pull the wheels have, and the shipped one (0.3 m/s^2) keeps v_x
    within 0.25 m/s where 1.0 let them take it 0.47 m/s low (randomised calibration seed 8: slips read 0.00-0.04
    against the plant's 0.05-0.13). With a_x 0.2 m/s^2 off either way it stays within 0.4 m/s (0.28 high / 0.38
    low; at 1.0: 0.38 / 0.52 low)."""
    a_tol = _shipped_gains()[-1]
    assert _abs_cycling_error(a_tol) < 0.3
    assert _abs_cycling_error(1.0) > 0.4
    for err in (0.2, -0.2):
        assert _abs_cycling_error(a_tol, err) < 0.4, err


def test_free_rolling_wheels_correct_an_accelerometer_error():
    """a_x reads 0.25 m/s^2 too little deceleration: the rolling wheels (no slip) keep v_x on them, and a reading
    0.25 too much is corrected upward the same way. Braking, the wheels pull v_x down at most a_tol faster than a_x:
    a larger error the other way is corrected only with an allowance above it (0.5 at 1.0; at the shipped 0.3 it
    leaves v_x 0.67 m/s high)."""
    for err in (0.25, -0.25):
        r = _abs_stop(lambda t: 0.0, a_err=err)
        moving = r[:, 0] > 3.0
        assert np.max(np.abs(r[moving, 1] - r[moving, 0])) < 0.1, err
    for err in (0.5, -0.5):
        r = _abs_stop(lambda t: 0.0, a_err=err, gains=GAINS)
        moving = r[:, 0] > 3.0
        assert np.max(np.abs(r[moving, 1] - r[moving, 0])) < 0.1, err


def test_matches_reference():
    rng = np.random.default_rng(5)
    vx = vy = vx_r = vy_r = 20.0
    vy = vy_r = 0.0
    for k in range(3000):
        ax = rng.choice([-8.0, -0.2, 3.0]) + rng.normal(0, 0.3)
        c = 20.0 - 0.002 * k + rng.normal(0, 0.5, 4) - (rng.random() < 0.3) * rng.random(4) * 3.0
        c[rng.random(4) < 0.05] = math.nan
        n_ok = int(np.sum(np.isfinite(c)))
        ay, r = rng.normal(0, 2.0), rng.normal(0, 0.1)
        if k % 7 == 0:
            ay = float(rng.choice([0.0, 1.0, -1.0]))  # on the switches of the bound's side
        # a steering angle about the kinematic one (the front's bound on either side), missing at times
        delta = 2.58 * r / max(vx, 1.0) + rng.normal(0, 0.02) if rng.random() > 0.1 else math.nan
        front = (delta, CA_F, float(rng.choice([0.0, 0.02])), DT / float(rng.choice([0.3, 3.3, 1e9])))
        vx, vy, ref, sl = velocity_observer_step(vx, vy, *c, n_ok, ax, ay, r, *CAR, DT, *GAINS, *front)
        vx_r, vy_r, ref_r, sl_r = velocity_observer(vx_r, vy_r, list(c), ax, ay, r, *CAR, DT, *GAINS, *front)
        assert sl == sl_r and vx == pytest.approx(vx_r, rel=1e-12) and vy == pytest.approx(vy_r, rel=1e-12, abs=1e-12)
        assert (math.isnan(ref) and math.isnan(ref_r)) or ref == pytest.approx(ref_r, rel=1e-12)


def _steady_turn(alpha_f, alpha_r, front=True, ay=5.0, vx=20.0, n=4000, vy_off=0.0, k_drift=DT / 0.3):
    """A steady turn at ``ay`` whose axles run at slip angles alpha_f, alpha_r (rad), with the yaw rate v_x r = a_y
    and the steering angle that go with them; v_y starts ``vy_off`` from the truth. The drift gain is the full one
    unless given (the caller's choice while the side-slip rate is small, as in a steady turn). Returns (true,
    estimated) v_y."""
    _, lf, L, _ = CAR
    r = ay / vx
    vy_true = (L - lf) * r - vx * alpha_r
    delta = alpha_f + (vy_true + lf * r) / vx if front else math.nan
    vx_e, vy = vx, vy_true + vy_off
    for _ in range(n):
        vx_e, vy, _, _ = velocity_observer_step(vx_e, vy, vx, vx, vx, vx, 4, 0.0, ay, r, *CAR, DT, *GAINS,
                                                delta, CA_F, 0.02, k_drift)
    return vy_true, vy


def _linear(ay):
    """The linear tires' slip angles (front, rear) at ``ay``: the front's a_y / (g c_alpha), the rear's
    m l_F a_y / (L C_alpha,R)."""
    m, lf, L, car = CAR
    return ay / CA_F, m * lf * ay / (L * car)


def test_a_saturated_rear_axle_is_read_from_the_linear_front():
    """Oversteer: the front at its linear slip angle, the rear 3 deg beyond its linear one. The rear's model alone
    reads v_y 1 m/s high (3 deg at 20 m/s); with the steering angle the front's bound holds it within its tolerance
    (0.02 rad, 0.4 m/s); mirrored, a right-hand turn reads the mirror image."""
    a_f, a_r = _linear(5.0)
    a_r += math.radians(3.0)
    vy_true, vy_rear = _steady_turn(a_f, a_r, front=False)
    assert vy_rear - vy_true > 0.9
    vy_true, vy = _steady_turn(a_f, a_r)
    assert abs(vy - vy_true) <= 0.02 * 20.0 + 0.01
    vy_true_m, vy_m = _steady_turn(-a_f, -a_r, ay=-5.0)
    assert vy_m == pytest.approx(-vy, abs=1e-9) and vy_true_m == pytest.approx(-vy_true)


def test_an_understeering_car_keeps_the_rear_model():
    """Understeer (the front 3 deg beyond linear, the rear linear): the front's bound lies on the side of less slip
    and the rear model stands."""
    a_f, a_r = _linear(5.0)
    vy_true, vy = _steady_turn(a_f + math.radians(3.0), a_r)
    assert vy == pytest.approx(vy_true, abs=2e-3)  # the integration's lag behind v_x's own correction


@pytest.mark.parametrize("ay", [5.0, -5.0])
def test_the_slip_side_of_the_bound_pulls_with_the_drift_gain(ay):
    """v_y 1 m/s on the slip side of the bound (more slip angle than the linear tires: a saturated axle or drift)
    returns with the drift gain's time constant (3.3 s), from the other side (less slip than any tire at that
    force) with the full one (0.3 s); within |a_y| 1 m/s^2 both ways with the full one."""
    s = math.copysign(1.0, ay)
    a_f, a_r = _linear(ay)
    a_f += s * math.radians(3.0)  # the rear model is the bound
    for off, tau in ((-s, 3.3), (s, 0.3)):
        vy_true, vy = _steady_turn(a_f, a_r, ay=ay, n=300, vy_off=off, k_drift=DT / 3.3)
        assert (vy - vy_true) / off == pytest.approx(math.exp(-0.3 / tau), rel=0.02), (off, tau)
    a_f, a_r = _linear(0.8 * s)
    vy_true, vy = _steady_turn(a_f + s * math.radians(3.0), a_r, ay=0.8 * s, n=300, vy_off=-s, k_drift=DT / 3.3)
    assert (vy - vy_true) / -s == pytest.approx(math.exp(-0.3 / 0.3), rel=0.02)


@pytest.mark.parametrize("ay", [5.0, -5.0])
def test_tires_stiffer_than_nominal_read_the_nominal_slip(ay):
    """The bound's limit (docs/estimator.md): on tires 1.5 x stiffer than the nominal values both axles run at 2/3
    of their nominal linear slip angles, so the nominal models lie on the slip side of the truth - no bound there.
    The rear model is the anchor (the front's, widened by its 0.02 rad tolerance, implies less slip), and v_y
    settles on it: off the truth by v_x times the rear's slip-angle difference (0.2 m/s at 5 m/s^2, 20 m/s), in the
    direction of more slip."""
    a_f, a_r = _linear(ay)
    vy_true, vy = _steady_turn(a_f / 1.5, a_r / 1.5, ay=ay)
    # v_y = l_R r - v_x alpha_r: the nominal rear slip angle in place of the true one
    expected = -20.0 * (a_r - a_r / 1.5)
    assert abs(expected) > 0.15
    assert vy - vy_true == pytest.approx(expected, abs=0.01)


def _one_step(vx, vy, ay, r, delta):
    w = abs(vx)
    return velocity_observer_step(vx, vy, w, w, w, w, 4, 0.0, ay, r, *CAR, DT, *GAINS, delta, CA_F, 0.02, DT / 3.3)


@pytest.mark.parametrize("delta", [math.inf, -math.inf, 0.0])
def test_the_front_bound_needs_a_finite_angle_and_forward_motion(delta):
    """An infinite steering angle is no angle (the rear model alone, as with NaN); reversing, the front's bound is
    not used at all (its slip-angle relation is the forward one): the step is the one without an angle."""
    vy0 = -1.0
    for vx, ay, r in ((20.0, 5.0, 0.25), (-10.0, 3.0, -0.3)):
        with_angle = _one_step(vx, vy0, ay, r, delta)
        without = _one_step(vx, vy0, ay, r, math.nan)
        if math.isfinite(delta) and vx > 0.0:
            assert with_angle[1] != without[1]  # forward with an angle the front's bound does act
        else:
            assert with_angle == without


K0, K_TURN = DT / 1.0, DT / 8.0  # the shipped tau_vy_s and tau_vy_turn_s


@pytest.mark.parametrize("ay", [0.0, 0.5, 0.98, 1.5, 2.0, 2.94, 3.5, 9.0, -2.0, -9.0, math.nan, math.inf])
@pytest.mark.parametrize("k0", [K0, 0.0])
def test_the_pull_gain_matches_the_reference(ay, k0):
    """The scheduled gain against the reference's (its time constant, not its gain, is linear in |a_y|); a NaN or
    infinite lateral acceleration gives the full pull, a slide's zero gain stays zero."""
    got = vy_pull_gain(k0, K_TURN, ay, 9.81, 0.1, 0.3)
    ref = ref_vy_pull_gain(k0, K_TURN, ay, 9.81, 0.1, 0.3)
    assert got == pytest.approx(ref, rel=1e-12) and math.isfinite(got)
    if k0 == 0.0 or not math.isfinite(ay):
        assert got == k0


def test_the_pull_slows_from_the_low_to_the_high_lateral_acceleration():
    """Up to 0.1 g the full pull (tau 1 s), from 0.3 g the turn's (8 s), half-way 4.5 s; monotone between; a ramp
    given with its ends swapped or equal is a step at the upper end."""
    g = 9.81
    assert vy_pull_gain(K0, K_TURN, 0.05 * g, g, 0.1, 0.3) == pytest.approx(K0)
    assert vy_pull_gain(K0, K_TURN, -0.5 * g, g, 0.1, 0.3) == pytest.approx(K_TURN)
    assert DT / vy_pull_gain(K0, K_TURN, 0.2 * g, g, 0.1, 0.3) == pytest.approx(4.5)
    ks = [vy_pull_gain(K0, K_TURN, a, g, 0.1, 0.3) for a in np.linspace(0.0, 4.0, 41)]
    assert all(a >= b for a, b in zip(ks, ks[1:], strict=False)) and ks[0] > ks[-1]
    assert vy_pull_gain(K0, K_TURN, 0.29 * g, g, 0.3, 0.3) == pytest.approx(K0)
    assert vy_pull_gain(K0, K_TURN, 0.31 * g, g, 0.3, 0.3) == pytest.approx(K_TURN)
    assert vy_pull_gain(K0, K0, 0.5 * g, g, 0.1, 0.3) == K0  # equal time constants: the schedule off, exactly


def test_the_turn_s_integration_keeps_a_slip_angle_the_linear_tire_does_not_have():
    """A steady 4 m/s^2 turn whose true v_y is -0.9 m/s (a saturated car: the linear rear reads -0.44): v_y starts at
    the truth (the turn-in integrated it) and the kinematics agree with it (a_y = v_x r). After 2 s the scheduled
    pull has kept more than 70 % of the truth's departure from the linear tire (e^(-2/8) = 0.78); the fixed 1 s pull
    not 20 % (e^-2 = 0.14)."""
    vx, r = 20.0, 0.2  # a_y = v_x r = 4 m/s^2
    ay = vx * r
    lin = (CAR[2] - CAR[1]) * r - vx * CAR[0] * CAR[1] * ay / (CAR[2] * CAR[3])
    kept = {}
    for name, k in (("scheduled", vy_pull_gain(K0, K_TURN, ay, 9.81, 0.1, 0.3)), ("fixed", K0)):
        vy = -0.9
        gains = GAINS[:3] + (k,) + GAINS[4:]
        for _ in range(2000):
            _, vy, _, _ = velocity_observer_step(vx, vy, vx, vx, vx, vx, 4, 0.0, ay, r, *CAR, DT, *gains,
                                                 math.nan, CA_F, 0.02, k)
        kept[name] = (vy - lin) / (-0.9 - lin)
    assert lin > -0.6  # the linear rear's steady state is far from the truth
    assert kept["scheduled"] > 0.7 and kept["fixed"] < 0.2, kept


def _turn_wheels(k_true, r, v=20.0, track=1.39, R=0.344, delta=0.0):
    """Left and right wheel speeds (rad/s) of an axle at v, yaw rate r, angle delta, radius k_true R."""
    cd = math.cos(delta)
    return (v - 0.5 * track * r) * cd / (k_true * R), (v + 0.5 * track * r) * cd / (k_true * R)


def test_the_rolling_radius_matches_the_reference_through_nan_inf_zero_turn_and_jittered_dt():
    rng = np.random.default_rng(3)
    got, ref = (0.0, 0.0), [0.0, 0.0]
    for k in range(3000):
        r = 0.0 if k < 500 else 0.25 * math.sin(k / 300.0)  # straight first: no excitation, the prior stands
        w_l, w_r = _turn_wheels(0.97, r, delta=0.05)
        w_l += rng.normal(0.0, 0.03)
        if k in (700, 701):
            w_l = math.nan
        if k == 900:
            w_r = math.inf
        dt = 1e-3 * (1.0 + 0.3 * rng.uniform(-1.0, 1.0))
        got = radius_learn(got[0], got[1], w_l, w_r, 0.344, 1.39, r, math.cos(0.05), dt)
        ref_radius_learn(ref, w_l, w_r, 0.344, 1.39, r, math.cos(0.05), dt)
        assert got[0] == pytest.approx(ref[0], rel=1e-12) and got[1] == pytest.approx(ref[1], rel=1e-12), k
        assert radius_ratio(*got) == pytest.approx(ref_radius_ratio(ref), rel=1e-12)
        if k < 500:
            assert radius_ratio(*got) == 1.0  # nothing learned on the straight
    assert math.isfinite(got[0]) and math.isfinite(got[1])


@pytest.mark.parametrize("k_true", [0.97, 1.03])
def test_the_rolling_radius_is_learned_from_a_turn(k_true):
    """Wheels of a radius 3 % off the nominal, in a 0.2 rad/s turn with wheel-speed noise: within 0.5 % of it after
    5 s (the prior k = 1 weighs half a second of that turn: 0.3 % left) and 0.2 % after 20 s; the ratio never leaves
    its range, however wrong the data."""
    rng = np.random.default_rng(1)
    sxx = sxy = 0.0
    for k in range(20_000):
        w_l, w_r = _turn_wheels(k_true, 0.2)
        sxx, sxy = radius_learn(sxx, sxy, w_l + rng.normal(0.0, 0.03), w_r + rng.normal(0.0, 0.03), 0.344, 1.39,
                                0.2, 1.0, 1e-3)
        if k == 4999:
            assert radius_ratio(sxx, sxy) == pytest.approx(k_true, abs=0.005)
            assert abs(radius_ratio(sxx, sxy) - k_true) > 0.001  # the prior's share is still there
    assert radius_ratio(sxx, sxy) == pytest.approx(k_true, abs=0.002)
    assert RID_LO <= radius_ratio(0.0, 1e6) <= RID_HI and RID_LO <= radius_ratio(1e6, -1e6) <= RID_HI
