/* The crossing controller (controller.h), operation for operation the Python controller of
 * src/decoupled_rrr/simulation/control.py, so that the two give the same torques (to the last bit
 * where libm agrees; tests/test_c_controller.py). C99, libm only. The model is the package's
 * generated kernel (src/decoupled_rrr/kernels/c/drr_kernels.c, from kernels/source.py), included
 * here so that the compiler inlines it into the step. */
#include "controller.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "drr_kernels.c" /* the package's generated model: drr_model_sample */
#include "model.c"

#define PI 3.141592653589793

/* Python's min(a, b) and max(a, b): a unless b is strictly beyond it (NaN-safe the same way). */
static double py_min(double a, double b) { return b < a ? b : a; }
static double py_max(double a, double b) { return b > a ? b : a; }

/* CPython's math.hypot (Modules/mathmodule.c, vector_norm for two coordinates, 3.11): the
 * correctly rounded (in almost every case) norm, which libm's hypot is not; the Python controller
 * calls it, so the library computes it the same way. */
typedef struct {
    double hi, lo;
} dl_pair;

static dl_pair dl_split(double x) { /* Dekker (5.5), (5.6): Veltkamp's constant 2^27 + 1 */
    const double t = x * 134217729.0;
    const double hi = t - (t - x);
    dl_pair r;
    r.hi = hi;
    r.lo = x - hi;
    return r;
}

static dl_pair dl_mul(double x, double y) { /* Dekker (5.12): x y = z + zz exactly */
    const dl_pair xx = dl_split(x), yy = dl_split(y);
    const double p = xx.hi * yy.hi;
    const double q = xx.hi * yy.lo + xx.lo * yy.hi;
    const double z = p + q;
    dl_pair r;
    r.hi = z;
    r.lo = p - z + q + xx.lo * yy.lo;
    return r;
}

static dl_pair dl_fast_sum(double a, double b) { /* |a| >= |b|: a + b = x + y exactly */
    const double x = a + b;
    dl_pair r;
    r.hi = x;
    r.lo = (a - x) + b;
    return r;
}

static double py_hypot(double a, double b) {
    double v[2], mx, scale, csum = 1.0, frac1 = 0.0, frac2 = 0.0, h, x;
    dl_pair pr, sm;
    int e, i;
    v[0] = fabs(a);
    v[1] = fabs(b);
    mx = v[0] > v[1] ? v[0] : v[1];
    if (isinf(v[0]) || isinf(v[1])) return INFINITY;
    if (isnan(v[0]) || isnan(v[1])) return NAN;
    if (mx == 0.0) return mx;
    frexp(mx, &e);
    if (e < -1023) return DBL_MIN * py_hypot(v[0] / DBL_MIN, v[1] / DBL_MIN);
    scale = ldexp(1.0, -e);
    for (i = 0; i < 2; i++) {
        x = v[i] * scale;
        pr = dl_mul(x, x);
        sm = dl_fast_sum(csum, pr.hi);
        csum = sm.hi;
        frac1 += pr.lo;
        frac2 += sm.lo;
    }
    h = sqrt(csum - 1.0 + (frac1 + frac2));
    pr = dl_mul(-h, h);
    sm = dl_fast_sum(csum, pr.hi);
    csum = sm.hi;
    frac1 += pr.lo;
    frac2 += sm.lo;
    x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h);
    return h / scale;
}

static int finite3(const double *v) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

/* Row fields */
#define T_X 1
#define T_XD 4
#define T_XDD 7
#define T_Q 10
#define T_QD 13
#define T_TAU 16

int crossing_init(crossing_controller *c, const crossing_params *params, const double *table, size_t rows) {
    const crossing_params *p = params;
    size_t i;
    const size_t width = CROSSING_ROW_WIDTH(p->kind);
    const double delay = nearbyint(p->lead / p->period - 0.5);
    if (p->kind < CROSSING_FEEDFORWARD || p->kind > CROSSING_LQR_KALMAN) return CROSSING_INIT_BAD_KIND;
    if (p->kind == CROSSING_LQR_KALMAN && p->has_phi) return CROSSING_INIT_BAD_KIND; /* encoders only */
    if (!(p->period > 0.0) || !(p->lead >= 0.0) || !isfinite(p->period) || !isfinite(p->lead))
        return CROSSING_INIT_BAD_TIMING;
    if (p->kind == CROSSING_LQR_KALMAN && !(delay >= 0.0 && delay <= CROSSING_MAX_DELAY))
        return CROSSING_INIT_BAD_TIMING;
    {
        const double g[] = {p->kp, p->kd, p->wn, p->zeta, p->sine_zero, p->observe_zero};
        for (i = 0; i < sizeof g / sizeof g[0]; i++)
            if (!(g[i] >= 0.0) || !isfinite(g[i])) return CROSSING_INIT_BAD_GAINS;
        if (!(p->sine_full > p->sine_zero) || !(p->observe_full > p->observe_zero) || p->sine_full > 1.0 ||
            p->observe_full > 1.0 || !(p->velocity_cutoff_hz > 0.0) || !isfinite(p->velocity_cutoff_hz) ||
            !(p->fivebar_sine_full > 0.0) || p->max_lost < 0 || (p->mu != 1.0 && p->mu != -1.0 && p->mu != 0.0))
            return CROSSING_INIT_BAD_GAINS;
        for (i = 0; i < CROSSING_N_CONSTANTS; i++)
            if (!isfinite(p->constants[i])) return CROSSING_INIT_BAD_GAINS;
    }
    if (table == NULL || rows == 0) return CROSSING_INIT_BAD_TABLE;
    for (i = 0; i < rows * width; i++)
        if (!isfinite(table[i])) return CROSSING_INIT_BAD_TABLE;
    memset(c, 0, sizeof *c);
    c->p = *p;
    c->table = table;
    c->rows = rows;
    c->row = width;
    c->delay = p->kind == CROSSING_LQR_KALMAN ? (int)delay : 0;
    c->a = exp(-2.0 * PI * p->velocity_cutoff_hz * p->period);
    for (i = 0; i < 3; i++) {
        c->q_p[i] = table[T_Q + i];
        c->x_p[i] = table[T_X + i];
        c->q_v[i] = 0.0;
        c->x_v[i] = 0.0;
    }
    return CROSSING_INIT_OK;
}

void crossing_model(const double constants[CROSSING_N_CONSTANTS], const double in[9], double out[CROSSING_N_OUTPUTS]) {
    drr_model_sample(constants, in, out);
}

size_t crossing_sizeof(int which) {
    return which == 0 ? sizeof(crossing_params) : which == 1 ? sizeof(crossing_controller) : CROSSING_FORMAT_VERSION;
}

double crossing_angle_from_counts(int64_t count, int bits, double zero) {
    return zero + (double)count * (2.0 * PI / ldexp(1.0, bits));
}

/* control._Filter: v = a v + (1 - a) (p - p_prev) / T, p_prev = p; v is written to out. */
static void filter(double a, double T, double *prev, double *v, const double *p) {
    int i;
    for (i = 0; i < 3; i++) {
        v[i] = a * v[i] + (1.0 - a) * (p[i] - prev[i]) / T;
        prev[i] = p[i];
    }
}

#define GAUSS_NEWTON_STEPS 4 /* estimation.GAUSS_NEWTON_STEPS */

/* estimation.three_circle_point: the point nearest in least squares to the circles (px[i], py[i], L[i]),
 * i = 0..2, by Gauss-Newton from (*cx, *cy), in place; stops where the normal equations are singular. */
static void three_circle_point(const double px[3], const double py[3], const double L[3], double *cx,
                               double *cy) {
    int step, i;
    for (step = 0; step < GAUSS_NEWTON_STEPS; step++) {
        double jxx = 0.0, jxy = 0.0, jyy = 0.0, gx = 0.0, gy = 0.0, det;
        for (i = 0; i < 3; i++) {
            const double dx = *cx - px[i], dy = *cy - py[i];
            const double rho = py_hypot(dx, dy);
            double ux, uy, r;
            if (rho == 0.0) continue;
            ux = dx / rho;
            uy = dy / rho;
            r = rho - L[i];
            jxx = jxx + ux * ux;
            jxy = jxy + ux * uy;
            jyy = jyy + uy * uy;
            gx = gx + ux * r;
            gy = gy + uy * r;
        }
        det = jxx * jyy - jxy * jxy;
        if (!(det > 1e-12)) break;
        *cx -= (jyy * gx - jxy * gy) / det;
        *cy -= (jxx * gy - jxy * gx) / det;
    }
}

/* Controller.pose: C measured (C_m, when given), else by the five-bar's direct geometry (with C_ref, the
 * reference C, when given: fitted to three circles from the pose filter's prediction with phi measured
 * (Controller.three_circle_C), else the branch nearest C_ref), phi measured or leg 3's direct geometry
 * nearest phi_ref; out = (x, y, phi, s). */
static void pose(const crossing_controller *c, const double *q_m, double phi_ref, double phi_m,
                 const double *C_ref, const double *C_m, double out[4]) {
    const double *k = c->p.constants; /* Ox 0-2, Oy 3-5, L1 6-8, L2 9-11, R 15 */
    const double R = k[15];
    double ax[3], ay[3], X[3], cx, cy, phi, ex, ey, ux, uy;
    int i;
    for (i = 0; i < 3; i++) {
        ax[i] = k[0 + i] + k[6 + i] * cos(q_m[i]);
        ay[i] = k[3 + i] + k[6 + i] * sin(q_m[i]);
    }
    if (C_m != NULL) { /* a sensor on C */
        cx = C_m[0];
        cy = C_m[1];
    } else if (C_ref != NULL && c->p.has_phi) { /* leg 3's circle pins C along n (estimation) */
        const double T = c->p.period;
        const double px[3] = {ax[0], ax[1], ax[2] - R * cos(phi_m)};
        const double py[3] = {ay[0], ay[1], ay[2] - R * sin(phi_m)};
        cx = c->x_p[0] + c->x_v[0] * T; /* the pose filter's prediction, before this step's update */
        cy = c->x_p[1] + c->x_v[1] * T;
        three_circle_point(px, py, k + 9, &cx, &cy);
    } else {
        rrr_circle_intersection(ax[0], ay[0], k[9], ax[1], ay[1], k[10], c->p.mu, X);
        cx = X[0];
        cy = X[1];
        if (C_ref != NULL) { /* the other branch (mu flipped) when it is nearer the reference */
            rrr_circle_intersection(ax[0], ay[0], k[9], ax[1], ay[1], k[10], -c->p.mu, X);
            if (py_hypot(X[0] - C_ref[0], X[1] - C_ref[1]) < py_hypot(cx - C_ref[0], cy - C_ref[1])) {
                cx = X[0];
                cy = X[1];
            }
        }
    }
    if (!c->p.has_phi) {
        double best = 0.0;
        int have = 0, j;
        for (j = 0; j < 2; j++) {
            const double sigma = j == 0 ? 1.0 : -1.0;
            double ph;
            rrr_circle_intersection(cx, cy, R, ax[2], ay[2], k[11], sigma, X);
            ph = atan2(X[1] - cy, X[0] - cx);
            ph += 2 * PI * nearbyint((phi_ref - ph) / (2 * PI)); /* Python's round: half to even */
            if (!have || fabs(ph - phi_ref) < fabs(best - phi_ref)) best = ph;
            have = 1;
        }
        phi = best;
    } else {
        phi = phi_m;
    }
    ex = cos(phi);
    ey = sin(phi);
    ux = cx + R * ex - ax[2];
    uy = cy + R * ey - ay[2];
    out[0] = cx;
    out[1] = cy;
    out[2] = phi;
    out[3] = (ex * uy - ey * ux) / py_hypot(ux, uy);
}

static void model_at(const crossing_controller *c, const double *xp, const double *xd, double a0, double a1,
                     double a2, rrr_output *o) {
    const double s[DRR_N_SAMPLE] = {xp[0], xp[1], xp[2], xd[0], xd[1], xd[2], a0, a1, a2};
    double out[DRR_N_OUT];
    drr_model_sample(c->p.constants, s, out);
    memcpy(o, out, sizeof out); /* rrr_output: the same fields in the same order */
}

static double fivebar_g(double nx, double ny, const rrr_output *o) {
    return nx * (o->wp1 - o->ux3 * o->lam3) + ny * (o->wp2 - o->uy3 * o->lam3);
}

/* Controller._fivebar_blend: C's commanded acceleration a[0..1] blended near the five-bar's
 * singularity into the one that meets its crossing condition. */
static void fivebar_blend(const crossing_controller *c, const double *xp, const double *xd, double *a) {
    rrr_output out, o1;
    double w5, norm, nx, ny, g0, g1, alpha;
    model_at(c, xp, xd, a[0], a[1], a[2], &out);
    w5 = py_min(1.0, fabs(out.fivebar_sine) / c->p.fivebar_sine_full);
    if (w5 >= 1.0 || !isfinite(out.fivebar_sine)) return;
    norm = py_hypot(out.ux1, out.uy1);
    nx = -out.uy1 / norm;
    ny = out.ux1 / norm;
    g0 = fivebar_g(nx, ny, &out);
    model_at(c, xp, xd, a[0] + nx, a[1] + ny, a[2], &o1);
    g1 = fivebar_g(nx, ny, &o1);
    alpha = (g1 != g0 && isfinite(g1 - g0)) ? -g0 / (g1 - g0) : 0.0;
    a[0] = a[0] + (1.0 - w5) * alpha * nx;
    a[1] = a[1] + (1.0 - w5) * alpha * ny;
}

/* joint PD about the row r: tau_r + kp (q_r - (q_m + qd L)) + kd (qd_r - qd) */
static void joint_pd(const crossing_controller *c, const double *r, const double *q_m, const double *qd,
                     double *tau) {
    int i;
    for (i = 0; i < 3; i++) {
        const double q_pred = q_m[i] + qd[i] * c->p.lead;
        tau[i] = r[T_TAU + i] + c->p.kp * (r[T_Q + i] - q_pred) + c->p.kd * (r[T_QD + i] - qd[i]);
    }
}

/* Controller._computed_torque */
/* The measured pose [x, y, phi] and its filtered rate: pose() from the joints (and the sensors), with
 * the five-bar's crossing told by the reference C at t_k, then the velocity filter; est (4,) as pose's. */
static void estimate(crossing_controller *c, const double *r, const double *q_m, double phi_m,
                     const double *C_m, double *est) {
    const crossing_params *sp = &c->p;
    double C_ref[2];
    if (sp->fivebar_crossing) { /* the reference C at t_k */
        C_ref[0] = r[T_X + 0] - r[T_XD + 0] * sp->lead;
        C_ref[1] = r[T_X + 1] - r[T_XD + 1] * sp->lead;
    }
    pose(c, q_m, r[T_X + 2], phi_m, sp->fivebar_crossing ? C_ref : NULL, sp->has_point ? C_m : NULL, est);
    filter(c->a, sp->period, c->x_p, c->x_v, est);
}

static int computed_torque(crossing_controller *c, const double *r, const double *q_m, double phi_m,
                           const double *C_m, double *tau) {
    const crossing_params *sp = &c->p;
    const double L = sp->lead;
    double est[4], xp[3], e[3], ed[3], acc[3], w, h2[3], hmin;
    rrr_output out;
    int i, leg;
    estimate(c, r, q_m, phi_m, C_m, est);
    for (i = 0; i < 3; i++) {
        xp[i] = est[i] + c->x_v[i] * L;
        e[i] = r[T_X + i] - xp[i];
        ed[i] = r[T_XD + i] - c->x_v[i];
        acc[i] = r[T_XDD + i] + 2.0 * sp->zeta * sp->wn * ed[i] + pow(sp->wn, 2.0) * e[i]; /* wn**2 as Python computes it */
        c->pose[i] = xp[i];
    }
    c->sine = est[3];
    if (sp->fivebar_crossing) fivebar_blend(c, xp, c->x_v, acc);
    w = py_min(1.0, py_max(0.0, (fabs(est[3]) - sp->sine_zero) / (sp->sine_full - sp->sine_zero)));
    if (w < 1.0) { /* phidd* with t_s^T w_p = 0: w_p,3 is affine in phidd */
        rrr_output o0, o1;
        double a_star;
        model_at(c, xp, c->x_v, acc[0], acc[1], 0.0, &o0);
        model_at(c, xp, c->x_v, acc[0], acc[1], 1.0, &o1);
        a_star = o1.wp3 != o0.wp3 ? -o0.wp3 / (o1.wp3 - o0.wp3) : acc[2];
        acc[2] = w * acc[2] + (1.0 - w) * a_star;
    }
    model_at(c, xp, c->x_v, acc[0], acc[1], acc[2], &out);
    tau[0] = out.tau1;
    tau[1] = out.tau2;
    tau[2] = out.tau3;
    h2[0] = out.h21;
    h2[1] = out.h22;
    h2[2] = out.h23;
    hmin = h2[0];
    leg = 1;
    for (i = 1; i < 3; i++)
        if (h2[i] < hmin) {
            hmin = h2[i];
            leg = i + 1;
        }
    if (hmin < 0.0) { /* the nominal legs do not reach the predicted pose: IDM undefined */
        c->issue_leg = leg;
        tau[0] = tau[1] = tau[2] = NAN;
        return CROSSING_ERR_REACH;
    }
    if (out.det5 == 0.0) { /* exactly on the five-bar's singularity: lam_1, lam_2 are 0 / 0 */
        for (i = 0; i < 3; i++) tau[i] = r[T_TAU + i];
        return CROSSING_OK;
    }
    if (!finite3(tau)) { /* exactly on leg 3's singularity (a33 = 0): the limit lam_3 = 0 */
        double lam[5];
        rrr_multipliers(out.ux1, out.ux2, out.ux3, out.uy1, out.uy2, out.uy3, out.b1, out.b2, out.b3, out.wb1,
                        out.wb2, out.wb3, out.wp1, out.wp2, out.det5, 0.0, lam);
        tau[0] = lam[2];
        tau[1] = lam[3];
        tau[2] = lam[4];
    }
    if (!sp->has_phi) { /* phi from leg 3's direct geometry: unobservable near the singularity */
        const double w_obs =
            py_min(1.0, py_max(0.0, (fabs(est[3]) - sp->observe_zero) / (sp->observe_full - sp->observe_zero)));
        if (w_obs < 1.0) {
            double pd[3];
            joint_pd(c, r, q_m, c->q_v, pd);
            for (i = 0; i < 3; i++) tau[i] = w_obs * tau[i] + (1.0 - w_obs) * pd[i];
        }
    }
    return finite3(tau) ? CROSSING_OK : CROSSING_ERR_NOT_FINITE;
}

/* Controller._lqr: tau = tau_r - K z, z from the pose estimate and its filter (platform sensor) or from
 * the joints' errors through the tabulated damped inverse P (encoders only). */
static int lqr(crossing_controller *c, const double *r, const double *q_m, double phi_m, const double *C_m,
               double *tau) {
    const crossing_params *sp = &c->p;
    const double L = sp->lead;
    const double *K = r + CROSSING_LQR_GAIN, *P = r + CROSSING_LQR_INVERSE;
    double *z = c->z;
    int i, j;
    if (!sp->has_phi) {
        double e[3], ed[3];
        for (i = 0; i < 3; i++) {
            e[i] = q_m[i] + c->q_v[i] * L - r[T_Q + i];
            ed[i] = c->q_v[i] - r[T_QD + i];
        }
        for (i = 0; i < 3; i++) {
            z[i] = P[3 * i] * e[0] + P[3 * i + 1] * e[1] + P[3 * i + 2] * e[2];
            z[3 + i] = P[3 * i] * ed[0] + P[3 * i + 1] * ed[1] + P[3 * i + 2] * ed[2];
        }
    } else {
        double est[4];
        estimate(c, r, q_m, phi_m, C_m, est);
        for (i = 0; i < 3; i++) {
            c->pose[i] = est[i] + c->x_v[i] * L;
            z[i] = c->pose[i] - r[T_X + i];
            z[3 + i] = c->x_v[i] - r[T_XD + i];
        }
        c->sine = est[3];
    }
    for (i = 0; i < 3; i++) {
        double u = 0.0;
        for (j = 0; j < 6; j++) u += K[6 * i + j] * z[j];
        tau[i] = r[T_TAU + i] - u;
    }
    return finite3(tau) ? CROSSING_OK : CROSSING_ERR_NOT_FINITE;
}

/* y = A x (A: n x m, row-major), the sums in order */
static void matvec(const double *A, const double *x, int n, int m, double *y) {
    int i, j;
    for (i = 0; i < n; i++) {
        double s = 0.0;
        for (j = 0; j < m; j++) s += A[m * i + j] * x[j];
        y[i] = s;
    }
}

/* z <- Phi z + Gam u_j (u_j = 0 for j < 0): the row r's sampled system */
static void propagate(const crossing_controller *c, const double *r, int64_t j, double *z) {
    const double zero[3] = {0.0, 0.0, 0.0};
    const double *u = j >= 0 ? c->u[j % (CROSSING_MAX_DELAY + 1)] : zero;
    double a[6], b[6];
    int i;
    matvec(r + CROSSING_KALMAN_PHI, z, 6, 6, a);
    matvec(r + CROSSING_KALMAN_GAM, u, 6, 3, b);
    for (i = 0; i < 6; i++) z[i] = a[i] + b[i];
}

/* Controller._lqr_kalman at instant k = c->k - 1 */
static int lqr_kalman(crossing_controller *c, const double *r, const double *q_m, double *tau) {
    const int64_t k = (int64_t)c->k - 1, last = (int64_t)c->rows - 1, d = c->delay;
    const double T = c->p.period;
    double *z_hat = c->z_hat, *z = c->z, Hz[3], innov[3], Lv[6], u[3];
    const double *f;
    int64_t m;
    int i;
#define ROW_AT(i) (c->table + (size_t)((i) < last ? (i) : last) * c->row)
    if (k) propagate(c, ROW_AT(k - 1), k - 1 - d, z_hat);
    f = ROW_AT(k);
    matvec(f + CROSSING_KALMAN_H, z_hat, 3, 6, Hz);
    for (i = 0; i < 3; i++) innov[i] = q_m[i] - f[CROSSING_KALMAN_Q + i] - Hz[i];
    matvec(f + CROSSING_KALMAN_GAIN, innov, 6, 3, Lv);
    for (i = 0; i < 6; i++) z[i] = z_hat[i] = z_hat[i] + Lv[i];
    for (m = 0; m < d; m++) propagate(c, ROW_AT(k + m), k - d + m, z); /* the corrections not yet applied */
#undef ROW_AT
    for (i = 0; i < 3; i++) z[i] = z[i] + 0.5 * T * z[3 + i];
    matvec(r + CROSSING_LQR_GAIN, z, 3, 6, u);
    for (i = 0; i < 3; i++) {
        c->u[k % (CROSSING_MAX_DELAY + 1)][i] = -u[i];
        tau[i] = r[T_TAU + i] + -u[i];
    }
    return finite3(tau) ? CROSSING_OK : CROSSING_ERR_NOT_FINITE;
}

int crossing_step(crossing_controller *c, const double q_m[3], double phi_m, const double C_m[2], int valid,
                  double tau[3]) {
    const size_t kk = c->k < c->rows ? (size_t)c->k : c->rows - 1;
    const double *r = c->table + kk * c->row;
    const double T = c->p.period;
    double q[3], C[2] = {0.0, 0.0};
    int i, status = CROSSING_OK;
    c->k++;
    c->issue_leg = 0;
    if (!valid || !finite3(q_m) || (c->p.has_phi && !isfinite(phi_m)) ||
        (c->p.has_point && (C_m == NULL || !isfinite(C_m[0]) || !isfinite(C_m[1])))) {
        c->lost++;
        if (c->lost > c->p.max_lost) {
            for (i = 0; i < 3; i++) tau[i] = r[T_TAU + i];
            return CROSSING_ERR_LOST;
        }
        for (i = 0; i < 3; i++) q[i] = c->q_p[i] + c->q_v[i] * T; /* leaves q_v unchanged */
        phi_m = c->x_p[2] + c->x_v[2] * T;
        C[0] = c->x_p[0] + c->x_v[0] * T;
        C[1] = c->x_p[1] + c->x_v[1] * T;
        status = CROSSING_PREDICTED;
    } else {
        c->lost = 0;
        for (i = 0; i < 3; i++) q[i] = q_m[i];
        if (c->p.has_point) {
            C[0] = C_m[0];
            C[1] = C_m[1];
        }
    }
    filter(c->a, T, c->q_p, c->q_v, q);
    if (c->p.kind == CROSSING_FEEDFORWARD) {
        for (i = 0; i < 3; i++) tau[i] = r[T_TAU + i];
        return status;
    }
    if (c->p.kind == CROSSING_JOINT_PD) {
        joint_pd(c, r, q, c->q_v, tau);
        return status;
    }
    {
        const int law = c->p.kind == CROSSING_LQR          ? lqr(c, r, q, phi_m, C, tau)
                        : c->p.kind == CROSSING_LQR_KALMAN ? lqr_kalman(c, r, q, tau)
                                                           : computed_torque(c, r, q, phi_m, C, tau);
        return law < 0 ? law : status;
    }
}

/* ---- the plan file (not for the real-time loop) ------------------------------------------------ */

typedef struct {
    FILE *f;
    int line;
} reader;

/* The next line that is not blank nor a comment, into buf; 0 at the end of the file. */
static int next_line(reader *rd, char *buf, size_t n) {
    while (fgets(buf, (int)n, rd->f) != NULL) {
        const char *s = buf;
        rd->line++;
        while (*s == ' ' || *s == '\t') s++;
        if (*s != '#' && *s != '\n' && *s != '\r' && *s != '\0') return 1;
    }
    return 0;
}

/* n doubles after the key in buf; 1 if exactly n were read. */
static int numbers(const char *buf, const char *key, double *out, int n) {
    const size_t len = strlen(key);
    const char *s = buf;
    char *end;
    int i;
    if (strncmp(buf, key, len) != 0 || (buf[len] != ' ' && buf[len] != '\t')) return 0;
    s = buf + len;
    for (i = 0; i < n; i++) {
        out[i] = strtod(s, &end);
        if (end == s) return 0;
        s = end;
    }
    while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') s++;
    return *s == '\0';
}

int crossing_load(const char *path, crossing_params *p, double *table, size_t capacity, size_t *rows,
                  int *error_line) {
    static const char *kinds[] = {"feedforward", "joint_pd", "computed_torque", "lqr", "lqr_kalman"};
    char buf[4096], word[64]; /* a line: a CROSSING_KALMAN_ROW row of shortest round-trip doubles is under 3500 */
    double v[CROSSING_N_CONSTANTS];
    reader rd;
    size_t n = 0, i, width;
    int status = CROSSING_LOAD_BAD_FORMAT, version;
    *error_line = 0;
    *rows = 0;
    rd.f = fopen(path, "r");
    rd.line = 0;
    if (rd.f == NULL) return CROSSING_LOAD_NO_FILE;
    memset(p, 0, sizeof *p);
#define NEED(cond)                   \
    do {                             \
        if (!(cond)) goto fail;      \
    } while (0)
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "crossing-plan", v, 1) &&
         (v[0] == 2 || v[0] == CROSSING_FORMAT_VERSION));
    version = (int)v[0];
    NEED(next_line(&rd, buf, sizeof buf) && sscanf(buf, "kind %63s", word) == 1);
    p->kind = -1;
    for (i = 0; i < 5; i++)
        if (strcmp(word, kinds[i]) == 0) p->kind = (int)i;
    NEED(p->kind >= 0 && (p->kind < CROSSING_LQR || version >= 3));
    width = CROSSING_ROW_WIDTH(p->kind);
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "period", &p->period, 1));
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "lead", &p->lead, 1));
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "has_phi", v, 1));
    p->has_phi = (int)v[0];
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "has_point", v, 1));
    p->has_point = (int)v[0];
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "mu", &p->mu, 1));
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "fivebar_crossing", v, 1));
    p->fivebar_crossing = (int)v[0];
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "constants", p->constants, CROSSING_N_CONSTANTS));
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "gains", v, 10));
    p->kp = v[0];
    p->kd = v[1];
    p->wn = v[2];
    p->zeta = v[3];
    p->sine_full = v[4];
    p->sine_zero = v[5];
    p->observe_full = v[6];
    p->observe_zero = v[7];
    p->velocity_cutoff_hz = v[8];
    p->fivebar_sine_full = v[9];
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "max_lost", v, 1));
    p->max_lost = (int)v[0];
    NEED(next_line(&rd, buf, sizeof buf) && numbers(buf, "rows", v, 1) && v[0] >= 1);
    n = (size_t)v[0];
    if (n > capacity * CROSSING_ROW / width) {
        status = CROSSING_LOAD_TOO_MANY_ROWS;
        goto fail;
    }
    for (i = 0; i < n; i++) {
        double *row = table + i * width;
        const char *s;
        char *end;
        int j;
        NEED(next_line(&rd, buf, sizeof buf));
        s = buf;
        for (j = 0; j < (int)width; j++) {
            row[j] = strtod(s, &end);
            NEED(end != s);
            s = end;
        }
        while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') s++;
        NEED(*s == '\0');
    }
    NEED(!next_line(&rd, buf, sizeof buf)); /* nothing after the rows */
#undef NEED
    fclose(rd.f);
    *rows = n;
    return CROSSING_INIT_OK;
fail:
    *error_line = rd.line;
    fclose(rd.f);
    return status;
}
