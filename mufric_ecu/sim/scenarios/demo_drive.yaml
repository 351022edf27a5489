# The demo's drive (mufric-ecu demo, part 1): a cruise on a dry road, a lane change, an ABS stop on dry
# asphalt, a stop that runs from dry asphalt onto a wet patch (the friction drop), and a pull-away from
# the wet patch onto ice (rear-wheel drive, traction control on).
name: demo_drive
description: dry cruise, lane change, ABS stops on dry and into a wet patch, pull-away onto ice
duration_s: 17
seed: 31
initial: {speed_kmh: 80, lead_in_s: 1}
road:
  along: distance
  mu: [[0, 0.9], [186, 0.9], [186, 0.5], [204, 0.5], [204, 0.15]]
driver:
  speed_kmh: [[0, 80], [6.5, 80], [6.6, 60], [17, 60]]
  brake_torque_nm: [[5.5, 0], [5.6, 6000], [6.4, 6000], [6.5, 0], [9.0, 0], [9.1, 6000], [10.2, 6000], [10.3, 0]]
  steer_sine: {amplitude_deg: 30, frequency_hz: 0.5, start_s: 3.0, cycles: 1}
  abs: true
  tcs: true
