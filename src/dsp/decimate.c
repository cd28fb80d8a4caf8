/* Anti-alias low-pass and integer decimation (SPEC §5.1). */
#include <math.h>
#include <stdint.h>

#include "dsp_internal.h"
#include "mrsusp/alloc.h"

struct mrs_decimator {
    mrs_butter *lp;
    unsigned q;
    int zero_phase;
    double *work; /* filtered record (+ padding); grown on demand */
    size_t work_cap;
};

void mrs_decimator_options_default(mrs_decimator_options *o)
{
    *o = (mrs_decimator_options){.order = 8, .zero_phase = 1};
}

mrs_decimator *mrs_decimator_create(double fs, unsigned q, double fc,
                                    const mrs_decimator_options *opts, mrs_error *err)
{
    mrs_decimator_options o;
    mrs_decimator_options_default(&o);
    if (opts)
        o = *opts;
    if (!isfinite(fs) || fs <= 0.0) {
        mrs_error_set(err, MRS_EINVAL, "decimator: sample rate fs = %g Hz must be finite and > 0",
                      fs);
        return NULL;
    }
    if (q < 1) {
        mrs_error_set(err, MRS_ERANGE, "decimator: factor q = %u must be >= 1", q);
        return NULL;
    }
    if (!isfinite(fc) || fc <= 0.0 || fc >= fs / (2.0 * q)) {
        mrs_error_set(err, MRS_ERANGE,
                      "decimator: anti-alias cut-off fc = %g Hz outside (0, fs/(2q)) = (0, %g) Hz",
                      fc, fs / (2.0 * q));
        return NULL;
    }
    mrs_decimator *d = mrs_calloc(1, sizeof *d);
    if (!d) {
        mrs_error_set(err, MRS_ENOMEM, "decimator: out of memory");
        return NULL;
    }
    d->lp = mrs_butter_create(o.order, MRS_LOWPASS, fc, fs, err);
    if (!d->lp) {
        mrs_error_prefix(err, "decimator: ");
        mrs_free(d);
        return NULL;
    }
    d->q = q;
    d->zero_phase = o.zero_phase != 0;
    return d;
}

void mrs_decimator_destroy(mrs_decimator *d)
{
    if (!d)
        return;
    mrs_butter_destroy(d->lp);
    mrs_free(d->work);
    mrs_free(d);
}

void mrs_decimator_reset(mrs_decimator *d)
{
    if (!d)
        return;
    mrs_free(d->work);
    d->work = NULL;
    d->work_cap = 0;
}

const mrs_butter *mrs_decimator_filter(const mrs_decimator *d)
{
    return d ? d->lp : NULL;
}

size_t mrs_decimator_output_length(const mrs_decimator *d, size_t n)
{
    if (!d)
        return 0;
    return n / d->q + (n % d->q != 0);
}

/* A zero-phase filter needs more samples than it pads at each end. */
static mrs_status check_length(const mrs_decimator *d, size_t n, mrs_error *err)
{
    size_t pad = mrs_butter_padlen(d->lp);
    if (d->zero_phase && n <= pad)
        return mrs_error_set(err, MRS_ESHORT,
                             "decimator: signal of %zu samples is too short for zero-phase "
                             "filtering (order %u pads %zu samples each end; needs more than %zu)",
                             n, mrs_butter_order(d->lp), pad, pad);
    return MRS_OK;
}

/* The work buffer, kept between calls, of at least @p need samples. */
static mrs_status reserve_work(mrs_decimator *d, size_t need, mrs_error *err)
{
    if (need <= d->work_cap)
        return MRS_OK;
    double *w = mrs_realloc(d->work, need * sizeof *w);
    if (!w)
        return mrs_error_set(err, MRS_ENOMEM, "decimator: out of memory for %zu work samples",
                             need);
    d->work = w;
    d->work_cap = need;
    return MRS_OK;
}

mrs_status mrs_decimator_execute(mrs_decimator *d, const double *x, size_t n, double *y,
                                 size_t y_cap, size_t *ny, mrs_error *err)
{
    if (!d || !x || !y)
        return mrs_error_set(err, MRS_EINVAL, "decimator: NULL %s",
                             !d ? "decimator" : !x ? "input x" : "output y");
    if (n == 0)
        return mrs_error_set(err, MRS_EINVAL, "decimator: empty input (n = 0)");
    size_t nout = mrs_decimator_output_length(d, n);
    if (y_cap < nout)
        return mrs_error_set(err, MRS_ERANGE,
                             "decimator: output capacity %zu < %zu samples (%zu / q = %u)", y_cap,
                             nout, n, d->q);
    mrs_status st = check_length(d, n, err);
    if (st)
        return st;
    size_t pad = mrs_butter_padlen(d->lp);
    st = mrs_dsp_check_finite(x, n, "decimator: input", err);
    if (st)
        return st;
    size_t need = d->zero_phase ? n + 2 * pad : n;
    if (need > SIZE_MAX / sizeof(double))
        return mrs_error_set(err, MRS_ENOMEM, "decimator: %zu samples too many", n);
    st = reserve_work(d, need, err);
    if (st)
        return st;
    /* the filtered record: work[pad .. pad + n) zero-phase (inside its odd
     * extensions), work[0 .. n) causal; every q-th sample of it is y */
    const double *f = d->work;
    if (d->zero_phase) {
        mrs_butter_filtfilt_inplace(d->lp, x, n, d->work);
        f += pad;
    } else {
        mrs_butter_filter_fresh(d->lp, x, d->work, n);
    }
    for (size_t i = 0, j = 0; i < n; i += d->q, j++)
        y[j] = f[i];
    if (ny)
        *ny = nout;
    return MRS_OK;
}

mrs_status mrs_decimator_execute_multi(mrs_decimator *d, size_t nch, const mrs_dsp_chan *x,
                                       size_t n, size_t j0, size_t count, double *const *y,
                                       mrs_error *err)
{
    size_t nout = mrs_decimator_output_length(d, n);
    if (j0 > nout || count > nout - j0)
        return mrs_error_set(err, MRS_ERANGE,
                             "decimator: output samples %zu..%zu beyond the %zu of %zu inputs",
                             j0, j0 + count, nout, n);
    mrs_status st = check_length(d, n, err);
    if (st)
        return st;
    const size_t pad = mrs_butter_padlen(d->lp);
    if (n > SIZE_MAX / sizeof(double) / 8 - 2 * pad)
        return mrs_error_set(err, MRS_ENOMEM, "decimator: %zu samples too many", n);
    size_t need = d->zero_phase ? mrs_butter_filtfilt_multi_work(d->lp, n) : n;
    st = reserve_work(d, need, err);
    if (st)
        return st;
    if (d->zero_phase) {
        mrs_butter_filtfilt_multi(d->lp, nch, x, n, d->q, j0 * d->q, count, y, d->work);
        return MRS_OK;
    }
    for (size_t c = 0; c < nch; c++) {
        for (size_t j = 0; j < n; j++) /* the channel, then filtered in place */
            d->work[j] = x[c].z ? x[c].x[j] + x[c].k * (x[c].z[j] + x[c].z0) : x[c].x[j];
        mrs_butter_filter_fresh(d->lp, d->work, d->work, n);
        for (size_t j = 0; j < count; j++)
            y[c][j] = d->work[(j0 + j) * d->q];
    }
    return MRS_OK;
}
