"""Plant parameters: the vehicle configuration's geometry and masses plus its ``plant:`` section.

Every ``plant:`` key is optional; a missing key takes the default below, which is the BMW 320i of
commonroad-vehicle-models 3.0.2 (parameters_vehicle2.yaml, symbol in brackets) unless the comment
names another source. ``plant_params`` returns one float64 vector indexed by the ``P_*`` constants;
the plant kernels read it and nothing else.
"""

import numpy as np

from ..config.units import G0
from ..config.yamlio import LineDict, check_keys, number
from ..errors import ConfigError
from .tire import BMW_320I_TIRE, N_TIRE, TIRE_COEFFS, TIRE_MODELS, tire_vector

# key: (default, lo, hi, meaning)
PLANT_KEYS = {
    "sprung_cg_height_m": (0.61373, 0.05, 3.0, "sprung-mass CG above ground [h_s]"),
    "roll_inertia_kgm2": (207.265, 1.0, 1e6, "sprung mass about x through its CG [I_Phi_s]"),
    "pitch_inertia_kgm2": (1565.82, 1.0, 1e6, "sprung mass about y [I_y_s]"),
    "yaw_inertia_kgm2": (1791.60, 1.0, 1e6, "whole vehicle about z [I_z]"),
    "spring_front_npm": (24453.1, 100.0, 1e7, "suspension spring per front corner [K_sf]"),
    "spring_rear_npm": (19635.5, 100.0, 1e7, "[K_sr]"),
    "damper_front_nspm": (1786.24, 0.0, 1e6, "suspension damper per front corner [K_sdf]"),
    "damper_rear_nspm": (1649.08, 0.0, 1e6, "[K_sdr]"),
    "aux_roll_front_nmprad": (6914.88, -1e6, 1e6, "auxiliary roll stiffness per axle, + stiffens; -[K_tsf]: "
                              "CommonRoad adds +K_tsf dphi/T_f to the left spring force, restoring for K_tsf < 0"),
    "aux_roll_rear_nmprad": (2643.60, -1e6, 1e6, "-[K_tsr]"),
    "tire_vertical_npm": (158294.0, 1e3, 1e8, "tire vertical stiffness [K_zt]"),
    "wheel_inertia_kgm2": (1.7, 0.05, 100.0, "wheel spin inertia [I_y_w]"),
    "brake_front_share": (0.66, 0.0, 1.0, "front share of brake torque [T_sb]"),
    "drag_area_m2": (0.0, 0.0, 20.0, "c_d A; 0 in CommonRoad (its model has no drag)"),
    "rolling_resistance": (0.0, 0.0, 0.1, "coefficient f_r; 0 in CommonRoad"),
    "max_steer_deg": (61.08, 1.0, 90.0, "road-wheel steering limit [steering.max = 1.066 rad]"),
    "slip_limit": (0.12, 0.02, 0.5, "ABS/TCS slip-ratio threshold; 0.12 typical of production ABS targets"),
    "abs_rear_select_low": (1.0, 0.0, 1.0, "1: the rear ABS releases both rear brakes by the wheel that slips more "
                            "(select-low, production practice: on split friction the rear keeps its side force and "
                            "the car its lane); 0: each wheel alone"),
}
DRIVETRAINS = {"fwd": (1.0, 0.0), "rwd": (0.0, 1.0), "awd": (0.5, 0.5)}  # (front, rear) drive torque share

(P_M, P_MS, P_MU0, P_MU1, P_MU2, P_MU3, P_LF, P_LR, P_TF, P_TR, P_HS, P_R, P_IXX, P_IYY, P_IZZ,
 P_KSF, P_KSR, P_CSF, P_CSR, P_KAF, P_KAR, P_KT, P_IW, P_BRAKE_FRONT, P_DRIVE_FRONT, P_CDA, P_FRR,
 P_MAX_STEER, P_SLIP_LIMIT, P_STEER_RATIO, P_TIRE_MODEL, P_IMU_X, P_IMU_Y, P_IMU_Z, P_ABS_SELECT_LOW,
 P_MU_SCALING, P_TIRE) = range(37)
P_TIRE_REAR = P_TIRE + N_TIRE  # the rear axle's coefficient block (the front's copy unless drawn: sim/randomize.py)
N_PLANT = P_TIRE_REAR + N_TIRE
MU_SCALINGS = {"stiffness_kept": 0.0, "similarity": 1.0}  # tire_forces says what each means
RHO_AIR = 1.2  # kg/m^3 at 20 degC, sea level


def _tire(plant: LineDict):
    t = plant.get("tire") or LineDict()
    if not isinstance(t, dict):
        raise ConfigError(f"{plant.where('tire')}: 'tire' must be a mapping")
    if not isinstance(t, LineDict):
        t = LineDict(t)
        t.lines, t.source = {}, getattr(plant, "source", "?")
    check_keys(t, set(TIRE_COEFFS) | {"model", "mu_scaling"}, what="plant.tire")
    model = t.get("model", "magic_formula")
    if model not in TIRE_MODELS:
        raise ConfigError(f"{t.where('model')}: tire model {model!r} unknown (choose {', '.join(TIRE_MODELS)})")
    coeffs = {k: number(t, k, -1e3, 1e5, default=BMW_320I_TIRE[k]) for k in TIRE_COEFFS}
    if coeffs["p_dx1"] <= 0 or coeffs["p_dy1"] <= 0 or coeffs["fz0"] <= 0:
        raise ConfigError(f"{t.where()}: p_dx1, p_dy1 and fz0 must be positive")
    scaling = t.get("mu_scaling", "stiffness_kept")
    if scaling not in MU_SCALINGS:
        raise ConfigError(f"{t.where('mu_scaling')}: tire mu_scaling {scaling!r} unknown "
                          f"(choose {', '.join(MU_SCALINGS)})")
    return TIRE_MODELS[model], tire_vector(coeffs), MU_SCALINGS[scaling]


def plant_params(vehicle, overrides: dict | None = None) -> np.ndarray:
    """The plant vector of ``vehicle``; ``overrides`` replaces ``plant:`` keys (tests, cross-checks)."""
    plant = vehicle.plant if hasattr(vehicle.plant, "where") else LineDict(vehicle.plant or {})
    if not hasattr(plant, "lines"):
        plant.lines, plant.source = {}, vehicle.source
    if overrides:
        merged = LineDict({**plant, **overrides})
        merged.lines, merged.source = dict(plant.lines), plant.source
        plant = merged
    check_keys(plant, set(PLANT_KEYS) | {"drivetrain", "tire"}, what="plant section")
    v = {k: number(plant, k, lo, hi, default=d) for k, (d, lo, hi, _) in PLANT_KEYS.items()}
    drivetrain = plant.get("drivetrain", "rwd")  # CommonRoad T_se = 0: all drive torque to the rear
    if drivetrain not in DRIVETRAINS:
        raise ConfigError(f"{plant.where('drivetrain')}: drivetrain {drivetrain!r} unknown "
                          f"(choose {', '.join(DRIVETRAINS)})")
    model, tire, scaling = _tire(plant)
    p = np.zeros(N_PLANT)
    p[P_M], p[P_MS] = vehicle.mass_kg, vehicle.sprung_mass_kg
    p[P_MU0:P_MU0 + 4] = vehicle.unsprung_mass_kg
    p[P_LF], p[P_LR] = vehicle.lf_m, vehicle.lr_m
    p[P_TF], p[P_TR] = vehicle.track_front_m, vehicle.track_rear_m
    p[P_HS], p[P_R] = v["sprung_cg_height_m"], vehicle.rolling_radius_m
    p[P_IXX], p[P_IYY], p[P_IZZ] = v["roll_inertia_kgm2"], v["pitch_inertia_kgm2"], v["yaw_inertia_kgm2"]
    p[P_KSF], p[P_KSR] = v["spring_front_npm"], v["spring_rear_npm"]
    p[P_CSF], p[P_CSR] = v["damper_front_nspm"], v["damper_rear_nspm"]
    p[P_KAF], p[P_KAR] = v["aux_roll_front_nmprad"], v["aux_roll_rear_nmprad"]
    p[P_KT], p[P_IW] = v["tire_vertical_npm"], v["wheel_inertia_kgm2"]
    p[P_BRAKE_FRONT] = v["brake_front_share"]
    p[P_DRIVE_FRONT] = DRIVETRAINS[drivetrain][0]
    p[P_CDA], p[P_FRR] = v["drag_area_m2"], v["rolling_resistance"]
    p[P_MAX_STEER] = np.radians(v["max_steer_deg"])
    p[P_SLIP_LIMIT] = v["slip_limit"]
    p[P_ABS_SELECT_LOW] = v["abs_rear_select_low"]
    p[P_STEER_RATIO] = vehicle.steering_ratio
    p[P_TIRE_MODEL] = model
    p[P_IMU_X:P_IMU_Z + 1] = vehicle.imu_position_m
    p[P_MU_SCALING] = scaling
    p[P_TIRE:P_TIRE_REAR] = tire
    p[P_TIRE_REAR:] = tire
    return p


def static_loads(p: np.ndarray) -> np.ndarray:
    """Static tire loads F_z0 per corner (fl, fr, rl, rr) in N: sprung share by axle plus the corner's unsprung mass."""
    L = p[P_LF] + p[P_LR]
    ms = p[P_MS]
    share = np.array([p[P_LR], p[P_LR], p[P_LF], p[P_LF]]) / L / 2.0
    return (ms * share + p[P_MU0:P_MU0 + 4]) * G0
