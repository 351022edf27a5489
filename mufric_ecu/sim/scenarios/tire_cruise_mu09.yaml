# Straight cruising at 60 km/h on dry asphalt with the in-tire modules: the only lateral force is the toe
# angle's (the paper's straight-driving case, Table 4), so the in-tire source must say NOT_OBSERVABLE and
# never add a confident value.
name: tire_cruise_mu09
description: 60 km/h straight on friction 0.9, in-tire sensors fitted (no excitation)
duration_s: 8
seed: 212
initial: {speed_kmh: 60, lead_in_s: 1}
road: {mu: 0.9}
driver: {speed_kmh: 60}
sensors: {noise: true, tire: true}
