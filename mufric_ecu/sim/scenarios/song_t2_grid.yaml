# Song et al. 2017, Table 2: the training grid (friction x steering-wheel angle x torque per wheel x initial
# speed), 5 s per run at 1 kHz as in the paper: 4 x 7 x 3 x 3 = 252 runs. Regenerate, do not commit.
name: song_t2
description: Song 2017 Table 2 training grid
duration_s: 5
seed: 2
initial: {speed_kmh: 25}
road: {mu: 0.2}
driver: {torque_per_wheel_nm: 125, steer_wheel_deg: 0, steer_ramp_s: 0.3, abs: false, tcs: false}
grid:
  road.mu: [0.2, 0.5, 0.7, 0.9]
  driver.steer_wheel_deg: [0, 90, -90, 210, -210, 360, -360]
  driver.torque_per_wheel_nm: [125, 300, 500]
  initial.speed_kmh: [25, 80, 125]
