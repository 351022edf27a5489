"""The vehicle configuration's ``estimator:`` section: tunables of the estimation core.

Every tunable has a default, a valid range and a one-line source; a vehicle file
may override any of them. Values marked PROVISIONAL stand until the
identification / calibration tools fit them (README: "Provisional artefacts").
"""

import math
from dataclasses import dataclass, field

from ..errors import ConfigError
from ..resources import data_dir
from .discretize import arx2_from_second_order

CORNERS = ("fl", "fr", "rl", "rr")

# estimator.driven_axle: which axle the car drives, as roll_share's code (kernels/corner.py); an all-wheel drive or
# a car whose drivetrain is not given has none: its less-slipping axle is the velocity reference and passes for rolling
DRIVEN_AXLES = {"unknown": 0, "all": 0, "front": 1, "rear": 2}

# name: (default, lo, hi, source / meaning)
SCALARS = {
    "lpf_cutoff_hz": (50.0, 1.0, 400.0, "6-DoF paper, Sec. V-A: 50 Hz Butterworth on the 6-DoF signals"),
    "rate_diff_cutoff_hz": (15.0, 0.5, 400.0, "low-pass on differentiated gyro rates (angular accelerations)"),
    "forgetting_factor": (0.995, 0.9, 1.0, "RLS lambda (16); 0.995 at 1 kHz = 0.2 s memory"),
    "rls_p0": (0.01, 1e-6, 10.0, "RLS initial covariance"),
    "rls_p_max": (1.0, 1e-6, 100.0, "RLS covariance ceiling (against wind-up under forgetting)"),
    "phi_min_mps2": (2.0, 0.1, 9.0, "below this regressor (a_z + g) a wheel counts as unloaded: its RLS freezes"),
    "ge_gain_x": (0.002, 0.0, 0.02, "gradient estimator gamma_x (17); stable while gamma*(a_z+g)^2 < 2"),
    "ge_gain_y": (0.002, 0.0, 0.02, "gradient estimator gamma_y (17)"),
    "v_min_mps": (2.0, 0.1, 20.0, "below this speed slips are meaningless: slip-based methods stand down"),
    "tau_vx_s": (0.05, 0.001, 10.0, "velocity observer: correction time constant toward wheel speeds"),
    "tau_vx_slip_s": (5.0, 0.01, 100.0, "velocity observer: correction time constant while wheels slip"),
    "slip_tol": (0.04, 0.001, 0.5, "velocity observer: relative wheel/prediction mismatch counted as slip"),
    "vx_accel_tol_mps2": (0.3, 0.0, 20.0, "velocity observer: braking (driving), the wheels pull v_x down (up) at most "
                          "this much faster than a_x (accelerometer and attitude error allowance: the sensor model's "
                          "0.05 m/s^2 bias sigma and a pitch error of about 1.5 deg; an a_x error beyond it is not "
                          "corrected while braking). In ABS braking with every wheel at 5-13 % slip, 1.0 let the "
                          "wheels take v_x along within 0.6 s and the slips read 0.00-0.04 (randomised calibration "
                          "seed 8). Calibration split, 1.0 / 0.5 / 0.3 / 0.15: VALID share where excited 0.500 / "
                          "0.530 / 0.534 / 0.540, p95 error 0.320 / 0.320 / 0.311 / 0.310, false highs 4 / 5 / 7 / 6 "
                          "(the new ones a wheel's estimate held for 11-75 ms past a friction drop), false lows 15 at "
                          "each; split friction's p95 0.24 -> 0.31 at 0.3 (the high side's rear now seen saturated, "
                          "its lateral force shared by load). 0.15 is below what the sensor allows for, not chosen"),
    "tau_vy_s": (1.0, 0.01, 100.0, "calibrated (randomised suite, calibration split): lateral velocity's time "
                 "constant toward the single-track estimate, whose linear rear tire reads too little slip near the "
                 "limit; 0.3 / 1.0 / 1.5 / 3.0 s: excited VALID share 0.451 / 0.503 / 0.513 / 0.527, slip-angle p95 "
                 "7.6 / 6.6 / 6.0 / 5.6 deg, false highs 19 / 19 / 22 / 18, false lows 18 / 19 / 19 / 27, road row "
                 "false highs 4 / 1 / 1 / 1"),
    "radius_id": (0.0, 0.0, 1.0, "1: on a car whose driven_axle is front or rear, the rolling radius's ratio to "
                  "rolling_radius_m is learned from the yaw rate on the axle it does not drive (kernels/observer.py "
                  "radius_learn; within 0.9-1.1) and scales every wheel speed's v_x and slip. Off: it learns the "
                  "drawn radius to about 1 % in a bend, but alone it moved the calibration split little (VALID "
                  "share 0.546 -> 0.542, slip-angle p95 3.60 -> 3.48 deg) and the CommonRoad subset's VALID p95 error "
                  "0.272 -> 0.332 (docs/generalisation.md)"),
    "tau_vy_turn_s": (0.0, 0.0, 100.0, "v_y's time constant toward the linear-tire bound from |a_y| = vy_turn_ay_hi_g "
                      "g on (tau_vy_s up to vy_turn_ay_lo_g g, linear between; 0: off, tau_vy_s throughout). "
                      "Calibrated at 8 s (calibration split, 1 / 3 / 5 / 8 / 12 / 20 s: excited VALID share 0.546 / "
                      "0.558 / 0.568 / 0.576 / 0.582 / 0.586, slip-angle p95 3.60 / 3.08 / 2.72 / 2.54 / 2.59 / 2.74 "
                      "deg, false highs 7 / 7 / 6 / 6 / 6 / 6, false lows 12 / 13 / 13 / 13 / 13 / 13; 3 and 20 s with "
                      "the ramp at 0.15-0.4 g) and shipped off: held out, the integration's error after a sine steer "
                      "read as saturation at a low utilisation (CommonRoad test seed 3: all four wheels VALID at 0.07 "
                      "on a 0.68 road) and the test split's slip-angle p95 rose 3.23 -> 4.08 deg "
                      "(docs/generalisation.md)"),
    "vy_turn_ay_lo_g": (0.1, 0.0, 2.0, "see tau_vy_turn_s; the ramp 0.05-0.25 / 0.1-0.3 / 0.15-0.4 / 0.2-0.5 g at "
                        "8 s (calibration split): slip-angle p95 2.52 / 2.54 / 2.64 / 2.68 deg, excited VALID share "
                        "0.576 / 0.576 / 0.575 / 0.572"),
    "vy_turn_ay_hi_g": (0.3, 0.0, 2.0, "see vy_turn_ay_lo_g (above it)"),
    "vy_front_tol_rad": (0.02, 0.0, 1.0, "calibrated (randomised suite, calibration split): with a steering angle the "
                         "front axle's linear tire bounds v_y as the rear's does (a saturated axle runs at more slip "
                         "angle than its linear tire, so with nominal stiffness at least the tire's v_y lies on the "
                         "slip side of both; softer nominal values make it an anchor) - beyond this "
                         "slip-angle difference (the two stiffnesses' uncertainty); the front bound alone, 0.02 / "
                         "0.01 / 0: slip-angle p95 6.3 / 6.26 / 6.14 deg, false lows 16 / 18 / 18 (without it 6.6 "
                         "deg, 16)"),
    "tau_vy_drift_s": (3.3, 0.01, 100.0, "calibrated (calibration split): v_y's time constant toward the linear-model "
                       "bound while it lies on the slip side of it and the side-slip rate monitor reads above "
                       "vy_drift_rate_mps2 - the integration of a_y - v_x r then carries what the linear tires "
                       "cannot (a gradual spin); 3.3 / 10 s with the monitor at 1.0: slip-angle p95 5.2 / 4.9 deg, "
                       "false lows 15 / 20"),
    "vy_drift_rate_mps2": (1.0, 0.0, 20.0, "calibrated (calibration split): see tau_vy_drift_s; 0 / 1.0 / 2.0 m/s^2: "
                           "false lows 22 / 15 / 16, road row 5 / 1 / 2, slip-angle p95 4.9 / 5.2 / 5.8 deg"),
    "c_alpha_rear_n_per_rad": (80000.0, 1000.0, 1e6, "nominal rear-axle cornering stiffness (single-track vy)"),
    "c_kappa": (20.0, 1.0, 100.0, "nominal longitudinal slip stiffness per unit load, C_kappa/F_z"),
    "c_alpha": (15.0, 1.0, 100.0, "nominal cornering stiffness per unit load, C_alpha/F_z (1/rad)"),
    "c_kappa_rear_ratio": (1.0, 0.1, 10.0, "the rear tires' nominal slip stiffness over c_kappa (a car on other tires "
                           "at the rear; eval --stiffness-oracle's per-axle values)"),
    "c_alpha_rear_ratio": (1.0, 0.1, 10.0, "the rear tires' nominal cornering stiffness over c_alpha (the inversion's; "
                           "the v_y model's rear axle is c_alpha_rear_n_per_rad)"),
    "tau_att_s": (2.0, 0.05, 100.0, "roll/pitch complementary filter: correction time constant"),
    "att_align_s": (0.25, 0.0, 10.0, "start-up: roll/pitch from the gravity over a window this long in which the "
                    "wheels give the acceleration (not slipping, not sliding, |f_x| < 1.5 m/s^2); until then nothing "
                    "slip-based is observable and there is no lower bound; 0: no alignment (docs/estimator.md)"),
    "gyro_bias_max_radps": (0.0087, 0.0, 0.2, "the gyro biases before they are learned at standstill (0.5 deg/s, "
                            "an automotive MEMS spec over temperature); what is left of it, exp(-t_still / "
                            "tau_bias_s), widens the bounds by its attitude error and the slip angle's dead band"),
    "tau_steer_offset_s": (5.0, 0.1, 1000.0, "steering-wheel offset learning time constant (straight driving)"),
    "steer_offset_max_deg": (540.0, 0.0, 1800.0, "how far a steering angle relative to power-on (a profile's "
                             "relative: true) may be off before its offset is learned (540: 1.5 turns, half of "
                             "lock to lock); what is left, exp(-t_learned / tau_steer_offset_s), is the front "
                             "slip angles' uncertainty"),
    "tau_bias_s": (5.0, 0.1, 1000.0, "bias learning time constant (standstill / steady driving)"),
    "standstill_speed_mps": (0.1, 0.0, 2.0, "below this wheel speed the car counts as standing"),
    "kappa_dead": (0.01, 0.0, 0.2, "PROVISIONAL: slip-ratio uncertainty removed before the brush inversion"),
    "alpha_dead_rad": (0.02, 0.0, 0.2, "PROVISIONAL: slip-angle uncertainty (single-track v_y, steering offset)"),
    "vx_err_mps": (0.05, 0.0, 5.0, "the velocity observer's absolute error: the slip ratio's dead band is at least "
                   "this over v_x (kappa_dead's 0.01 from 5 m/s up, 0.025 at 2 m/s): 2 cm/s is 1 % slip at 2 m/s, "
                   "which a tiny utilisation inverts to a sliding tire"),
    "eps_min": (0.55, 0.0, 1.0, "calibrated: brush excitation (share of sliding slip) below which friction is not "
                "observable (0.6 before the torque share: split_mu_braking FL, ABS on 0.9, VALID 48 % of its excited "
                "time, 0.55: 99 %)"),
    "span_blend_util": (0.02, 0.001, 0.5, "the inversion takes the slips over the window of the utilisation it uses "
                        "(the paper's RLS, 0.2 s, where it is below the fast one, 0.1 s), blended over this much "
                        "difference of the two utilisations (calibrated: see docs/generalisation.md)"),
    "mu_lin_min": (0.04, 0.0, 1.0, "PROVISIONAL: minimum linear-model utilisation for the excitation to mean anything"),
    "rolling_resistance": (0.012, 0.0, 0.1, "the tires' rolling resistance coefficient (a passenger car tire's "
                           "0.010-0.015): in roll_share the rolling axle's wheels carry -f_r F_z each, and the driven "
                           "ones that too (randomised calibration split, traction runs: p95 error 0.29 -> 0.27, the "
                           "rest unchanged; the simulator's own value, no other measured)"),
    "mu_road_min": (0.05, 0.0, 0.5, "no road offers less friction (wet ice 0.05-0.1): a tire the slips call "
                    "saturated at a utilisation below this is the slips' error, and gives neither an estimate nor an "
                    "upper bound from them (calibration seed 115, a slalom: the fronts read saturated at 0.06-0.10 on "
                    "a 0.47 road while they used less than 0.05, "
                    "the utilisation falling faster than the side-slip estimate's slip angle). Set by that physics, "
                    "not by the split: calibration split 0 / 0.05 / 0.1 gave p95 error 0.328 / 0.320 / 0.311 and the "
                    "rest unchanged, but above 0.05 it would hide ice"),
    "mu_max": (1.3, 0.5, 3.0, "upper bound reported when nothing narrows it (dry asphalt peak about 1.2)"),
    "util_margin": (0.05, 0.0, 0.5, "calibrated: utilised friction minus this is the lower bound (noise)"),
    "hi_util_margin": (0.30, 0.0, 1.0, "calibrated: utilisation uncertainty added for the upper bound's inversion "
                       "(0.20 left the rear bounds of locked-wheel braking below the truth 13-20 % of the time)"),
    "hi_slip_rel_margin": (0.8, 0.0, 0.9, "calibrated: relative uncertainty of slip x stiffness for the upper bound "
                           "(the slips' error under ABS and in turns, tires up to 1.6 x softer than the nominal). "
                           "Randomised calibration split, 0.5 / 0.6 / 0.7 / 0.8: false lows 12 / 5 / 5 / 1 (at a rise "
                           "10 / 4 / 4 / 0), road row false lows 1 / 0 / 0 / 0, mean width 0.892 / 0.941 / 0.962 / "
                           "0.964, VALID share, p95 error and false highs unchanged"),
    "slide_peak_ratio": (1.45, 1.0, 3.0, "calibrated: peak / sliding friction at most (MF: 1.39 locked on 1.0)"),
    "sigma_past_peak": (0.2, 0.01, 1.0, "combined slip beyond which a tire is past its force peak (sliding)"),
    "sideslip_rate_max_mps2": (3.0, 0.5, 20.0, "|a_y - v_x r| (side-slip rate) above this: the car slides, the "
                               "single-track v_y and the attitude reference fail (slide_window_s; normal driving "
                               "stays below 1.9 on the verification fixtures, slides reach 6-15)"),
    "slide_yaw_rate_max_radps": (0.5, 0.0, 5.0, "calibrated: in a slide friction stays observable below this yaw "
                                 "rate (0 stops it in every slide). Beyond, the axle's lateral force shared by load "
                                 "credits the low side of a split road (randomised calibration seed 134, a split "
                                 "stop sliding out: 0.36 on 0.185); 0.5 / 0.7 / 1.0 rad/s gave false highs 4 / 8 / "
                                 "8 and VALID shares 0.501 / 0.509 / 0.513"),
    "slide_window_s": (2.0, 0.0, 30.0, "in a slide v_y integrates a_y - v_x r: observable for this long (an a_y error "
                       "of 0.2 m/s^2 is 0.4 m/s of v_y, 0.02 rad of slip angle at 20 m/s, alpha_dead_rad); also the "
                       "longest the side-slip rate alone holds the attitude correction off (att_sideslip_max_mps2)"),
    "att_sideslip_max_mps2": (0.5, 0.0, 20.0, "calibrated (calibration split): the roll/pitch correction (and the "
                              "vertical offset's learning) assume a_y = v_x r and wait, for at most slide_window_s, "
                              "while the side-slip-rate monitor reads above this (a sine steer's 2.4 m/s^2 pulled the "
                              "roll toward 14 deg and left it 3.4 deg off); 0.3 / 0.5 / 1.0 / 2.0 / off, before the "
                              "time limit: slip-angle p95 3.4 / 3.6 / 4.0 / 4.5 / 5.2 deg"),
    "tau_sideslip_s": (1.0, 0.01, 100.0, "side-slip rate monitor: peak hold decaying with this time constant"),
    "tau_bound_s": (0.2, 0.001, 10.0, "upper bound tightens through a low-pass of this time constant (no chatter)"),
    "bound_rise_per_s": (2.0, 0.1, 1000.0, "upper bound widens at most this fast (1/s): a one-cycle input difference "
                         "moves it by at most 0.002 at 1 kHz"),
    "tau_util_fast_s": (0.1, 0.005, 1.0, "fast utilisation RLS time constant: friction drops reach the bounds"),
    "tau_util_drop_s": (0.005, 0.001, 1.0, "friction-drop detector: low-pass of the instantaneous utilisation"),
    "util_drop_delta": (0.15, 0.01, 1.0, "friction-drop detector: the fast utilisation restarts from the "
                        "instantaneous one when that falls this far below it"),
    "drop_hold_s": (0.05, 0.0, 2.0, "after a friction drop on an excited wheel no wheel whose force is shared by "
                    "load is observed until the rear axle has crossed it (wheelbase / v_x) plus this: the 6-DoF "
                    "method shares the body's deceleration by load, so the front read the rears' grip "
                    "(mu_step_braking: 0.4 on 0.3 for 0.12 s); a torque-shared wheel, its own force, waits this "
                    "alone"),
    "excite_dwell_s": (0.02, 0.0, 2.0, "VALID only once the brush excitation has stood at eps_min this long: the fast "
                       "utilisation window (tau_util_fast_s) then holds no friction from before a friction step"),
    "split_slip_ratio": (1.3, 1.0, 100.0, "split friction across an axle: a wheel whose linear-model utilisation "
                         "(its slip) exceeds this times its partner's plus split_lin_margin is on the lower "
                         "friction; (9)/(13) give it the axle's force by load, more than it can give: no lower "
                         "bound, not observed"),
    "split_lin_margin": (0.1, 0.0, 10.0, "see split_slip_ratio (0.1: a slip difference of 0.005 at the nominal "
                         "stiffness 20)"),
    "split_yaw_deg": (0.12, 0.0, 10.0, "calibrated (randomised suite, calibration split; 0.08, 0.12, 0.2 gave 23 false "
                      "highs each, without it 98): split friction from the yaw "
                      "balance - braking or driving straight, a front-rear slip-angle difference delta - L r / v_x "
                      "beyond this (road-wheel degrees, plus the steering and yaw-rate offsets' uncertainty) is the "
                      "lateral forces holding the yaw moment of unequal left and right forces; without the wheel "
                      "torques no wheel's own force is known then (kernels/fusion.py yawsplit_update)"),
    "tau_split_yaw_s": (0.05, 0.001, 10.0, "low-pass of the yaw-balance detector's delta - L r / v_x"),
    "split_yaw_ax_min_mps2": (1.0, 0.0, 20.0, "the yaw-balance detector looks only while |a_x| is at least this"),
    "split_yaw_ay_max_mps2": (2.5, 0.0, 20.0, "calibrated (calibration split: 1.0 left 23 false highs, 2.5 18, 4.0 "
                              "18): ... and |a_y| at most this, the understeer's share STEER_KIN_ERR |a_y| added to "
                              "the thresholds (a strong split swerves the car at 1-2 m/s^2)"),
    "split_yaw_hold_s": (0.3, 0.0, 10.0, "the yaw-balance detector's verdict stands this long after it last saw "
                         "the imbalance (ABS cycles, a driver's counter-steer)"),
    "torque_share": (1.0, 0.0, 1.0, "1: with the per-wheel torque inputs, the 6-DoF force is shared between the "
                     "wheels by the differences of their own forces (T - J dw/dt) / R, not by load as (9)/(13) do "
                     "(split friction: the low side was credited with the axle's mean); 0: by load"),
    "roll_share": (1.0, 0.0, 1.0, "1: without wheel torques, on a car whose estimator.driven_axle is front or rear, "
                   "in traction with the other axle rolling (both wheels' |kappa| <= roll_free_slip, the driven ones "
                   "slipping forward by 3 x that) the 6-DoF force goes to the driven wheels by load, none to the "
                   "rolling ones (kernels/corner.py roll_share; the lower bound carries what the rolling axle may "
                   "hide inside its band); 0, or driven_axle all / unknown (the default): by load as (9)/(13)"),
    "roll_free_slip": (0.003, 0.0, 0.1, "a wheel whose slip ratio is within this (or the velocity observer's error "
                       "vx_err_mps over v_x, if larger) rolls freely (roll_share)"),
    "wheel_inertia_kgm2": (1.7, 0.0, 100.0, "spin inertia J of a wheel with its brake disc and drive shaft, for "
                           "(T - J dw/dt) / R (CommonRoad BMW 320i I_y_w)"),
    "torque_lock_ratio": (0.5, 0.0, 1.0, "a wheel turning slower than this share of v_x is locked: its brake torque is "
                          "not its road force, and its axle falls back to the load share"),
    "torque_rel_tol": (0.05, 0.0, 1.0, "relative error of a wheel torque signal (brake pressure x pad friction): a "
                       "wheel's departure from the load share shrinks by this share of its torque force first "
                       "(split_mu_braking FR/RR VALID and covered with 0.15; a 15 % left-right error without it: "
                       "mu_step_braking's 0.3 side 0.1 high for 0.6 s)"),
    "torque_sum_tol": (1.0, 0.05, 10.0, "the wheel torques are used only while their total force agrees with the 6-DoF "
                       "method's within this share of it (at least of 0.2 x the load: the torques carry drag and "
                       "rolling resistance too; the fixtures' mismatch reaches 0.59 of that): a wrong sign or scale "
                       "in the profile would invert the wheels' differences (fault F_TORQUE_IMPLAUSIBLE)"),
    "nn_weight": (0.5, 0.0, 1.0, "the share of Song's network in a wheel's estimate where it answers (a trained "
                  "model loaded; else 0)"),
    "nn_input_margin": (0.1, 0.0, 10.0, "Song's network answers only for inputs inside its training range widened by "
                        "this share of the half-range (normalised |x| <= 1 + margin): outside it extrapolates"),
    "steady_ratio": (2.0, 1.0, 100.0, "a wheel is off its force curve's steady state, neither observed nor bounded "
                     "by the inversion (a held value stays unless the tire refutes it), while its slip (linear-model "
                     "utilisation) is below its average over the utilisation window divided by this - a brake release: "
                     "the averaged slip still "
                     "reads saturated while the force is gone - or its utilisation (5 ms) above the window's times "
                     "this plus util_margin - a steering reversal: the utilisation lags through zero while the slip "
                     "angle has built up; either inversion reads a low friction (demo_drive)"),
    "peak_estimate": (1.0, 0.0, 1.0, "calibrated: 1: an excited wheel's estimate is at least the peak utilisation "
                      "it passed on the rising branch of its slip sweep in its excited episode (kernels/fusion.py "
                      "peak_track: past the force peak the inversion reads the sliding friction), where its force is "
                      "shared by load, not its own from the wheel torque; the lower bound stays the utilisation. "
                      "Randomised calibration split, against 0: VALID p95 error 0.328 -> 0.320 (0.335 -> 0.328 before "
                      "mu_road_min; braking 0.214 -> 0.17, seed 112's rear wheels 0.42 -> 0.11), false highs 4 -> 4. "
                      "Without the torque gate false "
                      "highs 4 -> 12 (seeds 46 and 62, a split road's low side, and bends with torques, seeds 85 and "
                      "123: the 5 ms force from a differentiated wheel speed over-reads; a gate on the lateral share "
                      "as well changed nothing)"),
    "torque_lateral_ratio": (0.6, 0.0, 1e6, "calibrated (randomised suite, calibration split): the wheel torques tell "
                             "an axle's wheels apart longitudinally, not laterally (its lateral force stays shared by "
                             "load): a torque-shared wheel whose lateral utilisation is above this times its "
                             "longitudinal one gets the split guards an unshared wheel has. 0.3 / 0.6 / 1.0 / off: "
                             "false highs 8 / 9 / 15 / 19, VALID share 0.464 / 0.478 / 0.484 / 0.503, p95 error "
                             "0.342 / 0.344 / 0.346 / 0.367 (split braking in a bend credited the low side with the "
                             "high side's lateral grip)"),
    "tire_id": (0.0, 0.0, 1.0, "1: on a car whose driven_axle is front or rear, the driven axle's slip stiffness "
                "is identified in gentle straight driving (kernels/tireid.py; c_kappa is its prior) and the inversion "
                "uses it; 0: c_kappa as given. Off by default: on the randomised calibration split (short excited "
                "runs on drawn roads, little gentle driving to learn from) it took the false highs 19 -> 20, the "
                "road row's 1 -> 2 and the VALID share 0.503 -> 0.497 (false lows 19 -> 17)"),
    "tire_id_prior_sd": (0.35, 0.01, 1.0, "the prior's standard deviation of an axle's slip stiffness relative to "
                         "c_kappa (the randomised suite draws 0.6-1.6 x)"),
    "tire_id_noise": (0.01, 1e-4, 1.0, "standard deviation of one 50 Hz sample of the axle-sum force per unit load "
                      "about the linear tire (wheel-speed quantisation, the 6-DoF force's noise, curvature)"),
    "tire_id_walk_per_h": (0.05, 0.0, 1.0, "how far an axle's stiffness may wander per hour of identification "
                           "(wear, temperature, pressure), relative: the random walk of the long memory"),
    "tire_id_fast_s": (10.0, 1.0, 600.0, "memory of the short estimate that detects a tire change (s of gated "
                       "driving)"),
    "tire_id_u_max": (0.15, 0.02, 0.5, "the identification learns while the axle-sum utilisation is below this and "
                      "below 0.3 x every wheel's upper bound (the tires linear whatever the road)"),
    "tire_change_rel": (0.2, 0.05, 1.0, "a tire change: the short estimate of an axle's stiffness this share (and 4 "
                        "standard deviations) away from the learned one for 2 s; the learned one restarts from it "
                        "and fault bit 13 is reported"),
    "tau_peak_s": (0.1, 0.001, 1.0, "calibrated: peak_track: low-pass of the utilisation whose maximum is the peak "
                   "passed (calibration split, with the torque gate and mu_road_min: 0.02 / 0.05 / 0.1 s gave false "
                   "highs 7 / 4 / 4, p95 error 0.318 / 0.318 / 0.320; the maximum of a noisier one reads the noise)"),
    "peak_fall_per_s": (0.5, 0.0, 100.0, "peak_track: the peak passed falls at most this fast (1/s) toward a lower "
                        "one"),
    "hold_s": (2.0, 0.0, 60.0, "an observed estimate is held this long after excitation ends"),
    "estimate_util_floor": (1.0, 0.0, 1.0, "1: an observed estimate is at least the wheel's utilisation less what the "
                            "load's error allows (step.py CG_H_REL_UNC); 0: off. Not tuned (the floor is physics); "
                            "randomised calibration split: VALID p95 error 0.261 -> 0.250, false highs 7 -> 7 (the "
                            "floor without the load's allowance: 0.247 and 10, inner wheels near the limit)"),
    "saturation_soft_tire": (0.95, 0.1, 1.0, "calibrated: a wheel is observed saturated only if a tire this much "
                             "softer than the nominal (c_kappa, c_alpha) would be too (brush_invert of its "
                             "utilisation against its slip times this): the drawn tires span 0.6-1.6 x, and a soft "
                             "one's slip below its peak reads as saturation (calibration seed 115's slalom: 2212 of "
                             "4964 VALID samples 0.2 low without, 119 of 2082 with). 1: off. Randomised calibration "
                             "split, 1 / 0.95 / 0.9 / 0.8 / 0.6: VALID p95 error 0.226 / 0.206 / 0.192 / 0.191 / "
                             "0.162, excited VALID share 0.532 / 0.515 / 0.495 / 0.444 / 0.348, false highs 5 / 5 / 5 "
                             "/ 3 / 1; 0.9 the knee, but the fixtures' VALID shares miss their targets there "
                             "(split_mu_braking's front left 0.78 -> 0.52): 0.95, the softest that keeps them. Held "
                             "out at 0.95: test p95 0.249 -> 0.220, VALID 0.502 -> 0.493, false highs 7 -> 4; "
                             "CommonRoad 0.219 -> 0.204, 0.439 -> 0.434, 3 -> 3"),
    "observed_refute_margin": (0.15, 0.0, 2.0, "calibrated: a saturated wheel is not observed in a cycle where its "
                               "5 ms utilisation exceeds both the inversion's friction and the utilisation it inverted "
                               "by this (plus the attitude's allowance): they lag a rising force (braking onto a "
                               "higher road read 0.65 for 0.94 within 0.2 s of the step); 2: off. Randomised "
                               "calibration split, off / 0.05 / 0.15: VALID p95 error 0.206 / 0.179 / 0.189, excited "
                               "VALID share 0.515 / 0.505 / 0.510, false highs 5 / 5 / 5, steps settled in time 97 "
                               "/ 94 / 97; 0.05 and 0.10 take mu_step_braking's rear left under its VALID-share "
                               "target (0.591, 0.5997), 0.15 keeps it (0.605). Held out at 0.15: test p95 0.220 -> "
                               "0.188, VALID 0.493 -> 0.489, false highs 4 -> 4; CommonRoad 0.204 -> 0.156, 0.434 -> "
                               "0.428, 3 -> 3"),
    "held_refute": (1.0, 0.0, 1.0, "1: a held estimate ends when the tire's 5 ms utilisation exceeds it by "
                    "util_margin plus the attitude's allowance (the road's grip rose: a low patch left; the slow "
                    "lower bound overtook it 0.25 s later); 0: off. Not tuned (a tire cannot use more than the road "
                    "gives); randomised calibration split, against 0: VALID p95 error 0.250 -> 0.226, excited VALID "
                    "share 0.542 -> 0.532, false highs 5 -> 5, false lows 0 -> 0 (held out: test 0.302 -> 0.249 and "
                    "0.508 -> 0.502, CommonRoad 0.251 -> 0.219 and 0.453 -> 0.439)"),
    "widen_per_s": (1.0, 0.0, 10.0, "calibrated: a held estimate's upper bound widens at this rate (1/s): the road "
                    "under a tire no longer excited may rise unseen (a patch left at 12 m/s while the steering "
                    "eased). Calibration split, 0.1 / 0.25 / 0.5 / 1 / 2 / 5: false lows 20 / 17 / 16 / 12 / 12 / "
                    "12, mean width 0.840 / 0.858 / 0.876 / 0.890 / 0.899 / 0.906, coverage 0.9938 -> 0.9989 "
                    "and the road row's false lows 4 -> 1 at 1, VALID share, p95 error and false highs unchanged"),
    "coriolis_paper": (0.0, 0.0, 1.0, "1: add (3)'s velocity x yaw-rate terms (for a derivative-of-velocity input)"),
    "load_transfer": (1.0, 0.0, 1.0, "0: ablation without load transfer (8)-(10), (13)"),
    "x_factor_static": (1.0, 0.0, 1.0, "1: (9)'s factor for a_x is F_z_eff / ((m_s + m_u) g), the steady state of (13) "
                        "(sixdof braking front force error 0.10 -> 0.05); 0: F_z_eff / (F_z_eff - W/2) of (13) "
                        "as printed, which divides (12)'s lagging F_z_eff by (4)'s instantaneous W"),
}
# eta_x, eta_y of (10): default rigid_eta(), the rigid-body load transfer of (8) per unit corner mass (the
# paper's identified 0.58 / 0.22 belong to its car; its eta_y = 0, for want of lateral data, leaves (9)
# dividing by a lateral load transfer that (10) never added: a loaded outer wheel then read 3x its
# utilisation in Song's cornering cases)
PER_CORNER = {"eta_x": (-5.0, 5.0), "eta_y": (-5.0, 5.0)}


def rigid_eta(mass_kg, cg_height_m, wheelbase_m, track_m, corner_mass_kg):
    """(eta_x, eta_y) per corner (fl, fr, rl, rr) such that (10) adds (8)'s rigid-body load change
    -1/2 (W_x + W_y) / m_c at FL (ISO signs: braking loads the front, a left turn the right side)."""
    kx = [0.5 * mass_kg * cg_height_m / (wheelbase_m * m) for m in corner_mass_kg]
    ky = [0.5 * mass_kg * cg_height_m / (track_m * m) for m in corner_mass_kg]
    return (-kx[0], -kx[1], kx[2], kx[3]), (-ky[0], ky[1], -ky[2], ky[3])
# PROVISIONAL ARX (12): a second-order low-pass from effective sprung to tire normal acceleration,
# 12 Hz, damping 0.5 (a wheel-hop-like mode), unity static gain, until `mufric-ecu identify` fits it.
PROVISIONAL_ARX = arx2_from_second_order(12.0, 0.5, 1000.0)


@dataclass(frozen=True)
class EstimatorConfig:
    values: dict  # scalar tunables
    eta_x: tuple
    eta_y: tuple
    arx: tuple  # per corner (a1, a2, b0, b1, b2)
    arx_provisional: bool
    model_file: str
    model_path: str
    sources: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None


def _num(d, key, lo, hi, where):
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise ConfigError(f"{where}: estimator.{key} = {v!r} must be a number in [{lo}, {hi}]")
    return float(v)


def load_estimator_config(section, parent, path, eta_default) -> EstimatorConfig:
    """Validate the ``estimator:`` mapping (may be absent: all defaults) of a vehicle file;
    ``eta_default``: (eta_x, eta_y) tuples used where the file gives none (rigid_eta)."""
    section = section or {}
    where = parent.where("estimator") if hasattr(parent, "where") else str(path)
    if not isinstance(section, dict):
        raise ConfigError(f"{where}: 'estimator' must be a mapping")
    allowed = set(SCALARS) | set(PER_CORNER) | {"arx", "arx_provisional", "model_file", "driven_axle"}
    for k in section:
        if k not in allowed:
            line = section.where(k) if hasattr(section, "where") else where
            raise ConfigError(f"{line}: unknown key {k!r} in estimator (allowed: {', '.join(sorted(allowed))})")
    vals = {}
    for k, (default, lo, hi, _doc) in SCALARS.items():
        w = section.where(k) if hasattr(section, "where") and k in section else where
        vals[k] = _num(section, k, lo, hi, w) if k in section else default
    axle = section.get("driven_axle", "unknown")
    if not isinstance(axle, str) or axle not in DRIVEN_AXLES:
        w = section.where("driven_axle") if hasattr(section, "where") else where
        raise ConfigError(f"{w}: estimator.driven_axle = {axle!r} must be one of {', '.join(DRIVEN_AXLES)}")
    vals["driven_axle"] = float(DRIVEN_AXLES[axle])
    if not vals["vy_turn_ay_hi_g"] > vals["vy_turn_ay_lo_g"]:
        raise ConfigError(f"{where}: estimator.vy_turn_ay_hi_g = {vals['vy_turn_ay_hi_g']} must be above "
                          f"vy_turn_ay_lo_g = {vals['vy_turn_ay_lo_g']}")
    per = {}
    for (k, (lo, hi)), default in zip(PER_CORNER.items(), eta_default, strict=False):
        if k not in section:
            per[k] = tuple(float(x) for x in default)
            continue
        m = section[k]
        if not isinstance(m, dict) or set(m) != set(CORNERS):
            raise ConfigError(f"{where}: estimator.{k} must map fl, fr, rl, rr to numbers")
        per[k] = tuple(_num(m, c, lo, hi, where) for c in CORNERS)
    arx_d = section.get("arx")
    if arx_d is None:
        arx = tuple(PROVISIONAL_ARX for _ in CORNERS)
        provisional = True
    else:
        if not isinstance(arx_d, dict) or set(arx_d) != set(CORNERS):
            raise ConfigError(f"{where}: estimator.arx must map fl, fr, rl, rr to [a1, a2, b0, b1, b2]")
        rows = []
        for c in CORNERS:
            co = arx_d[c]
            if not (isinstance(co, list) and len(co) == 5 and all(isinstance(x, (int, float)) for x in co)):
                raise ConfigError(f"{where}: estimator.arx.{c} must be [a1, a2, b0, b1, b2]")
            a1, a2 = float(co[0]), float(co[1])
            # stability of 1 + a1 z^-1 + a2 z^-2 (Jury): |a2| < 1 and |a1| < 1 + a2
            if not (abs(a2) < 1.0 and abs(a1) < 1.0 + a2):
                raise ConfigError(f"{where}: estimator.arx.{c} denominator is not stable (a1={a1}, a2={a2})")
            rows.append(tuple(float(x) for x in co))
        arx = tuple(rows)
        provisional = bool(section.get("arx_provisional", False))
    model_file = str(section.get("model_file", ""))
    model_path = ""
    if model_file:
        from pathlib import Path

        cand = Path(path).parent / model_file
        packaged = data_dir("models") / model_file
        model_path = str(cand if cand.is_file() else packaged)
    return EstimatorConfig(vals, per["eta_x"], per["eta_y"], arx, provisional, model_file, model_path)


def estimator_config(vehicle) -> EstimatorConfig:
    """The vehicle file's ``estimator:`` section, validated (config/vehicle.py keeps it as read: each layer
    validates its own section); the η defaults are the rigid-body values of the vehicle's geometry."""
    corner_kg = [s + u for s, u in zip(vehicle.sprung_corner_kg, vehicle.unsprung_mass_kg, strict=True)]
    track = 0.5 * (vehicle.track_front_m + vehicle.track_rear_m)
    eta = rigid_eta(vehicle.mass_kg, vehicle.cg_height_m, vehicle.wheelbase_m, track, corner_kg)
    return load_estimator_config(vehicle.estimator, None, vehicle.source, eta)
