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

/* Multiple coherence over the band (SPEC §5.7); null when no bin counts
 * (invalid bins carry a placeholder 0, not a coherence). */
static void summary_coherence(cJSON *root, const mrs_ident_result *r,
                              const mrs_ident_settings *s)
{
    const mrs_h1_result *h = r->h1;
    double csum = 0, cmin = INFINITY;
    size_t cn = 0, c99 = 0, c90 = 0;
    double f_from_09 = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (!in_statistics(r, s, k))
            continue;
        double c = h->coherence[k];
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
        if (h->coherence[k] > 0.9)
            f_from_09 = h->f[k];
        else
            break;
    }
    cJSON *coh = cJSON_AddObjectToObject(root, "coherence");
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

/* Stage 8: peaks, minima and the largest |H| of each path (null when no
 * bin of the band counts). */
static void summary_extrema(cJSON *root, const mrs_ident_result *r,
                            const mrs_ident_settings *s)
{
    const mrs_h1_result *h = r->h1;
    cJSON *pk = cJSON_AddObjectToObject(root, "peaks");
    cJSON *mn = cJSON_AddObjectToObject(root, "minima");
    cJSON *mx = cJSON_AddObjectToObject(root, "max_abs_h");
    for (size_t b = 0; b < r->m && pk && mn && mx; b++) {
        cJSON_AddItemToObject(pk, r->input_names[b], extrema_json(r->peaks[b], r->n_peaks[b]));
        cJSON_AddItemToObject(mn, r->input_names[b],
                              extrema_json(r->minima[b], r->n_minima[b]));
        double best = NAN, fbest = NAN;
        for (size_t k = 0; k < h->nf; k++) {
            if (!in_statistics(r, s, k))
                continue;
            double a = cabs(h->H[b * h->nf + k]);
            if (a > best || isnan(best)) {
                best = a;
                fbest = h->f[k];
            }
        }
        cJSON *o = cJSON_AddObjectToObject(mx, r->input_names[b]);
        if (o) {
            mrs_json_add_number(o, "abs_h", best, NULL);
            mrs_json_add_number(o, "f_hz", fbest, NULL);
        }
    }
}

static mrs_status write_summary(const mrs_ident_result *r, const mrs_ident_settings *s,
                                const mrs_recording *rec, const char *path, const char *command,
                                mrs_error *err)
{
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    summary_provenance(root, rec, command);
    cJSON *ins = cJSON_AddArrayToObject(root, "inputs");
    for (size_t b = 0; ins && b < r->m; b++)
        cJSON_AddItemToArray(ins, cJSON_CreateString(r->input_names[b]));
    cJSON_AddStringToObject(root, "output", r->output_name);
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
    summary_extrema(root, r, s);
    mrs_status st = mrs_json_write(root, path, err);
    cJSON_Delete(root);
    return st;
}

/* ---- figures ---------------------------------------------------------------- */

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

static mrs_status figure_bode(const mrs_ident_result *r, const char *dir,
                              const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const mrs_h1_result *h = r->h1;
    size_t nf = 0;
    while (nf < h->nf && h->f[nf] <= o->f_max_plot)
        nf++;
    double *mag = mrs_malloc((nf ? nf : 1) * sizeof *mag);
    double *ph = mrs_malloc((nf ? nf : 1) * sizeof *ph);
    mrs_plot *pl = mrs_plot_create("Control-related paths H_b = A_sf / F_b (two-input H1)", err);
    mrs_status st = (!mag || !ph) ? mrs_error_set(err, MRS_ENOMEM, "out of memory")
                                  : (pl ? MRS_OK : (err->code));
    size_t p0 = 0, p1 = 1;
    if (!st) st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_add_panel(pl, &p1, err);
    if (!st) mrs_plot_set_shared_x(pl, true);
    if (!st) st = mrs_plot_set_labels(pl, p0, "frequency [Hz]", "|H| [m s^-2 N^-1]", err);
    if (!st) st = mrs_plot_set_log(pl, p0, false, true, err);
    if (!st) st = mrs_plot_set_labels(pl, p1, "frequency [Hz]", "arg H [deg]", err);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    if (!st) st = mrs_plot_set_yrange(pl, p1, -180.0, 180.0, err);
    for (size_t b = 0; b < r->m && !st; b++) {
        for (size_t k = 0; k < nf; k++) {
            double complex z = h->H[b * h->nf + k];
            int ok = h->valid[k] && !mrs_ident_bin_removed(r, k);
            mag[k] = ok ? cabs(z) : NAN;
            ph[k] = ok ? carg(z) * MRS_DEG_PER_RAD : NAN;
        }
        char label[96];
        snprintf(label, sizeof label, "H from %s", r->input_names[b]);
        st = mrs_plot_add_series(pl, p0, h->f, mag, nf, label, MRS_PLOT_LINES, err);
        if (!st)
            st = mrs_plot_add_series(pl, p1, h->f, ph, nf, label, MRS_PLOT_LINES, err);
    }
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) st = add_bands(pl, p1, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "bode", err);
    mrs_plot_destroy(pl);
    mrs_free(mag);
    mrs_free(ph);
    return st;
}

static mrs_status figure_coherence(const mrs_ident_result *r, const char *dir,
                                   const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const mrs_h1_result *h = r->h1;
    size_t nf = 0;
    while (nf < h->nf && h->f[nf] <= o->f_max_plot)
        nf++;
    mrs_plot *pl = mrs_plot_create("Multiple coherence of the inputs to the output", err);
    if (!pl)
        return err->code;
    size_t p0 = 0;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_set_labels(pl, p0, "frequency [Hz]", "coherence gamma^2 [-]", err);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    if (!st) st = mrs_plot_set_yrange(pl, p0, 0.0, 1.05, err);
    if (!st) st = mrs_plot_add_series(pl, p0, h->f, h->coherence, nf, "multiple coherence",
                                      MRS_PLOT_LINES, err);
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "coherence", err);
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status figure_psd(const mrs_ident_result *r, const char *dir,
                             const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const mrs_h1_result *h = r->h1;
    size_t nf = 0;
    while (nf < h->nf && h->f[nf] <= o->f_max_plot)
        nf++;
    mrs_plot *pl = mrs_plot_create("PSDs before and after harmonic removal", err);
    if (!pl)
        return err->code;
    size_t p0 = 0, p1 = 1;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_add_panel(pl, &p1, err);
    if (!st) mrs_plot_set_shared_x(pl, true);
    char ylab[96];
    snprintf(ylab, sizeof ylab, "PSD of %s [(m s^-2)^2/Hz]", r->output_name);
    if (!st) st = mrs_plot_set_labels(pl, p0, "frequency [Hz]", ylab, err);
    if (!st) st = mrs_plot_set_labels(pl, p1, "frequency [Hz]", "PSD of the inputs [N^2/Hz]", err);
    if (!st) st = mrs_plot_set_log(pl, p0, false, true, err);
    if (!st) st = mrs_plot_set_log(pl, p1, false, true, err);
    if (!st) st = mrs_plot_set_xrange(pl, p0, 0.0, o->f_max_plot, err);
    const double *before_y = r->psd_before + r->m * h->nf;
    if (!st) st = mrs_plot_add_series(pl, p0, h->f, before_y, nf, "before removal",
                                      MRS_PLOT_LINES, err);
    if (!st) st = mrs_plot_add_series(pl, p0, h->f, h->psd_out, nf, "after removal",
                                      MRS_PLOT_LINES, err);
    for (size_t b = 0; b < r->m && !st; b++) {
        char label[96];
        snprintf(label, sizeof label, "%s before", r->input_names[b]);
        st = mrs_plot_add_series(pl, p1, h->f, r->psd_before + b * h->nf, nf, label,
                                 MRS_PLOT_DASHED, err);
        snprintf(label, sizeof label, "%s after", r->input_names[b]);
        if (!st)
            st = mrs_plot_add_series(pl, p1, h->f, h->psd_in + b * h->nf, nf, label,
                                     MRS_PLOT_LINES, err);
    }
    if (!st) st = add_bands(pl, p0, r, o->f_max_plot, err);
    if (!st) st = add_bands(pl, p1, r, o->f_max_plot, err);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "psd", err);
    mrs_plot_destroy(pl);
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
        st = mrs_ident_write_frf(r, rec, path, o.command, err);
    if (!st)
        st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (!st)
        st = write_summary(r, s, rec, path, o.command, err);
    if (!st && o.figures) {
        st = figure_bode(r, dir, &o, err);
        if (!st) st = figure_coherence(r, dir, &o, err);
        if (!st) st = figure_psd(r, dir, &o, err);
    }
    return st;
}
