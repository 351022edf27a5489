# ISO 3888-1 double lane change (centre line, sim/driver.py) at 50 km/h held by the speed controller,
# road friction 0.4; pure-pursuit path following.
name: iso3888_mu04
description: ISO 3888-1 double lane change at 50 km/h, friction 0.4
duration_s: 10
seed: 24
initial: {speed_kmh: 50, lead_in_s: 1}
road: {mu: 0.4}
driver: {speed_kmh: 50, path: iso3888_1}
