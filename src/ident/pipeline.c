/* The identification pipeline, SPEC §5 (paper sec. 3.4–4.2). */
#include "mrsusp/ident.h"
#include "mrsusp/core.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mrsusp/alloc.h"

void mrs_ident_settings_default(mrs_ident_settings *s)
{
    memset(s, 0, sizeof *s);
    s->inputs[0] = "F_mr_fr";
    s->inputs[1] = "F_mr_fl";
    s->n_inputs = 2;
    s->output = "a_sf";
    s->fs_target = 1000.0; /* SPEC §5.1 */
    s->aa_cutoff = 100.0;
    s->aa_order = 8;
    s->aa_zero_phase = 1;
    s->window_start = -1.0; /* SPEC §5.2: automatic */
    s->window_length = 48.0;
    s->spring_compensation = 1;
    s->f0_source = MRS_F0_FIXED;
    s->f0 = 11.9; /* SPEC §5.4 */
    s->band_halfwidth = 0.4;
    s->keep_dc = 0;
    s->maxlag = -1.0;
    mrs_welch_options_default(&s->welch);
    mrs_h1_options_default(&s->h1);
    s->band_lo = 1.0;
    s->band_hi = 25.0;
    s->peak_prominence_db = 3.0;
}

void mrs_ident_result_free(mrs_ident_result *r)
{
    if (!r)
        return;
    for (size_t b = 0; b < MRS_IDENT_MAX_INPUTS; b++)
        mrs_free(r->input_names[b]);
    mrs_free(r->output_name);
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

/* ---- helpers ------------------------------------------------------------ */

static mrs_status check_settings(const mrs_ident_settings *s, mrs_error *err)
{
    if (s->n_inputs < 1 || s->n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "identify needs 1 to %d inputs (got %zu)",
                             MRS_IDENT_MAX_INPUTS, s->n_inputs);
    for (size_t b = 0; b < s->n_inputs; b++) {
        if (!s->inputs[b] || !s->inputs[b][0])
            return mrs_error_set(err, MRS_EINVAL, "input %zu has no channel name", b + 1);
        for (size_t a = 0; a < b; a++)
            if (strcmp(s->inputs[a], s->inputs[b]) == 0)
                return mrs_error_set(err, MRS_EINVAL,
                                     "input '%s' is given twice: the input spectral matrix would "
                                     "be singular",
                                     s->inputs[b]);
    }
    if (!s->output || !s->output[0])
        return mrs_error_set(err, MRS_EINVAL, "no output channel name");
    if (!(s->fs_target > 0.0) || !isfinite(s->fs_target))
        return mrs_error_set(err, MRS_EINVAL, "target sample rate must be > 0 (got %g Hz)",
                             s->fs_target);
    if (s->aa_order < 1 || s->aa_order > MRS_BUTTER_MAX_ORDER)
        return mrs_error_set(err, MRS_EINVAL, "anti-alias filter order must be 1..%d (got %u)",
                             MRS_BUTTER_MAX_ORDER, s->aa_order);
    if (!isfinite(s->window_start) || !(s->window_length >= 0.0) || !isfinite(s->window_length))
        return mrs_error_set(err, MRS_EINVAL, "bad analysis window (start %g s, length %g s)",
                             s->window_start, s->window_length);
    if (s->f0_source == MRS_F0_FIXED && (!(s->f0 > 0.0) || !isfinite(s->f0)))
        return mrs_error_set(err, MRS_EINVAL, "road fundamental f0 must be > 0 (got %g Hz)", s->f0);
    if (!(s->band_halfwidth >= 0.0) || !isfinite(s->band_halfwidth))
        return mrs_error_set(err, MRS_EINVAL, "band half-width must be >= 0 (got %g Hz)",
                             s->band_halfwidth);
    if (!(s->band_lo >= 0.0) || !(s->band_hi > s->band_lo))
        return mrs_error_set(err, MRS_EINVAL, "bad peak-search band [%g, %g] Hz", s->band_lo,
                             s->band_hi);
    return MRS_OK;
}

/* The corner suffix of an input named F_mr_<corner>, or NULL. */
static const char *mr_corner(const char *name)
{
    return strncmp(name, "F_mr_", 5) == 0 && name[5] ? name + 5 : NULL;
}

static mrs_status corner_index(const char *corner, int *idx)
{
    *idx = mrs_corner_index(corner);
    return *idx < 0 ? MRS_ENOTFOUND : MRS_OK;
}

static mrs_status require_finite(const mrs_recording *rec, const char *name, const double **d,
                                 mrs_error *err)
{
    mrs_status st = mrs_recording_require(rec, name, d, err);
    if (st)
        return st;
    size_t n = mrs_recording_length(rec);
    for (size_t i = 0; i < n; i++)
        if (!isfinite((*d)[i])) {
            const char *src = mrs_recording_source(rec);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s%schannel '%s' has a non-finite value at sample %zu "
                                 "(t = %.6g s)",
                                 src ? src : "", src ? ": " : "", name, i,
                                 (double)i / mrs_recording_fs(rec));
        }
    return MRS_OK;
}

/* Decimate (or copy when q == 1) the samples x[a..b) of a channel and keep
 * the n output samples from @p off on: the window plus its margin. */
static mrs_status take_window(mrs_decimator *dec, const double *x, size_t a, size_t b,
                              double *work, size_t work_cap, size_t off, size_t n, double *out,
                              mrs_error *err)
{
    const double *src = x + a;
    if (dec) {
        size_t ny = 0;
        mrs_status st = mrs_decimator_execute(dec, x + a, b - a, work, work_cap, &ny, err);
        if (st)
            return st;
        src = work;
    }
    memcpy(out, src + off, n * sizeof *out);
    return MRS_OK;
}

/* Window start maximising exciter-frequency stability (SPEC §5.2): among the
 * windows where the exciters run (mean frequency above 1 Hz), the one with
 * the smallest standard deviation of the mean exciter frequency. */
static size_t stable_window(const double *f, size_t n_all, size_t n, double fs)
{
    if (n >= n_all)
        return 0;
    size_t step = (size_t)fmax(1.0, floor(fs * 0.1));
    double s1 = 0, s2 = 0;
    for (size_t i = 0; i < n; i++) {
        s1 += f[i];
        s2 += f[i] * f[i];
    }
    size_t best = (n_all - n) / 2;
    double best_sd = INFINITY;
    for (size_t i0 = 0;; ) {
        double mean = s1 / (double)n;
        double var = fmax(0.0, s2 / (double)n - mean * mean);
        if (mean > 1.0 && sqrt(var) < best_sd - 1e-12) {
            best_sd = sqrt(var);
            best = i0;
        }
        if (i0 + step + n > n_all)
            break;
        for (size_t k = 0; k < step; k++) {
            double a = f[i0 + k], b = f[i0 + n + k];
            s1 += b - a;
            s2 += b * b - a * a;
        }
        i0 += step;
    }
    return best;
}

/* Peaks (sign = +1) or minima (sign = -1) of 20 log10 |H| over the given
 * candidate bins, with their topographic prominence. */
static size_t find_extrema(const double *f, const double *absh, const size_t *cand, size_t nc,
                           int sign, double min_prom, mrs_ident_extremum *out, size_t max)
{
    size_t count = 0;
    for (size_t j = 1; j + 1 < nc; j++) {
        double l = sign * 20.0 * log10(absh[cand[j]]);
        double ll = sign * 20.0 * log10(absh[cand[j - 1]]);
        double lr = sign * 20.0 * log10(absh[cand[j + 1]]);
        if (!(l > ll && l >= lr))
            continue;
        double minl = l, minr = l;
        size_t a = j;
        while (a > 0) {
            a--;
            double v = sign * 20.0 * log10(absh[cand[a]]);
            if (v > l)
                break;
            if (v < minl)
                minl = v;
        }
        size_t b = j;
        while (b + 1 < nc) {
            b++;
            double v = sign * 20.0 * log10(absh[cand[b]]);
            if (v > l)
                break;
            if (v < minr)
                minr = v;
        }
        double prom = l - fmax(minl, minr);
        if (prom >= min_prom && isfinite(prom)) {
            if (count < max) {
                out[count++] = (mrs_ident_extremum){f[cand[j]], absh[cand[j]], prom};
            } else {
                /* Keep the most prominent ones. */
                size_t w = 0;
                for (size_t k = 1; k < max; k++)
                    if (out[k].prominence_db < out[w].prominence_db)
                        w = k;
                if (prom > out[w].prominence_db) {
                    memmove(&out[w], &out[w + 1], (max - w - 1) * sizeof *out);
                    out[max - 1] = (mrs_ident_extremum){f[cand[j]], absh[cand[j]], prom};
                }
            }
        }
    }
    return count;
}

static mrs_status correlations(const double *sig, size_t n, size_t m, mrs_xcorr *xc,
                               const mrs_ident_settings *s, double *corr, double *xmax,
                               long *xlag, mrs_error *err)
{
    for (size_t a = 0; a < m; a++) {
        corr[a * m + a] = xmax[a * m + a] = 1.0;
        xlag[a * m + a] = 0;
        for (size_t b = a + 1; b < m; b++) {
            double r;
            mrs_status st = mrs_pearson(sig + a * n, sig + b * n, n, &r, err);
            if (st == MRS_OK)
                st = mrs_xcorr_execute(xc, sig + a * n, sig + b * n, NULL, &xmax[a * m + b],
                                       &xlag[a * m + b], err);
            if (st)
                return mrs_error_prefix(err, "correlation of inputs '%s' and '%s': ",
                                        s->inputs[a], s->inputs[b]);
            corr[a * m + b] = corr[b * m + a] = r;
            xmax[b * m + a] = xmax[a * m + b];
            xlag[b * m + a] = -xlag[a * m + b];
        }
    }
    return MRS_OK;
}

/* ---- the pipeline --------------------------------------------------------- */

mrs_status mrs_identify(const mrs_recording *rec, const mrs_params *p_in,
                        const mrs_ident_settings *s_in, mrs_ident_result **out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!rec || !out)
        return mrs_error_set(err, MRS_EINVAL, "identify: NULL recording or result");
    *out = NULL;
    mrs_ident_settings s;
    if (s_in)
        s = *s_in;
    else
        mrs_ident_settings_default(&s);
    mrs_status st = check_settings(&s, err);
    if (st)
        return st;
    mrs_params pdef;
    if (!p_in) {
        mrs_params_default(&pdef);
        p_in = &pdef;
    }
    const size_t m = s.n_inputs;
    const size_t nch = m + 1;
    const double fs_in = mrs_recording_fs(rec);
    const size_t n_in = mrs_recording_length(rec);
    const char *src = mrs_recording_source(rec);
    if (!src)
        src = "recording";

    /* 1. Decimation factor. */
    unsigned q = 1;
    if (fs_in >= 1.5 * s.fs_target)
        q = (unsigned)lround(fs_in / s.fs_target);
    const double fs = fs_in / q;
    if (q >= 2 && !(s.aa_cutoff > 0.0 && s.aa_cutoff < fs / 2.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "anti-alias cut-off %g Hz must lie below the new Nyquist frequency "
                             "%g Hz (%g Hz / %u / 2)",
                             s.aa_cutoff, fs / 2.0, fs_in, q);

    /* Channels: for every input either one channel or F_sa + z_sa (step 3). */
    const double *in_main[MRS_IDENT_MAX_INPUTS] = {0}, *in_z[MRS_IDENT_MAX_INPUTS] = {0};
    const double *in_truth[MRS_IDENT_MAX_INPUTS] = {0};
    double k_sa[MRS_IDENT_MAX_INPUTS] = {0}, z_static[MRS_IDENT_MAX_INPUTS] = {0};
    int comp[MRS_IDENT_MAX_INPUTS] = {0};
    for (size_t b = 0; b < m; b++) {
        const char *corner = mr_corner(s.inputs[b]);
        char fsa[64], zsa[64];
        int ci;
        if (s.spring_compensation && corner && corner_index(corner, &ci) == MRS_OK) {
            snprintf(fsa, sizeof fsa, "F_sa_%s", corner);
            snprintf(zsa, sizeof zsa, "z_sa_%s", corner);
            if (mrs_recording_find(rec, fsa) >= 0 && mrs_recording_find(rec, zsa) >= 0) {
                comp[b] = 1;
                k_sa[b] = p_in->k_sa[ci];
                char key[64];
                snprintf(key, sizeof key, "z_sa_static_%s", corner);
                const char *zs = mrs_recording_meta(rec, key);
                if (zs)
                    z_static[b] = strtod(zs, NULL);
                if ((st = require_finite(rec, fsa, &in_main[b], err)) ||
                    (st = require_finite(rec, zsa, &in_z[b], err)))
                    return st;
                in_truth[b] = mrs_recording_get(rec, s.inputs[b]);
                continue;
            }
            if (mrs_recording_find(rec, s.inputs[b]) < 0)
                return mrs_error_set(err, MRS_ENOTFOUND,
                                     "%s: input '%s' needs channel '%s' itself, or '%s' and '%s' "
                                     "for spring compensation",
                                     src, s.inputs[b], s.inputs[b], fsa, zsa);
        }
        if ((st = require_finite(rec, s.inputs[b], &in_main[b], err)))
            return st;
    }
    const double *y_in;
    if ((st = require_finite(rec, s.output, &y_in, err)))
        return st;

    /* 2. Window, in samples at fs. */
    const size_t n_all = (n_in + q - 1) / q;
    size_t n = s.window_length > 0.0 ? (size_t)llround(s.window_length * fs) : n_all;
    if (n > n_all || n < 16)
        return mrs_error_set(err, MRS_ESHORT,
                             "%s: the analysis window of %g s (%zu samples at %g Hz) does not fit "
                             "in the record of %.6g s (%zu samples); give a shorter "
                             "--window-length",
                             src, s.window_length > 0 ? s.window_length : (double)n / fs, n, fs,
                             (double)n_in / fs_in, n_all);
    size_t i0;
    const double *fex_r = mrs_recording_get(rec, "f_exc_r");
    const double *fex_l = mrs_recording_get(rec, "f_exc_l");
    if (s.window_start >= 0.0) {
        i0 = (size_t)llround(s.window_start * fs);
        if (i0 + n > n_all)
            return mrs_error_set(err, MRS_ESHORT,
                                 "%s: window %g..%g s lies beyond the end of the record (%.6g s)",
                                 src, s.window_start, s.window_start + (double)n / fs,
                                 (double)n_in / fs_in);
    } else {
        i0 = (n_all - n) / 2;
        if (fex_r || fex_l) {
            double *fmean = mrs_malloc(n_all * sizeof *fmean);
            if (!fmean)
                return mrs_error_set(err, MRS_ENOMEM, "out of memory");
            for (size_t i = 0; i < n_all; i++) {
                size_t j = i * q;
                double a = fex_r ? fex_r[j] : fex_l[j], b = fex_l ? fex_l[j] : a;
                fmean[i] = 0.5 * (a + b);
            }
            i0 = stable_window(fmean, n_all, n, fs);
            mrs_free(fmean);
        }
    }

    mrs_ident_result *r = mrs_calloc(1, sizeof *r);
    if (!r)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    r->m = m;
    r->fs_in = fs_in;
    r->q = q;
    r->fs = fs;
    r->n = n;
    r->window_start = (double)i0 / fs;
    r->window_length = (double)n / fs;
    r->f0 = NAN;
    for (size_t b = 0; b < m; b++) {
        r->compensated[b] = comp[b];
        r->compensation_error[b] = NAN;
    }

    mrs_decimator *dec = NULL;
    double *work = NULL, *tmp = NULL, *truth = NULL;
    mrs_xcorr *xc = NULL;
    mrs_welch *w = NULL;
    mrs_harmrem *hr = NULL;
    st = MRS_OK;

    for (size_t b = 0; b < m && !st; b++)
        if (!(r->input_names[b] = mrs_strdup(s.inputs[b])))
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st && !(r->output_name = mrs_strdup(s.output)))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    /* Only the window and a margin on each side are filtered: the anti-alias
     * filter's impulse response has decayed far below rounding after the
     * margin (8th order, 100 Hz: < 1e-20 after 0.4 s), so the window equals
     * filtering the whole record, at a fraction of the cost. The margin is a
     * multiple of q so the decimated samples stay on the record's grid. */
    const size_t margin = q >= 2 ? q * (size_t)ceil(MRS_IDENT_FILTER_MARGIN_S * fs_in / q) : 0;
    const size_t a = i0 * q > margin ? i0 * q - margin : 0;
    const size_t b_end = (i0 + n) * q + margin < n_in ? (i0 + n) * q + margin : n_in;
    const size_t off = (i0 * q - a) / q, span = b_end - a;
    const size_t n_dec = (span + q - 1) / q;
    r->signal = st ? NULL : mrs_malloc(nch * n * sizeof *r->signal);
    tmp = st ? NULL : mrs_malloc(n * sizeof *tmp);
    if (!st && (!r->signal || !tmp))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu channels of %zu samples", nch, n);
    if (!st && q >= 2) {
        mrs_decimator_options dopt;
        mrs_decimator_options_default(&dopt);
        dopt.order = s.aa_order;
        dopt.zero_phase = s.aa_zero_phase;
        dec = mrs_decimator_create(fs_in, q, s.aa_cutoff, &dopt, err);
        work = mrs_malloc(n_dec * sizeof *work);
        if (!dec)
            st = err->code;
        else if (!work)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    for (size_t b = 0; b < m && !st && comp[b] && !truth; b++) {
        truth = mrs_malloc(span * sizeof *truth);
        if (!truth)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }

    double t0 = mrs_clock_seconds(), t1;
    /* 1.-3.: spring-compensate at the recording's rate (linear, so it commutes
     * with the filter: one channel to filter instead of two), decimate, window. */
    for (size_t b = 0; b < m && !st; b++) {
        double *x = r->signal + b * n;
        if (comp[b]) {
            for (size_t i = 0; i < span; i++) /* inverse of eq. 6 */
                truth[i] = in_main[b][a + i] + k_sa[b] * (in_z[b][a + i] + z_static[b]);
            st = take_window(dec, truth, 0, span, work, n_dec, off, n, x, err);
        } else {
            st = take_window(dec, in_main[b], a, b_end, work, n_dec, off, n, x, err);
        }
        if (!st && comp[b] && in_truth[b]) {
            /* Check against the simulator's true damper force, at the
             * recording's rate over the window (the filter is linear and the
             * same for both, so it need not run on the truth too). */
            const size_t w0 = i0 * q, w1 = (i0 + n) * q < n_in ? (i0 + n) * q : n_in;
            double mx = 0, mt = 0;
            for (size_t i = w0; i < w1; i++) {
                mx += truth[i - a];
                mt += in_truth[b][i];
            }
            mx /= (double)(w1 - w0);
            mt /= (double)(w1 - w0);
            double e2 = 0, t2 = 0;
            for (size_t i = w0; i < w1; i++) {
                double d = (truth[i - a] - mx) - (in_truth[b][i] - mt);
                e2 += d * d;
                t2 += (in_truth[b][i] - mt) * (in_truth[b][i] - mt);
            }
            if (t2 > 0)
                r->compensation_error[b] = sqrt(e2 / t2);
        }
        if (st)
            mrs_error_prefix(err, "%s: input '%s': ", src, s.inputs[b]);
    }
    if (!st) {
        st = take_window(dec, y_in, a, b_end, work, n_dec, off, n, r->signal + m * n, err);
        if (st)
            mrs_error_prefix(err, "%s: output '%s': ", src, s.output);
    }

    t1 = mrs_clock_seconds();
    r->time_filter = t1 - t0;
    t0 = t1;
    /* 5. Correlations before harmonic removal. */
    if (!st && m >= 2) {
        size_t maxlag = s.maxlag < 0 ? n - 1 : (size_t)fmin((double)(n - 1), s.maxlag * fs);
        xc = mrs_xcorr_create(n, maxlag, err);
        if (!xc)
            st = err->code;
        else
            st = correlations(r->signal, n, m, xc, &s, r->corr_before, r->xcorr_before,
                              r->xcorr_lag_before, err);
    }

    t1 = mrs_clock_seconds();
    r->time_correlation = t1 - t0;
    t0 = t1;
    /* 6. Welch object (one for both passes), PSDs before removal. */
    if (!st) {
        w = mrs_welch_create(n, fs, nch, &s.welch, err);
        if (!w) {
            st = err->code;
            mrs_error_prefix(err, "%s: window of %zu samples: ", src, n);
        }
    }
    if (!st) {
        size_t nf = mrs_welch_nfreq(w);
        r->psd_before = mrs_malloc(nch * nf * sizeof *r->psd_before);
        if (!r->psd_before)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t c = 0; c < nch && !st; c++) {
            st = mrs_welch_execute(w, c, r->signal + c * n, err);
            if (!st)
                st = mrs_welch_psd(w, c, r->psd_before + c * nf, err);
        }
    }

    t1 = mrs_clock_seconds();
    r->time_spectra = t1 - t0;
    t0 = t1;
    /* 4. Harmonic removal. */
    if (!st && s.f0_source != MRS_F0_NONE) {
        double f0 = s.f0;
        if (s.f0_source == MRS_F0_EXCITER) {
            if (!fex_r && !fex_l) {
                st = mrs_error_set(err, MRS_ENOTFOUND,
                                   "%s: --f0 exciter needs channel 'f_exc_r' or 'f_exc_l'", src);
            } else {
                double sum = 0;
                size_t cnt = 0;
                for (size_t i = i0 * q; i < (i0 + n) * q && i < n_in; i++) {
                    if (fex_r) {
                        sum += fex_r[i];
                        cnt++;
                    }
                    if (fex_l) {
                        sum += fex_l[i];
                        cnt++;
                    }
                }
                f0 = sum / (double)cnt;
            }
        } else if (s.f0_source == MRS_F0_SPECTRUM) {
            mrs_f0est *fe = mrs_f0est_create(n, fs, 8, err);
            if (!fe)
                st = err->code;
            else
                /* On the first input: the road tone dominates a damper force,
                 * while the acceleration may peak at a body resonance. */
                st = mrs_f0est_execute(fe, r->signal, 1.5, fmin(40.0, 0.45 * fs), 3, &f0, err);
            mrs_f0est_destroy(fe);
            if (st)
                mrs_error_prefix(err, "%s: estimating f0 from '%s': ", src, s.inputs[0]);
        }
        if (!st && !(f0 > fs / (double)n && f0 <= fs / 2.0))
            st = mrs_error_set(err, MRS_ERANGE, "%s: road fundamental f0 = %g Hz is outside "
                               "(%g, %g] Hz", src, f0, fs / (double)n, fs / 2.0);
        if (!st && !(s.band_halfwidth < f0 / 2.0))
            st = mrs_error_set(err, MRS_EINVAL, "band half-width %g Hz must be below f0/2 = %g Hz",
                               s.band_halfwidth, f0 / 2.0);
        if (!st) {
            r->f0 = f0;
            hr = mrs_harmrem_create(n, fs, err);
            if (!hr)
                st = err->code;
        }
        for (size_t c = 0; c < nch && !st; c++)
            st = mrs_harmrem_execute(hr, r->signal + c * n, r->signal + c * n, f0,
                                     s.band_halfwidth, s.keep_dc, err);
        if (!st) {
            size_t nb = 0;
            const mrs_harmonic_band *bands = mrs_harmrem_bands(hr, &nb);
            r->bands = mrs_malloc((nb ? nb : 1) * sizeof *r->bands);
            if (!r->bands)
                st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
            else {
                memcpy(r->bands, bands, nb * sizeof *bands);
                r->n_bands = nb;
            }
        }
    }

    t1 = mrs_clock_seconds();
    r->time_harmonic = t1 - t0;
    t0 = t1;
    /* 5. Correlations after. */
    if (!st && m >= 2)
        st = correlations(r->signal, n, m, xc, &s, r->corr_after, r->xcorr_after,
                          r->xcorr_lag_after, err);

    t1 = mrs_clock_seconds();
    r->time_correlation += t1 - t0;
    t0 = t1;
    /* 6.-7. Welch of the processed signals, H1 and multiple coherence. */
    for (size_t c = 0; c < nch && !st; c++) {
        st = mrs_welch_execute(w, c, r->signal + c * n, err);
        if (st)
            mrs_error_prefix(err, "%s: channel '%s': ", src, c < m ? s.inputs[c] : s.output);
    }
    if (!st) {
        size_t ins[MRS_IDENT_MAX_INPUTS], outc = m;
        for (size_t b = 0; b < m; b++)
            ins[b] = b;
        st = mrs_h1_estimate(w, ins, m, &outc, 1, &s.h1, &r->h1, err);
    }
    if (!st) {
        r->nperseg = mrs_welch_nperseg(w);
        r->noverlap = mrs_welch_noverlap(w);
        r->nfft = mrs_welch_nfft(w);
        r->nsegments = mrs_welch_nsegments(w);
    }

    /* 8. Peaks and minima of |H_b| in the band, off the removed bands. */
    if (!st) {
        size_t nf = r->h1->nf;
        size_t *cand = mrs_malloc(nf * sizeof *cand);
        double *absh = mrs_malloc(nf * sizeof *absh);
        if (!cand || !absh)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t b = 0; b < m && !st; b++) {
            size_t nc = 0;
            for (size_t k = 0; k < nf; k++) {
                absh[k] = cabs(r->h1->H[b * nf + k]);
                if (r->h1->valid[k] && absh[k] > 0 && r->h1->f[k] >= s.band_lo &&
                    r->h1->f[k] <= s.band_hi && !mrs_ident_bin_removed(r, k))
                    cand[nc++] = k;
            }
            r->n_peaks[b] = find_extrema(r->h1->f, absh, cand, nc, +1, s.peak_prominence_db,
                                         r->peaks[b], MRS_IDENT_MAX_EXTREMA);
            r->n_minima[b] = find_extrema(r->h1->f, absh, cand, nc, -1, s.peak_prominence_db,
                                          r->minima[b], MRS_IDENT_MAX_EXTREMA);
        }
        mrs_free(cand);
        mrs_free(absh);
    }

    r->time_spectra += mrs_clock_seconds() - t0;
    mrs_decimator_destroy(dec);
    mrs_xcorr_destroy(xc);
    mrs_welch_destroy(w);
    mrs_harmrem_destroy(hr);
    mrs_free(work);
    mrs_free(tmp);
    mrs_free(truth);
    if (st) {
        mrs_ident_result_free(r);
        return st;
    }
    *out = r;
    return MRS_OK;
}
