# Song et al. 2017, Table 3, verification case 7: initial speed 77.1 km/h, steering-wheel angle 90 deg,
# torque 150 N m per wheel, road friction 0.8 to 0.2 (the "docking road"; the paper gives no position of
# the joint: here at t = 5 s). The paper's torque, steering and speed are applied
# as given (open-loop torque on all four wheels); 10 s as in its Figs. 6-12. The steering is
# faded in over 0.3 s: a step at t = 0 would load the tires faster than a real tire builds force.
name: song_t3_7
description: Song 2017 Table 3 case 7 (77.1 km/h, 90 deg, 150 Nm/wheel, mu 0.8 to 0.2)
duration_s: 10
seed: 107
initial: {speed_kmh: 77.1, lead_in_s: 1}
road: {along: time, mu: [[0, 0.8], [5, 0.8], [5, 0.2]]}
driver: {torque_per_wheel_nm: 150, steer_wheel_deg: 90, steer_ramp_s: 0.3, abs: false, tcs: false}
