# BMW 320i, the project's default vehicle.
# Source of every value unless said otherwise: CommonRoad vehicle models, parameter set 2 (BMW 320i),
# file vehiclemodels/parameters_vehicle2.yaml of commonroad-vehicle-models 3.0.2 (PyPI), symbol in brackets.
name: bmw_320i
description: BMW 320i from CommonRoad vehicle parameter set 2
mass_kg: 1093.2952         # [m] total mass
sprung_mass_kg: 965.7108   # [m_s] sprung mass
unsprung_mass_kg:          # [m_uf], [m_ur] are per axle (63.792 kg); split equally per wheel
  fl: 31.8961
  fr: 31.8961
  rl: 31.8961
  rr: 31.8961
lf_m: 1.1562               # [a] CG to front axle
lr_m: 1.4227               # [b] CG to rear axle
track_front_m: 1.38684     # [T_f]
track_rear_m: 1.36398      # [T_r]
cg_height_m: 0.57487       # [h_cg]
rolling_radius_m: 0.344    # [R_w] effective wheel radius
# Not in CommonRoad: steering-wheel to road-wheel ratio. 16.0 is an assumed value typical of the
# 3 Series' standard (non-active) steering; replace with a measured one for a real car.
steering_ratio: 16.0
imu_position_m: [0.0, 0.0, 0.0]  # assumed at the CG (the simulator mounts its IMU here by default)
plant:
  # Simulator-only parameters (sim/params.py lists every key and its default, which is CommonRoad's
  # BMW 320i unless noted). Not in CommonRoad, assumed for a mid-size sedan: drag area c_d A (0.29 x 2.1 m^2)
  # and rolling resistance; the CommonRoad cross-check sets both to 0, as that model has neither.
  drag_area_m2: 0.61
  rolling_resistance: 0.012
  drivetrain: rwd
estimator:
  # Song network weights, trained for this file: `mufric-ecu train -o mufric_ecu/models/song_mlp_bmw_320i.json
  # --seed 5` (song_t2_grid, excited samples only; R and data hash in the model file's meta).
  model_file: song_mlp_bmw_320i.json
  # ARX suspension model (12) and eta_x (10) from `mufric-ecu identify` (unity static gain; validation
  # error as a share of the output's spread: fl 20 %, fr 19 %, rl 34 %, rr 33 %). eta_y: not identifiable
  # from the braking runs (no cornering), so the rigid-body load transfer of (8) from the geometry above
  # (estimation/config.py rigid_eta).
  # mufric-ecu identify: fit on sixdof_40kmh_braking, validated on sixdof_60kmh_braking; validation RMS fl 0.244, fr 0.231, rl 0.485, rr 0.474 m/s^2
  arx:
    fl: [-1.99345079, 0.993937224, 0.000121608841, 0.000243217682, 0.000121608841]
    fr: [-1.99587606, 0.996298712, 0.000105663033, 0.000211326065, 0.000105663033]
    rl: [-1.99033403, 0.99098329, 0.000162315841, 0.000324631682, 0.000162315841]
    rr: [-1.9922563, 0.992849525, 0.000148304997, 0.000296609993, 0.000148304997]
  eta_x: {fl: -0.442, fr: -0.445, rl: 0.483, rr: 0.479}
