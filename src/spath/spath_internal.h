/* Private helpers shared by the spath sources (SPEC §10). */
#ifndef MRS_SPATH_INTERNAL_H
#define MRS_SPATH_INTERNAL_H

#include <complex.h>
#include <stddef.h>

#include "mrsusp/spath.h"

/* The fit bins: the caller's bins in the band with use set. */
typedef struct spath_bins {
    size_t K;
    double *f;              /* [Hz] */
    double *theta;          /* ωT = 2π f / fs [rad] */
    double complex *z;      /* exp(jωT) */
    double complex *H;      /* the FRF */
    double *w;              /* weights of the relative error: w_user / |H|², max 1 */
    unsigned char *crit;    /* 1: criterion bin */
    size_t *idx;            /* index in the caller's arrays */
} spath_bins;

/* What one IIR fit reports besides the model. */
typedef struct spath_iir_info {
    unsigned iterations;
    int converged;
    double rcond;           /* of the last least-squares matrix solved */
    double cost;            /* Σ w |Ĥ − H|² of the kept iterate (after stabilisation) */
} spath_iir_info;

/* Fit settings taken from the options. */
typedef struct spath_iir_settings {
    unsigned max_iterations;
    double tolerance;
    double r_max;
    const char *name;
} spath_iir_settings;

/* Workspace of the IIR fits for orders up to nmax on K bins. */
typedef struct spath_iir_ws spath_iir_ws;

spath_iir_ws *spath_iir_ws_create(size_t K, size_t nmax, mrs_error *err);
void spath_iir_ws_destroy(spath_iir_ws *ws);

/* Fit B/A of orders (na, nb) with delay d to the bins (SK iterations,
 * stabilisation); fills the model's coefficient and factored fields (not the
 * summary). Errors name @p s->name and the order. */
mrs_status spath_iir_fit(const spath_bins *bins, size_t na, size_t nb, unsigned d, double fs,
                         const spath_iir_settings *s, spath_iir_ws *ws, mrs_spath_model *m,
                         spath_iir_info *info, mrs_error *err);

/* Condition number of the weighted least-squares problem of model @p m in the
 * monomial basis (Levy's form, weights of SK at m's denominator), columns
 * scaled to unit norm, in the workspace's buffers; NaN if not applicable. */
double spath_cond_monomial(const spath_bins *bins, const mrs_spath_model *m, spath_iir_ws *ws);

/* Set the model from its roots: poles (na of them), finite zeros (nz ≤ nb),
 * gain (the first non-zero b), orders; builds the sections and b, a.
 * Complex roots must come in adjacent conjugate pairs (upper first). */
mrs_status spath_model_set_zpk(mrs_spath_model *m, const double complex *poles, size_t na,
                               const double complex *zeros, size_t nz, double gain, size_t nb,
                               mrs_error *err);

/* Zero @p m, then NaN summary fields, a[0] = 1. */
void spath_model_clear(mrs_spath_model *m);

/* Reorder @p r[0..n) into adjacent conjugate pairs (upper member first, exact
 * conjugates) followed by the real roots; -1 if the complex roots do not pair. */
int spath_pair_roots(double complex *r, size_t n);

/* Phase error [deg] of @p model against @p ref, wrapped to (−180, 180]. */
double spath_phase_error_deg(double complex model, double complex ref);

#endif
