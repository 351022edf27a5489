"""Index constants of the estimator's parameter, state and output arrays, and their allocation.

Parameters are one float64 vector (``P_*``) plus coefficient tables; state is a NamedTuple
of preallocated arrays; outputs are a (5, N_OUT) table, rows FL, FR, RL, RR, road.
"""

from typing import NamedTuple

import numpy as np

from ..config.inputs import N_INPUTS

W_FL, W_FR, W_RL, W_RR = range(4)
ROAD = 4

# --- scalar parameters (params.p) -----------------------------------------------------------------
(P_DT, P_G, P_M, P_H, P_LF, P_LR, P_L, P_LW, P_R, P_STEER_RATIO, P_IMU_X, P_IMU_Y, P_IMU_Z, P_LAMBDA, P_P0,
 P_PMAX, P_PHI_MIN, P_GE_X, P_GE_Y, P_VMIN, P_KVX, P_KVX_SLIP, P_SLIP_TOL, P_KVY, P_CAR, P_CKAPPA, P_CALPHA,
 P_KATT, P_KBIAS, P_STANDSTILL, P_EPS_MIN, P_MU_LIN_MIN, P_MU_MAX, P_HI_SLIP_REL, P_HI_UTIL, P_UTIL_MARGIN,
 P_HOLD, P_WIDEN, P_CORIOLIS, P_LOAD_TRANSFER, P_W_NN, P_DT_MAX, P_A_THR, P_FZ_MIN, P_KVDOT,
 P_KAPPA_DEAD, P_ALPHA_DEAD, P_KSTEER, P_DT_MIN, P_SLIDE_RATIO, P_SIGMA_PEAK, P_LAMBDA_FAST, P_KHI, P_SIDESLIP_MAX,
 P_KSIDESLIP, P_HI_RISE,
 P_EXC_DWELL, P_NN_MARGIN, P_SPLIT_RATIO, P_SPLIT_LIN, P_XFACTOR_STATIC, P_A_TOL, P_KVF, P_DROP_DELTA, P_DROP_HOLD,
 P_TQ_SHARE, P_J_WHEEL, P_TQ_LOCK, P_TQ_TOL, P_TQ_SUM_TOL, P_TQ_SUM_FLOOR, P_SLIDE_R_MAX, P_SLIDE_WINDOW,
 P_STEADY_RATIO, P_VX_ERR, P_ATT_ALIGN, P_GYRO_BIAS, P_STEER_UNC0,
 P_YS_THR, P_YS_K, P_YS_AX_MIN, P_YS_AY_MAX, P_YS_HOLD, P_ROLL_SHARE, P_ROLL_FREE,
 P_PEAK, P_PEAK_K, P_PEAK_FALL, P_TID, P_TID_R, P_TID_Q, P_TID_LAM_FAST, P_TID_V0, P_TID_UMAX, P_TID_REL,
 P_TID_DECIM, P_TQ_LAT, P_VYF_TOL, P_KVY_DRIFT, P_VY_DRIFT_RATE, P_MU_ROAD_MIN, P_FRR, P_SPAN_BLEND,
 P_ATT_SS, P_UTIL_FLOOR, P_KVY_TURN, P_VY_TURN_LO, P_VY_TURN_HI, P_RID, P_HELD_REFUTE, P_SAT_SOFT,
 P_OBS_REFUTE, P_CK_REAR, P_CA_REAR) = range(114)
N_P_SCALARS = 114
P_MC = N_P_SCALARS  # 4 corner masses (sprung + unsprung)
P_XC = P_MC + 4  # 4 corner x positions from the centre of mass
P_YC = P_XC + 4  # 4 corner y positions (left positive)
P_ETAX = P_YC + 4
P_ETAY = P_ETAX + 4
N_P = P_ETAY + 4

# --- signal channels ------------------------------------------------------------------------------
CH_AX, CH_AY, CH_AZ, CH_P, CH_Q, CH_R = range(6)  # low-pass filtered IMU channels
N_LPF = 6
N_RATES = 3  # differentiated gyro channels p, q, r

# --- scalar state (state.x) -----------------------------------------------------------------------
# start-up alignment (stage 4): X_ALIGNED 1 once done; its window's samples, length (s), first wheel speed (m/s) and
# integrals of f_x and f_y - v_x r (m/s); X_BIAS_T: the standstill time the gyro biases were learned (s); X_STEER_T:
# the time the steering offset was learned (s); X_YS_DE, X_YS_AGE, X_YS_SIDE: the yaw-balance split detector's
# filtered steering-yaw imbalance (rad), the time since it last saw one (s) and the side it named (+1 left low);
# X_YS_DPREV, X_YS_DRATE: the road-wheel angle it saw last (rad) and its low-passed rate (rad/s); X_ATT_E: the bound
# on the attitude's error from an unlearned roll/pitch-rate bias (rad); X_ATT_SHUT: how long the side-slip-rate
# monitor alone has held the attitude correction off, counted while it reads above its threshold (s); X_RID_YY,
# X_RID_XY: the rolling radius's instrument-variable sums (kernels/observer.py radius_learn)
(X_VX, X_VY, X_PHI, X_THETA, X_BP, X_BQ, X_BR, X_BAZ, X_VREF_PREV, X_VDOT, X_INIT, X_STEER_OFF, X_SIDESLIP, X_DROP_S,
 X_SLIDE_S, X_ALIGNED, X_AL_N, X_AL_T, X_AL_V0, X_AL_FX, X_AL_FY, X_BIAS_T, X_STEER_T, X_YS_DE, X_YS_AGE,
 X_YS_SIDE, X_YS_DPREV, X_YS_DRATE, X_ATT_E, X_ATT_SHUT, X_RID_YY, X_RID_XY) = range(32)
N_X = 32
TI_T_PREV, TI_STEPS = range(2)
NN_IN = 12

# --- outputs (out[wheel or ROAD, O_*]) --------------------------------------------------------------
(O_MU, O_LO, O_HI, O_UX, O_UY, O_EXC, O_STATUS, O_FX, O_FZ, O_KAPPA, O_ALPHA, O_MU_A, O_MU_NN, O_MU_GE,
 O_CONF) = range(15)
N_OUT = 15
# the road row's O_EXC (not on the bus): 1.0 where a split guard withdrew a wheel's estimate this cycle; road_fuse
# then gives no road mean (the mean of the others would be the high side's)
O_ROAD_SPLIT = O_EXC
# diagnostics (diag[D_*])
(D_VX, D_VY, D_PHI, D_THETA, D_AX, D_AY, D_AZ, D_VREF, D_SLIPPING, D_FAULTS) = range(10)
D_FAULTS_SINCE = 10  # the OR of every step's fault bits since the last health frame (runtime/cycle.py keeps it)
D_SVC_SINCE = 11  # the health faults (constants.FAULT_*) the cycle saw since the last health frame (a rate mismatch)
N_DIAG = 12



# --- flat buffers ---------------------------------------------------------------------------------
# The step takes four flat arrays (params float/int, state float/int): each array argument of a
# Python -> numba call costs a typeof + unboxing step, and a NamedTuple of 20 arrays cost ~4 us per
# call here, against ~0.8 us for the whole step's arithmetic. The NamedTuples below are views into
# the flat buffers, for reading and testing; the step re-slices the same views from the offsets.

def _offsets(fields):
    out, o = {}, 0
    for name, shape in fields:
        n = 1
        for d in shape:
            n *= d
        out[name] = (o, shape)
        o += n
    return out, o


def _check_names(namespace, offsets, base=0):
    """The unpacked constants below must be the generated offsets: a reordered or missing name fails at import,
    not as garbage in the step."""
    for name, (off, _) in offsets.items():
        if namespace.get(name) != base + off:
            raise AssertionError(f"estimation/layout.py: {name} is {namespace.get(name)}, its layout says {base + off}")


# --- the step's scratch (state.scratch): per-cycle vectors between kernels, by name and length -----------
SCRATCH_FIELDS = (
    ("S_IN6", (N_LPF,)), ("S_OUT6", (N_LPF,)),  # the IMU channels into and out of their low-pass
    ("S_D3", (N_RATES,)), ("S_DF3", (N_RATES,)),  # gyro rates to differentiate, filtered angular accelerations
    ("S_AZE", (4,)), ("S_AZT", (4,)),  # per corner: (10)'s effective normal acceleration, (12)'s output
    ("S_AXC", (4,)), ("S_AYC", (4,)),  # per corner: (2)-(3)'s planar accelerations
    ("S_NNX", (NN_IN,)), ("S_NNW", (32,)),  # the network's input vector and workspace (also v_x candidates)
    ("S_LIN", (4,)), ("S_SIG", (4,)), ("S_U", (4,)),  # per wheel: linear-model utilisation, combined slip, fused
    ("S_TRANS", (4,)),  # per wheel: 1.0 off the force curve's steady state (stage_corner_friction)
    ("S_AXW", (4,)), ("S_AYW", (4,)), ("S_FZI", (4,)), ("S_LOADED", (4,)),  # (9)/(13)-(14) wheel frame, F_z
    ("S_WIN", (4,)), ("S_FTQIN", (4,)), ("S_FTQ", (4,)), ("S_TQON", (4,)),  # wheel speeds, torque forces raw/filtered
    ("S_TQC", (4,)), ("S_TQU", (4,)),  # torque_share's shared forces and their uncertainty (N)
    ("S_KAP", (4,)), ("S_RSON", (4,)), ("S_RSU", (4,)),  # roll_share's slips, wheels it may share among, unc (N)
    ("S_RST", (4,)),  # per wheel: 1.0 where the friction-drop detector restarted the fast utilisation this cycle
    ("S_LNOW", (4,)),  # per wheel: this cycle's linear-model utilisation (the slip, before its window average)
)
SCRATCH_OFF, N_SCRATCH = _offsets(SCRATCH_FIELDS)
(S_IN6, S_OUT6, S_D3, S_DF3, S_AZE, S_AZT, S_AXC, S_AYC, S_NNX, S_NNW, S_LIN, S_SIG, S_U, S_TRANS, S_AXW, S_AYW, S_FZI,
 S_LOADED, S_WIN, S_FTQIN, S_FTQ, S_TQON, S_TQC, S_TQU, S_KAP, S_RSON, S_RSU, S_RST, S_LNOW) = (
    SCRATCH_OFF[n][0] for n, _ in SCRATCH_FIELDS)
_check_names(globals(), SCRATCH_OFF)

# --- the step's values between its stages (state.v): one float each, flags as 1.0 / 0.0 ------------------
VALUE_FIELDS = tuple((name, (1,)) for name in (
    "V_DT",  # this cycle's dt (s): the measured sample spacing where plausible, else the nominal
    "V_FAULTS",  # the fault bits so far (constants.F_*)
    "V_OK_AX", "V_OK_AY", "V_OK_AZ", "V_OK_P", "V_OK_Q", "V_OK_R", "V_OK_ST",  # input validity (stage 1)
    "V_OK_W0", "V_OK_W1", "V_OK_W2", "V_OK_W3", "V_NW", "V_CORE",  # wheel speeds valid, their count; ax, ay, r
    "V_PR", "V_QR", "V_RR", "V_PD", "V_QD", "V_RD",  # bias-free rates, angular accelerations (stage 2)
    "V_FX", "V_FY", "V_AXK", "V_AYK", "V_AZK",  # filtered specific force; body accelerations (stage 3)
    "V_DELTA", "V_STEER_DEG", "V_VX", "V_VY", "V_VREF", "V_SLIPPING", "V_SLIDING", "V_SPINNING",  # stage 4
    "V_PHI", "V_THETA", "V_AX_OBS", "V_AY_OBS", "V_GATE_CAR", "V_NTQ", "V_MU_NN",  # stages 4-6
    "V_ALIGNED",  # the attitude has converged since start (stage 4): slip-based estimation may answer
    "V_BIAS_UNC",  # rad/s: the gyro biases' uncertainty left while not learned at standstill (stage 4)
    "V_STEER_UNC",  # rad: a relative steering angle's offset uncertainty left while not learned (stage 4)
    "V_R",  # m: the rolling radius in use, the nominal one times the learned ratio (stage 4)
))
N_V = len(VALUE_FIELDS)

SH_LPF_C, SH_DLPF_C, SH_ARX_C = (N_LPF, 5), (N_RATES, 5), (4, 5)  # biquad and ARX coefficient tables
SH_LPF_Z, SH_DLPF_Z, SH_ARX_Z = (N_LPF, 3), (N_RATES, 3), (4, 4)  # their states
SH_RLS, SH_UVF, SH_GE, SH_LINLP, SH_TQ_Z, SH_PEAK = (4, 3), (4, 3), (4, 2), (4, 4), (4, 3), (4, 3)

# --- the tire identification's state (state.tire_id; kernels/tireid.py), by name and length -----------------------
# theta (the front and rear axle's stiffness, each relative to its nominal, the offset term, the drag term) and its
# covariance, long memory (the values in use, persisted across restarts: runtime/tirestate.py) and short memory (the
# change detector); the low-passed regressors (front, rear, y, (v_x / TID_V_REF)^2), the regressor vector and
# workspace, how long the gate has stood open (s), the cycles since the last update, per axle how long the short
# estimate has stood apart (s), how long the tire-change fault stays reported (s), the updates made
N_TID_PAR = 4
TID_FIELDS = (("TID_TH", (N_TID_PAR,)), ("TID_P", (N_TID_PAR * N_TID_PAR,)), ("TID_THS", (N_TID_PAR,)),
              ("TID_PS", (N_TID_PAR * N_TID_PAR,)), ("TID_LP", (4,)), ("TID_F", (N_TID_PAR,)), ("TID_W", (N_TID_PAR,)),
              ("TID_ON_S", (1,)), ("TID_N", (1,)), ("TID_CHG_S", (2,)), ("TID_FAULT_S", (1,)), ("TID_UPDATES", (1,)))
TID_OFF, N_TID = _offsets(TID_FIELDS)
(TID_TH, TID_P, TID_THS, TID_PS, TID_LP, TID_F, TID_W, TID_ON_S, TID_N, TID_CHG_S, TID_FAULT_S, TID_UPDATES) = (
    TID_OFF[n][0] for n, _ in TID_FIELDS)
_check_names(globals(), TID_OFF)
TID_LEARNED = (TID_TH, TID_P + N_TID_PAR * N_TID_PAR)  # the slice a tire-state file carries (theta and P, long memory)
TID_V_REF = 30.0  # m/s: the drag regressor's speed scale
TID_RATE_HZ = 50.0  # the identification's update rate (its regressors low-passed well below it)
PF_FIELDS = (("p", (N_P,)), ("lpf", SH_LPF_C), ("dlpf", SH_DLPF_C), ("arx", SH_ARX_C), ("limit", (N_INPUTS,)))
PI_FIELDS = (("timeout_ns", (N_INPUTS,)), ("nn_shape", (3,)), ("still_timeout_ns", (N_INPUTS,)))
SF_FIELDS = (("x", (N_X,)), ("lpf", SH_LPF_Z), ("dlpf", SH_DLPF_Z), ("d_last", (N_RATES,)),
             ("d_raw", (N_RATES,)), ("arx", SH_ARX_Z), ("rls", SH_RLS), ("rls_fast", SH_RLS), ("u_vf", SH_UVF),
             ("ge", SH_GE), ("held", (4,)), ("hi_lp", (4,)), ("lin_lp", SH_LINLP),
             ("exc_s", (4,)), ("w_last", (4,)), ("w_draw", (4,)), ("tq_lpf", SH_TQ_Z), ("peak", SH_PEAK),
             ("rs_unc", (4,)), ("tire_id", (N_TID,)), ("scratch", (N_SCRATCH,)), ("v", (N_V,)))
SI_FIELDS = (("d_last_t", (N_RATES,)), ("held_t", (4,)), ("ti", (2,)), ("w_last_t", (4,)))
PF_OFF, N_PF_FIXED = _offsets(PF_FIELDS)  # the network's flat weights follow at N_PF_FIXED
PI_OFF, N_PI = _offsets(PI_FIELDS)
SF_OFF, N_SF = _offsets(SF_FIELDS)
SI_OFF, N_SI = _offsets(SI_FIELDS)
# offsets as plain constants for the njit step
PF_P, PF_LPF, PF_DLPF, PF_ARX, PF_LIMIT = (PF_OFF[k][0] for k in ("p", "lpf", "dlpf", "arx", "limit"))
PF_NN = N_PF_FIXED
PI_TIMEOUT, PI_NN_SHAPE, PI_STILL_TIMEOUT = (PI_OFF[k][0] for k in ("timeout_ns", "nn_shape", "still_timeout_ns"))
(SF_X, SF_LPF, SF_DLPF, SF_DLAST, SF_DRAW, SF_ARX, SF_RLS, SF_RLSF, SF_UVF, SF_GE, SF_HELD, SF_HILP, SF_LINLP, SF_EXC,
 SF_WLAST, SF_WDRAW, SF_TQLPF, SF_PEAK, SF_RSUNC, SF_TID, SF_SCRATCH, SF_V) = (
    SF_OFF[k][0] for k in ("x", "lpf", "dlpf", "d_last", "d_raw", "arx", "rls", "rls_fast", "u_vf", "ge", "held",
                           "hi_lp", "lin_lp", "exc_s", "w_last", "w_draw", "tq_lpf", "peak", "rs_unc", "tire_id",
                           "scratch", "v"))
# the values as offsets into the flat float state (the stages read them as sf[V_*])
V_OFF, _ = _offsets(VALUE_FIELDS)
(V_DT, V_FAULTS, V_OK_AX, V_OK_AY, V_OK_AZ, V_OK_P, V_OK_Q, V_OK_R, V_OK_ST, V_OK_W0, V_OK_W1, V_OK_W2, V_OK_W3, V_NW,
 V_CORE, V_PR, V_QR, V_RR, V_PD, V_QD, V_RD, V_FX, V_FY, V_AXK, V_AYK, V_AZK, V_DELTA, V_STEER_DEG, V_VX, V_VY, V_VREF,
 V_SLIPPING, V_SLIDING, V_SPINNING, V_PHI, V_THETA, V_AX_OBS, V_AY_OBS, V_GATE_CAR, V_NTQ, V_MU_NN, V_ALIGNED,
 V_BIAS_UNC, V_STEER_UNC, V_R) = (
    SF_V + V_OFF[n][0] for n, _ in VALUE_FIELDS)
_check_names(globals(), V_OFF, SF_V)
SI_DLAST_T, SI_HELD_T, SI_TI, SI_WLAST_T = (SI_OFF[k][0] for k in ("d_last_t", "held_t", "ti", "w_last_t"))


def _views(buf, offsets, fields):
    return {name: buf[offsets[name][0]:offsets[name][0] + int(np.prod(shape))].reshape(shape)
            for name, shape in fields}


class Params(NamedTuple):
    f: np.ndarray  # flat float64: p, lpf, dlpf, arx, then the network
    i: np.ndarray  # flat int64: timeout_ns, nn_shape
    p: np.ndarray  # float64[N_P] scalar parameters (P_*)
    lpf: np.ndarray  # float64[N_LPF, 5] biquad coefficients of the IMU channels
    dlpf: np.ndarray  # float64[N_RATES, 5] biquad coefficients of the angular accelerations
    arx: np.ndarray  # float64[4, 5] ARX (12) per corner
    limit: np.ndarray  # float64[N_INPUTS] plausibility limit |u| <= limit
    nn: np.ndarray  # float64 flat network (kernels/mlp.py)
    timeout_ns: np.ndarray  # int64[N_INPUTS]; 0 where an input is absent
    nn_shape: np.ndarray  # int64[3]: n_in, h1, h2
    still_timeout_ns: np.ndarray  # int64[N_INPUTS]: how long a standstill value stays valid (0: as any value)


class State(NamedTuple):
    f: np.ndarray  # flat float64 buffer behind the views below
    i: np.ndarray  # flat int64 buffer
    x: np.ndarray  # float64[N_X]
    lpf: np.ndarray  # float64[N_LPF, 3]
    dlpf: np.ndarray  # float64[N_RATES, 3]
    d_last: np.ndarray  # float64[N_RATES] last gyro sample
    d_raw: np.ndarray  # float64[N_RATES] held raw derivative
    arx: np.ndarray  # float64[4, 4]
    rls: np.ndarray  # float64[4, 3]
    rls_fast: np.ndarray  # float64[4, 3] the fast utilisation RLS
    u_vf: np.ndarray  # float64[4, 3] the friction-drop detector: low-passed instantaneous mu_x, mu_y; flag
    ge: np.ndarray  # float64[4, 2]
    held: np.ndarray  # float64[4] held estimate per wheel
    hi_lp: np.ndarray  # float64[4] low-passed upper bound per wheel
    lin_lp: np.ndarray  # float64[4, 4] (l, sigma) over the fast RLS's window, then over the paper's
    exc_s: np.ndarray  # float64[4] how long the excitation has stood at eps_min
    w_last: np.ndarray  # float64[4] last wheel-speed sample (its derivative for the torque force)
    w_draw: np.ndarray  # float64[4] held raw wheel angular acceleration
    tq_lpf: np.ndarray  # float64[4, 3] low-pass of the torque forces (T - J dw/dt) / R
    rs_unc: np.ndarray  # float64[4] roll_share's lower-bound uncertainty per unit load, over the RLS window
    peak: np.ndarray  # float64[4, 3] peak_track: low-passed utilisation, the peak passed (NaN outside one), slip
    tire_id: np.ndarray  # float64[N_TID] the tire identification (TID_*)
    scratch: np.ndarray  # float64[N_SCRATCH]
    v: np.ndarray  # float64[N_V] the values between the step's stages (V_* - SF_V)
    d_last_t: np.ndarray  # int64[N_RATES] time of the last gyro sample
    held_t: np.ndarray  # int64[4] when the held estimate was observed
    ti: np.ndarray  # int64[2]
    w_last_t: np.ndarray  # int64[4] time of the last wheel-speed sample


def params_over(f: np.ndarray, i: np.ndarray) -> Params:
    """Params as views of the flat buffers ``f`` (N_PF_FIXED + the network's length) and ``i`` (N_PI)."""
    v = _views(f, PF_OFF, PF_FIELDS)
    iv = _views(i, PI_OFF, PI_FIELDS)
    return Params(f, i, v["p"], v["lpf"], v["dlpf"], v["arx"], v["limit"], f[N_PF_FIXED:], iv["timeout_ns"],
                  iv["nn_shape"], iv["still_timeout_ns"])


def state_over(f: np.ndarray, i: np.ndarray) -> State:
    """State as views of the flat buffers ``f`` (N_SF) and ``i`` (N_SI)."""
    return State(f, i, **_views(f, SF_OFF, SF_FIELDS), **_views(i, SI_OFF, SI_FIELDS))


def new_params(p, lpf, dlpf, arx, limit, nn, timeout_ns, nn_shape, still_timeout_ns=None) -> Params:
    P = params_over(np.zeros(N_PF_FIXED + len(nn)), np.zeros(N_PI, dtype=np.int64))
    P.p[:] = p
    P.lpf[:] = lpf
    P.dlpf[:] = dlpf
    P.arx[:] = arx
    P.limit[:] = limit
    P.nn[:] = nn
    P.timeout_ns[:] = timeout_ns
    P.nn_shape[:] = nn_shape
    if still_timeout_ns is not None:
        P.still_timeout_ns[:] = still_timeout_ns
    return P


TID_V_OFFSET = 0.03 ** 2  # the offset and drag terms' prior and ceiling variance (per unit load)


def tid_init(tid: np.ndarray, v0: float) -> None:
    """The tire identification at its prior: nominal stiffness (theta 1) with variance ``v0``, no offset or drag."""
    tid[:] = 0.0
    n = N_TID_PAR
    for th, pp in ((TID_TH, TID_P), (TID_THS, TID_PS)):
        tid[th:th + n] = (1.0, 1.0, 0.0, 0.0)
        tid[pp:pp + n * n] = np.diag([v0, v0, TID_V_OFFSET, TID_V_OFFSET]).ravel()
    tid[TID_LP:TID_LP + 4] = np.nan



def new_state(p0: float, tid_v0: float = 0.1) -> State:
    f = np.zeros(N_SF)
    i = np.zeros(N_SI, dtype=np.int64)
    v = _views(f, SF_OFF, SF_FIELDS)
    v["lpf"][:] = np.nan  # biquad_step initialises each channel on its first finite sample
    v["dlpf"][:] = np.nan
    v["d_last"][:] = np.nan
    v["w_last"][:] = np.nan
    v["tq_lpf"][:] = np.nan
    v["peak"][:] = np.nan
    v["held"][:] = np.nan
    v["hi_lp"][:] = np.nan
    v["lin_lp"][:] = np.nan
    v["u_vf"][:, :2] = np.nan
    v["x"][X_DROP_S] = 1e9  # no friction drop yet
    v["x"][X_YS_AGE] = 1e9  # no split seen yet
    v["x"][X_YS_DPREV] = np.nan
    v["rls"][:, 2] = p0
    v["rls_fast"][:, 2] = p0
    tid_init(v["tire_id"], tid_v0)
    return state_over(f, i)


def new_outputs() -> tuple:
    return np.full((5, N_OUT), np.nan), np.zeros(N_DIAG)


assert N_INPUTS == 16
