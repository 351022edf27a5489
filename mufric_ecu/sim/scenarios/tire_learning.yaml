name: tire_learning
description: "gentle speed changes 60-100 km/h on a dry straight road (the tire identification's normal driving; tests/kernels/test_tireid.py)"
duration_s: 60
seed: 7
initial: {speed_kmh: 60, lead_in_s: 1}
road:
  along: distance
  mu: [[0, 0.95]]
driver:
  speed_kmh: [[0, 60], [3, 60], [12, 100], [18, 100], [26, 60], [32, 60], [40, 95], [46, 95], [54, 60], [60, 60]]
