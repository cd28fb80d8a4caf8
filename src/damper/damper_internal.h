/* Private helpers of the damper module (src/damper/damper*.c). */
#ifndef MRSUSP_DAMPER_INTERNAL_H
#define MRSUSP_DAMPER_INTERNAL_H

#include <stddef.h>

#include "mrsusp/damper.h"
#include "mrsusp/core.h"


/* Hysteretic variable p at the samples for velocity v [m/s] and λ given per
 * sample (both linearly interpolated between samples), ε, n, s: eq. 7 with
 * α = λε, β = λ(1−ε), A = λ (eq. 8). n = 2: exact closed-form solution
 * (separable equation, see damper_sim.c). Other n: RK4 with substeps keeping
 * h·|∂ṗ/∂p| <= 0.5 (or the fixed counts msub[k] when msub != NULL). Returns MRS_ENUMERIC (naming sample k) on a non-finite
 * state; *substeps (may be NULL) accumulates the substeps. */
mrs_status damper_p_trajectory(size_t n, double fs, const double *v, const double *lam,
                               double eps, double nexp, double s, double p0, double *p,
                               const unsigned *msub, size_t *substeps, mrs_error *err);

/* A fixed substep schedule (msub[k] for the interval k..k+1, n−1 values) for
 * a stiffness cap K = λ(|ε| + |1−ε|) and |p| <= 1: used by the fits so that
 * the loss is a smooth function of the parameters (an adaptive count would
 * make it jump). RK4 stays stable while the actual K is below ~5 K. */
void damper_substeps(size_t n, double fs, const double *v, double kcap, double nexp, double s,
                     unsigned *msub);

#endif
