/* The identification's checks (SPEC §5): a band with no usable bin, the
 * plausibility warnings, and stage 8, the peaks and minima of |H|. */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/ident.h"
#include "dsp/dsp_internal.h"
#include "ident_bins.h"
#include "ident_work.h"

/* A band at or above the Nyquist frequency has no bin: refused here, by the
 * rate, rather than later as "singular at every frequency" (a time column
 * in ms makes the rate 1000 times too low). */
mrs_status mrs_ident_check_band_rate(ident_work *w)
{
    const double nyq = w->fs / 2.0;
    if (w->s.band_lo < nyq)
        return MRS_OK;
    char rate[160];
    return mrs_error_set(w->err, MRS_ERANGE,
                         "%s: the peak-search band %g-%g Hz lies at or above the Nyquist "
                         "frequency %g Hz of %s: no frequency of it can be analysed (is the "
                         "recording's time in seconds? --band chooses the band)",
                         w->src, w->s.band_lo, w->s.band_hi, nyq,
                         mrs_ident_rate_text(w, rate, sizeof rate));
}

/* ---- nothing non-finite leaves the pipeline ------------------------------------------- */

/* The channel with the largest PSD at bin k (after removal) among the
 * inputs, and output o unless o is SIZE_MAX: the one whose magnitude made
 * H, the coherence or the condition number overflow. */
static size_t largest_at(const ident_work *w, size_t o, size_t k)
{
    const mrs_h1_result *h = w->r->h1;
    const size_t nf = h->nf;
    size_t best = 0;
    double big = h->psd_in[k];
    for (size_t b = 1; b < w->m; b++)
        if (!(h->psd_in[b * nf + k] <= big)) { /* NaN or larger */
            big = h->psd_in[b * nf + k];
            best = b;
        }
    if (o != SIZE_MAX && !(h->psd_out[o * nf + k] <= big))
        best = w->m + o;
    return best;
}

static mrs_status psd_finite(ident_work *w, size_t c, const double *psd, const char *which)
{
    const mrs_h1_result *h = w->r->h1;
    for (size_t k = 0; k < h->nf; k++)
        if (!isfinite(psd[k])) {
            char what[160];
            snprintf(what, sizeof what, "its PSD %s is %g at %g Hz", which, psd[k], h->f[k]);
            return mrs_ident_overflow_error(w, c, what);
        }
    return MRS_OK;
}

/* The spectra are sums of squares and H1 and the coherence products of two
 * of them: a channel far above its unit's range overflows them into Inf and
 * then NaN (SPEC §5.6-5.7). check_channel (ident_window.c) bounds the values
 * beforehand; this is the guarantee, cheap beside the spectra. */
mrs_status mrs_ident_check_spectra_finite(ident_work *w)
{
    const mrs_ident_result *r = w->r;
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf, m = w->m, p = w->n_out;
    mrs_status st = MRS_OK;
    for (size_t c = 0; c < w->nch && !st && r->psd_before; c++)
        st = psd_finite(w, c, r->psd_before + c * nf, "before harmonic removal");
    for (size_t b = 0; b < m && !st; b++)
        st = psd_finite(w, b, h->psd_in + b * nf, "after harmonic removal");
    for (size_t o = 0; o < p && !st; o++)
        st = psd_finite(w, m + o, h->psd_out + o * nf, "after harmonic removal");
    if (st)
        return st;
    char what[200];
    for (size_t k = 0; k < nf; k++) {
        if (isnan(h->cond[k])) { /* +Inf flags a singular bin (valid = 0) */
            snprintf(what, sizeof what, "the condition number of the input spectral matrix is "
                                        "NaN at %g Hz",
                     h->f[k]);
            return mrs_ident_overflow_error(w, largest_at(w, SIZE_MAX, k), what);
        }
        for (size_t o = 0; o < p; o++) {
            for (size_t b = 0; b < m; b++) {
                double complex v = h->H[(b * p + o) * nf + k];
                if (!isfinite(creal(v)) || !isfinite(cimag(v))) {
                    snprintf(what, sizeof what, "H from '%s' to '%s' is not finite at %g Hz",
                             w->s.inputs[b], w->outputs[o], h->f[k]);
                    return mrs_ident_overflow_error(w, largest_at(w, o, k), what);
                }
            }
            if (!isfinite(h->coherence[o * nf + k])) {
                snprintf(what, sizeof what, "the coherence of '%s' is %g at %g Hz",
                         w->outputs[o], h->coherence[o * nf + k], h->f[k]);
                return mrs_ident_overflow_error(w, largest_at(w, o, k), what);
            }
        }
    }
    return MRS_OK;
}

/* Input c's largest |value| in the processed window. */
static double window_peak(const ident_work *w, size_t c)
{
    const double *x = w->r->signal + c * w->n;
    double big = 0.0;
    for (size_t i = 0; i < w->n; i++)
        if (!(fabs(x[i]) <= big))
            big = fabs(x[i]);
    return big;
}

mrs_status mrs_ident_check_correlations_finite(ident_work *w)
{
    const mrs_ident_result *r = w->r;
    const size_t m = w->m;
    for (size_t a = 0; a < m; a++)
        for (size_t b = a + 1; b < m; b++) {
            const size_t i = a * m + b;
            if (isfinite(r->corr_before[i]) && isfinite(r->corr_after[i]) &&
                isfinite(r->xcorr_before[i]) && isfinite(r->xcorr_after[i]))
                continue;
            char what[200];
            snprintf(what, sizeof what, "the correlation of inputs '%s' and '%s' is not finite",
                     w->s.inputs[a], w->s.inputs[b]);
            return mrs_ident_overflow_error(w, window_peak(w, b) > window_peak(w, a) ? b : a,
                                            what);
        }
    return MRS_OK;
}

/* Inputs that are identical or proportional (or too few Welch segments)
 * leave no bin of the band with a usable estimate: refuse, naming them,
 * rather than hand on a result with nothing in it. */
mrs_status mrs_ident_check_band_valid(ident_work *w)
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
    /* The inputs' largest PSDs over the band: one far above another (an
     * outlier in it, a unit off by orders) makes S ill-conditioned too. */
    size_t big = 0, small = 0;
    double pmax[MRS_IDENT_MAX_INPUTS] = {0};
    for (size_t b = 0; b < w->m; b++) {
        for (size_t k = 0; k < h->nf; k++)
            if (h->f[k] >= w->s.band_lo && h->f[k] <= w->s.band_hi &&
                h->psd_in[b * h->nf + k] > pmax[b])
                pmax[b] = h->psd_in[b * h->nf + k];
        big = pmax[b] > pmax[big] ? b : big;
        small = pmax[b] < pmax[small] ? b : small;
    }
    char why[400];
    if (w->r->nsegments < w->m)
        snprintf(why, sizeof why, "%zu Welch segments are too few for %zu inputs",
                 w->r->nsegments, w->m);
    else if (pmax[small] > 0.0 && pmax[big] / pmax[small] > w->s.h1.cond_max)
        snprintf(why, sizeof why,
                 "the PSD of input '%s' reaches %.3g times that of '%s' (an outlier in '%s', "
                 "or a unit off by orders of magnitude?)",
                 w->s.inputs[big], pmax[big] / pmax[small], w->s.inputs[small],
                 w->s.inputs[big]);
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

void mrs_ident_check_f0(ident_work *w)
{
    const double f0 = w->r->f0, other = w->f0_check;
    if (w->f0_check_what && isfinite(f0) && isfinite(other) && other > 0.0 &&
        fabs(f0 - other) > F0_TOLERANCE * other)
        warn(w,
             "f0 = %.4g Hz disagrees with %s, which say %.4g Hz over the window: the road "
             "harmonics may not have been removed (--f0 exciter or --f0 spectrum estimate it)",
             f0, w->f0_check_what, other);
}

void mrs_ident_check_removal(ident_work *w)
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

void mrs_ident_check_segments(ident_work *w)
{
    const mrs_ident_result *r = w->r;
    const double df = r->nperseg ? w->fs / (double)r->nperseg : INFINITY;
    /* the part of the band below the Nyquist frequency (check_band_nyquist) */
    const double hi = fmin(w->s.band_hi, w->fs / 2.0);
    const double bins = (hi - w->s.band_lo) / df;
    if (df > w->s.band_lo || bins < BAND_MIN_BINS)
        warn(w,
             "Welch segments of %zu samples resolve only %.3g Hz, %.0f bins in the band "
             "%g-%g Hz: lengthen the window (--window-length) or the segments "
             "(--nperseg)",
             r->nperseg, df, floor(bins), w->s.band_lo, hi);
}

/* Only band_hi above the Nyquist frequency (band_lo above it is refused,
 * mrs_ident_check_band_rate): the result stands for the part below it. */
void mrs_ident_check_band_nyquist(ident_work *w)
{
    const double nyq = w->fs / 2.0;
    if (!(w->s.band_hi > nyq))
        return;
    char rate[160];
    warn(w,
         "the band %g-%g Hz reaches above the Nyquist frequency %g Hz of %s: peaks and "
         "statistics cover %g-%g Hz only (is the recording's time in seconds?)",
         w->s.band_lo, w->s.band_hi, nyq, mrs_ident_rate_text(w, rate, sizeof rate),
         w->s.band_lo, nyq);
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

/* The bins off the removed bands, band by band (the bins ascend in
 * frequency) instead of every band for every bin. */
static void clear_removed(const mrs_ident_result *r, unsigned char *use)
{
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf;
    for (size_t j = 0; j < r->n_bands; j++) {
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
}

mrs_status mrs_ident_path_bins(const mrs_ident_result *r, const mrs_ident_settings *s, size_t j,
                               unsigned char *use, mrs_error *err)
{
    if (!r || !r->h1 || !s || !use)
        return mrs_error_set(err, MRS_EINVAL, "path bins: NULL %s",
                             !r || !r->h1 ? "result" : !s ? "settings" : "bin mask");
    if (j >= r->m * r->p)
        return mrs_error_set(err, MRS_EINVAL, "path bins: path %zu out of range (%zu paths)", j,
                             r->m * r->p);
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf, b = j / r->p, o = j % r->p;
    const double *psd = h->psd_in + b * nf, *coh = h->coherence + o * nf;
    for (size_t k = 0; k < nf; k++)
        use[k] = h->valid[k] && h->f[k] >= s->band_lo && h->f[k] <= s->band_hi;
    clear_removed(r, use);
    double pmax = 0.0;
    for (size_t k = 0; k < nf; k++)
        if (use[k] && psd[k] > pmax)
            pmax = psd[k];
    /* Input b unexcited, or the output not explained by the inputs: |H_j|
     * there is noise (ident_bins.h). */
    const double floor_in = pmax * pow(10.0, -MRS_IDENT_PEAK_MIN_INPUT_DB / 10.0);
    for (size_t k = 0; k < nf; k++)
        if (use[k] && (psd[k] < floor_in || !(coh[k] >= MRS_IDENT_PEAK_MIN_COHERENCE)))
            use[k] = 0;
    return MRS_OK;
}

/* At the bins of mrs_ident_path_bins; the most prominent ones, at their
 * bins (no refinement). Path j = b·p + o, as H. */
mrs_status mrs_ident_find_peaks(ident_work *w)
{
    mrs_ident_result *r = w->r;
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf;
    unsigned char *use = mrs_malloc(nf ? nf : 1);
    double *absh = mrs_malloc((nf ? nf : 1) * sizeof *absh);
    mrs_status st = (!use || !absh) ? mrs_error_set(w->err, MRS_ENOMEM, "out of memory") : MRS_OK;
    for (size_t j = 0; j < w->m * w->n_out && !st; j++) {
        st = mrs_ident_path_bins(r, &w->s, j, use, w->err);
        if (st)
            break;
        for (size_t k = 0; k < nf; k++)
            absh[k] = cabs(h->H[j * nf + k]);
        path_extrema(w, j, absh, use, +1);
        path_extrema(w, j, absh, use, -1);
    }
    mrs_free(use);
    mrs_free(absh);
    return st;
}
