/* Settings of the identification pipeline (SPEC §5): the defaults and the
 * checks that need no recording. */
#include "mrsusp/ident.h"

#include <math.h>
#include <string.h>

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

size_t mrs_ident_settings_outputs(const mrs_ident_settings *s,
                                  const char *names[MRS_IDENT_MAX_OUTPUTS])
{
    if (s->n_outputs == 0) {
        names[0] = s->output;
        return s->output ? 1 : 0;
    }
    size_t p = s->n_outputs < MRS_IDENT_MAX_OUTPUTS ? s->n_outputs : MRS_IDENT_MAX_OUTPUTS;
    for (size_t o = 0; o < p; o++)
        names[o] = s->outputs[o];
    return p;
}

/* The outputs: `output` alone, or outputs[] (distinct non-empty names). */
static mrs_status check_outputs(const mrs_ident_settings *s, mrs_error *err)
{
    if (s->n_outputs == 0) {
        if (!s->output || !s->output[0])
            return mrs_error_set(err, MRS_EINVAL, "output: no output channel name");
        return MRS_OK;
    }
    if (s->n_outputs > MRS_IDENT_MAX_OUTPUTS)
        return mrs_error_set(err, MRS_EINVAL, "n_outputs = %zu: identify takes 1 to %d outputs",
                             s->n_outputs, MRS_IDENT_MAX_OUTPUTS);
    for (size_t o = 0; o < s->n_outputs; o++) {
        if (!s->outputs[o] || !s->outputs[o][0])
            return mrs_error_set(err, MRS_EINVAL, "outputs[%zu]: output %zu has no channel name",
                                 o, o + 1);
        for (size_t a = 0; a < o; a++)
            if (strcmp(s->outputs[a], s->outputs[o]) == 0)
                return mrs_error_set(err, MRS_EINVAL, "outputs[%zu]: output '%s' is given twice",
                                     o, s->outputs[o]);
    }
    return MRS_OK;
}

static mrs_status check_channels(const mrs_ident_settings *s, mrs_error *err)
{
    if (s->n_inputs < 1 || s->n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "n_inputs = %zu: identify needs 1 to %d inputs",
                             s->n_inputs, MRS_IDENT_MAX_INPUTS);
    for (size_t b = 0; b < s->n_inputs; b++) {
        if (!s->inputs[b] || !s->inputs[b][0])
            return mrs_error_set(err, MRS_EINVAL, "inputs[%zu]: input %zu has no channel name", b,
                                 b + 1);
        for (size_t a = 0; a < b; a++)
            if (strcmp(s->inputs[a], s->inputs[b]) == 0)
                return mrs_error_set(err, MRS_EINVAL,
                                     "inputs[%zu]: input '%s' is given twice: the input spectral "
                                     "matrix would be singular",
                                     b, s->inputs[b]);
    }
    return check_outputs(s, err);
}

static mrs_status check_processing(const mrs_ident_settings *s, mrs_error *err)
{
    if (!(s->fs_target > 0.0) || !isfinite(s->fs_target))
        return mrs_error_set(err, MRS_EINVAL,
                             "fs_target: target sample rate must be > 0 (got %g Hz)", s->fs_target);
    if (!(s->aa_cutoff > 0.0) || !isfinite(s->aa_cutoff))
        return mrs_error_set(err, MRS_EINVAL,
                             "aa_cutoff: anti-alias cut-off must be > 0 (got %g Hz)", s->aa_cutoff);
    if (s->aa_order < 1 || s->aa_order > MRS_BUTTER_MAX_ORDER)
        return mrs_error_set(err, MRS_EINVAL,
                             "aa_order: anti-alias filter order must be 1..%d (got %u)",
                             MRS_BUTTER_MAX_ORDER, s->aa_order);
    if (!isfinite(s->window_start))
        return mrs_error_set(err, MRS_EINVAL,
                             "window_start: bad analysis window start %g s (< 0: automatic)",
                             s->window_start);
    if (!(s->window_length >= 0.0) || !isfinite(s->window_length))
        return mrs_error_set(err, MRS_EINVAL,
                             "window_length: bad analysis window length %g s (0: the whole "
                             "recording)",
                             s->window_length);
    if ((unsigned)s->f0_source > MRS_F0_NONE)
        return mrs_error_set(err, MRS_EINVAL, "f0_source: unknown source %d", (int)s->f0_source);
    if (s->f0_source == MRS_F0_FIXED && (!(s->f0 > 0.0) || !isfinite(s->f0)))
        return mrs_error_set(err, MRS_EINVAL, "f0: road fundamental must be > 0 (got %g Hz)",
                             s->f0);
    if (!(s->band_halfwidth >= 0.0) || !isfinite(s->band_halfwidth))
        return mrs_error_set(err, MRS_EINVAL,
                             "band_halfwidth: band half-width must be >= 0 (got %g Hz)",
                             s->band_halfwidth);
    if (isnan(s->maxlag))
        return mrs_error_set(err, MRS_EINVAL,
                             "maxlag: largest cross-correlation lag is NaN (< 0: every lag)");
    return MRS_OK;
}

/* The Welch and H1 options that can be judged without the record length
 * (the rest is checked by mrs_welch_create on the window). */
static mrs_status check_spectra(const mrs_ident_settings *s, mrs_error *err)
{
    const mrs_welch_options *w = &s->welch;
    if ((unsigned)w->window > MRS_WINDOW_USER)
        return mrs_error_set(err, MRS_EINVAL, "welch.window: unknown window type %d",
                             (int)w->window);
    if (w->window == MRS_WINDOW_USER && !w->user_window)
        return mrs_error_set(err, MRS_EINVAL,
                             "welch.user_window: the window 'user' needs its array");
    if ((unsigned)w->sides > MRS_WELCH_TWOSIDED)
        return mrs_error_set(err, MRS_EINVAL, "welch.sides: unknown option %d", (int)w->sides);
    if ((unsigned)w->scaling > MRS_WELCH_SPECTRUM)
        return mrs_error_set(err, MRS_EINVAL, "welch.scaling: unknown option %d",
                             (int)w->scaling);
    if (w->nperseg == 1)
        return mrs_error_set(err, MRS_EINVAL,
                             "welch.nperseg = 1: the segment length must be >= 2 (0: automatic)");
    if (w->nperseg >= 2 && w->noverlap >= 0 && (size_t)w->noverlap >= w->nperseg)
        return mrs_error_set(err, MRS_EINVAL,
                             "welch.noverlap = %ld must be below the segment length "
                             "welch.nperseg = %zu",
                             w->noverlap, w->nperseg);
    if (w->nperseg >= 2 && w->nfft != 0 && w->nfft < w->nperseg)
        return mrs_error_set(err, MRS_EINVAL,
                             "welch.nfft = %zu is smaller than the segment length welch.nperseg "
                             "= %zu",
                             w->nfft, w->nperseg);
    if (w->nfft == 1)
        return mrs_error_set(err, MRS_EINVAL, "welch.nfft = 1: the FFT length must be >= 2 (0: "
                                              "automatic)");
    if (!(s->h1.cond_max >= 1.0) || !isfinite(s->h1.cond_max))
        return mrs_error_set(err, MRS_EINVAL,
                             "h1.cond_max: condition-number limit must be finite and >= 1 (got "
                             "%g)",
                             s->h1.cond_max);
    if (!(s->band_lo >= 0.0) || !(s->band_hi > s->band_lo) || !isfinite(s->band_hi))
        return mrs_error_set(err, MRS_EINVAL,
                             "band_lo, band_hi: bad peak-search band [%g, %g] Hz (need 0 <= lo < "
                             "hi)",
                             s->band_lo, s->band_hi);
    if (!(s->peak_prominence_db >= 0.0) || !isfinite(s->peak_prominence_db))
        return mrs_error_set(err, MRS_EINVAL,
                             "peak_prominence_db: smallest prominence must be >= 0 (got %g dB)",
                             s->peak_prominence_db);
    return MRS_OK;
}

mrs_status mrs_ident_settings_validate(const mrs_ident_settings *s, mrs_error *err)
{
    if (!s)
        return mrs_error_set(err, MRS_EINVAL, "identification settings: NULL");
    mrs_status st = check_channels(s, err);
    if (!st)
        st = check_processing(s, err);
    if (!st)
        st = check_spectra(s, err);
    return st;
}
