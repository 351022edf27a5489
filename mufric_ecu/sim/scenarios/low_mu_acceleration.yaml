# Full-throttle acceleration on a low-friction road (packed snow, 0.25) from 10 km/h, rear-wheel drive,
# traction control on (plant.slip_limit).
name: low_mu_acceleration
description: acceleration from 10 km/h on friction 0.25 with TCS
duration_s: 8
seed: 14
initial: {speed_kmh: 10, lead_in_s: 1}
road: {mu: 0.25}
driver: {drive_torque_nm: [[0.5, 0], [1.0, 2500]], tcs: true}
