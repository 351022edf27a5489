# The native message set without the wheel torques (a gateway that sees no brake-pressure or drive-torque
# estimate): MUFRIC_IN only. The estimator shares the body's force among the corners by load instead.
name: native_no_torque
description: mufric native CAN FD inputs (MUFRIC_IN) at 1 kHz, no wheel torques
dbc: mufric.dbc
timeout_periods: 10
messages:
  MUFRIC_IN: {rate_hz: 1000}       # counter and E2E profile 5 from the DBC attributes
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
  torque_fl: absent
  torque_fr: absent
  torque_rl: absent
  torque_rr: absent
