/* mrsusp reproduce (issue 5): the paper's whole chain with built-in defaults.
 * The steps call the library's own entry points (mrs_sim_run, mrs_identify,
 * mrs_ident_write_outputs, the load study, the damper studies, the fit); this
 * file only chooses the paper's settings, keeps each step's files in its own
 * folder, draws the overlay figures and extracts the numbers of SPEC §9. */
#include "mrsusp/reproduce.h"
#include "mrsusp/core.h"

#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/ident.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/plot.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"

/* Optional steps: compiled in when their library header is present. */
#if defined(__has_include)
#if __has_include("mrsusp/load_study.h")
#include "mrsusp/load_study.h"
#define REPRO_HAVE_LOAD 1
#endif
#if __has_include("mrsusp/damper.h")
#include "mrsusp/damper.h"
#define REPRO_HAVE_DAMPER 1
#endif
#if __has_include("mrsusp/fit.h")
#include "mrsusp/fit.h"
#define REPRO_HAVE_FIT 1
#endif
#endif
#ifndef REPRO_HAVE_LOAD
#define REPRO_HAVE_LOAD 0
#endif
#ifndef REPRO_HAVE_DAMPER
#define REPRO_HAVE_DAMPER 0
#endif
#ifndef REPRO_HAVE_FIT
#define REPRO_HAVE_FIT 0
#endif

#define PATH_CAP 4096

static const char *const CASE_NAMES[MRS_REPRO_NCASES] = {"constant", "config1", "config2",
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
}

static void nan_fill(double *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        x[i] = NAN;
}
#define NAN_ARR(a) nan_fill((a), sizeof(a) / sizeof((a)[0]))

void mrs_reproduce_result_init(mrs_reproduce_result *res)
{
    memset(res, 0, sizeof *res);
    mrs_params_default(&res->params);
    res->fs = res->t_ramp_up = res->t_high = res->t_ramp_down = res->t_hold = NAN;
    res->t_stop = res->t_idle = res->hold_start = res->ident_window = NAN;
    res->sync_dip = res->sync_period = NAN;
    for (int k = 0; k < MRS_REPRO_NCASES; k++) {
        mrs_reproduce_case *c = &res->cases[k];
        snprintf(c->name, sizeof c->name, "%s", CASE_NAMES[k]);
        mrs_sim_config cfg;
        mrs_sim_config_default(&cfg);
        if (k == MRS_REPRO_CONSTANT)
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
        NAN_ARR(c->dip_lo);
        NAN_ARR(c->dip_hi);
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
    NAN_ARR(res->natural_hz);
    NAN_ARR(res->fig7_zoom);
    NAN_ARR(res->lin_first_res_hz);
    res->fit.error_before = res->fit.error_after = res->fit.time = NAN;
    NAN_ARR(res->fit.first_resonance_hz);
    NAN_ARR(res->fit.truth);
    NAN_ARR(res->fit.values);
    NAN_ARR(res->fit.start);
    mrs_reproduce_load *L = &res->load;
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
    mrs_reproduce_damper *D = &res->damper;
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

void mrs_reproduce_note(mrs_reproduce_result *res, const char *fmt, ...)
{
    if (!res || res->n_notes >= MRS_REPRO_MAX_NOTES)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(res->notes[res->n_notes], MRS_REPRO_NOTE_SIZE, fmt, ap);
    va_end(ap);
    res->n_notes++;
}

/* ---- small helpers ---------------------------------------------------------- */

static mrs_status make_dir(const char *path, mrs_error *err)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return MRS_OK;
        return mrs_error_set(err, MRS_EIO, "%s: exists and is not a folder", path);
    }
    return mrs_error_set(err, MRS_EIO, "%s: cannot create the folder: %s", path, strerror(errno));
}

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

/* Progress over the whole run: each step has a weight. */
typedef struct progress {
    const mrs_reproduce_options *o;
    double done;   /* weight done before the current step */
    double weight; /* weight of the current step */
    double total;
    const char *step;
    int stopped;
} progress;

static int progress_report(progress *pg, double frac)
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

static int sim_progress_cb(const mrs_progress_info *info, void *user)
{
    return progress_report((progress *)user, info->fraction);
}

static void progress_begin(progress *pg, const char *step, double weight)
{
    pg->step = step;
    pg->weight = weight;
    progress_report(pg, 0.0);
}

static void progress_end(progress *pg)
{
    pg->done += pg->weight;
    pg->weight = 0.0;
    progress_report(pg, 0.0);
}

/* Every parameter into the recording's metadata as param.<key>, from the
 * parameter-file text (mrs_params_write), so the keys are the file's. */
static mrs_status params_into_meta(const mrs_params *p, mrs_recording *rec, mrs_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return mrs_error_set(err, MRS_ENOMEM, "parameters into metadata: out of memory");
    mrs_status st = mrs_params_write(p, f, NULL, err);
    if (fclose(f) != 0 && !st)
        st = mrs_error_set(err, MRS_ENOMEM, "parameters into metadata: out of memory");
    char *save = NULL;
    for (char *line = st ? NULL : strtok_r(buf, "\n", &save); line && !st;
         line = strtok_r(NULL, "\n", &save)) {
        char *eq = strstr(line, " = ");
        if (line[0] == '#' || !eq)
            continue;
        *eq = '\0';
        char *val = eq + 3;
        size_t vl = strlen(val);
        if (vl && val[vl - 1] == ';')
            val[vl - 1] = '\0';
        char key[128];
        snprintf(key, sizeof key, "param.%s", line);
        st = mrs_recording_set_meta(rec, key, val, err);
    }
    free(buf);
    return st;
}

static double meta_double(const mrs_recording *rec, const char *key, double dflt)
{
    const char *v = mrs_recording_meta(rec, key);
    if (!v)
        return dflt;
    char *end;
    double x = strtod(v, &end);
    return end != v ? x : dflt;
}

/* ---- protocol -------------------------------------------------------------- */

static void base_config(const mrs_reproduce_options *o, mrs_sim_config *cfg)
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

static void ident_settings(const mrs_reproduce_options *o, mrs_ident_settings *s)
{
    mrs_ident_settings_default(s);
    if (o->quick)
        s->window_length = 20.0;
}

/* ---- per-case analysis -------------------------------------------------------- */

/* FRF data kept for the overlay figures (Figs. 10, 11). */
typedef struct frf_keep {
    size_t nf;
    double *f;
    double *absH[2];
    double *coh;
    double *bands; /* pairs f_lo, f_hi of removed bands below 30 Hz */
    size_t nbands;
} frf_keep;

static void frf_keep_free(frf_keep *k)
{
    mrs_free(k->f);
    mrs_free(k->absH[0]);
    mrs_free(k->absH[1]);
    mrs_free(k->coh);
    mrs_free(k->bands);
    memset(k, 0, sizeof *k);
}

static int bin_usable(const mrs_ident_result *r, size_t k)
{
    return r->h1->valid[k] && !mrs_ident_bin_removed(r, k);
}

/* Extremum of log|H| smoothed by a ±halfwidth moving average over the usable
 * bins, searched in [lo, hi]; NaN when it falls on the first or last usable
 * bin of the range (no interior extremum). sign +1 maximum, −1 minimum. */
static double smoothed_extremum(const mrs_ident_result *r, size_t b, double lo, double hi,
                                double halfwidth, int sign)
{
    const mrs_h1_result *h = r->h1;
    double best = NAN, at = NAN;
    size_t first = SIZE_MAX, last = 0, best_k = 0;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < lo || h->f[k] > hi || !bin_usable(r, k))
            continue;
        double sum = 0.0;
        size_t cnt = 0;
        for (size_t j = k; j-- > 0 && h->f[j] >= h->f[k] - halfwidth;)
            if (bin_usable(r, j) && cabs(h->H[b * h->p * h->nf + j]) > 0) {
                sum += log(cabs(h->H[b * h->p * h->nf + j]));
                cnt++;
            }
        for (size_t j = k; j < h->nf && h->f[j] <= h->f[k] + halfwidth; j++)
            if (bin_usable(r, j) && cabs(h->H[b * h->p * h->nf + j]) > 0) {
                sum += log(cabs(h->H[b * h->p * h->nf + j]));
                cnt++;
            }
        if (!cnt)
            continue;
        double v = sign * sum / (double)cnt;
        if (first == SIZE_MAX)
            first = k;
        last = k;
        if (!(v <= best)) {
            best = v;
            at = h->f[k];
            best_k = k;
        }
    }
    if (first == SIZE_MAX || best_k == first || best_k == last)
        return NAN;
    return at;
}

static void analyse_ident(const mrs_ident_result *r, mrs_reproduce_case *c)
{
    c->window_start = r->window_start;
    c->window_length = r->window_length;
    if (r->m >= 2) {
        c->corr_before = r->corr_before[0 * r->m + 1];
        c->corr_after = r->corr_after[0 * r->m + 1];
        c->xcorr_before = r->xcorr_before[0 * r->m + 1];
        c->xcorr_after = r->xcorr_after[0 * r->m + 1];
        c->xcorr_lag_after_s = (double)r->xcorr_lag_after[0 * r->m + 1] / r->fs;
    }
    const mrs_h1_result *h = r->h1;
    /* Coherence dips (γ² < 0.9) in [1, 25] Hz, then the strict 'from' (no
     * dip above it) and the lenient one (only dips <= 0.5 Hz wide above it). */
    double dlo[64], dhi[64];
    size_t nd = 0;
    int in_dip = 0;
    double first_usable = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < 1.0 || h->f[k] > 25.0 || !bin_usable(r, k))
            continue;
        if (!isfinite(first_usable))
            first_usable = h->f[k];
        if (h->coherence[k] < 0.9) {
            if (!in_dip && nd < 64) {
                dlo[nd] = h->f[k];
                nd++;
                in_dip = 1;
            }
            if (in_dip)
                dhi[nd - 1] = h->f[k];
        } else {
            in_dip = 0;
        }
    }
    c->n_dips = nd;
    for (size_t i = 0; i < nd && i < 8; i++) {
        c->dip_lo[i] = dlo[i];
        c->dip_hi[i] = dhi[i];
    }
    /* First usable bin above a dip's end. */
    double from_strict = first_usable, from_lenient = first_usable;
    for (size_t i = 0; i < nd; i++) {
        double next = NAN;
        for (size_t k = 0; k < h->nf; k++)
            if (h->f[k] > dhi[i] && h->f[k] <= 25.0 && bin_usable(r, k)) {
                next = h->f[k];
                break;
            }
        from_strict = next;
        if (dhi[i] - dlo[i] > 0.5 || dlo[i] == first_usable)
            from_lenient = next;
    }
    c->coherence_from_hz = from_strict;
    c->coherence_from_dips_hz = from_lenient;
    size_t nu = 0, nab = 0;
    double sum = 0.0, mn = INFINITY, mnf = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < 2.0 || h->f[k] > 25.0 || !bin_usable(r, k))
            continue;
        nu++;
        sum += h->coherence[k];
        if (h->coherence[k] >= 0.9)
            nab++;
        if (h->coherence[k] < mn) {
            mn = h->coherence[k];
            mnf = h->f[k];
        }
    }
    if (nu) {
        c->coherence_frac_2_25 = (double)nab / (double)nu;
        c->coherence_mean_2_25 = sum / (double)nu;
        c->coherence_min = mn;
        c->coherence_min_hz = mnf;
    }
    for (size_t b = 0; b < 2 && b < r->m; b++) {
        double best = -1.0, at = NAN;
        for (size_t k = 0; k < h->nf; k++) {
            if (h->f[k] < 1.0 || h->f[k] > 25.0 || !bin_usable(r, k))
                continue;
            double a = cabs(h->H[b * h->p * h->nf + k]);
            if (a > best) {
                best = a;
                at = h->f[k];
            }
        }
        if (best >= 0.0) {
            c->peak_abs_h[b] = best;
            c->peak_abs_h_hz[b] = at;
        }
        for (size_t i = 0; i < r->n_peaks[b]; i++) {
            const mrs_ident_extremum *e = &r->peaks[b][i];
            if (e->f >= 1.0 && e->f < 4.0 && !isfinite(c->first_resonance_hz[b]))
                c->first_resonance_hz[b] = e->f;
        }
        c->second_resonance_hz[b] = smoothed_extremum(r, b, 4.0, 7.5, 0.3, +1);
        c->exciter_resonance_hz[b] = smoothed_extremum(r, b, 7.5, 10.0, 0.3, +1);
        c->wheel_minimum_hz[b] = smoothed_extremum(r, b, 13.0, 20.0, 0.3, -1);
    }
}

static mrs_status keep_frf(const mrs_ident_result *r, frf_keep *k, mrs_error *err)
{
    const mrs_h1_result *h = r->h1;
    size_t n = 0;
    while (n < h->nf && h->f[n] <= 30.0)
        n++;
    k->nf = n;
    k->f = mrs_malloc((n ? n : 1) * sizeof *k->f);
    k->absH[0] = mrs_malloc((n ? n : 1) * sizeof(double));
    k->absH[1] = mrs_malloc((n ? n : 1) * sizeof(double));
    k->coh = mrs_malloc((n ? n : 1) * sizeof(double));
    k->bands = mrs_malloc((r->n_bands ? r->n_bands : 1) * 2 * sizeof(double));
    if (!k->f || !k->absH[0] || !k->absH[1] || !k->coh || !k->bands) {
        frf_keep_free(k);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory keeping the FRF");
    }
    for (size_t i = 0; i < n; i++) {
        int use = bin_usable(r, i);
        k->f[i] = h->f[i];
        for (size_t b = 0; b < 2; b++)
            k->absH[b][i] = (use && b < r->m) ? cabs(h->H[b * h->p * h->nf + i]) : NAN;
        k->coh[i] = use ? h->coherence[i] : NAN;
    }
    for (size_t i = 0; i < r->n_bands; i++)
        if (r->bands[i].k > 0 && r->bands[i].f_lo < 30.0) {
            k->bands[2 * k->nbands] = r->bands[i].f_lo;
            k->bands[2 * k->nbands + 1] = r->bands[i].f_hi;
            k->nbands++;
        }
    return MRS_OK;
}

/* Fig. 7 zooms: the paper's 50–52 s and 51.6–52 s are 30 s into its 60 s
 * hold; in a shorter hold, its middle. out: (b) start, end, (c) start [s]. */
static void fig7_windows(const mrs_sim_config *cfg, double hold_start, double out[3])
{
    out[0] = hold_start + (cfg->t_hold >= 34.0 ? 30.0 : fmax(0.0, 0.5 * cfg->t_hold - 1.0));
    out[1] = out[0] + 2.0;
    out[2] = out[1] - 0.4;
}

/* Fig. 7 data of one case: F_sa_fl minus its static value. */
typedef struct force_keep {
    size_t n_env;      /* envelope points (2 per block) */
    double *t_env, *F_env;
    size_t n_b, n_c;   /* zoom windows at full rate */
    double *t_b, *F_b, *t_c, *F_c;
} force_keep;

static void force_keep_free(force_keep *k)
{
    mrs_free(k->t_env);
    mrs_free(k->F_env);
    mrs_free(k->t_b);
    mrs_free(k->F_b);
    mrs_free(k->t_c);
    mrs_free(k->F_c);
    memset(k, 0, sizeof *k);
}

static double max_abs(const double *x, size_t a, size_t b, double off)
{
    double m = NAN;
    for (size_t i = a; i < b; i++) {
        double v = fabs(x[i] - off);
        if (!(v <= m))
            m = v;
    }
    return m;
}

static mrs_status analyse_force(const mrs_recording *rec, const mrs_sim_config *cfg,
                                const mrs_reproduce_result *res, mrs_reproduce_case *c,
                                force_keep *keep, mrs_error *err)
{
    const double *F = mrs_recording_get(rec, "F_sa_fl");
    if (!F)
        return mrs_error_set(err, MRS_ENOTFOUND, "%s: recording has no channel F_sa_fl", c->name);
    size_t n = mrs_recording_length(rec);
    double fs = mrs_recording_fs(rec);
    double off = meta_double(rec, "F_sa_static_fl", F[0]);
#define IDX(t) ((size_t)fmin((double)n, fmax(0.0, floor((t) * fs + 0.5))))
    double hs = res->hold_start, he = res->hold_start + cfg->t_hold;
    size_t a = IDX(hs + fmin(5.0, 0.25 * cfg->t_hold)), b = IDX(he);
    c->force_hold_amplitude = max_abs(F, a, b, off);
    double mx = -INFINITY, mn = INFINITY;
    for (size_t i = a; i < b; i++) {
        mx = fmax(mx, F[i]);
        mn = fmin(mn, F[i]);
    }
    if (b > a)
        c->force_hold_p2p_half = 0.5 * (mx - mn);
    c->force_startup_peak = max_abs(F, 0, IDX(cfg->t_ramp_up + 1.0), off);
    c->force_stop_peak = max_abs(F, b, n, off);
    if (!keep)
        return MRS_OK;
    /* Whole experiment: min/max envelope of ~3000 blocks (a 90 s run has
     * 900 000 samples; the envelope draws the same picture). */
    size_t blk = n / 3000 + 1, nb = (n + blk - 1) / blk;
    keep->t_env = mrs_malloc(2 * nb * sizeof(double));
    keep->F_env = mrs_malloc(2 * nb * sizeof(double));
    double zw[3];
    fig7_windows(cfg, hs, zw);
    double zb0 = zw[0], zb1 = zw[1], zc0 = zw[2];
    size_t ib0 = IDX(zb0), ib1 = IDX(zb1), ic0 = IDX(zc0);
    keep->n_b = ib1 > ib0 ? ib1 - ib0 : 0;
    keep->n_c = ib1 > ic0 ? ib1 - ic0 : 0;
    keep->t_b = mrs_malloc((keep->n_b + 1) * sizeof(double));
    keep->F_b = mrs_malloc((keep->n_b + 1) * sizeof(double));
    keep->t_c = mrs_malloc((keep->n_c + 1) * sizeof(double));
    keep->F_c = mrs_malloc((keep->n_c + 1) * sizeof(double));
    if (!keep->t_env || !keep->F_env || !keep->t_b || !keep->F_b || !keep->t_c || !keep->F_c) {
        force_keep_free(keep);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory for the Fig. 7 data", c->name);
    }
    for (size_t j = 0; j < nb; j++) {
        size_t i0 = j * blk, i1 = i0 + blk < n ? i0 + blk : n;
        double lo = INFINITY, hi = -INFINITY;
        size_t ilo = i0, ihi = i0;
        for (size_t i = i0; i < i1; i++) {
            if (F[i] < lo) {
                lo = F[i];
                ilo = i;
            }
            if (F[i] > hi) {
                hi = F[i];
                ihi = i;
            }
        }
        /* In time order, so the line zigzags like the signal. */
        size_t first = ilo < ihi ? ilo : ihi, second = ilo < ihi ? ihi : ilo;
        keep->t_env[2 * j] = (double)first / fs;
        keep->F_env[2 * j] = F[first] - off;
        keep->t_env[2 * j + 1] = (double)second / fs;
        keep->F_env[2 * j + 1] = F[second] - off;
    }
    keep->n_env = 2 * nb;
    for (size_t i = 0; i < keep->n_b; i++) {
        keep->t_b[i] = (double)(ib0 + i) / fs;
        keep->F_b[i] = F[ib0 + i] - off;
    }
    for (size_t i = 0; i < keep->n_c; i++) {
        keep->t_c[i] = (double)(ic0 + i) / fs;
        keep->F_c[i] = F[ic0 + i] - off;
    }
#undef IDX
    return MRS_OK;
}

/* ---- figures ----------------------------------------------------------------- */

static mrs_plot *new_plot(const mrs_reproduce_options *o, const char *title, size_t panels,
                          mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create(title, err);
    if (!pl)
        return NULL;
    mrs_plot_set_render(pl, o->render != 0);
    for (size_t i = 0; i < panels; i++)
        if (mrs_plot_add_panel(pl, NULL, err)) {
            mrs_plot_destroy(pl);
            return NULL;
        }
    return pl;
}

#define TRY(x)                   \
    do {                         \
        st = (x);                \
        if (st)                  \
            goto done;           \
    } while (0)

static mrs_status fig07(const mrs_reproduce_options *o, const char *figdir,
                        const force_keep *kc, const force_keep *kr, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 7: F_sa,fl with the static offset removed, constant 0.36 A "
                               "vs random 0.36/0.15 A",
                            3, err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_size(pl, 1100, 1000, err));
    TRY(mrs_plot_set_labels(pl, 0, "t [s]", "(a) F_sa,fl [N]", err));
    TRY(mrs_plot_set_labels(pl, 1, "t [s]", "(b) F_sa,fl [N]", err));
    TRY(mrs_plot_set_labels(pl, 2, "t [s]", "(c) F_sa,fl [N]", err));
    const force_keep *k2[2] = {kr, kc};
    static const char *const lab[2] = {"random current", "constant current"};
    for (int s = 0; s < 2; s++) {
        const force_keep *k = k2[s];
        if (!k || !k->n_env)
            continue;
        TRY(mrs_plot_add_series(pl, 0, k->t_env, k->F_env, k->n_env, lab[s], MRS_PLOT_LINES, err));
        if (k->n_b)
            TRY(mrs_plot_add_series(pl, 1, k->t_b, k->F_b, k->n_b, lab[s], MRS_PLOT_LINES, err));
        if (k->n_c)
            TRY(mrs_plot_add_series(pl, 2, k->t_c, k->F_c, k->n_c, lab[s], MRS_PLOT_LINES, err));
    }
    TRY(mrs_plot_write(pl, figdir, "fig07_force", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status add_bands(mrs_plot *pl, size_t panel, const frf_keep *k, double fmax,
                            mrs_error *err)
{
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < k->nbands && !st; i++)
        if (k->bands[2 * i] < fmax)
            st = mrs_plot_add_band(pl, panel, k->bands[2 * i], k->bands[2 * i + 1], err);
    if (!st && k->nbands)
        st = mrs_plot_set_band_label(pl, panel, "removed harmonic bands", err);
    return st;
}

static void case_label(const mrs_reproduce_case *c, int k, char *buf, size_t cap)
{
    snprintf(buf, cap, "config %d: %.2f/%.2f A", k, c->current_mean, c->current_std);
}

static mrs_status fig10_11(const mrs_reproduce_options *o, const char *figdir,
                           const mrs_reproduce_result *res, const frf_keep *keep,
                           mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    const frf_keep *ref = NULL;
    for (int k = 1; k <= 4; k++)
        if (keep[k].nf)
            ref = &keep[k];
    if (!ref)
        return MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 10: multiple coherence, inputs F_mr,fr and F_mr,fl, output a_sf",
                            1, err);
    if (!pl)
        return err->code;
    char lab[96];
    TRY(mrs_plot_set_labels(pl, 0, "f [Hz]", "coherence γ²", err));
    TRY(mrs_plot_set_xrange(pl, 0, 0.0, 25.0, err));
    TRY(mrs_plot_set_yrange(pl, 0, 0.0, 1.05, err));
    TRY(add_bands(pl, 0, ref, 25.0, err));
    for (int k = 1; k <= 4; k++) {
        if (!keep[k].nf)
            continue;
        case_label(&res->cases[k], k, lab, sizeof lab);
        TRY(mrs_plot_add_series(pl, 0, keep[k].f, keep[k].coh, keep[k].nf, lab, MRS_PLOT_LINES,
                                err));
    }
    TRY(mrs_plot_write(pl, figdir, "fig10_coherence", err));
    mrs_plot_destroy(pl);
    pl = new_plot(o, "Fig. 11: |H_r| (a) and |H_l| (b) identified per configuration", 2, err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_labels(pl, 0, "f [Hz]", "(a) |H_r| [m s^-2 N^-1]", err));
    TRY(mrs_plot_set_labels(pl, 1, "f [Hz]", "(b) |H_l| [m s^-2 N^-1]", err));
    for (size_t p = 0; p < 2; p++) {
        TRY(mrs_plot_set_xrange(pl, p, 0.0, 25.0, err));
        TRY(add_bands(pl, p, ref, 25.0, err));
        for (int k = 1; k <= 4; k++) {
            if (!keep[k].nf)
                continue;
            case_label(&res->cases[k], k, lab, sizeof lab);
            TRY(mrs_plot_add_series(pl, p, keep[k].f, keep[k].absH[p], keep[k].nf, lab,
                                    MRS_PLOT_LINES, err));
        }
    }
    TRY(mrs_plot_write(pl, figdir, "fig11_abs_h", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

/* ---- the linear model reference ------------------------------------------------ */

static void linear_reference(const mrs_params *p, mrs_reproduce_result *res)
{
    mrs_error e = {0};
    if (mrs_linearize_natural_frequencies(p, res->natural_hz, &e) == MRS_OK)
        res->natural_ok = 1;
    else
        mrs_reproduce_note(res, "natural frequencies of the linear model: %s", e.msg);
#if REPRO_HAVE_LOAD
    /* First resonance of the linearised force paths at the paper's mean
     * current (noise-free), with the load study's peak finder. */
    mrs_linear_model *lm = mrs_malloc(sizeof *lm);
    size_t nf = 2401;
    double *f = mrs_malloc(nf * sizeof *f), *re = mrs_malloc(2 * nf * sizeof *re),
           *im = mrs_malloc(2 * nf * sizeof *im), *mag = mrs_malloc(nf * sizeof *mag);
    if (lm && f && re && im && mag) {
        for (size_t k = 0; k < nf; k++)
            f[k] = 0.5 + 0.01 * (double)k;
        if (mrs_linearize_force_paths(p, NULL, lm, &e) == MRS_OK &&
            mrs_linear_model_frf(lm, f, nf, re, im, &e) == MRS_OK) {
            for (int b = 0; b < 2; b++) {
                for (size_t k = 0; k < nf; k++)
                    mag[k] = hypot(re[2 * k + (size_t)b], im[2 * k + (size_t)b]);
                res->lin_first_res_hz[b] =
                    mrs_load_find_extremum(f, mag, NULL, nf, 0.8, 25.0, +1, 3.0, NULL, 0, NULL);
            }
        } else {
            mrs_reproduce_note(res, "linearised force paths: %s", e.msg);
        }
    }
    mrs_free(lm);
    mrs_free(f);
    mrs_free(re);
    mrs_free(im);
    mrs_free(mag);
#endif
}

/* ---- optional steps ------------------------------------------------------------ */

#if REPRO_HAVE_LOAD
static void step_load_study(const mrs_params *p, const mrs_reproduce_options *o,
                            const char *dir, mrs_reproduce_result *res, progress *pg)
{
    mrs_reproduce_load *L = &res->load;
    L->available = 1;
    double t0 = mrs_clock_seconds();
    mrs_error e = {0};
    char sub[PATH_CAP];
    mrs_load_study_options lo;
    mrs_load_study_options_default(&lo);
    base_config(o, &lo.sim);
    mrs_sim_config_paper_currents(&lo.sim, 2, NULL);
    lo.sim.seed = o->seed + 2; /* the same realisation as config 2 */
    ident_settings(o, &lo.ident);
    mrs_progress cb = {sim_progress_cb, pg};
    mrs_load_study_result *lr = NULL;
    mrs_status st = mrs_load_study_run(p, &lo, &cb, &lr, &e);
    if (!st)
        st = join(sub, sizeof sub, &e, "%s/load_study", dir);
    if (!st)
        st = make_dir(sub, &e);
    if (!st) {
        mrs_output_options oo;
        mrs_output_options_default(&oo);
        oo.render = o->render;
        oo.command = o->command;
        st = mrs_load_study_write(lr, sub, &oo, &e);
    }
    if (st) {
        if (!pg->stopped)
            mrs_reproduce_note(res, "load study failed: %s", e.msg);
    } else {
        L->ran = 1;
        L->m_unloaded = lr->exp_cmp[0].m_unloaded;
        L->m_loaded = lr->exp_cmp[0].m_loaded;
        if (!lr->has_experiment) {
            L->m_unloaded = lr->lin_cmp[0].m_unloaded;
            L->m_loaded = lr->lin_cmp[0].m_loaded;
        }
        for (int b = 0; b < 2; b++) {
            if (lr->has_experiment) {
                const mrs_load_compare *c = &lr->exp_cmp[0];
                L->first_res_unloaded[b] = lr->exp_unloaded.first_resonance_hz[b];
                L->first_res_loaded[b] = lr->exp_loaded[0].first_resonance_hz[b];
                L->magnitude_ratio[b] = c->magnitude_ratio[b];
                L->max_phase_change_deg[b] = c->max_abs_phase_change_deg[b];
                L->max_phase_change_hz[b] = c->max_abs_phase_change_at_hz[b];
                L->phase_change_at_loaded_res_deg[b] = c->phase_change_at_loaded_resonance_deg[b];
                L->phase_change_at_loaded_res_hz[b] =
                    c->phase_change_at_loaded_resonance_bin_hz[b];
                L->fxlms_ok[b] = c->fxlms_condition_met[b];
            }
            const mrs_load_compare *c = &lr->lin_cmp[0];
            L->lin_first_res_unloaded[b] = lr->lin_unloaded.first_resonance_hz[b];
            L->lin_first_res_loaded[b] = lr->lin_loaded[0].first_resonance_hz[b];
            L->lin_magnitude_ratio[b] = c->magnitude_ratio[b];
            L->lin_max_phase_change_deg[b] = c->max_abs_phase_change_deg[b];
            L->lin_max_phase_change_hz[b] = c->max_abs_phase_change_at_hz[b];
            L->lin_phase_change_at_loaded_res_deg[b] = c->phase_change_at_loaded_resonance_deg[b];
            L->lin_fxlms_ok[b] = c->fxlms_condition_met[b];
        }
    }
    mrs_load_study_result_free(lr);
    L->time = mrs_clock_seconds() - t0;
}
#endif

#if REPRO_HAVE_DAMPER
static mrs_status fig04(const mrs_reproduce_options *o, const char *figdir,
                        const mrs_damper_loop *loops, size_t n, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 4: Bouc-Wen damper force-velocity loops", 2, err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_size(pl, 1000, 800, err));
    TRY(mrs_plot_set_labels(pl, 0, "v [m/s]", "(a) 6 Hz, 5 mm: F_mr [N]", err));
    TRY(mrs_plot_set_labels(pl, 1, "v [m/s]", "(b) 1.4 A: F_mr [N]", err));
    for (size_t i = 0; i < n; i++) {
        const mrs_damper_loop *l = &loops[i];
        if (!l->n)
            continue;
        char lab[96];
        size_t panel = i < 7 ? 0 : 1;
        if (panel == 0)
            snprintf(lab, sizeof lab, "%.2f A", l->sine.current_a);
        else
            snprintf(lab, sizeof lab, "%.1f Hz, %.0f mm", l->sine.frequency_hz,
                     l->sine.amplitude_m * 1e3);
        /* Close the loop for the drawing. */
        double *v = mrs_malloc((l->n + 1) * sizeof *v), *F = mrs_malloc((l->n + 1) * sizeof *F);
        if (!v || !F) {
            mrs_free(v);
            mrs_free(F);
            st = mrs_error_set(err, MRS_ENOMEM, "Fig. 4: out of memory");
            goto done;
        }
        memcpy(v, l->v, l->n * sizeof *v);
        memcpy(F, l->F, l->n * sizeof *F);
        v[l->n] = l->v[0];
        F[l->n] = l->F[0];
        st = mrs_plot_add_series(pl, panel, v, F, l->n + 1, lab, MRS_PLOT_LINES, err);
        mrs_free(v);
        mrs_free(F);
        if (st)
            goto done;
    }
    TRY(mrs_plot_write(pl, figdir, "fig04_loops", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status fig08(const mrs_reproduce_options *o, const char *figdir,
                        const mrs_damper_mod_result *m, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 8: modulation, piston 12 Hz / 1 mm, current 0.36/0.15 A", 2,
                            err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_size(pl, 1000, 800, err));
    TRY(mrs_plot_set_labels(pl, 0, "f [Hz]", "(a) PSD of i_mr [A^2/Hz]", err));
    TRY(mrs_plot_set_labels(pl, 1, "f [Hz]", "(b) PSD of F_mr [N^2/Hz]", err));
    TRY(mrs_plot_set_log(pl, 0, false, true, err));
    TRY(mrs_plot_set_log(pl, 1, false, true, err));
    TRY(mrs_plot_set_xrange(pl, 0, 0.0, 30.0, err));
    TRY(mrs_plot_set_xrange(pl, 1, 0.0, 50.0, err));
    for (size_t c = 0; c < m->ncases; c++) {
        char lab[64];
        if (m->cases[c].bandwidth_hz > 0)
            snprintf(lab, sizeof lab, "random, %.0f Hz band", m->cases[c].bandwidth_hz);
        else
            snprintf(lab, sizeof lab, "constant");
        if (m->cases[c].bandwidth_hz > 0)
            TRY(mrs_plot_add_series(pl, 0, m->freq, m->cases[c].psd_current, m->nfreq, lab,
                                    MRS_PLOT_LINES, err));
        TRY(mrs_plot_add_series(pl, 1, m->freq, m->cases[c].psd_force, m->nfreq, lab,
                                MRS_PLOT_LINES, err));
    }
    TRY(mrs_plot_write(pl, figdir, "fig08_modulation", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

static void step_damper(const mrs_params *p, const mrs_reproduce_options *o, const char *figdir,
                        mrs_reproduce_result *res, progress *pg)
{
    mrs_reproduce_damper *D = &res->damper;
    D->available = 1;
    double t0 = mrs_clock_seconds();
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
        if (progress_report(pg, 0.3 * (double)(i + 1) / (double)n))
            st = MRS_EINTERRUPTED;
    }
    if (!st) {
        D->n_loops = n;
        st = fig04(o, figdir, loops, n, &e);
        if (!st)
            D->ran_loops = 1;
    }
    if (st && !pg->stopped)
        mrs_reproduce_note(res, "damper loops (Fig. 4) failed: %s", e.msg);
    for (size_t i = 0; i < n; i++)
        mrs_damper_loop_free(&loops[i]);
    if (pg->stopped)
        return;

    mrs_damper_mod_options mo;
    mrs_damper_mod_options_default(&mo);
    mo.seed = o->seed;
    if (o->quick)
        mo.duration_s = 16.0;
    static const double bws[3] = {5.0, 11.0, 25.0};
    mrs_damper_mod_result mr;
    memset(&mr, 0, sizeof mr);
    st = mrs_damper_modulation(p, &mo, bws, 3, &mr, &e);
    if (!st) {
        const mrs_damper_mod_case *cst = NULL;
        for (size_t c = 0; c < mr.ncases; c++) {
            const mrs_damper_mod_case *mc = &mr.cases[c];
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
        st = fig08(o, figdir, &mr, &e);
        if (!st)
            D->ran_modulation = 1;
    }
    if (st)
        mrs_reproduce_note(res, "damper modulation (Fig. 8) failed: %s", e.msg);
    mrs_damper_mod_result_free(&mr);
    progress_report(pg, 1.0);
    D->time = mrs_clock_seconds() - t0;
}
#endif

/* ---- one experiment ------------------------------------------------------------ */

/* DIR/<case>/params.cfg (the effective parameters) and command.txt: the
 * reproduce command line and the single commands that repeat this step
 * (simulate + identify give the same files, bit for bit). */
static mrs_status write_case_info(const char *sub, const mrs_params *p, const mrs_sim_config *cfg,
                                  const mrs_ident_settings *is, const char *command,
                                  mrs_error *err)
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
            "%.15g --seed %lu -o recording.mat\n",
            cfg->fs, cfg->t_ramp_up, cfg->f_high, cfg->t_high, cfg->t_ramp_down, cfg->f_hold,
            cfg->t_hold, cfg->t_stop, cfg->t_idle, cfg->settle_time, cfg->sync_dip,
            cfg->sync_duration, cfg->sync_period, cfg->current_mean, cfg->current_std,
            cfg->current_bandwidth, cfg->seed);
    fprintf(f, "mrsusp identify recording.mat --params params.cfg --window-length %.15g -o ident\n",
            is->window_length);
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status run_case(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                           int k, mrs_reproduce_result *res, frf_keep *fk, force_keep *forcek,
                           mrs_recording **out_rec, progress *pg, mrs_error *err)
{
    mrs_reproduce_case *c = &res->cases[k];
    mrs_sim_config cfg;
    base_config(o, &cfg);
    if (k == MRS_REPRO_CONSTANT)
        cfg.current_std = 0.0;
    else
        mrs_sim_config_paper_currents(&cfg, k, NULL);
    cfg.seed = o->seed + (unsigned long)k;
    c->seed = cfg.seed;
    c->current_mean = cfg.current_mean;
    c->current_std = cfg.current_std;

    char sub[PATH_CAP], path[PATH_CAP];
    mrs_status st = join(sub, sizeof sub, err, "%s/%s", dir, c->name);
    if (!st)
        st = make_dir(sub, err);
    if (st)
        return st;

    char step[64];
    snprintf(step, sizeof step, "%s: simulate", c->name);
    progress_begin(pg, step, 1.0);
    mrs_progress cb = {sim_progress_cb, pg};
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    double t0 = mrs_clock_seconds();
    st = mrs_sim_run(p, &cfg, &cb, &rec, &rep, err);
    c->time_sim = mrs_clock_seconds() - t0;
    if (st) {
        mrs_error_prefix(err, "%s: simulate: ", c->name);
        return st;
    }
    progress_end(pg);
    c->simulated = 1;
    for (int b = 0; b < 2; b++) {
        c->achieved_mean[b] = rep.current_mean[b];
        c->achieved_std[b] = rep.current_std[b];
        c->clamped[b] = rep.current_clamped[b];
        c->f_exc_mean_hold[b] = rep.f_exc_mean_hold[b];
    }
    for (size_t s = 0; s < MRS_SENS_COUNT; s++)
        if (rep.clipped[s])
            mrs_reproduce_note(res, "%s: %zu samples of sensor %s clipped at its range", c->name,
                               rep.clipped[s], mrs_sim_sensor_name(s));
    for (int b = 0; b < 4; b++)
        if (rep.lifted[b])
            mrs_reproduce_note(res, "%s: the %s tire lifted off for %zu samples", c->name,
                               b == 0 ? "fr" : b == 1 ? "fl" : b == 2 ? "rr" : "rl",
                               rep.lifted[b]);

    mrs_ident_settings is;
    ident_settings(o, &is);
    st = analyse_force(rec, &cfg, res, c, forcek, err);
    if (!st)
        st = write_case_info(sub, p, &cfg, &is, o->command, err);
    if (!st)
        st = params_into_meta(p, rec, err);
    if (!st && o->command)
        st = mrs_recording_set_meta(rec, "command", o->command, err);
    if (st) {
        mrs_recording_destroy(rec);
        mrs_error_prefix(err, "%s: ", c->name);
        return st;
    }

    snprintf(step, sizeof step, "%s: identify", c->name);
    progress_begin(pg, step, 0.25);
    mrs_ident_result *ir = NULL;
    mrs_error e = {0};
    t0 = mrs_clock_seconds();
    mrs_status ist = mrs_identify(rec, p, &is, &ir, &e);
    if (!ist) {
        st = join(path, sizeof path, err, "%s/ident", sub);
        if (!st)
            st = make_dir(path, err);
        if (!st) {
            mrs_output_options oo;
            mrs_output_options_default(&oo);
            oo.render = o->render;
            oo.command = o->command;
            ist = mrs_ident_write_outputs(ir, &is, rec, path, &oo, &e);
        }
    }
    c->time_ident = mrs_clock_seconds() - t0;
    if (!st && ist) {
        mrs_reproduce_note(res, "%s: identification failed: %s", c->name, e.msg);
    } else if (!st) {
        c->identified = 1;
        analyse_ident(ir, c);
        if (ir->h1->n_invalid)
            mrs_reproduce_note(res, "%s: %zu of %zu bins have an ill-conditioned input spectrum "
                                    "(flagged invalid)",
                               c->name, ir->h1->n_invalid, ir->h1->nf);
        if (fk)
            st = keep_frf(ir, fk, err);
    }
    mrs_ident_result_free(ir);
    progress_end(pg);
    if (!st)
        *out_rec = rec;
    else
        mrs_recording_destroy(rec);
    return st;
}

/* DIR/<case>/recording.mat, compressed MAT v5 (a 90 s run at 10 kHz is
 * ~250 MB as CSV, ~95 MB here). Touches neither FFTW nor the result, so it
 * can run beside the next case's simulation. */
static mrs_status write_case_recording(const mrs_recording *rec, const char *dir,
                                       const char *name, mrs_error *err)
{
    char path[PATH_CAP];
    mrs_status st = join(path, sizeof path, err, "%s/%s/recording.mat", dir, name);
    if (st)
        return st;
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.mat_version = MRS_MAT_V5;
    st = mrs_recording_write(rec, path, &io, err);
    if (st)
        mrs_error_prefix(err, "%s: write recording: ", name);
    return st;
}

/* ---- the fit --------------------------------------------------------------------- */

#if REPRO_HAVE_FIT
/* A copy of samples [i0, i1) of @p rec with every channel and the metadata,
 * t rebased to 0. The fit drives the model with the recording's currents and
 * exciter frequencies over its whole length; giving it the analysis window
 * plus a lead-in (instead of the 90 s run with its spin-up) cuts the cost of
 * every evaluation by almost half without changing what is compared. */
static mrs_recording *crop_recording(const mrs_recording *rec, size_t i0, size_t i1,
                                     mrs_error *err)
{
    double fs = mrs_recording_fs(rec);
    mrs_recording *out = mrs_recording_create(fs, i1 - i0, err);
    if (!out)
        return NULL;
    mrs_status st = MRS_OK;
    for (size_t c = 0; c < mrs_recording_channel_count(rec) && !st; c++) {
        const char *name = mrs_recording_channel_name(rec, c);
        double *dst = NULL;
        st = mrs_recording_add_channel(out, name, mrs_recording_channel_unit(rec, c),
                                       mrs_recording_channel_data_const(rec, c) + i0, &dst, err);
        if (!st && !strcmp(name, "t"))
            for (size_t i = 0; i < i1 - i0; i++)
                dst[i] = (double)i / fs;
    }
    for (size_t k = 0; k < mrs_recording_meta_count(rec) && !st; k++)
        st = mrs_recording_set_meta(out, mrs_recording_meta_key(rec, k),
                                    mrs_recording_meta_value(rec, k), err);
    char buf[64];
    snprintf(buf, sizeof buf, "%.17g", (double)i0 / fs);
    if (!st)
        st = mrs_recording_set_meta(out, "cropped_from_s", buf, err);
    if (st) {
        mrs_recording_destroy(out);
        return NULL;
    }
    return out;
}


/* The start of the fit: Table 2 with four values put off (the issue's
 * recovery check); the fit has to find Table 2 back from config 2. */
static const struct {
    const char *key;
    double factor;
} FIT_OFFSETS[] = {{"c_us", 1.5}, {"k_t_fr", 0.8}, {"zeta_res", 2.0}, {"g_res", 1.3}};

static void step_fit(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                     const mrs_recording *rec, mrs_reproduce_result *res, progress *pg)
{
    mrs_reproduce_fit *F = &res->fit;
    double t0 = mrs_clock_seconds();
    mrs_error e = {0};
    mrs_status st = MRS_OK;
    const mrs_reproduce_case *c2 = &res->cases[2];
    if (!rec || !c2->identified) {
        mrs_reproduce_note(res, "model fit not run: config 2 was not identified");
        return;
    }
    double fs = mrs_recording_fs(rec);
    size_t n = mrs_recording_length(rec);
    double lead = o->quick ? 4.0 : 5.0;
    double w0 = c2->window_start, wl = c2->window_length;
    double a = fmax(0.0, w0 - lead), b = w0 + wl + 0.5;
    size_t i0 = (size_t)floor(a * fs), i1 = (size_t)fmin((double)n, ceil(b * fs));
    mrs_recording *crop = crop_recording(rec, i0, i1, &e);
    if (!crop)
        st = e.code;

    mrs_fit_settings fs_;
    mrs_fit_settings_default(&fs_);
    mrs_params start = *p;
    char list[256] = "";
    for (size_t k = 0; k < sizeof FIT_OFFSETS / sizeof FIT_OFFSETS[0] && !st; k++) {
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", k ? "," : "",
                 FIT_OFFSETS[k].key);
        double v;
        /* A group key (c_us) scales every member. */
        static const char *const corner[4] = {"_fr", "_fl", "_rr", "_rl"};
        if (mrs_params_get(&start, FIT_OFFSETS[k].key, &v, NULL) == MRS_OK) {
            st = mrs_params_set(&start, FIT_OFFSETS[k].key, v * FIT_OFFSETS[k].factor, &e);
        } else {
            for (int q = 0; q < 4 && !st; q++) {
                char key[64];
                snprintf(key, sizeof key, "%s%s", FIT_OFFSETS[k].key, corner[q]);
                st = mrs_params_get(&start, key, &v, &e);
                if (!st)
                    st = mrs_params_set(&start, key, v * FIT_OFFSETS[k].factor, &e);
            }
        }
    }
    if (!st)
        st = mrs_fit_set_params(&fs_, list, &e);
    if (!st) {
        ident_settings(o, &fs_.ident);
        fs_.ident.window_start = w0 - a;
        fs_.ident.window_length = wl;
        st = mrs_sim_config_from_meta(&fs_.sim, crop, MRS_SIM_META_NUMERICS, &e);
        fs_.sim.settle_time = o->quick ? 3.0 : 5.0;
        fs_.sim_decimate = fs > 4000.0 ? 5 : 1;
        fs_.starts = 2; /* the start point and one random start, in parallel */
        fs_.maxeval = o->quick ? 40 : 80;
        fs_.maxtime = 0.0; /* a time limit would make the result machine-dependent */
        fs_.seed = o->seed;
    }
    fs_.progress.fn = sim_progress_cb; /* maps the fit's fraction into this step */
    fs_.progress.user = pg;
    mrs_fit_result *fr = NULL;
    char sub[PATH_CAP];
    if (!st)
        st = mrs_fit_run(crop, &start, NULL, &fs_, &fr, &e);
    if (!st)
        st = join(sub, sizeof sub, &e, "%s/fit", dir);
    if (!st)
        st = make_dir(sub, &e);
    if (!st) {
        mrs_output_options oo;
        mrs_output_options_default(&oo);
        oo.render = o->render;
        oo.command = o->command;
        st = mrs_fit_write_outputs(fr, &fs_, sub, &oo, &e);
    }
    if (st) {
        if (!pg->stopped)
            mrs_reproduce_note(res, "model fit failed: %s", e.msg);
    } else {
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
            mrs_reproduce_note(res, "model fit: %zu of %zu evaluations failed (first: %s)",
                               fr->failed_evaluations, fr->evaluations, fr->failure_msg);
    }
    mrs_fit_result_free(fr);
    mrs_recording_destroy(crop);
    F->time = mrs_clock_seconds() - t0;
}
#endif

/* ---- entry ---------------------------------------------------------------------- */

mrs_status mrs_reproduce_run(const mrs_params *p_in, const mrs_reproduce_options *o_in,
                             const char *dir, mrs_reproduce_result *res, mrs_error *err)
{
    if (!res || !dir || !*dir)
        return mrs_error_set(err, MRS_EINVAL, "reproduce: NULL result or empty folder name");
    mrs_library_init();
    double t_start = mrs_clock_seconds();
    mrs_reproduce_options o;
    if (o_in)
        o = *o_in;
    else
        mrs_reproduce_options_default(&o);
    mrs_reproduce_result_init(res);
    mrs_params p;
    if (p_in)
        p = *p_in;
    else
        mrs_params_default(&p);
    mrs_status st = mrs_params_validate(&p, err);
    if (st)
        return st;
    res->params = p;
    res->quick = o.quick;
    res->seed = o.seed;

    struct stat sb;
    if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return mrs_error_set(err, MRS_EIO, "%s: no such folder", dir);
    if (access(dir, W_OK | X_OK) != 0)
        return mrs_error_set(err, MRS_EIO, "%s: folder is not writable: %s", dir, strerror(errno));

    mrs_sim_config cfg;
    base_config(&o, &cfg);
    st = mrs_sim_config_validate(&cfg, &p, err);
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
    fig7_windows(&cfg, res->hold_start, res->fig7_zoom);
    res->sync_dip = cfg.sync_dip;
    res->sync_period = cfg.sync_period;
    mrs_ident_settings is;
    ident_settings(&o, &is);
    res->ident_window = is.window_length;

    char figdir[PATH_CAP];
    st = join(figdir, sizeof figdir, err, "%s/figures", dir);
    if (!st)
        st = make_dir(figdir, err);
    if (st)
        return st;

    progress pg = {&o, 0.0, 0.0, 0.0, "", 0};
    pg.total = MRS_REPRO_NCASES * (1.0 + 0.25) + 0.1;
    if (o.load_study && REPRO_HAVE_LOAD)
        pg.total += 2.6;
    if (o.damper && REPRO_HAVE_DAMPER)
        pg.total += 0.4;
    if (o.fit && REPRO_HAVE_FIT)
        pg.total += 3.0;

    linear_reference(&p, res);

    frf_keep fk[MRS_REPRO_NCASES];
    force_keep forcek[2];
    memset(fk, 0, sizeof fk);
    memset(forcek, 0, sizeof forcek);
    /* The cases one after the other (one thread uses FFTW at a time: plan
     * creation is not thread-safe); each recording is written to its .mat by
     * an OpenMP task beside the next case (compression and fsync take as long
     * as a simulation). Config 2's recording stays in memory for the fit. */
    mrs_recording *rec2 = NULL;
    int keep2 = o.fit && REPRO_HAVE_FIT;
    mrs_status wst[MRS_REPRO_NCASES] = {MRS_OK};
    mrs_error werr[MRS_REPRO_NCASES];
    memset(werr, 0, sizeof werr);
#ifdef _OPENMP
#pragma omp parallel num_threads(2)
#pragma omp single
#endif
    {
        for (int k = 0; k < MRS_REPRO_NCASES && !st; k++) {
            force_keep *fo = k == MRS_REPRO_CONSTANT ? &forcek[0] : k == 2 ? &forcek[1] : NULL;
            mrs_recording *rk = NULL;
            st = run_case(&p, &o, dir, k, res, k ? &fk[k] : NULL, fo, &rk, &pg, err);
            if (st)
                break;
            int keep = k == 2 && keep2;
            if (keep)
                rec2 = rk;
            if (o.keep_recordings) {
#ifdef _OPENMP
#pragma omp task firstprivate(k, rk, keep) shared(wst, werr, dir)
#endif
                {
                    wst[k] = write_case_recording(rk, dir, CASE_NAMES[k], &werr[k]);
                    if (!keep)
                        mrs_recording_destroy(rk);
                }
            } else if (!keep) {
                mrs_recording_destroy(rk);
            }
        }
        if (!st) {
            progress_begin(&pg, "figures", 0.1);
            mrs_error e = {0};
            if (fig07(&o, figdir, &forcek[0], &forcek[1], &e))
                mrs_reproduce_note(res, "Fig. 7 failed: %s", e.msg);
            if (fig10_11(&o, figdir, res, fk, &e))
                mrs_reproduce_note(res, "Figs. 10-11 failed: %s", e.msg);
            progress_end(&pg);
        }
#ifdef _OPENMP
#pragma omp taskwait
#endif
    }
    for (int k = 0; k < MRS_REPRO_NCASES && !st; k++)
        if (wst[k]) {
            st = wst[k];
            if (err)
                *err = werr[k];
        }
    for (int k = 0; k < 2; k++)
        force_keep_free(&forcek[k]);

#if REPRO_HAVE_FIT
    res->fit.available = 1;
    if (!st && o.fit) {
        progress_begin(&pg, "fit (config 2)", 3.0);
        step_fit(&p, &o, dir, rec2, res, &pg);
        progress_end(&pg);
    }
#else
    mrs_reproduce_note(res, "model fit (Fig. 12) not run: include/mrsusp/fit.h is not in this "
                            "build");
#endif
    mrs_recording_destroy(rec2);
    for (int k = 0; k < MRS_REPRO_NCASES; k++)
        frf_keep_free(&fk[k]);

#if REPRO_HAVE_LOAD
    if (!st && !pg.stopped && o.load_study) {
        progress_begin(&pg, "load study", 2.6);
        step_load_study(&p, &o, dir, res, &pg);
        progress_end(&pg);
    }
#else
    mrs_reproduce_note(res, "load study (Figs. 13-14) not run: include/mrsusp/load_study.h is "
                            "not in this build");
#endif
#if REPRO_HAVE_DAMPER
    if (!st && !pg.stopped && o.damper) {
        progress_begin(&pg, "damper", 0.4);
        step_damper(&p, &o, figdir, res, &pg);
        progress_end(&pg);
    }
#else
    mrs_reproduce_note(res, "damper figures (Figs. 4, 8) not run: include/mrsusp/damper.h is not "
                            "in this build");
#endif
    if (!st && pg.stopped)
        st = mrs_error_set(err, MRS_EINTERRUPTED, "reproduce: interrupted");
    res->time_total = mrs_clock_seconds() - t_start;
    return st;
}
