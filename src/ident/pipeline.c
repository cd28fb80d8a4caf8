/* The identification pipeline, SPEC §5 (paper sec. 3.4–4.2): one function
 * per stage over a work struct (ident_work, ident_work.h), run in order by
 * mrs_identify(), which owns the one cleanup. Stages 1-3 are in
 * ident_window.c, stage 4 in ident_harmonic.c, the checks and stage 8 in
 * ident_checks.c; the correlations, the spectra, H1 and the running order
 * here. */
#include "mrsusp/ident.h"
#include "mrsusp/core.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "dsp/dsp_internal.h"
#include "ident_work.h"

void mrs_ident_result_free(mrs_ident_result *r)
{
    if (!r)
        return;
    for (size_t b = 0; b < MRS_IDENT_MAX_INPUTS; b++) {
        mrs_free(r->input_names[b]);
        mrs_free(r->input_units[b]);
    }
    for (size_t o = 0; o < MRS_IDENT_MAX_OUTPUTS; o++) {
        mrs_free(r->output_names[o]);
        mrs_free(r->output_units[o]);
    }
    mrs_free(r->bands);
    mrs_h1_result_free(r->h1);
    mrs_free(r->psd_before);
    mrs_free(r->signal);
    mrs_free(r);
}

size_t mrs_ident_bin(const mrs_ident_result *r, double f)
{
    const double *fr = r->h1->f;
    size_t nf = r->h1->nf, best = 0;
    for (size_t k = 1; k < nf; k++)
        if (fabs(fr[k] - f) < fabs(fr[best] - f))
            best = k;
    return best;
}

int mrs_ident_bin_removed(const mrs_ident_result *r, size_t k)
{
    double f = r->h1->f[k];
    for (size_t j = 0; j < r->n_bands; j++) {
        const mrs_harmonic_band *b = &r->bands[j];
        if (b->k == 0) {
            if (k == 0)
                return 1;
        } else if (f >= b->f_lo && f <= b->f_hi) {
            return 1;
        }
    }
    return 0;
}

static void work_free(ident_work *w)
{
    mrs_decimator_destroy(w->dec);
    mrs_xcorr_destroy(w->xc);
    mrs_welch_destroy(w->w);
    mrs_harmrem_destroy(w->hr);
    mrs_free(w->sig2);
    mrs_ident_result_free(w->r);
    memset(w, 0, sizeof *w);
}

/* ---- stage 5: correlations ------------------------------------------------------------- */

static mrs_status correlations(ident_work *w, double *corr, double *xmax, long *xlag,
                               mrs_error *err)
{
    const size_t m = w->m, n = w->n;
    const double *sig = w->r->signal;
    for (size_t a = 0; a < m; a++) {
        corr[a * m + a] = xmax[a * m + a] = 1.0;
        xlag[a * m + a] = 0;
        for (size_t b = a + 1; b < m; b++) {
            double r;
            mrs_status st = mrs_pearson(sig + a * n, sig + b * n, n, &r, err);
            if (st == MRS_OK)
                st = mrs_xcorr_execute(w->xc, sig + a * n, sig + b * n, NULL, &xmax[a * m + b],
                                       &xlag[a * m + b], err);
            if (st)
                return mrs_error_prefix(err, "correlation of inputs '%s' and '%s': ",
                                        w->s.inputs[a], w->s.inputs[b]);
            corr[a * m + b] = corr[b * m + a] = r;
            xmax[b * m + a] = xmax[a * m + b];
            xlag[b * m + a] = -xlag[a * m + b];
        }
    }
    return MRS_OK;
}

static mrs_status correlations_before(ident_work *w, mrs_error *err)
{
    if (w->m < 2)
        return MRS_OK;
    if (w->st_xc) {
        *err = w->err_xc;
        return w->st_xc;
    }
    mrs_ident_result *r = w->r;
    return correlations(w, r->corr_before, r->xcorr_before, r->xcorr_lag_before, err);
}

static mrs_status correlations_after(ident_work *w, mrs_error *err)
{
    if (w->m < 2)
        return MRS_OK;
    mrs_ident_result *r = w->r;
    return correlations(w, r->corr_after, r->xcorr_after, r->xcorr_lag_after, err);
}

/* ---- stage 6: spectra before harmonic removal ---------------------------------------- */

/* The Welch object (one for both passes) and the PSDs before removal. */
static mrs_status spectra_before(ident_work *w, mrs_error *err)
{
    if (w->st_w) {
        *err = w->err_w;
        return w->st_w;
    }
    const size_t nf = mrs_welch_nfreq(w->w);
    mrs_ident_result *r = w->r;
    r->psd_before = mrs_malloc(w->nch * nf * sizeof *r->psd_before);
    if (!r->psd_before)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = MRS_OK;
    for (size_t c = 0; c < w->nch && !st; c++) {
        st = mrs_welch_execute(w->w, c, r->signal + c * w->n, err);
        if (!st)
            st = mrs_welch_psd(w->w, c, r->psd_before + c * nf, err);
    }
    return st;
}

/* ---- stages 6-7: Welch of the processed signals, H1, multiple coherence ---------------- */

/* The spectra of the processed signals (stage 6). */
static mrs_status spectra_after(ident_work *w, mrs_error *err)
{
    const double *sig = w->sig2 ? w->sig2 : w->r->signal; /* stage 4's output */
    mrs_status st = MRS_OK;
    for (size_t c = 0; c < w->nch && !st; c++) {
        st = mrs_welch_execute(w->w, c, sig + c * w->n, err);
        if (st)
            mrs_error_prefix(err, "%s: channel '%s': ", w->src,
                             c < w->m ? w->s.inputs[c] : w->outputs[c - w->m]);
    }
    return st;
}

/* Stage 7 from the spectra of spectra_after. */
static mrs_status spectra_h1(ident_work *w)
{
    mrs_ident_result *r = w->r;
    mrs_status st = MRS_OK;
    /* One decomposition of the input spectral matrix per bin for all p
     * outputs (mimo_h1.h): the spectra are shared. */
    size_t ins[MRS_IDENT_MAX_INPUTS], outs[MRS_IDENT_MAX_OUTPUTS];
    for (size_t b = 0; b < w->m; b++)
        ins[b] = b;
    for (size_t o = 0; o < w->n_out; o++)
        outs[o] = w->m + o;
    st = mrs_h1_estimate(w->w, ins, w->m, outs, w->n_out, &w->s.h1, &r->h1, w->err);
    if (st)
        return st;
    r->nperseg = mrs_welch_nperseg(w->w);
    r->noverlap = mrs_welch_noverlap(w->w);
    r->nfft = mrs_welch_nfft(w->w);
    r->nsegments = mrs_welch_nsegments(w->w);
    return MRS_OK;
}

/* ---- the pipeline ---------------------------------------------------------------------- */

/* Wall time since *t0 [s], and *t0 moved on. */
static double lap(double *t0)
{
    double t1 = mrs_clock_seconds(), d = t1 - *t0;
    *t0 = t1;
    return d;
}

/* Two stages of the pipeline run at once (mrs_run2): each writes its own
 * part of the result and its own error record; the status is the one the
 * serial order a-then-b gives. *time_a, *time_b: each stage's own wall time. */
typedef struct {
    ident_work *w;
    mrs_status (*fn)(ident_work *, mrs_error *);
    mrs_error err;
    mrs_status st;
    double t;
} stage_job;

static void stage_run(void *p)
{
    stage_job *j = p;
    mrs_error_clear(&j->err);
    double t0 = mrs_clock_seconds();
    j->st = j->fn(j->w, &j->err);
    j->t = mrs_clock_seconds() - t0;
}

static mrs_status stage_pair(ident_work *w, mrs_status (*a)(ident_work *, mrs_error *),
                             mrs_status (*b)(ident_work *, mrs_error *), double *time_a,
                             double *time_b)
{
    stage_job ja = {.w = w, .fn = a}, jb = {.w = w, .fn = b};
    mrs_run2(stage_run, &ja, stage_run, &jb);
    *time_a += ja.t;
    *time_b += jb.t;
    const stage_job *bad = ja.st ? &ja : jb.st ? &jb : NULL;
    if (!bad)
        return MRS_OK;
    *w->err = bad->err;
    return bad->st;
}

/* The spectra before removal, the removal (stage 4, into sig2) and the
 * spectra after it: the second thread's part beside correlations_before.
 * The correlations use their own error record only, so this part may use
 * w->err (set to its own for the time). */
static mrs_status spectra_removal(ident_work *w, mrs_error *err)
{
    mrs_error *keep = w->err;
    w->err = err;
    double t0 = mrs_clock_seconds();
    mrs_status st = spectra_before(w, err);
    w->r->time_spectra += lap(&t0);
    if (!st)
        st = mrs_ident_remove_harmonics(w);
    w->r->time_harmonic = lap(&t0);
    if (!st)
        st = spectra_after(w, err);
    w->r->time_spectra += lap(&t0);
    w->err = keep;
    return st;
}

/* Stages 7-8 beside correlations_after (w->err as in spectra_removal). */
static mrs_status h1_peaks(ident_work *w, mrs_error *err)
{
    mrs_error *keep = w->err;
    w->err = err;
    mrs_status st = spectra_h1(w);
    if (!st)
        st = mrs_ident_check_spectra_finite(w);
    if (!st)
        st = mrs_ident_check_band_valid(w);
    if (!st)
        st = mrs_ident_find_peaks(w);
    w->err = keep;
    return st;
}

/* Stages 4-8 on the windowed signals (the order of SPEC §5: the PSDs and
 * correlations before removal are taken from the signals before stage 4,
 * which writes its output apart, sig2). Two threads: the correlations
 * before removal beside the spectra, the removal and the spectra after it;
 * then the correlations after removal beside H1 and the peaks. The stage
 * times overlap then. */
static mrs_status analyse(ident_work *w, double *t0)
{
    mrs_ident_result *r = w->r;
    double t_spectra = 0.0;
    mrs_status st = stage_pair(w, correlations_before, spectra_removal, &r->time_correlation,
                               &t_spectra);
    if (w->sig2) { /* the processed signals are the result's; the others go */
        double *before = r->signal;
        r->signal = w->sig2;
        w->sig2 = before;
    }
    if (!st)
        st = stage_pair(w, correlations_after, h1_peaks, &r->time_correlation,
                        &r->time_spectra);
    if (!st)
        st = mrs_ident_check_correlations_finite(w);
    if (!st) {
        mrs_ident_check_band_nyquist(w);
        mrs_ident_check_f0(w);
        mrs_ident_check_removal(w);
        mrs_ident_check_segments(w);
    }
    lap(t0);
    return st;
}

/* The FFT objects of stages 4-7 (their plans cost milliseconds) and the
 * compensation check, on a second thread while the channels are filtered:
 * they depend on the sizes and the recording only. */
static void make_objects(void *p)
{
    ident_work *w = p;
    for (size_t b = 0; b < w->m; b++) /* writes only compensation_error[b] */
        if (w->comp[b] && w->in_truth[b])
            mrs_ident_compensation_check(w, b);
    if (w->fex_r || w->fex_l) {
        w->f0_exc = mrs_ident_exciters_mean(w);
        w->have_f0_exc = 1;
    }
    if (w->m >= 2) {
        const double maxlag = w->s.maxlag;
        size_t lag =
            maxlag < 0 ? w->n - 1 : (size_t)fmin((double)(w->n - 1), maxlag * w->fs);
        mrs_error_clear(&w->err_xc);
        w->xc = mrs_xcorr_create(w->n, lag, &w->err_xc);
        w->st_xc = w->xc ? MRS_OK : w->err_xc.code;
    }
    mrs_error_clear(&w->err_w);
    w->w = mrs_welch_create(w->n, w->fs, w->nch, &w->s.welch, &w->err_w);
    if (!w->w) {
        w->st_w = w->err_w.code;
        mrs_error_prefix(&w->err_w, "%s: window of %zu samples: ", w->src, w->n);
    }
    if (w->s.f0_source != MRS_F0_NONE) {
        mrs_error_clear(&w->err_hr);
        w->hr = mrs_harmrem_create(w->n, w->fs, &w->err_hr);
        w->st_hr = w->hr ? MRS_OK : w->err_hr.code;
    }
}

typedef struct {
    ident_work *w;
    mrs_status st;
} filter_job;

static void filter_run(void *p)
{
    filter_job *j = p;
    j->st = mrs_ident_filter_channels(j->w);
}

mrs_status mrs_identify(const mrs_recording *rec, const mrs_params *p_in,
                        const mrs_ident_settings *s_in, mrs_ident_result **out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!rec || !out)
        return mrs_error_set(err, MRS_EINVAL, "identify: NULL recording or result");
    *out = NULL;
    ident_work w;
    memset(&w, 0, sizeof w);
    if (s_in)
        w.s = *s_in;
    else
        mrs_ident_settings_default(&w.s);
    mrs_status st = mrs_ident_settings_validate(&w.s, err);
    if (st)
        return st;
    mrs_params pdef;
    if (!p_in) {
        mrs_params_default(&pdef);
        p_in = &pdef;
    }
    w.rec = rec;
    w.p = p_in;
    w.err = err;
    w.m = w.s.n_inputs;
    w.n_out = mrs_ident_settings_outputs(&w.s, w.outputs);
    w.nch = w.m + w.n_out;
    w.fs_in = mrs_recording_fs(rec);
    w.n_in = mrs_recording_length(rec);
    w.src = mrs_recording_source(rec) ? mrs_recording_source(rec) : "recording";

    st = mrs_ident_plan_decimation(&w);
    if (!st)
        st = mrs_ident_check_band_rate(&w);
    if (!st)
        st = mrs_ident_find_channels(&w);
    if (!st)
        st = mrs_ident_choose_window(&w);
    if (!st) {
        mrs_ident_plan_span(&w);
        st = mrs_ident_start_result(&w);
    }
    double t0 = mrs_clock_seconds();
    if (!st) {
        filter_job fj = {&w, MRS_OK};
        mrs_run2(filter_run, &fj, make_objects, &w);
        st = fj.st;
    }
    if (w.r)
        w.r->time_filter = lap(&t0);
    if (!st)
        st = analyse(&w, &t0);
    if (!st) {
        *out = w.r;
        w.r = NULL;
    }
    work_free(&w);
    return st;
}
