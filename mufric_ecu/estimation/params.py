"""Vehicle configuration + signal profile + model file -> the estimator's parameter arrays."""

import logging

import numpy as np

from ..config.inputs import INPUT_LIMITS, N_INPUTS
from ..config.rates import RATES
from ..config.units import G0
from ..errors import ModelError
from .discretize import butter2_lowpass
from .layout import (P_KSTEER, 
    N_LPF,
    N_P,
    N_RATES,
    P_A_THR,
    P_ALPHA_DEAD,
    P_CALPHA,
    P_CAR,
    P_CKAPPA,
    P_CORIOLIS,
    P_DT,
    P_DT_MAX,
    P_EPS_MIN,
    P_ETAX,
    P_ETAY,
    P_FZ_MIN,
    P_G,
    P_GE_X,
    P_GE_Y,
    P_H,
    P_HI_MARGIN,
    P_HOLD,
    P_IMU_X,
    P_IMU_Y,
    P_IMU_Z,
    P_KAPPA_DEAD,
    P_KATT,
    P_KBIAS,
    P_KVDOT,
    P_KVX,
    P_KVX_SLIP,
    P_KVY,
    P_L,
    P_LAMBDA,
    P_LF,
    P_LO_MARGIN,
    P_LOAD_TRANSFER,
    P_LR,
    P_LW,
    P_M,
    P_MC,
    P_MU_LIN_MIN,
    P_MU_MAX,
    P_P0,
    P_PHI_MIN,
    P_PMAX,
    P_R,
    P_SLIP_TOL,
    P_STANDSTILL,
    P_STEER_RATIO,
    P_UTIL_MARGIN,
    P_VMIN,
    P_W_NN,
    P_WIDEN,
    P_XC,
    P_YC,
    Params,
    new_params,
)
from .model import load_model

log = logging.getLogger(__name__)

W_NN_TRAINED = 0.5  # share of the network in the fused estimate when a trained model is loaded


def build_params(vehicle, timeout_ns=None, cycle_hz: int = RATES.cycle_hz, overrides: dict | None = None) -> Params:
    """All parameter arrays of the step. ``timeout_ns`` per logical input (profile.slot_timeout_ns());
    ``overrides`` maps estimator tunables to values (tests, ablations)."""
    e = vehicle.estimator
    vals = dict(e.values)
    vals.update(overrides or {})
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
    p[P_LAMBDA] = vals["forgetting_factor"]
    p[P_P0] = vals["rls_p0"]
    p[P_PMAX] = vals["rls_p_max"]
    p[P_PHI_MIN] = vals["phi_min_mps2"]
    p[P_GE_X] = vals["ge_gain_x"]
    p[P_GE_Y] = vals["ge_gain_y"]
    p[P_VMIN] = vals["v_min_mps"]
    p[P_KVX] = dt / vals["tau_vx_s"]
    p[P_KVX_SLIP] = dt / vals["tau_vx_slip_s"]
    p[P_SLIP_TOL] = vals["slip_tol"]
    p[P_KVY] = dt / vals["tau_vy_s"]
    p[P_CAR] = vals["c_alpha_rear_n_per_rad"]
    p[P_CKAPPA] = vals["c_kappa"]
    p[P_CALPHA] = vals["c_alpha"]
    p[P_KATT] = dt / vals["tau_att_s"]
    p[P_KBIAS] = dt / vals["tau_bias_s"]
    p[P_STANDSTILL] = vals["standstill_speed_mps"]
    p[P_EPS_MIN] = vals["eps_min"]
    p[P_MU_LIN_MIN] = vals["mu_lin_min"]
    p[P_MU_MAX] = vals["mu_max"]
    p[P_LO_MARGIN] = vals["bound_lo_margin"]
    p[P_HI_MARGIN] = vals["bound_hi_margin"]
    p[P_UTIL_MARGIN] = vals["util_margin"]
    p[P_HOLD] = vals["hold_s"]
    p[P_WIDEN] = vals["widen_per_s"]
    p[P_CORIOLIS] = vals["coriolis_paper"]
    p[P_LOAD_TRANSFER] = vals["load_transfer"]
    p[P_DT_MAX] = 0.5  # a gyro sample gap above this restarts differentiation
    p[P_A_THR] = 0.5  # m/s^2: braking / driving threshold of the velocity observer's reference choice
    p[P_FZ_MIN] = 50.0  # N: below this a wheel counts as unloaded
    p[P_KVDOT] = dt / 0.1  # wheel-speed derivative low-pass, 0.1 s
    p[P_KAPPA_DEAD] = vals["kappa_dead"]
    p[P_ALPHA_DEAD] = vals["alpha_dead_rad"]
    p[P_KSTEER] = dt / vals["tau_steer_offset_s"]
    ms = vehicle.sprung_corner_kg
    for i in range(4):
        p[P_MC + i] = ms[i] + vehicle.unsprung_mass_kg[i]
        p[P_ETAX + i] = e.eta_x[i] * p[P_LOAD_TRANSFER]
        p[P_ETAY + i] = e.eta_y[i] * p[P_LOAD_TRANSFER]
    tf, tr = vehicle.track_front_m / 2, vehicle.track_rear_m / 2
    p[P_XC:P_XC + 4] = (vehicle.lf_m, vehicle.lf_m, -vehicle.lr_m, -vehicle.lr_m)
    p[P_YC:P_YC + 4] = (tf, -tf, tr, -tr)
    lpf = np.tile(butter2_lowpass(vals["lpf_cutoff_hz"], cycle_hz), (N_LPF, 1))
    dlpf = np.tile(butter2_lowpass(vals["rate_diff_cutoff_hz"], cycle_hz), (N_RATES, 1))
    arx = np.array(e.arx, dtype=np.float64)
    if timeout_ns is None:
        timeout_ns = np.full(N_INPUTS, 10 * 1_000_000_000 // cycle_hz, dtype=np.int64)
    nn, shape, trained = _network(e)
    p[P_W_NN] = W_NN_TRAINED if trained else 0.0
    return new_params(p, lpf, dlpf, arx, np.array(INPUT_LIMITS), nn, np.asarray(timeout_ns, dtype=np.int64),
                      np.array(shape, np.int64))


def _network(e):
    if not e.model_file:
        raise ModelError("vehicle configuration names no estimator.model_file")
    m = load_model(e.model_path)
    if not m.trained:
        log.warning("model %s is an untrained placeholder: the network is not used", e.model_path)
    return m.flat, m.shape, m.trained
