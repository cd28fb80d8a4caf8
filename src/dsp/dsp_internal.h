/* Private helpers shared by the dsp sources. */
#ifndef MRS_DSP_INTERNAL_H
#define MRS_DSP_INTERNAL_H

#include <stddef.h>

#include "mrsusp/dsp.h"
#include "mrsusp/core.h"


/* MRS_OK, or MRS_ENUMERIC naming the first non-finite sample of @p what. */
mrs_status mrs_dsp_check_finite(const double *x, size_t n, const char *what, mrs_error *err);

/* sosfiltfilt of x into work[padlen .. padlen + n) of a caller-provided work
 * buffer of n + 2*padlen doubles (the odd extensions around it). */
void mrs_butter_filtfilt_inplace(const mrs_butter *bw, const double *x, size_t n, double *work);

/* sosfiltfilt on a caller-provided work buffer of n + 2*padlen doubles. */
void mrs_butter_filtfilt_ws(const mrs_butter *bw, const double *x, double *y, size_t n,
                            double *work);

/* Causal filtering from zero state with private state (bw untouched). */
void mrs_butter_filter_fresh(const mrs_butter *bw, const double *x, double *y, size_t n);

#endif
