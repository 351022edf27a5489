"""Sensor models: the plant's true logical inputs -> what the car's sensors report.

Per sensor: white noise (from a noise density, sampled at 1 kHz: sigma = density sqrt(500 Hz)), a
constant bias drawn per run, a random-walk bias drift, and quantisation. The values below are assumed,
of the order of automotive MEMS IMUs and ABS wheel-speed sensors; they are not from one data sheet.
Everything is drawn from one ``numpy.random.Generator`` seeded by the scenario, so a trace is reproducible.
The message rate a signal is sent at (1 kHz native, 100/50 Hz production profiles) is the profile's;
the trace writer samples these 1 kHz values at it.
"""

import numpy as np

from ..config.inputs import IN_AX, IN_AZ, IN_ROLL_RATE, IN_STEER_DEG, IN_STEER_RATE, IN_TQ_FL, IN_W_FL, IN_YAW_RATE

# (noise density per sqrt(Hz), bias sigma, bias random walk per sqrt(s), quantum) per family
SENSOR_SPEC = {
    "accel": (0.002, 0.05, 0.001, 0.001),     # m/s^2 (0.002 ~ 200 ug/sqrt(Hz))
    "gyro": (0.0003, 0.002, 0.0001, 1e-4),     # rad/s (0.002 ~ 0.11 deg/s)
    "wheel": (0.0015, 0.0, 0.0, 0.01),         # rad/s
    "steer": (0.002, 0.0, 0.0, 0.1),           # deg (steering-wheel angle)
}
FS_HZ = 1000.0


def apply_sensors(true_u: np.ndarray, seed: int, noise: bool = True, torque_gain=(1.0, 1.0, 1.0, 1.0)) -> np.ndarray:
    """Measured logical inputs (n x 16) from the true ones. Torques are commands: no noise, only
    ``torque_gain`` per wheel (a brake-pressure estimate's pad-friction error; 1 by default)."""
    u = true_u.copy()
    u[:, IN_TQ_FL:IN_TQ_FL + 4] *= np.asarray(torque_gain, dtype=np.float64)
    if not noise:
        return u
    rng = np.random.default_rng(seed)
    n = u.shape[0]
    groups = (("accel", range(IN_AX, IN_AZ + 1)), ("gyro", range(IN_ROLL_RATE, IN_YAW_RATE + 1)),
              ("wheel", range(IN_W_FL, IN_W_FL + 4)), ("steer", (IN_STEER_DEG,)))
    for fam, cols in groups:
        nd, b0, rw, q = SENSOR_SPEC[fam]
        for c in cols:
            white = rng.normal(0.0, nd * np.sqrt(FS_HZ / 2.0), n)
            bias = rng.normal(0.0, b0) if b0 else 0.0
            drift = np.cumsum(rng.normal(0.0, rw * np.sqrt(1.0 / FS_HZ), n)) if rw else 0.0
            u[:, c] = np.round((u[:, c] + white + bias + drift) / q) * q
    # the steering rate follows the measured angle (a sensor differentiates its own signal)
    u[1:, IN_STEER_RATE] = np.diff(u[:, IN_STEER_DEG]) * FS_HZ
    u[0, IN_STEER_RATE] = 0.0
    return u
