"""Corner kinematics (2)-(3), load transfer (4)/(8), (9)/(13), steering rotation (14), slips (19)."""

import math

import numpy as np
import pytest

from mufric_ecu.kernels.body import gravity_remove, lever_arm_remove
from mufric_ecu.kernels.corner import (
    corner_accel,
    effective_planar,
    load_transfer,
    roll_share,
    steer_rotate,
    torque_share,
    wheel_torque_force,
)
from mufric_ecu.kernels.slip import slip_compute
from mufric_ecu.reference import kernels as R

G = 9.80665


def test_load_transfer_of_known_acceleration():
    m, h, L, lw = 1500.0, 0.55, 2.7, 1.5
    # braking at 6 m/s^2: the front gains m*6*h/L in total, half per wheel; the rear loses as much
    fl, fr, rl, rr = load_transfer(-6.0, 0.0, m, h, L, lw, True)
    total = m * 6.0 * h / L
    assert fl == pytest.approx(total / 2) and fr == pytest.approx(total / 2)
    assert rl == pytest.approx(-total / 2) and rr == pytest.approx(-total / 2)
    # a left turn (a_y > 0) loads the right wheels
    fl, fr, rl, rr = load_transfer(0.0, 4.0, m, h, L, lw, True)
    assert fr > 0 > fl and rr > 0 > rl and fr + rr == pytest.approx(m * 4.0 * h / lw)
    assert load_transfer(-6.0, 4.0, m, h, L, lw, False) == (0.0, 0.0, 0.0, 0.0)
    assert np.allclose(load_transfer(-3.0, 2.0, m, h, L, lw, True), R.load_transfer(-3.0, 2.0, m, h, L, lw, True))


def test_effective_planar_factor_and_unloaded_wheel():
    ax, ay, fz, ok = effective_planar(-6.0, 1.0, 0.0, 400.0, 1000.0, G, 50.0)
    f = 400 * G / (400 * G - 1000.0)
    assert ok and ax == pytest.approx(-6.0 * f) and ay == pytest.approx(f) and fz == pytest.approx(400 * G)
    assert not effective_planar(-6.0, 0.0, -9.75, 400.0, 0.0, G, 50.0)[3]  # nearly airborne: F_z < 50 N
    assert np.allclose(effective_planar(-2, 1, 0.3, 350, -200, G, 50)[:3], R.effective_planar(-2, 1, 0.3, 350, -200,
                                                                                               G, 50)[:3])


def test_corner_accel_rigid_body():
    # pure yaw acceleration 2 rad/s^2 at rest: the FL corner (lf, +tw/2) accelerates by wd x r
    lf, tw2 = 1.2, 0.75
    ax, ay, az = corner_accel(0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, lf, tw2, False)
    assert (ax, ay) == pytest.approx((-2.0 * tw2, 2.0 * lf))
    # a steady yaw rate (0.5, and a spin's 2 rad/s) gives the corner a centripetal acceleration its tire does not
    # carry: the tire's share stays the body's acceleration
    for r in (0.5, 2.0):
        ax, ay, _ = corner_accel(1.0, 3.0, 0.0, 0.0, 0.0, 0.0, r, 0.0, 0.0, lf, tw2, False)
        assert (ax, ay) == pytest.approx((1.0, 3.0))
    # (2): pitch acceleration (nose down positive) lowers the front, roll (left up) lifts the left
    assert corner_accel(0, 0, 0, 0.0, 1.0, 0, 0, 0, 0, lf, tw2, False)[2] == pytest.approx(-lf)
    assert corner_accel(0, 0, 0, 1.0, 0.0, 0, 0, 0, 0, lf, tw2, False)[2] == pytest.approx(tw2)
    # the paper's printed Coriolis terms (3)
    ax, ay, _ = corner_accel(1.0, 2.0, 0.0, 0, 0, 0, 0.3, 10.0, 0.5, lf, tw2, True)
    assert (ax, ay) == pytest.approx((1.0 + 0.5 * 0.3, 2.0 - 10.0 * 0.3))
    for cp in (False, True):
        a = corner_accel(0.3, -1.2, 0.1, 0.2, -0.4, 1.1, 0.35, 12.0, 0.4, -1.4, -0.7, cp)
        assert np.allclose(a, R.corner_accel((0.3, -1.2, 0.1), (0.2, -0.4, 1.1), 0.35, (12.0, 0.4), -1.4, -0.7, cp))


def test_lever_arm_matches_cross_products():
    rng = np.random.default_rng(5)
    for _ in range(50):
        a, w, wd, r = (rng.normal(0, 1, 3) for _ in range(4))
        assert np.allclose(lever_arm_remove(*a, *w, *wd, *r), R.lever_arm_remove(a, w, wd, r), atol=1e-12)


def test_gravity_remove_at_rest_and_on_a_slope():
    assert gravity_remove(0.0, 0.0, G, 0.0, 0.0, G) == pytest.approx((0.0, 0.0, 0.0))
    th = 0.1  # nose down 0.1 rad standing still: the accelerometer reads f_x = -g sin(th)
    assert gravity_remove(-G * math.sin(th), 0.0, G * math.cos(th), 0.0, th, G) == pytest.approx((0, 0, 0), abs=1e-12)
    ph = -0.05  # right side down: f_y = g sin(phi)
    assert gravity_remove(0.0, G * math.sin(ph), G * math.cos(ph), ph, 0.0, G) == pytest.approx((0, 0, 0), abs=1e-12)


def test_steering_rotation():
    x, y = steer_rotate(1.0, 0.0, math.pi / 2)
    assert (x, y) == pytest.approx((0.0, -1.0), abs=1e-12)
    assert steer_rotate(0.3, 0.4, 0.2) == pytest.approx(R.steer_rotate(0.3, 0.4, 0.2))
    assert math.hypot(*steer_rotate(0.3, 0.4, 0.7)) == pytest.approx(0.5)


def test_slips_free_rolling_braking_and_cornering():
    k, a = slip_compute(20.0, 0.0, 0.0, 20.0 / 0.3, 0.3, 1.2, 0.78, 0.0, 2.0)
    assert (k, a) == pytest.approx((0.0, 0.0), abs=1e-12)
    k, _ = slip_compute(20.0, 0.0, 0.0, 0.9 * 20.0 / 0.3, 0.3, 1.2, 0.78, 0.0, 2.0)
    assert k == pytest.approx(-0.1)
    _, a = slip_compute(20.0, 0.0, 0.0, 20.0 / 0.3, 0.3, 1.2, 0.78, 0.03, 2.0)
    assert a == pytest.approx(0.03)
    k, a = slip_compute(0.0, 0.0, 0.0, 0.0, 0.3, 1.2, 0.78, 0.0, 2.0)  # standstill: nothing divides by zero
    assert math.isfinite(k) and math.isfinite(a)
    for args in ((13.0, 0.4, 0.2, 40.0, 0.31, -1.4, 0.78, 0.0, 2.0),
                 (13.0, 0.4, 0.2, 40.0, 0.31, 1.2, -0.78, 0.05, 2.0),
                 (1.0, 0.1, 0.5, 3.0, 0.31, 1.2, 0.78, 0.0, 2.0),
                 (-5.0, 0.2, -0.3, -16.0, 0.31, -1.4, -0.78, 0.0, 2.0)):
        assert slip_compute(*args) == pytest.approx(R.slips(*args))


def test_slips_of_free_rolling_wheels_in_a_steady_turn_are_zero_at_every_corner():
    """A steady turn, v_x 15 m/s, r 0.36 rad/s (0.55 g), no side-slip, every wheel rolling freely at its own
    centre's speed: the inner wheels turn slower, the outer faster, and none slips. Taken at the centre of mass's
    v_x (the paper's (19)) the inner read braked and the outer driven by (t / 2) r / v_x = 0.019."""
    vx, r, Rw, tf = 15.0, 0.36, 0.31, 0.78
    for x_c, y_c in ((1.2, tf), (1.2, -tf), (-1.4, tf), (-1.4, -tf)):
        vlon, vlat = vx - y_c * r, x_c * r
        delta = math.atan(vlat / vlon) if x_c > 0 else 0.0  # a front steered along its centre's path
        omega = (vlon * math.cos(delta) + vlat * math.sin(delta)) / Rw  # its speed along the wheel plane
        k, a = slip_compute(vx, 0.0, r, omega, Rw, x_c, y_c, delta, 2.0)
        assert k == pytest.approx(0.0, abs=1e-12), (x_c, y_c)
        assert a == pytest.approx(delta - math.atan(vlat / vlon), abs=1e-12)
        k_cm, _ = slip_compute(vx, 0.0, r, omega, Rw, x_c, 0.0, delta, 2.0)  # the centre of mass's v_x
        assert abs(k_cm) == pytest.approx(tf * r / vx, rel=0.05)


def test_attitude_integrates_euler_rates_in_a_steady_rolled_turn():
    """A steady turn (yaw rate 0.27 rad/s) with the body rolled 0.1 rad and level in pitch: the gyros
    read q = r_psi sin(phi), r = r_psi cos(phi). Integrating q as the pitch rate drifted 0.027 rad/s
    (song_t3_1); the Euler rates keep roll and pitch where they are."""
    from mufric_ecu.kernels.body import attitude_update

    phi, theta, psi_dot, dt = 0.1, 0.0, 0.27, 1e-3
    q, r = psi_dot * math.sin(phi), psi_dot * math.cos(phi)
    for _ in range(10_000):
        phi, theta = attitude_update(phi, theta, 0.0, q, 0.0, 0.0, 20.0, 0.0, r, G, dt, 0.0, False)
    assert theta == pytest.approx(0.0, abs=1e-6)
    assert phi == pytest.approx(0.1, abs=1e-6)
    # level roll, no yaw: q is the pitch rate (0.01 rad/s for 1 s)
    phi, theta = 0.0, 0.0
    for _ in range(1000):
        phi, theta = attitude_update(phi, theta, 0.0, 0.01, 0.0, 0.0, 20.0, 0.0, 0.0, G, dt, 0.0, False)
    assert theta == pytest.approx(0.01, rel=1e-9) and phi == 0.0


def test_wheel_torque_force_spin_balance():
    # braking 1000 N m on a wheel decelerating at 20 rad/s^2 (J 1.5): the road takes 1000 - 30 N m
    assert wheel_torque_force(-1000.0, -20.0, 0.3, 1.5) == pytest.approx((-1000.0 + 30.0) / 0.3)
    assert wheel_torque_force(200.0, 0.0, 0.3, 1.5) == pytest.approx(200.0 / 0.3)


def _share(ax, m, fz, f, on, tol=0.0, sum_tol=1.0, floor=0.2):
    a = np.array(ax, float)
    unc = np.full(4, np.nan)
    n = torque_share(a, np.array(m, float), np.array(fz, float), np.array(f, float), np.array(on, float), tol,
                     sum_tol, floor, np.zeros(4), unc)
    ref, n_ref, unc_ref = R.torque_share(ax, m, fz, f, on, tol, sum_tol, floor)
    assert n == n_ref and np.allclose(a, ref, rtol=1e-12, atol=1e-12)
    assert np.allclose(unc, unc_ref, rtol=1e-12, atol=1e-12)
    return a, n


def test_torque_share_keeps_the_total_and_takes_the_differences_from_the_torques():
    m = [420.0, 410.0, 380.0, 390.0]
    fz = [4800.0, 4700.0, 3100.0, 3200.0]
    f = [-3000.0, -700.0, -1500.0, -600.0]  # split friction: the left wheels give more
    c = sum(f) / sum(fz)
    ax6 = [c * z / mi for z, mi in zip(fz, m, strict=False)]  # the 6-DoF share of the same total: by load
    a, n = _share(ax6, m, fz, f, [1, 1, 1, 1])
    assert n == 4
    assert a * np.array(m) == pytest.approx(f)  # every wheel its own force
    # a total that the torques do not explain (drag, a gain error) stays shared by load
    ax_more = [1.1 * v for v in ax6]
    a, _ = _share(ax_more, m, fz, f, [1, 1, 1, 1])
    assert (a * np.array(m)).sum() == pytest.approx(np.dot(ax_more, m))
    assert np.diff(a[:2] * m[:2]) == pytest.approx(np.diff(f[:2]) + 0.1 * c * np.diff(fz[:2]))
    # on a uniform road (f proportional to F_z) nothing changes, whatever a common torque gain error
    for gain in (1.0, 0.8, 1.25):
        a, _ = _share(ax6, m, fz, [-0.5 * gain * z for z in fz], [1, 1, 1, 1])
        assert np.allclose(a, ax6)
    # only the wheels with a known torque force: one wheel alone is left as it is
    a, n = _share(ax6, m, fz, f, [1, 1, 0, 0])
    assert n == 2 and np.allclose(a[2:], ax6[2:]) and (a[:2] * m[:2]).sum() == pytest.approx(np.dot(ax6[:2], m[:2]))
    a, n = _share(ax6, m, fz, f, [0, 1, 0, 0])
    assert n == 0 and np.allclose(a, ax6)



def test_torque_share_tolerates_a_wheel_torque_gain_error():
    """Brake torque comes from pressure x pad friction: one wheel's signal 10 % off on a uniform road is
    no friction difference (tol 0.1: nothing moves); split friction still moves the forces, each wheel's
    within tol |f_i| (plus the re-centring) of its own torque force."""
    m = [420.0, 410.0, 380.0, 390.0]
    fz = [4800.0, 4700.0, 3100.0, 3200.0]
    c = -0.5
    ax6 = [c * z / mi for z, mi in zip(fz, m, strict=False)]
    f = [c * z for z in fz]
    f[1] *= 1.1
    a, n = _share(ax6, m, fz, f, [1, 1, 1, 1], tol=0.1)
    assert n == 4 and np.allclose(a, ax6)
    a0, _ = _share(ax6, m, fz, f, [1, 1, 1, 1], tol=0.0)
    assert not np.allclose(a0, ax6)  # without the tolerance the error reads as a difference
    f = [-3000.0, -700.0, -1500.0, -600.0]
    k = sum(f) / sum(fz)
    ax6 = [k * z / mi for z, mi in zip(fz, m, strict=False)]
    a, _ = _share(ax6, m, fz, f, [1, 1, 1, 1], tol=0.05)
    F = a * np.array(m)
    assert F.sum() == pytest.approx(sum(f))
    assert np.all(np.abs(F - f) <= 0.05 * np.abs(f) + 0.05 * max(abs(v) for v in f))
    assert F[0] < F[1] - 1500.0 and F[2] < F[3] - 600.0  # the high side still carries more


def test_torque_share_refuses_torques_that_disagree_with_the_6dof_total():
    """A profile that maps a brake pressure as drive torque (sign) or N m as kN m (scale) would invert or
    blow up the wheels' differences: the torques' total must agree with the 6-DoF force."""
    m = [420.0, 410.0, 380.0, 390.0]
    fz = [4800.0, 4700.0, 3100.0, 3200.0]
    f = [-3000.0, -700.0, -1500.0, -600.0]
    k = sum(f) / sum(fz)
    ax6 = [k * z / mi for z, mi in zip(fz, m, strict=False)]
    assert _share(ax6, m, fz, f, [1, 1, 1, 1])[1] == 4
    for bad in ([-v for v in f], [3.0 * v for v in f]):
        a, n = _share(ax6, m, fz, bad, [1, 1, 1, 1])
        assert n == -1 and np.allclose(a, ax6)
    # cruising: the torques carry drag and rolling resistance the accelerometer does not see (floor 0.2 x load)
    a, n = _share([0.0] * 4, m, fz, [100.0, 100.0, 100.0, 100.0], [1, 1, 1, 1])
    assert n == 4


def test_torque_share_uncertainty_covers_gain_errors_up_to_the_tolerance():
    """Random split roads (utilisation 0.1-1.0 per wheel) and torque gain errors up to +-tol on every wheel:
    each shared wheel's force stays within the uncertainty the lower bound subtracts; nothing moved (a
    uniform road): no uncertainty."""
    m = np.array([420.0, 410.0, 380.0, 390.0])
    fz = np.array([4800.0, 4700.0, 3100.0, 3200.0])
    rng = np.random.default_rng(0)
    tol = 0.05
    checked = 0
    for _ in range(500):
        f_true = -rng.uniform(0.1, 1.0, 4) * fz
        ax6 = f_true.sum() / fz.sum() * fz / m
        a, unc = ax6.copy(), np.zeros(4)
        torque_share(a, m, fz, f_true * (1 + rng.uniform(-tol, tol, 4)), np.ones(4), tol, 1.0, 0.2, np.zeros(4), unc)
        if unc.max() > 0:
            checked += 1
            assert np.all(np.abs(a * m - f_true) <= unc)
    assert checked > 400
    a, unc = ax6.copy(), np.zeros(4)
    torque_share(a, m, fz, -0.5 * fz, np.ones(4), tol, 1.0, 0.2, np.zeros(4), unc)
    assert np.all(unc == 0.0)


def _roll(ax, m, fz, kap, on, driven=2, k_free=0.003, ratio=3.0, c_max=40.0, f_rr=0.0):
    a = np.array(ax, float)
    unc = np.full(4, np.nan)
    n = roll_share(a, np.array(m, float), np.array(fz, float), np.array(kap, float), np.array(on, float), driven,
                   k_free, ratio, c_max, f_rr, unc)
    ref, n_ref, unc_ref = R.roll_share(ax, m, fz, kap, on, driven, k_free, ratio, c_max, f_rr)
    assert n == n_ref and np.allclose(a, ref, rtol=1e-12, atol=1e-12)
    assert np.allclose(unc, unc_ref, rtol=1e-12, atol=1e-12)
    return a, n, unc


M4 = [400.0, 400.0, 300.0, 300.0]
FZ4 = [4000.0, 4000.0, 3000.0, 3000.0]


def test_roll_share_leaves_the_rolling_wheels_their_rolling_resistance_and_the_driven_ones_overcome_it():
    # pulling away at 1 m/s^2 (1400 N over the set), rolling resistance 0.012: each front carries -48 N, the
    # rears 1400 + 96 N between them by load; the body's net force is kept
    a, n, unc = _roll([1.0] * 4, M4, FZ4, [0.001, -0.0005, 0.06, 0.06], [1, 1, 1, 1], f_rr=0.012)
    assert n == 2
    assert a[0] * M4[0] == pytest.approx(-48.0) and a[1] * M4[1] == pytest.approx(-48.0)
    assert a[2] * M4[2] == pytest.approx(748.0) and a[3] * M4[3] == pytest.approx(748.0)
    assert sum(a[i] * M4[i] for i in range(4)) == pytest.approx(1400.0)
    # each rear gained 448 N; what the fronts may hide is (40 x 0.003 + 0.012) x 8000 N = 1056 N, half per rear
    assert unc[2] == pytest.approx(448.0) and unc[3] == pytest.approx(448.0) and unc[0] == 0.0
    a, _, unc = _roll([3.0] * 4, M4, FZ4, [0.001, -0.0005, 0.06, 0.06], [1, 1, 1, 1], f_rr=0.012)
    assert unc[2] == pytest.approx(528.0)  # 4200 N: each rear gained 1248 N, capped at 1056 / 2
    # a front-driven car: the rears roll, each carrying 0.012 x 3000 N backwards
    a, n, _ = _roll([1.0] * 4, M4, FZ4, [0.06, 0.06, 0.001, 0.0], [1, 1, 1, 1], driven=1, f_rr=0.012)
    assert n == 2 and a[2] * M4[2] == pytest.approx(-36.0) and a[0] * M4[0] == pytest.approx(736.0)


def test_roll_share_gives_a_rear_driven_cars_force_to_the_slipping_rears():
    # pulling away at 2 m/s^2 on every corner (the load share): fronts roll (kappa 0.001), rears slip 6 %
    a, n, unc = _roll([2.0] * 4, M4, FZ4, [0.001, -0.0005, 0.06, 0.06], [1, 1, 1, 1])
    total = 2.0 * sum(M4)
    assert n == 2
    assert a[0] == 0.0 and a[1] == 0.0
    assert a[2] * M4[2] == pytest.approx(total / 2) and a[3] * M4[3] == pytest.approx(total / 2)
    assert sum(a[i] * M4[i] for i in range(4)) == pytest.approx(total)  # the body's force is kept
    # the worst case inside the band: the fronts did drive, at c_max x k_free of their load each (0.12 x 4000 N);
    # the rears' lower-bound force (what they were given less the uncertainty) stays at or below what they gave
    hidden = 40.0 * 0.003 * 4000.0
    true_rear = (total - 2 * hidden) / 2
    assert a[2] * M4[2] - unc[2] <= true_rear + 1e-9 and unc[0] == 0.0 and unc[1] == 0.0
    # ... and never more uncertainty than a wheel gained: at a gentle 0.2 m/s^2 each rear gained 80 N
    a, _, unc = _roll([0.2] * 4, M4, FZ4, [0.001, -0.0005, 0.06, 0.06], [1, 1, 1, 1])
    assert unc[2] <= a[2] * M4[2] - 0.2 * M4[2] + 1e-9 and a[2] * M4[2] - unc[2] >= 0.2 * M4[2] - 1e-9


@pytest.mark.parametrize("ax, kap, on, driven, why", [
    ([-2.0] * 4, [0.001, 0.001, -0.06, -0.06], [1, 1, 1, 1], 2, "braking: left to the load share"),
    ([2.0] * 4, [0.001, 0.01, 0.06, 0.06], [1, 1, 1, 1], 2, "a front wheel neither rolling nor clearly driven"),
    ([2.0] * 4, [0.001, 0.001, 0.06, 0.001], [1, 1, 1, 1], 2, "a driven wheel in the band (three rolling)"),
    ([2.0] * 4, [0.001, 0.06, 0.001, 0.06], [1, 1, 1, 1], 2, "a diagonal pair rolling"),
    ([2.0] * 4, [0.001, 0.001, 0.06, math.nan], [1, 1, 1, 1], 2, "a slip not known"),
    ([2.0] * 4, [0.001, 0.001, -0.06, -0.06], [1, 1, 1, 1], 2, "slipping backwards in traction"),
    ([2.0] * 4, [0.001, 0.001, 0.06, 0.06], [1, 0, 1, 1], 2, "a rolling wheel not in the set"),
    ([2.0] * 4, [0.001, 0.001, 0.06, 0.06], [1, 1, 1, 1], 0, "all-wheel drive or not known"),
    ([2.0] * 4, [0.001, 0.001, 0.06, 0.06], [1, 1, 1, 1], 1, "the rears slip, but the car drives the fronts"),
])
def test_roll_share_changes_nothing_without_clear_evidence(ax, kap, on, driven, why):
    a, n, unc = _roll(ax, M4, FZ4, kap, on, driven)
    assert n == 0, why
    assert np.array_equal(a, np.array(ax, float)), why
    assert np.all(unc == 0.0), why


def test_roll_share_front_driven_and_the_speed_band():
    # a front-driven car: the rears roll within the band, the fronts take the force by load
    a, n, _ = _roll([1.0] * 4, M4, FZ4, [0.05, 0.04, 0.002, 0.0], [1, 1, 1, 1], driven=1)
    assert n == 2 and a[2] == 0.0 and a[3] == 0.0 and a[0] == pytest.approx(a[1])
    # a wider band (low speed: the observer's error over v_x) moves a 0.02 slip into "not clearly driven"
    _, n, _ = _roll([1.0] * 4, M4, FZ4, [0.02, 0.02, 0.002, 0.0], [1, 1, 1, 1], driven=1, k_free=0.01)
    assert n == 0
