/* Files and figures of the control study (control_study.h): summary.json,
 * the path models, the figures. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "control_study_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/plot.h"

static const mrs_control_entry *find(const mrs_control_study_result *r, const char *name)
{
    for (size_t k = 0; k < r->n_entries; k++)
        if (!strcmp(r->entries[k].name, name))
            return &r->entries[k];
    return NULL;
}

static void entry_json(mrs_json_builder *b, cJSON *o, const mrs_control_entry *e)
{
    const mrs_control_metrics *m = &e->metrics;
    mrs_json_str(b, o, "type", e->type);
    mrs_json_num(b, o, "plant_m_s_kg", e->plant_m_s);
    mrs_json_num(b, o, "rms_a_sf", m->rms_a_sf);
    mrs_json_num(b, o, "rms_a_sf_wk", m->rms_a_sf_wk);
    mrs_json_num(b, o, "harmonic_a_sf", m->harmonic_a_sf);
    mrs_json_num(b, o, "rms_deflection_fr", m->rms_deflection_fr);
    mrs_json_num(b, o, "rms_tire_force_fr", m->rms_tire_force_fr);
    mrs_json_num(b, o, "i_min", m->i_min);
    mrs_json_num(b, o, "i_max", m->i_max);
    mrs_json_nums(b, o, "i_mean", m->i_mean, 2);
    mrs_json_bool(b, o, "converged", m->converged);
    mrs_json_num(b, o, "convergence_time_s", m->convergence_time);
    mrs_json_num(b, o, "wk_vs_passive_db", e->wk_vs_passive_db);
    mrs_json_bool(b, o, "weights_bounded", e->weights_bounded);
    mrs_json_num(b, o, "weight_norm_final", e->weight_norm_final);
    mrs_json_num(b, o, "energy_requests", (double)m->energy_requests);
    mrs_json_num(b, o, "energy_violations", (double)m->energy_violations);
}

static void path_json(mrs_json_builder *b, cJSON *o, const mrs_spath_model *m,
                      const mrs_spath_errors *lin)
{
    mrs_json_str(b, o, "kind", m->kind == MRS_SPATH_FIR ? "fir" : "iir");
    mrs_json_num(b, o, "fs_hz", m->fs);
    mrs_json_num(b, o, "na", (double)m->na);
    mrs_json_num(b, o, "nb", (double)m->nb);
    mrs_json_num(b, o, "delay_samples", (double)m->delay);
    mrs_json_num(b, o, "max_phase_error_deg", m->max_phase_error_deg);
    mrs_json_num(b, o, "max_magnitude_error_db", m->max_magnitude_error_db);
    mrs_json_bool(b, o, "criterion_met", m->criterion_met);
    mrs_json_bool(b, o, "fxlms_condition_met", m->fxlms_condition_met);
    mrs_json_num(b, o, "first_resonance_hz", m->first_resonance_hz);
    cJSON *modes = mrs_json_arr(b, o, "modes");
    for (size_t k = 0; k < m->n_modes; k++) {
        cJSON *md = mrs_json_obj(b, modes, NULL);
        mrs_json_num(b, md, "f_n_hz", m->modes[k].f_n);
        mrs_json_num(b, md, "zeta", m->modes[k].zeta);
    }
    cJSON *v = mrs_json_obj(b, o, "vs_linear_model");
    mrs_json_num(b, v, "max_phase_error_deg", lin->max_phase_error_all_deg);
    mrs_json_num(b, v, "max_phase_error_at_hz", lin->max_phase_error_all_at_hz);
    mrs_json_num(b, v, "max_magnitude_error_db", lin->max_magnitude_error_all_db);
    mrs_json_bool(b, v, "fxlms_condition_met", lin->fxlms_condition_met);
}

/* Plain sentences for the reader of summary.json, the report and the README. */
size_t mrs_control_study_verdict(const mrs_control_study_result *r, size_t i, char *buf,
                                 size_t cap)
{
    if (!r)
        return 0;
    const mrs_control_entry *best = find(r, "passive_best"), *sky = find(r, "skyhook");
    static const struct {
        const char *name, *label;
    } FX[2] = {{"fxlms", "FxLMS"}, {"fxlms_broadband", "broadband FxLMS"}};
    size_t n = 0;
    char s[512];
    for (int v = 0; v < 2; v++) {
        const mrs_control_entry *fx = find(r, FX[v].name);
        if (fx && best) {
            const double d = 20.0 * log10(fx->metrics.rms_a_sf_wk / best->metrics.rms_a_sf_wk);
            const double dh =
                20.0 * log10(fx->metrics.harmonic_a_sf / best->metrics.harmonic_a_sf);
            if (isfinite(dh))
                snprintf(s, sizeof s,
                         "%s vs the best constant current (%.2f A): Wk RMS %+.2f dB, road "
                         "fundamental %+.2f dB (%s)",
                         FX[v].label, best->metrics.i_mean[0], d, dh,
                         d < 0.0 ? "better" : "not better");
            else
                snprintf(s, sizeof s,
                         "%s vs the best constant current (%.2f A): Wk RMS %+.2f dB (%s)",
                         FX[v].label, best->metrics.i_mean[0], d, d < 0.0 ? "better" : "not better");
            if (n++ == i && buf)
                snprintf(buf, cap, "%s", s);
        }
        if (fx && sky) {
            const double d = 20.0 * log10(fx->metrics.rms_a_sf_wk / sky->metrics.rms_a_sf_wk);
            snprintf(s, sizeof s, "%s vs Skyhook: Wk RMS %+.2f dB (%s)", FX[v].label, d,
                     d < 0.0 ? "better" : "not better");
            if (n++ == i && buf)
                snprintf(buf, cap, "%s", s);
        }
    }
    for (size_t k = 0; k < r->n_linear; k++) {
        snprintf(s, sizeof s,
                 "linearised car, active FxLMS, %s: model phase error %.0f deg at the "
                 "fundamental, attenuation %.1f dB, %s",
                 r->linear[k].name, r->linear[k].model_phase_error_deg,
                 r->linear[k].attenuation_db, r->linear[k].converged ? "converges" : "does not "
                                                                                    "converge");
        if (n++ == i && buf)
            snprintf(buf, cap, "%s", s);
    }
    return n;
}

static void verdict(mrs_json_builder *b, cJSON *root, const mrs_control_study_result *r)
{
    cJSON *v = mrs_json_arr(b, root, "verdict");
    char s[512];
    const size_t n = mrs_control_study_verdict(r, 0, NULL, 0);
    for (size_t i = 0; i < n; i++) {
        mrs_control_study_verdict(r, i, s, sizeof s);
        mrs_json_str(b, v, NULL, s);
    }
}

static mrs_status write_summary(const mrs_control_study_result *r, const char *dir,
                                const mrs_output_options *o, mrs_error *err)
{
    mrs_json_builder b;
    mrs_status st = mrs_json_builder_init(&b);
    if (st)
        return mrs_error_set(err, st, "control summary: out of memory");
    cJSON *root = b.root;
    mrs_json_str(&b, root, "mrsusp_version", mrs_version());
    if (o->command)
        mrs_json_str(&b, root, "command", o->command);
    const mrs_control_scenario *sc = &r->scenario;
    cJSON *so = mrs_json_obj(&b, root, "scenario");
    mrs_json_str(&b, so, "kind", mrs_scenario_name(sc->kind));
    mrs_json_num(&b, so, "duration_s", sc->duration);
    mrs_json_num(&b, so, "f0_hz", r->f0_hz);
    mrs_json_num(&b, so, "seed", (double)sc->seed);
    mrs_json_num(&b, so, "plant_fs_hz", sc->sim.fs);
    cJSON *cs = mrs_json_obj(&b, root, "controllers");
    for (size_t k = 0; k < r->n_entries; k++)
        entry_json(&b, mrs_json_obj(&b, cs, r->entries[k].name), &r->entries[k]);
    cJSON *ps = mrs_json_obj(&b, root, "passive_sweep");
    mrs_json_nums(&b, ps, "current_a", r->passive_current, r->n_passive);
    mrs_json_nums(&b, ps, "rms_a_sf", r->passive_rms, r->n_passive);
    mrs_json_nums(&b, ps, "rms_a_sf_wk", r->passive_rms_wk, r->n_passive);
    mrs_json_nums(&b, ps, "harmonic_a_sf", r->passive_harmonic, r->n_passive);
    mrs_json_num(&b, ps, "best_current_a",
                 r->n_passive ? r->passive_current[r->passive_best] : NAN);
    cJSON *pa = mrs_json_obj(&b, root, "paths");
    for (int k = 0; k < 2; k++)
        path_json(&b, mrs_json_obj(&b, pa, k ? "l" : "r"), &r->models[k], &r->vs_linear[k]);
    cJSON *rb = mrs_json_obj(&b, root, "robustness");
    mrs_json_num(&b, rb, "delayed_samples", (double)r->delayed_samples);
    const double fs = r->models[0].fs;
    mrs_json_num(&b, rb, "delayed_phase_error_deg_at_f0",
                 isfinite(r->f0_hz) ? 360.0 * r->f0_hz * (double)r->delayed_samples / fs : NAN);
    cJSON *lc = mrs_json_obj(&b, root, "linear_car");
    for (size_t k = 0; k < r->n_linear; k++) {
        cJSON *l = mrs_json_obj(&b, lc, r->linear[k].name);
        mrs_json_num(&b, l, "attenuation_db", r->linear[k].attenuation_db);
        mrs_json_num(&b, l, "model_phase_error_deg", r->linear[k].model_phase_error_deg);
        mrs_json_bool(&b, l, "converged", r->linear[k].converged);
    }
    mrs_json_num(&b, root, "time_s", r->time_s);
    verdict(&b, root, r);
    char path[4096];
    st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (!st)
        st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

/* ---- figures ------------------------------------------------------------------------- */

static mrs_status finish_plot(mrs_plot *pl, mrs_status st, const char *dir, const char *name,
                              const mrs_output_options *o, mrs_error *err)
{
    if (!st)
        mrs_plot_set_render(pl, o->render != 0);
    if (!st)
        st = mrs_plot_write(pl, dir, name, err);
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status fig_psd(const mrs_control_study_result *r, const char *dir,
                          const mrs_output_options *o, mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create("Body acceleration a_sf per controller (Welch PSD)", err);
    if (!pl)
        return err->code;
    size_t p0;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_set_labels(pl, p0, "f [Hz]", "PSD of a_sf [(m/s^2)^2/Hz]", err);
    if (!st) st = mrs_plot_set_log(pl, p0, false, true, err);
    for (size_t k = 0; k < r->n_entries && !st; k++)
        if (r->entries[k].n_psd > 1)
            st = mrs_plot_add_series(pl, p0, r->entries[k].psd_f + 1, r->entries[k].psd + 1,
                                     r->entries[k].n_psd - 1, r->entries[k].name,
                                     MRS_PLOT_LINES, err);
    return finish_plot(pl, st, dir, "psd", o, err);
}

static mrs_status fig_running(const mrs_control_study_result *r, const char *dir,
                              const mrs_output_options *o, mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create("Running RMS of a_sf (convergence)", err);
    if (!pl)
        return err->code;
    size_t p0;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_set_labels(pl, p0, "t [s]", "running RMS of a_sf [m/s^2]", err);
    for (size_t k = 0; k < r->n_entries && !st; k++) {
        const mrs_control_entry *e = &r->entries[k];
        double *t = mrs_malloc(e->n_running * sizeof *t);
        if (!t)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t i = 0; !st && i < e->n_running; i++)
            t[i] = (double)i * e->running_dt;
        if (!st && e->n_running)
            st = mrs_plot_add_series(pl, p0, t, e->running_rms, e->n_running, e->name,
                                     MRS_PLOT_LINES, err);
        mrs_free(t);
    }
    return finish_plot(pl, st, dir, "running_rms", o, err);
}

static mrs_status fig_currents(const mrs_control_study_result *r, const char *dir,
                               const mrs_output_options *o, mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create("Commanded currents (1 s of the evaluation span)", err);
    if (!pl)
        return err->code;
    size_t p[2];
    mrs_status st = mrs_plot_add_panel(pl, &p[0], err);
    if (!st) st = mrs_plot_add_panel(pl, &p[1], err);
    if (!st) st = mrs_plot_set_labels(pl, p[0], NULL, "i_fr [A]", err);
    if (!st) st = mrs_plot_set_labels(pl, p[1], "t [s]", "i_fl [A]", err);
    if (!st) mrs_plot_set_shared_x(pl, true);
    for (size_t k = 0; k < r->n_entries && !st; k++) {
        const mrs_control_entry *e = &r->entries[k];
        double *t = mrs_malloc((e->n_zoom ? e->n_zoom : 1) * sizeof *t);
        if (!t)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t i = 0; !st && i < e->n_zoom; i++)
            t[i] = e->zoom_t0 + (double)i * e->zoom_dt;
        for (int b = 0; b < 2 && !st && e->n_zoom; b++)
            st = mrs_plot_add_series(pl, p[b], t, e->i_zoom[b], e->n_zoom, e->name,
                                     MRS_PLOT_LINES, err);
        mrs_free(t);
    }
    return finish_plot(pl, st, dir, "currents", o, err);
}

static mrs_status fig_weights(const mrs_control_study_result *r, const char *dir,
                              const mrs_output_options *o, mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create("FxLMS weight norm (damper fr, fl)", err);
    if (!pl)
        return err->code;
    size_t p0;
    mrs_status st = mrs_plot_add_panel(pl, &p0, err);
    if (!st) st = mrs_plot_set_labels(pl, p0, "t [s]", "||w|| [N]", err);
    int any = 0;
    for (size_t k = 0; k < r->n_entries && !st; k++) {
        const mrs_control_entry *e = &r->entries[k];
        if (!e->n_weights || !e->n_snapshots)
            continue;
        double *t = mrs_malloc(e->n_snapshots * sizeof *t);
        double *w = mrs_malloc(e->n_snapshots * sizeof *w);
        if (!t || !w)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t s = 0; !st && s < e->n_snapshots; s++) {
            double q = 0.0;
            for (size_t i = 0; i < e->n_weights; i++)
                q += e->weights[s * e->n_weights + i] * e->weights[s * e->n_weights + i];
            t[s] = 0.1 * (double)s;
            w[s] = sqrt(q);
        }
        if (!st)
            st = mrs_plot_add_series(pl, p0, t, w, e->n_snapshots, e->name, MRS_PLOT_LINES, err);
        any = 1;
        mrs_free(t);
        mrs_free(w);
    }
    if (!any) {
        mrs_plot_destroy(pl);
        return st;
    }
    return finish_plot(pl, st, dir, "weights", o, err);
}

mrs_status mrs_control_study_write(const mrs_control_study_result *r, const char *dir,
                                   const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!r || !dir)
        return mrs_error_set(err, MRS_EINVAL, "control study files: NULL argument");
    mrs_output_options def;
    if (!o) {
        mrs_output_options_default(&def);
        o = &def;
    }
    mrs_status st = write_summary(r, dir, o, err);
    char sub[4096], path[4096];
    if (!st)
        st = mrs_path_join(sub, sizeof sub, dir, "spath", err);
    if (!st)
        st = mrs_make_dir(sub, err);
    const mrs_spath_model *models[2] = {&r->models[0], &r->models[1]};
    const mrs_spath_fit_report *reports[2] = {&r->reports[0], &r->reports[1]};
    mrs_output_options so = *o;
    so.f_max_plot = 0.0;
    if (!st)
        st = mrs_spath_write(sub, models, reports, 2, &so, err);
    if (!st)
        st = mrs_path_join(path, sizeof path, sub, "frf.csv", err);
    if (!st)
        st = mrs_frf_write(r->frf, path, err);
    if (!st && o->figures) {
        st = fig_psd(r, dir, o, err);
        if (!st)
            st = fig_running(r, dir, o, err);
        if (!st)
            st = fig_currents(r, dir, o, err);
        if (!st)
            st = fig_weights(r, dir, o, err);
    }
    return st;
}
