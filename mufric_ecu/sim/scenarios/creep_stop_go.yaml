# Low speed (issue 19): the trace starts with the car already rolling at 12 km/h (a service restarted on the
# move), creeping with the steering wheel turning through +-18 deg, a stop, a standstill and a pull-away
# while still steering.
name: creep_stop_go
description: rolling start at 12 km/h, creeping with +-18 deg steering, stop, standstill, pull-away
duration_s: 20
seed: 41
initial: {speed_kmh: 12}
road: {mu: 0.9}
driver:
  speed_kmh: [[0, 12], [8, 12], [10, 0], [13, 0], [16, 10], [20, 10]]
  steer_sine: {amplitude_deg: 18, frequency_hz: 0.25, start_s: 0.5, cycles: 4}
