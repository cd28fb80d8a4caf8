/* The steps of the control study (control_study.h). */
#include <complex.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "control_study_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/dsp.h"
#include "mrsusp/welch.h"

/* ---- runs on both cores ------------------------------------------------------------ */

/* n independent runs run(ctx, k, poll, err), k = 0 .. n-1, handed out one
 * at a time to both cores (mrs_run2). Progress is reported after each run
 * under a lock, so the fraction only grows and the callback is never
 * entered twice at once; inside a run, poll (its progress) asks the caller
 * too when the lock is free, so a stop is seen within the run, and a stop
 * also ends the runs not yet begun. Why: the study's 20-odd closed-loop
 * runs took one core while the other idled (mrsusp control 6.4 s wall, 5.8 s
 * CPU). */
typedef mrs_status (*ctl_run_fn)(void *ctx, size_t k, const mrs_progress *poll, mrs_error *err);

typedef struct par_runs {
    ctl_run_fn run;
    void *ctx;
    size_t n;
    const mrs_progress *progress;
    double base, span;
    const char *stage;
    pthread_mutex_t lock;
    size_t next, done;
    atomic_int stop;
    mrs_status *st; /* per run; -1: not begun */
    mrs_error *err;
} par_runs;

/* Under j->lock: the caller told where the runs are; 1 when it asks to stop. */
static void par_report(par_runs *j)
{
    if (!atomic_load(&j->stop) &&
        mrs_progress_report(j->progress, j->base + j->span * (double)j->done / (double)j->n,
                            j->stage))
        atomic_store(&j->stop, 1);
}

/* A run's own progress: the caller asked only when the other core is not
 * asking it already (the fraction stays at the runs done). */
static int par_poll(const mrs_progress_info *info, void *user)
{
    par_runs *j = user;
    (void)info;
    if (pthread_mutex_trylock(&j->lock) == 0) {
        par_report(j);
        pthread_mutex_unlock(&j->lock);
    }
    return atomic_load(&j->stop);
}

static void par_worker(void *arg)
{
    par_runs *j = arg;
    const mrs_progress poll = {par_poll, j};
    for (;;) {
        pthread_mutex_lock(&j->lock);
        const size_t k = atomic_load(&j->stop) ? j->n : j->next++;
        pthread_mutex_unlock(&j->lock);
        if (k >= j->n)
            return;
        j->st[k] = j->run(j->ctx, k, j->progress && j->progress->fn ? &poll : NULL, &j->err[k]);
        pthread_mutex_lock(&j->lock);
        j->done++;
        par_report(j);
        pthread_mutex_unlock(&j->lock);
    }
}

/* The runs (above); the first failure in k's order is returned, a stop
 * asked for as MRS_EINTERRUPTED. */
static mrs_status par_runs_exec(ctl_run_fn run, void *ctx, size_t n, const mrs_progress *progress,
                                double base, double span, const char *stage, mrs_error *err)
{
    par_runs j = {.run = run, .ctx = ctx, .n = n, .progress = progress, .base = base,
                  .span = span, .stage = stage};
    atomic_init(&j.stop, 0);
    j.st = mrs_malloc((n ? n : 1) * sizeof *j.st);
    j.err = mrs_calloc(n ? n : 1, sizeof *j.err);
    if (!j.st || !j.err || pthread_mutex_init(&j.lock, NULL) != 0) {
        mrs_free(j.st);
        mrs_free(j.err);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", stage);
    }
    for (size_t k = 0; k < n; k++)
        j.st[k] = (mrs_status)-1;
    mrs_run2(par_worker, &j, par_worker, &j);
    pthread_mutex_destroy(&j.lock);
    mrs_status st = MRS_OK;
    for (size_t k = 0; k < n && !st; k++) {
        if (j.st[k] == (mrs_status)-1)
            st = mrs_error_set(err, MRS_EINTERRUPTED, "%s: interrupted", stage);
        else if (j.st[k]) {
            st = j.st[k];
            if (err)
                *err = j.err[k];
        }
    }
    mrs_free(j.st);
    mrs_free(j.err);
    return st;
}

/* ---- 1. the paths ----------------------------------------------------------------- */

/* The inputs of a measured table that are the front damper forces: F_mr_fr,
 * F_mr_fl by name, else the first two. */
static mrs_status pick_inputs(const mrs_frf *t, size_t idx[2], mrs_error *err)
{
    if (t->m < 2)
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s: %zu input(s); the controller needs the two front damper "
                             "paths (F_mr_fr, F_mr_fl)",
                             t->source ? t->source : "frf", t->m);
    idx[0] = 0;
    idx[1] = 1;
    for (size_t b = 0; b < t->m; b++) {
        if (!strcmp(t->input_names[b], "F_mr_fr"))
            idx[0] = b;
        if (!strcmp(t->input_names[b], "F_mr_fl"))
            idx[1] = b;
    }
    return MRS_OK;
}

/* Simulate the paper's identification experiment and identify it, its
 * outputs in DIR/identification/. */
static mrs_status identify(ctl_study *s, mrs_frf **out, mrs_error *err)
{
    mrs_progress_part part;
    const mrs_progress *pg = mrs_progress_part_init(&part, &s->o->progress, 0.0, 0.05,
                                                    "control: identification experiment");
    mrs_recording *rec = NULL;
    mrs_status st = mrs_sim_run(s->p, &s->o->ident_sim, pg, &rec, NULL, err);
    mrs_ident_result *res = NULL;
    if (!st)
        st = mrs_identify(rec, s->p, &s->o->ident, &res, err);
    char sub[4096];
    if (!st)
        st = mrs_path_join(sub, sizeof sub, s->dir, "identification", err);
    if (!st)
        st = mrs_make_dir(sub, err);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    if (!st)
        st = mrs_ident_write_outputs(res, &s->o->ident, rec, sub, &oo, err);
    if (!st)
        st = mrs_frf_from_ident(res, rec, NULL, out, err);
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    return st ? mrs_error_prefix(err, "identification experiment: ") : MRS_OK;
}

mrs_status ctl_study_paths(ctl_study *s, mrs_error *err)
{
    if (s->o->frf_path) {
        mrs_status st = mrs_frf_read(s->o->frf_path, &s->r->frf, err);
        if (st)
            return st;
        size_t idx[2];
        return pick_inputs(s->r->frf, idx, err);
    }
    return identify(s, &s->r->frf, err);
}

/* ---- 2. the models ------------------------------------------------------------------ */

mrs_status ctl_study_models(ctl_study *s, mrs_error *err)
{
    const mrs_frf *t = s->r->frf;
    size_t idx[2];
    mrs_status st = pick_inputs(t, idx, err);
    mrs_linear_model lm;
    if (!st)
        st = mrs_linearize_force_paths(s->p, NULL, &lm, err);
    for (int b = 0; b < 2 && !st; b++) {
        mrs_spath_options so = s->o->spath;
        so.name = NULL; /* the table's input names, as 'mrsusp spath' writes them */
        st = mrs_spath_fit_frf(t, 0, idx[b], &so, &lm, b, &s->r->models[b], &s->r->reports[b],
                               &s->r->vs_linear[b], err);
        if (st)
            mrs_error_prefix(err, "path models: ");
    }
    if (st)
        return st;
    s->cc.path[0] = s->r->models[0];
    s->cc.path[1] = s->r->models[1];
    /* the wrong model: the smallest delay past 120° at the fundamental */
    const double f0 = isfinite(s->r->f0_hz) ? s->r->f0_hz : 12.0;
    s->r->delayed_samples = s->o->delayed_samples
                                ? s->o->delayed_samples
                                : (unsigned)floor(120.0 / (360.0 * f0 / s->cc.fs)) + 1u;
    return MRS_OK;
}

/* ---- 3. the laws ---------------------------------------------------------------------- */

/* The run's recording decimated to record_fs (anti-alias zero-phase 8th-order
 * Butterworth at 0.4 of the new rate; t resampled exactly), with what made it,
 * into DIR/<name>/recording.mat, and the plant's parameter file beside it.
 * A channel with no finite sample (F_des_* of the laws that ask no force) is
 * left out rather than written as NaN. */
static bool channel_defined(const double *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (isfinite(x[i]))
            return true;
    return false;
}

static mrs_status write_recording(ctl_study *s, const mrs_recording *rec, const char *name,
                                  const mrs_params *plant, mrs_error *err)
{
    char sub[4096], path[4096];
    mrs_status st = mrs_path_join(sub, sizeof sub, s->dir, name, err);
    if (!st)
        st = mrs_make_dir(sub, err);
    if (st)
        return st;
    const double fs = mrs_recording_fs(rec);
    const unsigned q =
        s->o->record_fs > 0.0 ? (unsigned)llround(fs / s->o->record_fs) : 1u;
    const size_t n = mrs_recording_length(rec), m = (n + q - 1) / q;
    mrs_recording *out = mrs_recording_create(fs / q, m, err);
    mrs_decimator *dec = q > 1 && out ? mrs_decimator_create(fs, q, 0.4 * fs / q, NULL, err)
                                      : NULL;
    st = !out || (q > 1 && !dec) ? err->code : MRS_OK;
    double *y = st ? NULL : mrs_malloc(m * sizeof *y);
    if (!st && !y)
        st = mrs_error_set(err, MRS_ENOMEM, "recording of %s: out of memory", name);
    for (size_t k = 0; !st && k < mrs_recording_channel_count(rec); k++) {
        const char *cn = mrs_recording_channel_name(rec, k);
        const double *x = mrs_recording_channel_data_const(rec, k);
        if (!channel_defined(x, n))
            continue;
        if (!strcmp(cn, "t")) {
            for (size_t i = 0; i < m; i++)
                y[i] = x[i * q];
        } else if (q > 1) {
            st = mrs_decimator_execute(dec, x, n, y, m, NULL, err);
        } else {
            memcpy(y, x, n * sizeof *y);
        }
        if (!st)
            st = mrs_recording_add_channel(out, cn, mrs_recording_channel_unit(rec, k), y, NULL,
                                           err);
    }
    for (size_t k = 0; !st && k < mrs_recording_meta_count(rec); k++)
        st = mrs_recording_set_meta(out, mrs_recording_meta_key(rec, k),
                                    mrs_recording_meta_value(rec, k), err);
    if (!st)
        st = mrs_path_join(path, sizeof path, sub, "recording.mat", err);
    if (!st)
        st = mrs_recording_write(out, path, NULL, err);
    if (!st)
        st = mrs_path_join(path, sizeof path, sub, "params.cfg", err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!st && !af)
        st = err->code;
    if (!st)
        st = mrs_params_write(plant, mrs_atomic_file_stream(af), "the plant of this run", err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    mrs_free(y);
    mrs_decimator_destroy(dec);
    mrs_recording_destroy(out);
    return st ? mrs_error_prefix(err, "recording of %s: ", name) : MRS_OK;
}

/* Welch PSD of â_sf over the evaluation span (4 s Hann segments, 50 %) up to
 * 50 Hz, and the commanded currents over 1 s, for the figures. */
static mrs_status figures_data(const mrs_recording *rec, double t_eval, mrs_control_entry *e,
                               mrs_error *err)
{
    const double fs = mrs_recording_fs(rec);
    const size_t n = mrs_recording_length(rec);
    size_t i0 = (size_t)llround(t_eval * fs);
    if (i0 + 2 >= n)
        i0 = 0;
    const double *a = mrs_recording_get(rec, "a_sf");
    mrs_welch_options wo;
    mrs_welch_options_default(&wo);
    wo.window = MRS_WINDOW_HANN;
    wo.nperseg = (size_t)llround(4.0 * fs);
    if (wo.nperseg > n - i0)
        wo.nperseg = n - i0;
    wo.noverlap = -1;
    wo.nfft = 0;
    mrs_welch *w = mrs_welch_create(n - i0, fs, 1, &wo, err);
    if (!w)
        return err->code;
    const size_t nb = mrs_welch_nfreq(w), nfft = mrs_welch_nfft(w);
    double *pxx = mrs_malloc(nb * sizeof *pxx);
    mrs_status st = pxx ? mrs_welch_execute(w, 0, a + i0, err)
                        : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st)
        st = mrs_welch_psd(w, 0, pxx, err);
    size_t keep = 0;
    while (!st && keep < nb && (double)keep * fs / (double)nfft <= 50.0)
        keep++;
    e->psd_f = st ? NULL : mrs_malloc(keep * sizeof *e->psd_f);
    e->psd = st ? NULL : mrs_malloc(keep * sizeof *e->psd);
    if (!st && (!e->psd_f || !e->psd))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; !st && k < keep; k++) {
        e->psd_f[k] = (double)k * fs / (double)nfft;
        e->psd[k] = pxx[k];
    }
    if (!st)
        e->n_psd = keep;
    mrs_free(pxx);
    mrs_welch_destroy(w);
    /* currents: 1 s from the start of the evaluation span, 1 kHz */
    const size_t step = fs >= 2000.0 ? (size_t)llround(fs / 1000.0) : 1;
    size_t nz = (size_t)llround(fs) / step;
    if (i0 + nz * step > n)
        nz = (n - i0) / step;
    for (int b = 0; !st && b < 2; b++) {
        const double *ic = mrs_recording_get(rec, b ? "i_cmd_fl" : "i_cmd_fr");
        e->i_zoom[b] = mrs_malloc((nz ? nz : 1) * sizeof *e->i_zoom[b]);
        if (!e->i_zoom[b])
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t i = 0; !st && i < nz; i++)
            e->i_zoom[b][i] = ic[i0 + i * step];
    }
    e->n_zoom = nz;
    e->zoom_t0 = (double)i0 / fs;
    e->zoom_dt = (double)step / fs;
    return st;
}

/* FxLMS: the weights stay bounded when the norm over the last quarter stays
 * within 1.5 times its value at half time. */
static void weight_check(mrs_control_entry *e)
{
    e->weights_bounded = 1;
    e->weight_norm_final = NAN;
    if (!e->n_weights || e->n_snapshots < 4)
        return;
    double half = 0.0, worst = 0.0, last = 0.0;
    for (size_t s = e->n_snapshots / 2; s < e->n_snapshots; s++) {
        double q = 0.0;
        for (size_t k = 0; k < e->n_weights; k++) {
            const double w = e->weights[s * e->n_weights + k];
            q += w * w;
        }
        q = sqrt(q);
        if (s == e->n_snapshots / 2)
            half = q;
        if (s >= 3 * e->n_snapshots / 4 && q > worst)
            worst = q;
        last = q;
    }
    e->weight_norm_final = last;
    e->weights_bounded = isfinite(worst) && worst <= 1.5 * half + 1e-9;
}

/* Run @p type on @p plant with @p cc into entry @p e named @p name (its
 * recording written when @p save), reporting to @p progress (NULL: none).
 * Touches nothing of the study but *e and DIR/name/: runs in parallel on
 * different entries. On error *e is left empty. */
static mrs_status fill_entry(ctl_study *s, mrs_control_entry *e, const char *name,
                             const mrs_controller_type *type, const mrs_controller_config *cc,
                             const mrs_params *plant, int save, double wk_ref,
                             const mrs_progress *progress, mrs_error *err)
{
    mrs_control_loop_options lo = s->lo;
    lo.record = 1;
    lo.progress = progress ? *progress : (mrs_progress){NULL, NULL};
    memset(e, 0, sizeof *e);
    mrs_control_run_result run;
    mrs_status st = mrs_control_run(plant, &s->o->scenario, type, cc, &lo, &run, err);
    if (st)
        return mrs_error_prefix(err, "%s: ", name);
    snprintf(e->name, sizeof e->name, "%s", name);
    snprintf(e->type, sizeof e->type, "%s", mrs_controller_type_name(type));
    e->plant_m_s = plant->m_s;
    e->metrics = run.metrics;
    e->wk_vs_passive_db = wk_ref > 0.0 ? 20.0 * log10(run.metrics.rms_a_sf_wk / wk_ref) : NAN;
    e->n_running = run.n_running;
    e->running_rms = run.running_rms;
    e->running_dt = run.running_dt;
    run.running_rms = NULL;
    e->n_weights = run.n_weights;
    e->n_snapshots = run.n_snapshots;
    e->weights = run.weights;
    run.weights = NULL;
    weight_check(e);
    const double T = s->o->scenario.duration;
    const double t_eval = lo.eval_start >= 0.0 ? lo.eval_start : 0.5 * T;
    st = figures_data(run.rec, t_eval, e, err);
    if (!st) {
        char buf[64];
        snprintf(buf, sizeof buf, "%.17g", cc->fs);
        (void)mrs_recording_set_meta(run.rec, "controller", e->type, NULL);
        (void)mrs_recording_set_meta(run.rec, "controller_fs", buf, NULL);
        (void)mrs_recording_set_meta(run.rec, "scenario", mrs_scenario_name(s->o->scenario.kind),
                                     NULL);
    }
    if (!st && save)
        st = write_recording(s, run.rec, name, plant, err);
    mrs_control_run_result_free(&run);
    if (st)
        ctl_entry_free(e);
    return st;
}

/* Entries run on both cores: spec k into entry slot0 + k. */
typedef struct entry_spec {
    const char *name;
    const mrs_controller_type *type;
    mrs_controller_config cc;
    const mrs_params *plant;
    double wk_ref;
} entry_spec;

typedef struct entries_job {
    ctl_study *s;
    entry_spec spec[8];
    size_t n, slot0;
} entries_job;

static mrs_status entry_run(void *ctx, size_t k, const mrs_progress *poll, mrs_error *err)
{
    const entries_job *j = ctx;
    const entry_spec *e = &j->spec[k];
    return fill_entry(j->s, &j->s->r->entries[j->slot0 + k], e->name, e->type, &e->cc, e->plant, 1,
                      e->wk_ref, poll, err);
}

/* The entries of @p j (slot0 set here), run on both cores and appended in
 * their order; progress from @p frac0 over @p span. */
static mrs_status run_entries(entries_job *j, double frac0, double span, const char *stage,
                              mrs_error *err)
{
    ctl_study *s = j->s;
    j->slot0 = s->r->n_entries;
    if (!j->n)
        return MRS_OK;
    if (j->slot0 + j->n > MRS_CONTROL_STUDY_MAX_ENTRIES)
        return mrs_error_set(err, MRS_EINVAL, "control study: too many runs");
    mrs_status st = par_runs_exec(entry_run, j, j->n, &s->o->progress, frac0, span, stage, err);
    if (st) { /* the entries that were filled go with the ones that were not */
        for (size_t k = 0; k < j->n; k++)
            ctl_entry_free(&s->r->entries[j->slot0 + k]);
        return st;
    }
    s->r->n_entries += j->n;
    return MRS_OK;
}

/* One current of the passive sweep: run k into the result's arrays. */
typedef struct sweep_job {
    ctl_study *s;
    mrs_controller_config cc;
    mrs_control_loop_options lo;
} sweep_job;

static mrs_status sweep_run(void *ctx, size_t k, const mrs_progress *poll, mrs_error *err)
{
    const sweep_job *j = ctx;
    mrs_control_study_result *r = j->s->r;
    mrs_controller_config cc = j->cc;
    cc.i_passive = r->passive_current[k];
    mrs_control_loop_options lo = j->lo;
    lo.progress = poll ? *poll : (mrs_progress){NULL, NULL};
    mrs_control_run_result run;
    mrs_status st =
        mrs_control_run(j->s->p, &j->s->o->scenario, mrs_controller_passive, &cc, &lo, &run, err);
    if (st)
        return mrs_error_prefix(err, "passive at %g A: ", cc.i_passive);
    r->passive_rms[k] = run.metrics.rms_a_sf;
    r->passive_rms_wk[k] = run.metrics.rms_a_sf_wk;
    r->passive_harmonic[k] = run.metrics.harmonic_a_sf;
    mrs_control_run_result_free(&run);
    return MRS_OK;
}

/* The passive sweep i_min .. i_max on both cores; the best (lowest Wk RMS)
 * rerun as an entry with its recording. */
static mrs_status passive_sweep(ctl_study *s, mrs_error *err)
{
    mrs_control_study_result *r = s->r;
    sweep_job j = {.s = s, .cc = s->cc, .lo = s->lo};
    j.lo.record = 0; /* sweep_run gives each run par_runs_exec's poll */
    /* i_min + k·step, k = 0, 1, ... up to i_max (each current computed, not
     * summed, and rounded to 1e-12 A, so 0.3 is 0.3 and not 0.30000000000000004) */
    size_t n = (size_t)floor((j.cc.i_max - j.cc.i_min) / s->o->passive_step + 1e-9) + 1;
    if (n > MRS_CONTROL_STUDY_MAX_PASSIVE)
        n = MRS_CONTROL_STUDY_MAX_PASSIVE;
    for (size_t k = 0; k < n; k++) {
        const double i = j.cc.i_min + (double)k * s->o->passive_step;
        r->passive_current[k] = fmin(round(i * 1e12) / 1e12, j.cc.i_max);
    }
    mrs_status st = par_runs_exec(sweep_run, &j, n, &s->o->progress, 0.1, 0.4,
                                  "control: passive sweep", err);
    if (st)
        return st;
    size_t best = 0;
    for (size_t k = 0; k < n; k++)
        if (r->passive_rms_wk[k] < r->passive_rms_wk[best])
            best = k;
    r->n_passive = n;
    r->passive_best = best;
    s->passive_wk_at_min = r->passive_rms_wk[0];
    entries_job e = {.s = s, .n = 1};
    e.spec[0] = (entry_spec){"passive_best", mrs_controller_passive, s->cc, s->p,
                             s->passive_wk_at_min};
    e.spec[0].cc.i_passive = r->passive_current[best];
    return run_entries(&e, 0.5, 0.05, "control: passive_best", err);
}

mrs_status ctl_study_laws(ctl_study *s, ctl_wanted_fn wanted, mrs_error *err)
{
    mrs_status st = MRS_OK;
    if (wanted(s->o, "passive"))
        st = passive_sweep(s, err);
    else { /* the reference of the reductions: the passive run at i_min */
        mrs_controller_config cc = s->cc;
        cc.i_passive = cc.i_min;
        mrs_control_loop_options lo = s->lo;
        lo.record = 0;
        mrs_control_run_result run;
        st = mrs_control_run(s->p, &s->o->scenario, mrs_controller_passive, &cc, &lo, &run, err);
        if (!st)
            s->passive_wk_at_min = run.metrics.rms_a_sf_wk;
        mrs_control_run_result_free(&run);
    }
    if (st)
        return st;
    const int narrowband = isfinite(s->r->f0_hz);
    static const char *const LAWS[] = {"skyhook_onoff", "skyhook", "groundhook", "add", "fxlms",
                                       "fxlms_broadband"};
    entries_job j = {.s = s};
    for (size_t k = 0; k < 6; k++)
        if (wanted(s->o, LAWS[k]) && (narrowband || strcmp(LAWS[k], "fxlms")))
            j.spec[j.n++] = (entry_spec){LAWS[k], mrs_controller_lookup(LAWS[k]), s->cc, s->p,
                                         s->passive_wk_at_min};
    return run_entries(&j, 0.55, 0.3, "control: laws", err);
}

/* ---- 4. robustness -------------------------------------------------------------------- */

static void loaded_params(const mrs_params *p, double m, mrs_params *out)
{
    *out = *p;
    out->m_s = m;
    out->I_sp = p->I_sp * m / p->m_s;
    out->I_sr = p->I_sr * m / p->m_s;
}

/* The worse of the two models' phase errors against @p lm at @p f [deg]. */
static double phase_error_at(const mrs_spath_model models[2], const mrs_linear_model *lm, double f,
                             mrs_error *err)
{
    double hr[2], hi[2];
    if (mrs_linear_model_frf(lm, &f, 1, hr, hi, err))
        return NAN;
    double worst = 0.0;
    for (int b = 0; b < 2; b++) {
        double complex Hm;
        mrs_spath_response(&models[b], &f, 1, &Hm);
        const double complex Hp = hr[b] + I * hi[b];
        const double d = fabs(carg(Hm * conj(Hp))) * MRS_DEG_PER_RAD;
        worst = fmax(worst, d);
    }
    return worst;
}

static mrs_status linear_car(ctl_study *s, const mrs_params *loaded, mrs_error *err)
{
    mrs_control_study_result *r = s->r;
    const double f0 = isfinite(r->f0_hz) ? r->f0_hz : 12.0;
    mrs_linear_model plants[2];
    mrs_status st = mrs_linearize_force_paths(s->p, NULL, &plants[0], err);
    if (!st && loaded)
        st = mrs_linearize_force_paths(loaded, NULL, &plants[1], err);
    /* the active FxLMS's own step and leakage (mrs_controller_config_default()):
     * with an actuator that gives any force there is no windup to leak away */
    mrs_controller_config active = s->cc;
    mrs_controller_config defaults;
    mrs_controller_config_default(&defaults);
    active.mu = defaults.mu;
    active.leakage = defaults.leakage;
    mrs_controller_config delayed = active;
    delayed.path[0].delay += r->delayed_samples;
    delayed.path[1].delay += r->delayed_samples;
    const struct {
        const char *name;
        const mrs_linear_model *plant;
        const mrs_controller_config *cc;
    } RUNS[3] = {{"unloaded", &plants[0], &active},
                 {"loaded", loaded ? &plants[1] : NULL, &active},
                 {"delayed", &plants[0], &delayed}};
    for (int k = 0; k < 3 && !st; k++) {
        if (!RUNS[k].plant)
            continue;
        mrs_control_linear_run *lr = &r->linear[r->n_linear];
        memset(lr, 0, sizeof *lr);
        snprintf(lr->name, sizeof lr->name, "%s", RUNS[k].name);
        st = mrs_control_run_linear(RUNS[k].plant, RUNS[k].cc, f0, s->o->linear_duration, lr,
                                    err);
        if (!st)
            lr->model_phase_error_deg = phase_error_at(RUNS[k].cc->path, RUNS[k].plant, f0, err);
        if (!st)
            r->n_linear++;
    }
    return st ? mrs_error_prefix(err, "linearised car: ") : MRS_OK;
}

mrs_status ctl_study_robustness(ctl_study *s, ctl_wanted_fn wanted, mrs_error *err)
{
    mrs_status st = MRS_OK;
    const int fx = wanted(s->o, "fxlms") && isfinite(s->r->f0_hz);
    mrs_params loaded;
    const int have_loaded = s->o->loaded_mass > 0.0;
    if (have_loaded)
        loaded_params(s->p, s->o->loaded_mass, &loaded);
    /* the loaded car's passive run, its FxLMS (compared with that run once
     * both are done) and the delayed model, at once */
    entries_job j = {.s = s};
    if (fx && have_loaded) {
        mrs_controller_config cc = s->cc;
        cc.i_passive = cc.i_min;
        j.spec[j.n++] = (entry_spec){"passive_loaded", mrs_controller_passive, cc, &loaded, 0.0};
        j.spec[j.n++] = (entry_spec){"fxlms_loaded", mrs_controller_fxlms, s->cc, &loaded, 0.0};
    }
    if (fx) {
        mrs_controller_config cc = s->cc;
        cc.path[0].delay += s->r->delayed_samples;
        cc.path[1].delay += s->r->delayed_samples;
        j.spec[j.n++] = (entry_spec){"fxlms_delayed", mrs_controller_fxlms, cc, s->p,
                                     s->passive_wk_at_min};
    }
    st = run_entries(&j, 0.85, 0.09, "control: robustness", err);
    if (!st && fx && have_loaded) {
        mrs_control_entry *pl = &s->r->entries[j.slot0], *fl = pl + 1;
        s->loaded_wk_at_min = pl->metrics.rms_a_sf_wk;
        pl->wk_vs_passive_db = 0.0;
        fl->wk_vs_passive_db = s->loaded_wk_at_min > 0.0
                                   ? 20.0 * log10(fl->metrics.rms_a_sf_wk / s->loaded_wk_at_min)
                                   : NAN;
    }
    if (!st && fx && s->o->linear_duration > 0.0)
        st = linear_car(s, have_loaded ? &loaded : NULL, err);
    return st;
}
