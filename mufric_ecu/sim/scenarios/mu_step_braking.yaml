# A friction step while braking: ABS braking from 100 km/h on 0.9 onto 0.3 at 45 m (each wheel meets the
# joint where it is: the fronts one wheelbase before the rears).
name: mu_step_braking
description: ABS braking from 100 km/h, friction 0.9 -> 0.3 at 45 m
duration_s: 7
seed: 12
initial: {speed_kmh: 100, lead_in_s: 1}
road: {along: distance, mu: [[0, 0.9], [45, 0.9], [45, 0.3]]}
driver: {brake_torque_nm: [[0.5, 0], [0.7, 6000]], abs: true}
