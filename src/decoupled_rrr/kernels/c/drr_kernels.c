/* Drivers of the generated kernels (drr_kernels.h): the loops of source.model_batch, torque_row
 * and torques_batch, which the trace does not cover (they index arrays and branch).
 *
 * This file includes drr_generated.c (one translation unit: the compiler inlines the kernels into
 * the loops): compile drr_kernels.c alone, not drr_generated.c beside it. */
#include "drr_kernels.h"

#include <math.h>

#include "drr_generated.c"

void drr_model_sample(const double *k, const double *s, double *out) {
    const double *arg[2] = {k, s};
    double *res[1] = {out};
    drr_model(arg, res, 0, 0, 0);
}

int drr_torques_sample(const double *k, const double *s, double *tau) {
    double r[DRR_N_TORQUES_ONLY];
    const double *arg[2] = {k, s};
    double *res[1] = {r};
    drr_torques_only(arg, res, 0, 0, 0);
    tau[0] = r[0];
    tau[1] = r[1];
    tau[2] = r[2];
    return r[3] != 0.0;
}

static void sample_of(const double *X, const double *Xd, const double *Xdd, long i, double *s) {
    for (int j = 0; j < 3; ++j) {
        s[j] = X[3 * i + j];
        s[3 + j] = Xd[3 * i + j];
        s[6 + j] = Xdd[3 * i + j];
    }
}

/* every |input| of the sample at most limit (false for inf and NaN) */
static int within(const double *s, double limit) {
    int ok = 1;
    for (int j = 0; j < DRR_N_SAMPLE; ++j) ok &= fabs(s[j]) <= limit;
    return ok;
}

void drr_model_batch(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                     long n) {
    double s[DRR_N_SAMPLE], r[DRR_N_OUT];
    for (long i = 0; i < n; ++i) {
        sample_of(X, Xd, Xdd, i, s);
        drr_model_sample(k, s, r);
        for (int m = 0; m < DRR_N_OUT; ++m) out[m * n + i] = r[m];
        if (!within(s, DRR_BIG)) out[DRR_OUT_REGULAR * n + i] = 0.0;
    }
}

long drr_torques_batch(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                       long n) {
    double s[DRR_N_SAMPLE];
    long flagged = 0;
    for (long i = 0; i < n; ++i) {
        sample_of(X, Xd, Xdd, i, s);
        int regular = drr_torques_sample(k, s, out + 3 * i);
        if (!(regular && within(s, DRR_INPUT_LIMIT))) {
            out[3 * i] = out[3 * i + 1] = out[3 * i + 2] = NAN;
            ++flagged;
        }
    }
    return flagged;
}
