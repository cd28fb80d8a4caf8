/* Files and figures of an identification (SPEC §5.8, §11). */
#include "mrsusp/frf.h"
#include "mrsusp/core.h"

#include <cjson/cJSON.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "ident/ident_bins.h"


static const char *f0_source_name(mrs_f0_source s)
{
    switch (s) {
    case MRS_F0_FIXED: return "fixed";
    case MRS_F0_EXCITER: return "exciter";
    case MRS_F0_SPECTRUM: return "spectrum";
    case MRS_F0_NONE: return "none";
    }
    return "?";
}

static const char *window_name(mrs_window_type w)
{
    switch (w) {
    case MRS_WINDOW_HAMMING: return "hamming";
    case MRS_WINDOW_HANN: return "hann";
    case MRS_WINDOW_HANN_PERIODIC: return "hann-periodic";
    case MRS_WINDOW_RECTANGULAR: return "rectangular";
    case MRS_WINDOW_USER: return "user";
    }
    return "?";
}

/* ---- channels, paths and units --------------------------------------------- */

/* The name of path j = b·p + o in files (frf.h): the input's name with one
 * output, else `input_to_output`, as frf.csv's columns. */
static void path_key(const mrs_ident_result *r, size_t j, char *buf, size_t cap)
{
    size_t b = j / r->p, o = j % r->p;
    if (r->p == 1)
        snprintf(buf, cap, "%s", r->input_names[b]);
    else
        snprintf(buf, cap, "%s_to_%s", r->input_names[b], r->output_names[o]);
}

/* A unit as a factor of a compound unit: in parentheses when it is one
 * itself ("(m/s^2)"). */
static void unit_factor(const char *u, char *buf, size_t cap)
{
    if (strpbrk(u, "/ *^"))
        snprintf(buf, cap, "(%s)", u);
    else
        snprintf(buf, cap, "%s", u);
}

/* The unit of H of output o to input b ("(m/s^2)/N"), "" when either
 * channel's unit is unknown: a figure then states none. */
static void h_unit(const mrs_ident_result *r, size_t o, size_t b, char *buf, size_t cap)
{
    const char *y = r->output_units[o], *x = r->input_units[b];
    char fy[80], fx[80];
    buf[0] = '\0';
    if (!y[0] || !x[0])
        return;
    unit_factor(y, fy, sizeof fy);
    unit_factor(x, fx, sizeof fx);
    snprintf(buf, cap, "%s/%s", fy, fx);
}

/* The unit of a PSD of a channel in @p u ("N^2/Hz"; "N^2" for power
 * spectra), "" when unknown. */
static void psd_unit(const char *u, const mrs_ident_settings *s, char *buf, size_t cap)
{
    char f[80];
    buf[0] = '\0';
    if (!u[0])
        return;
    unit_factor(u, f, sizeof f);
    snprintf(buf, cap, "%s^2%s", f, s->welch.scaling == MRS_WELCH_DENSITY ? "/Hz" : "");
}

/* "label [unit]", or the label alone when the unit is unknown. */
static void with_unit(const char *label, const char *unit, char *buf, size_t cap)
{
    if (unit[0])
        snprintf(buf, cap, "%s [%s]", label, unit);
    else
        snprintf(buf, cap, "%s", label);
}

/* "a, b, c" of @p n names (cut with "..." when it would not fit). */
static void name_list(char *const *names, size_t n, char *buf, size_t cap)
{
    size_t len = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < n; i++) {
        int w = snprintf(buf + len, cap - len, "%s%s", i ? ", " : "", names[i]);
        if (w < 0 || (size_t)w >= cap - len) {
            if (cap > 4)
                snprintf(buf + (len < cap - 4 ? len : cap - 4), 4, "...");
            return;
        }
        len += (size_t)w;
    }
}

/* The unit every channel of @p units shares, or "" (none, or they differ). */
static const char *common_unit(char *const *units, size_t n)
{
    for (size_t i = 1; i < n; i++)
        if (strcmp(units[i], units[0]) != 0)
            return "";
    return n ? units[0] : "";
}

/* ---- summary.json ---------------------------------------------------------- */

static cJSON *extrema_json(const mrs_ident_extremum *e, size_t n)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < n; i++) {
        cJSON *o = cJSON_CreateObject();
        if (!o)
            break;
        cJSON_AddNumberToObject(o, "f_hz", e[i].f);
        cJSON_AddNumberToObject(o, "abs_h", e[i].abs_h);
        cJSON_AddNumberToObject(o, "prominence_db", e[i].prominence_db);
        cJSON_AddItemToArray(a, o);
    }
    return a;
}

static cJSON *corr_json(const mrs_ident_result *r, const double *c, const double *x,
                        const long *lag)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    size_t m = r->m;
    if (m == 2) {
        mrs_json_add_number(o, "coefficient", c[1], NULL);
        mrs_json_add_number(o, "max_normalised_xcorr", x[1], NULL);
        mrs_json_add_number(o, "max_normalised_xcorr_lag_s", (double)lag[1] / r->fs, NULL);
    } else {
        cJSON *cc = cJSON_AddArrayToObject(o, "coefficient");
        cJSON *xx = cJSON_AddArrayToObject(o, "max_normalised_xcorr");
        for (size_t a = 0; a < m && cc && xx; a++) {
            cJSON *rc = cJSON_CreateArray(), *rx = cJSON_CreateArray();
            for (size_t b = 0; b < m && rc && rx; b++) {
                cJSON_AddItemToArray(rc, cJSON_CreateNumber(c[a * m + b]));
                cJSON_AddItemToArray(rx, cJSON_CreateNumber(x[a * m + b]));
            }
            cJSON_AddItemToArray(cc, rc);
            cJSON_AddItemToArray(xx, rx);
        }
    }
    return o;
}

/* Provenance: version, command, source and the recording's metadata. */
static void summary_provenance(cJSON *root, const mrs_recording *rec, const char *command)
{
    cJSON_AddStringToObject(root, "mrsusp_version", mrs_version());
    if (command)
        cJSON_AddStringToObject(root, "command", command);
    if (rec && mrs_recording_source(rec))
        cJSON_AddStringToObject(root, "source", mrs_recording_source(rec));
    if (rec) {
        cJSON *md = cJSON_AddObjectToObject(root, "recording_metadata");
        for (size_t k = 0; md && k < mrs_recording_meta_count(rec); k++)
            cJSON_AddStringToObject(md, mrs_recording_meta_key(rec, k),
                                    mrs_recording_meta_value(rec, k));
    }
}

/* The inputs and outputs (`output` with one, `outputs` with several, as
 * frf.csv) and their units as the recording states them (null: unknown). */
static void summary_channels(cJSON *root, const mrs_ident_result *r)
{
    cJSON *ins = cJSON_AddArrayToObject(root, "inputs");
    for (size_t b = 0; ins && b < r->m; b++)
        cJSON_AddItemToArray(ins, cJSON_CreateString(r->input_names[b]));
    if (r->p == 1) {
        cJSON_AddStringToObject(root, "output", r->output_names[0]);
    } else {
        cJSON *outs = cJSON_AddArrayToObject(root, "outputs");
        for (size_t o = 0; outs && o < r->p; o++)
            cJSON_AddItemToArray(outs, cJSON_CreateString(r->output_names[o]));
    }
    cJSON *units = cJSON_AddObjectToObject(root, "units");
    for (size_t c = 0; units && c < r->m + r->p; c++) {
        const char *name = c < r->m ? r->input_names[c] : r->output_names[c - r->m];
        const char *unit = c < r->m ? r->input_units[c] : r->output_units[c - r->m];
        if (cJSON_GetObjectItemCaseSensitive(units, name))
            continue; /* an output that is also an input */
        cJSON_AddItemToObject(units, name,
                              unit[0] ? cJSON_CreateString(unit) : cJSON_CreateNull());
    }
}

/* Stages 1-4 as applied (SPEC §5.1-5.4). */
static void summary_processing(cJSON *root, const mrs_ident_result *r,
                               const mrs_ident_settings *s)
{
    cJSON *pr = cJSON_AddObjectToObject(root, "processing");
    if (!pr)
        return;
    mrs_json_add_number(pr, "fs_in_hz", r->fs_in, NULL);
    mrs_json_add_number(pr, "decimation_factor", r->q, NULL);
    mrs_json_add_number(pr, "fs_hz", r->fs, NULL);
    mrs_json_add_number(pr, "antialias_cutoff_hz", r->q > 1 ? s->aa_cutoff : NAN, NULL);
    mrs_json_add_number(pr, "antialias_order", r->q > 1 ? (double)s->aa_order : NAN, NULL);
    cJSON_AddBoolToObject(pr, "antialias_zero_phase", s->aa_zero_phase != 0);
    mrs_json_add_number(pr, "window_start_s", r->window_start, NULL);
    mrs_json_add_number(pr, "window_length_s", r->window_length, NULL);
    mrs_json_add_number(pr, "window_samples", (double)r->n, NULL);
    cJSON *sc = cJSON_AddObjectToObject(pr, "spring_compensation");
    for (size_t b = 0; sc && b < r->m; b++) {
        cJSON *o = cJSON_AddObjectToObject(sc, r->input_names[b]);
        if (!o)
            break;
        cJSON_AddBoolToObject(o, "applied", r->compensated[b] != 0);
        mrs_json_add_number(o, "error_vs_true_force", r->compensation_error[b], NULL);
    }
    cJSON_AddStringToObject(pr, "f0_source", f0_source_name(s->f0_source));
    mrs_json_add_number(pr, "f0_hz", r->f0, NULL);
    mrs_json_add_number(pr, "band_halfwidth_hz", s->band_halfwidth, NULL);
    cJSON_AddBoolToObject(pr, "dc_removed", r->n_bands > 0 && r->bands[0].k == 0);
    cJSON *bands = cJSON_AddArrayToObject(pr, "removed_bands_hz");
    for (size_t j = 0; bands && j < r->n_bands; j++) {
        if (r->bands[j].k == 0)
            continue;
        double lh[2] = {r->bands[j].f_lo, r->bands[j].f_hi};
        cJSON *pair = cJSON_CreateDoubleArray(lh, 2);
        cJSON_AddItemToArray(bands, pair);
    }
}

/* Stages 6-7: the Welch settings used (SPEC §5.6). */
static void summary_welch(cJSON *root, const mrs_ident_result *r, const mrs_ident_settings *s)
{
    cJSON *we = cJSON_AddObjectToObject(root, "welch");
    if (!we)
        return;
    cJSON_AddStringToObject(we, "window", window_name(s->welch.window));
    mrs_json_add_number(we, "nperseg", (double)r->nperseg, NULL);
    mrs_json_add_number(we, "noverlap", (double)r->noverlap, NULL);
    mrs_json_add_number(we, "nfft", (double)r->nfft, NULL);
    mrs_json_add_number(we, "nsegments", (double)r->nsegments, NULL);
    mrs_json_add_number(we, "df_hz", r->fs / (double)r->nfft, NULL);
    cJSON_AddBoolToObject(we, "detrend_mean", s->welch.detrend_mean != 0);
}

/* Bin k counts in the band's statistics: in [band_lo, band_hi], valid, off
 * the removed bands. */
static int in_statistics(const mrs_ident_result *r, const mrs_ident_settings *s, size_t k)
{
    const mrs_h1_result *h = r->h1;
    return h->f[k] >= s->band_lo && h->f[k] <= s->band_hi && h->valid[k] &&
           !mrs_ident_bin_removed(r, k);
}

/* Multiple coherence of output o over the band (SPEC §5.7) into @p coh;
 * null when no bin counts (invalid bins carry a placeholder 0, not a
 * coherence). */
static void coherence_stats(cJSON *coh, const mrs_ident_result *r, const mrs_ident_settings *s,
                            size_t o)
{
    const mrs_h1_result *h = r->h1;
    const double *g2 = h->coherence + o * h->nf;
    double csum = 0, cmin = INFINITY;
    size_t cn = 0, c99 = 0, c90 = 0;
    double f_from_09 = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (!in_statistics(r, s, k))
            continue;
        double c = g2[k];
        csum += c;
        cn++;
        if (c < cmin)
            cmin = c;
        if (c > 0.99)
            c99++;
        if (c > 0.9)
            c90++;
    }
    /* Lowest frequency from which coherence stays above 0.9 (over the same bins). */
    for (size_t k = h->nf; k-- > 0;) {
        if (h->f[k] < s->band_lo)
            break;
        if (!in_statistics(r, s, k))
            continue;
        if (g2[k] > 0.9)
            f_from_09 = h->f[k];
        else
            break;
    }
    if (!coh)
        return;
    double band[2] = {s->band_lo, s->band_hi};
    cJSON_AddItemToObject(coh, "band_hz", cJSON_CreateDoubleArray(band, 2));
    mrs_json_add_number(coh, "mean", cn ? csum / (double)cn : NAN, NULL);
    mrs_json_add_number(coh, "min", cn ? cmin : NAN, NULL);
    mrs_json_add_number(coh, "fraction_above_0_9", cn ? (double)c90 / (double)cn : NAN, NULL);
    mrs_json_add_number(coh, "fraction_above_0_99", cn ? (double)c99 / (double)cn : NAN, NULL);
    mrs_json_add_number(coh, "above_0_9_from_hz", f_from_09, NULL);
}

/* The statistics of the one output, or one object per output (p > 1). */
static void summary_coherence(cJSON *root, const mrs_ident_result *r,
                              const mrs_ident_settings *s)
{
    cJSON *coh = cJSON_AddObjectToObject(root, "coherence");
    if (r->p == 1) {
        coherence_stats(coh, r, s, 0);
        return;
    }
    for (size_t o = 0; coh && o < r->p; o++)
        coherence_stats(cJSON_AddObjectToObject(coh, r->output_names[o]), r, s, o);
}

/* Stage 8: peaks, minima and the largest |H| of each path, keyed as the
 * paths of frf.csv (null when no bin counts). The largest |H| over the bins
 * stage 8 searches (mrs_ident_path_bins: valid, in the band, off the removed
 * bands, the input excited, the coherence above its floor): it follows
 * the peaks' rule, not noise where nothing was excited. */
static mrs_status summary_extrema(cJSON *root, const mrs_ident_result *r,
                                  const mrs_ident_settings *s, mrs_error *err)
{
    const mrs_h1_result *h = r->h1;
    unsigned char *use = mrs_malloc(h->nf ? h->nf : 1);
    if (!use)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    cJSON *pk = cJSON_AddObjectToObject(root, "peaks");
    cJSON *mn = cJSON_AddObjectToObject(root, "minima");
    cJSON *mx = cJSON_AddObjectToObject(root, "max_abs_h");
    mrs_status st = MRS_OK;
    for (size_t j = 0; j < r->m * r->p && pk && mn && mx && !st; j++) {
        char key[160];
        path_key(r, j, key, sizeof key);
        cJSON_AddItemToObject(pk, key, extrema_json(r->peaks[j], r->n_peaks[j]));
        cJSON_AddItemToObject(mn, key, extrema_json(r->minima[j], r->n_minima[j]));
        st = mrs_ident_path_bins(r, s, j, use, err);
        double best = NAN, fbest = NAN;
        for (size_t k = 0; k < h->nf && !st; k++) {
            if (!use[k])
                continue;
            double a = cabs(h->H[j * h->nf + k]);
            if (a > best || isnan(best)) {
                best = a;
                fbest = h->f[k];
            }
        }
        cJSON *o = cJSON_AddObjectToObject(mx, key);
        if (o) {
            mrs_json_add_number(o, "abs_h", best, NULL);
            mrs_json_add_number(o, "f_hz", fbest, NULL);
        }
    }
    mrs_free(use);
    return st;
}

static mrs_status write_summary(const mrs_ident_result *r, const mrs_ident_settings *s,
                                const mrs_recording *rec, const char *path, const char *command,
                                mrs_error *err)
{
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    summary_provenance(root, rec, command);
    summary_channels(root, r);
    cJSON *warn = cJSON_AddArrayToObject(root, "warnings");
    for (size_t k = 0; warn && k < r->n_warnings; k++)
        cJSON_AddItemToArray(warn, cJSON_CreateString(r->warnings[k]));
    summary_processing(root, r, s);
    summary_welch(root, r, s);
    if (r->m >= 2) {
        cJSON *co = cJSON_AddObjectToObject(root, "correlation");
        if (co) {
            cJSON_AddItemToObject(co, "before",
                                  corr_json(r, r->corr_before, r->xcorr_before,
                                            r->xcorr_lag_before));
            cJSON_AddItemToObject(co, "after",
                                  corr_json(r, r->corr_after, r->xcorr_after, r->xcorr_lag_after));
        }
    }
    summary_coherence(root, r, s);
    mrs_json_add_number(root, "invalid_bins", (double)r->h1->n_invalid, NULL);
    mrs_status st = summary_extrema(root, r, s, err);
    if (!st)
        st = mrs_json_write(root, path, err);
    cJSON_Delete(root);
    return st;
}

/* ---- figures ---------------------------------------------------------------- */

/* Figures say what was identified: the recording's channel names and units
 * (SPEC §5.8), never the paper's when the recording is another one. */

static mrs_status add_bands(mrs_plot *pl, size_t panel, const mrs_ident_result *r, double fmax,
                            mrs_error *err)
{
    mrs_status st = MRS_OK;
    for (size_t j = 0; j < r->n_bands && !st; j++)
        if (r->bands[j].k > 0 && r->bands[j].f_lo < fmax)
            st = mrs_plot_add_band(pl, panel, r->bands[j].f_lo, r->bands[j].f_hi, err);
    if (!st && r->n_bands)
        st = mrs_plot_set_band_label(pl, panel, "removed harmonic bands", err);
    return st;
}

/* Bins up to the figures' upper frequency. */
static size_t plot_bins(const mrs_ident_result *r, const mrs_output_options *o)
{
    size_t nf = 0;
    while (nf < r->h1->nf && r->h1->f[nf] <= o->f_max_plot)
        nf++;
    return nf;
}

/* "|H| [(m/s^2)/N]" when every path has that unit, "|H|" otherwise (the
 * legend then carries each path's unit, where known). *per_path: 1 when the
 * legend must. */
static void bode_ylabel(const mrs_ident_result *r, char *buf, size_t cap, int *per_path)
{
    char u0[160], u[160];
    h_unit(r, 0, 0, u0, sizeof u0);
    int same = 1, known = 1;
    for (size_t o = 0; o < r->p; o++)
        for (size_t b = 0; b < r->m; b++) {
            h_unit(r, o, b, u, sizeof u);
            same &= strcmp(u, u0) == 0;
            known &= u[0] != '\0';
        }
    *per_path = !same && known;
    with_unit("|H|", same ? u0 : "", buf, cap);
}

static void bode_title(const mrs_ident_result *r, char *buf, size_t cap)
{
    char outs[128], ins[128], kind[32];
    name_list(r->output_names, r->p, outs, sizeof outs);
    name_list(r->input_names, r->m, ins, sizeof ins);
    if (r->m == 1)
        snprintf(kind, sizeof kind, "H1");
    else
        snprintf(kind, sizeof kind, "%zu-input H1", r->m);
    snprintf(buf, cap, "Frequency response%s of %s to %s (%s)", r->m * r->p > 1 ? "s" : "",
             outs, ins, kind);
}

/* Magnitude and phase of path j over the usable bins (NaN elsewhere: gaps). */
static mrs_status bode_path(mrs_plot *pl, size_t p0, size_t p1, const mrs_ident_result *r,
                            size_t j, size_t nf, int unit_in_legend, double *mag, double *ph,
                            mrs_error *err)
{
    const mrs_h1_result *h = r->h1;
    for (size_t k = 0; k < nf; k++) {
        double complex z = h->H[j * h->nf + k];
        int ok = h->valid[k] && !mrs_ident_bin_removed(r, k);
        mag[k] = ok ? cabs(z) : NAN;
        ph[k] = ok ? carg(z) * MRS_DEG_PER_RAD : NAN;
    }
    size_t b = j / r->p, o = j % r->p;
    char name[160], unit[160], label[400];
    snprintf(name, sizeof name, "%s / %s", r->output_names[o], r->input_names[b]);
    h_unit(r, o, b, unit, sizeof unit);
    with_unit(name, unit_in_legend ? unit : "", label, sizeof label);
    mrs_status st = mrs_plot_add_series(pl, p0, h->f, mag, nf, label, MRS_PLOT_LINES, err);
    if (!st)
        st = mrs_plot_add_series(pl, p1, h->f, ph, nf, label, MRS_PLOT_LINES, err);
    return st;
}

static mrs_status figure_bode(const mrs_ident_result *r, const char *dir,
                              const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const size_t nf = plot_bins(r, o);
    double *mag = mrs_malloc((nf ? nf : 1) * sizeof *mag);
    double *ph = mrs_malloc((nf ? nf : 1) * sizeof *ph);
    char title[320], ylab[400];
    int per_path = 0;
    bode_title(r, title, sizeof title);
    bode_ylabel(r, ylab, sizeof ylab, &per_path);
    mrs_plot *pl = mrs_plot_create(title, err);
    mrs_status st = (!mag || !ph) ? mrs_error_set(err, MRS_ENOMEM, "out of memory")
                                  : (pl ? MRS_OK : (err->code));
    size_t p0 = 0, p1 = 1;
    if (!st) st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_add_panel(pl, &p1, err);
    if (!st) mrs_plot_set_shared_x(pl, true);
    if (!st) st = mrs_plot_set_labels(pl, p0, "frequency [Hz]", ylab, err);
    if (!st) st = mrs_plot_set_log(pl, p0, false, true, err);
    if (!st) st = mrs_plot_set_labels(pl, p1, "frequency [Hz]", "arg H [deg]", err);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    if (!st) st = mrs_plot_set_yrange(pl, p1, -180.0, 180.0, err);
    for (size_t j = 0; j < r->m * r->p && !st; j++)
        st = bode_path(pl, p0, p1, r, j, nf, per_path, mag, ph, err);
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) st = add_bands(pl, p1, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "bode", err);
    mrs_plot_destroy(pl);
    mrs_free(mag);
    mrs_free(ph);
    return st;
}

/* With one input the multiple coherence is the ordinary one. */
static mrs_status figure_coherence(const mrs_ident_result *r, const char *dir,
                                   const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const mrs_h1_result *h = r->h1;
    const size_t nf = plot_bins(r, o);
    const char *what = r->m > 1 ? "multiple coherence" : "coherence";
    char title[320], outs[128], ins[128];
    name_list(r->output_names, r->p, outs, sizeof outs);
    name_list(r->input_names, r->m, ins, sizeof ins);
    snprintf(title, sizeof title, "%s%s of %s with %s", r->m > 1 ? "Multiple c" : "C",
             "oherence", outs, ins);
    mrs_plot *pl = mrs_plot_create(title, err);
    if (!pl)
        return err->code;
    size_t p0 = 0;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_set_labels(pl, p0, "frequency [Hz]", "coherence gamma^2 [-]", err);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    if (!st) st = mrs_plot_set_yrange(pl, p0, 0.0, 1.05, err);
    for (size_t q = 0; q < r->p && !st; q++) {
        char label[160];
        if (r->p == 1)
            snprintf(label, sizeof label, "%s", what);
        else
            snprintf(label, sizeof label, "%s", r->output_names[q]);
        st = mrs_plot_add_series(pl, p0, h->f, h->coherence + q * h->nf, nf, label,
                                 MRS_PLOT_LINES, err);
    }
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "coherence", err);
    mrs_plot_destroy(pl);
    return st;
}

/* The PSDs of channels c0..c0+n-1 (inputs, or outputs at m..) into panel
 * @p pan: before and after the harmonic removal when there was one, else
 * once; the y label names the channel(s) and their unit where known. */
static mrs_status psd_panel(mrs_plot *pl, size_t pan, const mrs_ident_result *r,
                            const mrs_ident_settings *s, size_t c0, size_t n, size_t nf,
                            mrs_error *err)
{
    const mrs_h1_result *h = r->h1;
    char *const *names = c0 < r->m ? r->input_names : r->output_names;
    char *const *units = c0 < r->m ? r->input_units : r->output_units;
    const double *after = c0 < r->m ? h->psd_in : h->psd_out;
    const int removed = r->n_bands > 0;
    char unit[160], what[160], ylab[400];
    psd_unit(common_unit(units, n), s, unit, sizeof unit);
    if (n == 1)
        snprintf(what, sizeof what, "PSD of %s", names[0]);
    else
        snprintf(what, sizeof what, "PSD of the %s", c0 < r->m ? "inputs" : "outputs");
    with_unit(what, unit, ylab, sizeof ylab);
    mrs_status st = mrs_plot_set_labels(pl, pan, "frequency [Hz]", ylab, err);
    if (!st) st = mrs_plot_set_log(pl, pan, false, true, err);
    for (size_t i = 0; i < n && !st; i++) {
        char label[200];
        if (removed) {
            snprintf(label, sizeof label, "%s before removal", names[i]);
            st = mrs_plot_add_series(pl, pan, h->f, r->psd_before + (c0 + i) * h->nf, nf, label,
                                     MRS_PLOT_DASHED, err);
        }
        snprintf(label, sizeof label, "%s%s", names[i], removed ? " after removal" : "");
        if (!st)
            st = mrs_plot_add_series(pl, pan, h->f, after + i * h->nf, nf, label,
                                     MRS_PLOT_LINES, err);
    }
    return st;
}

static mrs_status figure_psd(const mrs_ident_result *r, const mrs_ident_settings *s,
                             const char *dir, const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const size_t nf = plot_bins(r, o);
    mrs_plot *pl = mrs_plot_create(r->n_bands ? "PSDs before and after harmonic removal"
                                              : "PSDs of the outputs and inputs",
                                   err);
    if (!pl)
        return err->code;
    size_t p0 = 0, p1 = 1;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_add_panel(pl, &p1, err);
    if (!st) mrs_plot_set_shared_x(pl, true);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    if (!st) st = psd_panel(pl, p0, r, s, r->m, r->p, nf, err);
    if (!st) st = psd_panel(pl, p1, r, s, 0, r->m, nf, err);
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) st = add_bands(pl, p1, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "psd", err);
    mrs_plot_destroy(pl);
    return st;
}

/* ---- frf.csv ------------------------------------------------------------------- */

/* A unit as an entry of frf.csv's unit lines: separators and line ends
 * become blanks, outer blanks go. */
static mrs_status set_output_clean(mrs_frf *t, size_t o, const char *name, const char *unit,
                                   mrs_error *err)
{
    char u[128];
    snprintf(u, sizeof u, "%s", unit);
    for (char *c = u; *c; c++)
        if (*c == ',' || *c == '\r' || *c == '\n')
            *c = ' ';
    size_t a = strspn(u, " \t"), n = strlen(u);
    while (n > a && (u[n - 1] == ' ' || u[n - 1] == '\t'))
        n--;
    u[n] = '\0';
    return mrs_frf_set_output(t, o, name, u + a, err);
}

/* The table of every path (mrs_frf_from_ident(), which names the first
 * output only; the others are named here). */
static mrs_status write_frf(const mrs_ident_result *r, const mrs_recording *rec, const char *path,
                            const char *command, mrs_error *err)
{
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_from_ident(r, rec, command, &t, err);
    for (size_t o = 1; o < r->p && !st; o++)
        st = set_output_clean(t, o, r->output_names[o], r->output_units[o], err);
    if (!st)
        st = mrs_frf_write(t, path, err);
    mrs_frf_free(t);
    return st;
}

mrs_status mrs_ident_write_outputs(const mrs_ident_result *r, const mrs_ident_settings *s,
                                   const mrs_recording *rec, const char *dir,
                                   const mrs_output_options *opt, mrs_error *err)
{
    mrs_output_options o;
    if (opt)
        o = *opt;
    else
        mrs_output_options_default(&o);
    if (!(o.f_max_plot > 0.0) || !isfinite(o.f_max_plot))
        o.f_max_plot = 30.0; /* the identification's own default (io.h) */
    mrs_ident_settings sdef;
    if (!s) {
        mrs_ident_settings_default(&sdef);
        s = &sdef;
    }
    if (!r || !r->h1 || !dir)
        return mrs_error_set(err, MRS_EINVAL, "identification outputs: NULL argument");
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "frf.csv", err);
    if (!st)
        st = write_frf(r, rec, path, o.command, err);
    if (!st)
        st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (!st)
        st = write_summary(r, s, rec, path, o.command, err);
    if (!st && o.figures) {
        st = figure_bode(r, dir, &o, err);
        if (!st) st = figure_coherence(r, dir, &o, err);
        if (!st) st = figure_psd(r, s, dir, &o, err);
    }
    return st;
}
