# Steady cornering on a low-friction road (packed snow, 0.3) at 50 km/h with the in-tire accelerometer
# modules fitted (Hong et al.): the tires work near their limit, where the in-tire source answers. The
# eval of this fixture with and without the source shows what it adds to the vehicle-sensor fusion.
name: tire_cornering_mu03
description: 50 km/h steady cornering (steering wheel 32 deg) on friction 0.3, in-tire sensors fitted
duration_s: 12
seed: 211
initial: {speed_kmh: 50, lead_in_s: 1}
road: {mu: 0.3}
driver: {speed_kmh: 50, steer_wheel_deg: 32, steer_ramp_s: 2.0}
sensors: {noise: true, tire: true}
