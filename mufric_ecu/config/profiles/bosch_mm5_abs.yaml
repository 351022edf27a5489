# Bosch Motorsport ABS M5 + MM5.10 IMU (abs.dbc from the cantools test files).
# The set has no steering angle and no pitch rate: those inputs are absent and the estimator
# runs degraded without them. Wheel speeds are in m/s: converted to rad/s with the vehicle's rolling radius.
name: bosch_mm5_abs
description: Bosch ABS M5 wheel speeds with MM5.10 IMU, 100 Hz
dbc: abs.dbc
timeout_periods: 10
messages:
  MM5_10_TX1: {rate_hz: 100, counter: none}   # yaw rate, ay
  MM5_10_TX2: {rate_hz: 100, counter: none}   # roll rate, ax
  MM5_10_TX3: {rate_hz: 100, counter: none}   # az
  BREMSE_33: {rate_hz: 100, counter: none}    # four wheel speeds
inputs:
  ax: {message: MM5_10_TX2, signal: AX1}        # g
  ay: {message: MM5_10_TX1, signal: AY1}        # g
  az: {message: MM5_10_TX3, signal: AZ}         # g
  roll_rate: {message: MM5_10_TX2, signal: Roll_Rate}  # deg/s
  pitch_rate: absent
  yaw_rate: {message: MM5_10_TX1, signal: Yaw_Rate}    # deg/s
  w_fl: {message: BREMSE_33, signal: whlspeed_FL}      # m/s
  w_fr: {message: BREMSE_33, signal: whlspeed_FR}
  w_rl: {message: BREMSE_33, signal: whlspeed_RL}
  w_rr: {message: BREMSE_33, signal: whlspeed_RR}
  steer_wheel_deg: absent
  steer_wheel_rate_degps: absent
  torque_fl: absent
  torque_fr: absent
  torque_rl: absent
  torque_rr: absent
