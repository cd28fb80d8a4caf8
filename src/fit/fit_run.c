/* Model identification (SPEC §6, paper sec. 4.3, eq. 17): drive the model
 * like the experiment, push the simulated channels through mrs_identify(),
 * minimise the log-magnitude error with NLopt in log-parameter space. */
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <gsl/gsl_rng.h>
#include <nlopt.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "fit_internal.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"

/* ---- context -------------------------------------------------------------- */

typedef struct fit_var_rt {
    fit_key key;
    double start[MRS_FIT_MAX_MEMBERS];
    double lb, ub; /* bounds of x = ln(value/start) */
} fit_var_rt;

typedef struct fit_ctx {
    const mrs_recording *rec;
    mrs_params start;
    const mrs_fit_settings *s;
    mrs_ident_settings ident; /* with the automatic choices pinned */
    mrs_sim_config sim;       /* with the driving arrays */
    size_t n;                 /* free variables */
    fit_var_rt vars[MRS_FIT_MAX_PARAMS];
    mrs_drive drive;          /* the recording's inputs at the simulation rate */
    const mrs_fit_target *target;
    mrs_fit_target *own_target;
    /* shared state (guarded by critical(mrs_fit_state) / atomics) */
    atomic_int stop;          /* 1 callback, 2 time limit */
    size_t evals, failed;
    char failure_msg[MRS_ERROR_MSG_SIZE];
    mrs_progress_info prog; /* done = evaluations, total = budget, value = best E */
    int stage;              /* 0 start point, 1 global stage, 2 local stage */
    double t0;
    double penalty;
    double start_E;
    int start_known;
} fit_ctx;

static int get_stop(fit_ctx *c)
{
    return atomic_load(&c->stop);
}

static void set_stop(fit_ctx *c, int v)
{
    atomic_store(&c->stop, v);
}

static void ctx_free(fit_ctx *c)
{
    mrs_drive_free(&c->drive);
    mrs_fit_target_free(c->own_target);
    c->own_target = NULL;
}

unsigned mrs_fit_sim_decimate(const mrs_fit_settings *s, double fs)
{
    if (s->sim_decimate)
        return s->sim_decimate;
    /* Twice the analysis rate: the pipeline's anti-alias filter (100 Hz)
     * still has a decade of room, the integrator keeps its 0.1 ms step
     * (substeps follow fast_max_step), and the fitted values move by about
     * 1e-4 relative (bench/README.md, bench_fit). */
    const double want = 2.0 * s->ident.fs_target;
    const double q = want > 0.0 && fs > want ? floor(fs / want) : 1.0;
    return q > 1000.0 ? 1000u : (unsigned)q;
}


/* ---- preparation and validation ------------------------------------------- */

static mrs_status check_settings(const mrs_fit_settings *s, mrs_error *err)
{
    if (s->n_params < 1 || s->n_params > MRS_FIT_MAX_PARAMS)
        return mrs_error_set(err, MRS_EINVAL, "n_params: 1 to %d parameters to fit (got %zu)",
                             MRS_FIT_MAX_PARAMS, s->n_params);
    if (!(s->bound_factor > 1.0 && s->bound_factor <= 1e6))
        return mrs_error_set(err, MRS_EINVAL, "bound_factor: must be in (1, 1e6] (got %g)",
                             s->bound_factor);
    if (!(s->f_lo >= 0.0) || !(s->f_hi > s->f_lo) || !isfinite(s->f_hi))
        return mrs_error_set(err, MRS_EINVAL, "f_lo, f_hi: bad error band %g-%g Hz", s->f_lo, s->f_hi);
    if (s->n_bands > MRS_FIT_MAX_BANDS)
        return mrs_error_set(err, MRS_EINVAL, "bands: at most %d excluded bands", MRS_FIT_MAX_BANDS);
    for (size_t i = 0; i < s->n_bands; i++)
        if (!(s->bands[i].lo >= 0.0) || !(s->bands[i].hi > s->bands[i].lo))
            return mrs_error_set(err, MRS_EINVAL, "bands: excluded band %zu (%g-%g Hz) is empty",
                                 i + 1, s->bands[i].lo, s->bands[i].hi);
    if (s->sim_decimate > 1000)
        return mrs_error_set(err, MRS_EINVAL,
                             "sim_decimate: simulation decimation must be 0 (automatic) or "
                             "1..1000 (got %u)",
                             s->sim_decimate);
    if (s->starts < 1 || s->starts > 256)
        return mrs_error_set(err, MRS_EINVAL, "starts: must be 1..256 (got %zu)", s->starts);
    if (s->maxeval < 1 || s->maxeval > 100000000)
        return mrs_error_set(err, MRS_EINVAL, "maxeval: evaluations per run must be >= 1 (got %zu)",
                             s->maxeval);
    if (s->global != MRS_FIT_GLOBAL_NONE && (s->global_maxeval < 1 || s->global_maxeval > 100000000))
        return mrs_error_set(err, MRS_EINVAL, "global_maxeval: must be >= 1 (got %zu)",
                             s->global_maxeval);
    if ((unsigned)s->method > MRS_FIT_MMA || (unsigned)s->global > MRS_FIT_GLOBAL_DIRECT)
        return mrs_error_set(err, MRS_EINVAL, "method: unknown optimisation method");
    if (!(s->xtol > 0.0) || !(s->ftol >= 0.0) || !(s->fd_step > 0.0 && s->fd_step < 1.0) ||
        !(s->initial_step > 0.0 && s->initial_step <= 10.0) || !(s->maxtime >= 0.0) ||
        !isfinite(s->maxtime) || !isfinite(s->xtol) || !isfinite(s->ftol))
        return mrs_error_set(err, MRS_EINVAL,
                             "bad tolerances (xtol %g > 0, ftol %g >= 0, fd step %g in (0,1), "
                             "initial step %g in (0,10], time limit %g >= 0)",
                             s->xtol, s->ftol, s->fd_step, s->initial_step, s->maxtime);
    if ((unsigned)s->drive > MRS_DRIVE_PROTOCOL)
        return mrs_error_set(err, MRS_EINVAL, "drive: unknown road source %d", (int)s->drive);
    if (!(isfinite(s->lead_in) && s->lead_in <= 600.0))
        return mrs_error_set(err, MRS_EINVAL, "lead_in: %g s: at most 600 (< 0: automatic)",
                             s->lead_in);
    if (s->threads < 0 || s->threads > 1024)
        return mrs_error_set(err, MRS_EINVAL, "threads: must be 0..1024 (got %d)", s->threads);
    if (s->ident.n_inputs < 1 || s->ident.n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "ident.n_inputs: 1 to %d paths (got %zu)", MRS_IDENT_MAX_INPUTS,
                             s->ident.n_inputs);
    return MRS_OK;
}

/* Factor bounds of one member from absolute bounds (NaN side: default). */
static mrs_status member_bounds(const char *key, const char *member, double start, double lo,
                                double hi, double F, double *flo, double *fhi, mrs_error *err)
{
    char who[2 * MRS_FIT_KEY_SIZE + 16];
    if (strcmp(key, member) == 0)
        snprintf(who, sizeof who, "'%s'", key);
    else
        snprintf(who, sizeof who, "'%s' (member %s)", key, member);
    *flo = 1.0 / F;
    *fhi = F;
    int neg = start < 0.0;
    if ((!isnan(lo) && (neg ? !(lo < 0.0) : !(lo > 0.0))) ||
        (!isnan(hi) && (neg ? !(hi < 0.0) : !(hi > 0.0))))
        return mrs_error_set(err, MRS_ERANGE,
                             "bounds %g:%g of %s must be %s (the fit varies log values, keeping "
                             "the sign of the start value %g)",
                             lo, hi, who, neg ? "< 0" : "> 0", start);
    if (!neg) {
        if (!isnan(lo))
            *flo = lo / start;
        if (!isnan(hi))
            *fhi = hi / start;
    } else {
        if (!isnan(hi))
            *flo = hi / start;
        if (!isnan(lo))
            *fhi = lo / start;
    }
    if (*flo > 1.0 || *fhi < 1.0) {
        char lb[32], hb[32];
        snprintf(lb, sizeof lb, "%g", isnan(lo) ? start * (neg ? F : 1.0 / F) : lo);
        snprintf(hb, sizeof hb, "%g", isnan(hi) ? start * (neg ? 1.0 / F : F) : hi);
        return mrs_error_set(err, MRS_ERANGE,
                             "bounds %s:%s of %s exclude its start value %.10g: widen the bounds "
                             "or start inside them (--set %s=...)",
                             lb, hb, who, start, member);
    }
    return MRS_OK;
}

static mrs_status resolve_vars(fit_ctx *c, mrs_error *err)
{
    const mrs_fit_settings *s = c->s;
    c->n = s->n_params;
    for (size_t i = 0; i < c->n; i++) {
        fit_var_rt *v = &c->vars[i];
        mrs_status st = mrs_fit_resolve_key(s->params[i].key, &v->key, err);
        if (st)
            return st;
        double flo = 0.0, fhi = INFINITY;
        for (size_t j = 0; j < v->key.n; j++) {
            double x = *fit_field(&c->start, v->key.offset[j]);
            v->start[j] = x;
            if (!(x != 0.0) || !isfinite(x))
                return mrs_error_set(err, MRS_ERANGE,
                                     "cannot fit '%s': its start value is %g, and the fit varies "
                                     "ln(value/start); give a non-zero start with --set %s=...",
                                     v->key.member[j], x, v->key.member[j]);
            double a, b;
            st = member_bounds(s->params[i].key, v->key.member[j], x, s->params[i].lo,
                               s->params[i].hi, s->bound_factor, &a, &b, err);
            if (st)
                return st;
            flo = fmax(flo, a);
            fhi = fmin(fhi, b);
        }
        if (!(flo < fhi))
            return mrs_error_set(err, MRS_ERANGE,
                                 "bounds of '%s' leave no common range for its members (fit them "
                                 "one by one with the suffixed keys)",
                                 s->params[i].key);
        v->lb = log(flo);
        v->ub = log(fhi);
    }
    /* overlapping keys */
    for (size_t i = 0; i < c->n; i++)
        for (size_t j = 0; j < i; j++)
            for (size_t a = 0; a < c->vars[i].key.n; a++)
                for (size_t b = 0; b < c->vars[j].key.n; b++)
                    if (c->vars[i].key.offset[a] == c->vars[j].key.offset[b])
                        return mrs_error_set(err, MRS_EINVAL,
                                             "fitted parameters '%s' and '%s' both vary %s: give "
                                             "each once",
                                             s->params[j].key, s->params[i].key,
                                             c->vars[i].key.member[a]);
    return MRS_OK;
}

static const char *src_name(const mrs_recording *rec)
{
    const char *s = mrs_recording_source(rec);
    return s ? s : "recording";
}

static int has(const mrs_recording *rec, const char *name)
{
    return mrs_recording_find(rec, name) >= 0;
}

/* The recording's own identification needs its inputs and output. */
static mrs_status check_ident_channels(const mrs_recording *rec, const mrs_ident_settings *is,
                                       mrs_error *err)
{
    for (size_t b = 0; b < is->n_inputs; b++) {
        const char *in = is->inputs[b];
        if (!in)
            return mrs_error_set(err, MRS_EINVAL, "input %zu has no channel name", b + 1);
        if (has(rec, in))
            continue;
        if (is->spring_compensation && strncmp(in, "F_mr_", 5) == 0) {
            char fsa[64], zsa[64];
            snprintf(fsa, sizeof fsa, "F_sa_%s", in + 5);
            snprintf(zsa, sizeof zsa, "z_sa_%s", in + 5);
            if (has(rec, fsa) && has(rec, zsa))
                continue;
            return mrs_error_set(err, MRS_ENOTFOUND,
                                 "%s: the target |H| comes from the recording's identification, "
                                 "whose input '%s' needs channel '%s', or '%s' and '%s' (or give "
                                 "--target FRF.csv)",
                                 src_name(rec), in, in, fsa, zsa);
        }
        return mrs_error_set(err, MRS_ENOTFOUND,
                             "%s: the target |H| comes from the recording's identification, which "
                             "needs input channel '%s' (or give --target FRF.csv)",
                             src_name(rec), in);
    }
    if (!is->output || !has(rec, is->output))
        return mrs_error_set(err, MRS_ENOTFOUND,
                             "%s: the target |H| comes from the recording's identification, which "
                             "needs output channel '%s' (or give --target FRF.csv)",
                             src_name(rec), is->output ? is->output : "");
    return MRS_OK;
}

static mrs_status check_target(const mrs_fit_target *t, const mrs_fit_settings *s, mrs_error *err)
{
    const char *src = t->source ? t->source : "target";
    if (t->m != s->ident.n_inputs)
        return mrs_error_set(err, MRS_EINVAL, "%s: the target has %zu paths, the fit %zu", src,
                             t->m, s->ident.n_inputs);
    if (t->nf == 0 || !t->f || !t->absH || !t->valid)
        return mrs_error_set(err, MRS_EINVAL, "%s: empty target", src);
    size_t in_band = 0;
    for (size_t k = 0; k < t->nf; k++)
        if (t->f[k] >= s->f_lo && t->f[k] <= s->f_hi && t->valid[k])
            in_band++;
    if (in_band == 0)
        return mrs_error_set(err, MRS_ERANGE,
                             "%s: target FRF has no valid frequency in the fitted band %g-%g Hz (it "
                             "covers %g-%g Hz)",
                             src, s->f_lo, s->f_hi, t->f[0], t->f[t->nf - 1]);
    return MRS_OK;
}

static mrs_status prepare(fit_ctx *c, const mrs_recording *rec, const mrs_params *start,
                          const mrs_fit_target *target, const mrs_fit_settings *s, mrs_error *err)
{
    memset(c, 0, sizeof *c);
    c->rec = rec;
    c->s = s;
    if (!rec || !start || !s)
        return mrs_error_set(err, MRS_EINVAL, "NULL recording, parameters or settings");
    c->start = *start;
    c->ident = s->ident;
    c->target = target;
    mrs_status st = check_settings(s, err);
    if (!st)
        st = mrs_params_validate(start, err);
    if (!st)
        st = resolve_vars(c, err);
    if (st)
        return st;

    /* the currents first (cheap; the road may take probe simulations) */
    static const char *const CUR[2] = {"i_fr", "i_fl"};
    for (int k = 0; k < 2; k++)
        if (!has(rec, CUR[k]))
            return mrs_error_set(err, MRS_ENOTFOUND,
                                 "%s: no channel '%s': the model is driven by the measured front "
                                 "currents i_fr, i_fl",
                                 src_name(rec), CUR[k]);
    if (target)
        st = check_target(target, s, err);
    else
        st = check_ident_channels(rec, &s->ident, err);
    if (st)
        return st;

    /* The recording's own inputs: its currents and its road (replay.h). */
    mrs_drive_options dro;
    mrs_drive_options_default(&dro);
    dro.source = s->drive;
    dro.lead_in = s->lead_in;
    dro.decimate = mrs_fit_sim_decimate(s, mrs_recording_fs(rec));
    dro.phase_fixed = s->phase_source == MRS_FIT_PHASE_FIXED;
    dro.phase_offset = s->phase_offset;
    mrs_sim_config base = s->sim;
    base.fs = mrs_recording_fs(rec) / dro.decimate;
    st = mrs_drive_from_recording(rec, start, &base, &dro, &c->drive, err);
    if (st)
        return st;
    c->sim = s->sim;
    mrs_drive_config(&c->drive, &c->sim);
    st = mrs_sim_config_validate(&c->sim, start, err);
    if (st)
        return mrs_error_prefix(err, "simulation driven by %s: ", src_name(rec));
    return MRS_OK;
}

mrs_status mrs_fit_validate(const mrs_recording *rec, const mrs_params *start,
                            const mrs_fit_target *target, const mrs_fit_settings *s,
                            mrs_error *err)
{
    mrs_error err_local; /* prepare() returns prefixed callee codes read from err */
    err = mrs_error_or(err, &err_local);
    fit_ctx *c = mrs_calloc(1, sizeof *c);
    if (!c)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = prepare(c, rec, start, target, s, err);
    ctx_free(c);
    mrs_free(c);
    return st;
}

/* ---- one evaluation -------------------------------------------------------- */

typedef struct eval_out {
    double E;
    double Ep[MRS_IDENT_MAX_INPUTS];
    size_t nused;
    double *curve;        /* [m·nf] simulated |H| at the target's bins (NaN: none) */
    unsigned char *used;  /* [m·nf] */
} eval_out;

static void params_at(const fit_ctx *c, const double *x, mrs_params *p)
{
    *p = c->start;
    for (size_t i = 0; i < c->n; i++) {
        const fit_var_rt *v = &c->vars[i];
        double fac = exp(x[i]);
        for (size_t j = 0; j < v->key.n; j++)
            *fit_field(p, v->key.offset[j]) = v->start[j] * fac;
    }
}

static int excluded_user(const mrs_fit_settings *s, size_t b, double f)
{
    for (size_t i = 0; i < s->n_bands; i++) {
        const mrs_fit_band *B = &s->bands[i];
        if ((B->paths == 0 || (B->paths >> b) & 1u) && f >= B->lo && f <= B->hi)
            return 1;
    }
    return 0;
}

/* E of eq. 17 on log-magnitude (see fit.h). */
static mrs_status error_of(const fit_ctx *c, const mrs_ident_result *res, eval_out *o,
                           mrs_error *err)
{
    const mrs_fit_target *t = c->target;
    const mrs_h1_result *h = res->h1;
    const size_t nf = t->nf, ns = h->nf, m = t->m;
    double sum = 0.0;
    size_t cnt = 0;
    for (size_t b = 0; b < m; b++) {
        double sb = 0.0;
        size_t cb = 0;
        size_t j = 0;
        for (size_t k = 0; k < nf; k++) {
            size_t idx = b * nf + k;
            o->curve[idx] = NAN;
            o->used[idx] = 0;
            double f = t->f[k];
            if (f < h->f[0] || f > h->f[ns - 1])
                continue;
            while (j + 1 < ns && h->f[j + 1] <= f)
                j++;
            double w = (j + 1 < ns) ? (f - h->f[j]) / (h->f[j + 1] - h->f[j]) : 0.0;
            int ok = 1, harm = 0;
            double lg = 0.0;
            for (int q = 0; q < 2 && ok; q++) {
                size_t jj = j + (size_t)q;
                double wq = q ? w : 1.0 - w;
                if (wq == 0.0)
                    continue;
                double a = cabs(h->H[b * ns + jj]);
                if (!h->valid[jj] || !(a > 0.0) || !isfinite(a))
                    ok = 0;
                else
                    lg += wq * log10(a);
                if (mrs_ident_bin_removed(res, jj))
                    harm = 1;
            }
            if (!ok)
                continue;
            o->curve[idx] = pow(10.0, lg);
            double at = t->absH[idx];
            if (f < c->s->f_lo || f > c->s->f_hi || !t->valid[k] || !(at > 0.0) ||
                (harm && c->s->exclude_harmonics) || excluded_user(c->s, b, f))
                continue;
            double dlt = lg - log10(at);
            sb += dlt * dlt;
            cb++;
            o->used[idx] = 1;
        }
        o->Ep[b] = cb ? sb / (double)cb : NAN;
        sum += sb;
        cnt += cb;
    }
    o->nused = cnt;
    if (cnt == 0)
        return mrs_error_set(err, MRS_ERANGE,
                             "no frequency bin is left in the error: check the band %g-%g Hz, the "
                             "excluded bands and the validity of the target and simulated FRFs",
                             c->s->f_lo, c->s->f_hi);
    o->E = sum / (double)cnt;
    return MRS_OK;
}

static const char *const STAGE_NAMES[3] = {"fit: start point", "fit: global", "fit: local"};

/* The fit's report (call inside critical(mrs_fit_state)). */
static int report_progress(fit_ctx *c)
{
    c->prog.stage = STAGE_NAMES[c->stage < 0 || c->stage > 2 ? 0 : c->stage];
    c->prog.fraction =
        c->prog.total ? fmin(1.0, (double)c->prog.done / (double)c->prog.total) : 0.0;
    return mrs_progress_report_info(&c->s->progress, &c->prog);
}

static int sim_progress(const mrs_progress_info *info, void *user)
{
    (void)info;
    fit_ctx *c = user;
    if (get_stop(c))
        return 1;
    int rc = 0;
    if (c->s->progress.fn) {
        MRS_OMP(omp critical(mrs_fit_state))
        {
            rc = report_progress(c);
        }
        if (rc)
            set_stop(c, 1);
    }
    return rc;
}

/* Simulate at x and identify. *keep (may be NULL) receives the result. */
static mrs_status simulate_identify(fit_ctx *c, const double *x, mrs_ident_result **keep,
                                    mrs_error *err)
{
    mrs_params p;
    params_at(c, x, &p);
    mrs_status st = mrs_params_validate(&p, err);
    if (st)
        return st;
    mrs_progress cb = {sim_progress, c};
    mrs_recording *rec = NULL;
    st = mrs_sim_run(&p, &c->sim, &cb, &rec, NULL, err);
    if (st)
        return st;
    mrs_ident_result *res = NULL;
    st = mrs_identify(rec, &p, &c->ident, &res, err);
    mrs_recording_destroy(rec);
    if (st)
        return mrs_error_prefix(err, "identification of the simulated recording: ");
    *keep = res;
    return MRS_OK;
}

static mrs_status evaluate(fit_ctx *c, const double *x, eval_out *o, mrs_error *err)
{
    mrs_ident_result *res = NULL;
    mrs_status st = simulate_identify(c, x, &res, err);
    if (!st)
        st = error_of(c, res, o, err);
    mrs_ident_result_free(res);
    return st;
}

/* ---- optimiser runs ------------------------------------------------------- */

typedef struct fit_run {
    fit_ctx *c;
    nlopt_opt opt;
    int stage;             /* 1 global, 2 local */
    size_t evals;
    double f_best;
    double x_best[MRS_FIT_MAX_PARAMS];
    int have_best;
    eval_out best;         /* curves of the best point */
    eval_out work;         /* scratch */
    nlopt_result result;
    mrs_status fatal;      /* allocation failure inside an evaluation */
} fit_run;

static mrs_status eval_alloc(eval_out *o, size_t mn)
{
    o->curve = mrs_malloc(mn * sizeof *o->curve);
    o->used = mrs_malloc(mn);
    if (!o->curve || !o->used)
        return MRS_ENOMEM;
    for (size_t i = 0; i < mn; i++) {
        o->curve[i] = NAN;
        o->used[i] = 0;
    }
    return MRS_OK;
}

static void eval_free(eval_out *o)
{
    mrs_free(o->curve);
    mrs_free(o->used);
    o->curve = NULL;
    o->used = NULL;
}

static void eval_copy(eval_out *dst, const eval_out *src, size_t mn)
{
    dst->E = src->E;
    memcpy(dst->Ep, src->Ep, sizeof dst->Ep);
    dst->nused = src->nused;
    memcpy(dst->curve, src->curve, mn * sizeof *dst->curve);
    memcpy(dst->used, src->used, mn);
}

/* Book-keeping after one evaluation (any thread). */
static void record(fit_run *r, const double *x, const eval_out *o, mrs_status st,
                   const mrs_error *e)
{
    fit_ctx *c = r->c;
    size_t mn = c->target->m * c->target->nf;
    double E = st ? c->penalty : o->E;
    if (st == MRS_EINTERRUPTED)
        return;
    r->evals++;
    if (!st && (!r->have_best || E < r->f_best)) {
        r->have_best = 1;
        r->f_best = E;
        memcpy(r->x_best, x, c->n * sizeof *x);
        eval_copy(&r->best, o, mn);
    }
    int rc = 0;
    MRS_OMP(omp critical(mrs_fit_state))
    {
        c->evals++;
        if (st) {
            if (c->failed++ == 0 && e)
                snprintf(c->failure_msg, sizeof c->failure_msg, "%s", e->msg);
        }
        c->prog.done = c->evals;
        c->stage = r->stage;
        if (!st && (isnan(c->prog.value) || E < c->prog.value))
            c->prog.value = E;
        rc = report_progress(c);
    }
    if (rc)
        set_stop(c, 1);
    if (c->s->maxtime > 0.0 && mrs_clock_seconds() - c->t0 > c->s->maxtime && !get_stop(c))
        set_stop(c, 2);
}

static int is_start(const fit_ctx *c, const double *x)
{
    for (size_t i = 0; i < c->n; i++)
        if (x[i] != 0.0)
            return 0;
    return 1;
}

/* One objective value at x into r (uses r->work). Returns E (penalty on failure). */
static double value_at(fit_run *r, const double *x, eval_out *o)
{
    fit_ctx *c = r->c;
    if (get_stop(c))
        return c->penalty;
    if (c->start_known && is_start(c, x)) {
        /* the start point is known: do not simulate it again */
        return c->start_E;
    }
    mrs_error e = {0};
    mrs_status st = evaluate(c, x, o, &e);
    if (st == MRS_ENOMEM)
        r->fatal = MRS_ENOMEM;
    record(r, x, o, st, &e);
    return st ? c->penalty : o->E;
}

static double objective(unsigned n, const double *x, double *grad, void *data)
{
    fit_run *r = data;
    fit_ctx *c = r->c;
    if (get_stop(c) || r->fatal) {
        nlopt_force_stop(r->opt);
        return c->penalty;
    }
    if (!grad) {
        double E = value_at(r, x, &r->work);
        if (get_stop(c) || r->fatal)
            nlopt_force_stop(r->opt);
        return E;
    }
    /* Forward differences: the base point and n shifted points in parallel;
     * book-keeping in index order afterwards, so the result does not depend
     * on the thread count. */
    size_t np = (size_t)n + 1, mn = c->target->m * c->target->nf;
    double pts[MRS_FIT_MAX_PARAMS + 1][MRS_FIT_MAX_PARAMS];
    double h[MRS_FIT_MAX_PARAMS];
    eval_out outs[MRS_FIT_MAX_PARAMS + 1];
    mrs_status sts[MRS_FIT_MAX_PARAMS + 1];
    mrs_error errs_first = {0};
    memset(outs, 0, sizeof outs);
    int alloc_ok = 1;
    for (size_t i = 0; i < np; i++) {
        memcpy(pts[i], x, n * sizeof *x);
        if (eval_alloc(&outs[i], mn))
            alloc_ok = 0;
        if (i > 0) {
            size_t d = i - 1;
            h[d] = c->s->fd_step;
            if (x[d] + h[d] > c->vars[d].ub)
                h[d] = -h[d];
            pts[i][d] += h[d];
        }
    }
    double vals[MRS_FIT_MAX_PARAMS + 1];
    if (!alloc_ok) {
        r->fatal = MRS_ENOMEM;
        for (size_t i = 0; i < np; i++)
            eval_free(&outs[i]);
        nlopt_force_stop(r->opt);
        return c->penalty;
    }
    int nt = c->s->threads;
    (void)nt;
    long npl = (long)np;
    MRS_OMP(omp parallel for schedule(dynamic) num_threads(nt > 0 ? nt : omp_get_max_threads()))
    for (long i = 0; i < npl; i++) {
        mrs_error e = {0};
        if (get_stop(c)) {
            sts[i] = MRS_EINTERRUPTED;
            vals[i] = c->penalty;
            continue;
        }
        if (c->start_known && is_start(c, pts[i])) {
            sts[i] = MRS_OK;
            outs[i].E = c->start_E;
            outs[i].nused = 1;
            vals[i] = c->start_E;
            continue;
        }
        sts[i] = evaluate(c, pts[i], &outs[i], &e);
        vals[i] = sts[i] ? c->penalty : outs[i].E;
        if (sts[i] && sts[i] != MRS_EINTERRUPTED) {
            MRS_OMP(omp critical(mrs_fit_state))
            {
                if (!errs_first.msg[0])
                    errs_first = e;
            }
        }
    }
    for (size_t i = 0; i < np; i++) {
        if (sts[i] == MRS_ENOMEM)
            r->fatal = MRS_ENOMEM;
        if (!(c->start_known && is_start(c, pts[i]) && sts[i] == MRS_OK))
            record(r, pts[i], &outs[i], sts[i], &errs_first);
    }
    for (size_t d = 0; d < n; d++)
        grad[d] = (vals[d + 1] - vals[0]) / h[d];
    for (size_t i = 0; i < np; i++)
        eval_free(&outs[i]);
    if (get_stop(c) || r->fatal)
        nlopt_force_stop(r->opt);
    return vals[0];
}

static nlopt_algorithm local_algorithm(mrs_fit_method m)
{
    switch (m) {
    case MRS_FIT_SBPLX: return NLOPT_LN_SBPLX;
    case MRS_FIT_NELDERMEAD: return NLOPT_LN_NELDERMEAD;
    case MRS_FIT_COBYLA: return NLOPT_LN_COBYLA;
    case MRS_FIT_LBFGS: return NLOPT_LD_LBFGS;
    case MRS_FIT_MMA: return NLOPT_LD_MMA;
    case MRS_FIT_BOBYQA:
    default: return NLOPT_LN_BOBYQA;
    }
}

static nlopt_algorithm global_algorithm(mrs_fit_global g)
{
    switch (g) {
    case MRS_FIT_GLOBAL_ISRES: return NLOPT_GN_ISRES;
    case MRS_FIT_GLOBAL_DIRECT: return NLOPT_GN_DIRECT_L;
    case MRS_FIT_GLOBAL_CRS2:
    default: return NLOPT_GN_CRS2_LM;
    }
}

static int is_gradient(mrs_fit_method m)
{
    return m == MRS_FIT_LBFGS || m == MRS_FIT_MMA;
}

/* Run one NLopt optimisation from x0 (in place). */
static void run_opt(fit_run *r, nlopt_algorithm alg, double *x0, size_t maxeval)
{
    fit_ctx *c = r->c;
    unsigned n = (unsigned)c->n;
    double lb[MRS_FIT_MAX_PARAMS], ub[MRS_FIT_MAX_PARAMS];
    for (size_t i = 0; i < c->n; i++) {
        lb[i] = c->vars[i].lb;
        ub[i] = c->vars[i].ub;
        if (x0[i] < lb[i])
            x0[i] = lb[i];
        if (x0[i] > ub[i])
            x0[i] = ub[i];
    }
    r->opt = nlopt_create(alg, n);
    if (!r->opt) {
        r->fatal = MRS_ENOMEM;
        r->result = NLOPT_OUT_OF_MEMORY;
        return;
    }
    nlopt_set_min_objective(r->opt, objective, r);
    nlopt_set_lower_bounds(r->opt, lb);
    nlopt_set_upper_bounds(r->opt, ub);
    size_t me = maxeval;
    if (r->stage == 2 && is_gradient(c->s->method))
        me = maxeval / (c->n + 1) > 0 ? maxeval / (c->n + 1) : 1;
    nlopt_set_maxeval(r->opt, (int)(me > 2000000000 ? 2000000000 : me));
    if (r->stage == 2) {
        nlopt_set_xtol_abs1(r->opt, c->s->xtol);
        nlopt_set_ftol_rel(r->opt, c->s->ftol);
        if (!is_gradient(c->s->method)) {
            double dx[MRS_FIT_MAX_PARAMS];
            for (size_t i = 0; i < c->n; i++) {
                /* a first step that fits inside the box around x0 */
                double room = fmax(ub[i] - x0[i], x0[i] - lb[i]);
                dx[i] = fmin(c->s->initial_step, 0.5 * (ub[i] - lb[i]));
                if (dx[i] > room)
                    dx[i] = room;
                if (!(dx[i] > 0.0))
                    dx[i] = 0.5 * (ub[i] - lb[i]);
            }
            nlopt_set_initial_step(r->opt, dx);
        }
        if (c->s->method == MRS_FIT_LBFGS)
            nlopt_set_vector_storage(r->opt, 10);
    }
    double f = 0.0;
    r->result = nlopt_optimize(r->opt, x0, &f);
    nlopt_destroy(r->opt);
    r->opt = NULL;
}

/* ---- the fit -------------------------------------------------------------- */

void mrs_fit_result_free(mrs_fit_result *r)
{
    if (!r)
        return;
    mrs_free(r->bands);
    mrs_free(r->f);
    mrs_free(r->absH_target);
    mrs_free(r->absH_start);
    mrs_free(r->absH_fitted);
    mrs_free(r->used);
    mrs_free(r->target_source);
    mrs_free(r);
}

/* Target from the recording's own identification (through its FRF table,
 * as a frf.csv target would be); pins the automatic settings on it. */
static mrs_status own_target(fit_ctx *c, mrs_error *err)
{
    mrs_ident_result *res = NULL;
    mrs_status st = mrs_identify(c->rec, &c->start, &c->s->ident, &res, err);
    if (st)
        return mrs_error_prefix(err, "identification of the target recording: ");
    mrs_frf *table = NULL;
    mrs_fit_target *t = NULL;
    st = mrs_frf_from_ident(res, NULL, NULL, &table, err);
    if (!st) {
        mrs_free(table->source);
        if (!(table->source = mrs_strdup(src_name(c->rec))))
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    if (!st)
        st = mrs_fit_target_from_frf(table, c->s, &t, err);
    mrs_frf_free(table);
    if (st) {
        mrs_ident_result_free(res);
        return st;
    }
    c->own_target = t;
    c->target = t;
    c->ident.window_start = res->window_start;
    c->ident.window_length = res->window_length;
    if (isnan(res->f0)) {
        c->ident.f0_source = MRS_F0_NONE;
    } else {
        c->ident.f0_source = MRS_F0_FIXED;
        c->ident.f0 = res->f0;
    }
    mrs_ident_result_free(res);
    return check_target(t, c->s, err);
}

static mrs_status result_alloc(mrs_fit_result *R, const mrs_fit_target *t)
{
    size_t mn = t->m * t->nf;
    R->m = t->m;
    R->nf = t->nf;
    R->f = mrs_malloc(t->nf * sizeof *R->f);
    R->absH_target = mrs_malloc(mn * sizeof *R->absH_target);
    R->absH_start = mrs_malloc(mn * sizeof *R->absH_start);
    R->absH_fitted = mrs_malloc(mn * sizeof *R->absH_fitted);
    R->used = mrs_malloc(mn);
    R->target_source = mrs_strdup(t->source ? t->source : "target");
    if (!R->f || !R->absH_target || !R->absH_start || !R->absH_fitted || !R->used ||
        !R->target_source)
        return MRS_ENOMEM;
    memcpy(R->f, t->f, t->nf * sizeof *R->f);
    memcpy(R->absH_target, t->absH, mn * sizeof *R->absH_target);
    return MRS_OK;
}

static void fill_vars(const fit_ctx *c, const double *x, mrs_fit_result *R)
{
    R->n_vars = c->n;
    for (size_t i = 0; i < c->n; i++) {
        const fit_var_rt *v = &c->vars[i];
        mrs_fit_var *o = &R->vars[i];
        memset(o, 0, sizeof *o);
        snprintf(o->key, sizeof o->key, "%s", c->s->params[i].key);
        o->n_members = v->key.n;
        o->factor = exp(x[i]);
        for (size_t j = 0; j < v->key.n; j++) {
            snprintf(o->member[j], sizeof o->member[j], "%s", v->key.member[j]);
            o->start[j] = v->start[j];
            o->fitted[j] = v->start[j] * o->factor;
        }
        o->lo_factor = exp(v->lb);
        o->hi_factor = exp(v->ub);
        double span = v->ub - v->lb;
        o->at_bound = x[i] <= v->lb + 1e-6 * span ? -1 : x[i] >= v->ub - 1e-6 * span ? 1 : 0;
    }
}

/* Hold the automatic pipeline choices of @p res fixed for every later
 * evaluation (fit.h): the window and the removed harmonic bands. */
static void pin_automatic(fit_ctx *c, const mrs_ident_result *res)
{
    c->ident.window_start = res->window_start;
    c->ident.window_length = res->window_length;
    if (isnan(res->f0)) {
        c->ident.f0_source = MRS_F0_NONE;
    } else {
        c->ident.f0_source = MRS_F0_FIXED;
        c->ident.f0 = res->f0;
    }
}

/* A fit under way: the context, the start-point run r0, the local runs and
 * their start points, the result being filled. Freed once (fit_job_free). */
typedef struct fit_job {
    fit_ctx *c;
    fit_run r0;
    fit_run *runs;
    double (*xs)[MRS_FIT_MAX_PARAMS];
    size_t nruns;
    size_t mn; /* paths x target bins */
    mrs_fit_result *R;
} fit_job;

static void fit_job_free(fit_job *f)
{
    for (size_t k = 0; k < f->nruns; k++) {
        eval_free(&f->runs[k].work);
        eval_free(&f->runs[k].best);
    }
    mrs_free(f->runs);
    mrs_free(f->xs);
    eval_free(&f->r0.work);
    eval_free(&f->r0.best);
    if (f->c)
        ctx_free(f->c);
    mrs_free(f->c);
    mrs_fit_result_free(f->R);
    memset(f, 0, sizeof *f);
}

/* The start point: its error, its curves, the bands, and (for a frf.csv
 * target) the automatic pipeline choices pinned on its simulation. */
static mrs_status start_point(fit_job *f, int pin, mrs_error *err)
{
    fit_ctx *c = f->c;
    f->mn = c->target->m * c->target->nf;
    mrs_fit_result *R = f->R = mrs_calloc(1, sizeof *R);
    if (!R || result_alloc(R, c->target) || eval_alloc(&f->r0.work, f->mn) ||
        eval_alloc(&f->r0.best, f->mn))
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    f->r0.c = c;
    f->r0.stage = 0;
    c->stage = 0;
    double x0[MRS_FIT_MAX_PARAMS] = {0};
    mrs_ident_result *res0 = NULL;
    mrs_status st = simulate_identify(c, x0, &res0, err);
    if (st) {
        if (st != MRS_EINTERRUPTED)
            mrs_error_prefix(err, "at the start point: ");
        return st;
    }
    if (pin)
        pin_automatic(c, res0);
    st = error_of(c, res0, &f->r0.work, err);
    if (st)
        mrs_error_prefix(err, "at the start point: ");
    if (!st) {
        R->window_start = res0->window_start;
        R->window_length = res0->window_length;
        R->f0 = res0->f0;
        R->n_bands = res0->n_bands;
        R->bands = mrs_malloc((res0->n_bands ? res0->n_bands : 1) * sizeof *R->bands);
        if (!R->bands)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        else
            memcpy(R->bands, res0->bands, res0->n_bands * sizeof *R->bands);
    }
    mrs_ident_result_free(res0);
    if (st)
        return st;
    record(&f->r0, x0, &f->r0.work, MRS_OK, NULL);
    c->start_E = f->r0.work.E;
    c->start_known = 1;
    c->penalty = 10.0 * (1.0 + c->start_E);
    c->prog.reference = c->start_E;
    R->error_before = f->r0.work.E;
    memcpy(R->error_before_path, f->r0.work.Ep, sizeof R->error_before_path);
    memcpy(R->absH_start, f->r0.work.curve, f->mn * sizeof *R->absH_start);
    return MRS_OK;
}

/* The global stage (sequential, seeded); *xg gets its best point (the
 * start point when there is none). */
static mrs_status global_stage(fit_job *f, double *xg, mrs_error *err)
{
    fit_ctx *c = f->c;
    const mrs_fit_settings *s = c->s;
    memset(xg, 0, MRS_FIT_MAX_PARAMS * sizeof *xg);
    if (s->global == MRS_FIT_GLOBAL_NONE || get_stop(c))
        return MRS_OK;
    f->r0.stage = 1;
    nlopt_srand(s->seed);
    memcpy(xg, f->r0.x_best, c->n * sizeof *xg);
    run_opt(&f->r0, global_algorithm(s->global), xg, s->global_maxeval);
    memcpy(xg, f->r0.x_best, c->n * sizeof *xg); /* the best point seen */
    return f->r0.fatal ? mrs_error_set(err, MRS_ENOMEM, "out of memory in the global stage")
                       : MRS_OK;
}

/* The local runs: from @p xg, then from points drawn uniformly in the
 * log-bounds from the seed; in parallel over the starts. */
static mrs_status local_stage(fit_job *f, const double *xg, mrs_error *err)
{
    fit_ctx *c = f->c;
    const mrs_fit_settings *s = c->s;
    f->runs = mrs_calloc(s->starts, sizeof *f->runs);
    if (!f->runs)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    f->nruns = s->starts;
    f->xs = mrs_calloc(s->starts, sizeof *f->xs);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    mrs_status st = MRS_OK;
    if (!f->xs || !rng) {
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    } else {
        gsl_rng_set(rng, s->seed);
        memcpy(f->xs[0], xg, c->n * sizeof xg[0]);
        for (size_t k = 1; k < s->starts; k++)
            for (size_t i = 0; i < c->n; i++)
                f->xs[k][i] =
                    c->vars[i].lb + gsl_rng_uniform(rng) * (c->vars[i].ub - c->vars[i].lb);
    }
    gsl_rng_free(rng);
    for (size_t k = 0; !st && k < s->starts; k++) {
        f->runs[k].c = c;
        f->runs[k].stage = 2;
        if (eval_alloc(&f->runs[k].work, f->mn) || eval_alloc(&f->runs[k].best, f->mn))
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    if (st || get_stop(c))
        return st;
    long ns = (long)s->starts;
    int nt = s->threads;
    (void)nt;
    if (ns == 1) {
        /* not inside a parallel region, so that the finite-difference
         * evaluations of LBFGS/MMA can run in parallel */
        run_opt(&f->runs[0], local_algorithm(s->method), f->xs[0], s->maxeval);
    } else {
        MRS_OMP(omp parallel for schedule(dynamic) num_threads(nt > 0 ? nt : omp_get_max_threads()))
        for (long k = 0; k < ns; k++)
            run_opt(&f->runs[k], local_algorithm(s->method), f->xs[k], s->maxeval);
    }
    for (size_t k = 0; k < s->starts; k++)
        if (f->runs[k].fatal)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory in local run %zu", k + 1);
    return st;
}

/* The best point: start, global stage or a local run (lowest index on a
 * tie), into the result. */
static void collect_best(fit_job *f)
{
    fit_ctx *c = f->c;
    mrs_fit_result *R = f->R;
    fit_run *best = &f->r0;
    size_t bi = 0;
    for (size_t k = 0; k < f->nruns; k++) {
        if (f->runs[k].have_best && f->runs[k].f_best < best->f_best) {
            best = &f->runs[k];
            bi = k;
        }
    }
    R->best_start = bi;
    const char *reason = f->runs[bi].result ? nlopt_result_to_string(f->runs[bi].result) : NULL;
    R->stop_reason = reason ? reason : "NOT_RUN";
    R->start = c->start;
    params_at(c, best->x_best, &R->fitted);
    fill_vars(c, best->x_best, R);
    R->error_after = best->f_best;
    memcpy(R->error_after_path, best->best.Ep, sizeof R->error_after_path);
    R->n_bins = best->best.nused;
    memcpy(R->absH_fitted, best->best.curve, f->mn * sizeof *R->absH_fitted);
    memcpy(R->used, best->best.used, f->mn);
    R->evaluations = c->evals;
    R->failed_evaluations = c->failed;
    snprintf(R->failure_msg, sizeof R->failure_msg, "%s", c->failure_msg);
    R->time_s = mrs_clock_seconds() - c->t0;
    R->interrupted = get_stop(c) == 1;
    if (get_stop(c) == 2)
        R->stop_reason = "MAXTIME_REACHED";
    R->drive = c->drive.source;
    snprintf(R->drive_note, sizeof R->drive_note, "%s", c->drive.note);
    for (int b = 0; b < 2; b++) {
        R->drive_amplitude_m[b] = c->drive.amplitude_m[b];
        R->drive_phase_rad[b] = c->drive.phase_rad[b];
    }
    R->lead_in = c->sim.lead_in;
    R->phase_offset = c->drive.phase_offset;
    R->phase_source = c->drive.phase_source;
    R->sim_fs = c->sim.fs;
}

mrs_status mrs_fit_run(const mrs_recording *rec, const mrs_params *start,
                       const mrs_fit_target *target, const mrs_fit_settings *s,
                       mrs_fit_result **out, mrs_error *err)
{
    mrs_error err_local; /* prefixed callee errors return the code read from err */
    err = mrs_error_or(err, &err_local);
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "NULL result");
    *out = NULL;
    mrs_library_init();
    fit_job f;
    memset(&f, 0, sizeof f);
    fit_ctx *c = f.c = mrs_calloc(1, sizeof *c);
    if (!c)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = prepare(c, rec, start, target, s, err);
    c->t0 = mrs_clock_seconds();
    c->prog.value = NAN;
    c->prog.reference = NAN;
    if (!st) /* s may be NULL when prepare() refused it */
        c->prog.total = 1 + s->starts * s->maxeval +
                        (s->global != MRS_FIT_GLOBAL_NONE ? s->global_maxeval : 0);
    if (!st && !target)
        st = own_target(c, err);
    if (!st)
        st = start_point(&f, target != NULL, err);
    double xg[MRS_FIT_MAX_PARAMS];
    if (!st)
        st = global_stage(&f, xg, err);
    if (!st)
        st = local_stage(&f, xg, err);
    if (!st)
        collect_best(&f);
    if (!st && f.R->interrupted)
        st = mrs_error_set(err, MRS_EINTERRUPTED,
                           "fit interrupted after %zu evaluations (best error %.6g, start %.6g)",
                           f.R->evaluations, f.R->error_after, f.R->error_before);
    else if (st == MRS_EINTERRUPTED)
        st = mrs_error_set(err, MRS_EINTERRUPTED,
                           "fit interrupted before the start point was evaluated");
    /* A result goes out on success and when interrupted with a best point. */
    if (!st || (st == MRS_EINTERRUPTED && f.R && f.R->interrupted)) {
        *out = f.R;
        f.R = NULL;
    }
    fit_job_free(&f);
    return st;
}
