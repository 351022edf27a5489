"""Driver inputs sampled at 1 kHz from a scenario: steering, speed target, torques; reference paths."""

import math

import numpy as np

from .params import P_BRAKE_FRONT, P_DRIVE_FRONT, P_STEER_RATIO

# ISO 3888-1 double lane change, centre line as used here: 15 m entry, 30 m transition to a 3.5 m
# offset, 25 m side lane, 25 m transition back, 15 m exit; cosine transitions. Lane widths (which the
# standard ties to the car's width) are not modelled: the driver follows the centre line.
ISO3888_SECTIONS_M = (15.0, 30.0, 25.0, 25.0, 15.0)
ISO3888_OFFSET_M = 3.5


def iso3888_path(lead_in_m: float = 30.0, length_m: float = 2000.0):
    """(X, Y) of the lane-change centre line, starting ``lead_in_m`` ahead of the car."""
    s1, s2, s3, s4, _ = ISO3888_SECTIONS_M
    x = np.arange(0.0, length_m, 0.25)
    xr = x - lead_in_m
    y = np.zeros_like(x)
    a, b, c, d = s1, s1 + s2, s1 + s2 + s3, s1 + s2 + s3 + s4
    m = (xr >= a) & (xr < b)
    y[m] = ISO3888_OFFSET_M * 0.5 * (1 - np.cos(math.pi * (xr[m] - a) / s2))
    y[(xr >= b) & (xr < c)] = ISO3888_OFFSET_M
    m = (xr >= c) & (xr < d)
    y[m] = ISO3888_OFFSET_M * 0.5 * (1 + np.cos(math.pi * (xr[m] - c) / s4))
    return x, y


def driver_inputs(sc, p: np.ndarray):
    """(steer_rad, speed_ref_mps, drive_nm (n x 4), brake_nm (n x 4), path_x, path_y) of scenario ``sc``."""
    n = sc.n_samples
    t = np.arange(n) * 1e-3 - sc.lead_in_s  # the scenario's time: negative in the lead-in
    lead = t < 0.0
    sw = np.zeros(n)
    if sc.steer_wheel_deg is not None:
        sw = sc.steer_wheel_deg.sample(t)
        if sc.steer_ramp_s > 0:
            sw *= np.clip(t / sc.steer_ramp_s, 0.0, 1.0)
    elif sc.steer_sine is not None:
        amp, f, t0, cycles = sc.steer_sine
        m = (t >= t0) & (t <= t0 + cycles / f)
        sw[m] = amp * np.sin(2 * math.pi * f * (t[m] - t0))
    steer = np.radians(sw) / p[P_STEER_RATIO]
    steer[lead] = 0.0
    path_x, path_y = np.array([-1e6, 1e6]), np.array([0.0, 0.0])
    if sc.path is not None:
        steer[:] = np.nan
        path_x, path_y = iso3888_path()
        path_x = path_x + lead_in_distance_m(sc)
    elif sc.steer_wheel_deg is None and sc.steer_sine is None:
        steer[:] = np.nan  # no steering given: the driver keeps the lane (y = 0) by pure pursuit
    brake_total = sc.brake_torque_nm.sample(t) if sc.brake_torque_nm is not None else np.zeros(n)
    speed = sc.speed_kmh.sample(t) / 3.6 if sc.speed_kmh is not None else np.full(n, np.nan)
    speed[brake_total > 0] = np.nan
    drive = np.zeros((n, 4))
    if sc.torque_per_wheel_nm is not None:
        drive += sc.torque_per_wheel_nm.sample(t)[:, None]
    if sc.drive_torque_nm is not None:
        tot = sc.drive_torque_nm.sample(t)
        f = p[P_DRIVE_FRONT]
        drive += tot[:, None] * 0.5 * np.array([f, f, 1 - f, 1 - f])
    bf = p[P_BRAKE_FRONT]
    brake = brake_total[:, None] * 0.5 * np.array([bf, bf, 1 - bf, 1 - bf])
    drive[lead] = 0.0
    brake[lead] = 0.0
    speed[lead] = sc.speed0_kmh / 3.6  # the lead-in holds the initial speed
    return steer, speed, drive, brake, path_x, path_y


def lead_in_distance_m(sc) -> float:
    """How far the lead-in's speed-held cruise goes: distances of the road and the path count from its end."""
    return sc.speed0_kmh / 3.6 * sc.lead_in_s
