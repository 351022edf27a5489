"""From IMU specific force to kinematic accelerations at the centre of mass, attitude and biases.

ISO 8855 axes (x forward, y left, z up). The accelerometer measures specific force
f = a - g_vec; with roll phi (left side up positive) and pitch theta (nose down
positive) the gravity components are (see README, "IMU conventions"):

    f_x = a_x - g sin(theta),  f_y = a_y + g sin(phi) cos(theta),  f_z = a_z + g cos(phi) cos(theta)

so at rest f_z = +g. The 6-DoF paper's accelerations (2)-(4) are kinematic: a = f + gravity
terms, with a_z about 0 at rest (else the regressor a_z + g of (15) doubles).
"""

import math

from ..jit import njit


@njit
def gravity_remove(fx, fy, fz, phi, theta, g):
    """Kinematic accelerations (a_x, a_y, a_z) from specific force and attitude."""
    st = math.sin(theta)
    ct = math.cos(theta)
    return fx + g * st, fy - g * math.sin(phi) * ct, fz - g * math.cos(phi) * ct


@njit
def lever_arm_remove(ax, ay, az, p, q, r, pd, qd, rd, rx, ry, rz):
    """Acceleration at the centre of mass from the acceleration at the IMU, mounted at (rx, ry, rz)
    from it: a_cg = a_imu - w_dot x r - w x (w x r) (rigid body)."""
    # w_dot x r
    c1x = qd * rz - rd * ry
    c1y = rd * rx - pd * rz
    c1z = pd * ry - qd * rx
    # w x (w x r) = w (w . r) - r |w|^2
    wr = p * rx + q * ry + r * rz
    ww = p * p + q * q + r * r
    c2x = p * wr - rx * ww
    c2y = q * wr - ry * ww
    c2z = r * wr - rz * ww
    return ax - c1x - c2x, ay - c1y - c2y, az - c1z - c2z


@njit
def attitude_update(phi, theta, p, q, fx, fy, vx, vx_dot, r, g, dt, k_corr, correct):
    """Roll and pitch: integrated Euler rates of the body rates, pulled slowly toward the angles that explain
    the gravity seen in f_x, f_y given the kinematic accelerations known from the wheels
    (a_y about v_x r, a_x about dv_x/dt). ``k_corr`` = dt / tau; ``correct`` = 0 while that
    reference is unreliable (low speed with slip, missing inputs).

    The angle includes body roll/pitch on the suspension, road bank/grade and a static
    mounting misalignment: all of them leak gravity into f_x, f_y alike.
    """
    # Euler-angle rates from body rates (ZYX): in a turn the yaw rate shows on the rolled body's q axis,
    # and theta += q dt drifted by r sin(phi) (0.025 rad/s at 6.4 m/s^2, song_t3_1)
    sp = math.sin(phi)
    cp = math.cos(phi)
    phi_dot = p + math.tan(theta) * (q * sp + r * cp)
    theta = theta + (q * cp - r * sp) * dt
    phi = phi + phi_dot * dt
    if correct:
        ct = math.cos(theta)
        s_phi = (fy - vx * r) / (g * max(ct, 0.5))
        s_th = (vx_dot - fx) / g
        s_phi = min(max(s_phi, -0.5), 0.5)
        s_th = min(max(s_th, -0.5), 0.5)
        phi = phi + k_corr * (math.asin(s_phi) - phi)
        theta = theta + k_corr * (math.asin(s_th) - theta)
    return min(max(phi, -0.5), 0.5), min(max(theta, -0.5), 0.5)


@njit
def bias_update(bias, measured, expected, k):
    """First-order learning of a static bias: bias += k (measured - expected - bias)."""
    return bias + k * (measured - expected - bias)
