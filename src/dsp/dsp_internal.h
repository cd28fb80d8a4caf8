/* Private helpers shared by the dsp sources. */
#ifndef MRS_DSP_INTERNAL_H
#define MRS_DSP_INTERNAL_H

#include <stddef.h>

#include <fftw3.h>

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

/* A channel to filter: x[j] + k (z[j] + z0) when z is not NULL (the
 * spring-compensated force of SPEC §5.3, computed as the filter reads it:
 * no buffer for it), else x[j]. */
typedef struct mrs_dsp_chan {
    const double *x, *z;
    double k, z0;
} mrs_dsp_chan;

/* Zero-phase filtering of nch channels of n samples each (n > padlen, the
 * samples finite: not checked), keeping every q-th sample from first on:
 * y[c][j] = sosfiltfilt(x[c])[first + j q] for j < count (first + (count-1) q
 * < n). Equal to the bit to mrs_butter_filtfilt_inplace channel by channel;
 * several channels run in the lanes of one vector recursion (SPEC §5.1).
 * work: mrs_butter_filtfilt_multi_work(bw, n) doubles. */
size_t mrs_butter_filtfilt_multi_work(const mrs_butter *bw, size_t n);
void mrs_butter_filtfilt_multi(const mrs_butter *bw, size_t nch, const mrs_dsp_chan *x,
                               size_t n, size_t q, size_t first, size_t count,
                               double *const *y, double *work);

/* The recursions compiled for AVX2 + FMA (butter_fma.c; the same bits as
 * butter.c's own): used when mrs_dsp_have_fma() says the processor has
 * both. sos, zi: the filter's sections and steady state (butter.c). */
int mrs_dsp_have_fma(void);
/* The filter's steady state for a unit step (2 per section, scipy's
 * sosfilt_zi), for the tests of the two compilations. */
const double *mrs_butter_zi(const mrs_butter *bw);
void mrs_dsp_fma_sosfilt(const double *sos, size_t nsec, double *zi, const double *x, double *y,
                         size_t n);
void mrs_dsp_fma_sosfilt4_inplace(const double *c, const double *zi0, double *v, size_t m,
                                  int dir);
void mrs_dsp_fma_filtfilt4(const double *sos, const double *zi, size_t padlen, size_t nl,
                           const mrs_dsp_chan *x, size_t n, size_t q, size_t first, size_t count,
                           double *const *y, double *work);

/* mrs_decimator_execute of nch channels at once, keeping count output
 * samples from j0 on: y[c][j] = (decimated x[c])[j0 + j], j0 + count <=
 * mrs_decimator_output_length(d, n). The inputs must be finite (not checked:
 * the caller has). Zero-phase: mrs_butter_filtfilt_multi, the same bits as
 * mrs_decimator_execute channel by channel. */
mrs_status mrs_decimator_execute_multi(mrs_decimator *d, size_t nch, const mrs_dsp_chan *x,
                                       size_t n, size_t j0, size_t count, double *const *y,
                                       mrs_error *err);

/* FFTW_ESTIMATE plans of n points for these arrays' layout (in-place or
 * not, alignment), kept for the whole process and shared (fftplan.c):
 * execute them with fftw_execute_dft_r2c / _c2r on the arrays they were
 * asked for (or others of the same layout). NULL when FFTW fails. Give each
 * back with mrs_dsp_plan_release (destroys it only if it was not kept). */
fftw_plan mrs_dsp_plan_r2c(int n, double *in, fftw_complex *out);
fftw_plan mrs_dsp_plan_c2r(int n, fftw_complex *in, double *out);
void mrs_dsp_plan_release(fftw_plan p);

/* Causal filtering from zero state with private state (bw untouched). */
void mrs_butter_filter_fresh(const mrs_butter *bw, const double *x, double *y, size_t n);

#endif
