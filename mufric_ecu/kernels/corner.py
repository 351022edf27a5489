"""Corner accelerations (6-DoF paper (2)-(3)), load transfer ((4), (8)-(10), (13), (9)) and
steering rotation (14). ISO 8855 signs throughout (the paper's (8) counts deceleration and
rightward acceleration positive; here a_x < 0 is braking and a_y > 0 a left turn)."""

import math

from ..jit import njit


@njit
def corner_accel(ax, ay, az, pd, qd, rd, r, vx, vy, xc, yc, coriolis_paper):
    """(alpha_x, alpha_y, alpha_z) at the sprung mass over a corner at (xc, yc) from the centre: the acceleration
    whose product with the corner's mass (9) is that corner's tire force.

    (2): alpha_z = z'' + y_c phi'' - x_c theta''  (FL: z'' - l_F theta'' + l_W/2 phi'').
    (3): alpha_x = x'' - y_c psi'',  alpha_y = y'' + x_c psi'', with x'', y'' the IMU's inertial acceleration.
    The corner's own inertial acceleration has the rigid body's centripetal part -r^2 (x_c, y_c) as well, but no
    tire carries it: the body's structure does (it sums to zero over the corners), and credited to the tires it read
    0.036 of the load at 0.5 rad/s and 0.14 at 1 rad/s (the fronts braking, the rears driving; randomised
    calibration split: false highs 6 -> 4 without it). With ``coriolis_paper`` the printed velocity x yaw-rate
    terms of (3) are used (x'' + y' psi', y'' - x' psi'): they belong to an input that is the derivative of
    body-frame velocity, and on IMU input they would cancel a_y's centripetal part (steady cornering would read
    mu_y = 0).
    """
    azc = az + yc * pd - xc * qd
    if coriolis_paper:
        return ax - yc * rd + vy * r, ay + xc * rd - vx * r, azc
    return ax - yc * rd, ay + xc * rd, azc


@njit
def load_transfer(ax, ay, m, h, L, lw, enabled):
    """Per-corner normal load change (FL, FR, RL, RR) from (4) and (8), ISO signs:
    W_x = m a_x h / L, W_y = m a_y h / l_W; braking loads the front, a left turn the right."""
    if not enabled:
        return 0.0, 0.0, 0.0, 0.0
    wx = m * ax * h / L
    wy = m * ay * h / lw
    return 0.5 * (-wx - wy), 0.5 * (-wx + wy), 0.5 * (wx - wy), 0.5 * (wx + wy)


@njit
def effective_planar(alpha_x, alpha_y, a_z_eff, m_corner, dF, g, fz_min):
    """(9) with (13): the planar sprung accelerations scaled by F_z / (F_z - dF), where
    F_z = m (a_z_eff + g) is the effective normal force and dF the load-transfer share.
    Returns (alpha_x_eff, alpha_y_eff, F_z, ok); ok is False for an unloaded wheel."""
    fz = m_corner * (a_z_eff + g)
    den = fz - dF
    if not (den > fz_min) or not (fz > fz_min):
        return alpha_x, alpha_y, fz, False
    f = fz / den
    return alpha_x * f, alpha_y * f, fz, True


@njit
def steer_rotate(x, y, delta):
    """(14): planar accelerations into the wheel frame, rotated by the steering angle."""
    return steer_rotate_cs(x, y, math.cos(delta), math.sin(delta))


@njit
def steer_rotate_cs(x, y, c, s):
    """``steer_rotate`` given c = cos(delta), s = sin(delta)."""
    return c * x + s * y, -s * x + c * y


@njit
def wheel_torque_force(torque, w_dot, R, J):
    """A wheel's own longitudinal road force from its spin balance J w' = T - F_x R: F_x = (T - J w') / R
    (T drive + / brake -, N m; w' rad/s^2). Not a 6-DoF paper quantity: its (9)/(13) share an axle's
    force between the wheels by load, which on split friction credits the low side with the axle's mean."""
    return (torque - J * w_dot) / R


@njit
def torque_share(ax_w, m_c, fz, f_tq, on, tol, sum_tol, sum_floor, c, unc):
    """Share the 6-DoF force among the wheels whose own torque forces ``f_tq`` are known (``on``), in place.

    (9)/(13)-(14) give each corner the body's acceleration in proportion to its load, so a wheel on lower
    friction than the others is credited with their grip (split friction: the 0.2 side read 0.38). For the
    set S of wheels with ``on``, each wheel's departure from the load share, c_i = f_i - (F_z,i / sum_S F_z)
    sum_S f, is added to its 6-DoF force: the set's total stays the paper's (a torque error common to all
    wheels cancels), the differences come from the torques, and on a uniform road (f proportional to F_z)
    nothing changes. A wheel torque reported from brake pressure carries the pads' friction error, which
    differs between wheels: each c_i first shrinks by ``tol`` |f_i| toward 0 (a 15 % side-to-side error read
    as a difference put the 0.3 side of a uniform stop 0.1 high), and the shrunk departures are re-centred
    to sum to 0 by load. The torques must tell the set's total as the 6-DoF method does, within ``sum_tol``
    times the larger of that total and ``sum_floor`` times the set's load (the torques also carry drag,
    rolling resistance and cornering drag, which the accelerometer does not: up to 0.12 of the load apart
    on the fixtures): a sign convention or scaling that disagrees (a brake pressure mapped as drive torque)
    would invert the differences; then nothing is changed and -1 returned. ``unc`` (4,) receives each
    wheel's force uncertainty where the share moved anything (0 elsewhere), 2 tol (|f_i| + F_z,i / sum_S F_z
    sum_S |f|) (N): the shrink plus gain errors up to ``tol`` on every wheel (random trials: the force
    error reached 1.5 x the single-tol term, 0.78 x this); the lower bound carries it.
    ax_w, fz, f_tq (4,): wheel-frame accelerations (m/s^2), normal forces (N), torque forces (N); m_c (4,):
    corner masses; c (4,): scratch; unc (4,): out. Returns the number of wheels shared (0: fewer than 2, nothing
    changed; -1: implausible torques, nothing changed)."""
    n = 0
    fz_s = 0.0
    f_s = 0.0
    abs_s = 0.0
    for i in range(4):
        unc[i] = 0.0
        if on[i] != 0.0:
            n += 1
            fz_s += fz[i]
            f_s += f_tq[i]
            abs_s += abs(f_tq[i])
    if n < 2 or not (fz_s > 0.0):
        return 0
    f6_s = 0.0
    for i in range(4):
        if on[i] != 0.0:
            f6_s += m_c[i] * ax_w[i]
    if not (abs(f_s - f6_s) <= sum_tol * max(abs(f6_s), sum_floor * fz_s)):
        return -1
    c_s = 0.0
    moved = False
    for i in range(4):
        c[i] = 0.0
        if on[i] != 0.0:
            d = f_tq[i] - fz[i] / fz_s * f_s
            shrink = tol * abs(f_tq[i])
            c[i] = d - shrink if d > shrink else (d + shrink if d < -shrink else 0.0)
            c_s += c[i]
            moved = moved or c[i] != 0.0
    for i in range(4):
        if on[i] != 0.0:
            ax_w[i] += (c[i] - fz[i] / fz_s * c_s) / m_c[i]
            if moved:
                unc[i] = 2.0 * tol * (abs(f_tq[i]) + fz[i] / fz_s * abs_s)
    return n


@njit
def roll_share(ax_w, m_c, fz, kappa, on, driven, k_free, ratio, c_max, f_rr, unc):
    """Without wheel torques: in traction, a free-rolling axle carries no drive force, in place (beyond the papers).

    (9)/(13)-(14) give every corner the body's acceleration by load: pulling away on a rear-driven car the rears were
    credited with their load share of the force, about half of what they gave, and the front wheels with the rest,
    which they did not give (randomised suite: the rears' utilisation read 0.18 on a tire using 0.40 of its load,
    their estimate the same). ``driven``: the axle the car drives (1 front, 2 rear; 0: not known or all wheels -
    nothing changes: an all-wheel drive's less-slipping axle is the velocity observer's reference, reads no slip and
    would pass for rolling). When the set ``on`` drives forward (its 6-DoF force sum_on m a_x > 0), both wheels of
    the other axle are in the set and turn with the car (|kappa| <= ``k_free``; what they carry, a few hundredths of
    their load) and every driven wheel in the set slips forward by at least ``ratio`` k_free, the set's force goes to
    the driven wheels by load, and each rolling wheel carries its rolling resistance, -``f_rr`` F_z, which the driven
    ones overcome as well: the accelerometer sees only the net force (calibration seed 65, pulling away at 1.1 m/s^2
    without torques: with f_rr 0 the rears' utilisation read 0.040 low at the median and the fronts' 0.018, with
    0.012 they read 0.030 and 0.008 low; the plant's tires carry 0.012 of their load, and its drag).
    Braking is left to the load share: every wheel brakes. A rolling wheel may still carry a little drive force
    inside the band (an all-wheel drive's coupling, drag): at most ``c_max`` k_free of its load, a slip stiffness per
    unit load c_max - and the velocity reference follows the rolling wheels, so their own slip cannot tell. ``unc``
    (4,) receives that force, and the rolling resistance assumed of the rolling wheels (they may carry none), shared
    by load among the driven wheels, at most what each gained (N; 0 elsewhere): the fusion takes it off their lower
    bounds. kappa (4,): the wheels' slip ratios (NaN: not known, the set then changes nothing). Returns the number
    of wheels the force went to (0: nothing changed)."""
    for i in range(4):
        unc[i] = 0.0
    if driven != 1 and driven != 2:
        return 0
    r0 = 2 if driven == 1 else 0  # the rolling axle's first wheel
    d0 = 2 - r0
    if on[r0] == 0.0 or on[r0 + 1] == 0.0 or not (abs(kappa[r0]) <= k_free and abs(kappa[r0 + 1]) <= k_free):
        return 0
    f_s = 0.0
    fz_d = 0.0
    n_drive = 0
    for i in range(4):
        if on[i] != 0.0:
            f_s += m_c[i] * ax_w[i]
    for i in range(d0, d0 + 2):
        if on[i] != 0.0:
            if not (kappa[i] >= ratio * k_free):
                return 0
            n_drive += 1
            fz_d += fz[i]
    if not (f_s > 0.0) or n_drive < 1 or not (fz_d > 0.0):
        return 0
    fz_f = fz[r0] + fz[r0 + 1]
    for i in range(4):
        if on[i] != 0.0:
            drive = i >= d0 and i < d0 + 2
            # a rolling wheel's force is its rolling resistance (f_rr per unit load), which the driven ones overcome
            f_new = (f_s + f_rr * fz_f) * fz[i] / fz_d if drive else -f_rr * fz[i]
            if drive:
                unc[i] = min(max(f_new - m_c[i] * ax_w[i], 0.0), (c_max * k_free + f_rr) * fz_f * fz[i] / fz_d)
            ax_w[i] = f_new / m_c[i]
    return n_drive
