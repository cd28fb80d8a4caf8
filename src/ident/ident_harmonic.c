/* Stage 4 of the identification (SPEC §5.4): the road fundamental f0 and
 * the removal of its harmonics. */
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

/* ---- stage 4: harmonic removal ----------------------------------------------------------- */

/* Mean of the exciter-frequency channels over the window. */
/* The mean over the window at the recording's rate, right then left at each
 * sample (the order of the sum). Needs one of the two channels. */
double mrs_ident_exciters_mean(const ident_work *w)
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
    *f0 = w->have_f0_exc ? w->f0_exc : mrs_ident_exciters_mean(w); /* make_objects may have */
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
    if (!(*f0 > fs / (double)w->n && *f0 <= fs / 2.0)) {
        /* The range follows from the rate, which follows from the file (a
         * time column in ms makes it 1000 times too low): say which. */
        char rate[160];
        return mrs_error_set(w->err, MRS_ERANGE,
                             "%s: road fundamental f0 = %g Hz is outside (%g, %g] Hz, the "
                             "frequencies a window of %zu samples at %s resolves%s",
                             w->src, *f0, fs / (double)w->n, fs / 2.0, w->n,
                             mrs_ident_rate_text(w, rate, sizeof rate),
                             *f0 > fs / 2.0 ? " (is the recording's time in seconds? --f0 none "
                                              "skips the harmonic removal)"
                                            : "");
    }
    if (!(s->band_halfwidth < *f0 / 2.0))
        return mrs_error_set(w->err, MRS_EINVAL,
                             "band half-width %g Hz must be below f0/2 = %g Hz",
                             s->band_halfwidth, *f0 / 2.0);
    return MRS_OK;
}

mrs_status mrs_ident_remove_harmonics(ident_work *w)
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

