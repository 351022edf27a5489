# 2017 Ford Fusion (front-wheel drive sedan), the car of the shared CAN logs (fixtures/real/ford_fusion_2017/).
# Sources per value in the comments. "Assumed" marks values no public specification gives; they are
# the best available for this car, not measured on it.
name: ford_fusion_2017
description: 2017 Ford Fusion sedan, 2.5 L FWD, with the shared logs' production CAN
mass_kg: 1640             # Ford's published curb weight for the 2017 Fusion S/SE 2.5 L is about 1,565 kg (3,450 lb); + 75 kg driver
sprung_mass_kg: 1480      # assumed: mass minus the four unsprung corners below
unsprung_mass_kg:         # assumed: about 40 kg per corner (wheel, tire, brake, knuckle, half the links), typical for the class
  fl: 40
  fr: 40
  rl: 40
  rr: 40
lf_m: 1.14                # assumed: 60 % of the mass on the front axle (a typical FWD sedan split) of the 2.850 m wheelbase
lr_m: 1.71                # wheelbase 2,850 mm (112.2 in, Ford's published 2017 Fusion specification) minus lf_m
track_front_m: 1.58       # Ford's published front track of the 2013-2020 Fusion, about 62 in
track_rear_m: 1.58        # Ford's published rear track, about 62 in
cg_height_m: 0.55         # assumed: no published value; typical for a mid-size sedan
# Measured on the shared logs: the car's own ABS vehicle speed (0x415 Veh_V_ActlBrk) over the rear wheel
# speeds (0x217) gives 0.3248-0.3262 m in all four logs (235/50R17 tire, 0.333 m unloaded).
rolling_radius_m: 0.325
steering_ratio: 14.8      # assumed: the Fusion's electric power steering is quoted near 14.8:1 overall; not verified on the logs
imu_position_m: [0.0, 0.0, 0.0]   # unknown: the restraint-control module's IMU (0x91/0x92) is taken at the centre of mass
plant:
  # Simulator-only parameters; all assumed (no public data): inertias from the usual estimates
  # I_z ~ m l_F l_R, I_x (sprung) ~ 0.1 m_s (T/2)^2 x 4.4, I_y (sprung) ~ 0.9 m_s l_F l_R; springs for about 1.3 Hz
  # (front) and 1.4 Hz (rear) sprung ride frequencies; dampers at about 25 % of critical. Tire coefficients:
  # the BMW 320i set (sim/tire.py) for lack of this car's.
  drivetrain: fwd
  sprung_cg_height_m: 0.58
  yaw_inertia_kgm2: 3200
  roll_inertia_kgm2: 400
  pitch_inertia_kgm2: 2600
  spring_front_npm: 29600
  spring_rear_npm: 22800
  damper_front_nspm: 1850
  damper_rear_nspm: 1500
  aux_roll_front_nmprad: 12000
  aux_roll_rear_nmprad: 4000
  drag_area_m2: 0.66
  rolling_resistance: 0.012
estimator:
  # No trained network exists for this car yet: the same UNTRAINED placeholder as bmw_320i (never used).
  model_file: song_mlp_bmw_320i.PROVISIONAL-untrained.json
  # ARX (12): the provisional default, as for bmw_320i (no identification data for this car); eta (10):
  # not given, so the rigid-body load transfer of (8) from the geometry above.
