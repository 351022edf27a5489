# 2017 Ford Fusion powertrain CAN (real logs in fixtures/real/ford_fusion_2017/).
# 0x91/0x92/0x217 from opendbc's ford_lincoln_base_pt.dbc; 0x76 from ford_fusion_2018_pt.dbc
# (the older file decodes 0x91/0x92 differently, so the base file is listed first and wins).
# Signs checked on the logs: lateral acceleration correlates positively with speed x yaw rate,
# steering angle with yaw rate, right-minus-left rear wheel speed with yaw rate (ISO 8855, left positive).
name: ford_fusion_2017
description: 2017 Ford Fusion, production 100 Hz IMU/wheel speeds and 50 Hz steering
dbc:
  - {file: ford_lincoln_base_pt.dbc, strict: false}
  - {file: ford_fusion_2018_pt.dbc, strict: false}
timeout_periods: 10
messages:
  # opendbc's DBC defaults every message to CAN FD (BA_DEF_DEF_ VFrameFormat); the car's HS-CAN is classic,
  # as the shared logs show: frame: classic on each.
  # 0x91, 0x92: 8-bit counters, +1 per frame; checksum 0xFF - sum of the other signals' raw bytes
  # (matches every frame of the four logs, see README "Ford Fusion")
  Yaw_Data_FD1: {rate_hz: 100, frame: classic, counter: VehRollYaw_No_Cnt, checksum: {signal: VehRollYawW_No_Cs, kind: ford_sum}}
  Accel_Data_FD1: {rate_hz: 100, frame: classic, counter: VehLatLongVert_No_Cnt,
                   checksum: {signal: VehLatLongVertA_No_Cs, kind: ford_sum}}
  # 0x217; no counter, no checksum. At standstill this car sends it at 1 Hz (a further log of the same
  # Fusion, issue 19): its zero speeds stay valid for timeout_periods of that rate
  WheelSpeed: {rate_hz: 100, standstill_rate_hz: 1, frame: classic, counter: none}
  # 0x76: its 4-bit counter (15) and its checksum are constant in every log: neither is used.
  Steering_Wheel_Data_CG1: {rate_hz: 50, frame: classic, counter: none}
inputs:
  ax: {message: Accel_Data_FD1, signal: VehLong2_A_Actl}
  ay: {message: Accel_Data_FD1, signal: VehLat2_A_Actl}
  az: {message: Accel_Data_FD1, signal: VehVert2_A_Actl}
  roll_rate: {message: Yaw_Data_FD1, signal: VehRol_W_Actl}
  pitch_rate: absent
  yaw_rate: {message: Yaw_Data_FD1, signal: VehYaw_W_Actl}
  w_fl: {message: WheelSpeed, signal: WhlFl_W_Meas}
  w_fr: {message: WheelSpeed, signal: WhlFr_W_Meas}
  w_rl: {message: WheelSpeed, signal: WhlRl_W_Meas}
  w_rr: {message: WheelSpeed, signal: WhlRr_W_Meas}
  # Relative to power-on: the calibrated signal (SteWhlRelCalib_An_Sns) is stuck in these logs.
  steer_wheel_deg: {message: Steering_Wheel_Data_CG1, signal: SteWhlRelInit_An_Sns, relative: true}
  steer_wheel_rate_degps: absent
  torque_fl: absent
  torque_fr: absent
  torque_rl: absent
  torque_rr: absent
