# Song et al. 2017, Table 3, verification case 6: initial speed 60 km/h, steering-wheel angle 180 deg,
# torque 200 N m per wheel, road friction 0.2. The paper's torque, steering and speed are applied
# as given (open-loop torque on all four wheels); 10 s as in its Figs. 6-12. The steering is
# faded in over 0.3 s: a step at t = 0 would load the tires faster than a real tire builds force.
name: song_t3_6
description: Song 2017 Table 3 case 6 (60 km/h, 180 deg, 200 Nm/wheel, mu 0.2)
duration_s: 10
seed: 106
initial: {speed_kmh: 60, lead_in_s: 1}
road: {mu: 0.2}
driver: {torque_per_wheel_nm: 200, steer_wheel_deg: 180, steer_ramp_s: 0.3, abs: false, tcs: false}
