"""CommonRoad's multi-body vehicle model as a second plant of the simulator: an independent check of the estimator.

The model is ``vehicle_dynamics_mb`` of commonroad-vehicle-models 3.0.2 (PyPI ``commonroad-vehicle-models``, import
``vehiclemodels``; Althoff & Wuersching, "CommonRoad: Vehicle Models", 2020), imported and called as shipped, with
the parameter set ``parameters_vehicle2`` (BMW 320i). ``simulate_commonroad`` returns the same ``SimResult`` as
``run.simulate``: same driver (sim/driver.py), same speed PI and ABS/TCS as plant.sim_run, same truth columns and
true inputs, so that the trace writer and the evaluation take it unchanged.

Axes and wheels (as sim/crosscheck.py reads their model): their planar states are ISO 8855 as they stand (x, y, psi,
v_x, v_y, yaw rate, steering angle, positive left); their wheel "LF" is at y = -T_f/2 (its speed is v_x + T_f r / 2),
i.e. our fr: our fl, fr, rl, rr are their RF, LF, RR, LR. Read so, their roll is positive left side down and their
pitch positive nose up: roll = -(their roll), pitch = -(their pitch - its static value). Their slip ratio counts
braking positive and their slip angle is atan(v_y / v_x) - delta: our slip = -(theirs), our slip angle = -(theirs).
Forces as theirs (tire frame, F_y positive left).

Parameters: set 2, with every value our plant vector also has (sim/params.py took them from the same set) taken from
it: masses, geometry, h_s, R_w, inertias, springs, dampers, auxiliary roll stiffness (K_ts = -aux_roll), tire vertical
stiffness, wheel inertia, steering limit. For the shipped BMW 320i these are set 2's own (to the 5-6 digits of
bmw_320i.yaml and params.py); a draw
(sim/randomize.py PlantDraw) changes them through ``draw.apply`` as it changes our plant: m, m_s = m - m_uf - m_ur,
I_Phi_s, I_y_s, I_z (and I_xz_s) with the mass factor, h_s, R_w. What our vector does not have (compliant joints
K_ras, K_rad, lateral compliance K_lt, unsprung roll inertias, camber gains D_f, D_r) stays set 2's. Their model has
neither drag nor rolling resistance: the speed controller's drag feed-forward is 0 here (it compensates the plant's).

Tires, per wheel: the coefficients of sim/tire.py TIRE_COEFFS come from the plant vector's front and rear blocks (the
vehicle's ``plant.tire`` or the draw's tire_front / tire_rear; so p_hx1 = p_vx1 = 0 as in ours); the others (p_dx3,
p_dy3, p_hy1, p_hy3, p_vy1, p_vy3, r_vy3) stay as shipped. Road friction mu_road per wheel and sample (run.road_tables,
plant.road_mu) scales the wheel's own parameter object by lambda = mu_road / p_dx1, MF 5.2's lambda_mu (Pacejka,
*Tire and Vehicle Dynamics*, 3rd ed., Sec. 4.3.2): on p_dx1 and p_dy1, the peak factors (4.E13), (4.E23); on p_vx1,
p_vy1 and p_vy3, the vertical shifts (4.E18), (4.E28)-(4.E29), which carry lambda'_mu in MF 5.2 (their code has no
lambda; unscaled, the 0.037 F_z shift would be a fifth of the lateral peak on a 0.2 road); with the similarity
convention on p_kx1 and p_ky1 too. Their tire has no load-dependent friction: p_dx2 or p_dy2 nonzero is refused.
mu_peak_x = lambda p_dx1 (= mu_road) and mu_peak_y = lambda p_dy1 are the peaks of their pure-slip curves at zero
camber (camber scales the lateral one by 1 - p_dy3 gamma^2: +1.3 % at the largest camber seen, 0.067 rad).

Their combined-slip forces are not capped (sim/tire.py caps ours at the friction ellipse of the peaks). How far
|F| / F_z exceeds mu_peak_x (``combined_slip_excess``: a grid of their slip over +-1 and slip angle over +-0.5 rad,
log-spaced from 1e-4 to resolve the sharp low-friction curves, cambers 0, +-0.01, +-0.03, +-0.05, +-0.08 rad), shipped
tire, ``COMBINED_SLIP_EXCESS``:

=========  ===============================  =========================
mu_road    stiffness kept (Pacejka), max    where (slip, slip angle)
=========  ===============================  =========================
0.1        +35.5 % (camber 0: +34.0 %)      braking 0.013, 0.8 deg
0.2        +32.8 % (+31.6 %)                braking 0.024, 1.3 deg
0.3        +29.5 % (+28.4 %)                braking 0.036, 1.6 deg
0.5        +22.8 % (+21.9 %)                braking 0.057, 2.2 deg
0.9        +13.5 % (+11.2 %)                traction 0.098, 3.0 deg
1.1739     +9.0 % (+7.2 %)                  traction 0.134, 3.8 deg
=========  ===============================  =========================

With similarity scaling the curves only shrink, and the excess is +9.0 % (+7.2 %) at every mu_road. On a low-friction
road with the stiffness kept, both pure-slip curves are near their peaks at small slips where the combined-slip
weights (not scaled with friction) hardly reduce them. The evaluation's label is mu_peak_x: on this plant the tire's
utilised friction can exceed it by these margins (split_mu_braking: 14 % on the 0.2 side, 10 % on the 0.9 side).

Per-wheel tires: their model passes one ``p.tire`` to all four wheels. It runs here as a copy of their function object
(same code object and defaults) whose global ``tireModel`` is a ``_WheelTires`` instead of their tire_model module:
the n-th call of each of the four tire functions within one derivative call is their wheel n (LF, RF, LR, RR, the
order of their source) and is computed by their own function with that wheel's parameter object. Their module is not
patched (nothing to restore after an exception, no effect on other users). Each derivative call checks that every tire
function ran exactly four times and that each combined-slip call got the very slip and slip-angle objects of the pure
call of its index; tests/sim/test_commonroad.py checks the order end to end (split friction, a left turn).

Torques: their acceleration input u_2 becomes torques inside their model (T = m R_w u_2, split by T_sb, T_se); in the
dynamic regime (|v_x| >= 0.1 m/s) it enters nowhere else (acceleration_constraints only clips it), so it is 0 there and
each wheel's own drive (+) / brake (-) torque T_i adds T_i / I_y_w to that wheel's spin derivative. A wheel at rest that
the torques would turn backward stays at rest (derivative 0, as their own clamp does).

Low speed: below |v_x| = 0.1 m/s their model switches to a kinematic single-track model (slips and slip angles 0) whose
longitudinal acceleration is u_2. There u_2 = sum(T_i) / (m R_w), clipped to +-(mean road friction) g (the tires'
limit) and never negative at rest: a braked car stops and stays stopped (v_x >= 0 after every step, it does not
reverse), a driven one pulls away. In that branch the wheels roll without slip (omega = v_x / R_w) and v_y, the yaw
rate and the unsprung lateral velocities are the kinematic model's: their branch leaves v_y to the dynamic equations
with zero slip angles, where nothing damps the camber shifts' forces (creep_stop_go: a stopped car slid sideways at
0.5 m/s). a_x, a_y there are the kinematic motion's (u_2, r v_x). Wheel speeds are >= 0 throughout.

Integration: classical RK4 at 1 ms, the step of sim/crosscheck.py. A rolling wheel's spin has the eigenvalue
-K_x R_w^2 / (I_y_w u_w) (K_x = p_kx1 F_z, u_w its longitudinal speed); RK4 needs h |lambda| < 2.78, which 1 ms breaks
below about 2 m/s (at 5 m/s with a 1.6x drawn stiffness). A sample is therefore cut into ceil(1 ms |lambda| / 2) RK4
steps (at most 64) from the last loads and the current speed, whenever the car rolls or pulls away; at speed it is one
step. Their steering state follows the road-wheel angle through their steering-velocity input, (delta_k - delta) / 1 ms
per sample, within their limits (1.066 rad, 0.4 rad/s: a faster step of the driver lags).

Truth (sim/truth.py), sample k is the state after the sample's inputs acted for 1 ms, as in plant.sim_run; forces,
slips and loads from their tire calls at that state; a_x = sum F_x / m (their v_x equation), a_y = the tires' lateral
forces in the body frame / m (the whole car at the CG, as ours); TR_S the path length, integrated with the state. True
inputs: the IMU (plant.imu_measure at vehicle.imu_position_m) from the sprung mass's accelerations (sumY_s / m_s;
vertical sumZ_s / m_s with their g = 9.81), wheel speeds, steering wheel = their steering state x ratio, the torques
applied.

Their model's own behaviour worth knowing: their tire multiplies the shifts p_hy1 (0.0027 rad) and p_vy1 (0.037 F_z) by
sign(camber), a relay at zero camber. Driving straight, the car settles into a roll-lateral limit cycle: at 80 km/h
a_y +-0.50 m/s^2, roll +-0.0055 rad, period 0.67 s, the same at 0.5 ms steps (the equations', not the step's); with
p_hy1 = p_vy1 = 0 it stays at a_y = 0. Kept, as shipped. Per wheel this is 0.02-0.06 of utilised friction at cruise.

Failures raise ConfigError: a diverging state, and a spin. Their slip ratio 1 - R_w omega / u_w divides by the
wheel's longitudinal speed u_w (clamped at 0): once a spinning car moves a wheel sideways or backward their model
cannot go on. Of the randomised suite's seeds 0-23 two spin so (9: drive torque beyond the rear wheels' grip without
TCS; 10: cornering at the limit with a drawn oversteering tire set, where our plant holds the curve).

Measured (tests/sim/test_commonroad.py, shipped tire, uniform friction 1.1739 = p_dx1, our plant without drag and
rolling resistance): RMS difference as a share of the quantity's range over both runs, straight ABS braking from
90 km/h to a stop / steady cornering at 54 km/h and 3.4 m/s^2: v_x 0.27 % / 0.01 %, wheel speeds 0.39 % / 0.02 %, yaw
rate 0.47 % / 1.9 %, a_y 1.4 % / 2.0 %. Speed: 2.3-3.1x real time on the 7 s split_mu_braking (pure Python, on a
shared 2-core machine; 97 % of it in their vehicle_dynamics_mb, called 5 times per sample: 4 RK4 stages and the
outputs).
"""

import copy
import math
import time
import types
from functools import lru_cache

import numpy as np

from ..config.inputs import N_INPUTS
from ..config.units import G0
from ..config.vehicle import Vehicle
from ..errors import ConfigError
from .driver import driver_inputs
from .params import (
    P_ABS_SELECT_LOW,
    P_BRAKE_FRONT,
    P_CSF,
    P_CSR,
    P_DRIVE_FRONT,
    P_HS,
    P_IW,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_KAF,
    P_KAR,
    P_KSF,
    P_KSR,
    P_KT,
    P_LF,
    P_LR,
    P_M,
    P_MAX_STEER,
    P_MS,
    P_MU0,
    P_MU_SCALING,
    P_R,
    P_SLIP_LIMIT,
    P_STEER_RATIO,
    P_TF,
    P_TIRE,
    P_TIRE_REAR,
    P_TR,
    plant_params,
)
from .plant import (
    N_STATE,
    N_TRUTH,
    TR_ALPHA,
    TR_AX,
    TR_AY,
    TR_DELTA,
    TR_FX,
    TR_FY,
    TR_FZ,
    TR_MUROAD,
    TR_MUUTIL,
    TR_MUX,
    TR_MUY,
    TR_PHI,
    TR_PSI,
    TR_PX,
    TR_PY,
    TR_R,
    TR_S,
    TR_SLIP,
    TR_THETA,
    TR_TORQUE,
    TR_VX,
    TR_VY,
    X_P,
    X_PHI,
    X_PSI,
    X_PX,
    X_PY,
    X_Q,
    X_R,
    X_TH,
    X_VX,
    imu_measure,
    path_steer,
    road_mu,
)
from .randomize import PlantDraw
from .run import SimResult, road_tables
from .scenario import Scenario
from .sensors import apply_sensors
from .tire import TIRE_COEFFS

DT = 1e-3
G_THEIRS = 9.81  # their model's gravity (m/s^2)
V_KIN = 0.1  # m/s: below it their model is kinematic (vehicle_dynamics_mb's own switch)
RK4_H_LAMBDA = 2.0  # h |lambda| per RK4 step (stability limit 2.785 on the negative real axis)
MAX_SUBSTEPS = 64
OURS = (1, 0, 3, 2)  # their wheel index (LF, RF, LR, RR) of our fl, fr, rl, rr; its own inverse
W0 = 23  # their first wheel-spin state (LF)
MIN_TRUNCATED_S = 1.0  # s of manoeuvre: a run that spins later ends there, one that spins sooner fails
SCALED = ("p_dx1", "p_dy1", "p_vx1", "p_vy1", "p_vy3")  # lambda_mu on the peaks and the vertical shifts
SCALED_SIMILARITY = ("p_kx1", "p_ky1")
NOT_THEIRS = ("p_dx2", "p_dy2", "fz0")  # TIRE_COEFFS names their tire does not have

# Measured (module docstring): max |F| / (F_z mu_peak_x) - 1 of the shipped tire, stiffness kept, per mu_road
# (camber within +-0.08 rad); with similarity scaling it is the same at every mu_road.
COMBINED_SLIP_EXCESS = {0.1: 0.355, 0.2: 0.328, 0.3: 0.295, 0.5: 0.228, 0.9: 0.135, 1.1739: 0.090}
COMBINED_SLIP_EXCESS_SIMILARITY = 0.090
EXCESS_CAMBER_RAD = (0.0, 0.01, -0.01, 0.03, -0.03, 0.05, -0.05, 0.08, -0.08)  # the grid's cambers (seen: 0.067)


def _vehiclemodels():
    try:
        import vehiclemodels.utils.tire_model as tm
        from vehiclemodels import vehicle_dynamics_mb as mb
        from vehiclemodels.init_mb import init_mb
    except ImportError as e:
        raise ConfigError(f"the CommonRoad plant needs commonroad-vehicle-models (pip install "
                          f"commonroad-vehicle-models): {e}") from None
    return tm, mb, init_mb


@lru_cache(maxsize=1)
def _parameter_set_2():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    return parameters_vehicle2()  # reads YAML through OmegaConf: once per process


class _WheelTires:
    """Stands in for their tire_model module in one copy of vehicle_dynamics_mb: call n (0..3) of each tire function
    within one derivative call is their wheel n, computed by their function with ``params[n]``; the calls' slips,
    loads and forces are kept for the truth."""

    def __init__(self, tm, params):
        self._lon, self._lat = tm.formula_longitudinal, tm.formula_lateral
        self._lonc, self._latc = tm.formula_longitudinal_comb, tm.formula_lateral_comb
        self.params = params
        self.n = [0, 0, 0, 0]
        self.s = [0.0] * 4
        self.alpha = [0.0] * 4
        self.fz = [0.0] * 4
        self.fx = [0.0] * 4
        self.fy = [0.0] * 4

    def formula_longitudinal(self, kappa, gamma, F_z, p):
        i = self.n[0]
        self.n[0] = i + 1
        self.s[i] = kappa
        self.fz[i] = F_z
        return self._lon(kappa, gamma, F_z, self.params[i])

    def formula_lateral(self, alpha, gamma, F_z, p):
        i = self.n[1]
        self.n[1] = i + 1
        self.alpha[i] = alpha
        return self._lat(alpha, gamma, F_z, self.params[i])

    def formula_longitudinal_comb(self, kappa, alpha, F0_x, p):
        i = self.n[2]
        self.n[2] = i + 1
        # the same objects as the pure-slip call of this index (identity: also holds for NaN)
        if kappa is not self.s[i] or alpha is not self.alpha[i]:
            raise ConfigError("vehiclemodels' vehicle_dynamics_mb no longer calls its tire functions in one wheel "
                              "order: the per-wheel tires of sim/commonroad.py would be mixed up")
        fx = self._lonc(kappa, alpha, F0_x, self.params[i])
        self.fx[i] = fx
        return fx

    def formula_lateral_comb(self, kappa, alpha, gamma, mu_y, F_z, F0_y, p):
        i = self.n[3]
        self.n[3] = i + 1
        if kappa is not self.s[i] or alpha is not self.alpha[i]:
            raise ConfigError("vehiclemodels' vehicle_dynamics_mb no longer calls its tire functions in one wheel "
                              "order: the per-wheel tires of sim/commonroad.py would be mixed up")
        fy = self._latc(kappa, alpha, gamma, mu_y, F_z, F0_y, self.params[i])
        self.fy[i] = fy
        return fy


def _per_wheel_model(mb, tires: _WheelTires):
    """Their vehicle_dynamics_mb with its global ``tireModel`` resolved to ``tires`` (module docstring)."""
    fn = mb.vehicle_dynamics_mb
    if "tireModel" not in fn.__globals__:
        raise ConfigError("vehiclemodels' vehicle_dynamics_mb has no global 'tireModel': this version of "
                          "commonroad-vehicle-models is not the one sim/commonroad.py was written for (3.0.2)")
    g = dict(fn.__globals__)
    g["tireModel"] = tires
    return types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)


def axle_tire(base_tire, coeffs):
    """Their tire parameter object with the TIRE_COEFFS values ``coeffs`` (sequence in TIRE_COEFFS order)."""
    t = copy.copy(base_tire)
    for name, v in zip(TIRE_COEFFS, coeffs, strict=True):
        if name in NOT_THEIRS:
            continue
        if not hasattr(t, name):
            raise ConfigError(f"their tire parameters have no {name!r}")
        setattr(t, name, float(v))
    d = dict(zip(TIRE_COEFFS, coeffs, strict=True))
    if d["p_dx2"] != 0.0 or d["p_dy2"] != 0.0:
        raise ConfigError("CommonRoad's tire has no load-dependent friction: p_dx2 and p_dy2 must be 0 for the "
                          f"CommonRoad plant (got {d['p_dx2']}, {d['p_dy2']})")
    return t


def scale_tire(t, base, lam: float, similarity: bool) -> None:
    """Set tire object ``t`` to ``base`` scaled by lambda_mu = ``lam`` (module docstring)."""
    for name in SCALED:
        setattr(t, name, lam * getattr(base, name))
    if similarity:
        for name in SCALED_SIMILARITY:
            setattr(t, name, lam * getattr(base, name))


def combined_slip_excess(mu_road: float, similarity: bool = False, coeffs=None,
                         camber_rad=EXCESS_CAMBER_RAD, n: int = 120) -> tuple[float, tuple]:
    """(max |F| / (F_z mu_peak_x) - 1, (slip, slip angle rad, camber rad) where) of their combined-slip tire on a
    road ``mu_road``: their slip and slip angle over +-1 and +-0.5 rad, log-spaced from 1e-4 (n per half-axis).
    ``coeffs``: TIRE_COEFFS values (default the shipped BMW 320i set of sim/tire.py)."""
    from .tire import BMW_320I_TIRE

    tm, _, _ = _vehiclemodels()
    base = axle_tire(_parameter_set_2().tire, coeffs if coeffs is not None else
                     [BMW_320I_TIRE[k] for k in TIRE_COEFFS])
    t = copy.copy(base)
    scale_tire(t, base, mu_road / base.p_dx1, similarity)
    half = np.geomspace(1e-4, 1.0, n)
    s_grid = np.concatenate([-half[::-1], [0.0], half]).tolist()
    a_grid = (0.5 * np.concatenate([-half[::-1], [0.0], half])).tolist()
    fz = 4000.0
    worst, where = -1.0, (0.0, 0.0, 0.0)
    for gamma in camber_rad:
        f0x = [tm.formula_longitudinal(s, gamma, fz, t) for s in s_grid]
        lat = [tm.formula_lateral(a, gamma, fz, t) for a in a_grid]
        for a, (f0y, mu_y) in zip(a_grid, lat, strict=True):
            for s, fx0 in zip(s_grid, f0x, strict=True):
                fx = tm.formula_longitudinal_comb(s, a, fx0, t)
                fy = tm.formula_lateral_comb(s, a, gamma, mu_y, fz, f0y, t)
                r = math.hypot(fx, fy)
                if r > worst:
                    worst, where = r, (s, a, gamma)
    return worst / (fz * mu_road) - 1.0, where


def their_parameters(p: np.ndarray, draw: PlantDraw | None = None):
    """Parameter set 2 with the values our plant vector ``p`` has (module docstring); ``draw`` scales I_xz_s."""
    base = _parameter_set_2()
    q = copy.deepcopy(base)
    q.m, q.m_s = float(p[P_M]), float(p[P_MS])
    q.m_uf = float(p[P_MU0] + p[P_MU0 + 1])
    q.m_ur = float(p[P_MU0 + 2] + p[P_MU0 + 3])
    q.a, q.b = float(p[P_LF]), float(p[P_LR])
    q.T_f, q.T_r = float(p[P_TF]), float(p[P_TR])
    q.h_s, q.R_w = float(p[P_HS]), float(p[P_R])
    q.I_Phi_s, q.I_y_s, q.I_z = float(p[P_IXX]), float(p[P_IYY]), float(p[P_IZZ])
    q.I_xz_s = base.I_xz_s * (draw.factors["mass"] if draw is not None else 1.0)
    q.K_sf, q.K_sr = float(p[P_KSF]), float(p[P_KSR])
    q.K_sdf, q.K_sdr = float(p[P_CSF]), float(p[P_CSR])
    q.K_tsf, q.K_tsr = -float(p[P_KAF]), -float(p[P_KAR])
    q.K_zt, q.I_y_w = float(p[P_KT]), float(p[P_IW])
    q.T_sb, q.T_se = float(p[P_BRAKE_FRONT]), float(p[P_DRIVE_FRONT])  # unused: u_2 = 0 where they would act
    q.steering.max, q.steering.min = float(p[P_MAX_STEER]), -float(p[P_MAX_STEER])
    return q


def initial_state(par, init_mb, v0_mps: float) -> tuple[list, float]:
    """(their state at rest on its suspension rolling at ``v0_mps``, static pitch): init_mb's state puts the sprung
    mass where the unloaded springs are (it would drop by the tire deflection at the start); here it is lowered and
    pitched so that every suspension deflection z_S is 0 (their F_S are then the static loads, their camber 0)."""
    x = list(map(float, init_mb([0.0, 0.0, 0.0, v0_mps, 0.0, 0.0, 0.0], par)))
    theta0 = (x[21] - x[16]) / (par.a + par.b)  # z_S,f = x16 - x11 + a theta = 0 and z_S,r = x21 - x11 - b theta = 0
    x[8] = theta0
    x[11] = x[16] + par.a * theta0
    return x + [0.0], theta0  # + path length


def _wheel_longitudinal_speeds(x, par) -> list:
    """Their u_w of wheels LF, RF, LR, RR (vehicle_dynamics_mb's formula; for error messages only)."""
    cd, sd = math.cos(x[2]), math.sin(x[2])
    lat_f = (x[10] + par.a * x[5]) * sd
    return [(x[3] + 0.5 * par.T_f * x[5]) * cd + lat_f, (x[3] - 0.5 * par.T_f * x[5]) * cd + lat_f,
            x[3] + 0.5 * par.T_r * x[5], x[3] - 0.5 * par.T_r * x[5]]


def simulate_commonroad(sc: Scenario, vehicle: Vehicle, draw: PlantDraw | None = None) -> SimResult:
    """Scenario ``sc`` on CommonRoad's multi-body model of ``vehicle`` (the plant ``draw`` changes, if given); the
    same SimResult as run.simulate (module docstring). A run that diverges raises ConfigError."""
    tm, mb, init_mb = _vehiclemodels()
    p = plant_params(vehicle)
    if draw is not None:
        p = draw.apply(p)
    par = their_parameters(p, draw)
    similarity = p[P_MU_SCALING] != 0.0
    front = axle_tire(par.tire, p[P_TIRE:P_TIRE_REAR])
    rear = axle_tire(par.tire, p[P_TIRE_REAR:])
    base = [front, front, rear, rear]  # their order
    wheel = [copy.copy(t) for t in base]
    tires = _WheelTires(tm, wheel)
    vdm = _per_wheel_model(mb, tires)

    n = sc.n_samples
    steer, speed, drive, brake, path_x, path_y = driver_inputs(sc, p)
    basis, rx, ry = road_tables(sc)
    steer_l, speed_l, drive_l, brake_l = steer.tolist(), speed.tolist(), drive.tolist(), brake.tolist()
    x, theta0 = initial_state(par, init_mb, sc.speed0_kmh / 3.6)

    R, m, iw = par.R_w, par.m, par.I_y_w
    inv_iw = 1.0 / iw
    t_half = 0.5 * max(par.T_f, par.T_r)
    max_steer = float(p[P_MAX_STEER])
    ratio = float(p[P_STEER_RATIO])
    d_front, b_front = float(p[P_DRIVE_FRONT]), float(p[P_BRAKE_FRONT])
    slip_limit = float(p[P_SLIP_LIMIT])
    select_low = p[P_ABS_SELECT_LOW] != 0.0
    abs_on, tcs_on = bool(sc.abs), bool(sc.tcs)
    truth = np.zeros((n, N_TRUTH))
    sens = np.zeros((n, N_INPUTS))
    xo = np.zeros(N_STATE)  # our state layout, for path_steer and imu_measure
    acc = np.zeros(6)
    imu = np.zeros(6)
    mu = np.zeros(4)
    mu_set = [-1.0] * 4  # the mu_road each wheel's tire is scaled for (their order)
    torque = [0.0] * 4  # per wheel, their order, N m
    gb = [1.0] * 4  # ABS / TCS gains, our order (as plant.X_GB, X_GD)
    gd = [1.0] * 4
    slip_prev = [0.0] * 4
    kin = [0.0]  # the kinematic branch's acceleration (m/s^2) for this sample
    ierr = 0.0
    delta_prev = 0.0
    fz_est = [0.25 * m * G_THEIRS] * 4

    def deriv(xs, u):
        """Their derivative of ``xs`` (+ path length), with the wheel torques and the low-speed handling."""
        v = xs[3]
        if -V_KIN < v < V_KIN:  # their kinematic branch: u_2 is its acceleration
            a = kin[0]
            if v <= 0.0 and a < 0.0:
                a = 0.0
            u = [u[0], a]
        c = tires.n
        c[0] = c[1] = c[2] = c[3] = 0
        f = vdm(xs, u, par)
        if c != [4, 4, 4, 4]:
            raise ConfigError(f"vehiclemodels' vehicle_dynamics_mb called its tire functions {c} times, not 4 each: "
                              "the per-wheel tires of sim/commonroad.py rely on one call per wheel")
        if -V_KIN < v < V_KIN:
            wd = f[3] / R  # rolling without slip, as the branch's zero slips say
            f[W0] = f[W0 + 1] = f[W0 + 2] = f[W0 + 3] = wd
        else:
            for j in range(4):
                w = f[W0 + j] + torque[j] * inv_iw
                if w < 0.0 and xs[W0 + j] <= 0.0:
                    w = 0.0  # a wheel at rest is held by its brake, not turned backward
                f[W0 + j] = w
        f.append(math.hypot(f[0], f[1]))
        return f

    lwb = par.a + par.b

    def kinematic(xs):
        """The kinematic branch's lateral states: wheels rolling without slip, v_y, yaw rate and the unsprung lateral
        velocities of the kinematic single-track model (their branch leaves v_y to the dynamic equations with zero
        slip angles, where nothing damps it: a stopped car slid sideways)."""
        v = xs[3]
        xs[W0] = xs[W0 + 1] = xs[W0 + 2] = xs[W0 + 3] = v / R
        tan_beta = math.tan(xs[2]) * par.b / lwb
        xs[10] = v * tan_beta
        xs[5] = v * math.cos(math.atan(tan_beta)) * math.tan(xs[2]) / lwb
        xs[15] = xs[10] + par.a * xs[5]
        xs[20] = xs[10] - par.b * xs[5]

    # load (or compile) the njit helpers once, so that the timed loop measures the plant only
    road_mu(basis, 0.0, 0.0, p, rx, ry, mu)
    path_steer(xo, p, path_x, path_y, 0.8)
    imu_measure(xo, p, acc, imu)

    t0 = time.perf_counter()
    k = 0
    try:
        for k in range(n):
            # road friction per wheel -> lambda_mu on the wheel's own tire
            road_mu(basis, k * 1e-3, x[29], p, rx, ry, mu)
            for i in range(4):
                j = OURS[i]
                mui = float(mu[i])
                if mui != mu_set[j]:
                    mu_set[j] = mui
                    scale_tire(wheel[j], base[j], mui / base[j].p_dx1, similarity)
            # driver: steering (NaN: pure pursuit on the path)
            if steer_l[k] != steer_l[k]:
                xo[X_PX], xo[X_PY], xo[X_PSI], xo[X_VX] = x[0], x[1], x[4], x[3]
                delta = path_steer(xo, p, path_x, path_y, 0.8)
            else:
                delta = steer_l[k]
            delta = min(max(delta, -max_steer), max_steer)
            # driver: speed PI as plant.sim_run (drag feed-forward 0: their model has no drag)
            f_cmd = 0.0
            sp = speed_l[k]
            if sp == sp:
                e = sp - x[3]
                ierr = min(max(ierr + e * 1e-3, -5.0), 5.0)
                f_cmd = m * (1.5 * e + 0.3 * ierr)
            tsum = 0.0
            for i in range(4):
                is_front = i < 2
                share_d = d_front if is_front else 1.0 - d_front
                share_b = b_front if is_front else 1.0 - b_front
                td = drive_l[k][i] + (0.5 * share_d * f_cmd * R if f_cmd > 0.0 else 0.0)
                tb = brake_l[k][i] + (-0.5 * share_b * f_cmd * R if f_cmd < 0.0 else 0.0)
                if k > 0:  # ABS / TCS on the previous sample's slip, as plant.sim_run
                    kap = slip_prev[i]
                    kap_b = kap
                    if not is_front and select_low:
                        kap_b = min(slip_prev[2], slip_prev[3])
                    if abs_on:
                        gb[i] = max(gb[i] - 0.05, 0.0) if kap_b < -slip_limit else min(gb[i] + 0.01, 1.0)
                    if tcs_on:
                        gd[i] = max(gd[i] - 0.05, 0.0) if kap > slip_limit else min(gd[i] + 0.01, 1.0)
                tq = td * gd[i] - max(tb, 0.0) * gb[i]
                torque[OURS[i]] = tq
                tsum += tq
            mu_mean = 0.25 * float(mu[0] + mu[1] + mu[2] + mu[3])
            kin[0] = min(max(tsum / (R * m), -mu_mean * G_THEIRS), mu_mean * G_THEIRS)
            # steering velocity that brings their steering state to delta at the end of the sample
            u = [(delta - x[2]) / DT, 0.0]
            # RK4 steps: enough that the stiffest rolling wheel stays stable (module docstring)
            nsub = 1
            if x[3] > 0.0 or kin[0] > 0.0:  # rolling, or pulling away: it may enter the dynamic branch
                uw = max(x[3] - t_half * abs(x[5]), V_KIN)
                kx = max(wheel[j].p_kx1 * fz_est[j] for j in range(4))
                nsub = min(MAX_SUBSTEPS, max(1, math.ceil(kx * R * R * inv_iw / uw * DT / RK4_H_LAMBDA)))
            h = DT / nsub
            for _ in range(nsub):
                k1 = deriv(x, u)
                k2 = deriv([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], u)
                k3 = deriv([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], u)
                k4 = deriv([a + h * b for a, b in zip(x, k3, strict=True)], u)
                h6 = h / 6.0
                x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
                if x[3] < V_KIN:
                    if x[3] < 0.0:
                        x[3] = 0.0  # a braked car stops; it does not reverse
                    kinematic(x)
                for j in range(W0, W0 + 4):
                    if x[j] < 0.0:
                        x[j] = 0.0
            if not abs(sum(x)) < 1e9:
                raise ConfigError(f"{sc.source or sc.name}: the CommonRoad simulation diverged at t = {k * 1e-3:.3f} s "
                                  "(non-finite or runaway state); check the plant parameters and the driver inputs")
            # outputs at the state reached: their tire calls and accelerations
            f = deriv(x, u)
            fx, fy, fz = tires.fx, tires.fy, tires.fz
            cd, sd = math.cos(x[2]), math.sin(x[2])
            ax = f[3] - x[5] * x[10]
            if x[3] < V_KIN:  # kinematic: no tire slip, the yaw-frame accelerations of the kinematic motion
                ay = ay_s = x[5] * x[3]
            else:
                ay = (fy[2] + fy[3] + (fy[0] + fy[1]) * cd + (fx[0] + fx[1]) * sd) / m
                ay_s = f[10] + x[5] * x[3]
            tr = [0.0] * N_TRUTH
            tr[TR_VX], tr[TR_VY], tr[TR_R] = x[3], x[10], x[5]
            tr[TR_AX], tr[TR_AY] = ax, ay
            tr[TR_PX], tr[TR_PY], tr[TR_PSI], tr[TR_S] = x[0], x[1], x[4], x[29]
            tr[TR_PHI], tr[TR_THETA], tr[TR_DELTA] = -x[6], -(x[8] - theta0), x[2]
            se = [0.0] * N_INPUTS
            for i in range(4):
                j = OURS[i]
                fxi, fyi, fzi = fx[j], fy[j], fz[j]
                lam = mu_set[j] / base[j].p_dx1
                tr[TR_FX + i], tr[TR_FY + i], tr[TR_FZ + i] = fxi, fyi, fzi
                tr[TR_SLIP + i], tr[TR_ALPHA + i] = -tires.s[j], -tires.alpha[j]
                tr[TR_MUX + i], tr[TR_MUY + i] = lam * base[j].p_dx1, lam * base[j].p_dy1
                tr[TR_MUUTIL + i] = math.hypot(fxi, fyi) / fzi if fzi > 0.0 else 0.0
                tr[TR_TORQUE + i] = torque[j]
                tr[TR_MUROAD + i] = mu_set[j]
                slip_prev[i] = tr[TR_SLIP + i]
                fz_est[j] = max(fzi, 0.0)
                se[6 + i] = x[W0 + j]
                se[12 + i] = torque[j]
            truth[k] = tr
            # IMU on the sprung mass, ISO axes
            xo[X_PHI], xo[X_TH] = -x[6], -(x[8] - theta0)
            xo[X_P], xo[X_Q], xo[X_R] = -x[7], -x[9], x[5]
            acc[0], acc[1], acc[2] = ax, ay_s, f[5]
            acc[3] = -f[12] + (G_THEIRS - G0)  # imu_measure adds G0: the specific force is their sumZ_s / m_s
            acc[4], acc[5] = -f[7], -f[9]
            imu_measure(xo, p, acc, imu)
            se[0:6] = imu.tolist()
            se[10] = math.degrees(x[2]) * ratio
            se[11] = math.degrees(x[2] - delta_prev) * 1e3 * ratio if k > 0 else 0.0
            delta_prev = x[2]
            sens[k] = se
    except (ZeroDivisionError, OverflowError, ValueError) as e:
        where = (f"{sc.source or sc.name}: the CommonRoad simulation failed at t = {k * 1e-3:.3f} s "
                 f"({type(e).__name__}: {e})")
        if isinstance(e, ZeroDivisionError) and abs(sum(x)) < 1e6 and min(_wheel_longitudinal_speeds(x, par)) < 0.5:
            spun = (f"the car spun (v_x {x[3]:.1f} m/s, v_y {x[10]:.1f} m/s, yaw rate {x[5]:.2f} rad/s) and a wheel's "
                    "longitudinal speed reached 0, where their slip ratio 1 - R_w omega / u_w is undefined")
            if k * 1e-3 >= sc.lead_in_s + MIN_TRUNCATED_S:
                # the run up to the spin is a run: a car that spins on a drawn tire is a finding, not a failure
                return SimResult(sc, vehicle, truth[:k], sens[:k], apply_sensors(sens[:k], sc.seed, sc.noise,
                                                                                sc.torque_gain),
                                 time.perf_counter() - t0, note=f"ends at {k * 1e-3:.3f} s: {spun}")
            raise ConfigError(f"{where}: {spun}: their model cannot go on") from None
        raise ConfigError(f"{where}: it diverged; check the plant parameters and the driver inputs") from None
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(truth)):
        raise ConfigError(f"{sc.source or sc.name}: the CommonRoad simulation diverged (non-finite state); check the "
                          "plant parameters and the driver inputs")
    return SimResult(sc, vehicle, truth, sens, apply_sensors(sens, sc.seed, sc.noise, sc.torque_gain), wall)
