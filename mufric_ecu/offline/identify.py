"""Identification of the 6-DoF paper's suspension model (12) and load-transfer weights (10) per corner,
from a simulated run with known normal forces (``mufric-ecu identify``), after the paper's (20).

Per corner: input u = alpha_z + eta_x x''_c + eta_y y''_c, the corner's sprung normal acceleration (2)
and the CG accelerations exactly as the estimator's step computes them (taken from its scratch and
diagnostics while it runs over the run's sensor signals); output y = F_z / (m_s + m_u) - g from the
truth's normal force. The second-order ARX is parameterised as a discretised second-order low-pass
(natural frequency and damping: always stable, the paper's positivity constraint by construction) with
unity static gain, and fitted with eta_x (and eta_y) by output-error least squares: an equation-error ARX
fit at 1 kHz only learns that the output is smooth (poles at 0.995, measured here). The gain is fixed
because in steady state the corner's normal acceleration is its quasi-static input (the load transfer is
eta's part); fitted freely it trades off against eta and the fit degenerates (gains 0.20-0.87 with eta at
the bounds of +-3 on the 40 km/h braking run). The paper minimised the infinity norm; least squares is
used (smooth) and the infinity norm reported. eta_y is fitted only when the run corners (|a_y| reaches
2 m/s^2); otherwise it is not identifiable, the vehicle file keeps its own (the rigid-body default) and the
fragment leaves it out. Fit on one run (the paper: 40 km/h), validated on another (60 km/h): the report
gives the validation error, and the YAML fragment goes into the vehicle file.
"""

import numpy as np

from ..config.inputs import N_INPUTS
from ..config.units import G0
from ..config.vehicle import CORNERS
from ..estimation.discretize import ARX_FS_HZ, arx2_from_second_order
from ..estimation.estimator import Estimator
from ..estimation.layout import D_AX, D_AY, S_AZE, SF_SCRATCH
from ..estimation.params import P_ETAX, P_ETAY, P_MC
from ..estimation.tunables import estimator_config
from ..sim.run import MS_NS, T0_NS, simulate
from ..sim.scenario import load_scenarios
from ..sim.truth import WHEELS

FS_HZ = ARX_FS_HZ  # the vehicle files' ARX rate (params.py resamples it for other cycle rates)
# (f_n Hz, zeta, eta_x, eta_y): start and bounds of the output-error fit
START = (10.0, 0.5, 0.0, 0.0)
LOWER = (0.5, 0.05, -3.0, -3.0)
UPPER = (60.0, 3.0, 3.0, 3.0)
LATERAL_MPS2 = 2.0  # |a_y| a run must reach for eta_y to be fitted


def signals(scenario, vehicle):
    """(alpha_z (n x 4), a_x, a_y, y (n x 4)) of a run: the estimator's corner signals and the truth output."""
    (sc,) = load_scenarios(scenario)
    res = simulate(sc, vehicle)
    est = Estimator(vehicle)
    est.params.f[P_ETAX:P_ETAX + 4] = 0.0  # so that the step's (10) input is alpha_z itself
    est.params.f[P_ETAY:P_ETAY + 4] = 0.0
    n = res.inputs.shape[0]
    az, ax, ay = np.zeros((n, 4)), np.zeros(n), np.zeros(n)
    u_t = np.zeros(N_INPUTS, np.int64)
    sf = est.state.f
    for k in range(n):
        t = T0_NS + k * MS_NS
        u_t[:] = t
        est.step(t, res.inputs[k], u_t)
        az[k] = sf[SF_SCRATCH + S_AZE:SF_SCRATCH + S_AZE + 4]
        ax[k], ay[k] = est.diag[D_AX], est.diag[D_AY]
    from ..sim.plant import TR_FZ

    mc = est.params.f[P_MC:P_MC + 4]
    y = res.truth[:, TR_FZ:TR_FZ + 4] / mc - G0
    return az, ax, ay, y, sc.name


def arx_of(fn_hz, zeta, gain):
    """(a1, a2, b0, b1, b2): the second-order ARX of gain wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    a1, a2, b0, b1, b2 = arx2_from_second_order(fn_hz, zeta, FS_HZ)
    return (a1, a2, gain * b0, gain * b1, gain * b2)


def arx_sim(coef, u):
    """The ARX's response to ``u``, started in its steady state for u[0] (the run starts at constant speed)."""
    from scipy.signal import lfilter, lfilter_zi

    a = [1.0, coef[0], coef[1]]
    b = list(coef[2:])
    return lfilter(b, a, u, zi=lfilter_zi(b, a) * u[0])[0]


def fit_corner(az, ax, ay, y, lateral: bool, eta_y_fixed: float = 0.0):
    """Output-error least squares over (f_n, zeta, eta_x[, eta_y]) with unity gain (eta_y fixed at
    ``eta_y_fixed`` unless ``lateral``); returns ((f_n, zeta, gain, eta_x, eta_y), rms, inf)."""
    from scipy.optimize import least_squares

    n = 4 if lateral else 3

    def resid(th):
        ey = th[3] if lateral else eta_y_fixed
        return arx_sim(arx_of(th[0], th[1], 1.0), az + th[2] * ax + ey * ay) - y

    r = least_squares(resid, START[:n], bounds=(LOWER[:n], UPPER[:n]), x_scale=(5.0, 0.3, 0.3, 0.3)[:n])
    th = [r.x[0], r.x[1], 1.0, r.x[2], r.x[3] if lateral else eta_y_fixed]
    e = resid(r.x)
    return th, float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e)))


def identify(vehicle, fit="sixdof_40kmh_braking", validate="sixdof_60kmh_braking", skip_s=0.5) -> dict:
    az, ax, ay, y, _ = signals(fit, vehicle)
    k0 = int(skip_s * 1000)  # the filters' start-up transient
    lateral = bool(np.max(np.abs(ay[k0:])) >= LATERAL_MPS2)
    out = {"fit": fit, "validate": validate, "eta_y_fitted": lateral, "corners": {}}
    for i, w in enumerate(WHEELS):
        th, rms, inf = fit_corner(az[k0:, i], ax[k0:], ay[k0:], y[k0:, i], lateral, estimator_config(vehicle).eta_y[i])
        th = [float(v) for v in th]
        out["corners"][w] = {"fn_hz": th[0], "zeta": th[1], "gain": th[2], "eta_x": th[3], "eta_y": th[4],
                             "arx": [float(v) for v in arx_of(*th[:3])], "fit_rms": rms, "fit_inf": inf}
    az, ax, ay, y, _ = signals(validate, vehicle)
    for i, w in enumerate(WHEELS):
        c = out["corners"][w]
        e = arx_sim(c["arx"], az[k0:, i] + c["eta_x"] * ax[k0:] + c["eta_y"] * ay[k0:]) - y[k0:, i]
        c["validation_inf"] = float(np.max(np.abs(e)))
        c["validation_rms"] = float(np.sqrt(np.mean(e ** 2)))
        # relative to the output's own variation: what the normal-force estimate inherits
        c["validation_rms_rel"] = float(c["validation_rms"] / max(np.std(y[k0:, i]), 1e-9))
    return out


def yaml_fragment(result) -> str:
    c = result["corners"]
    lines = [f"  # mufric-ecu identify: fit on {result['fit']}, validated on {result['validate']}; validation RMS "
             + ", ".join(f"{w} {c[w]['validation_rms']:.3f}" for w in CORNERS) + " m/s^2",
             "  arx:"]
    lines += [f"    {w}: [{', '.join(f'{v:.9g}' for v in c[w]['arx'])}]" for w in CORNERS]
    lines.append("  eta_x: {" + ", ".join(f"{w}: {c[w]['eta_x']:.3f}" for w in CORNERS) + "}")
    if result["eta_y_fitted"]:
        lines.append("  eta_y: {" + ", ".join(f"{w}: {c[w]['eta_y']:.3f}" for w in CORNERS) + "}")
    return "\n".join(lines) + "\n"
