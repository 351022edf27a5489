"""The estimator's logical inputs: one slot each in the decoded value array.

Units are SI except where the name carries its unit (``steer_wheel_deg``).
"""

from typing import NamedTuple


class InputDef(NamedTuple):
    name: str
    unit: str  # target unit after conversion
    kind: str  # conversion family: accel, rate, wheel, angle, angle_rate, torque
    required: bool
    description: str


# Plausibility limits |value| <= limit per conversion family (beyond: the value counts as missing).
# 50 m/s^2 is five times a passenger car's grip; 6 rad/s yaw is a fast spin; 400 rad/s is 480 km/h
# on a 0.33 m wheel; 1080 deg is three steering-wheel turns.
LIMITS = {"accel": 50.0, "rate": 6.0, "wheel": 400.0, "angle": 1080.0, "angle_rate": 3000.0, "torque": 10000.0}


INPUTS = (
    InputDef("ax", "m/s^2", "accel", True, "IMU specific force x (forward)"),
    InputDef("ay", "m/s^2", "accel", True, "IMU specific force y (left)"),
    InputDef("az", "m/s^2", "accel", False, "IMU specific force z (up), about +9.81 at rest"),
    InputDef("roll_rate", "rad/s", "rate", False, "roll rate about x"),
    InputDef("pitch_rate", "rad/s", "rate", False, "pitch rate about y"),
    InputDef("yaw_rate", "rad/s", "rate", True, "yaw rate about z, positive left"),
    InputDef("w_fl", "rad/s", "wheel", True, "wheel angular speed front left"),
    InputDef("w_fr", "rad/s", "wheel", True, "wheel angular speed front right"),
    InputDef("w_rl", "rad/s", "wheel", True, "wheel angular speed rear left"),
    InputDef("w_rr", "rad/s", "wheel", True, "wheel angular speed rear right"),
    InputDef("steer_wheel_deg", "deg", "angle", False, "steering-wheel angle, positive left"),
    InputDef("steer_wheel_rate_degps", "deg/s", "angle_rate", False, "steering-wheel rate, positive left"),
    InputDef("torque_fl", "Nm", "torque", False, "drive(+)/brake(-) torque front left"),
    InputDef("torque_fr", "Nm", "torque", False, "drive(+)/brake(-) torque front right"),
    InputDef("torque_rl", "Nm", "torque", False, "drive(+)/brake(-) torque rear left"),
    InputDef("torque_rr", "Nm", "torque", False, "drive(+)/brake(-) torque rear right"),
)
INPUT_NAMES = tuple(d.name for d in INPUTS)
N_INPUTS = len(INPUTS)
(IN_AX, IN_AY, IN_AZ, IN_ROLL_RATE, IN_PITCH_RATE, IN_YAW_RATE, IN_W_FL, IN_W_FR, IN_W_RL, IN_W_RR,
 IN_STEER_DEG, IN_STEER_RATE, IN_TQ_FL, IN_TQ_FR, IN_TQ_RL, IN_TQ_RR) = range(N_INPUTS)
INPUT_INDEX = {n: i for i, n in enumerate(INPUT_NAMES)}
INPUT_LIMITS = tuple(LIMITS[d.kind] for d in INPUTS)
