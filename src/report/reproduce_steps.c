/* The reproduction's optional steps (reproduce.c runs them after the
 * experiments): the model fit on configuration 2 (fit.h, Fig. 12), the load
 * study (load_study.h, Figs. 13–14) and the damper figures (damper.h, Figs.
 * 4 and 8, drawn by the damper module's own figure functions). A step that
 * fails is a note; the run goes on. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/core.h"
#include "mrsusp/damper.h"
#include "mrsusp/fit.h"
#include "mrsusp/load_study.h"
#include "mrsusp/recording.h"
#include "mrsusp/replay.h"
#include "report_internal.h"
#include "reproduce_internal.h"

#define PATH_CAP 4096

/* ---- the load study ---------------------------------------------------------- */

/* The SPEC §9 numbers of the load study's first loaded case. */
static void load_numbers(const mrs_load_study_result *lr, repro_load *L)
{
    L->ran = 1;
    const mrs_load_compare *le = &lr->exp_cmp[0], *ll = &lr->lin_cmp[0];
    L->m_unloaded = lr->has_experiment ? le->m_unloaded : ll->m_unloaded;
    L->m_loaded = lr->has_experiment ? le->m_loaded : ll->m_loaded;
    for (int b = 0; b < 2; b++) {
        if (lr->has_experiment) {
            L->first_res_unloaded[b] = lr->exp_unloaded.first_resonance_hz[b];
            L->first_res_loaded[b] = lr->exp_loaded[0].first_resonance_hz[b];
            L->magnitude_ratio[b] = le->magnitude_ratio[b];
            L->max_phase_change_deg[b] = le->max_abs_phase_change_deg[b];
            L->max_phase_change_hz[b] = le->max_abs_phase_change_at_hz[b];
            L->phase_change_at_loaded_res_deg[b] = le->phase_change_at_loaded_resonance_deg[b];
            L->phase_change_at_loaded_res_hz[b] = le->phase_change_at_loaded_resonance_bin_hz[b];
            L->fxlms_ok[b] = le->fxlms_condition_met[b];
        }
        L->lin_first_res_unloaded[b] = lr->lin_unloaded.first_resonance_hz[b];
        L->lin_first_res_loaded[b] = lr->lin_loaded[0].first_resonance_hz[b];
        L->lin_magnitude_ratio[b] = ll->magnitude_ratio[b];
        L->lin_max_phase_change_deg[b] = ll->max_abs_phase_change_deg[b];
        L->lin_max_phase_change_hz[b] = ll->max_abs_phase_change_at_hz[b];
        L->lin_phase_change_at_loaded_res_deg[b] = ll->phase_change_at_loaded_resonance_deg[b];
        L->lin_fxlms_ok[b] = ll->fxlms_condition_met[b];
    }
}

void repro_step_load_study(const mrs_params *p, const mrs_reproduce_options *o,
                            const char *dir, mrs_reproduce_result *res, progress *pg)
{
    double t0 = mrs_clock_seconds();
    mrs_error e = {0};
    mrs_load_study_options lo;
    mrs_load_study_options_default(&lo);
    repro_base_config(o, &lo.sim);
    mrs_sim_config_paper_currents(&lo.sim, 2, NULL);
    lo.sim.seed = o->seed + 2; /* the same realisation as config 2 */
    repro_ident_settings(o, &lo.ident);
    mrs_progress cb = {repro_progress_cb, pg};
    mrs_load_study_result *lr = NULL;
    char sub[PATH_CAP];
    mrs_status st = mrs_load_study_run(p, &lo, &cb, &lr, &e);
    if (!st)
        st = repro_sub_dir(sub, sizeof sub, dir, "load_study", &e);
    if (!st) {
        mrs_output_options oo;
        repro_step_output(o, &oo);
        st = mrs_load_study_write(lr, sub, &oo, &e);
    }
    if (!st)
        load_numbers(lr, &res->load);
    else if (!pg->stopped)
        repro_note(res, "load study failed: %s", e.msg);
    mrs_load_study_result_free(lr);
    res->load.time = mrs_clock_seconds() - t0;
}

/* ---- the damper figures (Figs. 4, 8) ------------------------------------------- */

/* The Fig. 4 loops (damper.h defaults), their numbers and the figure. */
static void damper_loops(const mrs_params *p, const mrs_reproduce_options *o,
                         const char *figdir, mrs_reproduce_result *res, progress *pg)
{
    repro_damper *D = &res->damper;
    mrs_error e = {0};
    mrs_damper_sine_case cases[10];
    size_t n = mrs_damper_default_cases(cases, 10);
    mrs_damper_loop loops[10];
    memset(loops, 0, sizeof loops);
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < n && !st; i++) {
        st = mrs_damper_sine_loop(p, &cases[i], 400, &loops[i], &e);
        if (!st) {
            D->loop_frequency[i] = cases[i].frequency_hz;
            D->loop_amplitude[i] = cases[i].amplitude_m;
            D->loop_current[i] = cases[i].current_a;
            D->loop_peak_force[i] = loops[i].peak_force_n;
            D->loop_width_velocity[i] = loops[i].width_velocity;
        }
        if (repro_progress_report(pg, 0.3 * (double)(i + 1) / (double)n))
            st = MRS_EINTERRUPTED;
    }
    if (!st) {
        D->n_loops = n;
        mrs_output_options oo;
        repro_step_output(o, &oo);
        st = mrs_damper_plot_loops(loops, n, MRS_DAMPER_LOOP_VELOCITY, figdir, "fig04_loops",
                                   &oo, &e);
        if (!st)
            D->ran_loops = 1;
    }
    if (st && !pg->stopped)
        repro_note(res, "damper loops (Fig. 4) failed: %s", e.msg);
    for (size_t i = 0; i < n; i++)
        mrs_damper_loop_free(&loops[i]);
}

/* The modulation numbers: sidebands per band, harmonics of the 25 Hz band
 * and of the constant current. */
static void modulation_numbers(const mrs_damper_mod_result *mr, repro_damper *D)
{
    const mrs_damper_mod_case *cst = NULL;
    for (size_t c = 0; c < mr->ncases; c++) {
        const mrs_damper_mod_case *mc = &mr->cases[c];
        if (mc->bandwidth_hz <= 0) {
            cst = mc;
            continue;
        }
        if (D->n_bw < 3) {
            D->bandwidth_hz[D->n_bw] = mc->bandwidth_hz;
            D->sideband_lo_hz[D->n_bw] = mc->sideband_lo_hz;
            D->sideband_hi_hz[D->n_bw] = mc->sideband_hi_hz;
            D->n_bw++;
        }
        if (fabs(mc->bandwidth_hz - 25.0) < 1e-9)
            for (int h = 0; h < 5; h++) {
                D->harmonic_hz[h] = mc->harmonic_hz[h];
                D->harmonic_psd[h] = mc->harmonic_psd[h];
            }
    }
    if (cst)
        for (int h = 0; h < 5; h++)
            D->harmonic_psd_const[h] = cst->harmonic_psd[h];
}

static void damper_modulation(const mrs_params *p, const mrs_reproduce_options *o,
                              const char *figdir, mrs_reproduce_result *res)
{
    mrs_error e = {0};
    mrs_damper_mod_options mo;
    mrs_damper_mod_options_default(&mo);
    mo.seed = o->seed;
    if (o->quick)
        mo.duration_s = 16.0;
    static const double bws[3] = {5.0, 11.0, 25.0};
    mrs_damper_mod_result mr;
    memset(&mr, 0, sizeof mr);
    mrs_status st = mrs_damper_modulation(p, &mo, bws, 3, &mr, &e);
    if (!st) {
        modulation_numbers(&mr, &res->damper);
        mrs_output_options oo;
        repro_step_output(o, &oo);
        st = mrs_damper_plot_modulation(&mr, figdir, "fig08_modulation", &oo, &e);
        if (!st)
            res->damper.ran_modulation = 1;
    }
    if (st)
        repro_note(res, "damper modulation (Fig. 8) failed: %s", e.msg);
    mrs_damper_mod_result_free(&mr);
}

void repro_step_damper(const mrs_params *p, const mrs_reproduce_options *o, const char *figdir,
                        mrs_reproduce_result *res, progress *pg)
{
    double t0 = mrs_clock_seconds();
    damper_loops(p, o, figdir, res, pg);
    if (pg->stopped)
        return;
    damper_modulation(p, o, figdir, res);
    repro_progress_report(pg, 1.0);
    res->damper.time = mrs_clock_seconds() - t0;
}

/* ---- the fit --------------------------------------------------------------------- */

/* The start of the fit: Table 2 with four values put off (the issue's
 * recovery check); the fit has to find Table 2 back from config 2. */
static const struct {
    const char *key;
    double factor;
} FIT_OFFSETS[] = {{"c_us", 1.5}, {"k_t_fr", 0.8}, {"zeta_res", 2.0}, {"g_res", 1.3}};

/* @p start = @p p with the FIT_OFFSETS applied (a group key scales every
 * member), @p list their keys for mrs_fit_set_params. */
static mrs_status fit_start(const mrs_params *p, mrs_params *start, char *list, size_t cap,
                            mrs_error *err)
{
    *start = *p;
    list[0] = '\0';
    mrs_status st = MRS_OK;
    for (size_t k = 0; k < sizeof FIT_OFFSETS / sizeof FIT_OFFSETS[0] && !st; k++) {
        snprintf(list + strlen(list), cap - strlen(list), "%s%s", k ? "," : "",
                 FIT_OFFSETS[k].key);
        char members[MRS_PARAMS_MAX_MEMBERS][MRS_PARAMS_KEY_SIZE];
        size_t nm = 0;
        st = mrs_params_members(FIT_OFFSETS[k].key, members, &nm, err);
        for (size_t q = 0; q < nm && !st; q++) {
            double v;
            st = mrs_params_get(start, members[q], &v, err);
            if (!st)
                st = mrs_params_set(start, members[q], v * FIT_OFFSETS[k].factor, err);
        }
    }
    return st;
}

/* The fit's settings: config 2's numerics (from its metadata) and pipeline
 * over the cropped window, two starts in parallel, a fixed budget. */
static mrs_status fit_settings(const mrs_reproduce_options *o, const mrs_recording *crop,
                               double window_start, double window_length, progress *pg,
                               mrs_fit_settings *fs_, mrs_error *err)
{
    repro_ident_settings(o, &fs_->ident);
    fs_->ident.window_start = window_start;
    fs_->ident.window_length = window_length;
    mrs_status st = mrs_sim_config_from_meta(&fs_->sim, crop, MRS_SIM_META_NUMERICS, err);
    fs_->sim.settle_time = o->quick ? 3.0 : 5.0;
    fs_->sim_decimate = 0; /* automatic: 5 at 10 kHz, 1 at the quick run's 2 kHz */
    fs_->starts = 2; /* the start point and one random start, in parallel */
    fs_->maxeval = o->quick ? 40 : 80;
    fs_->maxtime = 0.0; /* a time limit would make the result machine-dependent */
    fs_->seed = o->seed;
    fs_->progress.fn = repro_progress_cb; /* maps the fit's fraction into this step */
    fs_->progress.user = pg;
    return st;
}

static void fit_numbers(const mrs_fit_result *fr, const mrs_params *p,
                        mrs_reproduce_result *res)
{
    repro_fit *F = &res->fit;
    F->ran = 1;
    F->error_before = fr->error_before;
    F->error_after = fr->error_after;
    F->n_fitted = 0;
    for (size_t v = 0; v < fr->n_vars && F->n_fitted < 24; v++) {
        snprintf(F->keys[F->n_fitted], sizeof F->keys[0], "%s", fr->vars[v].key);
        F->values[F->n_fitted] = fr->vars[v].fitted[0];
        F->start[F->n_fitted] = fr->vars[v].start[0];
        double truth = NAN;
        if (mrs_params_get(p, fr->vars[v].member[0], &truth, NULL) == MRS_OK)
            F->truth[F->n_fitted] = truth;
        F->n_fitted++;
    }
    F->evaluations = fr->evaluations;
    if (fr->failed_evaluations)
        repro_note(res, "model fit: %zu of %zu evaluations failed (first: %s)",
                   fr->failed_evaluations, fr->evaluations, fr->failure_msg);
}

const char *const REPRO_REPLAY_CHANNELS[5] = {"a_sf", "F_sa_fr", "F_sa_fl", "z_sa_fr",
                                               "z_sa_fl"};

/* The time-domain check beside Fig. 12: config 2 replayed with the start and
 * the fitted model (as 'mrsusp simulate --replay'); the fitted model's
 * comparison and figures into DIR/fit/replay/. A failure is a note. */
static void fit_replay(const mrs_reproduce_options *o, const mrs_recording *crop,
                       const mrs_params *start, const mrs_params *fitted, const char *fitdir,
                       mrs_reproduce_result *res)
{
    repro_fit *F = &res->fit;
    for (int k = 0; k < 5; k++)
        F->replay_nrmse_start[k] = F->replay_nrmse_fitted[k] = NAN;
    mrs_replay_options ro;
    mrs_replay_options_default(&ro);
    mrs_error e = {0};
    mrs_status st = MRS_OK;
    char sub[PATH_CAP];
    for (int which = 0; which < 2 && !st; which++) {
        mrs_recording *sim = NULL;
        mrs_replay_result rr;
        st = mrs_replay_run(crop, which ? fitted : start, &ro, &sim, &rr, &e);
        for (size_t c = 0; !st && c < rr.n_channels; c++)
            for (int k = 0; k < 5; k++)
                if (!strcmp(rr.channels[c].name, REPRO_REPLAY_CHANNELS[k]))
                    (which ? F->replay_nrmse_fitted : F->replay_nrmse_start)[k] =
                        rr.channels[c].nrmse;
        if (!st && which)
            st = repro_sub_dir(sub, sizeof sub, fitdir, "replay", &e);
        if (!st && which) {
            mrs_output_options oo;
            repro_step_output(o, &oo);
            st = mrs_replay_write(crop, sim, &rr, sub, &oo, &e);
        }
        if (!st)
            mrs_replay_result_free(&rr);
        mrs_recording_destroy(sim);
    }
    if (st)
        repro_note(res, "time-domain replay of config 2 failed: %s", e.msg);
    else
        F->replay_ran = 1;
}

void repro_step_fit(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                     const mrs_recording *rec, mrs_reproduce_result *res, progress *pg)
{
    double t0 = mrs_clock_seconds();
    mrs_error e = {0};
    const repro_case *c2 = &res->cases[2];
    if (!rec || !c2->identified) {
        repro_note(res, "model fit not run: config 2 was not identified");
        return;
    }
    double fs = mrs_recording_fs(rec);
    size_t n = mrs_recording_length(rec);
    /* a second before the window: the fit's own lead-in (in phase with the
     * measured road, replay.h) lets the start transient die */
    double lead = 1.0;
    double w0 = c2->window_start, wl = c2->window_length;
    double a = fmax(0.0, w0 - lead), b = w0 + wl + 0.5;
    size_t i0 = (size_t)floor(a * fs), i1 = (size_t)fmin((double)n, ceil(b * fs));
    /* The fit drives the model with the recording's inputs over its whole
     * length: the analysis window plus a lead-in (instead of the 90 s run with
     * its spin-up) halves the cost of every evaluation without changing what
     * is compared. The window is then counted from the crop's start. */
    mrs_recording *crop = mrs_recording_slice(rec, i0, i1 - i0, &e);
    mrs_status st = crop ? MRS_OK : e.code;
    mrs_recording_set_t0(crop, 0.0);
    mrs_fit_settings fset;
    mrs_fit_settings_default(&fset);
    mrs_params start;
    char list[256];
    if (!st)
        st = fit_start(p, &start, list, sizeof list, &e);
    if (!st)
        st = mrs_fit_set_params(&fset, list, &e);
    if (!st)
        st = fit_settings(o, crop, w0 - a, wl, pg, &fset, &e);
    mrs_fit_result *fr = NULL;
    char sub[PATH_CAP];
    if (!st)
        st = mrs_fit_run(crop, &start, NULL, &fset, &fr, &e);
    if (!st)
        st = repro_sub_dir(sub, sizeof sub, dir, "fit", &e);
    if (!st) {
        mrs_output_options oo;
        repro_step_output(o, &oo);
        st = mrs_fit_write_outputs(fr, &fset, sub, &oo, &e);
    }
    if (!st)
        fit_numbers(fr, p, res);
    else if (!pg->stopped)
        repro_note(res, "model fit failed: %s", e.msg);
    if (!st)
        fit_replay(o, crop, &start, &fr->fitted, sub, res);
    mrs_fit_result_free(fr);
    mrs_recording_destroy(crop);
    res->fit.time = mrs_clock_seconds() - t0;
}

