# 6-DoF acceleration paper, Sec. V: constant 60 km/h on dry asphalt, then an emergency stop at about 9.5 s
# (wheels locking: the paper saw longitudinal slips near 0.9, so no ABS). Dry asphalt: peak friction 1.0.
name: sixdof_60kmh_braking
description: 6-DoF paper run, 60 km/h then emergency braking, dry asphalt
duration_s: 12.5
seed: 60
initial: {speed_kmh: 60, lead_in_s: 1}
road: {mu: 1.0}
driver:
  speed_kmh: 60
  brake_torque_nm: [[9.5, 0], [9.7, 9000]]
  abs: false
