/* Replay (replay.h, issue 14): the model run with a recording's own inputs on
 * its time axis and compared with it channel by channel — the time-domain
 * validation beside the frequency-domain fit (the paper's Fig. 12). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/plot.h"
#include "mrsusp/replay.h"

void mrs_replay_options_default(mrs_replay_options *o)
{
    memset(o, 0, sizeof *o);
    mrs_drive_options_default(&o->drive);
    mrs_sim_config_default(&o->sim);
    o->sim.record_truth = 1;
    o->skip = 0.0;
    o->zoom_length = 0.5;
    o->zoom_start = -1.0;
}

void mrs_replay_result_free(mrs_replay_result *res)
{
    if (!res)
        return;
    mrs_drive_free(&res->drive);
    memset(res, 0, sizeof *res);
}

/* Inputs of the model: replayed, not compared. */
static int is_input(const char *name)
{
    return !strcmp(name, "t") || !strncmp(name, "i_", 2) || !strncmp(name, "f_exc_", 6) ||
           !strncmp(name, "z_r_", 4);
}

static void compare(const double *meas, const double *sim, size_t i0, size_t i1,
                    mrs_replay_channel *c)
{
    const double n = (double)(i1 - i0);
    double mm = 0.0, ms = 0.0;
    for (size_t i = i0; i < i1; i++) {
        mm += meas[i];
        ms += sim[i];
    }
    mm /= n;
    ms /= n;
    double smm = 0.0, sss = 0.0, sms = 0.0, srr = 0.0, rmax = 0.0;
    const double off = ms - mm;
    for (size_t i = i0; i < i1; i++) {
        const double a = meas[i] - mm, b = sim[i] - ms, r = sim[i] - meas[i];
        smm += a * a;
        sss += b * b;
        sms += a * b;
        srr += (r - off) * (r - off);
        rmax = fmax(rmax, fabs(r));
    }
    c->offset = off;
    c->rms_residual = sqrt(srr / n);
    c->rms_measured = sqrt(smm / n);
    c->nrmse = c->rms_measured > 0.0 ? c->rms_residual / c->rms_measured : INFINITY;
    c->correlation = smm > 0.0 && sss > 0.0 ? fmax(-1.0, fmin(1.0, sms / sqrt(smm * sss))) : NAN;
    c->max_abs_residual = rmax;
}

mrs_status mrs_replay_run(const mrs_recording *rec, const mrs_params *p,
                          const mrs_replay_options *o_in, mrs_recording **out_sim,
                          mrs_replay_result *res, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out_sim)
        *out_sim = NULL;
    if (res)
        memset(res, 0, sizeof *res);
    if (!rec || !p || !out_sim || !res)
        return mrs_error_set(err, MRS_EINVAL, "replay: NULL argument");
    const double t_start = mrs_clock_seconds();
    mrs_replay_options o;
    if (o_in)
        o = *o_in;
    else
        mrs_replay_options_default(&o);
    const double fs = mrs_recording_fs(rec), T = (double)mrs_recording_length(rec) / fs;
    if (o.drive.decimate != 1)
        return mrs_error_set(err, MRS_EINVAL, "replay: drive.decimate = %u: the replay runs at "
                             "the recording's own rate (1)", o.drive.decimate);
    if (!(o.skip >= 0.0 && o.skip < T))
        return mrs_error_set(err, MRS_EINVAL, "replay: skip = %g s outside [0, %g) (the "
                             "recording's length)", o.skip, T);
    if (!(o.zoom_length > 0.0 && isfinite(o.zoom_length)))
        return mrs_error_set(err, MRS_EINVAL, "replay: zoom_length = %g s must be > 0",
                             o.zoom_length);
    if (!isfinite(o.zoom_start))
        return mrs_error_set(err, MRS_EINVAL, "replay: zoom_start is not finite");
    /* The model itself is compared: every channel recorded, no sensor noise
     * or quantisation, whatever the caller's sensor settings. */
    mrs_sim_config cfg = o.sim;
    cfg.record_truth = 1;
    cfg.noise_current = cfg.noise_force = cfg.noise_lvdt = cfg.noise_accel = 0.0;
    cfg.quant_bits = 0;
    /* a recording mrsusp made says how it was integrated and settled */
    if (mrs_drive_own_start(rec)) {
        mrs_status st = mrs_sim_config_from_meta(&cfg, rec,
                                                 MRS_SIM_META_NUMERICS | MRS_SIM_META_CURRENTS,
                                                 err);
        if (st)
            return mrs_error_prefix(err, "replay: the recording's own numerics: ");
        /* the currents it generated itself settled at their nominal values */
        cfg.ext_settle_nominal = 0;
        for (int k = 0; k < 4; k++) {
            char key[32];
            snprintf(key, sizeof key, "ext_current_%s", mrs_corner_name((size_t)k));
            const char *v = mrs_recording_meta(rec, key);
            if (v && !strcmp(v, "none"))
                cfg.ext_settle_nominal |= 1u << k;
        }
    }
    cfg.fs = fs;
    mrs_status st = mrs_drive_from_recording(rec, p, &cfg, &o.drive, &res->drive, err);
    if (st)
        return st;
    mrs_drive_config(&res->drive, &cfg);
    mrs_recording *sim = NULL;
    st = mrs_sim_run(p, &cfg, &o.progress, &sim, &res->report, err);
    if (st) {
        mrs_replay_result_free(res);
        return mrs_error_prefix(err, "replay: ");
    }
    mrs_recording_set_t0(sim, mrs_recording_t0(rec));
    const double *t_meas = mrs_recording_get(rec, "t");
    const long kt = mrs_recording_find(sim, "t");
    if (t_meas && kt >= 0) /* the recording's own time axis */
        memcpy(mrs_recording_channel_data(sim, (size_t)kt), t_meas,
               mrs_recording_length(rec) * sizeof *t_meas);
    st = mrs_recording_set_meta(sim, "replay_of",
                                mrs_recording_source(rec) ? mrs_recording_source(rec) : "?", err);
    if (!st)
        st = mrs_recording_set_meta(sim, "drive", res->drive.note, err);
    const size_t N = mrs_recording_length(rec), i0 = (size_t)ceil(o.skip * fs);
    for (size_t k = 0; !st && k < mrs_recording_channel_count(sim); k++) {
        const char *name = mrs_recording_channel_name(sim, k);
        const double *m = mrs_recording_get(rec, name);
        if (is_input(name) || !m || res->n_channels >= MRS_REPLAY_MAX_CHANNELS)
            continue;
        mrs_replay_channel *c = &res->channels[res->n_channels++];
        snprintf(c->name, sizeof c->name, "%s", name);
        snprintf(c->unit, sizeof c->unit, "%s", mrs_recording_channel_unit(sim, k));
        compare(m, mrs_recording_channel_data_const(sim, k), i0, N, c);
    }
    if (!st && res->n_channels == 0)
        st = mrs_error_set(err, MRS_ENOTFOUND,
                           "replay: %s has none of the model's outputs (F_sa_fr, F_sa_fl, "
                           "z_sa_fr, z_sa_fl, a_sf, ...) to compare with (name them with --map)",
                           mrs_recording_source(rec) ? mrs_recording_source(rec) : "the recording");
    if (st) {
        mrs_recording_destroy(sim);
        mrs_replay_result_free(res);
        return st;
    }
    const double t0 = mrs_recording_t0(rec);
    res->t_from = t0 + (double)i0 / fs;
    res->t_to = t0 + (double)(N - 1) / fs;
    const double zl = fmin(o.zoom_length, res->t_to - res->t_from);
    res->zoom_from = o.zoom_start >= 0.0 ? fmax(res->t_from, fmin(t0 + o.zoom_start,
                                                                  res->t_to - zl))
                                         : 0.5 * (res->t_from + res->t_to - zl);
    res->zoom_to = res->zoom_from + zl;
    res->time_s = mrs_clock_seconds() - t_start;
    *out_sim = sim;
    return MRS_OK;
}

/* ---- files --------------------------------------------------------------------------- */

static mrs_status write_json(const mrs_replay_result *res, const char *dir,
                             const mrs_output_options *o, mrs_error *err)
{
    mrs_json_builder b;
    mrs_status st = mrs_json_builder_init(&b);
    if (st)
        return mrs_error_set(err, st, "replay: out of memory");
    mrs_json_str(&b, b.root, "mrsusp_version", mrs_version());
    if (o && o->command)
        mrs_json_str(&b, b.root, "command", o->command);
    cJSON *d = mrs_json_obj(&b, b.root, "drive");
    mrs_json_str(&b, d, "source", mrs_drive_source_name(res->drive.source));
    mrs_json_str(&b, d, "note", res->drive.note);
    mrs_json_num(&b, d, "lead_in_s", res->drive.lead_in);
    if (res->drive.source == MRS_DRIVE_ESTIMATE) {
        mrs_json_nums(&b, d, "estimated_amplitude_m", res->drive.amplitude_m, 2);
        mrs_json_nums(&b, d, "estimated_phase_rad", res->drive.phase_rad, 2);
    }
    const double span[2] = {res->t_from, res->t_to};
    mrs_json_nums(&b, b.root, "compared_s", span, 2);
    mrs_json_str(&b, b.root, "definitions",
                 "offset = mean(simulated - measured); rms_residual = RMS of simulated - "
                 "measured about that offset; rms_measured = RMS of the measured channel about "
                 "its mean; nrmse = rms_residual / rms_measured; correlation: Pearson; "
                 "max_abs_residual with the offset");
    cJSON *chs = mrs_json_obj(&b, b.root, "channels");
    for (size_t k = 0; k < res->n_channels; k++) {
        const mrs_replay_channel *c = &res->channels[k];
        cJSON *x = mrs_json_obj(&b, chs, c->name);
        mrs_json_str(&b, x, "unit", c->unit);
        mrs_json_num(&b, x, "offset", c->offset);
        mrs_json_num(&b, x, "rms_residual", c->rms_residual);
        mrs_json_num(&b, x, "rms_measured", c->rms_measured);
        mrs_json_num(&b, x, "nrmse", c->nrmse);
        mrs_json_num(&b, x, "correlation", c->correlation);
        mrs_json_num(&b, x, "max_abs_residual", c->max_abs_residual);
    }
    mrs_json_num(&b, b.root, "time_s", res->time_s);
    char path[4096];
    st = mrs_path_join(path, sizeof path, dir, "comparison.json", err);
    if (!st)
        st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

static mrs_status write_csv(const mrs_replay_result *res, const char *dir,
                            const mrs_output_options *o, mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "comparison.csv", err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return st ? st : err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "# mrsusp_version = %s\n", mrs_version());
    if (o && o->command)
        fprintf(f, "# command = %s\n", o->command);
    fprintf(f, "# drive = %s\n# compared = %.17g to %.17g s\n", res->drive.note, res->t_from,
            res->t_to);
    fprintf(f, "channel,unit,offset,rms_residual,rms_measured,nrmse,correlation,"
               "max_abs_residual\n");
    for (size_t k = 0; k < res->n_channels; k++) {
        const mrs_replay_channel *c = &res->channels[k];
        fprintf(f, "%s,%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", c->name, c->unit, c->offset,
                c->rms_residual, c->rms_measured, c->nrmse, c->correlation, c->max_abs_residual);
    }
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* The overlay panels: a_sf, the front forces, the front deflections, and the
 * damper forces when both recordings have them. */
static const struct {
    const char *label;
    const char *ch[2];
} PANELS[4] = {{"a_sf [m/s^2]", {"a_sf", NULL}},
               {"F_sa [N]", {"F_sa_fr", "F_sa_fl"}},
               {"z_sa [m]", {"z_sa_fr", "z_sa_fl"}},
               {"F_mr [N]", {"F_mr_fr", "F_mr_fl"}}};

static mrs_status overlay(const mrs_recording *meas, const mrs_recording *sim,
                          const mrs_replay_result *res, double from, double to,
                          const char *dir, const char *base, const char *title,
                          const mrs_output_options *o, mrs_error *err)
{
    const double fs = mrs_recording_fs(meas), t0 = mrs_recording_t0(meas);
    const size_t N = mrs_recording_length(meas);
    size_t i0 = (size_t)fmax(0.0, ceil((from - t0) * fs)), i1 = (size_t)floor((to - t0) * fs) + 1;
    if (i1 > N)
        i1 = N;
    if (i1 <= i0 + 1)
        return MRS_OK;
    /* at most 20000 points per series: every q-th sample (the zoom is whole) */
    const size_t q = (i1 - i0) / 20000 + 1, n = (i1 - i0 + q - 1) / q;
    mrs_plot *pl = mrs_plot_create(title, err);
    double *x = mrs_malloc(n * sizeof *x), *y = mrs_malloc(n * sizeof *y);
    mrs_status st = pl && x && y ? MRS_OK
                                 : (pl ? mrs_error_set(err, MRS_ENOMEM, "out of memory") : err->code);
    for (size_t i = 0; !st && i < n; i++)
        x[i] = t0 + (double)(i0 + i * q) / fs;
    size_t npan = 0;
    for (int P = 0; P < 4 && !st; P++) {
        int have = 0;
        for (int c = 0; c < 2 && PANELS[P].ch[c]; c++)
            for (size_t k = 0; k < res->n_channels; k++)
                have |= !strcmp(res->channels[k].name, PANELS[P].ch[c]);
        if (!have)
            continue;
        size_t pan;
        st = mrs_plot_add_panel(pl, &pan, err);
        if (!st)
            st = mrs_plot_set_labels(pl, pan, "t [s]", PANELS[P].label, err);
        for (int c = 0; c < 2 && PANELS[P].ch[c] && !st; c++) {
            const double *m = mrs_recording_get(meas, PANELS[P].ch[c]);
            const double *s = mrs_recording_get(sim, PANELS[P].ch[c]);
            if (!m || !s)
                continue;
            char lab[64];
            for (size_t i = 0; i < n; i++)
                y[i] = m[i0 + i * q];
            snprintf(lab, sizeof lab, "%s measured", PANELS[P].ch[c]);
            st = mrs_plot_add_series(pl, pan, x, y, n, lab, MRS_PLOT_LINES, err);
            for (size_t i = 0; !st && i < n; i++)
                y[i] = s[i0 + i * q];
            snprintf(lab, sizeof lab, "%s simulated", PANELS[P].ch[c]);
            if (!st)
                st = mrs_plot_add_series(pl, pan, x, y, n, lab, MRS_PLOT_DASHED, err);
        }
        npan++;
    }
    if (!st && npan) {
        mrs_plot_set_shared_x(pl, true);
        mrs_plot_set_render(pl, o->render != 0);
        st = mrs_plot_write(pl, dir, base, err);
    }
    mrs_plot_destroy(pl);
    mrs_free(x);
    mrs_free(y);
    return st;
}

mrs_status mrs_replay_write(const mrs_recording *measured, const mrs_recording *simulated,
                            const mrs_replay_result *res, const char *dir,
                            const mrs_output_options *o_in, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!measured || !simulated || !res || !dir)
        return mrs_error_set(err, MRS_EINVAL, "replay: NULL argument");
    mrs_output_options o;
    if (o_in)
        o = *o_in;
    else
        mrs_output_options_default(&o);
    mrs_status st = write_json(res, dir, &o, err);
    if (!st)
        st = write_csv(res, dir, &o, err);
    if (!st && o.figures)
        st = overlay(measured, simulated, res, res->t_from, res->t_to, dir, "replay",
                     "Replay: measured vs simulated", &o, err);
    if (!st && o.figures) {
        char title[128];
        snprintf(title, sizeof title, "Replay: measured vs simulated, %.3f-%.3f s",
                 res->zoom_from, res->zoom_to);
        st = overlay(measured, simulated, res, res->zoom_from, res->zoom_to, dir, "replay_zoom",
                     title, &o, err);
    }
    return st ? mrs_error_prefix(err, "replay: ") : MRS_OK;
}
