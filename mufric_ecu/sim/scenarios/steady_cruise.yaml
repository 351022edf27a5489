# Steady cruising at 100 km/h, straight, on a good road: no excitation. An honest estimator says
# "not observable" here rather than guessing.
name: steady_cruise
description: 100 km/h straight cruise, friction 0.9 (no excitation)
duration_s: 20
seed: 13
initial: {speed_kmh: 100, lead_in_s: 1}
road: {mu: 0.9}
driver: {speed_kmh: 100}
