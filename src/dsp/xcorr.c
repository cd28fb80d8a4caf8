/* Correlation coefficient and normalised cross-correlation (SPEC §5.5). */
#include <fftw3.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "dsp_internal.h"
#include "mrsusp/alloc.h"

/* Mean and sum of squared deviations (two-pass). Zero variance: the
 * deviations are at rounding level of the values themselves. */
static mrs_status moments(const double *x, size_t n, const char *name, const char *who,
                          double *mean, double *sxx, mrs_error *err)
{
    double m = 0.0, amax = 0.0;
    for (size_t i = 0; i < n; i++) {
        m += x[i];
        if (fabs(x[i]) > amax)
            amax = fabs(x[i]);
    }
    m /= (double)n;
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += (x[i] - m) * (x[i] - m);
    double tiny = 16.0 * DBL_EPSILON * amax;
    if (!(s > (double)n * tiny * tiny) || s == 0.0)
        return mrs_error_set(err, MRS_ESINGULAR,
                             "%s: input %s has zero variance (constant signal of %zu samples)",
                             who, name, n);
    *mean = m;
    *sxx = s;
    return MRS_OK;
}

mrs_status mrs_pearson(const double *x, const double *y, size_t n, double *r, mrs_error *err)
{
    if (!x || !y || !r)
        return mrs_error_set(err, MRS_EINVAL, "correlation coefficient: NULL %s",
                             !x ? "input x" : !y ? "input y" : "output r");
    if (n < 2)
        return mrs_error_set(err, MRS_EINVAL,
                             "correlation coefficient: needs n >= 2 samples, got %zu", n);
    mrs_status st = mrs_dsp_check_finite(x, n, "correlation coefficient: input x", err);
    if (!st)
        st = mrs_dsp_check_finite(y, n, "correlation coefficient: input y", err);
    double mx = 0.0, my = 0.0, sxx = 0.0, syy = 0.0;
    if (!st)
        st = moments(x, n, "x", "correlation coefficient", &mx, &sxx, err);
    if (!st)
        st = moments(y, n, "y", "correlation coefficient", &my, &syy, err);
    if (st)
        return st;
    double sxy = 0.0;
    for (size_t i = 0; i < n; i++)
        sxy += (x[i] - mx) * (y[i] - my);
    double v = sxy / sqrt(sxx * syy);
    *r = v > 1.0 ? 1.0 : v < -1.0 ? -1.0 : v;
    return MRS_OK;
}

struct mrs_xcorr {
    size_t n, maxlag, nfft;
    double *a, *b; /* nfft real samples each; a also receives the result */
    fftw_complex *A, *B;
    fftw_plan fa, fb, inv;
};

mrs_xcorr *mrs_xcorr_create(size_t n, size_t maxlag, mrs_error *err)
{
    mrs_library_init(); /* thread-safe FFTW planner */
    if (n < 2 || n > (size_t)INT32_MAX / 2) {
        mrs_error_set(err, MRS_ERANGE, "cross-correlation: length %zu outside 2..%d", n,
                      (int)(INT32_MAX / 2));
        return NULL;
    }
    if (maxlag >= n) {
        mrs_error_set(err, MRS_ERANGE, "cross-correlation: maxlag %zu outside 0..n-1 = 0..%zu",
                      maxlag, n - 1);
        return NULL;
    }
    mrs_xcorr *xc = mrs_calloc(1, sizeof *xc);
    if (!xc)
        goto nomem;
    xc->n = n;
    xc->maxlag = maxlag;
    /* n + maxlag points: circular wrap-around cannot reach lags |m| <= maxlag */
    xc->nfft = mrs_dsp_fft_size(n + maxlag);
    if (xc->nfft > (size_t)INT32_MAX) {
        mrs_xcorr_destroy(xc);
        mrs_error_set(err, MRS_ERANGE, "cross-correlation: FFT of %zu points too large", n + maxlag);
        return NULL;
    }
    size_t nb = xc->nfft / 2 + 1;
    xc->a = mrs_calloc(xc->nfft, sizeof *xc->a);
    xc->b = mrs_calloc(xc->nfft, sizeof *xc->b);
    xc->A = mrs_malloc(nb * sizeof *xc->A);
    xc->B = mrs_malloc(nb * sizeof *xc->B);
    if (!xc->a || !xc->b || !xc->A || !xc->B)
        goto nomem;
    int nf = (int)xc->nfft;
    xc->fa = mrs_dsp_plan_r2c(nf, xc->a, xc->A); /* kept plans (fftplan.c) */
    xc->fb = mrs_dsp_plan_r2c(nf, xc->b, xc->B);
    xc->inv = mrs_dsp_plan_c2r(nf, xc->A, xc->a);
    if (!xc->fa || !xc->fb || !xc->inv)
        goto nomem;
    return xc;
nomem:
    mrs_xcorr_destroy(xc);
    mrs_error_set(err, MRS_ENOMEM, "cross-correlation: out of memory for %zu samples", n);
    return NULL;
}

void mrs_xcorr_destroy(mrs_xcorr *xc)
{
    if (!xc)
        return;
    mrs_dsp_plan_release(xc->fa);
    mrs_dsp_plan_release(xc->fb);
    mrs_dsp_plan_release(xc->inv);
    mrs_free(xc->a);
    mrs_free(xc->b);
    mrs_free(xc->A);
    mrs_free(xc->B);
    mrs_free(xc);
}

void mrs_xcorr_reset(mrs_xcorr *xc)
{
    (void)xc;
}

mrs_status mrs_xcorr_execute(mrs_xcorr *xc, const double *x, const double *y, double *rho,
                             double *maxabs, long *lag, mrs_error *err)
{
    if (!xc || !x || !y)
        return mrs_error_set(err, MRS_EINVAL, "cross-correlation: NULL %s",
                             !xc ? "object" : !x ? "input x" : "input y");
    const size_t n = xc->n, nfft = xc->nfft, nb = nfft / 2 + 1;
    mrs_status st = mrs_dsp_check_finite(x, n, "cross-correlation: input x", err);
    if (!st)
        st = mrs_dsp_check_finite(y, n, "cross-correlation: input y", err);
    double mx = 0.0, my = 0.0, sxx = 0.0, syy = 0.0;
    if (!st)
        st = moments(x, n, "x", "cross-correlation", &mx, &sxx, err);
    if (!st)
        st = moments(y, n, "y", "cross-correlation", &my, &syy, err);
    if (st)
        return st;
    for (size_t i = 0; i < n; i++) {
        xc->a[i] = x[i] - mx;
        xc->b[i] = y[i] - my;
    }
    memset(xc->a + n, 0, (nfft - n) * sizeof *xc->a);
    memset(xc->b + n, 0, (nfft - n) * sizeof *xc->b);
    fftw_execute_dft_r2c(xc->fa, xc->a, xc->A);
    fftw_execute_dft_r2c(xc->fb, xc->b, xc->B);
    /* R(m) = sum_i x(i+m) y(i)  <->  X(k) conj(Y(k)) */
    for (size_t k = 0; k < nb; k++) {
        double ar = xc->A[k][0], ai = xc->A[k][1], br = xc->B[k][0], bi = xc->B[k][1];
        xc->A[k][0] = ar * br + ai * bi;
        xc->A[k][1] = ai * br - ar * bi;
    }
    fftw_execute_dft_c2r(xc->inv, xc->A, xc->a);
    const double scale = 1.0 / ((double)nfft * sqrt(sxx * syy));
    const long L = (long)xc->maxlag;
    double best = -1.0;
    long best_lag = 0;
    for (long m = -L; m <= L; m++) {
        size_t idx = m >= 0 ? (size_t)m : nfft - (size_t)(-m);
        double v = xc->a[idx] * scale;
        if (rho)
            rho[m + L] = v;
        if (fabs(v) > best) {
            best = fabs(v);
            best_lag = m;
        }
    }
    if (maxabs)
        *maxabs = best;
    if (lag)
        *lag = best_lag;
    return MRS_OK;
}
