# Split-friction braking: left wheels on dry asphalt, right wheels on ice-like 0.2, full brake with ABS
# from 80 km/h; the driver keeps the lane against the yaw moment toward the high-friction side.
name: split_mu_braking
description: split friction (left 0.9, right 0.2) ABS braking from 80 km/h
duration_s: 6
seed: 11
initial: {speed_kmh: 80, lead_in_s: 1}
road: {left: 0.9, right: 0.2}
driver: {brake_torque_nm: [[1.0, 0], [1.2, 6000]], abs: true}
