/* FFT harmonic removal (SPEC §5.4) and f0 estimation from the spectrum. */
#include <fftw3.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "dsp_internal.h"
#include "mrsusp/alloc.h"

/* ---- harmonic removal --------------------------------------------------- */

struct mrs_harmrem {
    size_t n;
    double fs;
    double *buf;        /* n real samples */
    fftw_complex *spec; /* n/2 + 1 bins */
    fftw_plan fwd, inv;
    mrs_harmonic_band *bands;
    size_t nbands, bands_cap;
    int have_bands;
};

mrs_harmrem *mrs_harmrem_create(size_t n, double fs, mrs_error *err)
{
    mrs_library_init(); /* thread-safe FFTW planner */
    if (n < 2 || n > (size_t)INT32_MAX) {
        mrs_error_set(err, MRS_ERANGE, "harmonic removal: window length %zu outside 2..%d", n,
                      (int)INT32_MAX);
        return NULL;
    }
    if (!isfinite(fs) || fs <= 0.0) {
        mrs_error_set(err, MRS_EINVAL,
                      "harmonic removal: sample rate fs = %g Hz must be finite and > 0", fs);
        return NULL;
    }
    mrs_harmrem *h = mrs_calloc(1, sizeof *h);
    if (!h)
        goto nomem;
    h->n = n;
    h->fs = fs;
    h->buf = mrs_malloc(n * sizeof *h->buf);
    h->spec = mrs_malloc((n / 2 + 1) * sizeof *h->spec);
    if (!h->buf || !h->spec)
        goto nomem;
    h->fwd = mrs_dsp_plan_r2c((int)n, h->buf, h->spec); /* kept plans (fftplan.c) */
    h->inv = mrs_dsp_plan_c2r((int)n, h->spec, h->buf);
    if (!h->fwd || !h->inv)
        goto nomem;
    return h;
nomem:
    mrs_harmrem_destroy(h);
    mrs_error_set(err, MRS_ENOMEM, "harmonic removal: out of memory for a %zu-point FFT", n);
    return NULL;
}

void mrs_harmrem_destroy(mrs_harmrem *h)
{
    if (!h)
        return;
    mrs_dsp_plan_release(h->fwd);
    mrs_dsp_plan_release(h->inv);
    mrs_free(h->buf);
    mrs_free(h->spec);
    mrs_free(h->bands);
    mrs_free(h);
}

void mrs_harmrem_reset(mrs_harmrem *h)
{
    if (h) {
        h->nbands = 0;
        h->have_bands = 0;
    }
}

const mrs_harmonic_band *mrs_harmrem_bands(const mrs_harmrem *h, size_t *count)
{
    if (count)
        *count = (h && h->have_bands) ? h->nbands : 0;
    return (h && h->have_bands) ? h->bands : NULL;
}

mrs_status mrs_harmrem_execute(mrs_harmrem *h, const double *x, double *y, double f0,
                               double halfwidth, int keep_dc, mrs_error *err)
{
    if (!h || !x || !y)
        return mrs_error_set(err, MRS_EINVAL, "harmonic removal: NULL %s",
                             !h ? "object" : !x ? "input x" : "output y");
    const size_t n = h->n, nb = n / 2 + 1;
    const double fs = h->fs, df = fs / (double)n, fnyq = fs / 2.0;
    if (!isfinite(f0) || f0 < df || f0 > fnyq)
        return mrs_error_set(err, MRS_ERANGE,
                             "harmonic removal: f0 = %g Hz outside [fs/n, fs/2] = [%g, %g] Hz",
                             f0, df, fnyq);
    if (!isfinite(halfwidth) || halfwidth < 0.0 || halfwidth >= f0 / 2.0)
        return mrs_error_set(err, MRS_ERANGE,
                             "harmonic removal: band half-width %g Hz outside [0, f0/2) = "
                             "[0, %g) Hz",
                             halfwidth, f0 / 2.0);
    mrs_status st = mrs_dsp_check_finite(x, n, "harmonic removal: input", err);
    if (st)
        return st;

    /* band list: DC + harmonics k = 1 .. K with K f0 - halfwidth <= fs/2 */
    size_t K = (size_t)floor((fnyq + halfwidth) / f0);
    size_t need = K + 1;
    if (need > h->bands_cap) {
        mrs_harmonic_band *b = mrs_realloc(h->bands, need * sizeof *b);
        if (!b)
            return mrs_error_set(err, MRS_ENOMEM,
                                 "harmonic removal: out of memory for %zu bands", need);
        h->bands = b;
        h->bands_cap = need;
    }

    memcpy(h->buf, x, n * sizeof *x);
    fftw_execute_dft_r2c(h->fwd, h->buf, h->spec);

    h->nbands = 0;
    if (!keep_dc) {
        h->spec[0][0] = h->spec[0][1] = 0.0;
        h->bands[h->nbands++] = (mrs_harmonic_band){0, 0.0, 0.0, 0.0, 0, 0, 1};
    }
    for (size_t k = 1; k <= K; k++) {
        double fc = (double)k * f0, lo = fc - halfwidth, hi = fc + halfwidth;
        /* bins i with |i df - k f0| <= halfwidth, i in [0, nb-1]; the
         * ceil/floor guesses are corrected with the exact test */
        double ilo = ceil(lo / df), ihi = floor(hi / df);
        if (ilo < 0.0)
            ilo = 0.0;
        if (ihi > (double)(nb - 1))
            ihi = (double)(nb - 1);
        size_t a = (size_t)ilo, b = ihi >= 0.0 ? (size_t)ihi : 0;
        while (a > 0 && fabs((double)(a - 1) * df - fc) <= halfwidth)
            a--;
        while (a < nb && fabs((double)a * df - fc) > halfwidth)
            a++;
        while (b + 1 < nb && fabs((double)(b + 1) * df - fc) <= halfwidth)
            b++;
        while (b > 0 && fabs((double)b * df - fc) > halfwidth)
            b--;
        mrs_harmonic_band *band = &h->bands[h->nbands++];
        *band = (mrs_harmonic_band){(unsigned)k, fc, lo, hi, 0, 0, 0};
        if (a < nb && a <= b && fabs((double)b * df - fc) <= halfwidth) {
            band->bin_lo = a;
            band->bin_hi = b;
            band->nbins = b - a + 1;
            for (size_t i = a; i <= b; i++)
                h->spec[i][0] = h->spec[i][1] = 0.0;
        }
    }
    h->have_bands = 1;

    fftw_execute_dft_c2r(h->inv, h->spec, h->buf);
    const double scale = 1.0 / (double)n;
    for (size_t i = 0; i < n; i++)
        y[i] = h->buf[i] * scale;
    return MRS_OK;
}

/* ---- f0 estimation ------------------------------------------------------ */

struct mrs_f0est {
    size_t n, nfft;
    double fs;
    double *win; /* periodic Hann window, n values */
    double *buf; /* nfft real samples */
    fftw_complex *spec;
    double *mag2; /* |X|^2, nfft/2 + 1 */
    fftw_plan fwd;
};

mrs_f0est *mrs_f0est_create(size_t n, double fs, unsigned pad, mrs_error *err)
{
    mrs_library_init(); /* thread-safe FFTW planner */
    if (pad == 0)
        pad = 8;
    if (n < 16 || n > (size_t)INT32_MAX / 64) {
        mrs_error_set(err, MRS_ERANGE, "f0 estimation: window length %zu outside 16..%d", n,
                      (int)(INT32_MAX / 64));
        return NULL;
    }
    if (!isfinite(fs) || fs <= 0.0) {
        mrs_error_set(err, MRS_EINVAL,
                      "f0 estimation: sample rate fs = %g Hz must be finite and > 0", fs);
        return NULL;
    }
    if (pad > 64) {
        mrs_error_set(err, MRS_ERANGE, "f0 estimation: zero-padding factor %u outside 1..64", pad);
        return NULL;
    }
    mrs_f0est *e = mrs_calloc(1, sizeof *e);
    if (!e)
        goto nomem;
    e->n = n;
    e->fs = fs;
    e->nfft = mrs_dsp_fft_size(n * pad);
    if (e->nfft > (size_t)INT32_MAX) {
        mrs_f0est_destroy(e);
        mrs_error_set(err, MRS_ERANGE, "f0 estimation: padded FFT of %zu points too large", n * pad);
        return NULL;
    }
    e->win = mrs_malloc(n * sizeof *e->win);
    e->buf = mrs_calloc(e->nfft, sizeof *e->buf);
    e->spec = mrs_malloc((e->nfft / 2 + 1) * sizeof *e->spec);
    e->mag2 = mrs_malloc((e->nfft / 2 + 1) * sizeof *e->mag2);
    if (!e->win || !e->buf || !e->spec || !e->mag2)
        goto nomem;
    e->fwd = mrs_dsp_plan_r2c((int)e->nfft, e->buf, e->spec);
    if (!e->fwd)
        goto nomem;
    for (size_t i = 0; i < n; i++)
        e->win[i] = 0.5 - 0.5 * cos(2.0 * MRS_PI * (double)i / (double)n);
    return e;
nomem:
    mrs_f0est_destroy(e);
    mrs_error_set(err, MRS_ENOMEM, "f0 estimation: out of memory for a %zu-sample window", n);
    return NULL;
}

void mrs_f0est_destroy(mrs_f0est *e)
{
    if (!e)
        return;
    mrs_dsp_plan_release(e->fwd);
    mrs_free(e->win);
    mrs_free(e->buf);
    mrs_free(e->spec);
    mrs_free(e->mag2);
    mrs_free(e);
}

void mrs_f0est_reset(mrs_f0est *e)
{
    (void)e;
}

/* Peak of mag2 over bins [a, b] refined by a parabola through log |X|^2;
 * 0 when the maximum is at an end of the range or the spectrum is zero. */
static int refine_peak(const mrs_f0est *e, size_t a, size_t b, double *freq, double *pow2)
{
    const size_t nb = e->nfft / 2 + 1;
    if (b >= nb)
        b = nb - 1;
    if (a < 1)
        a = 1;
    if (a >= b)
        return 0;
    size_t im = a;
    for (size_t i = a + 1; i <= b; i++)
        if (e->mag2[i] > e->mag2[im])
            im = i;
    if (im + 1 >= nb || e->mag2[im] <= 0.0 || e->mag2[im - 1] <= 0.0 || e->mag2[im + 1] <= 0.0)
        return 0;
    /* a maximum on the range edge counts only if it is a local maximum */
    if (e->mag2[im - 1] > e->mag2[im] || e->mag2[im + 1] > e->mag2[im])
        return 0;
    double l = log(e->mag2[im - 1]), c = log(e->mag2[im]), r = log(e->mag2[im + 1]);
    double den = l - 2.0 * c + r;
    double dlt = den < 0.0 ? 0.5 * (l - r) / den : 0.0;
    *freq = ((double)im + dlt) * e->fs / (double)e->nfft;
    *pow2 = exp(c - 0.25 * (l - r) * dlt);
    return 1;
}

mrs_status mrs_f0est_execute(mrs_f0est *e, const double *x, double fmin, double fmax,
                             unsigned nharm, double *f0, mrs_error *err)
{
    if (!e || !x || !f0)
        return mrs_error_set(err, MRS_EINVAL, "f0 estimation: NULL %s",
                             !e ? "object" : !x ? "input x" : "output f0");
    const double fnyq = e->fs / 2.0;
    if (!isfinite(fmin) || !isfinite(fmax) || fmin < 0.0 || fmax > fnyq || fmin >= fmax)
        return mrs_error_set(err, MRS_ERANGE,
                             "f0 estimation: search range [%g, %g] Hz not within [0, fs/2 = %g] "
                             "with fmin < fmax",
                             fmin, fmax, fnyq);
    if (nharm < 1 || nharm > 64)
        return mrs_error_set(err, MRS_ERANGE, "f0 estimation: nharm = %u outside 1..64", nharm);
    mrs_status st = mrs_dsp_check_finite(x, e->n, "f0 estimation: input", err);
    if (st)
        return st;

    double mean = 0.0;
    for (size_t i = 0; i < e->n; i++)
        mean += x[i];
    mean /= (double)e->n;
    for (size_t i = 0; i < e->n; i++)
        e->buf[i] = (x[i] - mean) * e->win[i];
    memset(e->buf + e->n, 0, (e->nfft - e->n) * sizeof *e->buf);
    fftw_execute_dft_r2c(e->fwd, e->buf, e->spec);
    const size_t nb = e->nfft / 2 + 1;
    for (size_t i = 0; i < nb; i++)
        e->mag2[i] = e->spec[i][0] * e->spec[i][0] + e->spec[i][1] * e->spec[i][1];

    const double bin = e->fs / (double)e->nfft;
    double f1, p1;
    size_t a = (size_t)ceil(fmin / bin), b = (size_t)floor(fmax / bin);
    if (!refine_peak(e, a, b, &f1, &p1))
        return mrs_error_set(err, MRS_ENOTFOUND,
                             "f0 estimation: no spectral peak inside [%g, %g] Hz", fmin, fmax);
    /* weighted least squares of f_k = k f0 over the harmonics found */
    double num = p1 * f1, den = p1;
    for (unsigned k = 2; k <= nharm; k++) {
        double fk = k * f1;
        if (fk + f1 / 4.0 >= fnyq)
            break;
        double fr, pr;
        size_t ka = (size_t)ceil((fk - f1 / 4.0) / bin), kb = (size_t)floor((fk + f1 / 4.0) / bin);
        if (!refine_peak(e, ka, kb, &fr, &pr))
            continue;
        num += pr * k * fr;
        den += pr * (double)k * (double)k;
    }
    *f0 = num / den;
    return MRS_OK;
}
