/* The tables of the reproduction report as data (SPEC §9): ROWS describes
 * every row of the side-by-side table — its quantity, the paper's value, a
 * getter that takes mrsusp's numbers from the result, the cell templates,
 * how the difference is formed, the note's parts — and REPORT_COLUMNS the
 * columns of the experiments table; report_build_table() turns them into
 * text (report_table.h). reproduce_report.c writes them out. */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "report_internal.h"
#include "report_table.h"

#define PATH_CAP 4096

/* ==== templates ========================================================== */

static void cat(char *dst, size_t cap, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void cat(char *dst, size_t cap, const char *fmt, ...)
{
    size_t len = strlen(dst);
    if (len + 1 >= cap)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(dst + len, cap - len, fmt, ap);
    va_end(ap);
}

/* x by a spec "[+].P(f|g|e)" (default %g), "n/a" when not finite. */
static void format_number(char *out, size_t cap, double x, const char *spec, size_t len)
{
    if (!isfinite(x)) {
        snprintf(out, cap, "n/a");
        return;
    }
    int plus = 0, prec = 6;
    char conv = 'g';
    size_t i = 0;
    if (i < len && spec[i] == '+') {
        plus = 1;
        i++;
    }
    if (i < len && spec[i] == '.') {
        prec = atoi(spec + i + 1);
        while (i < len && (spec[i] == '.' || (spec[i] >= '0' && spec[i] <= '9')))
            i++;
    }
    if (i < len)
        conv = spec[i];
    if (conv == 'f')
        snprintf(out, cap, plus ? "%+.*f" : "%.*f", prec, x);
    else if (conv == 'e')
        snprintf(out, cap, plus ? "%+.*e" : "%.*e", prec, x);
    else
        snprintf(out, cap, plus ? "%+.*g" : "%.*g", prec, x);
}

/* One placeholder's text (the part between the braces). */
static void placeholder(char *out, size_t cap, const char *ph, size_t len, const row_vals *v,
                        const double *paper)
{
    const char *colon = memchr(ph, ':', len), *bar = memchr(ph, '|', len);
    const size_t name_len = colon ? (size_t)(colon - ph) : bar ? (size_t)(bar - ph) : len;
    const char *spec = colon ? colon + 1 : "";
    const size_t spec_len = colon ? (size_t)((bar ? bar : ph + len) - spec) : 0;
    out[0] = '\0';
    if (name_len == 1 && ph[0] == 't') {
        snprintf(out, cap, "%s", v->t);
        return;
    }
    const int idx = atoi(ph + (ph[0] >= '0' && ph[0] <= '9' ? 0 : 1));
    if (ph[0] == 's') {
        snprintf(out, cap, "%s", idx < 4 && v->s[idx] ? v->s[idx] : "");
        return;
    }
    double x = NAN;
    if (ph[0] == 'q' && idx < 4)
        x = v->q[idx];
    else if (ph[0] == 'p' && idx < 4)
        x = paper[idx];
    else if (ph[0] >= '0' && ph[0] <= '9' && idx < 12)
        x = v->v[idx];
    format_number(out, cap, x, spec, spec_len);
    if (bar && isfinite(x))
        cat(out, cap, "%.*s", (int)(ph + len - bar - 1), bar + 1);
}

/* @p tmpl with its placeholders filled from @p v (and the paper's numbers). */
void report_expand(char *out, size_t cap, const char *tmpl, const row_vals *v,
                   const double *paper)
{
    out[0] = '\0';
    for (const char *c = tmpl; c && *c;) {
        const char *open = strchr(c, '{'), *close = open ? strchr(open, '}') : NULL;
        if (!open || !close) {
            cat(out, cap, "%s", c);
            break;
        }
        cat(out, cap, "%.*s", (int)(open - c), c);
        char ph[512];
        placeholder(ph, sizeof ph, open + 1, (size_t)(close - open - 1), v, paper);
        cat(out, cap, "%s", ph);
        c = close + 1;
    }
}

/* ==== the side-by-side table: rows as data =============================== */

/* How the difference (mrsusp − paper) is written. */
typedef enum diff_kind {
    D_ABS_REL, /* "+12 N (+2 %)" per pair */
    D_ABS,     /* "+0.12 Hz" per pair */
    D_REL,     /* "+1.2 %" per pair */
    D_TEXT     /* the getter's verdict ("same trend") */
} diff_kind;

typedef struct diff_spec {
    diff_kind kind;
    int decimals;
    const char *unit;   /* after each number */
    const char *sep;    /* between the pairs */
    const char *prefix, *suffix;
} diff_spec;

/* A part of a note: used when its flag is set by the getter (0: always). */
typedef struct note_part {
    unsigned flag;
    const char *text; /* template over the row's values */
} note_part;

/* Which step a row needs: when it did not run the row says so. */
typedef enum row_step {
    STEP_NONE = 0,
    STEP_IDENT,    /* the identification of case arg */
    STEP_IDENT_C2, /* the identification of config 2 */
    STEP_FIT,
    STEP_LOAD,
    STEP_LOOPS,
    STEP_MODULATION
} row_step;

struct row_desc;
typedef void (*row_getter)(const mrs_reproduce_result *res, const struct row_desc *d, int arg,
                           row_vals *v);

typedef struct row_desc {
    const char *section;
    const char *quantity;   /* template */
    const char *paper;      /* the paper's value as the paper gives it */
    double p[4];            /* the paper's numbers: the difference's references */
    row_step step;
    row_getter get;
    int arg;                /* the getter's argument: a case index, a band, ... */
    size_t (*count)(const mrs_reproduce_result *res); /* rows arg = 0.. (NULL: one) */
    const char *mrsusp;     /* template */
    diff_spec diff;
    const note_part *note;  /* parts, ended by a NULL text */
} row_desc;

enum { F_A = 1u, F_B = 2u, F_C = 4u, F_D = 8u, F_E = 16u, F_F = 32u };

static const char *const SIDE[2] = {"right", "left"};

static int close_rel(double ours, double paper, double tol)
{
    return isfinite(ours) && isfinite(paper) && fabs(ours - paper) <= tol * fabs(paper);
}

static const repro_case *cfg(const mrs_reproduce_result *res, int k)
{
    return &res->cases[k];
}

/* ---- getters: mrsusp's numbers of each row ------------------------------ */

static void get_force_hold(const mrs_reproduce_result *res, const row_desc *d, int k,
                           row_vals *v)
{
    const repro_case *c = cfg(res, k);
    v->v[0] = v->dv[0] = c->force_hold_amplitude;
    v->v[1] = c->force_hold_p2p_half;
    v->nd = 1;
    v->flags = close_rel(c->force_hold_amplitude, d->p[0], 0.2) ? F_A : F_B;
}

/* The start-up (arg 0) or stop (1) peak, constant / random; the ramp's
 * length for the note. */
static void get_force_peaks(const mrs_reproduce_result *res, const row_desc *d, int stop,
                            row_vals *v)
{
    (void)d;
    const repro_case *c0 = cfg(res, REPRO_CONSTANT), *c2 = cfg(res, 2);
    v->v[0] = v->dv[0] = stop ? c0->force_stop_peak : c0->force_startup_peak;
    v->v[1] = v->dv[1] = stop ? c2->force_stop_peak : c2->force_startup_peak;
    v->v[2] = stop ? res->t_stop : res->t_ramp_up;
    v->nd = 2;
}

/* Correlation (xcorr 0) or max cross-correlation (1) of config k. */
static void get_corr_kind(const mrs_reproduce_result *res, const row_desc *d, int k, int xcorr,
                          row_vals *v)
{
    const repro_case *c = cfg(res, k);
    const double ob = xcorr ? c->xcorr_before : c->corr_before;
    const double oa = xcorr ? c->xcorr_after : c->corr_after;
    v->q[0] = k;
    v->q[1] = c->current_mean;
    v->q[2] = c->current_std;
    v->v[0] = v->dv[0] = ob;
    v->v[1] = v->dv[1] = oa;
    v->nd = 2;
    v->flags = isfinite(ob) && isfinite(oa) && fabs(oa) < fabs(ob) ? F_A : F_B;
    if (!xcorr) {
        if (isfinite(oa) && oa < 0)
            v->flags |= F_C;
        if (fabs(fabs(oa) - d->p[1]) > 0.1 || fabs(fabs(ob) - d->p[0]) > 0.15)
            v->flags |= F_F;
        return;
    }
    const double lag = fabs(c->xcorr_lag_after_s), sp = res->sync_period;
    v->v[2] = c->xcorr_lag_after_s;
    v->v[3] = sp;
    v->v[4] = 0.5 / sp;
    if (fabs(oa - d->p[1]) > 0.1) {
        const int sync = res->sync_dip > 0 && isfinite(lag) && isfinite(sp) &&
                         fabs(lag - sp) < 0.1 * sp;
        v->flags |= sync ? F_D : F_E;
    }
}

static void get_corr(const mrs_reproduce_result *res, const row_desc *d, int k, row_vals *v)
{
    get_corr_kind(res, d, k, 0, v);
}

static void get_xcorr(const mrs_reproduce_result *res, const row_desc *d, int k, row_vals *v)
{
    get_corr_kind(res, d, k, 1, v);
}

static void get_coherence_from(const mrs_reproduce_result *res, const row_desc *d, int arg,
                               row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_case *c2 = cfg(res, 2);
    int any_dip = 0;
    for (int k = 1; k <= 4; k++) {
        const repro_case *c = cfg(res, k);
        char a[32], b[32];
        format_number(a, sizeof a, c->coherence_from_dips_hz, ".2f", 3);
        format_number(b, sizeof b, c->coherence_from_hz, ".2f", 3);
        cat(v->t, sizeof v->t, "%sc%d: %s%s (strictly: %s%s)", k > 1 ? "; " : "", k, a,
            isfinite(c->coherence_from_dips_hz) ? " Hz" : "", b,
            isfinite(c->coherence_from_hz) ? " Hz" : "");
        any_dip |= c->n_dips > 0;
    }
    cat(v->t, sizeof v->t, "; config 2 γ² < 0.9 in");
    for (size_t i = 0; i < c2->n_dips && i < REPRO_MAX_DIPS; i++)
        cat(v->t, sizeof v->t, "%s %.2f–%.2f Hz", i ? "," : "", c2->dips[i][0], c2->dips[i][1]);
    if (!c2->n_dips)
        cat(v->t, sizeof v->t, " no interval");
    v->dv[0] = c2->coherence_from_dips_hz;
    v->nd = 1;
    v->v[0] = 100.0 * c2->coherence_frac_2_25;
    v->flags = (any_dip ? F_A : 0u) |
               (isfinite(c2->coherence_from_dips_hz) && c2->coherence_from_dips_hz < 1.4 ? F_B
                                                                                        : 0u);
}

static void get_coherence_trend(const mrs_reproduce_result *res, const row_desc *d, int arg,
                                row_vals *v)
{
    (void)d;
    (void)arg;
    int mono = 1;
    for (int k = 1; k <= 4; k++) {
        char a[32];
        format_number(a, sizeof a, cfg(res, k)->coherence_mean_2_25, ".4f", 3);
        cat(v->t, sizeof v->t, "%sc%d %s", k > 1 ? ", " : "mean γ² 2–25 Hz: ", k, a);
        if (k > 1 && !(cfg(res, k)->coherence_mean_2_25 <= cfg(res, k - 1)->coherence_mean_2_25))
            mono = 0;
    }
    const double c1 = cfg(res, 1)->coherence_mean_2_25, c4 = cfg(res, 4)->coherence_mean_2_25;
    snprintf(v->d_text, sizeof v->d_text, "%s",
             !isfinite(c1) || !isfinite(c4) ? "n/a"
             : mono                          ? "same trend"
             : c4 < c1                       ? "same overall trend, not monotonic"
                                             : "opposite trend");
}

static void get_peak_abs_h(const mrs_reproduce_result *res, const row_desc *d, int arg,
                           row_vals *v)
{
    (void)arg;
    double best = NAN, at = NAN;
    int bk = 0, bb = 0;
    for (int k = 1; k <= 4; k++)
        for (int s = 0; s < 2; s++)
            if (isfinite(cfg(res, k)->peak_abs_h[s]) &&
                (!isfinite(best) || cfg(res, k)->peak_abs_h[s] > best)) {
                best = cfg(res, k)->peak_abs_h[s];
                at = cfg(res, k)->peak_abs_h_hz[s];
                bk = k;
                bb = s;
            }
    v->v[0] = v->dv[0] = best * 1e3;
    v->v[1] = bk;
    v->v[2] = at;
    v->s[0] = SIDE[bb];
    v->nd = 1;
    v->na = !isfinite(best);
    v->flags = close_rel(best, d->p[0] * 1e-3, 0.25) ? F_A : F_B;
}

/* A right/left pair of config 2 (arg: which), natural frequencies for the note. */
enum { RL_FIRST, RL_SECOND, RL_WHEEL, RL_EXCITER };

static void get_right_left(const mrs_reproduce_result *res, const row_desc *d, int which,
                           row_vals *v)
{
    (void)d;
    const repro_case *c2 = cfg(res, 2);
    const double *x = which == RL_FIRST    ? c2->first_resonance_hz
                      : which == RL_SECOND ? c2->second_resonance_hz
                      : which == RL_WHEEL  ? c2->wheel_minimum_hz
                                           : c2->exciter_resonance_hz;
    static const int nat[4][2] = {{1, 2}, {1, 2}, {7, 8}, {3, 4}};
    for (int b = 0; b < 2; b++) {
        v->v[b] = v->dv[b] = x[b];
        v->v[2 + b] = res->natural_hz[nat[which][b]];
    }
    v->nd = 2;
    if (which == RL_SECOND)
        v->flags = isfinite(x[0]) && x[0] >= 4.0 && x[0] <= 7.5 && isfinite(x[1]) &&
                           x[1] >= 4.0 && x[1] <= 7.5
                       ? F_A
                       : F_B;
}

static void get_fit_error(const mrs_reproduce_result *res, const row_desc *d, int arg,
                          row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_fit *F = &res->fit;
    v->v[0] = F->error_before;
    v->v[1] = F->error_after;
    v->v[2] = (double)F->n_fitted;
    v->v[3] = (double)F->evaluations;
    if (isfinite(F->error_before) && F->error_after > 0)
        snprintf(v->d_text, sizeof v->d_text, "error cut %.3g-fold",
                 F->error_before / F->error_after);
    else
        snprintf(v->d_text, sizeof v->d_text, "n/a");
}

static void get_fit_replay(const mrs_reproduce_result *res, const row_desc *d, int arg,
                           row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_fit *F = &res->fit;
    for (int k = 0; k < 5; k++) {
        v->v[2 * k] = F->replay_nrmse_start[k];
        v->v[2 * k + 1] = F->replay_nrmse_fitted[k];
    }
    v->na = !F->replay_ran;
    const double a = F->replay_nrmse_start[0], b = F->replay_nrmse_fitted[0];
    if (F->replay_ran && b > 0.0)
        snprintf(v->d_text, sizeof v->d_text, "a_sf %.3g-fold closer", a / b);
    else
        snprintf(v->d_text, sizeof v->d_text, "n/a");
}

static size_t count_fitted(const mrs_reproduce_result *res)
{
    return res->fit.ran ? res->fit.n_fitted : 0;
}

static void get_fitted(const mrs_reproduce_result *res, const row_desc *d, int k, row_vals *v)
{
    (void)d;
    const repro_fit *F = &res->fit;
    v->s[0] = F->keys[k];
    v->v[0] = F->start[k];
    v->v[1] = v->dv[0] = F->values[k];
    v->v[2] = v->ref[0] = F->truth[k];
    v->nd = 1;
    v->flags = close_rel(F->values[k], F->truth[k], 0.05) ? F_A : F_B;
}

/* The first resonance unloaded (arg 0) or loaded (1): experiment, linear. */
static void get_load_resonance(const mrs_reproduce_result *res, const row_desc *d, int loaded,
                               row_vals *v)
{
    (void)d;
    const repro_load *L = &res->load;
    const double *e = loaded ? L->first_res_loaded : L->first_res_unloaded;
    const double *l = loaded ? L->lin_first_res_loaded : res->lin_first_res_hz;
    for (int b = 0; b < 2; b++) {
        v->v[b] = e[b];
        v->v[2 + b] = l[b];
        /* Unloaded: the linear model's where the experiment has none. */
        v->dv[b] = loaded || isfinite(e[b]) ? e[b] : l[b];
    }
    v->nd = 2;
    for (int i = 0; i < 3; i++)
        v->v[4 + i] = res->natural_hz[i];
    v->v[7] = L->first_res_loaded[0] / L->first_res_unloaded[0];
    v->flags = isfinite(v->v[7]) ? F_A : F_B;
}

static void get_phase_change(const mrs_reproduce_result *res, const row_desc *d, int arg,
                             row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_load *L = &res->load;
    for (int b = 0; b < 2; b++) {
        v->v[2 * b] = v->dv[b] = L->max_phase_change_deg[b];
        v->v[2 * b + 1] = L->max_phase_change_hz[b];
        v->v[4 + 2 * b] = L->lin_max_phase_change_deg[b];
        v->v[5 + 2 * b] = L->lin_max_phase_change_hz[b];
    }
    v->nd = 2;
}

static void get_phase_at_resonance(const mrs_reproduce_result *res, const row_desc *d, int arg,
                                   row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_load *L = &res->load;
    for (int b = 0; b < 2; b++) {
        v->v[2 * b] = v->dv[b] = L->phase_change_at_loaded_res_deg[b];
        v->v[2 * b + 1] = L->phase_change_at_loaded_res_hz[b];
        v->v[4 + b] = L->lin_phase_change_at_loaded_res_deg[b];
    }
    v->nd = 2;
}

static void get_fxlms(const mrs_reproduce_result *res, const row_desc *d, int arg, row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_load *L = &res->load;
    const int ok[4] = {L->fxlms_ok[0], L->fxlms_ok[1], L->lin_fxlms_ok[0], L->lin_fxlms_ok[1]};
    for (int i = 0; i < 4; i++)
        v->s[i] = ok[i] ? "met" : "NOT met";
    snprintf(v->d_text, sizeof v->d_text, "%s",
             ok[0] && ok[1] ? "same verdict" : "different verdict (experiment)");
}

static void get_magnitude(const mrs_reproduce_result *res, const row_desc *d, int arg,
                          row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_load *L = &res->load;
    v->v[0] = L->magnitude_ratio[0];
    v->v[1] = L->magnitude_ratio[1];
    v->v[2] = L->lin_magnitude_ratio[0];
    v->v[3] = L->lin_magnitude_ratio[1];
    v->v[4] = v->ref[0] = L->m_unloaded / L->m_loaded;
    v->dv[0] = 0.5 * (L->magnitude_ratio[0] + L->magnitude_ratio[1]);
    v->nd = 1;
}

/* The sidebands of band k (the bandwidths 5, 11, 25 Hz when absent). */
static void get_sidebands(const mrs_reproduce_result *res, const row_desc *d, int k,
                          row_vals *v)
{
    (void)d;
    const repro_damper *D = &res->damper;
    static const double dflt[3] = {5.0, 11.0, 25.0};
    const int have = (size_t)k < D->n_bw;
    v->q[0] = have ? D->bandwidth_hz[k] : dflt[k];
    v->absent = !have;
    v->v[0] = v->dv[0] = D->sideband_lo_hz[k];
    v->v[1] = v->dv[1] = D->sideband_hi_hz[k];
    v->nd = 2;
}

static void get_harmonics(const mrs_reproduce_result *res, const row_desc *d, int arg,
                          row_vals *v)
{
    (void)d;
    (void)arg;
    const double *h = res->damper.harmonic_psd;
    for (int i = 0; i < 4; i++)
        v->v[i] = h[i + 1];
    snprintf(v->d_text, sizeof v->d_text, "%s",
             h[2] > h[1] && h[2] > h[3] && h[4] > h[3] ? "same" : "differs");
}

static void get_loops(const mrs_reproduce_result *res, const row_desc *d, int arg, row_vals *v)
{
    (void)d;
    (void)arg;
    const repro_damper *D = &res->damper;
    v->absent = D->n_loops < 10;
    if (v->absent)
        return;
    v->v[0] = D->loop_width_velocity[7];
    v->v[1] = D->loop_width_velocity[8];
    v->v[2] = D->loop_width_velocity[9];
    v->v[3] = D->loop_peak_force[6];
    snprintf(v->d_text, sizeof v->d_text, "%s",
             v->v[0] < v->v[1] && v->v[1] < v->v[2] ? "same" : "differs");
}

/* ---- the rows --------------------------------------------------------- */

#define NOPAPER {NAN, NAN, NAN, NAN}
/* The differences the rows use. */
#define DIFF_N {D_ABS_REL, 0, " N", " / ", "", ""}
#define DIFF_CORR {D_ABS, 2, "", " → ", "", ""}
#define DIFF_HZ {D_ABS, 2, " Hz", ", ", "", ""}
#define DIFF_DEG {D_ABS, 0, "°", ", ", "", ""}
#define DIFF_SIDEBAND {D_ABS, 1, "", " / ", "", " Hz"}
#define DIFF_VERDICT {D_TEXT, 0, "", "", "", ""}

static const char *const SEC_FORCE = "Fig. 7: shock-absorber force F_sa,fl";
static const char *const SEC_CORR = "Correlation of the damper forces (SPEC §5.5)";
static const char *const SEC_PATHS = "Identified paths (Figs. 10, 11)";
static const char *const SEC_MODEL = "Model and load study (Figs. 12–14)";
static const char *const SEC_DAMPER = "Damper (Figs. 4, 8)";

static const note_part NOTE_HOLD_CONST[] = {
    {F_A, "Agrees within 20 %."},
    {F_B, "Differs by more than 20 %: the 12 Hz force is set by the exciter amplitude (2 mm), "
          "the wheel/exciter dynamics and the Bouc-Wen force at 0.36 A of Table 1 with s_bw = "
          "1000 (SPEC §3.6); nothing was tuned."},
    {0, NULL}};
static const note_part NOTE_HOLD_RANDOM[] = {
    {F_A, "Agrees within 20 %."},
    {F_B, "Differs by more than 20 %: the largest force of the random case depends on the "
          "peaks of the current realisation (clamped to [0, 1.4 A])."},
    {0, NULL}};
static const note_part NOTE_STARTUP[] = {
    {0, "Largest |F| during the spin-up ({2:.0f} s ramp to 15 Hz, +1 s). The paper gives no "
        "ramp durations; the simulated spin-up is a linear ramp (SPEC §4), so the time spent "
        "near each resonance, and the force reached there, depend on that choice."},
    {0, NULL}};
static const note_part NOTE_STOP[] = {
    {0, "Largest |F| after the hold ({2:.0f} s ramp down to 0 Hz, then idle); the same caveat "
        "on the ramp as for the start-up."},
    {0, NULL}};
#define NOTE_REMOVAL                                                                        \
    {F_A, "Harmonic removal lowers it, as in the paper."},                                  \
    {                                                                                       \
        F_B, "Harmonic removal does not lower it, unlike the paper."                        \
    }
static const note_part NOTE_CORR[] = {
    NOTE_REMOVAL,
    {F_C, " The sign is kept (the paper lists magnitudes only)."},
    {F_F, " The values differ from the paper's: the coefficient comes from the shared road "
          "excitation and the two random current realisations (independent, seeded), which a "
          "simulation reproduces only in kind."},
    {0, NULL}};
static const note_part NOTE_XCORR[] = {
    NOTE_REMOVAL,
    {F_D, " After removal the maximum stays higher than the paper's, at a lag of {2:.2f} s: "
          "the period of the simulated synchronisation slow-downs (alternately right and left "
          "every {3:.3g} s, the same shape each time; SPEC §4 leaves their pattern open). They "
          "modulate both road forces alike and leave sidebands at 11.9 ± k·{4:.3g} Hz outside "
          "the removed ±0.4 Hz bands."},
    {F_E, " After removal the maximum stays higher than the paper's, at a lag of {2:.2f} s "
          "(not the {3:.3g} s period of the simulated synchronisation slow-downs). Not traced "
          "further; a broadband part common to both forces (both dampers move with the same "
          "body) is the likely source."},
    {0, NULL}};
static const note_part NOTE_COHERENCE_FROM[] = {
    {0, "'from': lowest frequency above which γ² ≥ 0.9 at every usable bin (removed harmonic "
        "bands excluded) up to 25 Hz, allowing dips no wider than 0.5 Hz; 'strictly' allows "
        "none. Config 2 is ≥ 0.9 on {0:.0f} % of 2–25 Hz."},
    {F_A, " Where there are dips they sit at anti-resonances of the simulated paths (small "
          "acceleration response, e.g. the exciter anti-resonance near 7.8 Hz), as the paper's "
          "did at 13.5–19 Hz."},
    {F_B, " The simulation has no sensor noise and no unmodelled dynamics, so its coherence "
          "stays high further down than the car's."},
    {0, NULL}};
static const note_part NOTE_COHERENCE_TREND[] = {
    {0, "The paper attributes the drop to more nonlinearity at higher currents; in the "
        "simulation the only nonlinearities are the Bouc-Wen dampers, the current clamp and "
        "tire lift-off."},
    {0, NULL}};
static const note_part NOTE_PEAK[] = {
    {F_A, "Same order and size."},
    {F_B, "Differs by more than 25 %: the level of |H| is set by the body mass and the "
          "oscillator gain g_res of Table 2."},
    {0, NULL}};
static const note_part NOTE_FIRST_RES[] = {
    {0, "Lowest peak (≥ 3 dB prominence) of the identified |H| in 1–4 Hz. The model with Table "
        "2 values has its body modes at {2:.2f} and {3:.2f} Hz (undamped linear system, SPEC "
        "§9), so a first resonance near 1.5 Hz rather than 1.8–2 Hz is expected: the paper's "
        "value is not reached by these parameters."},
    {0, NULL}};
static const note_part NOTE_SECOND_RES[] = {
    {F_A, "Maximum of the smoothed identified |H_b| (±0.3 Hz) in 4–7.5 Hz: inside the paper's "
          "band; it is the oscillator of eq. 16 (f_res = 5.5 Hz, the mechanical model has no "
          "mode there)."},
    {F_B, "No interior maximum of the smoothed |H_b| in 4–7.5 Hz."},
    {0, NULL}};
static const note_part NOTE_WHEEL[] = {
    {0, "Minimum of the identified |H_b| smoothed over ±0.3 Hz (the raw estimate has "
        "single-bin notches where the coherence dips) in 13–20 Hz. Table 2's front tires (k_t "
        "75 000 / 110 000 N/m) put the undamped front-wheel modes at {2:.2f} and {3:.2f} Hz "
        "(SPEC §9), so the minima sit near those."},
    {0, NULL}};
static const note_part NOTE_EXCITER[] = {
    {0, "Maximum of the identified |H_b| smoothed over ±0.3 Hz in 7.5–10 Hz (n/a: no interior "
        "maximum). The undamped exciter modes of Table 2 are at {2:.2f} and {3:.2f} Hz; in |H| "
        "they show as an anti-resonance near 7.9 Hz followed by a rise."},
    {0, NULL}};
static const note_part NOTE_FIT[] = {
    {0, "Here the 'measurement' is the simulated config 2 (Table 2 values), so the fit starts "
        "from Table 2 with four values put off (c_us ×1.5, k_t_fr ×0.8, ζ_res ×2, g_res ×1.3) "
        "and must find them back; the paper fitted its model to the measured car. The fit "
        "drives the model with config 2's currents and its measured road (z_r) over the "
        "analysis window plus a lead-in in phase with that road (not the whole run, to save "
        "time)."},
    {0, NULL}};
static const note_part NOTE_REPLAY[] = {
    {0, "Config 2 replayed by the start and by the fitted model with its own measured currents "
        "and road (as 'mrsusp simulate --replay', fit/replay/): the RMS of simulated − measured "
        "over the RMS of the measured channel. The time-domain check beside the |H| fit of "
        "Fig. 12."},
    {0, NULL}};
static const note_part NOTE_FITTED[] = {
    {F_A, "Recovered within 5 %."},
    {F_B, "Not recovered within 5 %: |H| is insensitive to it at this noise level, or the "
          "evaluation budget of the reproduction run stopped the fit early (see "
          "fit/summary.json)."},
    {0, NULL}};
static const note_part NOTE_UNLOADED[] = {
    {0, "SPEC §9: with Table 2 as printed the undamped body modes are {4:.2f} Hz (roll), "
        "{5:.2f} and {6:.2f} Hz (heave/pitch); the paper's 1.8 Hz is not reached by these "
        "values. The code was not tuned to hit it."},
    {0, NULL}};
static const note_part NOTE_LOADED[] = {
    {F_A, "Ratio loaded/unloaded {7:.2f} (paper 1.4/1.8 = 0.78; sqrt(300/460) = 0.81 for a "
          "mass on a spring). The resonance falls with the load as in the paper, from a lower "
          "start (see the row above)."},
    {F_B, "Not found (see the notes)."},
    {0, NULL}};
static const note_part NOTE_PHASE[] = {
    {0, "The analysed band excludes the removed harmonic bands and (experiment) bins "
        "ill-conditioned in either load. The experiment's estimate is noisy near "
        "anti-resonances, where the coherence drops; the linearised model gives the noise-free "
        "change. The paper's maximum sits at the band edge 1.2 Hz, below its loaded resonance; "
        "with this model's lower resonances the largest change moves accordingly."},
    {0, NULL}};
static const note_part NOTE_PHASE_AT_RES[] = {
    {0, "|Δφ| at the usable bin nearest the loaded first resonance of each path."}, {0, NULL}};
static const note_part NOTE_FXLMS[] = {
    {0, "Where the experiment fails but the linear model passes, the violation sits at noisy "
        "bins near an anti-resonance (low coherence), not in the paths themselves."},
    {0, NULL}};
static const note_part NOTE_MAGNITUDE[] = {
    {0, "Above the body resonance the acceleration per unit force scales as 1/m_s; the median "
        "over 1.2–25 Hz is close to the mass ratio when that part dominates the band."},
    {0, NULL}};
static const note_part NOTE_SIDEBANDS[] = {
    {0, "Bouc-Wen damper alone, piston 12 Hz / 1 mm, 0.36/0.15 A (damper.h); the sideband is "
        "where the random-current force PSD exceeds the constant-current one by 10 dB, within "
        "20 dB of its peak. Ideal modulation spreads f0 ± B."},
    {0, NULL}};
static const note_part NOTE_HARMONICS[] = {
    {0, "The force-velocity characteristic is odd, so the even harmonics stay small."},
    {0, NULL}};
static const note_part NOTE_LOOPS[] = {{0, "With s_bw = 1000 (SPEC §3.6)."}, {0, NULL}};

#define CORR_ROWS(k, pc0, pc1, px0, px1)                                                      \
    {SEC_CORR, "correlation coefficient, config {q0:.0f} ({q1:.2f}/{q2:.2f} A), before → after", \
     #pc0 " → " #pc1, {pc0, pc1, NAN, NAN}, STEP_IDENT, get_corr, k, NULL,                    \
     "{0:.2f} → {1:.2f}", DIFF_CORR, NOTE_CORR},                          \
    {SEC_CORR,                                                                                \
     "max normalised cross-correlation, config {q0:.0f} ({q1:.2f}/{q2:.2f} A), before → after", \
     #px0 " → " #px1, {px0, px1, NAN, NAN}, STEP_IDENT, get_xcorr, k, NULL,                   \
     "{0:.2f} → {1:.2f}", DIFF_CORR, NOTE_XCORR}

static const row_desc ROWS[] = {
    {SEC_FORCE, "force amplitude at the 12 Hz hold, constant 0.36 A", "≈ 500 N",
     {500, NAN, NAN, NAN}, STEP_NONE, get_force_hold, REPRO_CONSTANT, NULL,
     "{0:.0f| N} (max |F|; half peak-to-peak {1:.0f| N})", DIFF_N,
     NOTE_HOLD_CONST},
    {SEC_FORCE, "force range at the 12 Hz hold, random current (config 2)", "≈ ±800 N",
     {800, NAN, NAN, NAN}, STEP_NONE, get_force_hold, 2, NULL,
     "±{0:.0f| N} (max |F| over the hold)", DIFF_N, NOTE_HOLD_RANDOM},
    {SEC_FORCE, "start-up resonance force, constant / random", "600 N / 800 N",
     {600, 800, NAN, NAN}, STEP_NONE, get_force_peaks, 0, NULL, "{0:.0f| N} / {1:.0f| N}",
     DIFF_N, NOTE_STARTUP},
    {SEC_FORCE, "stop resonance force, constant / random", "700 N / 800 N", {700, 800, NAN, NAN},
     STEP_NONE, get_force_peaks, 1, NULL, "{0:.0f| N} / {1:.0f| N}",
     DIFF_N, NOTE_STOP},
    CORR_ROWS(1, 0.37, 0.06, 0.71, 0.07),
    CORR_ROWS(2, 0.42, 0.06, 0.73, 0.08),
    CORR_ROWS(3, 0.28, 0.14, 0.56, 0.14),
    CORR_ROWS(4, 0.19, 0.14, 0.75, 0.14),
    {SEC_PATHS, "multiple coherence ≈ 1 (γ² ≥ 0.9) from … to 25 Hz",
     "from 2.0 Hz (config 2: from 1.4 Hz)", {1.4, NAN, NAN, NAN}, STEP_NONE, get_coherence_from,
     0, NULL, "{t}", {D_ABS, 2, " Hz", "", "config 2: ", ""}, NOTE_COHERENCE_FROM},
    {SEC_PATHS, "coherence lower at higher currents", "yes (mean current 0.12 → 0.78 A)",
     NOPAPER, STEP_NONE, get_coherence_trend, 0, NULL, "{t}", DIFF_VERDICT,
     NOTE_COHERENCE_TREND},
    {SEC_PATHS, "peak of |H| (1–25 Hz, all configs)", "up to 7·10⁻³ m s⁻² N⁻¹",
     {7.0, NAN, NAN, NAN}, STEP_NONE, get_peak_abs_h, 0, NULL,
     "{0:.2f}·10⁻³ (config {1:.0f}, {s0}, at {2:.2f} Hz)", {D_ABS_REL, 2, "·10⁻³", "", "", ""},
     NOTE_PEAK},
    {SEC_PATHS, "first resonance, identified (config 2)", "≈ 2 Hz (measured)",
     {2.0, 2.0, NAN, NAN}, STEP_IDENT_C2, get_right_left, RL_FIRST, NULL,
     "right {0:.2f| Hz}, left {1:.2f| Hz}", DIFF_HZ, NOTE_FIRST_RES},
    {SEC_PATHS, "second resonance", "4–7.5 Hz (oscillator at 5.5 Hz)", {5.5, 5.5, NAN, NAN},
     STEP_IDENT_C2, get_right_left, RL_SECOND, NULL, "right {0:.2f| Hz}, left {1:.2f| Hz} (config 2)",
     {D_ABS, 2, " Hz", ", ", "", " vs 5.5 Hz"}, NOTE_SECOND_RES},
    {SEC_PATHS, "wheel-related minima", "15.5 Hz (right), 17.5 Hz (left)",
     {15.5, 17.5, NAN, NAN}, STEP_IDENT_C2, get_right_left, RL_WHEEL, NULL,
     "right {0:.2f| Hz}, left {1:.2f| Hz} (config 2)", DIFF_HZ,
     NOTE_WHEEL},
    {SEC_PATHS, "exciter resonance", "≈ 8.5 Hz", {8.5, 8.5, NAN, NAN}, STEP_IDENT_C2,
     get_right_left, RL_EXCITER, NULL, "right {0:.2f| Hz}, left {1:.2f| Hz} (config 2)",
     DIFF_HZ, NOTE_EXCITER},
    {SEC_MODEL, "model fit on config 2 (eq. 17), log-|H| error", "“satisfactory” (no number given)",
     NOPAPER, STEP_FIT, get_fit_error, 0, NULL,
     "{0:.4g} → {1:.4g} ({2:.0f} parameters, {3:.0f} evaluations)", DIFF_VERDICT,
     NOTE_FIT},
    {SEC_MODEL, "fitted {s0} (start → fitted)", "(paper: tuned, values in Table 2)", NOPAPER,
     STEP_FIT, get_fitted, 0, count_fitted, "{0:.5g} → {1:.5g} (simulated with {2:.5g})",
     {D_REL, 1, " %", "", "", " from the simulated value"}, NOTE_FITTED},
    {SEC_MODEL, "time-domain replay of config 2, NRMSE (start → fitted)", "(not in the paper)",
     NOPAPER, STEP_FIT, get_fit_replay, 0, NULL,
     "a_sf {0:.3g} → {1:.3g}; F_sa_fr {2:.3g} → {3:.3g}; F_sa_fl {4:.3g} → {5:.3g}; "
     "z_sa_fr {6:.3g} → {7:.3g}; z_sa_fl {8:.3g} → {9:.3g}",
     DIFF_VERDICT, NOTE_REPLAY},
    {SEC_MODEL, "first resonance, model unloaded", "1.8 Hz", {1.8, 1.8, NAN, NAN}, STEP_NONE,
     get_load_resonance, 0, NULL,
     "experiment {0:.2f} / {1:.2f} Hz; linearised model {2:.2f} / {3:.2f} Hz (right / left)",
     DIFF_HZ, NOTE_UNLOADED},
    {SEC_MODEL, "first resonance, model loaded (460 kg)", "1.4 Hz", {1.4, 1.4, NAN, NAN},
     STEP_LOAD, get_load_resonance, 1, NULL,
     "experiment {0:.2f} / {1:.2f} Hz; linearised model {2:.2f} / {3:.2f} Hz",
     DIFF_HZ, NOTE_LOADED},
    {SEC_MODEL, "largest phase change, loaded vs unloaded (1.2–25 Hz)",
     "63° (right), 61° (left), at 1.2 Hz", {63, 61, NAN, NAN}, STEP_LOAD, get_phase_change, 0,
     NULL,
     "experiment {0:.0f}° at {1:.2f} Hz (right), {2:.0f}° at {3:.2f} Hz (left); linear {4:.0f}° "
     "at {5:.2f} Hz, {6:.0f}° at {7:.2f} Hz",
     DIFF_DEG, NOTE_PHASE},
    {SEC_MODEL, "phase change at the loaded first resonance", "40° at 1.4 Hz", {40, 40, NAN, NAN},
     STEP_LOAD, get_phase_at_resonance, 0, NULL,
     "experiment {0:.0f}° (right, at {1:.2f} Hz), {2:.0f}° (left, at {3:.2f} Hz); linear "
     "{4:.0f}°, {5:.0f}°",
     DIFF_DEG, NOTE_PHASE_AT_RES},
    {SEC_MODEL, "FxLMS condition |Δφ| < 90° everywhere", "met", NOPAPER, STEP_LOAD, get_fxlms, 0,
     NULL, "experiment: right {s0}, left {s1}; linear: right {s2}, left {s3}",
     DIFF_VERDICT, NOTE_FXLMS},
    {SEC_MODEL, "magnitude with passengers", "decreases roughly in proportion to the mass",
     NOPAPER, STEP_LOAD, get_magnitude, 0, NULL,
     "median |H_loaded|/|H_unloaded|: experiment {0:.2f} / {1:.2f}, linear {2:.2f} / {3:.2f} "
     "(mass ratio {4:.2f})",
     {D_ABS, 2, "", "", "", " vs the mass ratio"}, NOTE_MAGNITUDE},
    {SEC_DAMPER, "modulation: {q0:.0f} Hz current band → force sidebands", "7–17 Hz",
     {7, 17, NAN, NAN}, STEP_MODULATION, get_sidebands, 0, NULL, "{0:.1f}–{1:.1f} Hz",
     DIFF_SIDEBAND, NOTE_SIDEBANDS},
    {SEC_DAMPER, "modulation: {q0:.0f} Hz current band → force sidebands", "1–23 Hz",
     {1, 23, NAN, NAN}, STEP_MODULATION, get_sidebands, 1, NULL, "{0:.1f}–{1:.1f} Hz",
     DIFF_SIDEBAND, NOTE_SIDEBANDS},
    {SEC_DAMPER, "modulation: {q0:.0f} Hz current band → force sidebands", "(not stated)",
     NOPAPER, STEP_MODULATION, get_sidebands, 2, NULL, "{0:.1f}–{1:.1f} Hz",
     DIFF_SIDEBAND, NOTE_SIDEBANDS},
    {SEC_DAMPER, "modulation: odd harmonics dominate", "36 and 60 Hz", NOPAPER, STEP_MODULATION,
     get_harmonics, 0, NULL,
     "force PSD at 24/36/48/60 Hz: {0:.3g} / {1:.3g} / {2:.3g} / {3:.3g} N²/Hz (25 Hz band)",
     DIFF_VERDICT, NOTE_HARMONICS},
    {SEC_DAMPER, "loops grow with frequency at 1.4 A (Fig. 4b)", "yes", NOPAPER, STEP_LOOPS,
     get_loops, 0, NULL,
     "loop width (Δv at F = 0): {0:.3f} / {1:.3f} / {2:.3f} m/s at 1.5 / 6 / 20 Hz; peak force "
     "{3:.0f} N at 1.4 A",
     DIFF_VERDICT, NOTE_LOOPS},
};

/* ---- rows into text ------------------------------------------------------- */

/* Did the step a row needs run? If not, the row's mrsusp cell (*cell) and
 * note (returned) say so. */
static const char *step_absent(const mrs_reproduce_result *res, const row_desc *d,
                               const char **cell)
{
    *cell = "not run";
    switch (d->step) {
    case STEP_IDENT:
    case STEP_IDENT_C2:
        *cell = "not identified";
        return cfg(res, d->step == STEP_IDENT ? d->arg : 2)->identified
                   ? NULL
                   : "Not identified (see the notes).";
    case STEP_FIT: return res->fit.ran ? NULL : "The model fit did not run (see the notes).";
    case STEP_LOAD: return res->load.ran ? NULL : "The load study did not run (see the notes).";
    case STEP_LOOPS:
        return res->damper.ran_loops ? NULL : "The loop study did not run (see the notes).";
    case STEP_MODULATION:
        return res->damper.ran_modulation ? NULL
                                          : "The modulation study did not run (see the notes).";
    case STEP_NONE: break;
    }
    return NULL;
}

/* One difference "mrsusp − reference" (or "n/a"). */
static void diff_one(char *out, size_t cap, const diff_spec *s, double ours, double ref)
{
    if (!isfinite(ours) || !isfinite(ref) || (s->kind == D_REL && ref == 0.0)) {
        snprintf(out, cap, "n/a");
        return;
    }
    const double d = ours - ref;
    if (s->kind == D_ABS) {
        snprintf(out, cap, "%+.*f%s", s->decimals, d, s->unit);
    } else if (s->kind == D_REL) {
        snprintf(out, cap, "%+.*f%s", s->decimals, 100.0 * d / fabs(ref), s->unit);
    } else {
        snprintf(out, cap, "%s%.*f%s", d >= 0 ? "+" : "", s->decimals, d, s->unit);
        if (ref != 0.0)
            cat(out, cap, " (%+.0f %%)", 100.0 * d / fabs(ref));
    }
}

static void diff_cell(char *out, size_t cap, const diff_spec *s, const row_vals *v)
{
    if (s->kind == D_TEXT) {
        snprintf(out, cap, "%s", v->d_text);
        return;
    }
    int any = 0;
    char parts[4][96];
    for (size_t i = 0; i < v->nd; i++) {
        diff_one(parts[i], sizeof parts[i], s, v->dv[i], v->ref[i]);
        any |= strcmp(parts[i], "n/a") != 0;
    }
    if (!any) {
        snprintf(out, cap, "n/a");
        return;
    }
    snprintf(out, cap, "%s", s->prefix);
    for (size_t i = 0; i < v->nd; i++)
        cat(out, cap, "%s%s", i ? s->sep : "", parts[i]);
    cat(out, cap, "%s", s->suffix);
}

static void add_row(table *t, const mrs_reproduce_result *res, const row_desc *d, int arg)
{
    if (t->n >= t->cap)
        return;
    row *r = &t->r[t->n++];
    memset(r, 0, sizeof *r);
    row_vals v;
    memset(&v, 0, sizeof v);
    for (size_t i = 0; i < 12; i++)
        v.v[i] = NAN;
    for (size_t i = 0; i < 4; i++) {
        v.q[i] = v.dv[i] = NAN;
        v.ref[i] = d->p[i];
    }
    const char *absent_cell;
    const char *absent = step_absent(res, d, &absent_cell);
    d->get(res, d, arg, &v);
    r->section = d->section;
    report_expand(r->quantity, sizeof r->quantity, d->quantity, &v, d->p);
    snprintf(r->paper, sizeof r->paper, "%s", d->paper);
    if (absent || v.absent) {
        snprintf(r->mrsusp, sizeof r->mrsusp, "%s", absent_cell);
        snprintf(r->diff, sizeof r->diff, "n/a");
        snprintf(r->note, sizeof r->note, "%s",
                 absent ? absent : "The step did not run (see the notes).");
        return;
    }
    if (v.na)
        snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
    else
        report_expand(r->mrsusp, sizeof r->mrsusp, d->mrsusp, &v, d->p);
    diff_cell(r->diff, sizeof r->diff, &d->diff, &v);
    for (const note_part *np = d->note; np && np->text; np++)
        if (!np->flag || (v.flags & np->flag)) {
            char part[640];
            report_expand(part, sizeof part, np->text, &v, d->p);
            cat(r->note, sizeof r->note, "%s", part);
        }
}

void report_build_table(const mrs_reproduce_result *res, table *t)
{
    for (size_t i = 0; i < sizeof ROWS / sizeof ROWS[0]; i++) {
        const row_desc *d = &ROWS[i];
        if (!d->count) {
            add_row(t, res, d, d->arg);
            continue;
        }
        const size_t n = d->count(res); /* 0: none to list (another row says why) */
        for (size_t k = 0; k < n; k++)
            add_row(t, res, d, (int)k);
    }
}

/* ==== the experiments table ============================================== */

int report_file_exists(const char *dir, const char *rel, const char *ext)
{
    char p[PATH_CAP];
    snprintf(p, sizeof p, "%s/%s%s", dir, rel, ext);
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* A case's numbers for the columns; {t} its output links. */
void report_case_values(const mrs_reproduce_result *res, int k, const char *dir, row_vals *v)
{
    const repro_case *c = cfg(res, k);
    memset(v, 0, sizeof *v);
    const double x[12] = {c->current_mean,   c->current_std,   c->achieved_mean[0],
                          c->achieved_std[0], c->achieved_mean[1], c->achieved_std[1],
                          (double)c->seed,  c->window_start,  c->window_start + c->window_length,
                          c->corr_before,   c->corr_after,    c->coherence_from_dips_hz};
    memcpy(v->v, x, sizeof x);
    v->q[0] = c->xcorr_before;
    v->q[1] = c->xcorr_after;
    v->s[0] = c->name;
    if (report_file_exists(dir, c->name, "/recording.mat"))
        cat(v->t, sizeof v->t, "[recording](%s/recording.mat), ", c->name);
    if (report_file_exists(dir, c->name, "/ident/frf.csv"))
        cat(v->t, sizeof v->t, "[frf.csv](%s/ident/frf.csv), [summary](%s/ident/summary.json)",
            c->name, c->name);
}

const report_column REPORT_COLUMNS[] = {
    {"case", "{s0}"},
    {"current mean/std [A]", "{0:.2f} / {1:.2f}"},
    {"achieved fr, fl [A]", "{2:.3f}/{3:.3f}, {4:.3f}/{5:.3f}"},
    {"seed", "{6:.0f}"},
    {"window [s]", "{7:.1f}–{8:.1f}"},
    {"r before → after", "{9:.2f} → {10:.2f}"},
    {"max xcorr before → after", "{q0:.2f} → {q1:.2f}"},
    {"γ² ≥ 0.9 from", "{11:.2f| Hz}"},
    {"outputs", "{t}"},
};
const size_t REPORT_N_COLUMNS = sizeof REPORT_COLUMNS / sizeof REPORT_COLUMNS[0];

size_t report_table_capacity(void)
{
    return sizeof ROWS / sizeof ROWS[0] + 24; /* every row once, fitted parameters each */
}
