/* Files of a fit (SPEC §6, §11): fitted.cfg, summary.json and the overlay
 * figure of measured and fitted |H| (the paper's Fig. 12). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "fit_internal.h"
#include "mrsusp/fit.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"

static mrs_status write_cfg(const mrs_fit_result *r, const char *dir,
                            const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096], header[8192];
    snprintf(path, sizeof path, "%s/fitted.cfg", dir);
    snprintf(header, sizeof header,
             "fitted by mrsusp %s fit (SPEC 6)%s\ncommand: %s\n"
             "error (mean squared log10 |H| difference) before %.6g, after %.6g%s",
             mrs_version(), r->interrupted ? " - INTERRUPTED: best point so far" : "",
             o->command ? o->command : "?", r->error_before, r->error_after,
             r->interrupted ? " (interrupted)" : "");
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    mrs_status st = mrs_params_write(&r->fitted, mrs_atomic_file_stream(af), header, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* value of a variable: a number when its members agree, else their list */
static cJSON *var_value(const double *v, size_t n)
{
    int same = 1;
    for (size_t j = 1; j < n; j++)
        same &= v[j] == v[0];
    if (same)
        return isfinite(v[0]) ? cJSON_CreateNumber(v[0]) : cJSON_CreateNull();
    cJSON *a = cJSON_CreateArray();
    for (size_t j = 0; a && j < n; j++)
        cJSON_AddItemToArray(a, cJSON_CreateNumber(v[j]));
    return a;
}

/* The error of eq. 17 before and after, overall and per path. */
static mrs_status json_errors(cJSON *root, const mrs_fit_result *r, mrs_error *err)
{
    mrs_status st = mrs_json_add_number(root, "error_before", r->error_before, err);
    if (!st)
        st = mrs_json_add_number(root, "error_after", r->error_after, err);
    if (!st)
        st = mrs_json_add_number(root, "error_ratio",
                                 r->error_after > 0 ? r->error_before / r->error_after : INFINITY,
                                 err);
    if (!st)
        st = mrs_json_add_number(root, "rms_db_before", 20.0 * sqrt(r->error_before), err);
    if (!st)
        st = mrs_json_add_number(root, "rms_db_after", 20.0 * sqrt(r->error_after), err);
    if (!st)
        st = mrs_json_add_number_array(root, "error_before_per_path", r->error_before_path, r->m,
                                       err);
    if (!st)
        st = mrs_json_add_number_array(root, "error_after_per_path", r->error_after_path, r->m,
                                       err);
    return st;
}

/* Fitted and start values (keys and members), factors, bounds, at_bound;
 * 0 when an object could not be made. */
static int json_variables(cJSON *root, const mrs_fit_result *r)
{
    cJSON *fitted = cJSON_AddObjectToObject(root, "fitted");
    cJSON *start = cJSON_AddObjectToObject(root, "start");
    cJSON *fm = cJSON_AddObjectToObject(root, "fitted_members");
    cJSON *sm = cJSON_AddObjectToObject(root, "start_members");
    cJSON *fac = cJSON_AddObjectToObject(root, "factors");
    cJSON *bnd = cJSON_AddObjectToObject(root, "bounds");
    cJSON *atb = cJSON_AddArrayToObject(root, "at_bound");
    int ok = fitted && start && fm && sm && fac && bnd && atb;
    for (size_t i = 0; ok && i < r->n_vars; i++) {
        const mrs_fit_var *v = &r->vars[i];
        cJSON_AddItemToObject(fitted, v->key, var_value(v->fitted, v->n_members));
        cJSON_AddItemToObject(start, v->key, var_value(v->start, v->n_members));
        for (size_t j = 0; j < v->n_members; j++) {
            cJSON_AddNumberToObject(fm, v->member[j], v->fitted[j]);
            cJSON_AddNumberToObject(sm, v->member[j], v->start[j]);
        }
        cJSON_AddNumberToObject(fac, v->key, v->factor);
        double lo[MRS_FIT_MAX_MEMBERS], hi[MRS_FIT_MAX_MEMBERS];
        for (size_t j = 0; j < v->n_members; j++) {
            lo[j] = v->start[j] * (v->start[j] > 0 ? v->lo_factor : v->hi_factor);
            hi[j] = v->start[j] * (v->start[j] > 0 ? v->hi_factor : v->lo_factor);
        }
        cJSON *b = cJSON_CreateArray();
        if (b) {
            cJSON_AddItemToArray(b, var_value(lo, v->n_members));
            cJSON_AddItemToArray(b, var_value(hi, v->n_members));
            cJSON_AddItemToObject(bnd, v->key, b);
        }
        if (v->at_bound)
            cJSON_AddItemToArray(atb, cJSON_CreateString(v->key));
    }
    return ok;
}

/* How the optimisation ran: counts, time, stop, the optimiser's settings. */
static void json_run(cJSON *root, const mrs_fit_result *r, const mrs_fit_settings *s)
{
    cJSON_AddNumberToObject(root, "evaluations", (double)r->evaluations);
    cJSON_AddNumberToObject(root, "failed_evaluations", (double)r->failed_evaluations);
    if (r->failure_msg[0])
        cJSON_AddStringToObject(root, "first_failure", r->failure_msg);
    cJSON_AddNumberToObject(root, "time_s", r->time_s);
    cJSON_AddBoolToObject(root, "interrupted", r->interrupted != 0);
    cJSON_AddStringToObject(root, "stop_reason", r->stop_reason ? r->stop_reason : "?");
    cJSON *opt = cJSON_AddObjectToObject(root, "optimiser");
    if (!opt)
        return;
    cJSON_AddStringToObject(opt, "method", mrs_fit_method_name(s->method));
    cJSON_AddStringToObject(opt, "global", mrs_fit_global_name(s->global));
    cJSON_AddNumberToObject(opt, "global_maxeval", (double)s->global_maxeval);
    cJSON_AddNumberToObject(opt, "starts", (double)s->starts);
    cJSON_AddNumberToObject(opt, "best_start", (double)r->best_start);
    cJSON_AddNumberToObject(opt, "maxeval", (double)s->maxeval);
    cJSON_AddNumberToObject(opt, "xtol_log", s->xtol);
    cJSON_AddNumberToObject(opt, "ftol_rel", s->ftol);
    cJSON_AddNumberToObject(opt, "seed", (double)s->seed);
    cJSON_AddNumberToObject(opt, "bound_factor", s->bound_factor);
    cJSON_AddStringToObject(opt, "space", "ln(value/start)");
}

/* How the model was driven and the pipeline choices held fixed. */
static void json_drive(cJSON *root, const mrs_fit_result *r)
{
    cJSON *drv = cJSON_AddObjectToObject(root, "drive");
    if (!drv)
        return;
    cJSON_AddStringToObject(drv, "source", mrs_drive_source_name(r->drive));
    cJSON_AddStringToObject(drv, "note", r->drive_note);
    cJSON_AddNumberToObject(drv, "lead_in_s", r->lead_in);
    if (r->drive == MRS_DRIVE_ESTIMATE) {
        cJSON *a = cJSON_AddArrayToObject(drv, "estimated_amplitude_m");
        cJSON *ph = cJSON_AddArrayToObject(drv, "estimated_phase_rad");
        for (int b = 0; b < 2 && a && ph; b++) {
            cJSON_AddItemToArray(a, cJSON_CreateNumber(r->drive_amplitude_m[b]));
            cJSON_AddItemToArray(ph, cJSON_CreateNumber(r->drive_phase_rad[b]));
        }
    }
    if (r->drive == MRS_DRIVE_PROTOCOL) {
        cJSON_AddNumberToObject(drv, "phase_offset_rad", r->phase_offset);
        cJSON_AddStringToObject(drv, "phase_offset_source",
                                r->phase_source ? r->phase_source : "?");
    }
    cJSON_AddNumberToObject(drv, "sim_fs_hz", r->sim_fs);
    cJSON_AddNumberToObject(drv, "window_start_s", r->window_start);
    cJSON_AddNumberToObject(drv, "window_length_s", r->window_length);
    if (isfinite(r->f0))
        cJSON_AddNumberToObject(drv, "f0_hz", r->f0);
    else
        cJSON_AddNullToObject(drv, "f0_hz");
}

/* What the error counts (eq. 17): the band, the harmonic and user bands. */
static mrs_status json_error_definition(cJSON *root, const mrs_fit_result *r,
                                        const mrs_fit_settings *s, mrs_error *err)
{
    cJSON *err_o = cJSON_AddObjectToObject(root, "error_definition");
    if (!err_o)
        return MRS_OK;
    mrs_status st = MRS_OK;
    cJSON_AddStringToObject(err_o, "quantity",
                            "mean over paths and bins of (log10|H_sim| - log10|H_target|)^2");
    double band[2] = {s->f_lo, s->f_hi};
    st = mrs_json_add_number_array(err_o, "band_hz", band, 2, err);
    cJSON_AddBoolToObject(err_o, "harmonic_bands_excluded", s->exclude_harmonics != 0);
    cJSON_AddNumberToObject(err_o, "bins", (double)r->n_bins);
    cJSON *ex = cJSON_AddArrayToObject(err_o, "excluded_bands");
    for (size_t i = 0; ex && i < s->n_bands; i++) {
        cJSON *b = cJSON_CreateObject();
        if (!b)
            break;
        cJSON_AddNumberToObject(b, "lo_hz", s->bands[i].lo);
        if (isfinite(s->bands[i].hi))
            cJSON_AddNumberToObject(b, "hi_hz", s->bands[i].hi);
        else
            cJSON_AddNullToObject(b, "hi_hz");
        unsigned p = s->bands[i].paths;
        cJSON_AddStringToObject(b, "paths", p == 0 || p == 3 ? "both" : p == 1 ? "right"
                                                             : p == 2        ? "left"
                                                                             : "some");
        cJSON_AddItemToArray(ex, b);
    }
    return st;
}

static mrs_status write_json(const mrs_fit_result *r, const mrs_fit_settings *s, const char *dir,
                             const mrs_output_options *o, mrs_error *err)
{
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    cJSON_AddStringToObject(root, "mrsusp_version", mrs_version());
    if (o->command)
        cJSON_AddStringToObject(root, "command", o->command);
    cJSON_AddStringToObject(root, "target", r->target_source ? r->target_source : "");
    mrs_status st = json_errors(root, r, err);
    int ok = json_variables(root, r);
    json_run(root, r, s);
    json_drive(root, r);
    mrs_status st2 = json_error_definition(root, r, s, st ? NULL : err); /* keep the first */
    if (!st)
        st = st2;
    if (!st && !ok)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    if (!st)
        st = mrs_json_write(root, path, err);
    cJSON_Delete(root);
    return st;
}

static const char *path_name(size_t b)
{
    return b == 0 ? "right" : b == 1 ? "left" : "path";
}

static mrs_status write_figure(const mrs_fit_result *r, const mrs_fit_settings *s, const char *dir,
                               const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_plot *pl = mrs_plot_create("Measured and fitted |H| (paper Fig. 12)", err);
    if (!pl)
        return err->code;
    mrs_status st = MRS_OK;
    size_t np = r->m < MRS_PLOT_MAX_PANELS ? r->m : MRS_PLOT_MAX_PANELS;
    double fmaxp = o->f_max_plot > 0 ? o->f_max_plot : 30.0;
    mrs_plot_set_shared_x(pl, true);
    mrs_plot_set_render(pl, o->render != 0);
    for (size_t b = 0; b < np && !st; b++) {
        size_t pi;
        char yl[128], lab[160];
        st = mrs_plot_add_panel(pl, &pi, err);
        if (st)
            break;
        const char *in = s->ident.inputs[b] ? s->ident.inputs[b] : "?";
        snprintf(yl, sizeof yl, "|H_%s| (%s) [m s^-2 / N]", path_name(b), in);
        st = mrs_plot_set_labels(pl, pi, b + 1 == np ? "f [Hz]" : "", yl, err);
        if (!st)
            st = mrs_plot_set_log(pl, pi, false, true, err);
        if (!st)
            st = mrs_plot_set_xrange(pl, pi, 0.0, fmaxp, err);
        const double *tg = r->absH_target + b * r->nf;
        const double *sa = r->absH_start + b * r->nf;
        const double *ft = r->absH_fitted + b * r->nf;
        /* y range from the curves inside the band of the error and the
         * figure (below f_lo |H| falls by decades and would flatten the rest) */
        double ylo = INFINITY, yhi = 0.0;
        for (size_t k = 0; k < r->nf; k++) {
            if (r->f[k] < s->f_lo || r->f[k] > fmaxp)
                continue;
            const double v3[3] = {tg[k], sa[k], ft[k]};
            for (int q = 0; q < 3; q++)
                if (v3[q] > 0.0 && isfinite(v3[q])) {
                    ylo = fmin(ylo, v3[q]);
                    yhi = fmax(yhi, v3[q]);
                }
        }
        if (!st && yhi > 0.0 && ylo < yhi)
            st = mrs_plot_set_yrange(pl, pi, pow(10.0, floor(log10(ylo / 1.2))),
                                     pow(10.0, ceil(log10(yhi * 1.2))), err); /* whole decades */
        if (!st) {
            snprintf(lab, sizeof lab, "measured (target)");
            st = mrs_plot_add_series(pl, pi, r->f, tg, r->nf, lab, MRS_PLOT_LINES, err);
        }
        if (!st)
            st = mrs_plot_add_series(pl, pi, r->f, sa, r->nf, "model, start", MRS_PLOT_DASHED,
                                     err);
        if (!st)
            st = mrs_plot_add_series(pl, pi, r->f, ft, r->nf,
                                     r->interrupted ? "model, best so far" : "model, fitted",
                                     MRS_PLOT_LINES, err);
        /* Shaded: what the error leaves out. */
        if (!st && s->exclude_harmonics)
            for (size_t j = 0; j < r->n_bands && !st; j++)
                if (r->bands[j].k > 0 && r->bands[j].f_lo < fmaxp)
                    st = mrs_plot_add_band(pl, pi, r->bands[j].f_lo, r->bands[j].f_hi, err);
        for (size_t j = 0; j < s->n_bands && !st; j++) {
            const mrs_fit_band *B = &s->bands[j];
            if ((B->paths == 0 || (B->paths >> b) & 1u) && B->lo < fmaxp)
                st = mrs_plot_add_band(pl, pi, B->lo, fmin(B->hi, fmaxp), err);
        }
        if (!st && s->f_lo > 0.0)
            st = mrs_plot_add_band(pl, pi, 0.0, s->f_lo, err);
        if (!st && s->f_hi < fmaxp)
            st = mrs_plot_add_band(pl, pi, s->f_hi, fmaxp, err);
        if (!st)
            st = mrs_plot_set_band_label(pl, pi, "not in the error", err);
    }
    if (!st)
        st = mrs_plot_write(pl, dir, "fit", err);
    mrs_plot_destroy(pl);
    return st;
}

mrs_status mrs_fit_write_outputs(const mrs_fit_result *r, const mrs_fit_settings *s,
                                 const char *dir, const mrs_output_options *opt,
                                 mrs_error *err)
{
    if (!r || !s || !dir)
        return mrs_error_set(err, MRS_EINVAL, "fit outputs: NULL argument");
    mrs_output_options o;
    if (opt)
        o = *opt;
    else
        mrs_output_options_default(&o);
    if (!(o.f_max_plot > 0.0) || !isfinite(o.f_max_plot))
        o.f_max_plot = 30.0; /* the fit's own default (io.h) */
    mrs_status st = write_cfg(r, dir, &o, err);
    if (!st)
        st = write_json(r, s, dir, &o, err);
    if (!st && o.figures)
        st = write_figure(r, s, dir, &o, err);
    return st;
}
