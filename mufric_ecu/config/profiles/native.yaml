# The product's own CAN FD message set (dbc/mufric.dbc), inputs at 1 kHz, E2E profile 5 on every message.
name: native
description: mufric native CAN FD inputs (MUFRIC_IN, MUFRIC_TORQUE) at 1 kHz
dbc: mufric.dbc
timeout_periods: 10
messages:
  MUFRIC_IN: {rate_hz: 1000}       # counter and E2E profile 5 from the DBC attributes
  MUFRIC_TORQUE: {rate_hz: 1000}
inputs:
  ax: {message: MUFRIC_IN, signal: Ax}
  ay: {message: MUFRIC_IN, signal: Ay}
  az: {message: MUFRIC_IN, signal: Az}
  roll_rate: {message: MUFRIC_IN, signal: RollRate}
  pitch_rate: {message: MUFRIC_IN, signal: PitchRate}
  yaw_rate: {message: MUFRIC_IN, signal: YawRate}
  w_fl: {message: MUFRIC_IN, signal: WheelSpeed_FL}
  w_fr: {message: MUFRIC_IN, signal: WheelSpeed_FR}
  w_rl: {message: MUFRIC_IN, signal: WheelSpeed_RL}
  w_rr: {message: MUFRIC_IN, signal: WheelSpeed_RR}
  steer_wheel_deg: {message: MUFRIC_IN, signal: SteerWheelAngle}
  steer_wheel_rate_degps: {message: MUFRIC_IN, signal: SteerWheelRate}
  torque_fl: {message: MUFRIC_TORQUE, signal: Torque_FL}
  torque_fr: {message: MUFRIC_TORQUE, signal: Torque_FR}
  torque_rl: {message: MUFRIC_TORQUE, signal: Torque_RL}
  torque_rr: {message: MUFRIC_TORQUE, signal: Torque_RR}
