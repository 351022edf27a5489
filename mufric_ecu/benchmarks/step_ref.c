/* ported-source-hash: dc6f268f18a90d1a (python -m mufric_ecu.benchmarks.native --stamp) */
/* Native reference of the estimator step (estimation/step.py and the kernels it calls), for the timing
 * benchmark only: `mufric-ecu bench --sections native` compiles it with the system compiler at -O2,
 * checks it against the jitted step on the same inputs and times it from a loop in C.
 *
 * The same flat buffers as the njit step (estimation/layout.py): params pf/pi, state sf/si, out (5 x N_OUT),
 * diag. Every index constant comes from the generated layout.h (tools/bench_native.py writes it from the
 * Python constants), so the two cannot drift apart silently. Operation order follows the Python code so
 * that results agree to rounding; min/max follow Python's builtins (the first argument unless the second
 * is smaller), which matters only for NaN.
 */
#define _GNU_SOURCE
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include <math.h>
#include <stdint.h>
#include <time.h>

#include "layout.h"

static inline double pmin(double a, double b) { return (b < a) ? b : a; }
static inline double pmax(double a, double b) { return (b > a) ? b : a; }
static inline int fin(double x) { return isfinite(x); }

static void biquad_step(const double *coef, double *z, const double *x, double *out, int n) {
    for (int i = 0; i < n; i++) {
        double xi = x[i];
        const double *c = coef + 5 * i;
        double *zi = z + 3 * i;
        if (!fin(xi)) { out[i] = zi[2]; continue; }
        double b0 = c[0];
        if (isnan(zi[2])) {
            zi[0] = xi * (1.0 - b0);
            zi[1] = xi * (c[2] - c[4]);
        }
        double y = b0 * xi + zi[0];
        zi[0] = c[1] * xi - c[3] * y + zi[1];
        zi[1] = c[2] * xi - c[4] * y;
        zi[2] = y;
        out[i] = y;
    }
}

static void sample_diff(const double *x, const int64_t *x_t, double *last_x, int64_t *last_t, double *d,
                        double dt_min, double dt_max, int n) {
    for (int i = 0; i < n; i++) {
        int64_t t = x_t[i];
        if (t == last_t[i]) continue;
        double xi = x[i];
        if (!fin(xi)) { d[i] = 0.0; last_t[i] = t; last_x[i] = NAN; continue; }
        double dt = (double)(t - last_t[i]) * 1e-9;
        if (fin(last_x[i]) && 0.0 < dt && dt < dt_min) continue;
        if (fin(last_x[i]) && 0.0 < dt && dt <= dt_max) d[i] = (xi - last_x[i]) / dt;
        else d[i] = 0.0;
        last_x[i] = xi;
        last_t[i] = t;
    }
}

static void arx_step(const double *coef, double *z, const double *u, double *out, int n) {
    for (int i = 0; i < n; i++) {
        const double *c = coef + 5 * i;
        double *zi = z + 4 * i;
        double ui = u[i];
        if (!fin(ui)) { out[i] = zi[2]; continue; }
        double y = (-c[0] * zi[2] - c[1] * zi[3] + c[2] * ui + c[3] * zi[0] + c[4] * zi[1]);
        zi[1] = zi[0];
        zi[0] = ui;
        zi[3] = zi[2];
        zi[2] = y;
        out[i] = y;
    }
}

static int valid(const double *u, const int64_t *ut, const int64_t *to, const double *limit, int k, int64_t t) {
    return to[k] > 0 && fin(u[k]) && fabs(u[k]) <= limit[k] && (t - ut[k]) <= to[k];
}

/* a wheel's standstill value of a message that may slow down at standstill (step.py _still) */
static int still(const double *u, const int64_t *ut, const int64_t *to, const double *p, int k, int64_t t) {
    return to[k] > 0 && fin(u[k]) && fabs(u[k]) * p[P_R] <= p[P_STANDSTILL] && (t - ut[k]) <= to[k];
}

static void attitude_update(double *phi, double *theta, double p, double q, double fx, double fy, double vx,
                            double vx_dot, double r, double g, double dt, double k, int correct) {
    double sp = sin(*phi), cp = cos(*phi);  /* Euler rates of the body rates (ZYX) */
    double ph = *phi + (p + tan(*theta) * (q * sp + r * cp)) * dt, th = *theta + (q * cp - r * sp) * dt;
    if (correct) {
        double ct = cos(th);
        double s_phi = (fy - vx * r) / (g * pmax(ct, 0.5));
        double s_th = (vx_dot - fx) / g;
        s_phi = pmin(pmax(s_phi, -0.5), 0.5);
        s_th = pmin(pmax(s_th, -0.5), 0.5);
        ph = ph + k * (asin(s_phi) - ph);
        th = th + k * (asin(s_th) - th);
    }
    *phi = pmin(pmax(ph, -0.5), 0.5);
    *theta = pmin(pmax(th, -0.5), 0.5);
}

/* start-up: roll and pitch from the gravity over a window (step.py _align) */
static void align(double *x, double *phi, double *theta, double fx, double fy, double vx, double r, double vref,
                  double g, double dt, double window, int ok) {
    if (window <= 0.0) { x[X_ALIGNED] = 1.0; return; }
    if (!ok) { x[X_AL_N] = 0.0; return; }
    if (x[X_AL_N] == 0.0) {
        x[X_AL_T] = 0.0; x[X_AL_V0] = vref; x[X_AL_FX] = 0.0; x[X_AL_FY] = 0.0;
    } else {
        x[X_AL_T] += dt; x[X_AL_FX] += fx * dt; x[X_AL_FY] += (fy - vx * r) * dt;
    }
    x[X_AL_N] += 1.0;
    double t_w = x[X_AL_T];
    if (t_w < window) return;
    x[X_AL_N] = 0.0;  /* complete: judged here, started again if refused */
    double a_w = (vref - x[X_AL_V0]) / t_w;
    double s_th = (a_w - x[X_AL_FX] / t_w) / g, s_phi = x[X_AL_FY] / (t_w * g);
    if (fabs(a_w) >= ATT_AX_MAX || fabs(s_th) > sin(ALIGN_MAX_RAD) || fabs(s_phi) > sin(ALIGN_MAX_RAD)) return;
    x[X_ALIGNED] = 1.0;
    double th = asin(s_th);
    *phi = asin(pmin(pmax(s_phi / cos(th), -1.0), 1.0));
    *theta = th;
}

static double wheel_vx(double omega, double R, double xc, double yc, double vy, double r, double delta) {
    double vyc = vy + xc * r;
    double cd = cos(delta);
    if (cd < 0.3) cd = 0.3;
    return (R * omega - vyc * sin(delta)) / cd + yc * r;
}

/* the rolling radius's instrument-variable sums, one sample: R k (w_l - w_r) = -track r cos(delta) */
static void radius_learn(double *syy, double *sxy, double w_l, double w_r, double R, double track, double r,
                         double cd, double dt) {
    double xr = R * (w_l - w_r), y = -track * r * cd;
    if (!(fin(xr) && fin(y) && dt > 0.0 && xr * y > 0.0 && fabs(xr) <= RID_AGREE * fabs(y)
          && fabs(y) <= RID_AGREE * fabs(xr))) return;  /* the wheels see the turn */
    double lam = pmax(1.0 - dt / RID_MEMORY_S, 0.0);
    *syy = lam * *syy + y * y * dt;
    *sxy = lam * *sxy + xr * y * dt;
}

static double radius_ratio(double syy, double sxy) {
    double k = (RID_W0 + syy) / (RID_W0 + sxy);
    if (!fin(k)) return 1.0;
    return pmin(pmax(k, RID_LO), RID_HI);
}

/* v_y's pull gain: k0 to |a_y| = u_lo g, k_turn from u_hi g, the time constant linear in |a_y| / g between */
static double vy_pull_gain(double k0, double k_turn, double ay, double g, double u_lo, double u_hi) {
    if (!(k0 > 0.0 && k_turn > 0.0)) return k0;
    double u = fabs(ay) / g;
    if (!fin(u)) return k0;
    double f = u_hi > u_lo ? pmin(pmax((u - u_lo) / (u_hi - u_lo), 0.0), 1.0) : (u >= u_hi ? 1.0 : 0.0);
    if (f == 0.0 || k_turn == k0) return k0;
    return 1.0 / (1.0 / k0 + f * (1.0 / k_turn - 1.0 / k0));
}

static void velocity_observer(double *vx, double *vy, const double *v, int n_ok, double ax, double ay, double r,
                              double m, double lf, double L, double car, double dt, double k_vx, double k_vx_slip,
                              double slip_tol, double k_vy, double v_min, double a_thr, double a_tol, double delta_f,
                              double ca_f, double tol_f, double k_vy_drift, double *ref_out, int *slipping_out) {
    double vx_pred = *vx + dt * (ax + *vy * r);
    double ref = NAN, lo = INFINITY, hi = -INFINITY;
    if (n_ok > 0) {
        double s = 0.0;
        for (int i = 0; i < 4; i++)
            if (fin(v[i])) { lo = pmin(lo, v[i]); hi = pmax(hi, v[i]); s += v[i]; }
        if (ax < -a_thr) ref = hi;
        else if (ax > a_thr) ref = lo;
        else ref = s / n_ok;
    }
    int slipping = 0;
    double nvx;
    if (fin(ref)) {
        double mismatch = fabs(ref - vx_pred) / pmax(fabs(vx_pred), 1.0);
        slipping = mismatch > slip_tol;
        if (slipping && fabs(ax) <= a_thr && n_ok >= 2 && hi - lo <= ROLL_AGREE * slip_tol * pmax(fabs(ref), 1.0))
            slipping = 0;  /* coasting with the wheels agreeing: they roll, the prediction drifted */
        double k = slipping ? k_vx_slip : k_vx;
        nvx = vx_pred + pmin(k, 1.0) * (ref - vx_pred);
        if (ax < -a_thr && ref < vx_pred) nvx = slipping ? vx_pred : pmax(nvx, vx_pred - a_tol * dt);
        else if (ax > a_thr && ref > vx_pred) nvx = slipping ? vx_pred : pmin(nvx, vx_pred + a_tol * dt);
        if (fabs(ref) < 0.05 && fabs(ax) < 0.5) nvx = ref;
    } else {
        nvx = vx_pred;
    }
    double nvy;
    if (fabs(nvx) > v_min) {
        double vy_model = (L - lf) * r - nvx * m * lf * ay / (L * car);
        if (fin(delta_f) && ca_f > 0.0 && nvx > 0.0) {  /* the front's linear tire bounds v_y too */
            double vy_f = nvx * tan(delta_f - ay / ca_f) - lf * r, tol = tol_f * nvx;
            if (ay > 0.0) vy_model = pmin(vy_model, vy_f + tol);
            else if (ay < 0.0) vy_model = pmax(vy_model, vy_f - tol);
        }
        double vy_pred = *vy + dt * (ay - nvx * r);
        double k = k_vy;
        if ((ay > VY_AY_SIDE && vy_pred < vy_model) || (ay < -VY_AY_SIDE && vy_pred > vy_model)) k = pmin(k_vy, k_vy_drift);
        nvy = vy_pred + pmin(k, 1.0) * (vy_model - vy_pred);
    } else {
        nvy = (L - lf) * r;
    }
    *vx = nvx;
    *vy = nvy;
    *ref_out = ref;
    *slipping_out = slipping;
}

/* kernels/rls.py rls_drop_reset */
static int rls_drop_reset(double *th, double *vf, double phi, double yx, double yy, double k, double delta,
                          double phi_min) {
    if (!(phi >= phi_min) || !fin(yx) || !fin(yy) || !fin(phi)) return 0;
    double mx = yx / phi, my = yy / phi;
    k = pmin(k, 1.0);  /* dt / tau at a slow cycle rate would overshoot */
    if (fin(vf[0])) { vf[0] += k * (mx - vf[0]); vf[1] += k * (my - vf[1]); }
    else { vf[0] = mx; vf[1] = my; }
    double u_vf = sqrt(vf[0] * vf[0] + vf[1] * vf[1]), u_th = sqrt(th[0] * th[0] + th[1] * th[1]);
    if (u_vf < u_th - delta || (vf[2] != 0.0 && u_vf < u_th)) {
        th[0] = vf[0];
        th[1] = vf[1];
        vf[2] = 1.0;
        return 1;
    }
    vf[2] = 0.0;
    return 0;
}

static int rls_update(double *th, double phi, double yx, double yy, double lam, double p_max, double phi_min) {
    if (!(phi >= phi_min) || !fin(yx) || !fin(yy) || !fin(phi)) return 1;
    double P = th[2];
    double den = lam + P * phi * phi;
    double K = P * phi / den;
    th[0] += K * (yx - th[0] * phi);
    th[1] += K * (yy - th[1] * phi);
    P = (P - K * phi * P) / lam;
    th[2] = pmin(P, p_max);
    return 0;
}

static int ge_update(double *th, double phi, double yx, double yy, double gx, double gy, double phi_min) {
    if (!(phi >= phi_min) || !fin(yx) || !fin(yy) || !fin(phi)) return 1;
    th[0] = (1.0 - gx * phi * phi) * th[0] + gx * yx * phi;
    th[1] = (1.0 - gy * phi * phi) * th[1] + gy * yy * phi;
    return 0;
}

static void brush_invert(double u, double l, double *s_out, double *mu_out) {
    if (!(fin(u) && fin(l)) || !(l > 0.0) || u < 0.0) { *s_out = 0.0; *mu_out = NAN; return; }
    double rho = u / l;
    if (rho >= 1.0) { *s_out = 0.0; *mu_out = NAN; return; }
    if (rho <= 1.0 / 3.0) { *s_out = 1.0; *mu_out = u; return; }
    double s = 0.5 * (3.0 - sqrt(12.0 * rho - 3.0));
    *s_out = s;
    *mu_out = l / (3.0 * s);
}

static void fusion_wheel(double u, double eps, double mu_a, double l, double sigma, double mu_nn, double w_nn, int gate,
                         int degraded, double held_mu, double held_age, const double *p, double util_margin,
                         double hi_util, double *mu_o, double *lo_o, double *hi_o, int *st_o, double *held_o,
                         int *obs_o) {
    double mu_max = p[P_MU_MAX];
    *obs_o = 0;
    if (!fin(u)) { *mu_o = NAN; *lo_o = NAN; *hi_o = NAN; *st_o = ST_INVALID; *held_o = held_mu; return; }
    double lo = pmin(pmax(u - util_margin, 0.0), mu_max);
    double hi = mu_max;
    if (gate && l >= p[P_MU_LIN_MIN]) {
        double s_h, mu_h;
        brush_invert(u + hi_util, l * (1.0 - p[P_HI_SLIP_REL]), &s_h, &mu_h);
        if (fin(mu_h)) hi = mu_h;
        if (sigma > p[P_SIGMA_PEAK]) hi = pmax(hi, p[P_SLIDE_RATIO] * u + hi_util);
    }
    hi = pmin(pmax(hi, lo), mu_max);
    int ok_st = degraded ? ST_DEGRADED : ST_VALID;
    if (gate && eps >= p[P_EPS_MIN] && fin(mu_a)) {
        double est = mu_a;
        if (fin(mu_nn) && w_nn > 0.0) est = (1.0 - w_nn) * mu_a + w_nn * mu_nn;
        est = pmin(pmax(est, lo), hi);
        *mu_o = est; *lo_o = lo; *hi_o = hi; *st_o = ok_st; *held_o = est; *obs_o = 1;
        return;
    }
    if (gate && fin(held_mu) && held_age <= p[P_HOLD] && lo <= held_mu) {  /* below lo: refuted, the hold ends */
        double est = pmin(held_mu, hi);
        *mu_o = est; *lo_o = lo; *hi_o = pmin(est + hi_util + p[P_WIDEN] * held_age, hi); *st_o = ok_st;
        *held_o = held_mu;
        return;
    }
    *mu_o = NAN; *lo_o = lo; *hi_o = hi; *st_o = ST_NOT_OBSERVABLE; *held_o = NAN;
}

static void fusion_road(double *out, double mu_max) {
    int n_est = 0, n_valid = 0, n_invalid = 0, n_deg = 0;
    double s = 0.0, lo_r = INFINITY, hi_r = -INFINITY;
    for (int i = 0; i < 4; i++) {
        double *o = out + i * N_OUT;
        double st = o[O_STATUS];
        if (st == ST_INVALID) { n_invalid++; continue; }
        if (st == ST_DEGRADED) n_deg++;
        if (st == ST_VALID) n_valid++;
        if (fin(o[O_MU])) {
            n_est++;
            s += o[O_MU];
            lo_r = pmin(lo_r, o[O_LO]);
            hi_r = pmax(hi_r, o[O_HI]);
        }
    }
    double *r = out + ROAD * N_OUT;
    for (int c = 0; c < N_OUT; c++) r[c] = NAN;
    if (n_invalid == 4) { r[O_CONF] = 0.0; r[O_STATUS] = ST_INVALID; return; }
    if (n_est == 0) {
        lo_r = INFINITY;
        for (int i = 0; i < 4; i++)
            if (out[i * N_OUT + O_STATUS] != ST_INVALID) lo_r = pmin(lo_r, out[i * N_OUT + O_LO]);
        r[O_LO] = lo_r; r[O_HI] = mu_max; r[O_CONF] = 0.0; r[O_STATUS] = ST_NOT_OBSERVABLE;
        return;
    }
    double width = (hi_r - lo_r) / mu_max;
    r[O_MU] = s / n_est;
    r[O_LO] = lo_r;
    r[O_HI] = hi_r;
    r[O_CONF] = (n_est / 4.0) * pmax(0.0, 1.0 - width);
    r[O_STATUS] = (n_valid > 0 && n_invalid == 0 && n_deg == 0) ? ST_VALID : ST_DEGRADED;
}

/* kernels/fusion.py split_axle */
static int split_axle(double l_i, double u_i, double l_j, double u_j, double ratio, double margin, double u_floor) {
    if (!(fin(u_i) && fin(u_j))) return 0;
    return l_i / pmax(u_i, u_floor) > ratio * (l_j / pmax(u_j, u_floor)) + margin;
}

/* kernels/fusion.py yawsplit_update: split friction from the yaw balance; writes de_f, age, side */
static void yawsplit_update(double *de_f, double *age, double *side, double delta, double r, double vx, double ax,
                            double ay, double steer_rate, double wheelbase, double dt, double k, double thr,
                            double keep, double ax_min, double ay_max, double rate_max, double hold_s, double v_min,
                            int ok) {
    if (ok && fin(delta) && fin(r) && vx >= v_min) {
        double de = delta - wheelbase * r / vx;
        *de_f = fin(*de_f) ? *de_f + k * (de - *de_f) : de;
        int straight = fabs(ax) >= ax_min && fabs(ay) <= ay_max;
        if (straight && fabs(*de_f) > thr && fabs(steer_rate) <= rate_max) {
            *age = 0.0;
            *side = *de_f * ax < 0.0 ? 1.0 : -1.0;
        } else if (!(straight && *side == (*de_f * ax < 0.0 ? 1.0 : -1.0) && fabs(*de_f) >= keep)) {
            *age += dt;  /* the imbalance gone (or not straight): the hold runs */
        }
    } else {
        *de_f = NAN;
        *age += dt;
    }
    if (!(*age <= hold_s)) *side = 0.0;
}

static double mlp_forward(const double *nn, int n_in, int h1, int h2, const double *x, double x_margin,
                          double *scr) {
    int o_w1 = 0, o_b1 = o_w1 + h1 * n_in, o_w2 = o_b1 + h1, o_b2 = o_w2 + h2 * h1, o_w3 = o_b2 + h2,
        o_b3 = o_w3 + h2, o_xmin = o_b3 + 1, o_xmax = o_xmin + n_in, o_ymin = o_xmax + n_in;
    for (int j = 0; j < n_in; j++) {
        if (!fin(x[j])) return NAN;
        double lo = nn[o_xmin + j], span = nn[o_xmax + j] - lo, xn = 0.0;
        if (span > 0.0) xn = 2.0 * (x[j] - lo) / span - 1.0;
        if (fabs(xn) > 1.0 + x_margin) return NAN;
        scr[j] = xn;
    }
    for (int k = 0; k < h1; k++) {
        double s = nn[o_b1 + k];
        for (int j = 0; j < n_in; j++) s += nn[o_w1 + k * n_in + j] * scr[j];
        scr[n_in + k] = tanh(s);
    }
    for (int k = 0; k < h2; k++) {
        double s = nn[o_b2 + k];
        for (int j = 0; j < h1; j++) s += nn[o_w2 + k * h1 + j] * scr[n_in + j];
        scr[n_in + h1 + k] = tanh(s);
    }
    double s = nn[o_b3];
    for (int j = 0; j < h2; j++) s += nn[o_w3 + j] * scr[n_in + h1 + j];
    return (s + 1.0) * 0.5 * (nn[o_ymin + 1] - nn[o_ymin]) + nn[o_ymin];
}


/* kernels/tireid.py */
static void tireid_update(double *th, double *P, const double *f, double y, double r, double lam, double q, int n_q,
                          double *w, int n) {
    if (!(fin(y) && r > 0.0)) return;
    for (int a = 0; a < n; a++) if (!fin(f[a])) return;
    double s = r, e = y;
    for (int a = 0; a < n; a++) {
        double pa = 0.0;
        for (int b = 0; b < n; b++) pa += P[a * n + b] * f[b];
        w[a] = pa;
        s += f[a] * pa;
        e -= th[a] * f[a];
    }
    for (int a = 0; a < n; a++) th[a] += w[a] / s * e;
    for (int a = 0; a < n; a++)
        for (int b = a; b < n; b++) {
            double v = (P[a * n + b] - w[a] * w[b] / s) / lam;
            if (a == b && a < n_q) v += q;
            P[a * n + b] = v;
            P[b * n + a] = v;
        }
}

static void tireid_cap(double *P, int n, double v0, int n0, double v2) {
    for (int a = 0; a < n; a++) {
        double cap = a < n0 ? v0 : v2;
        if (P[a * n + a] > cap) {
            double d = sqrt(cap / P[a * n + a]);
            for (int b = 0; b < n; b++) { P[a * n + b] *= d; P[b * n + a] *= d; }
        }
    }
}

static int tireid_changed(const double *th, const double *P, int n, const double *ths, const double *Ps, int a,
                          double sd_fast, double k_sd, double rel) {
    double v = P[a * n + a], vs = Ps[a * n + a];
    if (!(vs >= 0.0 && v >= 0.0 && sqrt(vs) < sd_fast)) return 0;
    double d = fabs(ths[a] - th[a]);
    return d > k_sd * sqrt(v + vs) && d > rel * fabs(th[a]);
}

int64_t mufric_step(int64_t t_ns, const double *u, const int64_t *u_t, const double *pf, const int64_t *pi,
                    double *sf, int64_t *si, double *out, double *diag) {
    const double *p = pf + PF_P;
    const double *lpf_c = pf + PF_LPF, *dlpf_c = pf + PF_DLPF, *arx_c = pf + PF_ARX, *nn = pf + PF_NN;
    const int64_t *timeout = pi + PI_TIMEOUT;
    const double *limit = pf + PF_LIMIT;
    double *x = sf + SF_X, *lpf_z = sf + SF_LPF, *dlpf_z = sf + SF_DLPF, *d_last = sf + SF_DLAST,
           *d_raw = sf + SF_DRAW, *arx_z = sf + SF_ARX, *rls = sf + SF_RLS, *rls_f = sf + SF_RLSF, *u_vf = sf + SF_UVF, *ge = sf + SF_GE,
           *held = sf + SF_HELD, *hi_lp = sf + SF_HILP, *lin_lp = sf + SF_LINLP, *exc_s = sf + SF_EXC, *sc = sf + SF_SCRATCH,
           *w_last = sf + SF_WLAST, *w_draw = sf + SF_WDRAW, *tq_z = sf + SF_TQLPF;
    int64_t *d_last_t = si + SI_DLAST_T, *held_t = si + SI_HELD_T, *ti = si + SI_TI, *w_last_t = si + SI_WLAST_T;
    double g = p[P_G], dt = p[P_DT];
    if (ti[TI_STEPS] > 0) {
        double dt_meas = (double)(t_ns - ti[TI_T_PREV]) * 1e-9;
        if (dt_meas > 0.2 * dt && dt_meas < 5.0 * dt) dt = dt_meas;
    }
    ti[TI_T_PREV] = t_ns;
    ti[TI_STEPS] += 1;

    /* 1. validity */
    int64_t faults = 0;
    int ok_ax = valid(u, u_t, timeout, limit, IN_AX, t_ns), ok_ay = valid(u, u_t, timeout, limit, IN_AY, t_ns),
        ok_az = valid(u, u_t, timeout, limit, IN_AZ, t_ns), ok_p = valid(u, u_t, timeout, limit, IN_ROLL_RATE, t_ns),
        ok_q = valid(u, u_t, timeout, limit, IN_PITCH_RATE, t_ns), ok_r = valid(u, u_t, timeout, limit, IN_YAW_RATE, t_ns),
        ok_st = valid(u, u_t, timeout, limit, IN_STEER_DEG, t_ns);
    int core = ok_ax && ok_ay && ok_r;
    if (!core) faults |= F_CORE_MISSING;
    if (!ok_az) faults |= F_AZ_MISSING;
    if (!ok_p) faults |= F_ROLL_MISSING;
    if (!ok_q) faults |= F_PITCH_MISSING;
    if (!ok_st) faults |= F_STEER_MISSING;
    int ok_w[4], n_w = 0;
    for (int i = 0; i < 4; i++) {
        ok_w[i] = valid(u, u_t, timeout, limit, IN_W_FL + i, t_ns) ||
                  still(u, u_t, pi + PI_STILL_TIMEOUT, p, IN_W_FL + i, t_ns);
        if (ok_w[i]) n_w++; else faults |= F_WHEEL_MISSING;
    }

    /* 2. conditioning */
    sc[S_IN6 + CH_AX] = ok_ax ? u[IN_AX] : NAN;
    sc[S_IN6 + CH_AY] = ok_ay ? u[IN_AY] : NAN;
    sc[S_IN6 + CH_AZ] = ok_az ? u[IN_AZ] : NAN;
    sc[S_IN6 + CH_P] = ok_p ? u[IN_ROLL_RATE] : NAN;
    sc[S_IN6 + CH_Q] = ok_q ? u[IN_PITCH_RATE] : NAN;
    sc[S_IN6 + CH_R] = ok_r ? u[IN_YAW_RATE] : NAN;
    biquad_step(lpf_c, lpf_z, sc + S_IN6, sc + S_OUT6, N_LPF);
    double pr = ok_p ? sc[S_OUT6 + CH_P] - x[X_BP] : 0.0;
    double qr = ok_q ? sc[S_OUT6 + CH_Q] - x[X_BQ] : 0.0;
    double rr = ok_r ? sc[S_OUT6 + CH_R] - x[X_BR] : 0.0;
    sc[S_D3] = ok_p ? u[IN_ROLL_RATE] : NAN;
    sc[S_D3 + 1] = ok_q ? u[IN_PITCH_RATE] : NAN;
    sc[S_D3 + 2] = ok_r ? u[IN_YAW_RATE] : NAN;
    sample_diff(sc + S_D3, u_t + IN_ROLL_RATE, d_last, d_last_t, d_raw, p[P_DT_MIN], p[P_DT_MAX], N_RATES);
    biquad_step(dlpf_c, dlpf_z, d_raw, sc + S_DF3, N_RATES);
    double pd = ok_p ? sc[S_DF3] : 0.0, qd = ok_q ? sc[S_DF3 + 1] : 0.0, rd = ok_r ? sc[S_DF3 + 2] : 0.0;

    /* 3. body */
    double fx = sc[S_OUT6 + CH_AX], fy = sc[S_OUT6 + CH_AY], fz;
    if (ok_az) fz = sc[S_OUT6 + CH_AZ] - x[X_BAZ];
    else fz = g * cos(x[X_PHI]) * cos(x[X_THETA]);
    double st_ = sin(x[X_THETA]), ct_ = cos(x[X_THETA]);
    double axk = fx + g * st_, ayk = fy - g * sin(x[X_PHI]) * ct_, azk = fz - g * cos(x[X_PHI]) * ct_;
    {
        double rx = p[P_IMU_X], ry = p[P_IMU_Y], rz = p[P_IMU_Z];
        double c1x = qd * rz - rd * ry, c1y = rd * rx - pd * rz, c1z = pd * ry - qd * rx;
        double wr = pr * rx + qr * ry + rr * rz, ww = pr * pr + qr * qr + rr * rr;
        double c2x = pr * wr - rx * ww, c2y = qr * wr - ry * ww, c2z = rr * wr - rz * ww;
        axk = axk - c1x - c2x;
        ayk = ayk - c1y - c2y;
        azk = azk - c1z - c2z;
    }
    if (!core) { axk = NAN; ayk = NAN; }

    /* 4. velocities and attitude */
    if (ok_st && core && x[X_VX] > STEER_LEARN_V && fabs(rr) < STEER_LEARN_R && fabs(ayk) < STEER_LEARN_AY) {
        double expected = (atan(p[P_L] * rr / x[X_VX]) * (180.0 / M_PI)) * p[P_STEER_RATIO];
        x[X_STEER_OFF] += p[P_KSTEER] * (u[IN_STEER_DEG] - expected - x[X_STEER_OFF]);
        x[X_STEER_T] += dt;
    }
    double steer_unc = p[P_STEER_UNC0] * exp(-x[X_STEER_T] * p[P_KSTEER] / p[P_DT]);  /* not yet learned */
    if (ok_st && steer_unc > p[P_ALPHA_DEAD]) { ok_st = 0; faults |= F_STEER_UNLEARNED; }  /* not used until */
    double steer_deg = u[IN_STEER_DEG] - x[X_STEER_OFF];
    double vx = x[X_VX], vy = x[X_VY];
    double delta;
    if (ok_st) {
        delta = steer_deg * (M_PI / 180.0) / p[P_STEER_RATIO];
    } else {  /* the kinematic single track's angle, uncertain by the understeer */
        delta = core ? atan(p[P_L] * rr / pmax(vx, p[P_VMIN])) : 0.0;
        steer_unc = core ? STEER_KIN_ERR * fabs(ayk) : 0.0;
    }
    /* the rolling radius: the nominal, or times what the yaw rate taught */
    double r_w = p[P_R] * (p[P_RID] != 0.0 ? radius_ratio(x[X_RID_YY], x[X_RID_XY]) : 1.0);
    double cand[4];
    for (int i = 0; i < 4; i++) {
        if (ok_w[i]) cand[i] = wheel_vx(u[IN_W_FL + i], r_w, p[P_XC + i], p[P_YC + i], vy, rr, i < 2 ? delta : 0.0);
        else cand[i] = NAN;
    }
    for (int i = 0; i < 4; i++) sc[S_NNW + i] = cand[i];  /* the njit step keeps them there too */
    double ax_obs = core ? axk : 0.0, ay_obs = core ? ayk : 0.0;
    if (n_w > 0 && x[X_INIT] != 0.0 && fabs(vx) < p[P_VMIN]) {  /* the wheel signal restarted at speed */
        int jumped = 1;
        for (int i = 0; i < 4; i++) if (fin(cand[i]) && cand[i] < RESTART_JUMP_MPS) jumped = 0;
        if (jumped) x[X_INIT] = 0.0;
    }
    if (x[X_INIT] == 0.0 && n_w > 0) {
        double s = 0.0;
        for (int i = 0; i < 4; i++) if (fin(cand[i])) s += cand[i];
        vx = s / n_w;
        x[X_VREF_PREV] = vx;
        x[X_INIT] = 1.0;
    }
    double vref;
    int slipping;
    /* within a slide's window (last cycle's monitor) v_y integrates alone */
    int slide_obs = x[X_SIDESLIP] > p[P_SIDESLIP_MAX] && x[X_SLIDE_S] < p[P_SLIDE_WINDOW];
    double k_vy = slide_obs ? 0.0 : p[P_KVY];
    k_vy = vy_pull_gain(k_vy, p[P_KVY_TURN], ay_obs, p[P_G], p[P_VY_TURN_LO], p[P_VY_TURN_HI]);
    /* the body's v_y changing (last cycle's side-slip rate): the slip side of the bound pulls slowly */
    double k_vy_drift = x[X_SIDESLIP] > p[P_VY_DRIFT_RATE] ? pmin(k_vy, p[P_KVY_DRIFT]) : k_vy;
    velocity_observer(&vx, &vy, cand, n_w, ax_obs, ay_obs, rr, p[P_M], p[P_LF], p[P_L], p[P_CAR], dt, p[P_KVX],
                      p[P_KVX_SLIP], p[P_SLIP_TOL], k_vy, p[P_VMIN], p[P_A_THR], p[P_A_TOL],
                      (ok_st && core) ? delta : NAN, p[P_G] * p[P_CALPHA], p[P_VYF_TOL] + steer_unc, k_vy_drift, &vref, &slipping);
    x[X_VX] = vx;
    x[X_VY] = vy;
    if (fin(vref)) {
        x[X_VDOT] += p[P_KVDOT] * ((vref - x[X_VREF_PREV]) / dt - x[X_VDOT]);
        x[X_VREF_PREV] = vref;
    }
    int standing = fin(vref) && fabs(vref) < p[P_STANDSTILL] && !slipping;  /* locked wheels: not standing */
    int moving = vx > p[P_VMIN] && !slipping;
    if (standing) faults |= F_STANDSTILL;
    if (vx < -p[P_VMIN]) faults |= F_REVERSING;
    if (core) {
        double e = fabs(ay_obs - vx * rr);
        x[X_SIDESLIP] = e > x[X_SIDESLIP] ? e : x[X_SIDESLIP] + p[P_KSIDESLIP] * (e - x[X_SIDESLIP]);
    }
    int sliding = core && x[X_SIDESLIP] > p[P_SIDESLIP_MAX];
    if (sliding) {
        faults |= F_BODY_SLIDING;
        x[X_SLIDE_S] += dt;
    } else {
        x[X_SLIDE_S] = 0.0;
    }
    int spinning = sliding && !(fabs(rr) < p[P_SLIDE_R_MAX] && x[X_SLIDE_S] <= p[P_SLIDE_WINDOW]);
    int rid = (int)p[P_RID];  /* the rolling radius on the axle the car does not drive (1 front, 2 rear) */
    if (rid != 0) {
        int a = rid == 1 ? 0 : 2;
        if (core && vx >= RID_V_MIN && fabs(rr) >= RID_R_MIN && fabs(ax_obs) <= RID_AX_MAX && !slipping && !sliding
            && x[X_SIDESLIP] <= p[P_ATT_SS] && ok_w[a] && ok_w[a + 1]
            && (a == 2 || (ok_st && fabs(delta) <= RID_DELTA_MAX)))
            radius_learn(&x[X_RID_YY], &x[X_RID_XY], u[IN_W_FL + a], u[IN_W_FL + a + 1], p[P_R],
                         p[P_YC + a] - p[P_YC + a + 1], rr, a == 0 ? cos(delta) : 1.0, dt);
    }
    int ss_ok = x[X_SIDESLIP] <= p[P_ATT_SS];
    int gentle = fabs(fx) < ATT_AX_MAX && fabs(fy) < ATT_AY_MAX && !sliding;
    if (ss_ok) x[X_ATT_SHUT] = 0.0;
    else if (core && moving && gentle) x[X_ATT_SHUT] += dt;  /* the gate alone: at most the slide window */
    gentle = gentle && (ss_ok || x[X_ATT_SHUT] > p[P_SLIDE_WINDOW]);
    double phi = x[X_PHI], theta = x[X_THETA];
    int att_on = core && (standing || (moving && gentle));
    attitude_update(&phi, &theta, pr, qr, fx, fy, vx, x[X_VDOT], rr, g, dt, p[P_KATT], att_on);
    if (x[X_ALIGNED] == 0.0) {
        double v4 = 0.25 * (cand[0] + cand[1] + cand[2] + cand[3]);  /* the four wheels' mean */
        align(x, &phi, &theta, fx, fy, vx, rr, v4, g, dt, p[P_ATT_ALIGN],
              core && n_w == 4 && fin(v4) && !slipping && !sliding && fabs(fx) < ATT_AX_MAX);
    }
    x[X_PHI] = phi;
    x[X_THETA] = theta;
    if (standing && core) {
        x[X_BIAS_T] += dt;
        double kb = p[P_KBIAS];
        if (ok_p) x[X_BP] = x[X_BP] + kb * (sc[S_OUT6 + CH_P] - 0.0 - x[X_BP]);
        if (ok_q) x[X_BQ] = x[X_BQ] + kb * (sc[S_OUT6 + CH_Q] - 0.0 - x[X_BQ]);
        x[X_BR] = x[X_BR] + kb * (sc[S_OUT6 + CH_R] - 0.0 - x[X_BR]);
    }
    if (ok_az && core && (standing || (moving && gentle)))
        x[X_BAZ] = x[X_BAZ] + p[P_KBIAS] * (sc[S_OUT6 + CH_AZ] - g * cos(phi) * cos(theta) - x[X_BAZ]);
    int aligned = x[X_ALIGNED] != 0.0;
    double b_unc = p[P_GYRO_BIAS] * exp(-x[X_BIAS_T] * p[P_KBIAS] / p[P_DT]);  /* not yet learned */
    if (core) {  /* the attitude error it leaves: grows while the correction is off; held without the core inputs */
        x[X_ATT_E] += dt * b_unc;
        if (att_on) x[X_ATT_E] -= p[P_KATT] * x[X_ATT_E];
        x[X_ATT_E] = pmin(x[X_ATT_E], ATT_E_MAX);
    }

    /* 5. per corner */
    int lt = p[P_LOAD_TRANSFER] != 0.0;
    double dF[4] = {0.0, 0.0, 0.0, 0.0};
    if (lt) {
        double wx = p[P_M] * ax_obs * p[P_H] / p[P_L], wy = p[P_M] * ay_obs * p[P_H] / p[P_LW];
        dF[0] = 0.5 * (-wx - wy); dF[1] = 0.5 * (-wx + wy); dF[2] = 0.5 * (wx - wy); dF[3] = 0.5 * (wx + wy);
    }
    for (int i = 0; i < 4; i++) {
        double xc = p[P_XC + i], yc = p[P_YC + i];
        double azc = azk + yc * pd - xc * qd, axc, ayc;
        if (p[P_CORIOLIS] != 0.0) { axc = axk - yc * rd + vy * rr; ayc = ayk + xc * rd - vx * rr; }
        else { axc = axk - yc * rd; ayc = ayk + xc * rd; }  /* no tire carries the centripetal -r^2 (x_c, y_c) */
        sc[S_AXC + i] = axc;
        sc[S_AYC + i] = ayc;
        sc[S_AZE + i] = azc + p[P_ETAX + i] * axk + p[P_ETAY + i] * ayk;
    }
    arx_step(arx_c, arx_z, sc + S_AZE, sc + S_AZT, 4);
    for (int i = 0; i < 4; i++) {
        double axc = sc[S_AXC + i], ayc = sc[S_AYC + i], azt = sc[S_AZT + i];
        double mc = p[P_MC + i], fz_i = mc * (azt + g), den = fz_i - dF[i], axe = axc, aye = ayc;
        int loaded = 1;
        if (!(den > p[P_FZ_MIN]) || !(fz_i > p[P_FZ_MIN])) loaded = 0;
        else { double f = fz_i / den; axe = axc * f; aye = ayc * f; }
        if (loaded && p[P_LOAD_TRANSFER] != 0.0 && p[P_XFACTOR_STATIC] != 0.0) axe = axc * fz_i / (mc * g);
        double d_i = i < 2 ? delta : 0.0, c = cos(d_i), s = sin(d_i);
        sc[S_AXW + i] = c * axe + s * aye;
        sc[S_AYW + i] = -s * axe + c * aye;
        sc[S_FZI + i] = fz_i;
        sc[S_LOADED + i] = loaded ? 1.0 : 0.0;
    }
    /* kernels/corner.py wheel_torque_force, torque_share */
    for (int i = 0; i < 4; i++) sc[S_WIN + i] = ok_w[i] ? u[IN_W_FL + i] : NAN;
    sample_diff(sc + S_WIN, u_t + IN_W_FL, w_last, w_last_t, w_draw, p[P_DT_MIN], p[P_DT_MAX], 4);
    for (int i = 0; i < 4; i++) {
        int turning = ok_w[i] && u[IN_W_FL + i] * r_w >= p[P_TQ_LOCK] * vx;
        if (turning && valid(u, u_t, timeout, limit, IN_TQ_FL + i, t_ns))
            sc[S_FTQIN + i] = (u[IN_TQ_FL + i] - p[P_J_WHEEL] * w_draw[i]) / r_w;
        else sc[S_FTQIN + i] = NAN;
    }
    biquad_step(lpf_c, tq_z, sc + S_FTQIN, sc + S_FTQ, 4);
    for (int i = 0; i < 4; i++)
        sc[S_TQON + i] = (p[P_TQ_SHARE] != 0.0 && core && vx > p[P_VMIN] && fin(sc[S_FTQIN + i])
                          && sc[S_LOADED + i] != 0.0) ? 1.0 : 0.0;
    int n_tq = 0;
    for (int i = 0; i < 4; i++) sc[S_TQU + i] = 0.0;
    {
        double fz_s = 0.0, f_s = 0.0;
        for (int i = 0; i < 4; i++)
            if (sc[S_TQON + i] != 0.0) { n_tq++; fz_s += sc[S_FZI + i]; f_s += sc[S_FTQ + i]; }
        double f6_s = 0.0;
        for (int i = 0; i < 4; i++)
            if (sc[S_TQON + i] != 0.0) f6_s += p[P_MC + i] * sc[S_AXW + i];
        if (n_tq < 2 || !(fz_s > 0.0)) n_tq = 0;
        else if (!(fabs(f_s - f6_s) <= p[P_TQ_SUM_TOL] * pmax(fabs(f6_s), p[P_TQ_SUM_FLOOR] * fz_s))) {
            n_tq = -1;
            faults |= F_TORQUE_IMPLAUSIBLE;
        } else {
            double c_s = 0.0, *c = sc + S_TQC;
            for (int i = 0; i < 4; i++) {
                c[i] = 0.0;
                if (sc[S_TQON + i] != 0.0) {
                    double d = sc[S_FTQ + i] - sc[S_FZI + i] / fz_s * f_s, shrink = p[P_TQ_TOL] * fabs(sc[S_FTQ + i]);
                    c[i] = d > shrink ? d - shrink : (d < -shrink ? d + shrink : 0.0);
                    c_s += c[i];
                }
            }
            int moved = 0;
            double abs_s = 0.0;
            for (int i = 0; i < 4; i++)
                if (sc[S_TQON + i] != 0.0) { moved = moved || c[i] != 0.0; abs_s += fabs(sc[S_FTQ + i]); }
            for (int i = 0; i < 4; i++)
                if (sc[S_TQON + i] != 0.0) {
                    sc[S_AXW + i] += (c[i] - sc[S_FZI + i] / fz_s * c_s) / p[P_MC + i];
                    if (moved) sc[S_TQU + i] = 2.0 * p[P_TQ_TOL] * (fabs(sc[S_FTQ + i]) + sc[S_FZI + i] / fz_s * abs_s);
                }
        }
    }
    /* kernels/corner.py roll_share: without torques, a rolling axle in traction carries its rolling resistance only */
    for (int i = 0; i < 4; i++) sc[S_RSU + i] = 0.0;
    if (n_tq <= 0 && p[P_ROLL_SHARE] != 0.0 && core && vx > p[P_VMIN]) {
        double k_free = pmax(p[P_ROLL_FREE], p[P_VX_ERR] / vx), *kap = sc + S_KAP;
        for (int i = 0; i < 4; i++) {
            kap[i] = NAN;
            if (ok_w[i]) {
                double x_axle = i < 2 ? p[P_LF] : -p[P_LR], d_i = i < 2 ? delta : 0.0;
                double vlat = vy + x_axle * rr, vlon = vx - p[P_YC + i] * rr;  /* the wheel centre's velocity */
                double al = d_i - atan(vlat / pmax(fabs(vlon), p[P_VMIN]));
                double V = sqrt(vlon * vlon + vlat * vlat), vw = pmax(V * cos(al), p[P_VMIN]);
                kap[i] = r_w * u[IN_W_FL + i] / vw - 1.0;
            }
            sc[S_RSON + i] = sc[S_LOADED + i];
        }
        int driven = (int)p[P_ROLL_SHARE], ok = driven == 1 || driven == 2;
        int r0 = driven == 1 ? 2 : 0, d0 = 2 - r0, n_drive = 0;
        double ck_roll = p[P_CKAPPA] * (driven == 1 ? p[P_CK_REAR] : 1.0);  /* the rolling axle's nominal */
        double f_s = 0.0, fz_d = 0.0;
        if (ok && (sc[S_RSON + r0] == 0.0 || sc[S_RSON + r0 + 1] == 0.0 || !(fabs(kap[r0]) <= k_free)
                   || !(fabs(kap[r0 + 1]) <= k_free))) ok = 0;
        if (ok) {
            for (int i = 0; i < 4; i++) if (sc[S_RSON + i] != 0.0) f_s += p[P_MC + i] * sc[S_AXW + i];
            for (int i = d0; i < d0 + 2; i++)
                if (sc[S_RSON + i] != 0.0) {
                    if (!(kap[i] >= ROLL_DRIVE_RATIO * k_free)) ok = 0;
                    n_drive++;
                    fz_d += sc[S_FZI + i];
                }
        }
        if (ok && f_s > 0.0 && n_drive >= 1 && fz_d > 0.0) {
            double fz_f = sc[S_FZI + r0] + sc[S_FZI + r0 + 1];
            for (int i = 0; i < 4; i++)
                if (sc[S_RSON + i] != 0.0) {
                    int drive = i >= d0 && i < d0 + 2;
                    /* a rolling wheel carries its rolling resistance, which the driven ones overcome as well */
                    double f_new = drive ? (f_s + p[P_FRR] * fz_f) * sc[S_FZI + i] / fz_d
                                         : -p[P_FRR] * sc[S_FZI + i];
                    if (drive)
                        sc[S_RSU + i] = pmin(pmax(f_new - p[P_MC + i] * sc[S_AXW + i], 0.0),
                                             (ROLL_STIFF_MAX * ck_roll * k_free + p[P_FRR]) * fz_f * sc[S_FZI + i] / fz_d);
                    sc[S_AXW + i] = f_new / p[P_MC + i];
                }
        }
    }
    {   /* over the RLS window, as the utilisation that carries the shared force */
        double *rsu = sf + SF_RSUNC, kl = 1.0 - p[P_LAMBDA];
        for (int i = 0; i < 4; i++) {
            double fz_i = sc[S_FZI + i], un = fz_i > 0.0 ? sc[S_RSU + i] / fz_i : 0.0;
            rsu[i] += kl * (un - rsu[i]);
        }
    }
    int gate_car = core && vx > p[P_VMIN] && !spinning;
    x[X_DROP_S] += dt;
    for (int i = 0; i < 4; i++) {
        int restart = 0;
        double azt = sc[S_AZT + i], axw = sc[S_AXW + i], ayw = sc[S_AYW + i], fz_i = sc[S_FZI + i];
        int loaded = sc[S_LOADED + i] != 0.0;
        double d_i = i < 2 ? delta : 0.0;
        double phi_reg = azt + g;
        if (core && loaded) {
            rls_update(rls + 3 * i, phi_reg, axw, ayw, p[P_LAMBDA], p[P_PMAX], p[P_PHI_MIN]);
            rls_update(rls_f + 3 * i, phi_reg, axw, ayw, p[P_LAMBDA_FAST], p[P_PMAX], p[P_PHI_MIN]);
            restart = rls_drop_reset(rls_f + 3 * i, u_vf + 3 * i, phi_reg, axw, ayw, p[P_KVF], p[P_DROP_DELTA],
                                     p[P_PHI_MIN]);
            if (restart) lin_lp[4 * i] = NAN;  /* the fast window's slips; the paper's go on */
            ge_update(ge + 2 * i, phi_reg, axw, ayw, p[P_GE_X], p[P_GE_Y], p[P_PHI_MIN]);
        }
        sc[S_RST + i] = restart ? 1.0 : 0.0;
        double mux = rls[3 * i], muy = rls[3 * i + 1];
        double mu_use = sqrt(mux * mux + muy * muy);
        double x_axle = i < 2 ? p[P_LF] : -p[P_LR];
        double kappa = NAN, alpha = NAN;
        if (ok_w[i] && vx >= p[P_VMIN]) {  /* no slips below v_min */
            double vlat = vy + x_axle * rr, vlon = vx - p[P_YC + i] * rr, dn = pmax(fabs(vlon), p[P_VMIN]);
            alpha = d_i - atan(vlat / dn);
            double V = sqrt(vlon * vlon + vlat * vlat), vw = pmax(V * cos(alpha), p[P_VMIN]);
            kappa = r_w * u[IN_W_FL + i] / vw - 1.0;
        }
        double u_f = pmin(mu_use, sqrt(rls_f[3 * i] * rls_f[3 * i] + rls_f[3 * i + 1] * rls_f[3 * i + 1]));
        double lin = NAN, sig = NAN;
        if (fin(kappa) && fin(alpha)) {
            double vden = pmax(fabs(vx), p[P_VMIN]);
            double k_dead = pmax(p[P_KAPPA_DEAD], p[P_VX_ERR] / vden);  /* grows at low speed */
            double a_dead = p[P_ALPHA_DEAD] + b_unc * (fabs(x_axle) + p[P_L]) / vden;  /* unlearned yaw-rate bias */
            if (i < 2) a_dead += steer_unc;  /* a relative steering angle's offset not yet learned */
            double k2 = copysign(pmax(fabs(kappa) - k_dead, 0.0), kappa);
            double a2 = copysign(pmax(fabs(alpha) - a_dead, 0.0), alpha);
            double ck = p[P_CKAPPA] * (i < 2 ? 1.0 : p[P_CK_REAR]);  /* each axle's nominal */
            double ca = p[P_CALPHA] * (i < 2 ? 1.0 : p[P_CA_REAR]);
            if (p[P_TID] != 0.0) ck *= pmin(pmax(sf[SF_TID + TID_TH + (i < 2 ? 0 : 1)], TID_THETA_MIN), TID_THETA_MAX);
            double onek = pmax(1.0 + k2, 0.05), ta = tan(a2), lx = ck * k2, ly = ca * ta;
            lin = sqrt(lx * lx + ly * ly) / onek;
            sig = sqrt(k2 * k2 + ta * ta) / onek;
        }
        double lin_now = lin;
        sc[S_LNOW + i] = lin_now;
        double *ll = lin_lp + 4 * i;  /* over the fast RLS's window, then over the paper's */
        for (int w = 0; w < 2; w++) {
            double kw = 1.0 - (w == 0 ? p[P_LAMBDA_FAST] : p[P_LAMBDA]), *a = ll + 2 * w;
            if (fin(lin) && fin(a[0])) { a[0] += kw * (lin - a[0]); a[1] += kw * (sig - a[1]); }
            else { a[0] = lin; a[1] = sig; }
        }
        double *vf = u_vf + 3 * i, rs = p[P_STEADY_RATIO];  /* off the force curve's steady state */
        sc[S_TRANS + i] = (lin_now * rs < ll[0] || sqrt(vf[0] * vf[0] + vf[1] * vf[1]) > rs * u_f + p[P_UTIL_MARGIN])
                          ? 1.0 : 0.0;
        /* the slips of the window whose utilisation the inversion uses */
        double u_fast = sqrt(rls_f[3 * i] * rls_f[3 * i] + rls_f[3 * i + 1] * rls_f[3 * i + 1]);
        double w_s = 0.5 + (u_fast - mu_use) / p[P_SPAN_BLEND];
        w_s = fin(w_s) ? pmin(pmax(w_s, 0.0), 1.0) : 0.0;
        lin = w_s * ll[2] + (1.0 - w_s) * ll[0];
        sig = w_s * ll[3] + (1.0 - w_s) * ll[1];
        double eps, mu_a;
        brush_invert(u_f, lin, &eps, &mu_a);
        if (!(lin >= p[P_MU_LIN_MIN])) { eps = 0.0; mu_a = NAN; }
        if (core && loaded && restart && eps >= p[P_EPS_MIN]) x[X_DROP_S] = 0.0;  /* a friction drop */
        sc[S_LIN + i] = lin;
        sc[S_SIG + i] = sig;
        sc[S_U + i] = spinning ? 0.0 : u_f;
        double *o = out + i * N_OUT;
        o[O_UX] = mux; o[O_UY] = muy; o[O_FZ] = fz_i; o[O_FX] = p[P_MC + i] * axw; o[O_KAPPA] = kappa; o[O_ALPHA] = alpha;
        o[O_MU_A] = mu_a; o[O_EXC] = eps; o[O_MU_GE] = sqrt(ge[2 * i] * ge[2 * i] + ge[2 * i + 1] * ge[2 * i + 1]);
        if (!(core && ok_w[i])) { o[O_UX] = NAN; o[O_UY] = NAN; o[O_EXC] = NAN; }
        sc[S_NNX + 4 + i] = kappa;
    }

    /* 5c. the tire identification (stage_tire_id) */
    int driven = (int)p[P_TID];
    if (driven != 0) {
        double *t = sf + SF_TID;
        int gt = gate_car && aligned && !slipping && !sliding && vx >= TID_V_MIN && fabs(ay_obs) <= TID_AY_MAX
                 && fabs(delta) <= TID_DELTA_MAX;
        double fz_t = 0.0, fx_t = 0.0, k_roll = 0.0, hi_min = p[P_MU_MAX];
        int d0 = driven == 1 ? 0 : 2, r0 = 2 - d0;
        for (int i = 0; i < 4; i++) {
            double k = out[i * N_OUT + O_KAPPA], fz = out[i * N_OUT + O_FZ], fx = out[i * N_OUT + O_FX];
            if (!(ok_w[i] && fin(k) && fabs(k) <= TID_KAPPA_MAX && fz > 0.0 && fin(fx))) { gt = 0; continue; }
            fz_t += fz; fx_t += fx;
            if (i == r0 || i == r0 + 1) k_roll += 0.5 * k;
            double h = hi_lp[i];
            if (fin(h) && h < hi_min) hi_min = h;
        }
        double x_d = 0.0, y = 0.0;
        if (gt) { y = fx_t / fz_t; gt = y >= 0.0 && y <= pmin(p[P_TID_UMAX], TID_HI_SHARE * hi_min); }
        if (gt) {
            for (int i = d0; i < d0 + 2; i++) x_d += out[i * N_OUT + O_FZ] * (out[i * N_OUT + O_KAPPA] - k_roll);
            x_d *= p[P_CKAPPA] * (driven == 1 ? 1.0 : p[P_CK_REAR]) / fz_t;  /* the driven axle's nominal */
        }
        double *lp = t + TID_LP;
        if (gt) {
            double kl = pmin(1.0, 2.0 * M_PI * TID_LP_HZ * dt);
            double x0 = driven == 1 ? x_d : 0.0, x1 = driven == 2 ? x_d : 0.0, vr = vx / TID_V_REF, v2 = vr * vr;
            if (fin(lp[0])) {
                lp[0] += kl * (x0 - lp[0]); lp[1] += kl * (x1 - lp[1]); lp[2] += kl * (y - lp[2]);
                lp[3] += kl * (v2 - lp[3]);
            } else { lp[0] = x0; lp[1] = x1; lp[2] = y; lp[3] = v2; }
            t[TID_ON_S] += dt;
        } else {
            lp[0] = lp[1] = lp[2] = lp[3] = NAN;
            t[TID_ON_S] = 0.0;
        }
        t[TID_N] += 1.0;
        if (t[TID_FAULT_S] > 0.0) t[TID_FAULT_S] = pmax(t[TID_FAULT_S] - dt, 0.0);
        if (t[TID_FAULT_S] > 0.0) faults |= F_TIRE_CHANGED;
        if (gt && t[TID_ON_S] >= TID_SETTLE_S && t[TID_N] >= p[P_TID_DECIM]) {
            t[TID_N] = 0.0;
            const int n = N_TID_PAR;
            double *th = t + TID_TH, *pp = t + TID_P, *ths = t + TID_THS, *pps = t + TID_PS, *f = t + TID_F,
                   *w = t + TID_W;
            f[0] = lp[0]; f[1] = lp[1]; f[2] = 1.0; f[3] = lp[3];
            tireid_update(th, pp, f, lp[2], p[P_TID_R], 1.0, p[P_TID_Q], 2, w, n);
            tireid_update(ths, pps, f, lp[2], p[P_TID_R], p[P_TID_LAM_FAST], 0.0, 2, w, n);
            tireid_cap(pp, n, p[P_TID_V0], 2, TID_V_OFFSET);
            tireid_cap(pps, n, p[P_TID_V0], 2, TID_V_OFFSET);
            t[TID_UPDATES] += 1.0;
            double step_s = p[P_TID_DECIM] * dt;
            int changed = 0;
            for (int a = 0; a < 2; a++) {
                if (tireid_changed(th, pp, n, ths, pps, a, TID_SD_FAST, TID_K_SD, p[P_TID_REL])) {
                    t[TID_CHG_S + a] += step_s;
                    changed = changed || t[TID_CHG_S + a] >= TID_CHANGE_S;
                } else {
                    t[TID_CHG_S + a] = 0.0;
                }
            }
            if (changed) {  /* another tire: learned again from the short memory */
                for (int j = 0; j < n; j++) th[j] = ths[j];
                for (int j = 0; j < n * n; j++) pp[j] = pps[j];
                t[TID_CHG_S] = 0.0; t[TID_CHG_S + 1] = 0.0;
                t[TID_FAULT_S] = TID_REPORT_S;
                faults |= F_TIRE_CHANGED;
            }
        }
    }

    /* 6. Song's network */
    double mu_nn = NAN;
    if (p[P_W_NN] > 0.0 && gate_car && !sliding && n_w == 4 && ok_st) {
        for (int i = 0; i < 4; i++) sc[S_NNX + i] = u[IN_W_FL + i];
        sc[S_NNX + 8] = rr;
        sc[S_NNX + 9] = sc[S_OUT6 + CH_AX];
        sc[S_NNX + 10] = sc[S_OUT6 + CH_AY];
        sc[S_NNX + 11] = steer_deg;
        mu_nn = mlp_forward(nn, (int)pi[PI_NN_SHAPE], (int)pi[PI_NN_SHAPE + 1], (int)pi[PI_NN_SHAPE + 2], sc + S_NNX,
                            p[P_NN_MARGIN], sc + S_NNW);
    }

    /* 7. fusion */
    int crossing = x[X_DROP_S] < p[P_L] / pmax(vx, p[P_VMIN]) + p[P_DROP_HOLD];  /* a friction drop crosses */
    int degraded_all = !ok_az || !ok_p || !ok_q;
    double e_att = pmax(x[X_ATT_E], b_unc * p[P_DT] / p[P_KATT]) + b_unc * fabs(vx) / p[P_G];  /* an unlearned bias's attitude error */
    /* the yaw-balance split: the understeer on tires braking or driving has used, offsets and biases */
    double ux = ax_obs / p[P_G];
    double us = STEER_KIN_ERR * fabs(ay_obs) / pmax(1.0 - ux * ux, YS_STIFF_MIN);
    double ys_thr = p[P_YS_THR] + us + steer_unc + b_unc * p[P_L] / pmax(vx, p[P_VMIN]);
    double d_rate = fin(x[X_YS_DPREV]) ? (delta - x[X_YS_DPREV]) / dt : 0.0;  /* the steering's rate, low-passed */
    if (fin(d_rate)) x[X_YS_DRATE] += p[P_YS_K] * (d_rate - x[X_YS_DRATE]);
    x[X_YS_DPREV] = delta;
    yawsplit_update(&x[X_YS_DE], &x[X_YS_AGE], &x[X_YS_SIDE], delta, rr, vx, ax_obs, ay_obs, x[X_YS_DRATE], p[P_L], dt,
                    p[P_YS_K], ys_thr, YS_KEEP * p[P_YS_THR] + us, p[P_YS_AX_MIN], p[P_YS_AY_MAX], YS_STEER_RATE,
                    p[P_YS_HOLD], p[P_VMIN], core && ok_st);
    double side = x[X_YS_SIDE];
    int any_split = 0;
    for (int i = 0; i < 4; i++) {
        double *o = out + i * N_OUT;
        o[O_MU_NN] = mu_nn;
        if (!(core && ok_w[i])) {
            for (int c = 0; c < N_OUT; c++) o[c] = NAN;
            o[O_STATUS] = ST_INVALID;
            hi_lp[i] = NAN;
            exc_s[i] = 0.0;
            for (int c = 0; c < 3; c++) sf[SF_PEAK + 3 * i + c] = NAN;  /* no peak survives the wheel's gap */
            continue;
        }
        int degraded = degraded_all || (i < 2 && !ok_st);
        double age = (double)(t_ns - held_t[i]) * 1e-9;
        double eps = o[O_EXC], lin = sc[S_LIN + i];
        if (sc[S_TRANS + i] != 0.0) { eps = 0.0; lin = 0.0; }  /* the dwell neither counted nor restarted */
        else exc_s[i] = eps >= p[P_EPS_MIN] ? exc_s[i] + p[P_DT] : 0.0;
        if (exc_s[i] < p[P_EXC_DWELL]) eps = 0.0;
        if (!aligned) { eps = 0.0; lin = 0.0; }  /* the gravity in the accelerations not yet known */
        if (!(sc[S_U + i] >= p[P_MU_ROAD_MIN])) { eps = 0.0; lin = 0.0; }  /* below any road's friction: slips wrong */
        /* kernels/fusion.py peak_track: the peak this excited episode passed */
        {
            double *pk = sf + SF_PEAK + 3 * i, un = sqrt(u_vf[3 * i] * u_vf[3 * i] + u_vf[3 * i + 1] * u_vf[3 * i + 1]);
            double kk = pmin(p[P_PEAK_K], 1.0), sn = sc[S_LNOW + i];
            int rs = sc[S_RST + i] != 0.0;
            if (fin(un)) {
                pk[0] = (rs || !fin(pk[0])) ? un : pk[0] + kk * (un - pk[0]);
                int rising = 0;
                if (fin(sn)) {
                    double s_new = fin(pk[2]) ? pk[2] + kk * (sn - pk[2]) : sn;
                    rising = fin(pk[2]) && s_new > pk[2];
                    pk[2] = s_new;
                }
                if (!(exc_s[i] > 0.0 && aligned)) pk[1] = NAN;
                else if (rs || !fin(pk[1])) pk[1] = rising ? pk[0] : NAN;
                else pk[1] = rising ? pmax(pk[0], pk[1] - p[P_PEAK_FALL]) : pk[1] - p[P_PEAK_FALL];
            }
        }
        double mu_a = o[O_MU_A];
        /* of a force shared by load only (not a wheel's own, from its torque) */
        if (p[P_PEAK] != 0.0 && fin(sf[SF_PEAK + 3 * i + 1]) && fin(mu_a) && !(n_tq > 0 && sc[S_TQON + i] != 0.0))
            mu_a = pmax(mu_a, sf[SF_PEAK + 3 * i + 1]);
        /* split friction across the axle: this wheel slips far more than its partner */
        int shared = n_tq > 0 && sc[S_TQON + i] != 0.0 && sc[S_TQON + (i ^ 1)] != 0.0;
        if (shared && fabs(out[i * N_OUT + O_UY]) > p[P_TQ_LAT] * fabs(out[i * N_OUT + O_UX])) shared = 0;
        int split = !shared &&
                    split_axle(sc[S_LIN + i], sc[S_U + i], sc[S_LIN + (i ^ 1)], sc[S_U + (i ^ 1)], p[P_SPLIT_RATIO],
                               p[P_SPLIT_LIN], p[P_UTIL_MARGIN]);
        if (split) lin = 0.0;  /* its utilisation is the axle's by load: no upper bound from its slip either */
        /* a drop crosses the wheelbase: load-shared wheels not observed, torque-shared ones for drop_hold_s */
        if (crossing && (!shared || x[X_DROP_S] < p[P_DROP_HOLD])) split = 1;
        int ysplit = side != 0.0 && !shared;  /* the yaw balance's low side as split, the other keeps its bound */
        if (ysplit && (side > 0.0) == (i % 2 == 0)) split = 1;
        else if (ysplit) { eps = 0.0; lin = 0.0; held[i] = NAN; }
        if (split) { eps = 0.0; held[i] = NAN; any_split = 1; }  /* lower than its partner: no held value */
        if (eps >= p[P_EPS_MIN] && p[P_SAT_SOFT] < 1.0) {  /* saturated with a softer tire too */
            double e_s, m_s;
            brush_invert(sc[S_U + i], lin * p[P_SAT_SOFT], &e_s, &m_s);
            if (!(e_s >= p[P_EPS_MIN])) eps = 0.0;
        }
        if (eps >= p[P_EPS_MIN] && gate_car && aligned &&  /* the tire now uses more than they say: they lag */
            sqrt(u_vf[3 * i] * u_vf[3 * i] + u_vf[3 * i + 1] * u_vf[3 * i + 1]) >
                pmax(mu_a, sc[S_U + i]) + p[P_OBS_REFUTE] + e_att)
            eps = 0.0;
        /* the tire now (5 ms utilisation) uses more than the held friction: the road's grip rose, the hold ends */
        if (p[P_HELD_REFUTE] != 0.0 && gate_car && aligned &&
            sqrt(u_vf[3 * i] * u_vf[3 * i] + u_vf[3 * i + 1] * u_vf[3 * i + 1]) > held[i] + p[P_UTIL_MARGIN] + e_att)
            held[i] = NAN;
        double mu, lo, hi, held_mu;
        int st, observed;
        fusion_wheel(sc[S_U + i], eps, mu_a, lin, sc[S_SIG + i], mu_nn, p[P_W_NN], gate_car,
                     degraded, held[i], age, p, p[P_UTIL_MARGIN] + e_att, p[P_HI_UTIL] + e_att, &mu, &lo, &hi, &st,
                     &held_mu, &observed);
        if (p[P_UTIL_FLOOR] != 0.0 && observed && !split && aligned) {  /* at least the utilisation, less the load's error */
            double fz_i = sc[S_FZI + i], d_fz = CG_H_REL_UNC * fabs(fz_i - p[P_MC + i] * p[P_G]) / pmax(fz_i, 1.0);
            mu = pmin(pmax(mu, sc[S_U + i] * (1.0 - d_fz)), hi);
            held_mu = mu;
        }
        if (split || !aligned) lo = 0.0;
        if (sc[S_TQU + i] > 0.0 && sc[S_FZI + i] > 0.0) lo = pmax(lo - sc[S_TQU + i] / sc[S_FZI + i], 0.0);
        if (sf[SF_RSUNC + i] > 0.0) lo = pmax(lo - sf[SF_RSUNC + i], 0.0);  /* roll_share's, over the window */
        held[i] = held_mu;
        double h = hi_lp[i];
        if (!fin(h)) h = hi;
        else if (hi < h) h += p[P_KHI] * (hi - h);
        else h = pmin(hi, h + p[P_HI_RISE]);
        /* the tire carries more than the bound allows (5 ms utilisation): the bound is contradicted */
        if (gate_car && aligned && !split &&
            sqrt(u_vf[3 * i] * u_vf[3 * i] + u_vf[3 * i + 1] * u_vf[3 * i + 1]) > h + p[P_UTIL_MARGIN] + e_att)
            h = p[P_MU_MAX];
        hi_lp[i] = h;
        hi = pmax(h, lo);
        if (fin(mu)) hi = pmax(hi, mu);
        if (observed) held_t[i] = t_ns;
        o[O_MU] = mu; o[O_LO] = lo; o[O_HI] = hi; o[O_STATUS] = st;
        if (!aligned) { o[O_UX] = NAN; o[O_UY] = NAN; }  /* an unknown share of gravity in the utilisation */
    }
    fusion_road(out, p[P_MU_MAX]);
    {  /* road_fuse: a split guard withdrew a wheel's estimate, or estimates on one side only - no road mean */
        double *r = out + ROAD * N_OUT;
        r[O_ROAD_SPLIT] = any_split ? 1.0 : 0.0;
        int left = fin(out[0 * N_OUT + O_MU]) || fin(out[2 * N_OUT + O_MU]);
        int right = fin(out[1 * N_OUT + O_MU]) || fin(out[3 * N_OUT + O_MU]);
        if ((any_split || left != right) && r[O_STATUS] != ST_INVALID) {
            double lo_r = INFINITY;
            for (int i = 0; i < 4; i++)
                if (out[i * N_OUT + O_STATUS] != ST_INVALID) lo_r = pmin(lo_r, out[i * N_OUT + O_LO]);
            r[O_MU] = NAN; r[O_LO] = lo_r; r[O_HI] = p[P_MU_MAX]; r[O_CONF] = 0.0; r[O_STATUS] = ST_NOT_OBSERVABLE;
        }
    }
    out[ROAD * N_OUT + O_MU_NN] = mu_nn;

    /* sanitize */
    for (int i = 0; i < 5; i++) {
        double *o = out + i * N_OUT;
        for (int c = 0; c < N_OUT; c++) if (isinf(o[c])) o[c] = NAN;
        double st = o[O_STATUS];
        if (st == ST_VALID || st == ST_DEGRADED) {
            int ok = 1;
            double v3[3] = {o[O_MU], o[O_LO], o[O_HI]};
            for (int c = 0; c < 3; c++) if (!(v3[c] >= 0.0 && v3[c] <= p[P_MU_MAX])) ok = 0;
            if (!ok) { o[O_MU] = NAN; o[O_LO] = NAN; o[O_HI] = NAN; o[O_STATUS] = ST_INVALID; }
        }
    }
    diag[D_VX] = vx; diag[D_VY] = vy; diag[D_PHI] = phi; diag[D_THETA] = theta; diag[D_AX] = axk; diag[D_AY] = ayk;
    diag[D_AZ] = azk; diag[D_VREF] = vref; diag[D_SLIPPING] = slipping ? 1.0 : 0.0; diag[D_FAULTS] = (double)faults;
    return faults;
}

/* n steps over recorded inputs (u: n x N_INPUTS, u_t: n x N_INPUTS, t: n), outputs of every step into
 * out_all (n x 5 x N_OUT); per-step times in ns into ns_out (clock_gettime around each call). */
void mufric_run(int64_t n, const int64_t *t, const double *u, const int64_t *u_t, const double *pf, const int64_t *pi,
                double *sf, int64_t *si, double *out_all, double *diag, int64_t *ns_out) {
    struct timespec a, b;
    for (int64_t k = 0; k < n; k++) {
        clock_gettime(CLOCK_MONOTONIC, &a);
        mufric_step(t[k], u + k * N_INPUTS, u_t + k * N_INPUTS, pf, pi, sf, si, out_all + k * 5 * N_OUT, diag);
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns_out[k] = (int64_t)(b.tv_sec - a.tv_sec) * 1000000000LL + (b.tv_nsec - a.tv_nsec);
    }
}
