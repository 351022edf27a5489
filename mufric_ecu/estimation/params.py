"""Vehicle configuration + signal profile + model file -> the estimator's parameter arrays."""

import logging
import math

import numpy as np

from ..config.inputs import INPUT_LIMITS, N_INPUTS
from ..config.rates import RATES
from ..config.units import G0
from ..errors import ConfigError, ModelError
from .discretize import ARX_FS_HZ, arx2_resample, butter2_lowpass
from .layout import (
    N_LPF,
    N_P,
    N_RATES,
    P_A_THR,
    P_A_TOL,
    P_ALPHA_DEAD,
    P_ATT_ALIGN,
    P_ATT_SS,
    P_CA_REAR,
    P_CALPHA,
    P_CAR,
    P_CK_REAR,
    P_CKAPPA,
    P_CORIOLIS,
    P_DROP_DELTA,
    P_DROP_HOLD,
    P_DT,
    P_DT_MAX,
    P_DT_MIN,
    P_EPS_MIN,
    P_ETAX,
    P_ETAY,
    P_EXC_DWELL,
    P_FRR,
    P_FZ_MIN,
    P_G,
    P_GE_X,
    P_GE_Y,
    P_GYRO_BIAS,
    P_H,
    P_HELD_REFUTE,
    P_HI_RISE,
    P_HI_SLIP_REL,
    P_HI_UTIL,
    P_HOLD,
    P_IMU_X,
    P_IMU_Y,
    P_IMU_Z,
    P_J_WHEEL,
    P_KAPPA_DEAD,
    P_KATT,
    P_KBIAS,
    P_KHI,
    P_KSIDESLIP,
    P_KSTEER,
    P_KVDOT,
    P_KVF,
    P_KVX,
    P_KVX_SLIP,
    P_KVY,
    P_KVY_DRIFT,
    P_KVY_TURN,
    P_L,
    P_LAMBDA,
    P_LAMBDA_FAST,
    P_LF,
    P_LOAD_TRANSFER,
    P_LR,
    P_LW,
    P_M,
    P_MC,
    P_MU_LIN_MIN,
    P_MU_MAX,
    P_MU_ROAD_MIN,
    P_NN_MARGIN,
    P_OBS_REFUTE,
    P_P0,
    P_PEAK,
    P_PEAK_FALL,
    P_PEAK_K,
    P_PHI_MIN,
    P_PMAX,
    P_R,
    P_RID,
    P_ROLL_FREE,
    P_ROLL_SHARE,
    P_SAT_SOFT,
    P_SIDESLIP_MAX,
    P_SIGMA_PEAK,
    P_SLIDE_R_MAX,
    P_SLIDE_RATIO,
    P_SLIDE_WINDOW,
    P_SLIP_TOL,
    P_SPAN_BLEND,
    P_SPLIT_LIN,
    P_SPLIT_RATIO,
    P_STANDSTILL,
    P_STEADY_RATIO,
    P_STEER_RATIO,
    P_STEER_UNC0,
    P_TID,
    P_TID_DECIM,
    P_TID_LAM_FAST,
    P_TID_Q,
    P_TID_R,
    P_TID_REL,
    P_TID_UMAX,
    P_TID_V0,
    P_TQ_LAT,
    P_TQ_LOCK,
    P_TQ_SHARE,
    P_TQ_SUM_FLOOR,
    P_TQ_SUM_TOL,
    P_TQ_TOL,
    P_UTIL_FLOOR,
    P_UTIL_MARGIN,
    P_VMIN,
    P_VX_ERR,
    P_VY_DRIFT_RATE,
    P_VY_TURN_HI,
    P_VY_TURN_LO,
    P_VYF_TOL,
    P_W_NN,
    P_WIDEN,
    P_XC,
    P_XFACTOR_STATIC,
    P_YC,
    P_YS_AX_MIN,
    P_YS_AY_MAX,
    P_YS_HOLD,
    P_YS_K,
    P_YS_THR,
    TID_RATE_HZ,
    Params,
    new_params,
)
from .model import load_model
from .tunables import DRIVEN_AXLES, estimator_config

log = logging.getLogger(__name__)


# estimator tunables (estimation/tunables.py) copied as they are, and time constants turned into gains
# (lambda and the GE gains are per 1 kHz sample: build_params converts them for the cycle rate)
_COPIED = ((P_P0, "rls_p0"), (P_PMAX, "rls_p_max"), (P_PHI_MIN, "phi_min_mps2"),
           (P_VMIN, "v_min_mps"), (P_SLIP_TOL, "slip_tol"),
           (P_CAR, "c_alpha_rear_n_per_rad"), (P_CKAPPA, "c_kappa"), (P_CALPHA, "c_alpha"),
           (P_CK_REAR, "c_kappa_rear_ratio"), (P_CA_REAR, "c_alpha_rear_ratio"),
           (P_STANDSTILL, "standstill_speed_mps"), (P_EPS_MIN, "eps_min"), (P_MU_LIN_MIN, "mu_lin_min"),
           (P_MU_MAX, "mu_max"), (P_HI_SLIP_REL, "hi_slip_rel_margin"), (P_HI_UTIL, "hi_util_margin"),
           (P_UTIL_MARGIN, "util_margin"), (P_HOLD, "hold_s"), (P_EXC_DWELL, "excite_dwell_s"),
           (P_NN_MARGIN, "nn_input_margin"),
           (P_SPLIT_RATIO, "split_slip_ratio"), (P_SPLIT_LIN, "split_lin_margin"),
           (P_XFACTOR_STATIC, "x_factor_static"),
           (P_A_TOL, "vx_accel_tol_mps2"), (P_DROP_DELTA, "util_drop_delta"), (P_DROP_HOLD, "drop_hold_s"),
           (P_TQ_SHARE, "torque_share"), (P_J_WHEEL, "wheel_inertia_kgm2"), (P_TQ_LOCK, "torque_lock_ratio"),
           (P_TQ_TOL, "torque_rel_tol"), (P_TQ_SUM_TOL, "torque_sum_tol"), (P_WIDEN, "widen_per_s"),
           (P_CORIOLIS, "coriolis_paper"), (P_LOAD_TRANSFER, "load_transfer"), (P_KAPPA_DEAD, "kappa_dead"),
           (P_ALPHA_DEAD, "alpha_dead_rad"), (P_SLIDE_RATIO, "slide_peak_ratio"), (P_SIGMA_PEAK, "sigma_past_peak"),
           (P_SIDESLIP_MAX, "sideslip_rate_max_mps2"),
           (P_SLIDE_R_MAX, "slide_yaw_rate_max_radps"), (P_SLIDE_WINDOW, "slide_window_s"),
           (P_STEADY_RATIO, "steady_ratio"), (P_VX_ERR, "vx_err_mps"), (P_ATT_ALIGN, "att_align_s"),
           (P_GYRO_BIAS, "gyro_bias_max_radps"), (P_YS_AX_MIN, "split_yaw_ax_min_mps2"),
           (P_YS_AY_MAX, "split_yaw_ay_max_mps2"), (P_YS_HOLD, "split_yaw_hold_s"),
           (P_ROLL_FREE, "roll_free_slip"),
           (P_PEAK, "peak_estimate"), (P_TQ_LAT, "torque_lateral_ratio"), (P_TID_UMAX, "tire_id_u_max"),
           (P_TID_REL, "tire_change_rel"), (P_VYF_TOL, "vy_front_tol_rad"),
           (P_VY_DRIFT_RATE, "vy_drift_rate_mps2"), (P_MU_ROAD_MIN, "mu_road_min"),
           (P_FRR, "rolling_resistance"), (P_SPAN_BLEND, "span_blend_util"),
           (P_ATT_SS, "att_sideslip_max_mps2"), (P_UTIL_FLOOR, "estimate_util_floor"),
           (P_HELD_REFUTE, "held_refute"), (P_SAT_SOFT, "saturation_soft_tire"),
           (P_OBS_REFUTE, "observed_refute_margin"),
           (P_VY_TURN_LO, "vy_turn_ay_lo_g"), (P_VY_TURN_HI, "vy_turn_ay_hi_g"))
_GAINS = ((P_KVX, "tau_vx_s"), (P_KVX_SLIP, "tau_vx_slip_s"), (P_KVY, "tau_vy_s"), (P_KATT, "tau_att_s"),
          (P_KBIAS, "tau_bias_s"), (P_KSTEER, "tau_steer_offset_s"), (P_KHI, "tau_bound_s"),
          (P_KSIDESLIP, "tau_sideslip_s"), (P_KVF, "tau_util_drop_s"), (P_YS_K, "tau_split_yaw_s"),
          (P_PEAK_K, "tau_peak_s"), (P_KVY_DRIFT, "tau_vy_drift_s"))


def build_params(vehicle, timeout_ns=None, cycle_hz: int = RATES.cycle_hz, overrides: dict | None = None,
                 still_timeout_ns=None, steer_relative: bool = False) -> Params:
    """All parameter arrays of the step. ``timeout_ns`` per logical input (profile.slot_timeout_ns());
    ``still_timeout_ns`` how long a standstill value stays valid (profile.slot_still_timeout_ns(); 0: as any
    value); ``steer_relative``: the steering angle counts from power-on (profile.steer_relative);
    ``overrides`` maps estimator tunables to values (tests, ablations)."""
    e = estimator_config(vehicle)
    vals = dict(e.values)
    vals.update(overrides or {})
    if vals["driven_axle"] not in DRIVEN_AXLES.values():  # an override is a code, the file's a name (validated)
        raise ConfigError(f"driven_axle override {vals['driven_axle']!r}: expected one of the codes "
                          f"{sorted(set(DRIVEN_AXLES.values()))} ({DRIVEN_AXLES})")
    dt = 1.0 / cycle_hz
    p = np.zeros(N_P)
    p[P_DT] = dt
    p[P_G] = G0
    p[P_M] = vehicle.mass_kg
    p[P_H] = vehicle.cg_height_m
    p[P_LF] = vehicle.lf_m
    p[P_LR] = vehicle.lr_m
    p[P_L] = vehicle.wheelbase_m
    p[P_LW] = 0.5 * (vehicle.track_front_m + vehicle.track_rear_m)
    p[P_R] = vehicle.rolling_radius_m
    p[P_STEER_RATIO] = vehicle.steering_ratio
    p[P_IMU_X], p[P_IMU_Y], p[P_IMU_Z] = vehicle.imu_position_m
    for idx, key in _COPIED:
        p[idx] = vals[key]
    for idx, key in _GAINS:  # time constants become per-cycle gains dt / tau
        p[idx] = dt / vals[key]
    # the turn's v_y pull: 0 is off (tau_vy_s at every lateral acceleration; kernels/observer.py vy_pull_gain)
    p[P_KVY_TURN] = dt / vals["tau_vy_turn_s"] if vals["tau_vy_turn_s"] > 0.0 else p[P_KVY]
    p[P_LAMBDA_FAST] = 1.0 - dt / vals["tau_util_fast_s"]  # forgetting factor of the fast RLS
    # the paper's lambda (16) and gamma (17) are per 1 kHz sample: the same memory and adaptation speed in
    # seconds at another cycle rate (at 100 Hz lambda 0.995 unchanged would remember 2 s, not 0.2 s)
    per_ms = 1000.0 / cycle_hz
    p[P_LAMBDA] = vals["forgetting_factor"] ** per_ms
    ge_cap = 0.5 / G0 ** 2  # (17) is stable while gamma (a_z + g)^2 < 2: margin for a_z up to g
    p[P_GE_X] = min(vals["ge_gain_x"] * per_ms, ge_cap)
    p[P_GE_Y] = min(vals["ge_gain_y"] * per_ms, ge_cap)
    p[P_HI_RISE] = dt * vals["bound_rise_per_s"]
    p[P_PEAK_FALL] = dt * vals["peak_fall_per_s"]
    # the tire identification updates at TID_RATE_HZ (estimation/step.py): its variances per update
    p[P_TID] = vals["driven_axle"] if vals["tire_id"] != 0.0 else 0.0  # the driven axle's code, 0: off
    # the axle the rolling radius is learned on: the one the car does not drive (1 front, 2 rear), 0: off or unknown
    rolling_axle = {DRIVEN_AXLES["rear"]: 1.0, DRIVEN_AXLES["front"]: 2.0}.get(vals["driven_axle"], 0.0)
    p[P_RID] = rolling_axle if vals["radius_id"] != 0.0 else 0.0
    p[P_TID_DECIM] = max(1.0, round(cycle_hz / TID_RATE_HZ))
    p[P_TID_V0] = vals["tire_id_prior_sd"] ** 2
    p[P_TID_R] = vals["tire_id_noise"] ** 2
    rate = cycle_hz / p[P_TID_DECIM]
    p[P_TID_Q] = vals["tire_id_walk_per_h"] ** 2 / (3600.0 * rate)
    p[P_TID_LAM_FAST] = 1.0 - 1.0 / (vals["tire_id_fast_s"] * rate)
    p[P_ROLL_SHARE] = vals["driven_axle"] if vals["roll_share"] != 0.0 else 0.0  # roll_share's axle code, 0: off
    p[P_DT_MAX] = 0.5  # a gyro sample gap above this restarts differentiation
    p[P_DT_MIN] = 0.0005  # gyro samples closer than this (bunched frames) wait for a later one
    p[P_A_THR] = 0.5  # m/s^2: braking / driving threshold of the velocity observer's reference choice
    p[P_FZ_MIN] = 50.0  # N: below this a wheel counts as unloaded
    p[P_TQ_SUM_FLOOR] = 0.2  # torque_sum_tol's floor, share of the load (the fixtures' mismatch: up to 0.12)
    p[P_KVDOT] = dt / 0.1  # wheel-speed derivative low-pass, 0.1 s
    # a relative steering angle's offset before it is learned, as a road-wheel angle (rad)
    p[P_STEER_UNC0] = math.radians(vals["steer_offset_max_deg"]) / vehicle.steering_ratio if steer_relative else 0.0
    p[P_YS_THR] = math.radians(vals["split_yaw_deg"])
    ms = vehicle.sprung_corner_kg
    for i in range(4):
        p[P_MC + i] = ms[i] + vehicle.unsprung_mass_kg[i]
        p[P_ETAX + i] = e.eta_x[i] * p[P_LOAD_TRANSFER]
        p[P_ETAY + i] = e.eta_y[i] * p[P_LOAD_TRANSFER]
    tf, tr = vehicle.track_front_m / 2, vehicle.track_rear_m / 2
    p[P_XC:P_XC + 4] = (vehicle.lf_m, vehicle.lf_m, -vehicle.lr_m, -vehicle.lr_m)
    p[P_YC:P_YC + 4] = (tf, -tf, tr, -tr)
    # a cycle slower than the paper's 1 kHz (the test VM runs 100 Hz) cannot hold a 50 Hz cut-off: the
    # filters are capped at 0.4 x the cycle rate, under Nyquist with margin
    cap = 0.4 * cycle_hz
    lpf = np.tile(butter2_lowpass(min(vals["lpf_cutoff_hz"], cap), cycle_hz), (N_LPF, 1))
    dlpf = np.tile(butter2_lowpass(min(vals["rate_diff_cutoff_hz"], cap), cycle_hz), (N_RATES, 1))
    arx = np.array(e.arx, dtype=np.float64)
    if cycle_hz != ARX_FS_HZ:  # the files' coefficients are discrete at 1 kHz
        arx = np.array([arx2_resample(c, ARX_FS_HZ, cycle_hz) for c in arx])
    if timeout_ns is None:
        timeout_ns = np.full(N_INPUTS, 10 * 1_000_000_000 // cycle_hz, dtype=np.int64)
    nn, shape, trained = _network(e, vehicle.name)
    p[P_W_NN] = vals["nn_weight"] if trained else 0.0
    still = np.zeros(N_INPUTS, np.int64) if still_timeout_ns is None else np.asarray(still_timeout_ns, np.int64)
    return new_params(p, lpf, dlpf, arx, np.array(INPUT_LIMITS), nn, np.asarray(timeout_ns, dtype=np.int64),
                      np.array(shape, np.int64), still)


def _network(e, vehicle_name):
    if not e.model_file:
        raise ModelError("vehicle configuration names no estimator.model_file")
    m = load_model(e.model_path)
    if not m.trained:
        log.warning("model %s is an untrained placeholder: the network is not used", e.model_path)
    elif m.meta.get("vehicle") not in (None, vehicle_name):
        # a warning, not an error: `mufric-ecu train --vehicle` must load a copied vehicle file naming it
        log.warning("model %s was trained for vehicle %r, not %r: its inputs' scaling is another car's; train "
                    "one with `mufric-ecu train --vehicle FILE`", e.model_path, m.meta["vehicle"], vehicle_name)
    return m.flat, m.shape, m.trained
