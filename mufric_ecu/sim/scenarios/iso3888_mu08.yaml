# ISO 3888-1 double lane change (centre line, sim/driver.py) at 70 km/h held by the speed controller,
# road friction 0.8; pure-pursuit path following.
name: iso3888_mu08
description: ISO 3888-1 double lane change at 70 km/h, friction 0.8
duration_s: 10
seed: 28
initial: {speed_kmh: 70, lead_in_s: 1}
road: {mu: 0.8}
driver: {speed_kmh: 70, path: iso3888_1}
