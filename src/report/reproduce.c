/* mrsusp reproduce (issue 5): the paper's whole chain with built-in defaults.
 * The steps call the library's own entry points (mrs_sim_run, mrs_identify,
 * mrs_ident_write_outputs, the load study, the damper studies and their
 * figures, the fit); the report module only chooses the paper's settings,
 * keeps each step's files in its own folder, draws the overlay figures and
 * extracts the numbers of SPEC §9 into the result (report_internal.h). This
 * file: the options, the result, the five experiments and the run's order;
 * reproduce_analysis.c the numbers and figures of the experiments,
 * reproduce_steps.c the fit, the load study and the damper figures. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"
#include "mrsusp/reproduce.h"
#include "mrsusp/sim.h"
#include "report_internal.h"
#include "reproduce_internal.h"

#define PATH_CAP 4096

static const char *const CASE_NAMES[REPRO_NCASES] = {"constant", "config1", "config2",
                                                      "config3", "config4"};

/* ---- options, result, notes ------------------------------------------------ */

void mrs_reproduce_options_default(mrs_reproduce_options *o)
{
    memset(o, 0, sizeof *o);
    o->quick = 0;
    o->seed = 1;
    o->render = 1;
    o->keep_recordings = 1;
    o->fit = 1;
    o->load_study = 1;
    o->damper = 1;
    o->control = 1;
}

static void nan_fill(double *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        x[i] = NAN;
}
#define NAN_ARR(a) nan_fill((a), sizeof(a) / sizeof((a)[0]))

static void case_init(repro_case *c, int k)
{
    snprintf(c->name, sizeof c->name, "%s", CASE_NAMES[k]);
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    if (k == REPRO_CONSTANT)
        cfg.current_std = 0.0;
    else
        mrs_sim_config_paper_currents(&cfg, k, NULL);
    c->current_mean = cfg.current_mean;
    c->current_std = cfg.current_std;
    NAN_ARR(c->achieved_mean);
    NAN_ARR(c->achieved_std);
    c->window_start = c->window_length = NAN;
    c->corr_before = c->corr_after = c->xcorr_before = c->xcorr_after = NAN;
    c->coherence_from_hz = c->coherence_frac_2_25 = c->coherence_mean_2_25 = NAN;
    c->coherence_min = c->coherence_min_hz = NAN;
    c->coherence_from_dips_hz = c->xcorr_lag_after_s = NAN;
    nan_fill(&c->dips[0][0], 2 * REPRO_MAX_DIPS);
    NAN_ARR(c->peak_abs_h);
    NAN_ARR(c->peak_abs_h_hz);
    NAN_ARR(c->first_resonance_hz);
    NAN_ARR(c->second_resonance_hz);
    NAN_ARR(c->exciter_resonance_hz);
    NAN_ARR(c->wheel_minimum_hz);
    c->force_hold_amplitude = c->force_hold_p2p_half = NAN;
    c->force_startup_peak = c->force_stop_peak = NAN;
    NAN_ARR(c->f_exc_mean_hold);
    c->time_sim = c->time_ident = NAN;
}

void repro_result_init(mrs_reproduce_result *res)
{
    memset(res, 0, sizeof *res);
    mrs_params_default(&res->params);
    res->fs = res->t_ramp_up = res->t_high = res->t_ramp_down = res->t_hold = NAN;
    res->t_stop = res->t_idle = res->hold_start = res->ident_window = NAN;
    res->sync_dip = res->sync_period = res->time_total = NAN;
    for (int k = 0; k < REPRO_NCASES; k++)
        case_init(&res->cases[k], k);
    NAN_ARR(res->natural_hz);
    NAN_ARR(res->fig7_zoom);
    NAN_ARR(res->lin_first_res_hz);
    res->fit.error_before = res->fit.error_after = res->fit.time = NAN;
    NAN_ARR(res->fit.truth);
    NAN_ARR(res->fit.values);
    NAN_ARR(res->fit.start);
    repro_load *L = &res->load;
    L->m_unloaded = L->m_loaded = L->time = NAN;
    NAN_ARR(L->first_res_unloaded);
    NAN_ARR(L->first_res_loaded);
    NAN_ARR(L->magnitude_ratio);
    NAN_ARR(L->max_phase_change_deg);
    NAN_ARR(L->max_phase_change_hz);
    NAN_ARR(L->phase_change_at_loaded_res_deg);
    NAN_ARR(L->phase_change_at_loaded_res_hz);
    NAN_ARR(L->lin_first_res_unloaded);
    NAN_ARR(L->lin_first_res_loaded);
    NAN_ARR(L->lin_magnitude_ratio);
    NAN_ARR(L->lin_max_phase_change_deg);
    NAN_ARR(L->lin_max_phase_change_hz);
    NAN_ARR(L->lin_phase_change_at_loaded_res_deg);
    repro_damper *D = &res->damper;
    NAN_ARR(D->loop_frequency);
    NAN_ARR(D->loop_amplitude);
    NAN_ARR(D->loop_current);
    NAN_ARR(D->loop_peak_force);
    NAN_ARR(D->loop_width_velocity);
    NAN_ARR(D->bandwidth_hz);
    NAN_ARR(D->sideband_lo_hz);
    NAN_ARR(D->sideband_hi_hz);
    NAN_ARR(D->harmonic_hz);
    NAN_ARR(D->harmonic_psd);
    NAN_ARR(D->harmonic_psd_const);
    D->time = NAN;
}

void repro_note(mrs_reproduce_result *res, const char *fmt, ...)
{
    if (!res || res->n_notes >= REPRO_MAX_NOTES)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(res->notes[res->n_notes], REPRO_NOTE_SIZE, fmt, ap);
    va_end(ap);
    res->n_notes++;
}

double mrs_reproduce_result_time(const mrs_reproduce_result *res)
{
    return res ? res->time_total : NAN;
}

size_t mrs_reproduce_result_note_count(const mrs_reproduce_result *res)
{
    return res ? res->n_notes : 0;
}

void mrs_reproduce_result_free(mrs_reproduce_result *res)
{
    mrs_free(res);
}

/* ---- small helpers ---------------------------------------------------------- */

static mrs_status join(char *out, size_t cap, mrs_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static mrs_status join(char *out, size_t cap, mrs_error *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(out, cap, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= cap)
        return mrs_error_set(err, MRS_EINVAL, "path too long: %.200s...", out);
    return MRS_OK;
}

/* DIR/name created (mkdir -p) into @p out. */
mrs_status repro_sub_dir(char *out, size_t cap, const char *dir, const char *name,
                          mrs_error *err)
{
    mrs_status st = mrs_path_join(out, cap, dir, name, err);
    return st ? st : mrs_make_dir(out, err);
}

/* The output options of the steps' own writers. */
void repro_step_output(const mrs_reproduce_options *o, mrs_output_options *oo)
{
    mrs_output_options_default(oo);
    oo->render = o->render;
    oo->command = o->command;
}

int repro_progress_report(progress *pg, double frac)
{
    if (!pg->o->progress.fn)
        return 0;
    double x = (pg->done + pg->weight * frac) / pg->total;
    if (x > 1.0)
        x = 1.0;
    if (mrs_progress_report(&pg->o->progress, x, pg->step)) {
        pg->stopped = 1;
        return 1;
    }
    return 0;
}

int repro_progress_cb(const mrs_progress_info *info, void *user)
{
    return repro_progress_report((progress *)user, info->fraction);
}

void repro_progress_begin(progress *pg, const char *step, double weight)
{
    pg->step = step;
    pg->weight = weight;
    repro_progress_report(pg, 0.0);
}

void repro_progress_end(progress *pg)
{
    pg->done += pg->weight;
    pg->weight = 0.0;
    repro_progress_report(pg, 0.0);
}

/* ---- protocol -------------------------------------------------------------- */

void repro_base_config(const mrs_reproduce_options *o, mrs_sim_config *cfg)
{
    mrs_sim_config_default(cfg);
    if (o->quick) {
        /* Shortened chain: every phase of the paper's protocol is present,
         * shorter, at 2 kHz (the integrator's step is set by fast_max_step,
         * so the cost is the simulated time). */
        cfg->fs = 2000.0;
        cfg->t_ramp_up = 2.0;
        cfg->t_high = 2.0;
        cfg->t_ramp_down = 1.0;
        cfg->t_hold = 22.0;
        cfg->t_stop = 2.0;
        cfg->t_idle = 1.0;
        cfg->settle_time = 3.0;
    }
}

void repro_ident_settings(const mrs_reproduce_options *o, mrs_ident_settings *s)
{
    mrs_ident_settings_default(s);
    if (o->quick)
        s->window_length = 20.0;
}

/* Fig. 7 zooms: the paper's 50–52 s and 51.6–52 s are 30 s into its 60 s
 * hold; in a shorter hold, its middle. out: (b) start, end, (c) start [s]. */
void repro_fig7_windows(const mrs_sim_config *cfg, double hold_start, double out[3])
{
    out[0] = hold_start + (cfg->t_hold >= 34.0 ? 30.0 : fmax(0.0, 0.5 * cfg->t_hold - 1.0));
    out[1] = out[0] + 2.0;
    out[2] = out[1] - 0.4;
}

/* ---- one experiment ------------------------------------------------------------ */

/* DIR/<case>/params.cfg (the effective parameters) and command.txt: the
 * reproduce command line and the single commands that repeat this step
 * (simulate + identify give the same files, bit for bit). */
static mrs_status write_case_info(const char *sub, const mrs_params *p, const mrs_sim_config *cfg,
                                  const mrs_ident_settings *is, const char *command,
                                  int compress, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[PATH_CAP];
    mrs_status st = join(path, sizeof path, err, "%s/params.cfg", sub);
    if (st)
        return st;
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    st = mrs_params_write(p, mrs_atomic_file_stream(af), "parameters of this case (mrsusp reproduce)",
                          err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    if (st)
        return st;
    st = join(path, sizeof path, err, "%s/command.txt", sub);
    if (st)
        return st;
    af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "%s\n# mrsusp version %s\n", command ? command : "mrsusp reproduce", mrs_version());
    fprintf(f, "# The same step with the single commands, run in this folder:\n");
    fprintf(f,
            "mrsusp simulate --params params.cfg --protocol paper --fs %.15g --ramp-up %.15g "
            "--f-high %.15g --high %.15g --ramp-down %.15g --f-hold %.15g --hold %.15g --stop "
            "%.15g --idle %.15g --settle %.15g --sync-dip %.15g --sync-duration %.15g "
            "--sync-period %.15g --current-mean %.15g --current-std %.15g --current-bandwidth "
            "%.15g --seed %lu%s -o recording.mat\n",
            cfg->fs, cfg->t_ramp_up, cfg->f_high, cfg->t_high, cfg->t_ramp_down, cfg->f_hold,
            cfg->t_hold, cfg->t_stop, cfg->t_idle, cfg->settle_time, cfg->sync_dip,
            cfg->sync_duration, cfg->sync_period, cfg->current_mean, cfg->current_std,
            cfg->current_bandwidth, cfg->seed, compress ? " --compress" : "");
    fprintf(f, "mrsusp identify recording.mat --params params.cfg --window-length %.15g -o ident\n",
            is->window_length);
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* The simulator's report of case c: achieved currents, clipped sensors,
 * tire lift-off (notes). */
static void sim_report_numbers(const mrs_sim_report *rep, repro_case *c,
                               mrs_reproduce_result *res)
{
    for (int b = 0; b < 2; b++) {
        c->achieved_mean[b] = rep->current_mean[b];
        c->achieved_std[b] = rep->current_std[b];
        c->clamped[b] = rep->current_clamped[b];
        c->f_exc_mean_hold[b] = rep->f_exc_mean_hold[b];
    }
    for (size_t s = 0; s < MRS_SENS_COUNT; s++)
        if (rep->clipped[s])
            repro_note(res, "%s: %zu samples of sensor %s clipped at its range", c->name,
                       rep->clipped[s], mrs_sim_sensor_name(s));
    for (size_t b = 0; b < MRS_CORNERS; b++)
        if (rep->lifted[b])
            repro_note(res, "%s: the %s tire lifted off for %zu samples", c->name,
                       mrs_corner_name(b), rep->lifted[b]);
}

/* Identify case c into DIR/<case>/ident; a failing identification is a note,
 * a failing folder an error. */
static mrs_status identify_case(const mrs_recording *rec, const mrs_params *p,
                                const mrs_reproduce_options *o, const char *sub, repro_case *c,
                                mrs_reproduce_result *res, frf_keep *fk, mrs_error *err)
{
    mrs_ident_settings is;
    repro_ident_settings(o, &is);
    mrs_ident_result *ir = NULL;
    mrs_error e = {0};
    char path[PATH_CAP];
    double t0 = mrs_clock_seconds();
    mrs_status st = MRS_OK, ist = mrs_identify(rec, p, &is, &ir, &e);
    if (!ist)
        st = repro_sub_dir(path, sizeof path, sub, "ident", err);
    if (!st && !ist) {
        mrs_output_options oo;
        repro_step_output(o, &oo);
        ist = mrs_ident_write_outputs(ir, &is, rec, path, &oo, &e);
    }
    c->time_ident = mrs_clock_seconds() - t0;
    if (!st && ist) {
        repro_note(res, "%s: identification failed: %s", c->name, e.msg);
    } else if (!st) {
        c->identified = 1;
        st = repro_analyse_ident(ir, c, err);
        if (ir->h1->n_invalid)
            repro_note(res, "%s: %zu of %zu bins have an ill-conditioned input spectrum "
                            "(flagged invalid)",
                       c->name, ir->h1->n_invalid, ir->h1->nf);
        if (!st && fk)
            st = repro_keep_frf(ir, fk, err);
    }
    mrs_ident_result_free(ir);
    return st;
}

/* Simulate case k (seed + k) into DIR/<case>, analyse its force and
 * identify it; *out_rec gets the recording (for the .mat and the fit). */
static mrs_status run_case(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                           int k, mrs_reproduce_result *res, frf_keep *fk, force_keep *forcek,
                           mrs_recording **out_rec, progress *pg, mrs_error *err)
{
    repro_case *c = &res->cases[k];
    mrs_sim_config cfg;
    repro_base_config(o, &cfg);
    if (k == REPRO_CONSTANT)
        cfg.current_std = 0.0;
    else
        mrs_sim_config_paper_currents(&cfg, k, NULL);
    cfg.seed = o->seed + (unsigned long)k;
    c->seed = cfg.seed;
    c->current_mean = cfg.current_mean;
    c->current_std = cfg.current_std;

    char sub[PATH_CAP];
    mrs_status st = repro_sub_dir(sub, sizeof sub, dir, c->name, err);
    if (st)
        return st;
    char step[64];
    snprintf(step, sizeof step, "%s: simulate", c->name);
    repro_progress_begin(pg, step, 1.0);
    mrs_progress cb = {repro_progress_cb, pg};
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    double t0 = mrs_clock_seconds();
    st = mrs_sim_run(p, &cfg, &cb, &rec, &rep, err);
    c->time_sim = mrs_clock_seconds() - t0;
    if (st)
        return mrs_error_prefix(err, "%s: simulate: ", c->name);
    repro_progress_end(pg);
    c->simulated = 1;
    sim_report_numbers(&rep, c, res);

    mrs_ident_settings is;
    repro_ident_settings(o, &is);
    st = repro_analyse_force(rec, &cfg, res, c, forcek, err);
    if (!st)
        st = write_case_info(sub, p, &cfg, &is, o->command, o->compress_recordings, err);
    if (!st)
        st = mrs_params_to_meta(p, rec, err);
    if (!st && o->command)
        st = mrs_recording_set_meta(rec, "command", o->command, err);
    if (st) {
        mrs_recording_destroy(rec);
        return mrs_error_prefix(err, "%s: ", c->name);
    }
    snprintf(step, sizeof step, "%s: identify", c->name);
    repro_progress_begin(pg, step, 0.25);
    st = identify_case(rec, p, o, sub, c, res, fk, err);
    repro_progress_end(pg);
    if (!st)
        *out_rec = rec;
    else
        mrs_recording_destroy(rec);
    return st;
}

/* DIR/<case>/recording.mat, MAT v5: plain (a 90 s run at 10 kHz is 144 MB,
 * ~250 MB as CSV) or with @p compress zlib-compressed (98 MB, at zlib's
 * 25 MB/s: 5.8 s of CPU a case). Touches neither FFTW nor the result, so it
 * can run beside the next case's simulation. */
static mrs_status write_case_recording(const mrs_recording *rec, const char *dir,
                                       const char *name, int compress, mrs_error *err)
{
    char path[PATH_CAP];
    mrs_status st = join(path, sizeof path, err, "%s/%s/recording.mat", dir, name);
    if (st)
        return st;
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.mat_version = compress ? MRS_MAT_V5 : MRS_MAT_V5_UNCOMPRESSED;
    st = mrs_recording_write(rec, path, &io, err);
    if (st)
        mrs_error_prefix(err, "%s: write recording: ", name);
    return st;
}

/* ---- entry ---------------------------------------------------------------------- */

/* The run's frame: parameters validated, the folder checked, the protocol
 * into the result, DIR/figures made. */
static mrs_status run_setup(const mrs_params *p, const mrs_reproduce_options *o,
                            const char *dir, mrs_reproduce_result *res, char *figdir,
                            size_t cap, mrs_error *err)
{
    mrs_status st = mrs_params_validate(p, err);
    if (st)
        return st;
    res->params = *p;
    res->quick = o->quick;
    res->seed = o->seed;
    struct stat sb;
    if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return mrs_error_set(err, MRS_EIO, "%s: no such folder", dir);
    if (access(dir, W_OK | X_OK) != 0)
        return mrs_error_set(err, MRS_EIO, "%s: folder is not writable: %s", dir, strerror(errno));
    mrs_sim_config cfg;
    repro_base_config(o, &cfg);
    st = mrs_sim_config_validate(&cfg, p, err);
    if (st)
        return st;
    res->fs = cfg.fs;
    res->t_ramp_up = cfg.t_ramp_up;
    res->t_high = cfg.t_high;
    res->t_ramp_down = cfg.t_ramp_down;
    res->t_hold = cfg.t_hold;
    res->t_stop = cfg.t_stop;
    res->t_idle = cfg.t_idle;
    res->hold_start = cfg.t_ramp_up + cfg.t_high + cfg.t_ramp_down;
    repro_fig7_windows(&cfg, res->hold_start, res->fig7_zoom);
    res->sync_dip = cfg.sync_dip;
    res->sync_period = cfg.sync_period;
    mrs_ident_settings is;
    repro_ident_settings(o, &is);
    res->ident_window = is.window_length;
    return repro_sub_dir(figdir, cap, dir, "figures", err);
}

/* The five cases one after the other; each recording is written to its .mat
 * by an OpenMP task beside the next case (the write and its fsync, or with
 * compression zlib, would otherwise wait on the simulations). Then Figs. 7, 10, 11. Config 2's recording stays in
 * memory for the fit (*rec2). */
static mrs_status run_cases(const mrs_params *p, const mrs_reproduce_options *o,
                            const char *dir, const char *figdir, mrs_reproduce_result *res,
                            mrs_recording **rec2, progress *pg, mrs_error *err)
{
    frf_keep fk[REPRO_NCASES];
    force_keep forcek[2];
    memset(fk, 0, sizeof fk);
    memset(forcek, 0, sizeof forcek);
    const int keep2 = o->fit;
    mrs_status st = MRS_OK, wst[REPRO_NCASES] = {MRS_OK};
    mrs_error werr[REPRO_NCASES];
    memset(werr, 0, sizeof werr);
#ifdef _OPENMP
#pragma omp parallel num_threads(2)
#pragma omp single
#endif
    {
        for (int k = 0; k < REPRO_NCASES && !st; k++) {
            force_keep *fo = k == REPRO_CONSTANT ? &forcek[0] : k == 2 ? &forcek[1] : NULL;
            mrs_recording *rk = NULL;
            st = run_case(p, o, dir, k, res, k ? &fk[k] : NULL, fo, &rk, pg, err);
            if (st)
                break;
            int keep = k == 2 && keep2;
            if (keep)
                *rec2 = rk;
            if (o->keep_recordings) {
#ifdef _OPENMP
#pragma omp task firstprivate(k, rk, keep) shared(wst, werr, dir)
#endif
                {
                    wst[k] = write_case_recording(rk, dir, CASE_NAMES[k],
                                                  o->compress_recordings, &werr[k]);
                    if (!keep)
                        mrs_recording_destroy(rk);
                }
            } else if (!keep) {
                mrs_recording_destroy(rk);
            }
        }
        if (!st) {
            repro_progress_begin(pg, "figures", 0.1);
            mrs_error e = {0};
            if (repro_fig07(o, figdir, &forcek[0], &forcek[1], &e))
                repro_note(res, "Fig. 7 failed: %s", e.msg);
            if (repro_fig10_11(o, figdir, res, fk, &e))
                repro_note(res, "Figs. 10-11 failed: %s", e.msg);
            repro_progress_end(pg);
        }
#ifdef _OPENMP
#pragma omp taskwait
#endif
    }
    for (int k = 0; k < REPRO_NCASES && !st; k++)
        if (wst[k]) {
            st = wst[k];
            if (err)
                *err = werr[k];
        }
    for (int k = 0; k < 2; k++)
        repro_force_keep_free(&forcek[k]);
    for (int k = 0; k < REPRO_NCASES; k++)
        repro_frf_keep_free(&fk[k]);
    return st;
}

/* The fit (on config 2's recording, freed after it), the load study and the
 * damper figures, each when turned on (a step turned off is said in the
 * notes). */
static void run_steps(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                      const char *figdir, mrs_recording **rec2, mrs_reproduce_result *res,
                      progress *pg)
{
    if (o->fit) {
        repro_progress_begin(pg, "fit (config 2)", 3.0);
        repro_step_fit(p, o, dir, *rec2, res, pg);
        repro_progress_end(pg);
    } else {
        repro_note(res, "model fit (Fig. 12) not run: turned off");
    }
    mrs_recording_destroy(*rec2);
    *rec2 = NULL;
    if (pg->stopped)
        return;
    if (o->load_study) {
        repro_progress_begin(pg, "load study", 2.6);
        repro_step_load_study(p, o, dir, res, pg);
        repro_progress_end(pg);
    } else {
        repro_note(res, "load study (Figs. 13-14) not run: turned off");
    }
    if (pg->stopped)
        return;
    if (o->damper) {
        repro_progress_begin(pg, "damper", 0.4);
        repro_step_damper(p, o, figdir, res, pg);
        repro_progress_end(pg);
    } else {
        repro_note(res, "damper figures (Figs. 4, 8) not run: turned off");
    }
    if (pg->stopped)
        return;
    if (o->control) {
        repro_progress_begin(pg, "control", 1.0);
        repro_step_control(p, o, dir, res, pg);
        repro_progress_end(pg);
    } else {
        repro_note(res, "closed-loop control (beyond the paper) not run: turned off");
    }
}

mrs_status mrs_reproduce_run(const mrs_params *p_in, const mrs_reproduce_options *o_in,
                             const char *dir, mrs_reproduce_result **out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "NULL reproduction result");
    *out = NULL;
    if (!dir || !*dir)
        return mrs_error_set(err, MRS_EINVAL, "empty output folder name");
    mrs_library_init();
    double t_start = mrs_clock_seconds();
    mrs_reproduce_options o;
    if (o_in)
        o = *o_in;
    else
        mrs_reproduce_options_default(&o);
    mrs_params p;
    if (p_in)
        p = *p_in;
    else
        mrs_params_default(&p);
    mrs_reproduce_result *res = mrs_malloc(sizeof *res);
    if (!res)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (reproduction result)");
    repro_result_init(res);
    char figdir[PATH_CAP];
    mrs_status st = run_setup(&p, &o, dir, res, figdir, sizeof figdir, err);
    progress pg = {&o, 0.0, 0.0, 0.0, "", 0};
    pg.total = REPRO_NCASES * (1.0 + 0.25) + 0.1 + (o.load_study ? 2.6 : 0.0) +
               (o.damper ? 0.4 : 0.0) + (o.fit ? 3.0 : 0.0);
    mrs_recording *rec2 = NULL;
    if (!st) {
        repro_linear_reference(&p, res);
        st = run_cases(&p, &o, dir, figdir, res, &rec2, &pg, err);
    }
    if (!st)
        run_steps(&p, &o, dir, figdir, &rec2, res, &pg);
    mrs_recording_destroy(rec2);
    if (!st && pg.stopped)
        st = mrs_error_set(err, MRS_EINTERRUPTED, "reproduction interrupted");
    res->time_total = mrs_clock_seconds() - t_start;
    if (st) {
        mrs_free(res);
        return st;
    }
    *out = res;
    return MRS_OK;
}
