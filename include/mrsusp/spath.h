/* TEMPORARY interface stub (the spath module is being written on its own
 * branch); replaced by the real header at merge. */
#ifndef MRSUSP_SPATH_H
#define MRSUSP_SPATH_H

#include <complex.h>
#include <stddef.h>

#include "mrsusp/status.h"

#define MRS_SPATH_MAX_ORDER 24
#define MRS_SPATH_MAX_TAPS 1024
typedef enum mrs_spath_kind { MRS_SPATH_IIR = 0, MRS_SPATH_FIR = 1 } mrs_spath_kind;
typedef struct mrs_spath_mode {
    double f_n, zeta;
} mrs_spath_mode;
typedef struct mrs_spath_model {
    mrs_spath_kind kind;
    double fs;
    unsigned delay;
    size_t nb, na;
    double b[MRS_SPATH_MAX_TAPS];
    double a[MRS_SPATH_MAX_ORDER + 1];
} mrs_spath_model;
void mrs_spath_response(const mrs_spath_model *m, const double *f_hz, size_t n, double complex *H);
typedef struct mrs_spath_filter mrs_spath_filter;
mrs_spath_filter *mrs_spath_filter_create(const mrs_spath_model *m, mrs_error *err);
double mrs_spath_filter_step(mrs_spath_filter *f, double x);
void mrs_spath_filter_reset(mrs_spath_filter *f);
void mrs_spath_filter_destroy(mrs_spath_filter *f);
#endif
