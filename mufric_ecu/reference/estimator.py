"""Readable reference of the estimator step (estimation/step.py), from the same equations:
plain Python, one cycle at a time. Slow; the oracle of the tests and the benchmark's
"reference step".
"""

import math
from typing import Any

import numpy as np

from .. import constants as C
from ..config.inputs import (
    IN_AX,
    IN_AY,
    IN_AZ,
    IN_PITCH_RATE,
    IN_ROLL_RATE,
    IN_STEER_DEG,
    IN_TQ_FL,
    IN_W_FL,
    IN_YAW_RATE,
)
from ..estimation import layout as L
from ..estimation import step as S
from ..kernels.observer import RID_AX_MAX, RID_DELTA_MAX, RID_R_MIN, RID_V_MIN
from . import kernels as K


class ReferenceEstimator:
    def __init__(self, params):
        """``params``: the same layout.Params the njit step uses (tunables are shared, code is not)."""
        self.P = params
        p = params.p
        self.p = p
        self.lpf = [K.Biquad(params.lpf[i]) for i in range(L.N_LPF)]
        self.dlpf = [K.Biquad(params.dlpf[i]) for i in range(L.N_RATES)]
        self.diff = [K.SampleDiff(p[L.P_DT_MIN], p[L.P_DT_MAX]) for _ in range(L.N_RATES)]
        self.arx = [K.Arx2(params.arx[i]) for i in range(4)]
        self.w_diff = [K.SampleDiff(p[L.P_DT_MIN], p[L.P_DT_MAX]) for _ in range(4)]  # wheel angular accelerations
        self.tq_lpf = [K.Biquad(params.lpf[i]) for i in range(4)]  # torque forces, the 6-DoF signals' low-pass
        self.theta = [np.zeros(2) for _ in range(4)]
        self.Pcov = [p[L.P_P0]] * 4
        self.theta_fast = [np.zeros(2) for _ in range(4)]
        self.Pcov_fast = [p[L.P_P0]] * 4
        self.vf = [np.full(2, np.nan) for _ in range(4)]
        self.falling = [False] * 4
        self.drop_s = 1e9  # since the last friction drop on an excited wheel
        self.ys = (0.0, 1e9, 0.0)  # the yaw-balance split detector: filtered difference, age, side
        self.ys_delta = (math.nan, 0.0)  # its last road-wheel angle and low-passed steering rate
        self.hi_lp = [math.nan] * 4
        self.exc_s = [0.0] * 4
        self.peak = [(math.nan, math.nan, math.nan)] * 4  # peak_track: utilisation, the peak passed, slip
        self.l_now = [math.nan] * 4
        self.restarts = [False] * 4
        self.rs_lp = [0.0] * 4  # roll_share's lower-bound uncertainty per unit load over the RLS window
        v0 = p[L.P_TID_V0]  # the tire identification (step.py stage_tire_id): long and short memory at the prior
        p0 = np.diag([v0, v0, L.TID_V_OFFSET, L.TID_V_OFFSET])
        self.tid: dict[str, Any] = {"th": np.array([1.0, 1.0, 0.0, 0.0]), "P": p0.copy(),
                    "ths": np.array([1.0, 1.0, 0.0, 0.0]), "Ps": p0.copy(),
                    "lp": None, "on_s": 0.0, "n": 0, "chg_s": [0.0, 0.0], "fault_s": 0.0}
        self.sideslip = 0.0
        self.slide_s = 0.0  # time in the current slide
        self.lin_lp = [(math.nan, math.nan)] * 4  # (l, sigma) over the fast RLS's window
        self.lin_lp_s = [(math.nan, math.nan)] * 4  # and over the paper's
        self.ge = [np.zeros(2) for _ in range(4)]
        self.held = [math.nan] * 4
        self.held_t = [0] * 4
        self.vx = self.vy = self.phi = self.theta_pitch = 0.0
        self.bias = {"p": 0.0, "q": 0.0, "r": 0.0, "az": 0.0}
        self.vref_prev = 0.0
        self.vdot = 0.0
        self.init = False
        self.aligned = False
        self.al = None  # the start-up window: [samples, length s, first wheel speed, int f_x dt, int (f_y - v_x r) dt]
        self.bias_t = 0.0  # standstill time the gyro biases were learned
        self.att_e = 0.0  # the attitude's error bound from an unlearned roll/pitch-rate bias (rad)
        self.att_shut = 0.0  # how long the side-slip-rate monitor alone has held the attitude correction off (s)
        self.rid = [0.0, 0.0]  # the rolling radius's instrument-variable sums (step.py X_RID_YY, X_RID_XY)
        self.steer_t = 0.0  # time the steering offset was learned
        self.steer_off = 0.0
        self.t_prev = 0
        self.steps = 0
        n_in, h1, h2 = (int(v) for v in params.nn_shape)
        self.nn = (params.nn, n_in, h1, h2)

    def tire_id(self, out, ok_w, gate_car, aligned, slipping, sliding, ay, delta, dt):
        """step.py stage_tire_id: the driven axle's slip stiffness (relative to its nominal) from the axle-sum force
        per unit load against its slip over the rolling axle's. True while the tire-change fault is reported."""
        p, T = self.p, self.tid
        driven = int(p[L.P_TID])
        d, rl = ((0, 1), (2, 3)) if driven == 1 else ((2, 3), (0, 1))
        k, fz, fx = out[:4, L.O_KAPPA], out[:4, L.O_FZ], out[:4, L.O_FX]
        wheels = all(ok_w[i] and math.isfinite(k[i]) and abs(k[i]) <= S.TID_KAPPA_MAX and fz[i] > 0
                     and math.isfinite(fx[i]) for i in range(4))
        ok = (gate_car and aligned and not slipping and not sliding and self.vx >= S.TID_V_MIN
              and abs(ay) <= S.TID_AY_MAX and abs(delta) <= S.TID_DELTA_MAX and wheels)
        if ok:
            his = [h for h in self.hi_lp if math.isfinite(h)]
            y = fx.sum() / fz.sum()
            ok = 0.0 <= y <= min(p[L.P_TID_UMAX], S.TID_HI_SHARE * min(his + [p[L.P_MU_MAX]]))
        if ok:
            k_roll = 0.5 * (k[rl[0]] + k[rl[1]])
            ck = p[L.P_CKAPPA] * (1.0 if driven == 1 else p[L.P_CK_REAR])  # the driven axle's nominal
            x_d = ck * sum(fz[i] * (k[i] - k_roll) for i in d) / fz.sum()
            vr = self.vx / L.TID_V_REF
            x = np.array([x_d if driven == 1 else 0.0, x_d if driven == 2 else 0.0, y, vr * vr])
            kl = min(1.0, 2.0 * math.pi * S.TID_LP_HZ * dt)
            T["lp"] = x if T["lp"] is None else T["lp"] + kl * (x - T["lp"])
            T["on_s"] += dt
        else:
            T["lp"] = None
            T["on_s"] = 0.0
        T["n"] += 1
        T["fault_s"] = max(T["fault_s"] - dt, 0.0)
        fault = T["fault_s"] > 0.0
        if not (ok and T["on_s"] >= S.TID_SETTLE_S and T["n"] >= p[L.P_TID_DECIM]):
            return fault
        T["n"] = 0
        phi = (T["lp"][0], T["lp"][1], 1.0, T["lp"][3])  # with an offset and the drag's (v_x / v_ref)^2
        T["th"], P, _ = K.tireid_step(T["th"], T["P"], phi, T["lp"][2], p[L.P_TID_R], 1.0, p[L.P_TID_Q], 2)
        T["ths"], Ps, _ = K.tireid_step(T["ths"], T["Ps"], phi, T["lp"][2], p[L.P_TID_R], p[L.P_TID_LAM_FAST], 0.0, 2)
        T["P"] = K.tireid_cap(P, p[L.P_TID_V0], 2, L.TID_V_OFFSET)
        T["Ps"] = K.tireid_cap(Ps, p[L.P_TID_V0], 2, L.TID_V_OFFSET)
        changed = False
        for a in range(2):
            if K.tireid_changed(T["th"], T["P"], T["ths"], T["Ps"], a, S.TID_SD_FAST, S.TID_K_SD, p[L.P_TID_REL]):
                T["chg_s"][a] += p[L.P_TID_DECIM] * dt
                changed = changed or T["chg_s"][a] >= S.TID_CHANGE_S
            else:
                T["chg_s"][a] = 0.0
        if changed:  # another tire: learned again from the short memory
            T["th"], T["P"] = T["ths"].copy(), T["Ps"].copy()
            T["chg_s"] = [0.0, 0.0]
            T["fault_s"] = S.TID_REPORT_S
            fault = True
        return fault

    def align(self, ok, fx, fy_ref, vref, g, dt):
        window = self.P.p[L.P_ATT_ALIGN]
        if window <= 0.0:
            self.aligned = True
            return
        if not ok:
            self.al = None
            return
        if self.al is None:
            self.al = [1, 0.0, vref, 0.0, 0.0]
        else:
            n, t_w, v0, sx, sy = self.al
            self.al = [n + 1, t_w + dt, v0, sx + fx * dt, sy + fy_ref * dt]
        _, t_w, v0, sx, sy = self.al
        if t_w < window:
            return
        self.al = None  # complete: judged here, started again if refused
        a_w = (vref - v0) / t_w
        s_th = (a_w - sx / t_w) / g
        s_phi = sy / (t_w * g)
        lim = math.sin(0.12)  # step.py ALIGN_MAX_RAD; a wheel acceleration of ATT_AX_MAX is slip
        if abs(a_w) >= 1.5 or abs(s_th) > lim or abs(s_phi) > lim:
            return
        self.aligned = True
        th = math.asin(s_th)
        self.theta_pitch = th
        self.phi = math.asin(min(max(s_phi / math.cos(th), -1.0), 1.0))

    def valid(self, u, u_t, k, t):
        to = self.P.timeout_ns[k]
        return to > 0 and math.isfinite(u[k]) and abs(u[k]) <= self.P.limit[k] and (t - u_t[k]) <= to

    def still(self, u, u_t, k, t):
        """A wheel's standstill value of a message that may slow down at standstill (step.py _still)."""
        to = self.P.still_timeout_ns[k]
        return to > 0 and math.isfinite(u[k]) and abs(u[k]) * self.p[L.P_R] <= self.p[L.P_STANDSTILL] and \
            (t - u_t[k]) <= to

    def step(self, t, u, u_t):
        p = self.p
        g = p[L.P_G]
        dt = p[L.P_DT]
        if self.steps > 0:
            dtm = (t - self.t_prev) * 1e-9
            if 0.2 * dt < dtm < 5.0 * dt:
                dt = dtm
        self.t_prev = t
        self.steps += 1
        ok = {k: self.valid(u, u_t, i, t) for k, i in (("ax", IN_AX), ("ay", IN_AY), ("az", IN_AZ),
                                                        ("p", IN_ROLL_RATE), ("q", IN_PITCH_RATE),
                                                        ("r", IN_YAW_RATE), ("st", IN_STEER_DEG))}
        ok_w = [self.valid(u, u_t, IN_W_FL + i, t) or self.still(u, u_t, IN_W_FL + i, t) for i in range(4)]
        core = ok["ax"] and ok["ay"] and ok["r"]
        faults = ((0 if core else C.F_CORE_MISSING) | (0 if ok["az"] else C.F_AZ_MISSING)
                  | (0 if ok["p"] else C.F_ROLL_MISSING) | (0 if ok["q"] else C.F_PITCH_MISSING)
                  | (0 if ok["st"] else C.F_STEER_MISSING) | (0 if all(ok_w) else C.F_WHEEL_MISSING))
        # conditioning
        names = ("ax", "ay", "az", "p", "q", "r")
        slots = (IN_AX, IN_AY, IN_AZ, IN_ROLL_RATE, IN_PITCH_RATE, IN_YAW_RATE)
        filt = {n: self.lpf[c].step(u[s] if ok[n] else math.nan)
                for c, (n, s) in enumerate(zip(names, slots, strict=False))}
        w = [filt[n] - self.bias[n] if ok[n] else 0.0 for n in ("p", "q", "r")]
        wd = []
        for c, n in enumerate(("p", "q", "r")):
            d = self.diff[c].step(u[slots[3 + c]] if ok[n] else math.nan, u_t[slots[3 + c]])
            wd_c = self.dlpf[c].step(d)
            wd.append(wd_c if ok[n] else 0.0)
        # body
        fz = filt["az"] - self.bias["az"] if ok["az"] else g * math.cos(self.phi) * math.cos(self.theta_pitch)
        a = K.gravity_remove((filt["ax"], filt["ay"], fz), self.phi, self.theta_pitch, g)
        a = K.lever_arm_remove(a, w, wd, (p[L.P_IMU_X], p[L.P_IMU_Y], p[L.P_IMU_Z]))
        if not core:
            a[0] = a[1] = math.nan
        # velocities and attitude
        r = w[2]
        # steering offset learned in straight driving against the kinematic single track
        if ok["st"] and core and self.vx > 5.0 and abs(r) < 0.05 and abs(a[1]) < 1.0:
            expected = math.degrees(math.atan(p[L.P_L] * r / self.vx)) * p[L.P_STEER_RATIO]
            self.steer_off += p[L.P_KSTEER] * (u[IN_STEER_DEG] - expected - self.steer_off)
            self.steer_t += dt
        steer_unc = p[L.P_STEER_UNC0] * math.exp(-self.steer_t * p[L.P_KSTEER] / p[L.P_DT])  # not yet learned
        if ok["st"] and steer_unc > p[L.P_ALPHA_DEAD]:  # not used until learned (step.py stage 4)
            ok["st"] = False
            faults |= C.F_STEER_UNLEARNED
        steer_deg = u[IN_STEER_DEG] - self.steer_off
        if ok["st"]:
            delta = steer_deg * math.pi / 180.0 / p[L.P_STEER_RATIO]
        else:  # the kinematic single track's angle, uncertain by the understeer (step.py STEER_KIN_ERR)
            delta = math.atan(p[L.P_L] * r / max(self.vx, p[L.P_VMIN])) if core else 0.0
            steer_unc = 0.007 * abs(a[1]) if core else 0.0
        # the rolling radius in use: the nominal, or times what the yaw rate taught on the axle the car does not drive
        self.r_w = p[L.P_R] * (K.radius_ratio(self.rid) if p[L.P_RID] != 0 else 1.0)
        cands = [K.wheel_vx(u[IN_W_FL + i], self.r_w, p[L.P_XC + i], p[L.P_YC + i], self.vy, r,
                            delta if i < 2 else 0.0) if ok_w[i] else math.nan for i in range(4)]
        ax_o = a[0] if core else 0.0
        ay_o = a[1] if core else 0.0
        n_w = sum(ok_w)
        if n_w > 0 and self.init and abs(self.vx) < p[L.P_VMIN] and all(
                c >= 3.0 for c in cands if math.isfinite(c)):
            self.init = False  # the wheel signal restarted at speed (step.py RESTART_JUMP_MPS, 3 m/s)
        if not self.init and n_w > 0:
            self.vx = sum(c for c in cands if math.isfinite(c)) / n_w
            self.vref_prev = self.vx
            self.init = True
        # within a slide's window (last cycle's monitor) v_y integrates alone: the single track is wrong there
        slide_obs = self.sideslip > p[L.P_SIDESLIP_MAX] and self.slide_s < p[L.P_SLIDE_WINDOW]
        k_vy = 0.0 if slide_obs else p[L.P_KVY]
        # the higher |a_y|, the less the linear tire is the anchor: the integration carries the turn-in longer
        k_vy = K.vy_pull_gain(k_vy, p[L.P_KVY_TURN], ay_o, g, p[L.P_VY_TURN_LO], p[L.P_VY_TURN_HI])
        # while the body's v_y changes (last cycle's side-slip rate) the slip side of the bound pulls slowly
        k_drift = min(k_vy, p[L.P_KVY_DRIFT]) if self.sideslip > p[L.P_VY_DRIFT_RATE] else k_vy
        self.vx, self.vy, vref, slipping = K.velocity_observer(
            self.vx, self.vy, cands, ax_o, ay_o, r, p[L.P_M], p[L.P_LF], p[L.P_L], p[L.P_CAR], dt, p[L.P_KVX],
            p[L.P_KVX_SLIP], p[L.P_SLIP_TOL], k_vy, p[L.P_VMIN], p[L.P_A_THR], p[L.P_A_TOL],
            delta if (ok["st"] and core) else math.nan, g * p[L.P_CALPHA], p[L.P_VYF_TOL] + steer_unc, k_drift)
        if math.isfinite(vref):
            self.vdot += p[L.P_KVDOT] * ((vref - self.vref_prev) / dt - self.vdot)
            self.vref_prev = vref
        standing = math.isfinite(vref) and abs(vref) < p[L.P_STANDSTILL] and not slipping  # locked wheels
        moving = self.vx > p[L.P_VMIN] and not slipping
        faults |= (C.F_STANDSTILL if standing else 0) | (C.F_REVERSING if self.vx < -p[L.P_VMIN] else 0)
        if core:  # side-slip rate a_y - v_x r, peak-held with a slow decay
            e = abs(ay_o - self.vx * r)
            self.sideslip = e if e > self.sideslip else self.sideslip + p[L.P_KSIDESLIP] * (e - self.sideslip)
        sliding = core and self.sideslip > p[L.P_SIDESLIP_MAX]
        faults |= C.F_BODY_SLIDING if sliding else 0
        self.slide_s = self.slide_s + dt if sliding else 0.0
        # a spin: beyond the slide window or the yaw rate at which the corner split still holds
        spinning = sliding and not (abs(r) < p[L.P_SLIDE_R_MAX] and self.slide_s <= p[L.P_SLIDE_WINDOW])
        if p[L.P_RID] != 0:  # the free-rolling axle's wheels, in a gentle turn at speed, differ by track x yaw rate
            a0 = 0 if p[L.P_RID] == 1 else 2
            front = a0 == 0
            if (core and self.vx >= RID_V_MIN and abs(r) >= RID_R_MIN and abs(ax_o) <= RID_AX_MAX and not slipping
                    and not sliding and self.sideslip <= p[L.P_ATT_SS] and ok_w[a0] and ok_w[a0 + 1]
                    and (not front or (ok["st"] and abs(delta) <= RID_DELTA_MAX))):
                K.radius_learn(self.rid, u[IN_W_FL + a0], u[IN_W_FL + a0 + 1], p[L.P_R],
                               p[L.P_YC + a0] - p[L.P_YC + a0 + 1], r, math.cos(delta) if front else 1.0, dt)
        sp, cp = math.sin(self.phi), math.cos(self.phi)  # Euler rates of the body rates (ZYX)
        phi = self.phi + (w[0] + math.tan(self.theta_pitch) * (w[1] * sp + w[2] * cp)) * dt
        th = self.theta_pitch + (w[1] * cp - w[2] * sp) * dt
        # attitude references hold in gentle driving, not in a slide (a_y != v_x r)
        # ... nor while v_y changes (the side-slip rate), for at most the slide window of the time that alone holds it
        # (a bank or the roll's own error)
        ss_ok = self.sideslip <= p[L.P_ATT_SS]
        gentle = abs(filt["ax"]) < 1.5 and abs(filt["ay"]) < 4.0 and not sliding
        if ss_ok:
            self.att_shut = 0.0
        elif core and moving and gentle:
            self.att_shut += dt
        gentle = gentle and (ss_ok or self.att_shut > p[L.P_SLIDE_WINDOW])
        att_on = core and (standing or (moving and gentle))
        if att_on:
            k = p[L.P_KATT]
            s_phi = min(max((filt["ay"] - self.vx * r) / (g * max(math.cos(th), 0.5)), -0.5), 0.5)
            s_th = min(max((self.vdot - filt["ax"]) / g, -0.5), 0.5)
            phi += k * (math.asin(s_phi) - phi)
            th += k * (math.asin(s_th) - th)
        self.phi = min(max(phi, -0.5), 0.5)
        self.theta_pitch = min(max(th, -0.5), 0.5)
        if not self.aligned:  # start-up: the attitude from the gravity over a window (step.py _align)
            v4 = sum(cands) / 4.0  # NaN unless all four are valid
            self.align(core and n_w == 4 and math.isfinite(v4) and not slipping and not sliding
                       and abs(filt["ax"]) < 1.5, filt["ax"], filt["ay"] - self.vx * r, v4, g, dt)
        if standing and core:
            self.bias_t += dt
            kb = p[L.P_KBIAS]
            for n in ("p", "q"):
                if ok[n]:
                    self.bias[n] += kb * (filt[n] - self.bias[n])
            self.bias["r"] += kb * (filt["r"] - self.bias["r"])
        if ok["az"] and core and (standing or (moving and gentle)):  # vertical offset, also in gentle driving
            self.bias["az"] += p[L.P_KBIAS] * (filt["az"] - g * math.cos(self.phi) * math.cos(self.theta_pitch)
                                               - self.bias["az"])
        aligned = self.aligned
        b_unc = p[L.P_GYRO_BIAS] * math.exp(-self.bias_t * p[L.P_KBIAS] / p[L.P_DT])  # not yet learned
        if core:  # grows while the attitude correction is off, b tau_att while it runs; held without the core inputs
            self.att_e += dt * b_unc
            if att_on:
                self.att_e -= p[L.P_KATT] * self.att_e
            self.att_e = min(self.att_e, 1.0)  # step.py ATT_E_MAX
        # corners
        out = np.full((5, L.N_OUT), math.nan)
        dF = K.load_transfer(ax_o, ay_o, p[L.P_M], p[L.P_H], p[L.P_L], p[L.P_LW], p[L.P_LOAD_TRANSFER] != 0)
        gate = core and self.vx > p[L.P_VMIN] and not spinning
        kappas = [math.nan] * 4
        u_fused, lin, sig = [math.nan] * 4, [math.nan] * 4, [math.nan] * 4
        trans = [False] * 4
        self.drop_s += dt
        planar = []
        for i in range(4):
            acx, acy, acz = K.corner_accel(a, wd, r, (self.vx, self.vy), p[L.P_XC + i], p[L.P_YC + i],
                                           p[L.P_CORIOLIS] != 0)
            az_t = self.arx[i].step(acz + p[L.P_ETAX + i] * a[0] + p[L.P_ETAY + i] * a[1])
            axe, aye, fz_i, loaded = K.effective_planar(acx, acy, az_t, p[L.P_MC + i], dF[i], g, p[L.P_FZ_MIN])
            if loaded and p[L.P_LOAD_TRANSFER] != 0 and p[L.P_XFACTOR_STATIC] != 0:
                axe = acx * fz_i / (p[L.P_MC + i] * g)  # steady-state (13) for a_x (step.py)
            axw, ayw = K.steer_rotate(axe, aye, delta if i < 2 else 0.0)
            planar.append([az_t, axw, ayw, fz_i, loaded])
        # each wheel's own force (T - J w') / R, low-passed; not while locked (step.py)
        f_in, f_tq = [math.nan] * 4, [math.nan] * 4
        for i in range(4):
            w_dot = self.w_diff[i].step(u[IN_W_FL + i] if ok_w[i] else math.nan, u_t[IN_W_FL + i])
            turning = ok_w[i] and u[IN_W_FL + i] * self.r_w >= p[L.P_TQ_LOCK] * self.vx
            if turning and self.valid(u, u_t, IN_TQ_FL + i, t):
                f_in[i] = (u[IN_TQ_FL + i] - p[L.P_J_WHEEL] * w_dot) / self.r_w
            f_tq[i] = self.tq_lpf[i].step(f_in[i])
        tq_on = [p[L.P_TQ_SHARE] != 0 and core and self.vx > p[L.P_VMIN] and math.isfinite(f_in[i]) and planar[i][4]
                 for i in range(4)]
        ax_new, n_tq, tq_unc = K.torque_share([q[1] for q in planar], p[L.P_MC:L.P_MC + 4], [q[3] for q in planar],
                                              f_tq, tq_on, p[L.P_TQ_TOL], p[L.P_TQ_SUM_TOL], p[L.P_TQ_SUM_FLOOR])
        faults |= C.F_TORQUE_IMPLAUSIBLE if n_tq < 0 else 0
        if n_tq <= 0 and p[L.P_ROLL_SHARE] != 0 and core and self.vx > p[L.P_VMIN]:
            # no torques: a free-rolling axle in traction carries no drive force (step.py, kernels/corner.py)
            kap = [K.slips(self.vx, self.vy, r, u[IN_W_FL + i], self.r_w, p[L.P_LF] if i < 2 else -p[L.P_LR],
                           p[L.P_YC + i], delta if i < 2 else 0.0, p[L.P_VMIN])[0] if ok_w[i] else math.nan
                   for i in range(4)]
            ax_new, _, rs_unc = K.roll_share(ax_new, p[L.P_MC:L.P_MC + 4], [q[3] for q in planar], kap,
                                             [q[4] for q in planar], int(p[L.P_ROLL_SHARE]),
                                             max(p[L.P_ROLL_FREE], p[L.P_VX_ERR] / self.vx),
                                             # step.py ROLL_DRIVE_RATIO, ROLL_STIFF_MAX times the rolling axle's nominal
                                             3.0,
                                             2.0 * p[L.P_CKAPPA] * (p[L.P_CK_REAR] if p[L.P_ROLL_SHARE] == 1 else 1.0),
                                             p[L.P_FRR])
        else:
            rs_unc = [0.0] * 4
        # over the RLS window, as the utilisation that carries the shared force (step.py)
        for i in range(4):
            un = rs_unc[i] / planar[i][3] if planar[i][3] > 0 else 0.0
            self.rs_lp[i] += (1.0 - p[L.P_LAMBDA]) * (un - self.rs_lp[i])
        for i in range(4):
            planar[i][1] = ax_new[i]
        for i in range(4):
            az_t, axw, ayw, fz_i, loaded = planar[i]
            d_i = delta if i < 2 else 0.0
            phi_reg = az_t + g
            restart = False
            if core and loaded:
                self.theta[i], self.Pcov[i], _ = K.rls_step(self.theta[i], self.Pcov[i], phi_reg, (axw, ayw),
                                                          p[L.P_LAMBDA], p[L.P_PMAX], p[L.P_PHI_MIN])
                self.theta_fast[i], self.Pcov_fast[i], _ = K.rls_step(
                    self.theta_fast[i], self.Pcov_fast[i], phi_reg, (axw, ayw), p[L.P_LAMBDA_FAST], p[L.P_PMAX],
                    p[L.P_PHI_MIN])
                self.theta_fast[i], self.vf[i], self.falling[i], restart = K.rls_drop_reset(
                    self.theta_fast[i], self.vf[i], self.falling[i], phi_reg, (axw, ayw), p[L.P_KVF], p[L.P_DROP_DELTA],
                    p[L.P_PHI_MIN])
                if restart:  # the fast window's slips restart; the paper's go on
                    self.lin_lp[i] = (math.nan, math.nan)
                self.ge[i] = K.ge_step(self.ge[i], phi_reg, (axw, ayw), (p[L.P_GE_X], p[L.P_GE_Y]), p[L.P_PHI_MIN])
            self.restarts[i] = restart
            mux, muy = self.theta[i]
            mu_use = math.hypot(mux, muy)
            if ok_w[i] and self.vx >= p[L.P_VMIN]:  # no slips below v_min (step.py)
                kappa, alpha = K.slips(self.vx, self.vy, r, u[IN_W_FL + i], self.r_w,
                                       p[L.P_LF] if i < 2 else -p[L.P_LR], p[L.P_YC + i], d_i, p[L.P_VMIN])
            else:
                kappa = alpha = math.nan
            u_f = min(mu_use, math.hypot(*self.theta_fast[i]))
            u_fused[i] = 0.0 if spinning else u_f  # a spin: no lower bound (the inversion below still runs)
            vden = max(abs(self.vx), p[L.P_VMIN])
            k_dead = max(p[L.P_KAPPA_DEAD], p[L.P_VX_ERR] / vden)  # grows at low speed
            a_dead = p[L.P_ALPHA_DEAD] + b_unc * (abs(p[L.P_LF] if i < 2 else -p[L.P_LR]) + p[L.P_L]) / vden
            a_dead += steer_unc if i < 2 else 0.0
            ck = p[L.P_CKAPPA] * (1.0 if i < 2 else p[L.P_CK_REAR])  # each axle's nominal
            ca = p[L.P_CALPHA] * (1.0 if i < 2 else p[L.P_CA_REAR])
            if p[L.P_TID] != 0:  # the axle's identified slip stiffness
                ck *= min(max(self.tid["th"][0 if i < 2 else 1], S.TID_THETA_MIN), S.TID_THETA_MAX)
            l_now, s_now = K.linear_utilisation(kappa, alpha, ck, ca, k_dead, a_dead)
            self.l_now[i] = l_now
            self.lin_lp[i] = K.window_avg(self.lin_lp[i], (l_now, s_now), 1.0 - p[L.P_LAMBDA_FAST])
            self.lin_lp_s[i] = K.window_avg(self.lin_lp_s[i], (l_now, s_now), 1.0 - p[L.P_LAMBDA])
            lin_fast = self.lin_lp[i][0]
            # the slips of the window whose utilisation the inversion uses, blended over span_blend_util
            w_s = K.span_weight(mu_use, math.hypot(*self.theta_fast[i]), p[L.P_SPAN_BLEND])
            lin[i] = w_s * self.lin_lp_s[i][0] + (1.0 - w_s) * self.lin_lp[i][0]
            sig[i] = w_s * self.lin_lp_s[i][1] + (1.0 - w_s) * self.lin_lp[i][1]
            # off the force curve's steady state (step.py stage_corner_friction): the slip fell under its average
            # by steady_ratio, or the utilisation (5 ms) rose above the window's by it
            rs = p[L.P_STEADY_RATIO]
            trans[i] = bool(l_now * rs < lin_fast
                            or math.hypot(self.vf[i][0], self.vf[i][1]) > rs * u_f + p[L.P_UTIL_MARGIN])
            eps, mu_a = K.brush_invert(u_f, lin[i])
            if not lin[i] >= p[L.P_MU_LIN_MIN]:
                eps, mu_a = 0.0, math.nan
            if core and loaded and restart and eps >= p[L.P_EPS_MIN]:
                self.drop_s = 0.0  # a friction drop at a saturated tire
            o = out[i]
            o[L.O_UX], o[L.O_UY], o[L.O_FZ], o[L.O_FX] = mux, muy, fz_i, p[L.P_MC + i] * axw  # (9)/(13)-(14)
            o[L.O_KAPPA], o[L.O_ALPHA], o[L.O_MU_A], o[L.O_EXC] = kappa, alpha, mu_a, eps
            o[L.O_MU_GE] = math.hypot(*self.ge[i])
            if not (core and ok_w[i]):
                o[L.O_UX] = o[L.O_UY] = o[L.O_EXC] = math.nan
            kappas[i] = kappa
        if p[L.P_TID] != 0 and self.tire_id(out, ok_w, gate, aligned, slipping, sliding, ay_o, delta, dt):
            faults |= C.F_TIRE_CHANGED
        mu_nn = math.nan
        if p[L.P_W_NN] > 0 and gate and not sliding and n_w == 4 and ok["st"]:
            x = [u[IN_W_FL + i] for i in range(4)] + kappas + [r, filt["ax"], filt["ay"], steer_deg]
            mu_nn = K.mlp_forward(*self.nn, x, p[L.P_NN_MARGIN])
        # an unlearned gyro bias's attitude error, in units of g (step.py stage_fusion)
        e_att = max(self.att_e, b_unc * p[L.P_DT] / p[L.P_KATT]) + b_unc * abs(self.vx) / p[L.P_G]
        fc = {"eps_min": p[L.P_EPS_MIN], "lin_min": p[L.P_MU_LIN_MIN], "mu_max": p[L.P_MU_MAX],
              "util": p[L.P_UTIL_MARGIN] + e_att, "hi_util": p[L.P_HI_UTIL] + e_att, "hi_slip": p[L.P_HI_SLIP_REL],
              "slide": p[L.P_SLIDE_RATIO], "sigma_pk": p[L.P_SIGMA_PEAK], "hold": p[L.P_HOLD], "widen": p[L.P_WIDEN]}
        degraded_all = not (ok["az"] and ok["p"] and ok["q"])
        crossing = self.drop_s < p[L.P_L] / max(self.vx, p[L.P_VMIN]) + p[L.P_DROP_HOLD]  # a friction drop
        # step.py STEER_KIN_ERR (the top of the passenger-car range), on tires braking or driving has used
        understeer = 0.007 * abs(ay_o) / max(1.0 - (ax_o / g) ** 2, 0.1)
        ys_thr = p[L.P_YS_THR] + understeer + steer_unc + b_unc * p[L.P_L] / max(self.vx, p[L.P_VMIN])
        d_prev, d_rate = self.ys_delta
        if not math.isnan(d_prev):
            raw = (delta - d_prev) / dt
            d_rate = d_rate + p[L.P_YS_K] * (raw - d_rate) if math.isfinite(raw) else d_rate
        self.ys_delta = (delta, d_rate)
        self.ys = K.yawsplit_update(*self.ys, delta, r, self.vx, ax_o, ay_o, d_rate, p[L.P_L], dt, p[L.P_YS_K],
                                    ys_thr, 0.5 * p[L.P_YS_THR] + understeer, p[L.P_YS_AX_MIN], p[L.P_YS_AY_MAX],
                                    0.026, p[L.P_YS_HOLD], p[L.P_VMIN], core and ok["st"])  # step.py YS_STEER_RATE
        side = self.ys[2]
        any_split = False
        for i in range(4):
            o = out[i]
            o[L.O_MU_NN] = mu_nn
            if not (core and ok_w[i]):
                o[:] = math.nan
                o[L.O_STATUS] = K.INVALID
                self.hi_lp[i] = math.nan
                self.exc_s[i] = 0.0
                self.peak[i] = (math.nan, math.nan, math.nan)  # no peak survives the wheel's gap
                continue
            # the excitation counts once it has stood at eps_min for the dwell
            if not trans[i]:  # off the steady state the dwell is neither counted nor restarted
                self.exc_s[i] = self.exc_s[i] + p[L.P_DT] if o[L.O_EXC] >= p[L.P_EPS_MIN] else 0.0
            eps = o[L.O_EXC] if self.exc_s[i] >= p[L.P_EXC_DWELL] and not trans[i] and aligned else 0.0
            below_road = not u_fused[i] >= p[L.P_MU_ROAD_MIN]  # saturated below any road: the slips are wrong
            if below_road:
                eps = 0.0
            # the peak passed in this excited episode (step.py, kernels/fusion.py peak_track)
            self.peak[i] = K.peak_track(*self.peak[i], math.hypot(*self.vf[i]), self.l_now[i], p[L.P_PEAK_K],
                                        p[L.P_PEAK_FALL], self.exc_s[i] > 0.0 and aligned, self.restarts[i])
            mu_a = o[L.O_MU_A]
            # of a force shared by load only (not a wheel's own, from its torque)
            if (p[L.P_PEAK] != 0 and math.isfinite(self.peak[i][1]) and math.isfinite(mu_a)
                    and not (n_tq > 0 and tq_on[i])):
                mu_a = max(mu_a, self.peak[i][1])
            # split friction across the axle: this wheel slips far more than its partner
            # with the torque share the axle's wheels carry their own longitudinal forces: no split guard, unless
            # the lateral one (still shared by load) is above torque_lateral_ratio of it
            shared = n_tq > 0 and tq_on[i] and tq_on[i ^ 1] and not abs(o[L.O_UY]) > p[L.P_TQ_LAT] * abs(o[L.O_UX])
            split = not shared and K.split_axle(
                lin[i], u_fused[i], lin[i ^ 1], u_fused[i ^ 1], p[L.P_SPLIT_RATIO], p[L.P_SPLIT_LIN],
                p[L.P_UTIL_MARGIN])
            axle_split = split  # its utilisation is the axle's by load: no upper bound from its slip either
            # a friction drop crossing the wheelbase: the load-shared wheels are not observed, the torque-shared ones
            # for drop_hold_s (as split: their held value goes)
            split = split or (crossing and (not shared or self.drop_s < p[L.P_DROP_HOLD]))
            # the yaw balance's low side (fl, rl are the left wheels) as split; the other side keeps only its bound
            low_side = side != 0.0 and not shared and (side > 0.0) == (i in (0, 2))
            high_side = side != 0.0 and not shared and not low_side
            split = split or low_side
            any_split = any_split or split
            if split or high_side:
                self.held[i] = math.nan  # lower friction than its partner: no held value
            if (p[L.P_HELD_REFUTE] != 0 and gate and aligned
                    and math.hypot(*self.vf[i]) > self.held[i] + p[L.P_UTIL_MARGIN] + e_att):
                self.held[i] = math.nan  # the tire now uses more than the held friction: the road's grip rose
            eps_f = 0.0 if split or high_side else eps
            if eps_f >= p[L.P_EPS_MIN] and p[L.P_SAT_SOFT] < 1.0:  # saturated with a softer tire too (step.py)
                if not K.brush_invert(u_fused[i], lin[i] * p[L.P_SAT_SOFT])[0] >= p[L.P_EPS_MIN]:
                    eps_f = 0.0
            if (eps_f >= p[L.P_EPS_MIN] and gate and aligned
                    and math.hypot(*self.vf[i]) > max(mu_a, u_fused[i]) + p[L.P_OBS_REFUTE] + e_att):
                eps_f = 0.0  # the tire now uses more than the inversion and the utilisation say: they lag (step.py)
            mu, lo, hi, st, held, observed = K.fusion_wheel(
                u_fused[i], eps_f, mu_a,
                0.0 if trans[i] or not aligned or high_side or below_road or axle_split else lin[i], sig[i],
                mu_nn, p[L.P_W_NN], gate,
                degraded_all or (i < 2 and not ok["st"]), self.held[i], (t - self.held_t[i]) * 1e-9, fc)
            if p[L.P_UTIL_FLOOR] != 0 and observed and not split and aligned:  # at least u, less the load's error
                fz_i = planar[i][3]
                d_fz = S.CG_H_REL_UNC * abs(fz_i - p[L.P_MC + i] * p[L.P_G]) / max(fz_i, 1.0)
                mu = min(max(mu, u_fused[i] * (1.0 - d_fz)), hi)
                held = mu
            if split or not aligned:
                lo = 0.0
            if tq_unc[i] > 0 and planar[i][3] > 0:  # the torques' error on the shared force (step.py)
                lo = max(lo - tq_unc[i] / planar[i][3], 0.0)
            if self.rs_lp[i] > 0:  # what a rolling axle may hide of the force roll_share gave this wheel
                lo = max(lo - self.rs_lp[i], 0.0)
            self.held[i] = held
            h = self.hi_lp[i]  # upper bound: widens at a bounded rate, tightens through a low-pass
            if not math.isfinite(h):
                h = hi
            else:
                h = h + p[L.P_KHI] * (hi - h) if hi < h else min(hi, h + p[L.P_HI_RISE])
            # the tire carries more than the bound allows: it is wrong (gravity known, not a split's shared force)
            if gate and aligned and not split and math.hypot(*self.vf[i]) > h + p[L.P_UTIL_MARGIN] + e_att:
                h = p[L.P_MU_MAX]
            self.hi_lp[i] = h
            hi = max(h, lo, mu) if math.isfinite(mu) else max(h, lo)
            if observed:
                self.held_t[i] = t
            o[L.O_MU], o[L.O_LO], o[L.O_HI], o[L.O_STATUS] = mu, lo, hi, st
            if not aligned:  # an unknown share of gravity in the utilisation (step.py stage_fusion)
                o[L.O_UX] = o[L.O_UY] = math.nan
        mu_r, lo_r, hi_r, conf, st_r = K.fusion_road(out[:4, L.O_MU], out[:4, L.O_LO], out[:4, L.O_HI],
                                                     out[:4, L.O_STATUS], p[L.P_MU_MAX])
        road = out[L.ROAD]
        left, right = (any(math.isfinite(out[i, L.O_MU]) for i in side) for side in ((0, 2), (1, 3)))
        # a split guard withdrew a wheel's estimate, or only one side has estimates: no road mean (step.py)
        if (any_split or left != right) and st_r != C.ST_INVALID:
            mu_r, hi_r, conf, st_r = math.nan, p[L.P_MU_MAX], 0.0, C.ST_NOT_OBSERVABLE
            lo_r = min(out[i, L.O_LO] for i in range(4) if out[i, L.O_STATUS] != C.ST_INVALID)
        road[L.O_MU], road[L.O_LO], road[L.O_HI], road[L.O_CONF], road[L.O_STATUS] = mu_r, lo_r, hi_r, conf, st_r
        road[L.O_ROAD_SPLIT] = 1.0 if any_split else 0.0
        road[L.O_MU_NN] = mu_nn
        out[np.isinf(out)] = math.nan
        for row in out:  # a friction that is not a number in [0, mu_max] is INVALID, never plausible
            if row[L.O_STATUS] in (K.VALID, K.DEGRADED) and not all(
                    0.0 <= row[c] <= p[L.P_MU_MAX] for c in (L.O_MU, L.O_LO, L.O_HI)):
                row[[L.O_MU, L.O_LO, L.O_HI]] = math.nan
                row[L.O_STATUS] = K.INVALID
        diag = np.array([self.vx, self.vy, self.phi, self.theta_pitch, a[0], a[1], a[2], vref,
                         1.0 if slipping else 0.0, faults], dtype=float)
        return faults, out, diag
