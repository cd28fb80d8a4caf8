/* The case kinds: what a case of each kind runs (through the library, never
 * the CLI) and which numbers its summary.json holds. A kind is one entry of
 * KINDS: its groups of keys, defaults, checks, run, and declared outputs. */
#include <cjson/cJSON.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/spath.h"
#include "sweep_internal.h"

/* ---- declared outputs -------------------------------------------------------- */

/* The numbers of frf/ident_output.c's summary.json (test_sweep checks that
 * every number a case writes is declared here, and the other way round). */
static const char *const IDENTIFY_OUTPUTS[] = {
    "processing.fs_in_hz", "processing.decimation_factor", "processing.fs_hz",
    "processing.antialias_cutoff_hz", "processing.antialias_order",
    "processing.antialias_zero_phase", "processing.window_start_s",
    "processing.window_length_s", "processing.window_samples",
    "processing.spring_compensation.{input}.applied",
    "processing.spring_compensation.{input}.error_vs_true_force", "processing.f0_hz",
    "processing.band_halfwidth_hz", "processing.dc_removed", "processing.removed_bands_hz[#][#]",
    "welch.nperseg", "welch.noverlap", "welch.nfft", "welch.nsegments", "welch.df_hz",
    "welch.detrend_mean", "correlation.before.coefficient",
    "correlation.before.max_normalised_xcorr", "correlation.before.max_normalised_xcorr_lag_s",
    "correlation.after.coefficient", "correlation.after.max_normalised_xcorr",
    "correlation.after.max_normalised_xcorr_lag_s", "correlation.before.coefficient[#][#]",
    "correlation.before.max_normalised_xcorr[#][#]", "correlation.after.coefficient[#][#]",
    "correlation.after.max_normalised_xcorr[#][#]", "coherence.band_hz[#]", "coherence.mean",
    "coherence.min", "coherence.fraction_above_0_9", "coherence.fraction_above_0_99",
    "coherence.above_0_9_from_hz", "invalid_bins", "peaks.{input}[#].f_hz",
    "peaks.{input}[#].abs_h", "peaks.{input}[#].prominence_db", "minima.{input}[#].f_hz",
    "minima.{input}[#].abs_h", "minima.{input}[#].prominence_db", "max_abs_h.{input}.abs_h",
    "max_abs_h.{input}.f_hz",
    /* the simulation's report as the recording's metadata (numbers as text) */
    "recording_metadata.*", NULL};

/* loadstudy/load_study_output.c's summary.json: the comparison metrics under
 * four prefixes, and the set-up. */
static const char *const LOAD_OUTPUTS[] = {
#define LOAD_METRICS(P)                                                                            \
    P "first_resonance_hz.unloaded[#]", P "first_resonance_hz.loaded[#]",                          \
        P "first_resonance_shift_hz[#]", P "first_resonance_zeta.unloaded[#]",                     \
        P "first_resonance_zeta.loaded[#]", P "first_peak_hz.unloaded[#]",                         \
        P "first_peak_hz.loaded[#]", P "magnitude_ratio[#]",                                       \
        P "magnitude_ratio_quartiles[#][#]", P "mass_ratio", P "inverse_mass_ratio",               \
        P "max_abs_phase_change_deg[#]", P "max_abs_phase_change_at_hz[#]",                        \
        P "coherence_at_max_phase_change[#]", P "phase_change_at_loaded_resonance_deg[#]",         \
        P "phase_change_at_loaded_resonance_bin_hz[#]",                                            \
        P "loaded_resonance_in_analysed_band[#]", P "fxlms_condition_met",                         \
        P "fxlms_condition_met_per_path[#]", P "analysed_bins"
    LOAD_METRICS(""), LOAD_METRICS("linear_model."), LOAD_METRICS("per_mass[#].experiment."),
    LOAD_METRICS("per_mass[#].linear_model."),
#undef LOAD_METRICS
    "unloaded.m_s_kg", "unloaded.I_sp_kg_m2", "unloaded.I_sr_kg_m2", "loaded.m_s_kg",
    "loaded.I_sp_kg_m2", "loaded.I_sr_kg_m2", "masses_kg[#]", "inertia_scaled",
    "analysed_band_hz[#]", "excluded_bands_hz[#][#]", "harmonic_f0_hz",
    "resonance_search_band_hz[#]", "resonance_prominence_db", "linear_model.grid_hz[#]",
    "experiment.seed", "experiment.current_mean_a", "experiment.current_std_a",
    "experiment.current_bandwidth_hz", "experiment.fs_hz", "experiment.t_hold_s",
    "experiment.window_start_s", "experiment.window_length_s", "experiment.analysis_fs_hz",
    "experiment.nfft", "experiment.nsegments", "experiment.df_hz", "experiment.coherence_min",
    "experiment.coherence_drops[#].m_s_kg", "experiment.coherence_drops[#].f_lo_hz",
    "experiment.coherence_drops[#].f_hi_hz", "experiment.coherence_drops[#].min_coherence",
    "experiment.coherence_drops[#].at_hz",
    "experiment.coherence_drops[#].nearest_antiresonance_hz[#]", "coherence_drops[#].m_s_kg",
    "coherence_drops[#].f_lo_hz", "coherence_drops[#].f_hi_hz", "coherence_drops[#].min_coherence",
    "coherence_drops[#].at_hz", "coherence_drops[#].nearest_antiresonance_hz[#]",
    "per_mass[#].mass_kg", "per_mass[#].loaded.m_s_kg", "per_mass[#].loaded.I_sp_kg_m2",
    "per_mass[#].loaded.I_sr_kg_m2", "paper.first_resonance_hz.unloaded[#]",
    "paper.first_resonance_hz.loaded[#]", "paper.max_abs_phase_change_deg[#]",
    "paper.max_abs_phase_change_at_hz[#]", "paper.phase_change_at_loaded_resonance_deg[#]",
    "paper.fxlms_condition_met", NULL};

/* The control case's own summary.json (write_control_summary below). */
static const char *const CONTROL_OUTPUTS[] = {
    "metrics.rms_a_sf", "metrics.rms_a_sf_wk", "metrics.harmonic_a_sf",
    "metrics.rms_deflection_fr", "metrics.rms_tire_force_fr", "metrics.i_mean[#]",
    "metrics.i_min", "metrics.i_max", "metrics.convergence_time_s", "metrics.converged",
    "metrics.energy_requests", "metrics.energy_violations", "final_running_rms_a_sf",
    "duration_s", "paths.*.max_phase_error_deg", "paths.*.max_magnitude_error_db",
    "paths.*.fxlms_condition_met", "paths.*.criterion_met", "paths.*.first_resonance_hz",
    "paths.*.order", NULL};

/* ---- identify: simulate + identify ------------------------------------------------ */

static void identify_defaults(sw_inputs *in)
{
    mrs_sim_config_default(&in->sim);
    mrs_ident_settings_default(&in->ident);
}

static mrs_sim_config *identify_sim(sw_inputs *in) { return &in->sim; }
static mrs_ident_settings *identify_ident(sw_inputs *in) { return &in->ident; }

static mrs_status identify_check(const sw_inputs *in, mrs_error *err)
{
    mrs_status st = mrs_params_validate(&in->params, err);
    if (!st)
        st = mrs_sim_config_validate(&in->sim, &in->params, err);
    if (!st)
        st = mrs_ident_settings_validate(&in->ident, err);
    return st;
}

static mrs_status keep(const mrs_recording *rec, const char *dir, mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "recording.mat", err);
    return st ? st : mrs_recording_write(rec, path, NULL, err);
}

static mrs_status identify_run(const sw_inputs *in, const char *dir, const mrs_output_options *oo,
                               int keep_recording, const mrs_progress *progress, mrs_error *err)
{
    mrs_recording *rec = NULL;
    mrs_ident_result *res = NULL;
    mrs_status st = mrs_sim_run(&in->params, &in->sim, progress, &rec, NULL, err);
    if (!st)
        st = mrs_identify(rec, &in->params, &in->ident, &res, err);
    if (!st)
        st = mrs_ident_write_outputs(res, &in->ident, rec, dir, oo, err);
    if (!st && keep_recording)
        st = keep(rec, dir, err);
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    return st;
}

/* ---- load-study ---------------------------------------------------------------- */

static void load_defaults(sw_inputs *in) { mrs_load_study_options_default(&in->load); }
static mrs_sim_config *load_sim(sw_inputs *in) { return &in->load.sim; }
static mrs_ident_settings *load_ident(sw_inputs *in) { return &in->load.ident; }

static mrs_status load_check(const sw_inputs *in, mrs_error *err)
{
    mrs_status st = mrs_params_validate(&in->params, err);
    return st ? st : mrs_load_study_options_validate(&in->load, &in->params, err);
}

static mrs_status load_run(const sw_inputs *in, const char *dir, const mrs_output_options *oo,
                           int keep_recording, const mrs_progress *progress, mrs_error *err)
{
    (void)keep_recording;
    mrs_load_study_result *res = NULL;
    mrs_status st = mrs_load_study_run(&in->params, &in->load, progress, &res, err);
    if (!st)
        st = mrs_load_study_write(res, dir, oo, err);
    mrs_load_study_result_free(res);
    return st;
}

/* ---- control: the closed loop on the simulator --------------------------------------- */

static void control_defaults(sw_inputs *in)
{
    mrs_controller_config_default(&in->control);
    mrs_control_scenario_default(&in->scenario);
    mrs_control_loop_options_default(&in->loop);
    in->loop.record = 0;
    in->controller = mrs_controller_passive;
}

static mrs_sim_config *control_sim(sw_inputs *in) { return &in->scenario.sim; }

static int needs_paths(const mrs_controller_type *t)
{
    return t == mrs_controller_fxlms || t == mrs_controller_fxlms_broadband;
}

static mrs_status control_check(const sw_inputs *in, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = mrs_params_validate(&in->params, err);
    if (!st)
        st = mrs_sim_config_validate(&in->scenario.sim, &in->params, err);
    if (st)
        return st;
    /* the controller's settings: its own check, made by creating it (the
     * passive law needs no path models, which the run fits) */
    mrs_controller *c = mrs_controller_create(mrs_controller_passive, &in->control, err);
    st = c ? MRS_OK : err->code;
    mrs_controller_destroy(c);
    return st;
}

/* IIR models of H_r, H_l at the controller rate, fitted to the noise-free
 * paths of the linearised design car (SPEC §10: what an FxLMS controller
 * is designed with when no identified model is given). */
static mrs_status linear_paths(mrs_controller_config *cc, mrs_error *err)
{
    mrs_linear_model *lm = mrs_malloc(sizeof *lm);
    const double f_lo = 0.2, df = 0.05, f_hi = fmin(40.0, 0.45 * cc->fs);
    const size_t nf = (size_t)floor((f_hi - f_lo) / df + 1e-9) + 1;
    double *f = mrs_malloc(nf * sizeof *f), *re = mrs_malloc(2 * nf * sizeof *re),
           *im = mrs_malloc(2 * nf * sizeof *im);
    double complex *H = mrs_malloc(nf * sizeof *H);
    mrs_status st = lm && f && re && im && H ? MRS_OK
                                              : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; !st && k < nf; k++)
        f[k] = f_lo + df * (double)k;
    if (!st)
        st = mrs_linearize_force_paths(&cc->params, NULL, lm, err);
    if (!st)
        st = mrs_linear_model_frf(lm, f, nf, re, im, err);
    for (int b = 0; !st && b < 2; b++) {
        for (size_t k = 0; k < nf; k++)
            H[k] = re[k * 2 + (size_t)b] + I * im[k * 2 + (size_t)b];
        mrs_spath_options o;
        mrs_spath_options_default(&o);
        o.name = b ? "l" : "r";
        o.fs = cc->fs;
        st = mrs_spath_fit(f, H, NULL, NULL, nf, &o, &cc->path[b], NULL, err);
        if (st)
            mrs_error_prefix(err, "path models from the linearised car: ");
    }
    mrs_free(H);
    mrs_free(im);
    mrs_free(re);
    mrs_free(f);
    mrs_free(lm);
    return st;
}

static mrs_status file_paths(const char *path, mrs_controller_config *cc, mrs_error *err)
{
    for (int b = 0; b < 2; b++) {
        mrs_status st = mrs_spath_read(path, b ? "l" : "r", &cc->path[b], err);
        if (st)
            return st;
        if (fabs(cc->path[b].fs - cc->fs) > 1e-9 * cc->fs)
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: path '%s' is a model at %g Hz, the controller runs at %g Hz",
                                 path, b ? "l" : "r", cc->path[b].fs, cc->fs);
    }
    return MRS_OK;
}

static void paths_json(mrs_json_builder *b, cJSON *root, const mrs_controller_config *cc)
{
    cJSON *ps = mrs_json_obj(b, root, "paths");
    for (int k = 0; k < 2; k++) {
        const mrs_spath_model *m = &cc->path[k];
        cJSON *o = mrs_json_obj(b, ps, k ? "l" : "r");
        mrs_json_num(b, o, "max_phase_error_deg", m->max_phase_error_deg);
        mrs_json_num(b, o, "max_magnitude_error_db", m->max_magnitude_error_db);
        mrs_json_bool(b, o, "fxlms_condition_met", m->fxlms_condition_met);
        mrs_json_bool(b, o, "criterion_met", m->criterion_met);
        mrs_json_num(b, o, "first_resonance_hz", m->first_resonance_hz);
        mrs_json_num(b, o, "order", (double)(m->kind == MRS_SPATH_IIR ? m->na : m->nb + 1));
    }
}

static mrs_status write_control_summary(const sw_inputs *in, const mrs_controller_config *cc,
                                        const mrs_control_run_result *r, const char *dir,
                                        const mrs_output_options *oo, mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (st)
        return st;
    mrs_json_builder b;
    if (mrs_json_builder_init(&b) != MRS_OK)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    cJSON *root = b.root;
    const mrs_control_metrics *m = &r->metrics;
    mrs_json_str(&b, root, "mrsusp_version", mrs_version());
    if (oo->command)
        mrs_json_str(&b, root, "command", oo->command);
    mrs_json_str(&b, root, "controller", r->name);
    mrs_json_str(&b, root, "scenario", mrs_scenario_name(in->scenario.kind));
    mrs_json_num(&b, root, "duration_s", in->scenario.duration);
    cJSON *mo = mrs_json_obj(&b, root, "metrics");
    mrs_json_num(&b, mo, "rms_a_sf", m->rms_a_sf);
    mrs_json_num(&b, mo, "rms_a_sf_wk", m->rms_a_sf_wk);
    mrs_json_num(&b, mo, "harmonic_a_sf", m->harmonic_a_sf);
    mrs_json_num(&b, mo, "rms_deflection_fr", m->rms_deflection_fr);
    mrs_json_num(&b, mo, "rms_tire_force_fr", m->rms_tire_force_fr);
    mrs_json_nums(&b, mo, "i_mean", m->i_mean, 2);
    mrs_json_num(&b, mo, "i_min", m->i_min);
    mrs_json_num(&b, mo, "i_max", m->i_max);
    mrs_json_num(&b, mo, "convergence_time_s", m->convergence_time);
    mrs_json_bool(&b, mo, "converged", m->converged);
    mrs_json_num(&b, mo, "energy_requests", (double)m->energy_requests);
    mrs_json_num(&b, mo, "energy_violations", (double)m->energy_violations);
    mrs_json_num(&b, root, "final_running_rms_a_sf",
                 r->n_running ? r->running_rms[r->n_running - 1] : NAN);
    if (needs_paths(in->controller))
        paths_json(&b, root, cc);
    st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

/* The running RMS of the body acceleration, one row per controller sample. */
static mrs_status write_running_rms(const mrs_control_run_result *r, const char *dir,
                                    mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "running_rms.csv", err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "# running RMS of a_sf over the loop's running window\nt_s,rms_a_sf\n");
    for (size_t k = 0; k < r->n_running; k++)
        fprintf(f, "%.17g,%.17g\n", (double)k * r->running_dt, r->running_rms[k]);
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status control_run(const sw_inputs *in, const char *dir, const mrs_output_options *oo,
                              int keep_recording, const mrs_progress *progress, mrs_error *err)
{
    mrs_controller_config *cc = mrs_malloc(sizeof *cc);
    if (!cc)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    *cc = in->control;
    if (in->design_case)
        cc->params = in->params;
    mrs_status st = MRS_OK;
    if (needs_paths(in->controller))
        st = in->paths && strcmp(in->paths, "linear") != 0 ? file_paths(in->paths, cc, err)
                                                             : linear_paths(cc, err);
    mrs_control_loop_options lo = in->loop;
    lo.record = keep_recording;
    if (progress)
        lo.progress = *progress;
    mrs_control_run_result r;
    memset(&r, 0, sizeof r);
    if (!st)
        st = mrs_control_run(&in->params, &in->scenario, in->controller, cc, &lo, &r, err);
    if (!st)
        st = write_control_summary(in, cc, &r, dir, oo, err);
    if (!st)
        st = write_running_rms(&r, dir, err);
    if (!st && keep_recording && r.rec)
        st = keep(r.rec, dir, err);
    mrs_control_run_result_free(&r);
    mrs_free(cc);
    return st;
}

/* ---- the table ---------------------------------------------------------------- */

#define G(g) (1u << (g))

static const sw_kind KINDS[] = {
    {"identify", G(SW_PARAMS) | G(SW_SIM) | G(SW_IDENT), IDENTIFY_OUTPUTS, 1, 1,
     identify_defaults, identify_sim, identify_ident, identify_check, identify_run},
    {"load-study", G(SW_PARAMS) | G(SW_SIM) | G(SW_IDENT) | G(SW_LOAD), LOAD_OUTPUTS, 0, 0,
     load_defaults, load_sim, load_ident, load_check, load_run},
    {"control", G(SW_PARAMS) | G(SW_SIM) | G(SW_CONTROL) | G(SW_SCENARIO), CONTROL_OUTPUTS, 0, 1,
     control_defaults, control_sim, NULL, control_check, control_run},
};
#define NKINDS (sizeof KINDS / sizeof KINDS[0])

const sw_kind *sw_kind_lookup(const char *name)
{
    for (size_t i = 0; name && i < NKINDS; i++)
        if (strcmp(KINDS[i].name, name) == 0)
            return &KINDS[i];
    return NULL;
}

size_t mrs_sweep_kind_count(void) { return NKINDS; }

const char *mrs_sweep_kind_name(size_t i) { return i < NKINDS ? KINDS[i].name : NULL; }

const char *const *mrs_sweep_kind_outputs(const char *kind)
{
    const sw_kind *k = sw_kind_lookup(kind);
    return k ? k->outputs : NULL;
}
