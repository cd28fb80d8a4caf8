/* Stages 1-3 of the identification (SPEC §5.1-5.3): the decimation plan,
 * the channels and their compensation, the window, and the filtering into
 * the result's signals. */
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

/* ---- stage 1: anti-alias and decimation (plan) ---------------------------------- */

mrs_status mrs_ident_plan_decimation(ident_work *w)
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

const char *mrs_ident_rate_text(const ident_work *w, char *buf, size_t size)
{
    if (w->q >= 2)
        snprintf(buf, size, "the recording's sample rate %g Hz (decimated to %g Hz)", w->fs_in,
                 w->fs);
    else
        snprintf(buf, size, "the recording's sample rate %g Hz", w->fs_in);
    return buf;
}

const char *mrs_ident_channel_name(const ident_work *w, size_t c)
{
    return c < w->m ? w->s.inputs[c] : w->outputs[c - w->m];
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

mrs_status mrs_ident_find_channels(ident_work *w)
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

mrs_status mrs_ident_choose_window(ident_work *w)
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
void mrs_ident_plan_span(ident_work *w)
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

mrs_status mrs_ident_start_result(ident_work *w)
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
void mrs_ident_compensation_check(ident_work *w, size_t b)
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

/* Largest |value| a channel may hold in the window. H1 and the coherence
 * multiply two spectra (S_aa S_bb, |S_aY|^2; Pearson's sxx syy in stage 5),
 * each a mean square of the samples, so fourth powers of the values appear:
 * with |x| <= 1e70 and up to 1e9 samples those products stay below 1e298 <
 * DBL_MAX (spectral densities at fs >= 1 Hz). No sensor reads 1e70 in any
 * unit: a larger value is an outlier (a corrupt sample) that would turn the
 * spectra into Inf and the coherence into NaN. Rates far below 1 Hz can still
 * overflow: mrs_ident_check_spectra_finite catches that. */
#define MAX_ABS_VALUE 1e70

mrs_status mrs_ident_overflow_error(ident_work *w, size_t c, const char *what)
{
    /* The channel as read (compensated inputs as their sum), over the span
     * the filter read: an outlier in the margin rings into the window. */
    const int comp = c < w->m && w->comp[c];
    const double *x = c < w->m ? w->in_main[c] : w->y_in[c - w->m];
    const double *z = comp ? w->in_z[c] : NULL;
    const double k = comp ? w->k_sa[c] : 0.0, z0 = comp ? w->z_static[c] : 0.0;
    double big = -1.0, val = 0.0;
    size_t at = w->a;
    for (size_t i = w->a; i < w->b_end; i++) {
        double v = z ? x[i] + k * (z[i] + z0) : x[i];
        double av = isfinite(v) ? fabs(v) : INFINITY;
        if (av > big) {
            big = av;
            val = v;
            at = i;
        }
    }
    return mrs_error_set(w->err, MRS_ENUMERIC,
                         "%s: %s '%s' has an outlier of %.6g at t = %.6g s: its values overflow "
                         "the spectra (%s)",
                         w->src, c < w->m ? "input" : "output", mrs_ident_channel_name(w, c),
                         val, (double)at / w->fs_in, what);
}

/* Channel c of the filtered window: finite and below MAX_ABS_VALUE, else
 * refused as an overflow; then not constant. A constant input makes the
 * input spectral matrix singular at every bin, a constant output leaves
 * nothing to identify (H = 0, the coherence 0/0): refused by name (the
 * zero-variance rule of mrs_pearson, dsp.h, on the values scaled by their
 * largest, so that no square overflows). */
static mrs_status check_channel(ident_work *w, size_t c)
{
    const double *x = w->r->signal + c * w->n;
    double mean = 0.0, amax = 0.0, s = 0.0;
    for (size_t i = 0; i < w->n; i++) {
        if (!isfinite(x[i]) || fabs(x[i]) > MAX_ABS_VALUE) {
            char what[96];
            snprintf(what, sizeof what, "|values| above %g make its spectra's products overflow",
                     MAX_ABS_VALUE);
            return mrs_ident_overflow_error(w, c, what);
        }
        amax = fmax(amax, fabs(x[i]));
    }
    if (amax > 0.0) {
        for (size_t i = 0; i < w->n; i++)
            mean += x[i] / amax;
        mean /= (double)w->n;
        for (size_t i = 0; i < w->n; i++)
            s += (x[i] / amax - mean) * (x[i] / amax - mean);
    }
    const double tiny = 16.0 * DBL_EPSILON; /* relative to amax */
    if (s > (double)w->n * tiny * tiny && s > 0.0)
        return MRS_OK;
    const double t0 = w->r->window_start, t1 = t0 + w->r->window_length;
    if (c < w->m)
        return mrs_error_set(w->err, MRS_ESINGULAR,
                             "%s: input '%s' is constant over the analysis window %.6g..%.6g s: "
                             "the input spectral matrix would be singular at every frequency",
                             w->src, w->s.inputs[c], t0, t1);
    return mrs_error_set(w->err, MRS_ESINGULAR,
                         "%s: output '%s' is constant (%.6g) over the analysis window %.6g..%.6g "
                         "s: H and the coherence would be 0 at every frequency (a dead sensor?)",
                         w->src, w->outputs[c - w->m], x[0], t0, t1);
}

/* Stages 1-3: filter, decimate and window all channels together
 * (mrs_decimator_execute_multi: the channels share the recursion's
 * latency), or copy the window when q == 1. */
mrs_status mrs_ident_filter_channels(ident_work *w)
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
    for (size_t c = 0; c < nch && !st; c++)
        st = check_channel(w, c);
    return st;
}
