"""Randomised plants and scenarios: the generalisation suite's runs (``mufric-ecu eval --suite randomized``).

A run is a pure function of (plant kind, seed): ``suite_run(seed)`` draws the plant (``draw_plant``) and the
scenario (``draw_scenario``) from ``numpy.random.default_rng`` seeded with both, so any run can be rebuilt
from its seed alone and a seed range is a fixed set of runs. The scenario kind cycles with the seed
(``KINDS[seed % len(KINDS)]``): every block of consecutive seeds holds every kind.

Plant ranges (drawn uniformly, factors against the shipped BMW 320i tire and vehicle):

- slip stiffness K_x and cornering stiffness K_y, per axle: 0.6-1.6 x nominal (four independent factors);
- the curves' shape per direction: sliding / peak ratio 0.55-0.95 (MF C = 2 - (2/pi) asin(ratio), the curve's
  large-slip limit D sin(C pi / 2)), the peak's slip 0.7-1.4 x the nominal curve's (MF E solved for it,
  clipped to [-2, 0.95]: with a low stiffness and a small peak slip the curve reaches its peak where it can);
- combined-slip weighting: r_bx1, r_by1 0.6-1.6 x nominal (how fast one direction's slip takes the other's force);
- friction scaling convention: stiffness kept or similarity scaling, even odds (sim/tire.py ``tire_forces``);
- mass +-20 % (sprung mass, inertias scaled with it), sprung CG height +-20 %, rolling radius +-3 %.

The estimator keeps its vehicle file's nominal values: every drawn difference is one it has to live with.
"""

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config.yamlio import LineDict
from .params import (
    P_HS,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_M,
    P_MS,
    P_MU0,
    P_MU_SCALING,
    P_R,
    P_TIRE,
    P_TIRE_REAR,
    plant_params,
)
from .scenario import Scenario, scenario_from_dict
from .tire import TIRE_COEFFS

PLANT_RANGES = {
    "stiffness_x_front": (0.6, 1.6), "stiffness_x_rear": (0.6, 1.6),
    "stiffness_y_front": (0.6, 1.6), "stiffness_y_rear": (0.6, 1.6),
    "sliding_ratio_x": (0.55, 0.95), "sliding_ratio_y": (0.55, 0.95),
    "peak_slip_x": (0.7, 1.4), "peak_slip_y": (0.7, 1.4),
    "combined_weight_x": (0.6, 1.6), "combined_weight_y": (0.6, 1.6),
    "mass": (0.8, 1.2), "cg_height": (0.8, 1.2), "rolling_radius": (0.97, 1.03),
}
E_RANGE = (-2.0, 0.95)
KINDS = ("braking", "traction", "steady_cornering", "transient_cornering", "friction_step", "friction_patch",
         "split_friction", "cruise")
TORQUES = ("none", "exact", "gain_error")  # wheel torques on the bus: absent, exact, per-wheel gain error
TORQUE_GAIN_ERROR = 0.05  # the gain_error runs: each wheel's reported torque x U(1 - e, 1 + e)
PLANT_SEED_SALT = {"project": 1801, "commonroad": 1802, "train": 1803}  # train: the network's plants (offline/train.py)
G = 9.80665


def _atan_shape(b, c, e):
    """The MF shape's argument at Bx = b: b - E (b - atan b); the peak is where it reaches tan(pi / (2 C))."""
    return b - e * (b - math.atan(b))


def peak_bx(c, e) -> float:
    """B x at the Magic Formula's peak for shape factors C (1 < C < 2) and E (< 1), by bisection."""
    target = math.tan(math.pi / (2.0 * c))
    lo, hi = 0.0, 1.0
    while _atan_shape(hi, c, e) < target:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _atan_shape(mid, c, e) < target else (lo, mid)
    return 0.5 * (lo + hi)


def solve_e(c, bx_peak) -> float:
    """E that puts the MF peak at B x = ``bx_peak`` for shape factor C, clipped to ``E_RANGE``."""
    t = math.tan(math.pi / (2.0 * c))
    den = bx_peak - math.atan(bx_peak)
    e = (bx_peak - t) / den if den > 1e-12 else E_RANGE[0]
    return min(max(e, E_RANGE[0]), E_RANGE[1])


@dataclass(frozen=True)
class PlantDraw:
    """One drawn plant: the factors, the two axles' tire coefficients and the friction scaling convention."""

    seed: int
    factors: dict
    similarity: bool
    tire_front: dict
    tire_rear: dict
    peak_slip: dict = field(default_factory=dict)  # the drawn pure-slip curves' peak (x: ratio, y: rad), per axle

    def apply(self, p: np.ndarray) -> np.ndarray:
        """A copy of the plant vector ``p`` (sim/params.py) with this draw applied."""
        q = p.copy()
        unsprung = float(np.sum(q[P_MU0:P_MU0 + 4]))
        q[P_M] = p[P_M] * self.factors["mass"]
        q[P_MS] = q[P_M] - unsprung
        for i in (P_IXX, P_IYY, P_IZZ):
            q[i] = p[i] * self.factors["mass"]
        q[P_HS] = p[P_HS] * self.factors["cg_height"]
        q[P_R] = p[P_R] * self.factors["rolling_radius"]
        q[P_MU_SCALING] = 1.0 if self.similarity else 0.0
        q[P_TIRE:P_TIRE_REAR] = [self.tire_front[k] for k in TIRE_COEFFS]
        q[P_TIRE_REAR:] = [self.tire_rear[k] for k in TIRE_COEFFS]
        return q

    def stiffness(self) -> tuple[list, list]:
        """The true slip and cornering stiffness per unit load per wheel (fl, fr, rl, rr) at lambda_mu = 1."""
        kx = [self.tire_front["p_kx1"]] * 2 + [self.tire_rear["p_kx1"]] * 2
        ky = [abs(self.tire_front["p_ky1"])] * 2 + [abs(self.tire_rear["p_ky1"])] * 2
        return kx, ky

    def meta(self) -> dict:
        """What a truth file records of the draw (the oracle's true linear tire among it)."""
        kx, ky = self.stiffness()
        return {"plant_seed": self.seed, "factors": dict(self.factors), "similarity": self.similarity,
                "k_x": kx, "k_y": ky, "peak_slip": dict(self.peak_slip),
                "tire_front": dict(self.tire_front), "tire_rear": dict(self.tire_rear)}


def _axle_tire(base: dict, f: dict, axle: str) -> tuple[dict, float, float]:
    t = dict(base)
    t["p_kx1"] = base["p_kx1"] * f[f"stiffness_x_{axle}"]
    t["p_ky1"] = base["p_ky1"] * f[f"stiffness_y_{axle}"]
    t["r_bx1"] = base["r_bx1"] * f["combined_weight_x"]
    t["r_by1"] = base["r_by1"] * f["combined_weight_y"]
    slips = []
    for d, (pc, pd, pk, pe) in (("x", ("p_cx1", "p_dx1", "p_kx1", "p_ex1")), ("y", ("p_cy1", "p_dy1", "p_ky1",
                                                                                   "p_ey1"))):
        c = 2.0 - 2.0 / math.pi * math.asin(f[f"sliding_ratio_{d}"])
        # the nominal curve's peak (B x at it over its own B) sets the scale of the drawn peak slip
        b0 = abs(base[pk]) / (base[pc] * base[pd])
        x0 = peak_bx(base[pc], base[pe]) / b0
        b = abs(t[pk]) / (c * base[pd])
        e = solve_e(c, b * x0 * f[f"peak_slip_{d}"])
        t[pc], t[pe] = c, e
        slips.append(peak_bx(c, e) / b)
    return t, slips[0], slips[1]


def base_tire(vehicle) -> dict:
    """The front tire coefficients (TIRE_COEFFS dict) of ``vehicle``'s plant: what the draws scale."""
    return dict(zip(TIRE_COEFFS, plant_params(vehicle)[P_TIRE:P_TIRE_REAR].tolist(), strict=True))


def draw_plant(seed: int, base_tire: dict, plant: str = "project") -> PlantDraw:
    """The plant of run ``seed``: factors drawn in ``PLANT_RANGES`` around ``base_tire`` (a TIRE_COEFFS dict)."""
    rng = np.random.default_rng([PLANT_SEED_SALT[plant], seed])
    f = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in PLANT_RANGES.items()}
    similarity = bool(rng.integers(2))
    front, sxf, syf = _axle_tire(base_tire, f, "front")
    rear, sxr, syr = _axle_tire(base_tire, f, "rear")
    return PlantDraw(seed, f, similarity, front, rear,
                     {"x_front": sxf, "x_rear": sxr, "y_front_rad": syf, "y_rear_rad": syr})


def _ld(obj, source):
    """Nested dicts -> LineDicts, as the YAML loader makes them (scenario_from_dict reads those)."""
    if isinstance(obj, dict):
        d = LineDict({k: _ld(v, source) for k, v in obj.items()})
        d.lines, d.source = {}, source
        return d
    return obj


def _mu(rng, lo=0.2, hi=1.0) -> float:
    return round(float(rng.uniform(lo, hi)), 3)


def _cornering_steer_deg(v_mps, ay, u, wheelbase_m, ratio, c_alpha=21.9) -> float:
    """Steering-wheel angle for a lateral acceleration ``ay`` at utilisation ``u``: kinematic L / R plus the front
    brush tire's slip angle at u (a neutral car's feed-forward; the plant's answer is what it is)."""
    alpha = math.atan(3.0 * ay / G / max(u, 1e-3) / c_alpha * (1.0 - (1.0 - min(u, 0.99)) ** (1.0 / 3.0)))
    return math.degrees(wheelbase_m * ay / (v_mps * v_mps) + alpha) * ratio


def draw_scenario(seed: int, vehicle, plant: str = "project") -> tuple[Scenario, str]:
    """(scenario, torque variant) of run ``seed``. The kind is ``KINDS[seed % len(KINDS)]``; speeds, friction,
    levels and timing drawn; every run has a 1 s lead-in of straight cruise."""
    rng = np.random.default_rng([PLANT_SEED_SALT[plant] + 100, seed])
    kind = KINDS[seed % len(KINDS)]
    torques = TORQUES[int(rng.integers(len(TORQUES)))]
    L = vehicle.lf_m + vehicle.lr_m
    ratio = vehicle.steering_ratio
    m, R = vehicle.mass_kg, vehicle.rolling_radius_m
    d: dict[str, Any] = {"name": f"{plant}_{seed:05d}_{kind}", "seed": seed, "vehicle": vehicle.name,
               "description": f"randomised {kind} ({plant} plant, seed {seed}, wheel torques {torques})"}
    dur = 6.0
    if kind in ("braking", "friction_step", "split_friction"):
        v0 = float(rng.uniform(50, 110))
        if kind == "braking":
            road: dict[str, Any] = {"mu": _mu(rng)}
            level = max(road["mu"], 0.2)
        elif kind == "friction_step":
            a, b = _mu(rng), _mu(rng)
            while abs(a - b) < 0.25:
                b = _mu(rng)
            ts = round(float(rng.uniform(1.2, 2.5)), 2)
            road = {"mu": [[0, a], [ts, a], [ts, b]]}
            level = max(a, b)
        else:
            hi_mu, lo_mu = _mu(rng, 0.6, 1.0), _mu(rng, 0.15, 0.45)
            road = {"left": hi_mu, "right": lo_mu} if rng.integers(2) else {"left": lo_mu, "right": hi_mu}
            level = hi_mu
        # total brake torque for a deceleration of u * level * g; u > 1 asks for more than the road gives (ABS)
        u = float(rng.uniform(0.6, 1.4))
        t0 = round(float(rng.uniform(0.3, 1.0)), 2)
        tq = round(u * level * G * m * R, 0)
        d.update(initial={"speed_kmh": round(v0, 1), "lead_in_s": 1.0}, road=road,
                 driver={"brake_torque_nm": [[t0, 0], [t0 + 0.2, tq]], "abs": True})
        dur = 5.0
    elif kind == "traction":
        v0 = float(rng.uniform(10, 40))
        mu = _mu(rng, 0.2, 0.9)
        u = float(rng.uniform(0.6, 1.5))
        rear_load = m * G * vehicle.lf_m / L  # the rear-wheel drive's axle
        tq = round(u * mu * rear_load * R, 0)
        t0 = round(float(rng.uniform(0.3, 1.0)), 2)
        d.update(initial={"speed_kmh": round(v0, 1), "lead_in_s": 1.0}, road={"mu": mu},
                 driver={"drive_torque_nm": [[t0, 0], [t0 + 0.3, tq], [t0 + 3.0, tq], [t0 + 3.3, 0]],
                         "tcs": bool(rng.integers(2))})
        dur = 5.0
    elif kind in ("steady_cornering", "transient_cornering", "friction_patch"):
        v0 = float(rng.uniform(40, 90))
        v = v0 / 3.6
        if kind == "friction_patch":
            base, patch = _mu(rng, 0.5, 1.0), _mu(rng, 0.15, 0.45)
            t1 = round(float(rng.uniform(2.0, 3.0)), 2)
            t2 = round(t1 + float(rng.uniform(0.8, 1.6)), 2)
            road = {"mu": [[0, base], [t1, base], [t1, patch], [t2, patch], [t2, base]]}
            mu_for = patch
        else:
            mu_for = _mu(rng, 0.3, 1.0)
            road = {"mu": mu_for}
        u = float(rng.uniform(0.5, 1.0))
        ay = u * mu_for * G
        sign = 1.0 if rng.integers(2) else -1.0
        sw = sign * _cornering_steer_deg(v, ay, u, L, ratio)
        drv: dict = {"speed_kmh": round(v0, 1)}
        if kind == "transient_cornering":
            drv["steer_sine"] = {"amplitude_deg": round(1.2 * sw, 1), "frequency_hz": round(float(rng.uniform(0.3,
                                 0.8)), 2), "start_s": 0.5, "cycles": 2}
        else:
            drv.update(steer_wheel_deg=round(sw, 1), steer_ramp_s=1.0)
        d.update(initial={"speed_kmh": round(v0, 1), "lead_in_s": 1.0}, road=road, driver=drv)
    else:  # cruise: nothing excited, the answer is NOT_OBSERVABLE
        v0 = float(rng.uniform(50, 120))
        d.update(initial={"speed_kmh": round(v0, 1), "lead_in_s": 1.0}, road={"mu": _mu(rng)},
                 driver={"speed_kmh": round(v0, 1)})
        dur = 5.0
    d["duration_s"] = dur
    d["profile"] = "native_no_torque" if torques == "none" else "native"
    if torques == "gain_error":
        d["sensors"] = {"torque_gain": [round(float(g), 3) for g in rng.uniform(1 - TORQUE_GAIN_ERROR,
                                                                               1 + TORQUE_GAIN_ERROR, 4)]}
    return scenario_from_dict(_ld(d, f"<randomised {plant} run {seed}>"), d["name"]), torques


@dataclass(frozen=True)
class SuiteRun:
    seed: int
    plant: str  # "project" or "commonroad"
    kind: str
    torques: str
    scenario: Scenario
    draw: PlantDraw


def suite_run(seed: int, vehicle, base_tire: dict, plant: str = "project") -> SuiteRun:
    sc, torques = draw_scenario(seed, vehicle, plant)
    return SuiteRun(seed, plant, KINDS[seed % len(KINDS)], torques, sc, draw_plant(seed, base_tire, plant))
