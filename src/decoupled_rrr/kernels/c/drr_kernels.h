/* The kernels of kernels/source.py as C: one sample and batches (hand-written drivers around the
 * functions CasADi generates from the source, drr_generated.c; regenerate with
 * python -m decoupled_rrr.kernels.codegen).
 *
 * C99, libm only, no allocation, no system call, thread-safe (no state). A sample is
 * s = (x, y, phi, xd, yd, phid, xdd, ydd, phidd) in m, rad and their time derivatives; k is the
 * design's constants (DRR_N_CONSTANTS doubles, kernels.source.constants_from order; Python:
 * decoupled_rrr.dynamics.kernel.flat_constants). Compile with IEEE semantics (no -ffast-math:
 * the kernels test for inf and NaN) and -ffp-contract=off to get numpy's numbers to the last bit
 * but for libm's sin, cos and atan2.
 */
#ifndef DRR_KERNELS_H
#define DRR_KERNELS_H

#include "drr_source.h"

#ifdef __cplusplus
extern "C" {
#endif

/* source.model at one sample: out[DRR_N_OUT], the fields of Output (DRR_OUT_TAU1 ...). */
void drr_model_sample(const double *k, const double *s, double *out);

/* source.torques_only at one sample: tau[3] (N m); returns 1 where the sample is regular, else 0
 * (a leg that does not reach, a singularity within NEAR_SINGULAR_SINE, a torque not finite: there
 * the caller needs the full model's limit). */
int drr_torques_sample(const double *k, const double *s, double *tau);

/* source.model_batch: model at each row of X, Xd, Xdd (n, 3), row-major, into out (DRR_N_OUT, n);
 * out[DRR_OUT_REGULAR][i] is also 0 where an input of row i is not finite. */
void drr_model_batch(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                     long n);

/* source.torques_batch: torques_only at each row into out (n, 3); a row that is not regular or has
 * an input above DRR_INPUT_LIMIT in size (or not finite) gets NaN torques. Returns their number. */
long drr_torques_batch(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                       long n);

#ifdef __cplusplus
}
#endif
#endif /* DRR_KERNELS_H */
