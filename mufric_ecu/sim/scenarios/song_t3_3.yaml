# Song et al. 2017, Table 3, verification case 3: initial speed 87.1 km/h, steering-wheel angle 90 deg,
# torque 120 N m per wheel, road friction 0.4. The paper's torque, steering and speed are applied
# as given (open-loop torque on all four wheels); 10 s as in its Figs. 6-12. The steering is
# faded in over 0.3 s: a step at t = 0 would load the tires faster than a real tire builds force.
name: song_t3_3
description: Song 2017 Table 3 case 3 (87.1 km/h, 90 deg, 120 Nm/wheel, mu 0.4)
duration_s: 10
seed: 103
initial: {speed_kmh: 87.1, lead_in_s: 1}
road: {mu: 0.4}
driver: {torque_per_wheel_nm: 120, steer_wheel_deg: 90, steer_ramp_s: 0.3, abs: false, tcs: false}
