/* The crossing controller of decoupled-rrr as a C99 library for a real-time loop.
 *
 * The computed-torque controller of docs/control.md (src/decoupled_rrr/simulation/control.py): the
 * task-space law a = xdd_r + 2 zeta wn e' + wn^2 e on the pose predicted at the aim instant, its phi
 * component blended near leg 3's singularity into the acceleration that meets the crossing condition
 * t_s^T w_p = 0 (Eq. 5 of Briot et al., RoManSy 2012), C's acceleration blended the same way near the
 * five-bar's singularity, and tau = IDM(x_pred, xd_est, a) (Eqs. 3-4, the kernel generated from
 * src/decoupled_rrr/kernels/source.py into model.c). Also its two simpler kinds (feedforward and
 * joint PD), the encoder differencing and its first-order filter. And the time-varying LQR along the
 * plan (src/decoupled_rrr/simulation/lqr.py, issue 25): tau = tau_r - K_k z with z = [x_pred - x_r,
 * xd_est - xd_r] at the aim instant, K_k (3 x 6) the Riccati gain the exporter tabulated per row; z
 * from the pose estimate above and the pose filter with the platform sensor, else from the actuated
 * joints' errors through the damped inverse of dq/dx tabulated per row (lqr.damped_inverse): one
 * lookup and two small matrix-vector products, no model evaluation (encoders only); or, encoders only,
 * from a Kalman filter along the plan whose matrices the table also carries (CROSSING_LQR_KALMAN).
 *
 * Timing. The caller steps the controller once per period T at the instants t_k = t_0 + k T. The
 * torque returned at t_k is meant to act over [t_k + d T, t_k + (d + 1) T): d periods of delay (the
 * computation and the bus), then a zero-order hold. The controller aims at the middle of that
 * interval, t_a = t_k + lead with lead = (d + 1/2) T, so the plan table holds the reference at
 * t_a,k; decoupled-rrr export-controller (simulation.c_controller.export_plan) writes it so. Past the
 * table's last row the controller holds that row (the plan's final pose at rest).
 *
 * Units: SI, angles in rad. Measurements are the three actuated joint angles q11, q12, q13 (rad,
 * continuous: multi-turn, not wrapped to (-pi, pi]; crossing_angle_from_counts converts encoder
 * counts), when the conditions have the platform sensor, the platform angle phi (rad), and, when they
 * have the sensor on C (Sensor.POINT), C's position (x, y) (m). Torques are the motors' joint torques
 * (N m), before any gear or current conversion.
 *
 * C's estimate (computed torque; Controller.pose). With the sensor on C, the measured C. Else, for a plan
 * whose C crosses the five-bar's singularity (fivebar_crossing): with phi measured, C fitted to three
 * circles, (A1, L2_1), (A2, L2_2) and (A3 - R e(phi_m), L2_3), by four Gauss-Newton steps from the pose
 * filter's prediction p + v T (estimation.three_circle_point); encoders only, the five-bar's
 * direct-geometry branch nearest the reference C. Otherwise the branch of the plan's start mode mu.
 *
 * Memory and time. crossing_step allocates nothing, calls no system function and takes a bounded
 * time (at most five evaluations of the model and four Gauss-Newton steps, no loop over the table):
 * everything it touches is the caller-owned crossing_controller and the caller-owned table (read only,
 * never copied). Only crossing_load reads a file (stdio), to be called before the loop starts.
 *
 * A lost sample (valid = 0, or a measurement that is not finite): the step replaces the measurements
 * by the filters' prediction one period on (q + qd_est T, phi + phid_est T, C + Cd_est T), which leaves
 * the velocity estimates unchanged, computes the law from it and returns CROSSING_PREDICTED. After more
 * than max_lost lost samples in a row it returns CROSSING_ERR_LOST and the plan's own torque at that
 * instant (feedforward, finite along a plan that meets the crossing condition): the caller should then
 * stop the motion its own safe way. The next valid sample resumes the law (the backward difference
 * then spans the gap from the predicted position, which is what the filter holds).
 */
#ifndef CROSSING_CONTROLLER_H
#define CROSSING_CONTROLLER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CROSSING_N_CONSTANTS 26 /* the design's constants, kernels.source.constants_from's order */
#define CROSSING_ROW 19         /* doubles per table row: t_a, x[3], xd[3], xdd[3], q[3], qd[3], tau[3] */
#define CROSSING_LQR_ROW 46     /* doubles per row of an LQR table: CROSSING_ROW's, then K[3][6], then P[3][3] */
#define CROSSING_KALMAN_ROW 139 /* an LQR table with its Kalman filter: CROSSING_LQR_ROW's, then the filter's */
#define CROSSING_MAX_DELAY 8    /* CROSSING_LQR_KALMAN: the most periods of delay (lead = (d + 1/2) T) */
#define CROSSING_FORMAT_VERSION 3 /* 2: has_point; 3: kinds lqr, lqr_kalman (rows CROSSING_LQR_ROW, _KALMAN_ROW) */

/* The laws of ControllerKind (docs/control.md). */
typedef enum {
    CROSSING_FEEDFORWARD = 0,    /* tau = tau_r */
    CROSSING_JOINT_PD = 1,       /* tau = tau_r + kp (q_r - q_pred) + kd (qd_r - qd_est) */
    CROSSING_COMPUTED_TORQUE = 2, /* the crossing condition enforced on the commanded motion */
    CROSSING_LQR = 3,             /* tau = tau_r - K z, the plan's time-varying LQR (table: CROSSING_LQR_ROW) */
    CROSSING_LQR_KALMAN = 4       /* the same LQR on a Kalman filter's z, encoders only (CROSSING_KALMAN_ROW) */
} crossing_kind;

/* An LQR table row: the CROSSING_ROW fields, then at CROSSING_LQR_GAIN the gain K (3 x 6, row-major;
 * N m per (m, m, rad, m/s, m/s, rad/s) of z), then at CROSSING_LQR_INVERSE the damped inverse P of
 * dq/dx at the row's pose (3 x 3, row-major; (m, m, rad) per rad), read only without the platform
 * sensor: z = [P (q_m + qd_est lead - q_r), P (qd_est - qd_r)]. */
#define CROSSING_LQR_GAIN 19
#define CROSSING_LQR_INVERSE 37

/* A CROSSING_LQR_KALMAN row (lqr.KalmanGains at the row's measurement instant t_k): the CROSSING_LQR_ROW
 * fields, then the filter's gain L_k (6 x 3), the sampled system Phi_k (6 x 6) and Gam_k (6 x 3) from t_k
 * to t_(k+1), the measurement matrix H_k (3 x 6) and the reference joints q_k (3), all row-major. The
 * step: z <- Phi_(k-1) z + Gam_(k-1) u_(k-1-d) (not at k = 0), z <- z + L_k (q_m - q_k - H_k z), then z
 * carried over the d corrections not yet applied and half a period, u_k = -K_k z, tau = tau_r + u_k
 * (u_j = 0 for j < 0). Requires has_phi = 0 and d = lead / T - 1/2 <= CROSSING_MAX_DELAY. After
 * CROSSING_ERR_LOST the filter is not carried on: re-initialise before resuming. */
#define CROSSING_KALMAN_GAIN 46
#define CROSSING_KALMAN_PHI 64
#define CROSSING_KALMAN_GAM 100
#define CROSSING_KALMAN_H 118
#define CROSSING_KALMAN_Q 136

/* Doubles per table row of a crossing_kind: CROSSING_ROW, CROSSING_LQR_ROW or CROSSING_KALMAN_ROW. */
#define CROSSING_ROW_WIDTH(kind) \
    ((size_t)((kind) == CROSSING_LQR_KALMAN ? CROSSING_KALMAN_ROW : (kind) == CROSSING_LQR ? CROSSING_LQR_ROW : CROSSING_ROW))

/* What crossing_step returns. */
typedef enum {
    CROSSING_OK = 0,
    CROSSING_PREDICTED = 1,       /* a lost sample bridged by the filters' prediction */
    CROSSING_ERR_REACH = -1,      /* the predicted pose is out of reach of leg issue_leg: tau is NaN */
    CROSSING_ERR_NOT_FINITE = -2, /* the law's torque is not finite: do not apply it */
    CROSSING_ERR_LOST = -3        /* more than max_lost lost samples in a row: tau is the plan's */
} crossing_status;

/* What crossing_init refuses (negative), and what crossing_load refuses. */
typedef enum {
    CROSSING_INIT_OK = 0,
    CROSSING_INIT_BAD_KIND = -10,
    CROSSING_INIT_BAD_TIMING = -11, /* period <= 0, lead < 0 or not finite */
    CROSSING_INIT_BAD_GAINS = -12,  /* a gain not finite, a negative gain, sine_full <= sine_zero, ... */
    CROSSING_INIT_BAD_TABLE = -13,  /* no row, or a value not finite */
    CROSSING_LOAD_NO_FILE = -20,
    CROSSING_LOAD_BAD_FORMAT = -21, /* see crossing_load: the line is in *error_line */
    CROSSING_LOAD_TOO_MANY_ROWS = -22
} crossing_init_status;

/* Everything the controller needs besides the table: a design's constants, the timing, the sensors,
 * the gains (ControllerSpec's fields, SI). */
typedef struct {
    double constants[CROSSING_N_CONSTANTS]; /* Ox[3] Oy[3] L1[3] L2[3] gamma[3] R J[3] K[3] m_rp I_rp I_r3 I_r4 */
    int kind;                               /* a crossing_kind */
    double period;                          /* T, s */
    double lead;                            /* (d + 1/2) T, s: how far ahead the state is predicted */
    int has_phi;                            /* 1: phi is measured (the platform sensor); 0: encoders only */
    int has_point;                          /* 1: C is measured (the sensor on C, Sensor.POINT); 0: not */
    double mu;                              /* the plan's five-bar assembly mode at its start: +1, -1 (0: on it) */
    int fivebar_crossing;                   /* 1: the plan's C crosses the five-bar's singularity */
    double kp, kd;                          /* joint PD, N m/rad and N m s/rad */
    double wn, zeta;                        /* task-space error dynamics, rad/s and 1 */
    double sine_full, sine_zero;            /* leg 3's crossing-condition blend (|sin|) */
    double observe_full, observe_zero;      /* encoders only: where phi stops being observable */
    double velocity_cutoff_hz;              /* the velocity filter's cut-off, Hz */
    double fivebar_sine_full;               /* control.FIVEBAR_SINE_FULL */
    int max_lost;                           /* lost samples in a row bridged before CROSSING_ERR_LOST */
} crossing_params;

/* The controller's state: caller-owned, fixed size, no pointer but the table's. */
typedef struct {
    crossing_params p;
    const double *table; /* rows x CROSSING_ROW, row-major, owned by the caller */
    size_t rows;
    double a; /* the filter's pole exp(-2 pi f_c T) */
    double q_p[3], q_v[3]; /* encoder filter: last angles (rad), rates (rad/s) */
    double x_p[3], x_v[3]; /* pose filter (computed torque): last pose estimate, its twist */
    uint64_t k;            /* the next control instant's index */
    int lost;              /* lost samples in a row so far */
    /* diagnostics of the last step */
    int issue_leg;      /* CROSSING_ERR_REACH: the leg (1-3) that does not reach, else 0 */
    double pose[3];     /* computed torque: the predicted pose x_pred (m, m, rad) */
    double sine;        /* computed torque: leg 3's transmission sine at the estimated pose */
    double z[6];        /* LQR: the state error z = [x_pred - x_r, xd_est - xd_r] (SI) */
    size_t row;         /* doubles per table row: CROSSING_ROW, CROSSING_LQR_ROW, CROSSING_KALMAN_ROW */
    int delay;          /* CROSSING_LQR_KALMAN: d, periods */
    double z_hat[6];    /* CROSSING_LQR_KALMAN: the filter's state at the last measurement */
    double u[CROSSING_MAX_DELAY + 1][3]; /* CROSSING_LQR_KALMAN: the last corrections u_j at j mod (MAX + 1) */
} crossing_controller;

/* Initialise (or reset) the controller at instant 0 from params and the plan table (rows x
 * CROSSING_ROW doubles, rows x CROSSING_LQR_ROW for CROSSING_LQR, rows x CROSSING_KALMAN_ROW for
 * CROSSING_LQR_KALMAN, read but not copied: it must outlive the controller). The filters start at the
 * table's first row, at rest. Returns CROSSING_INIT_OK or a negative crossing_init_status. */
int crossing_init(crossing_controller *c, const crossing_params *params, const double *table, size_t rows);

/* One control instant t_k (k = the number of steps since crossing_init): measurements q_m[3] (rad),
 * phi_m (rad; ignored when params.has_phi is 0) and C_m[2] = (x_C, y_C) (m; ignored, and may be NULL,
 * when params.has_point is 0), valid = 0 for a lost sample. Writes tau[3] (N m) and returns a
 * crossing_status. No allocation, no system call. */
int crossing_step(crossing_controller *c, const double q_m[3], double phi_m, const double C_m[2], int valid,
                  double tau[3]);

/* An encoder's angle from its count: zero + count * 2 pi / 2^bits (rad); the simulator's quantiser
 * Q(v) = round(v / r) r reads the same angle for the count round(v / r). */
double crossing_angle_from_counts(int64_t count, int bits, double zero);

/* The generated model kernel (model.c, kernels.source.model) at one sample: in = x, y, phi, xd, yd, phid,
 * xdd, ydd, phidd (SI); out = the CROSSING_N_OUTPUTS fields of kernels.source.Output, in its order. For
 * tests and tools; the step calls it directly. */
#define CROSSING_N_OUTPUTS 42
void crossing_model(const double constants[CROSSING_N_CONSTANTS], const double in[9], double out[CROSSING_N_OUTPUTS]);

/* sizeof(crossing_params) (which = 0), sizeof(crossing_controller) (which = 1) and
 * CROSSING_FORMAT_VERSION (which = 2): a binding checks its own copy of the structures and the step's
 * signature (the version) against them. */
size_t crossing_sizeof(int which);

/* Read a plan file (the text format of decoupled-rrr export-controller, docs/control.md; versions 2 and
 * 3, kind lqr only in 3) into params and the caller's table buffer of capacity * CROSSING_ROW doubles
 * (capacity rows of CROSSING_ROW; an LQR file's rows are CROSSING_LQR_ROW or CROSSING_KALMAN_ROW wide,
 * so fewer fit). On success *rows is the number of rows; on a format
 * error *error_line is the file's line number at fault (0 if unknown). Not for the real-time loop
 * (stdio). */
int crossing_load(const char *path, crossing_params *params, double *table, size_t capacity, size_t *rows,
                  int *error_line);

#ifdef __cplusplus
}
#endif
#endif
