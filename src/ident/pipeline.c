/* The identification pipeline, SPEC §5 (paper sec. 3.4–4.2): one function
 * per stage over a work struct (ident_work), run in order by mrs_identify(),
 * which owns the one cleanup. */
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

/* ---- the work struct -------------------------------------------------------- */

/* Everything the stages share: the inputs, what each stage decided, the
 * objects and buffers (freed once, in work_free), the result being built. */
typedef struct ident_work {
    const mrs_recording *rec;
    const mrs_params *p;
    mrs_ident_settings s;
    mrs_error *err;
    const char *src; /* the recording's source, for messages */
    size_t m, n_out, nch; /* inputs, outputs; channels = inputs then outputs */
    const char *outputs[MRS_IDENT_MAX_OUTPUTS]; /* the outputs' names */
    double fs_in;    /* recording rate [Hz] */
    size_t n_in;     /* recording length [samples] */
    /* Channels (stage 3 decides which inputs are compensated). */
    const double *in_main[MRS_IDENT_MAX_INPUTS]; /* F_mr_<c> itself, or F_sa_<c> */
    const double *in_z[MRS_IDENT_MAX_INPUTS];    /* z_sa_<c> when compensated */
    const double *in_truth[MRS_IDENT_MAX_INPUTS];/* the simulator's true F_mr_<c>, or NULL */
    const char *in_unit[MRS_IDENT_MAX_INPUTS];
    double k_sa[MRS_IDENT_MAX_INPUTS], z_static[MRS_IDENT_MAX_INPUTS];
    int comp[MRS_IDENT_MAX_INPUTS];
    const double *y_in[MRS_IDENT_MAX_OUTPUTS];
    const char *y_unit[MRS_IDENT_MAX_OUTPUTS];
    const double *fex_r, *fex_l; /* exciter frequencies, or NULL */
    /* Stage 1 and 2: rates and the window. */
    unsigned q;    /* decimation factor */
    double fs;     /* analysis rate fs_in / q [Hz] */
    size_t n_all;  /* record length at fs */
    size_t n, i0;  /* window length and start [samples at fs] */
    size_t a, b_end, off, span, n_dec; /* filtered span [a, b_end) at fs_in and its output */
    /* Objects and buffers. */
    mrs_decimator *dec;
    mrs_xcorr *xc;
    mrs_welch *w;
    mrs_harmrem *hr;
    /* Made on a second thread while the channels are filtered (make_objects);
     * a failure is reported where the serial pipeline would have made it. */
    mrs_status st_xc, st_w, st_hr;
    mrs_error err_xc, err_w, err_hr;
    double *sig2;  /* stage 4's output, then the signals before it (analyse) */
    double f0_exc; /* exciters_mean, when have_f0_exc */
    int have_f0_exc;
    mrs_ident_result *r;
    /* A given f0's check: the file's own estimate and where it came from. */
    double f0_check;
    const char *f0_check_what;
} ident_work;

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

/* ---- stage 1: anti-alias and decimation (plan) ---------------------------------- */

static mrs_status plan_decimation(ident_work *w)
{
    const mrs_ident_settings *s = &w->s;
    w->q = 1;
    if (w->fs_in >= 1.5 * s->fs_target)
        w->q = (unsigned)lround(w->fs_in / s->fs_target);
    w->fs = w->fs_in / w->q;
    if (w->q >= 2 && !(s->aa_cutoff > 0.0 && s->aa_cutoff < w->fs / 2.0))
        return mrs_error_set(w->err, MRS_EINVAL,
                             "anti-alias cut-off %g Hz must lie below the new Nyquist frequency "
                             "%g Hz (%g Hz / %u / 2)",
                             s->aa_cutoff, w->fs / 2.0, w->fs_in, w->q);
    return MRS_OK;
}

/* ---- stage 3: spring compensation (which channels) -------------------------------- */

/* The corner suffix of an input named F_mr_<corner>, or NULL. */
static const char *mr_corner(const char *name)
{
    return strncmp(name, "F_mr_", 5) == 0 && name[5] ? name + 5 : NULL;
}

static mrs_status require_finite(const ident_work *w, const char *name, const double **d,
                                 const char **unit)
{
    mrs_status st = mrs_recording_require(w->rec, name, d, w->err);
    if (st == MRS_ENOTFOUND) {
        char msg[sizeof w->err->msg];
        snprintf(msg, sizeof msg, "%s", w->err->msg);
        return mrs_error_set(w->err, MRS_ENOTFOUND,
                             "%s; --map renames the file's channels, --inputs and --output(s) "
                             "choose others",
                             msg);
    }
    /* A SPEC §11 channel in a unit that is not its SI one (unknown, or kept
     * with keep_units) would make the spring compensation and |H| silently
     * wrong: refused, naming the channel and the unit. */
    if (!st)
        st = mrs_recording_check_unit(w->rec, name, w->err);
    if (st)
        return st;
    *unit = mrs_recording_channel_unit(w->rec, (size_t)mrs_recording_find(w->rec, name));
    if (mrs_all_finite(*d, w->n_in)) /* the search only when there is a culprit */
        return MRS_OK;
    for (size_t i = 0; i < w->n_in; i++)
        if (!isfinite((*d)[i])) {
            const char *src = mrs_recording_source(w->rec);
            return mrs_error_set(w->err, MRS_EFORMAT,
                                 "%s%schannel '%s' has a non-finite value at sample %zu "
                                 "(t = %.6g s)",
                                 src ? src : "", src ? ": " : "", name, i,
                                 (double)i / w->fs_in);
        }
    return MRS_OK;
}

/* Input b from F_sa_<c> and z_sa_<c> when both exist (SPEC §5.3); *done = 0
 * when it is to be read as a channel of its own. */
static mrs_status compensated_input(ident_work *w, size_t b, int *done)
{
    const char *name = w->s.inputs[b];
    const char *corner = mr_corner(name);
    const int ci = corner ? mrs_corner_index(corner) : -1;
    *done = 0;
    if (!w->s.spring_compensation || ci < 0)
        return MRS_OK;
    char fsa[64], zsa[64], key[64];
    snprintf(fsa, sizeof fsa, "F_sa_%s", corner);
    snprintf(zsa, sizeof zsa, "z_sa_%s", corner);
    if (mrs_recording_find(w->rec, fsa) < 0 || mrs_recording_find(w->rec, zsa) < 0) {
        if (mrs_recording_find(w->rec, name) < 0)
            return mrs_error_set(w->err, MRS_ENOTFOUND,
                                 "%s: input '%s' needs channel '%s' itself, or '%s' and '%s' "
                                 "for spring compensation (--map renames the file's channels, "
                                 "--inputs chooses others)",
                                 w->src, name, name, fsa, zsa);
        return MRS_OK;
    }
    w->comp[b] = 1;
    w->k_sa[b] = w->p->k_sa[ci];
    /* The static deflection the recording's LVDT was zeroed at (0 when
     * unknown: the constant goes with the DC bin in stage 4 anyway). */
    snprintf(key, sizeof key, "z_sa_static_%s", corner);
    const char *zs = mrs_recording_meta(w->rec, key);
    if (zs)
        w->z_static[b] = strtod(zs, NULL);
    const char *zunit;
    mrs_status st = require_finite(w, fsa, &w->in_main[b], &w->in_unit[b]);
    if (!st)
        st = require_finite(w, zsa, &w->in_z[b], &zunit);
    w->in_truth[b] = mrs_recording_get(w->rec, name);
    *done = 1;
    return st;
}

static mrs_status find_channels(ident_work *w)
{
    mrs_status st = MRS_OK;
    for (size_t b = 0; b < w->m && !st; b++) {
        int done = 0;
        st = compensated_input(w, b, &done);
        if (!st && !done)
            st = require_finite(w, w->s.inputs[b], &w->in_main[b], &w->in_unit[b]);
    }
    for (size_t o = 0; o < w->n_out && !st; o++)
        st = require_finite(w, w->outputs[o], &w->y_in[o], &w->y_unit[o]);
    w->fex_r = mrs_recording_get(w->rec, "f_exc_r");
    w->fex_l = mrs_recording_get(w->rec, "f_exc_l");
    return st;
}

/* ---- stage 2: the analysis window ---------------------------------------------------- */

/* The mean exciter frequency at sample i of the analysis rate (the
 * recording's sample i q). */
static double exciter_mean(const ident_work *w, size_t i)
{
    size_t j = i * w->q;
    double a = w->fex_r ? w->fex_r[j] : w->fex_l[j], b = w->fex_l ? w->fex_l[j] : a;
    return 0.5 * (a + b);
}

/* Window start maximising exciter-frequency stability (SPEC §5.2): among the
 * windows where the exciters run (mean frequency above 1 Hz), the one with
 * the smallest standard deviation of the mean exciter frequency. The mean
 * is computed where it is needed (no buffer: a fresh one of n_all samples
 * cost more in page faults than the search). */
static size_t stable_window(const ident_work *w, size_t n_all, size_t n, double fs)
{
    if (n >= n_all)
        return 0;
    size_t step = (size_t)fmax(1.0, floor(fs * 0.1));
    double s1 = 0, s2 = 0;
    for (size_t i = 0; i < n; i++) {
        const double f = exciter_mean(w, i);
        s1 += f;
        s2 += f * f;
    }
    size_t best = (n_all - n) / 2;
    double best_sd = INFINITY;
    for (size_t i0 = 0;;) {
        double mean = s1 / (double)n;
        double var = fmax(0.0, s2 / (double)n - mean * mean);
        if (mean > 1.0 && sqrt(var) < best_sd - 1e-12) {
            best_sd = sqrt(var);
            best = i0;
        }
        if (i0 + step + n > n_all)
            break;
        for (size_t k = 0; k < step; k++) {
            double a = exciter_mean(w, i0 + k), b = exciter_mean(w, i0 + n + k);
            s1 += b - a;
            s2 += b * b - a * a;
        }
        i0 += step;
    }
    return best;
}

/* The automatic start: the most stable exciter frequency, else the centre. */
static mrs_status automatic_start(ident_work *w)
{
    w->i0 = (w->n_all - w->n) / 2;
    if (!w->fex_r && !w->fex_l)
        return MRS_OK;
    w->i0 = stable_window(w, w->n_all, w->n, w->fs);
    return MRS_OK;
}

static mrs_status choose_window(ident_work *w)
{
    const mrs_ident_settings *s = &w->s;
    const double fs = w->fs;
    w->n_all = (w->n_in + w->q - 1) / w->q;
    w->n = s->window_length > 0.0 ? (size_t)llround(s->window_length * fs) : w->n_all;
    if (w->n > w->n_all || w->n < 16)
        return mrs_error_set(w->err, MRS_ESHORT,
                             "%s: the analysis window of %g s (%zu samples at %g Hz) does not fit "
                             "in the record of %.6g s (%zu samples); give a shorter "
                             "--window-length (all: the whole record)",
                             w->src, s->window_length > 0 ? s->window_length : (double)w->n / fs,
                             w->n, fs, (double)w->n_in / w->fs_in, w->n_all);
    if (s->window_start < 0.0)
        return automatic_start(w);
    w->i0 = (size_t)llround(s->window_start * fs);
    if (w->i0 + w->n > w->n_all)
        return mrs_error_set(w->err, MRS_ESHORT,
                             "%s: window %g..%g s lies beyond the end of the record (%.6g s)",
                             w->src, s->window_start, s->window_start + (double)w->n / fs,
                             (double)w->n_in / w->fs_in);
    return MRS_OK;
}

/* Only the window and a margin on each side are filtered: the anti-alias
 * filter's impulse response has decayed far below rounding after the margin
 * (8th order, 100 Hz: < 1e-20 after 0.4 s), so the window equals filtering
 * the whole record, at a fraction of the cost. The margin is a multiple of q
 * so the decimated samples stay on the record's grid. */
static void plan_span(ident_work *w)
{
    const size_t q = w->q;
    const size_t margin =
        q >= 2 ? q * (size_t)ceil(MRS_IDENT_FILTER_MARGIN_S * w->fs_in / w->q) : 0;
    w->a = w->i0 * q > margin ? w->i0 * q - margin : 0;
    w->b_end = (w->i0 + w->n) * q + margin < w->n_in ? (w->i0 + w->n) * q + margin : w->n_in;
    w->off = (w->i0 * q - w->a) / q;
    w->span = w->b_end - w->a;
    w->n_dec = (w->span + q - 1) / q;
}

/* ---- the result and the buffers ------------------------------------------------------ */

static mrs_status start_result(ident_work *w)
{
    mrs_ident_result *r = w->r = mrs_calloc(1, sizeof *r);
    if (!r)
        return mrs_error_set(w->err, MRS_ENOMEM, "out of memory");
    r->m = w->m;
    r->p = w->n_out;
    r->fs_in = w->fs_in;
    r->q = w->q;
    r->fs = w->fs;
    r->n = w->n;
    r->window_start = (double)w->i0 / w->fs;
    r->window_length = (double)w->n / w->fs;
    r->f0 = NAN;
    for (size_t b = 0; b < w->m; b++) {
        r->compensated[b] = w->comp[b];
        r->compensation_error[b] = NAN;
        if (!(r->input_names[b] = mrs_strdup(w->s.inputs[b])) ||
            !(r->input_units[b] = mrs_strdup(w->in_unit[b] ? w->in_unit[b] : "")))
            return mrs_error_set(w->err, MRS_ENOMEM, "out of memory");
    }
    for (size_t o = 0; o < w->n_out; o++)
        if (!(r->output_names[o] = mrs_strdup(w->outputs[o])) ||
            !(r->output_units[o] = mrs_strdup(w->y_unit[o] ? w->y_unit[o] : "")))
            return mrs_error_set(w->err, MRS_ENOMEM, "out of memory");
    r->output_name = r->output_names[0];
    r->output_unit = r->output_units[0];
    r->signal = mrs_malloc(w->nch * w->n * sizeof *r->signal);
    if (!r->signal)
        return mrs_error_set(w->err, MRS_ENOMEM, "out of memory for %zu channels of %zu samples",
                             w->nch, w->n);
    if (w->q >= 2) {
        mrs_decimator_options dopt;
        mrs_decimator_options_default(&dopt);
        dopt.order = w->s.aa_order;
        dopt.zero_phase = w->s.aa_zero_phase;
        w->dec = mrs_decimator_create(w->fs_in, w->q, w->s.aa_cutoff, &dopt, w->err);
        if (!w->dec)
            return w->err->code;
    }
    return MRS_OK;
}

/* ---- stages 1-3 at work: compensate, filter, decimate, window ----------------------- */

/* Stage 3 (inverse of eq. 6): F_mr = F_sa + k_sa (z_sa + z_sa_static), at
 * the recording's rate. Linear, so it commutes with the anti-alias filter:
 * one channel to filter instead of two; the filter computes it as it reads
 * it (mrs_dsp_chan). */
static mrs_dsp_chan compensated(const ident_work *w, size_t b)
{
    return (mrs_dsp_chan){w->in_main[b], w->in_z[b], w->k_sa[b], w->z_static[b]};
}

/* The compensation against the simulator's true damper force, at the
 * recording's rate over the window (the filter is linear and the same for
 * both, so it need not run on the truth too): RMS of the difference, means
 * removed, relative to the RMS of the truth. */
static void compensation_check(ident_work *w, size_t b)
{
    const size_t q = w->q;
    const size_t w0 = w->i0 * q, w1 = (w->i0 + w->n) * q < w->n_in ? (w->i0 + w->n) * q : w->n_in;
    const double *tr = w->in_truth[b];
    const double *fsa = w->in_main[b], *zsa = w->in_z[b], k = w->k_sa[b], zs = w->z_static[b];
    double mx = 0, mt = 0;
    for (size_t i = w0; i < w1; i++) {
        mx += fsa[i] + k * (zsa[i] + zs);
        mt += tr[i];
    }
    mx /= (double)(w1 - w0);
    mt /= (double)(w1 - w0);
    double e2 = 0, t2 = 0;
    for (size_t i = w0; i < w1; i++) {
        double d = (fsa[i] + k * (zsa[i] + zs) - mx) - (tr[i] - mt);
        e2 += d * d;
        t2 += (tr[i] - mt) * (tr[i] - mt);
    }
    if (t2 > 0)
        w->r->compensation_error[b] = sqrt(e2 / t2);
}

/* A constant input makes the input spectral matrix singular at every bin;
 * refuse it by name (the zero-variance rule of mrs_pearson, dsp.h). */
static mrs_status check_input_varies(ident_work *w, size_t b)
{
    const double *x = w->r->signal + b * w->n;
    double mean = 0.0, amax = 0.0, s = 0.0;
    for (size_t i = 0; i < w->n; i++) {
        mean += x[i];
        amax = fmax(amax, fabs(x[i]));
    }
    mean /= (double)w->n;
    for (size_t i = 0; i < w->n; i++)
        s += (x[i] - mean) * (x[i] - mean);
    const double tiny = 16.0 * DBL_EPSILON * amax;
    if (s > (double)w->n * tiny * tiny && s > 0.0)
        return MRS_OK;
    return mrs_error_set(w->err, MRS_ESINGULAR,
                         "%s: input '%s' is constant over the analysis window %.6g..%.6g s: the "
                         "input spectral matrix would be singular at every frequency",
                         w->src, w->s.inputs[b], w->r->window_start,
                         w->r->window_start + w->r->window_length);
}

/* Stages 1-3: filter, decimate and window all channels together
 * (mrs_decimator_execute_multi: the channels share the recursion's
 * latency), or copy the window when q == 1. */
static mrs_status filter_channels(ident_work *w)
{
    const size_t nch = w->nch;
    mrs_dsp_chan x[MRS_IDENT_MAX_INPUTS + MRS_IDENT_MAX_OUTPUTS];
    double *y[MRS_IDENT_MAX_INPUTS + MRS_IDENT_MAX_OUTPUTS];
    for (size_t c = 0; c < nch; c++) {
        y[c] = w->r->signal + c * w->n;
        if (c < w->m && w->comp[c])
            x[c] = compensated(w, c);
        else
            x[c] = (mrs_dsp_chan){c < w->m ? w->in_main[c] : w->y_in[c - w->m], NULL, 0.0, 0.0};
        x[c].x += w->a;
        if (x[c].z)
            x[c].z += w->a;
    }
    mrs_status st = MRS_OK;
    if (w->dec) {
        st = mrs_decimator_execute_multi(w->dec, nch, x, w->span, w->off, w->n, y, w->err);
        if (st)
            return mrs_error_prefix(w->err, "%s: ", w->src);
    } else {
        for (size_t c = 0; c < nch; c++)
            for (size_t i = 0; i < w->n; i++)
                y[c][i] = (x[c].z ? x[c].x[w->off + i] +
                                        x[c].k * (x[c].z[w->off + i] + x[c].z0)
                                  : x[c].x[w->off + i]);
    }
    /* The read channels are finite (require_finite); the compensated sum of
     * two could still overflow, which the filtered window shows. */
    for (size_t b = 0; b < w->m; b++)
        if (w->comp[b] && !mrs_all_finite(y[b], w->n))
            return mrs_error_set(w->err, MRS_ENUMERIC,
                                 "%s: input '%s': the spring-compensated force F_sa + k_sa "
                                 "(z_sa + z_sa_static) is not finite",
                                 w->src, w->s.inputs[b]);
    for (size_t b = 0; b < w->m && !st; b++)
        st = check_input_varies(w, b);
    return st;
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

/* ---- stage 4: harmonic removal ----------------------------------------------------------- */

/* Mean of the exciter-frequency channels over the window. */
/* The mean over the window at the recording's rate, right then left at each
 * sample (the order of the sum). Needs one of the two channels. */
static double exciters_mean(const ident_work *w)
{
    const double *fr = w->fex_r, *fl = w->fex_l;
    const size_t i0 = w->i0 * w->q;
    const size_t i1 = (w->i0 + w->n) * w->q < w->n_in ? (w->i0 + w->n) * w->q : w->n_in;
    double sum = 0;
    if (fr && fl)
        for (size_t i = i0; i < i1; i++) {
            sum += fr[i];
            sum += fl[i];
        }
    else
        for (size_t i = i0; i < i1; i++)
            sum += fr ? fr[i] : fl[i];
    return sum / (double)((i1 - i0) * (fr && fl ? 2 : 1));
}

static mrs_status f0_from_exciters(ident_work *w, double *f0)
{
    if (!w->fex_r && !w->fex_l)
        return mrs_error_set(w->err, MRS_ENOTFOUND,
                             "%s: --f0 exciter needs channel 'f_exc_r' or 'f_exc_l'", w->src);
    *f0 = w->have_f0_exc ? w->f0_exc : exciters_mean(w); /* make_objects may have */
    return MRS_OK;
}

/* From the first input's spectrum: the road tone dominates a damper force,
 * while the acceleration may peak at a body resonance. */
static mrs_status f0_from_spectrum(ident_work *w, double *f0)
{
    mrs_f0est *fe = mrs_f0est_create(w->n, w->fs, 8, w->err);
    if (!fe)
        return w->err->code;
    mrs_status st = mrs_f0est_execute(fe, w->r->signal, 1.5, fmin(40.0, 0.45 * w->fs), 3, f0,
                                      w->err);
    mrs_f0est_destroy(fe);
    if (st)
        mrs_error_prefix(w->err, "%s: estimating f0 from '%s': ", w->src, w->s.inputs[0]);
    return st;
}

static mrs_status road_fundamental(ident_work *w, double *f0)
{
    const mrs_ident_settings *s = &w->s;
    mrs_status st = MRS_OK;
    *f0 = s->f0;
    if (s->f0_source == MRS_F0_EXCITER)
        st = f0_from_exciters(w, f0);
    else if (s->f0_source == MRS_F0_SPECTRUM)
        st = f0_from_spectrum(w, f0);
    if (st)
        return st;
    const double fs = w->fs;
    if (!(*f0 > fs / (double)w->n && *f0 <= fs / 2.0))
        return mrs_error_set(w->err, MRS_ERANGE,
                             "%s: road fundamental f0 = %g Hz is outside (%g, %g] Hz", w->src, *f0,
                             fs / (double)w->n, fs / 2.0);
    if (!(s->band_halfwidth < *f0 / 2.0))
        return mrs_error_set(w->err, MRS_EINVAL,
                             "band half-width %g Hz must be below f0/2 = %g Hz",
                             s->band_halfwidth, *f0 / 2.0);
    return MRS_OK;
}

static mrs_status remove_harmonics(ident_work *w)
{
    const mrs_ident_settings *s = &w->s;
    if (s->f0_source == MRS_F0_NONE)
        return MRS_OK;
    mrs_ident_result *r = w->r;
    double f0;
    mrs_status st = road_fundamental(w, &f0);
    if (st)
        return st;
    r->f0 = f0;
    /* A given f0 is checked against the file's own evidence (before the
     * removal changes the signal); an estimate that fails leaves it out. */
    w->f0_check = NAN;
    w->f0_check_what = NULL;
    if (s->f0_source == MRS_F0_FIXED) {
        mrs_error ignore;
        mrs_error *keep = w->err;
        w->err = &ignore;
        if (w->fex_r || w->fex_l) {
            if (f0_from_exciters(w, &w->f0_check) == MRS_OK)
                w->f0_check_what = "the exciter channels";
        } else if (f0_from_spectrum(w, &w->f0_check) == MRS_OK) {
            w->f0_check_what = "the spectrum";
        }
        w->err = keep;
    }
    if (w->st_hr) {
        *w->err = w->err_hr;
        return w->st_hr;
    }
    /* into a second buffer: the correlations before removal may still be
     * reading the signals (analyse) */
    if (!(w->sig2 = mrs_malloc(w->nch * w->n * sizeof *w->sig2)))
        return mrs_error_set(w->err, MRS_ENOMEM, "out of memory");
    for (size_t c = 0; c < w->nch && !st; c++)
        st = mrs_harmrem_execute(w->hr, r->signal + c * w->n, w->sig2 + c * w->n, f0,
                                 s->band_halfwidth, s->keep_dc, w->err);
    if (st)
        return st;
    size_t nb = 0;
    const mrs_harmonic_band *bands = mrs_harmrem_bands(w->hr, &nb);
    r->bands = mrs_malloc((nb ? nb : 1) * sizeof *r->bands);
    if (!r->bands)
        return mrs_error_set(w->err, MRS_ENOMEM, "out of memory");
    memcpy(r->bands, bands, nb * sizeof *bands);
    r->n_bands = nb;
    return MRS_OK;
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

/* Inputs that are identical or proportional (or too few Welch segments)
 * leave no bin of the band with a usable estimate: refuse, naming them,
 * rather than hand on a result with nothing in it. */
static mrs_status check_band_valid(ident_work *w)
{
    const mrs_h1_result *h = w->r->h1;
    for (size_t k = 0; k < h->nf; k++)
        if (h->valid[k] && h->f[k] >= w->s.band_lo && h->f[k] <= w->s.band_hi)
            return MRS_OK;
    char names[512];
    size_t len = 0;
    names[0] = '\0';
    for (size_t b = 0; b < w->m && len + 1 < sizeof names; b++) {
        int nw = snprintf(names + len, sizeof names - len, "%s'%s'", b ? ", " : "",
                          w->s.inputs[b]);
        if (nw < 0)
            break;
        len += (size_t)nw;
    }
    char why[160];
    if (w->r->nsegments < w->m)
        snprintf(why, sizeof why, "%zu Welch segments are too few for %zu inputs",
                 w->r->nsegments, w->m);
    else
        snprintf(why, sizeof why, "are the inputs identical or proportional?");
    return mrs_error_set(w->err, MRS_ESINGULAR,
                         "%s: the input spectral matrix of %s is singular or ill-conditioned "
                         "(condition number above %g) at every frequency of %g-%g Hz: %s",
                         w->src, names, w->s.h1.cond_max, w->s.band_lo, w->s.band_hi, why);
}

/* ---- plausibility of the settings (warnings, the result stands) ---------------------- */

static void warn(ident_work *w, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void warn(ident_work *w, const char *fmt, ...)
{
    mrs_ident_result *r = w->r;
    if (r->n_warnings >= MRS_IDENT_MAX_WARNINGS)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->warnings[r->n_warnings++], sizeof r->warnings[0], fmt, ap);
    va_end(ap);
}

/* Relative disagreement that makes a given f0 suspect: the paper's hold
 * dips by 0.4 Hz at most (3 %), a wrong guess is off by far more. */
#define F0_TOLERANCE 0.05
/* A removal that takes less than this share of the inputs' power missed the
 * road tone, which dominates the damper forces (SPEC §5.4). */
#define REMOVAL_MIN_SHARE 0.10
/* Fewest Welch bins in the band for a usable |H| curve. */
#define BAND_MIN_BINS 16

static void check_f0(ident_work *w)
{
    const double f0 = w->r->f0, other = w->f0_check;
    if (w->f0_check_what && isfinite(f0) && isfinite(other) && other > 0.0 &&
        fabs(f0 - other) > F0_TOLERANCE * other)
        warn(w,
             "f0 = %.4g Hz disagrees with %s, which say %.4g Hz over the window: the road "
             "harmonics may not have been removed (--f0 exciter or --f0 spectrum estimate it)",
             f0, w->f0_check_what, other);
}

static void check_removal(ident_work *w)
{
    const mrs_ident_result *r = w->r;
    if (w->s.f0_source == MRS_F0_NONE || !r->psd_before || !r->h1 || !r->h1->psd_in)
        return;
    const size_t nf = r->h1->nf;
    double before = 0.0, after = 0.0;
    /* Above half the fundamental: the mean (DC, removed too) is no road tone. */
    for (size_t b = 0; b < w->m; b++)
        for (size_t k = 0; k < nf; k++) {
            if (r->h1->f[k] < 0.5 * r->f0)
                continue;
            before += r->psd_before[b * nf + k];
            after += r->h1->psd_in[b * nf + k];
        }
    if (before > 0.0 && after > (1.0 - REMOVAL_MIN_SHARE) * before)
        warn(w,
             "harmonic removal at f0 = %.4g Hz took only %.1f %% of the inputs' power away: "
             "is f0 the road's fundamental?",
             r->f0, 100.0 * (1.0 - after / before));
}

static void check_segments(ident_work *w)
{
    const mrs_ident_result *r = w->r;
    const double df = r->nperseg ? w->fs / (double)r->nperseg : INFINITY;
    const double bins = (w->s.band_hi - w->s.band_lo) / df;
    if (df > w->s.band_lo || bins < BAND_MIN_BINS)
        warn(w,
             "Welch segments of %zu samples resolve only %.3g Hz, %.0f bins in the band "
             "%g-%g Hz: lengthen the window (--window-length) or the segments "
             "(--nperseg)",
             r->nperseg, df, floor(bins), w->s.band_lo, w->s.band_hi);
}

/* ---- stage 8: peaks and minima of |H| of each path ----------------------------------------- */

/* Path j's peaks (sign +1) or minima (-1) from |H_j| over the usable bins. */
static void path_extrema(ident_work *w, size_t j, const double *absh, const unsigned char *use,
                         int sign)
{
    mrs_ident_result *r = w->r;
    const mrs_h1_result *h = r->h1;
    mrs_extremum e[MRS_IDENT_MAX_EXTREMA];
    size_t found = mrs_find_extrema(h->f, absh, use, h->nf, w->s.band_lo, w->s.band_hi, sign,
                                    w->s.peak_prominence_db, 0, MRS_EXTREMA_PROMINENT, e,
                                    MRS_IDENT_MAX_EXTREMA);
    size_t kept = found < MRS_IDENT_MAX_EXTREMA ? found : MRS_IDENT_MAX_EXTREMA;
    mrs_ident_extremum *out = sign > 0 ? r->peaks[j] : r->minima[j];
    for (size_t i = 0; i < kept; i++)
        out[i] = (mrs_ident_extremum){e[i].f, e[i].y, e[i].prominence_db};
    if (sign > 0)
        r->n_peaks[j] = kept;
    else
        r->n_minima[j] = kept;
}

/* In [band_lo, band_hi], at valid bins off the removed bands; the most
 * prominent ones, at their bins (no refinement). Path j = b·p + o, as H. */
static mrs_status find_peaks(ident_work *w)
{
    mrs_ident_result *r = w->r;
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf;
    unsigned char *use = mrs_malloc(nf ? nf : 1);
    double *absh = mrs_malloc((nf ? nf : 1) * sizeof *absh);
    mrs_status st = (!use || !absh) ? mrs_error_set(w->err, MRS_ENOMEM, "out of memory") : MRS_OK;
    /* use[k] = valid[k] && !mrs_ident_bin_removed(r, k), band by band
     * (the bins ascend in frequency) instead of every band for every bin */
    for (size_t k = 0; k < nf && !st; k++)
        use[k] = h->valid[k];
    for (size_t j = 0; j < r->n_bands && !st; j++) {
        const mrs_harmonic_band *b = &r->bands[j];
        if (b->k == 0) {
            if (nf)
                use[0] = 0;
            continue;
        }
        size_t lo = 0, hi = nf; /* first bin with f >= f_lo */
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (h->f[mid] < b->f_lo)
                lo = mid + 1;
            else
                hi = mid;
        }
        for (size_t k = lo; k < nf && h->f[k] <= b->f_hi; k++)
            use[k] = 0;
    }
    for (size_t j = 0; j < w->m * w->n_out && !st; j++) {
        for (size_t k = 0; k < nf; k++)
            absh[k] = cabs(h->H[j * nf + k]);
        path_extrema(w, j, absh, use, +1);
        path_extrema(w, j, absh, use, -1);
    }
    mrs_free(use);
    mrs_free(absh);
    return st;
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
        st = remove_harmonics(w);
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
        st = check_band_valid(w);
    if (!st)
        st = find_peaks(w);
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
    if (!st) {
        check_f0(w);
        check_removal(w);
        check_segments(w);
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
            compensation_check(w, b);
    if (w->fex_r || w->fex_l) {
        w->f0_exc = exciters_mean(w);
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
    j->st = filter_channels(j->w);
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

    st = plan_decimation(&w);
    if (!st)
        st = find_channels(&w);
    if (!st)
        st = choose_window(&w);
    if (!st) {
        plan_span(&w);
        st = start_result(&w);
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
