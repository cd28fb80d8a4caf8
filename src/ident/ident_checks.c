/* The identification's checks (SPEC §5): a band with no usable bin, the
 * plausibility warnings, and stage 8, the peaks and minima of |H|. */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/ident.h"
#include "dsp/dsp_internal.h"
#include "ident_work.h"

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
mrs_status mrs_ident_find_peaks(ident_work *w)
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

