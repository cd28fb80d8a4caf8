/* Fitting the MR damper model (eqs. 7–9) to force test data, the paper's
 * sec. 2.3 procedure (per-level fits, then cubic polynomials in the current)
 * and a direct fit of the polynomial coefficients; viscous + Coulomb
 * reference model. */
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <nlopt.h>
#include <stdlib.h>
#include <string.h>

#include "damper_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"

#define MAXLIN 9 /* linear parameters: γ0..3, c0..3, f0 */

void mrs_damper_fit_options_default(mrs_damper_fit_options *o)
{
    if (!o)
        return;
    memset(o, 0, sizeof *o);
    o->method = MRS_DAMPER_FIT_LEVELS;
    o->maxeval = 1000;
    o->xtol_rel = 1e-6;
    o->ftol_rel = 1e-8;
    o->level_tol = 1e-6;
}

double mrs_damper_nrms(size_t n, const double *model, const double *meas)
{
    if (n == 0)
        return NAN;
    double mean = 0.0;
    for (size_t k = 0; k < n; k++)
        mean += meas[k];
    mean /= (double)n;
    double se = 0.0, st = 0.0;
    for (size_t k = 0; k < n; k++) {
        const double e = model[k] - meas[k], d = meas[k] - mean;
        se += e * e;
        st += d * d;
    }
    return st > 0.0 ? sqrt(se / st) : NAN;
}

mrs_status mrs_damper_check_control(const double *u, size_t n, double fs, double lo, double hi,
                                    const char *what, mrs_error *err)
{
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(u[k]))
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: control signal not finite (%g) at sample %zu (t = %.6g s)",
                                 what, u[k], k, fs > 0.0 ? (double)k / fs : 0.0);
        if (u[k] < lo || u[k] > hi)
            return mrs_error_set(err, MRS_ERANGE,
                                 "%s: control signal %g at sample %zu (t = %.6g s) outside the "
                                 "model's range [%g, %g]",
                                 what, u[k], k, fs > 0.0 ? (double)k / fs : 0.0, lo, hi);
    }
    return MRS_OK;
}

/* Solve the m×m normal equations (ATA x = ATb) by SVD with truncation of
 * singular values below 1e-12 of the largest, after column scaling. */
static int lsq_solve(size_t m, const double *ATA, const double *ATb, double *x)
{
    double sc[MAXLIN];
    for (size_t i = 0; i < m; i++)
        sc[i] = ATA[i * m + i] > 0.0 ? 1.0 / sqrt(ATA[i * m + i]) : 1.0;
    gsl_matrix *A = gsl_matrix_alloc(m, m), *V = gsl_matrix_alloc(m, m);
    gsl_vector *S = gsl_vector_alloc(m), *w = gsl_vector_alloc(m);
    gsl_vector *b = gsl_vector_alloc(m), *xs = gsl_vector_alloc(m);
    int rc = -1;
    if (A && V && S && w && b && xs) {
        for (size_t i = 0; i < m; i++) {
            gsl_vector_set(b, i, ATb[i] * sc[i]);
            for (size_t j = 0; j < m; j++)
                gsl_matrix_set(A, i, j, ATA[i * m + j] * sc[i] * sc[j]);
        }
        if (gsl_linalg_SV_decomp(A, V, S, w) == 0) {
            const double smax = gsl_vector_get(S, 0);
            for (size_t i = 0; i < m; i++)
                if (gsl_vector_get(S, i) < 1e-12 * smax)
                    gsl_vector_set(S, i, 0.0);
            if (gsl_linalg_SV_solve(A, V, S, b, xs) == 0) {
                for (size_t i = 0; i < m; i++)
                    x[i] = gsl_vector_get(xs, i) * sc[i];
                rc = 0;
            }
        }
    }
    gsl_matrix_free(A);
    gsl_matrix_free(V);
    gsl_vector_free(S);
    gsl_vector_free(w);
    gsl_vector_free(b);
    gsl_vector_free(xs);
    return rc;
}

/* First-order lag of the control (the driver and the field build-up):
 * uf_{k+1} = uf_k + a (u_{k+1} − uf_k), a = 1 − e^{−1/(fs τ)}; τ = 0: copy. */
static void control_lag(const double *u, size_t n, double fs, double tau, double *uf)
{
    if (n == 0)
        return;
    if (!(tau > 0.0)) {
        memcpy(uf, u, n * sizeof(double));
        return;
    }
    const double a = 1.0 - exp(-1.0 / (fs * tau));
    uf[0] = u[0];
    for (size_t k = 1; k < n; k++)
        uf[k] = uf[k - 1] + a * (u[k] - uf[k - 1]);
}

typedef struct fit_ctx {
    const mrs_damper_test *tests;
    const size_t *idx; /* tests in this search */
    size_t nidx;
    size_t *idx_buf;   /* storage for idx (ntests values) */
    const mrs_params *base;
    mrs_damper_fit_method method;
    int fit_eps, fit_offset, fit_lag;
    double eps_fixed;
    double umax;
    double **p, **lam, **uf; /* per test (indexed like tests) */
    unsigned **msub;         /* fixed substep schedules (damper_substeps) */
    double kcap;             /* stiffness cap λ(|ε|+|1−ε|) of the schedules */
    double sst;              /* Σ (F − mean)² over the evaluated samples */
    double lin[MAXLIN];      /* linear solution of the last evaluation */
    size_t nlin;
    int nevals;
    mrs_status st;
    mrs_error *err;
    const mrs_progress *progress;
    double progress_base, progress_span;
    int maxeval_total;
} fit_ctx;

static size_t eval_to(const mrs_damper_test *t)
{
    return t->eval_to ? t->eval_to : t->n;
}

/* Σ (F − mean)² over the evaluated samples of the tests idx[0..nidx) (all
 * ntests when idx is NULL): the loss's normalisation (NRMS², eq. in damper.h). */
static double force_sst(const mrs_damper_test *tests, const size_t *idx, size_t nidx)
{
    double mean = 0.0, sst = 0.0;
    size_t cnt = 0;
    for (size_t q = 0; q < nidx; q++) {
        const mrs_damper_test *t = &tests[idx ? idx[q] : q];
        for (size_t k = t->eval_from; k < eval_to(t); k++) {
            mean += t->F[k];
            cnt++;
        }
    }
    mean /= (double)(cnt ? cnt : 1);
    for (size_t q = 0; q < nidx; q++) {
        const mrs_damper_test *t = &tests[idx ? idx[q] : q];
        for (size_t k = t->eval_from; k < eval_to(t); k++)
            sst += (t->F[k] - mean) * (t->F[k] - mean);
    }
    return sst;
}

/* Basis functions of the linear part at sample k of test t (model force
 * F = Σ θ_j φ_j); returns their number. */
static size_t basis(const fit_ctx *c, size_t ti, size_t k, double *phi)
{
    const mrs_damper_test *t = &c->tests[ti];
    const double p = c->p[ti][k], v = t->v[k];
    size_t m = 0;
    if (c->method == MRS_DAMPER_FIT_LEVELS) {
        phi[m++] = -p;
        phi[m++] = -v;
    } else {
        const double u = c->uf[ti][k];
        double ul = 1.0;
        for (int l = 0; l < 4; l++, ul *= u) {
            phi[l] = -ul * p;
            phi[4 + l] = -ul * v;
        }
        m = 8;
    }
    if (c->fit_offset)
        phi[m++] = 1.0;
    return m;
}

/* The loss for outer parameters x: p(t) for every test, then the linear LS. */
static double objective(unsigned nx, const double *x, double *grad, void *data)
{
    fit_ctx *c = data;
    (void)grad;
    (void)nx;
    if (c->st != MRS_OK)
        return HUGE_VAL;
    c->nevals++;
    if (c->progress && c->progress->fn && c->nevals % 10 == 0 && c->maxeval_total > 0) {
        double fr = c->progress_base +
                    c->progress_span * fmin(1.0, (double)c->nevals / (double)c->maxeval_total);
        if (mrs_progress_report(c->progress, fr, "damper fit")) {
            c->st = mrs_error_set(c->err, MRS_EINTERRUPTED, "damper model fit interrupted");
            return HUGE_VAL;
        }
    }
    double lamc[4] = {0, 0, 0, 0}, eps, tau = 0.0;
    size_t j = 0;
    if (c->method == MRS_DAMPER_FIT_LEVELS) {
        lamc[0] = exp(x[j++]);
    } else {
        for (int l = 0; l < 4; l++)
            lamc[l] = x[j++];
        /* λ(u) must stay positive (and bounded) over the control range. */
        double viol = 0.0;
        for (int q = 0; q <= 64; q++) {
            const double lu = mrs_poly3(lamc, c->umax * q / 64.0);
            if (!(lu > 1e-6))
                viol += 1e-6 - lu;
            else if (lu > 5.0 * c->kcap)
                viol += lu - 5.0 * c->kcap;
        }
        if (viol > 0.0)
            return 10.0 + viol;
    }
    eps = c->fit_eps ? x[j++] : c->eps_fixed;
    if (c->fit_lag)
        tau = exp(x[j++]);
    {
        /* Keep the stiffness within the stable range of the fixed schedules. */
        double lmax = lamc[0];
        if (c->method != MRS_DAMPER_FIT_LEVELS)
            for (int q = 0; q <= 64; q++)
                lmax = fmax(lmax, mrs_poly3(lamc, c->umax * q / 64.0));
        const double K = lmax * (fabs(eps) + fabs(1.0 - eps));
        if (K > 5.0 * c->kcap)
            return 10.0 + (K - 5.0 * c->kcap) / c->kcap;
    }

    double ATA[MAXLIN * MAXLIN], ATb[MAXLIN], phi[MAXLIN];
    memset(ATA, 0, sizeof ATA);
    memset(ATb, 0, sizeof ATb);
    size_t m = 0;
    for (size_t q = 0; q < c->nidx; q++) {
        const size_t ti = c->idx[q];
        const mrs_damper_test *t = &c->tests[ti];
        if (c->method == MRS_DAMPER_FIT_LEVELS) {
            for (size_t k = 0; k < t->n; k++)
                c->lam[ti][k] = lamc[0];
        } else {
            control_lag(t->u, t->n, t->fs, tau, c->uf[ti]);
            for (size_t k = 0; k < t->n; k++)
                c->lam[ti][k] = mrs_poly3(lamc, c->uf[ti][k]);
        }
        if (damper_p_trajectory(t->n, t->fs, t->v, c->lam[ti], eps, c->base->bw_n,
                                c->base->bw_s, 0.0, c->p[ti], c->msub[ti], NULL,
                                NULL) != MRS_OK)
            return 10.0; /* diverging trial point: reject, do not fail */
        for (size_t k = t->eval_from; k < eval_to(t); k++) {
            m = basis(c, ti, k, phi);
            for (size_t a = 0; a < m; a++) {
                ATb[a] += phi[a] * t->F[k];
                for (size_t b = 0; b <= a; b++)
                    ATA[a * m + b] += phi[a] * phi[b];
            }
        }
    }
    for (size_t a = 0; a < m; a++)
        for (size_t b = a + 1; b < m; b++)
            ATA[a * m + b] = ATA[b * m + a];
    double th[MAXLIN];
    if (m == 0 || lsq_solve(m, ATA, ATb, th) != 0)
        return 10.0;
    double sse = 0.0;
    for (size_t q = 0; q < c->nidx; q++) {
        const size_t ti = c->idx[q];
        const mrs_damper_test *t = &c->tests[ti];
        for (size_t k = t->eval_from; k < eval_to(t); k++) {
            basis(c, ti, k, phi);
            double f = 0.0;
            for (size_t a = 0; a < m; a++)
                f += th[a] * phi[a];
            const double e = f - t->F[k];
            sse += e * e;
        }
    }
    memcpy(c->lin, th, m * sizeof(double));
    c->nlin = m;
    return sse / c->sst;
}

/* One bounded search (optional global stage, then BOBYQA / Nelder–Mead in 1-D). */
static mrs_status search(fit_ctx *c, unsigned dim, double *x, const double *lb, const double *ub,
                         const mrs_damper_fit_options *o, double *fbest, int *nlres)
{
    double f = HUGE_VAL;
    nlopt_result r = NLOPT_SUCCESS;
    if (o->global) {
        nlopt_opt g = nlopt_create(NLOPT_GN_CRS2_LM, dim);
        if (!g)
            return mrs_error_set(c->err, MRS_ENOMEM, "out of memory creating the NLopt optimiser");
        nlopt_set_lower_bounds(g, lb);
        nlopt_set_upper_bounds(g, ub);
        nlopt_set_min_objective(g, objective, c);
        nlopt_set_maxeval(g, 60 * (int)(dim + 1));
        nlopt_set_population(g, 10 * (dim + 1));
        nlopt_srand(1); /* determinism */
        r = nlopt_optimize(g, x, &f);
        nlopt_destroy(g);
        if (c->st != MRS_OK)
            return c->st;
    }
    nlopt_opt l = nlopt_create(dim >= 2 ? NLOPT_LN_BOBYQA : NLOPT_LN_NELDERMEAD, dim);
    if (!l)
        return mrs_error_set(c->err, MRS_ENOMEM, "out of memory creating the NLopt optimiser");
    nlopt_set_lower_bounds(l, lb);
    nlopt_set_upper_bounds(l, ub);
    nlopt_set_min_objective(l, objective, c);
    nlopt_set_maxeval(l, o->maxeval);
    nlopt_set_xtol_rel(l, o->xtol_rel);
    nlopt_set_ftol_rel(l, o->ftol_rel);
    /* Initial steps of a fifth of each parameter's magnitude (at least 0.05
     * of a unit), kept inside the box: the boxes are wide on purpose. */
    double step[8];
    for (unsigned i = 0; i < dim; i++) {
        step[i] = fmax(0.2 * fabs(x[i]), 0.05);
        step[i] = fmin(step[i], 0.25 * (ub[i] - lb[i]));
    }
    nlopt_set_initial_step(l, step);
    r = nlopt_optimize(l, x, &f);
    nlopt_destroy(l);
    *nlres = (int)r;
    if (c->st != MRS_OK)
        return c->st;
    if (r < 0)
        return mrs_error_set(c->err, MRS_ENOCONV, "the NLopt search failed (code %d)", (int)r);
    if (r == NLOPT_MAXEVAL_REACHED)
        return mrs_error_set(c->err, MRS_ENOCONV,
                             "the damper model fit did not converge within %d evaluations "
                             "(loss %.4g); raise the evaluation limit",
                             o->maxeval, f);
    /* Re-evaluate at the optimum so lin[] matches x. */
    f = objective(dim, x, NULL, c);
    if (c->st != MRS_OK)
        return c->st;
    if (!(f < 1.0))
        return mrs_error_set(c->err, MRS_ENOCONV,
                             "the damper model fit did not converge: NRMS %.3g is no better "
                             "than the force's mean",
                             sqrt(f));
    *fbest = f;
    return MRS_OK;
}

void mrs_damper_fit_result_free(mrs_damper_fit_result *r)
{
    if (!r)
        return;
    mrs_free(r->levels);
    mrs_free(r->nrms);
    memset(r, 0, sizeof *r);
}

mrs_status mrs_damper_fit_predict(const mrs_damper_fit_result *r, const mrs_damper_test *t,
                                  double *F, mrs_error *err)
{
    if (!r || !t || !F)
        return mrs_error_set(err, MRS_EINVAL,
                             "fit prediction: NULL fit result, test or force output");
    double *uf = mrs_malloc((t->n ? t->n : 1) * sizeof(double));
    if (!uf)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu samples of the lagged control)",
                             t->n);
    control_lag(t->u, t->n, t->fs, r->lag_s, uf);
    mrs_status st = mrs_damper_simulate(&r->params, t->n, t->fs, t->v, uf, 0.0, F, NULL, NULL, err);
    if (st == MRS_OK)
        for (size_t k = 0; k < t->n; k++)
            F[k] += r->offset_n;
    mrs_free(uf);
    return st;
}

/* Cubic least squares y ≈ Σ a_l u^l over the levels (GSL). */
static mrs_status cubic_fit(const double *u, const double *y, size_t n, double a[4],
                            mrs_error *err)
{
    gsl_matrix *X = gsl_matrix_alloc(n, 4), *cov = gsl_matrix_alloc(4, 4);
    gsl_vector *Y = gsl_vector_alloc(n), *c = gsl_vector_alloc(4);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(n, 4);
    mrs_status st = MRS_OK;
    if (!X || !cov || !Y || !c || !w) {
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    } else {
        for (size_t k = 0; k < n; k++) {
            double ul = 1.0;
            for (size_t l = 0; l < 4; l++, ul *= u[k])
                gsl_matrix_set(X, k, l, ul);
            gsl_vector_set(Y, k, y[k]);
        }
        double chisq;
        if (gsl_multifit_linear(X, Y, c, cov, &chisq, w) != 0)
            st = mrs_error_set(err, MRS_ESINGULAR,
                               "the cubic polynomial in the control over the levels is singular");
        else
            for (size_t l = 0; l < 4; l++)
                a[l] = gsl_vector_get(c, l);
    }
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(Y);
    gsl_vector_free(c);
    gsl_multifit_linear_free(w);
    return st;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static mrs_status check_tests(const mrs_damper_test *tests, size_t ntests, double umax,
                              mrs_error *err)
{
    if (!tests || ntests == 0)
        return mrs_error_set(err, MRS_EINVAL, "no test data (NULL or zero tests)");
    for (size_t i = 0; i < ntests; i++) {
        const mrs_damper_test *t = &tests[i];
        const char *nm = t->name ? t->name : "test";
        if (!t->v || !t->u || !t->F)
            return mrs_error_set(err, MRS_EINVAL, "%s: missing velocity, control or "
                                 "force", nm);
        if (!(t->fs > 0.0) || !isfinite(t->fs))
            return mrs_error_set(err, MRS_EINVAL, "%s: sample rate %g Hz not > 0",
                                 nm, t->fs);
        if (eval_to(t) > t->n || t->eval_from + 10 > eval_to(t))
            return mrs_error_set(err, MRS_ESHORT,
                                 "%s: evaluated range [%zu, %zu) of %zu samples "
                                 "is too short (need >= 10)",
                                 nm, t->eval_from, eval_to(t), t->n);
        for (size_t k = 0; k < t->n; k++)
            if (!isfinite(t->v[k]) || !isfinite(t->F[k]))
                return mrs_error_set(err, MRS_EFORMAT,
                                     "%s: %s not finite at sample %zu (t = %.6g s)",
                                     nm, !isfinite(t->v[k]) ? "velocity" : "force", k,
                                     (double)k / t->fs);
        mrs_status st = mrs_damper_check_control(t->u, t->n, t->fs, 0.0, umax, nm, err);
        if (st != MRS_OK)
            return st;
    }
    return MRS_OK;
}

static void fit_ctx_free(fit_ctx *c, size_t ntests)
{
    for (size_t i = 0; i < ntests; i++) {
        if (c->p)
            mrs_free(c->p[i]);
        if (c->lam)
            mrs_free(c->lam[i]);
        if (c->uf)
            mrs_free(c->uf[i]);
        if (c->msub)
            mrs_free(c->msub[i]);
    }
    mrs_free(c->msub);
    mrs_free(c->p);
    mrs_free(c->lam);
    mrs_free(c->uf);
    mrs_free(c->idx_buf);
    memset(c, 0, sizeof *c);
}

/* The work space of a fit: p, λ and the lagged control per test, and the
 * fixed substep schedules for a stiffness cap of twice @p init's. */
static mrs_status fit_ctx_init(fit_ctx *c, const mrs_damper_test *tests, size_t ntests,
                               const mrs_params *init, const mrs_damper_fit_options *o,
                               mrs_error *err)
{
    memset(c, 0, sizeof *c);
    c->tests = tests;
    c->base = init;
    c->method = o->method;
    c->fit_eps = o->fit_eps;
    c->fit_offset = o->fit_offset;
    c->fit_lag = o->fit_lag;
    c->eps_fixed = init->bw_eps;
    c->umax = init->i_max;
    c->err = err;
    c->progress = &o->progress; /* o outlives the fit */
    c->p = mrs_calloc(ntests, sizeof(double *));
    c->lam = mrs_calloc(ntests, sizeof(double *));
    c->uf = mrs_calloc(ntests, sizeof(double *));
    c->msub = mrs_calloc(ntests, sizeof(unsigned *));
    c->idx_buf = mrs_calloc(ntests, sizeof(size_t));
    if (!c->p || !c->lam || !c->uf || !c->msub || !c->idx_buf)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    for (size_t i = 0; i < ntests; i++) {
        const size_t n = tests[i].n ? tests[i].n : 1;
        c->p[i] = mrs_malloc(n * sizeof(double));
        c->lam[i] = mrs_malloc(n * sizeof(double));
        c->uf[i] = mrs_malloc(n * sizeof(double));
        c->msub[i] = mrs_malloc(n * sizeof(unsigned));
        if (!c->p[i] || !c->lam[i] || !c->uf[i] || !c->msub[i])
            return mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space of %zu samples)",
                                 n);
    }
    double lmax = 5.0;
    for (int q = 0; q <= 64; q++)
        lmax = fmax(lmax, mrs_poly3(init->bw_lambda, init->i_max * q / 64.0));
    c->kcap = 2.0 * lmax * (fabs(init->bw_eps) + fabs(1.0 - init->bw_eps));
    for (size_t i = 0; i < ntests; i++)
        damper_substeps(tests[i].n, tests[i].fs, tests[i].v, c->kcap, init->bw_n, init->bw_s,
                        c->msub[i]);
    return MRS_OK;
}

/* The distinct control levels of the tests (each test's control constant
 * within @p tol), ascending, into @p levels (ntests values); @p lu gets each
 * test's level. Errors name the test whose control varies, or say that
 * there are fewer than the 4 levels the cubics need. */
static mrs_status group_levels(const mrs_damper_test *tests, size_t ntests, double tol,
                               double *lu, double *levels, size_t *nl, mrs_error *err)
{
    for (size_t i = 0; i < ntests; i++) {
        const mrs_damper_test *t = &tests[i];
        for (size_t k = 1; k < t->n; k++)
            if (fabs(t->u[k] - t->u[0]) > tol)
                return mrs_error_set(err, MRS_ERANGE,
                                     "%s: control not constant (model input %g at sample 0, %g "
                                     "at sample %zu, t = %.6g s: beyond the level tolerance "
                                     "%g); use the direct fit for random control",
                                     t->name ? t->name : "test", t->u[0], t->u[k], k,
                                     (double)k / t->fs, tol);
        lu[i] = t->u[0];
    }
    memcpy(levels, lu, ntests * sizeof(double));
    qsort(levels, ntests, sizeof(double), cmp_double);
    size_t n = 0;
    for (size_t i = 0; i < ntests; i++)
        if (n == 0 || levels[i] - levels[n - 1] > tol)
            levels[n++] = levels[i];
    *nl = n;
    if (n < 4)
        return mrs_error_set(err, MRS_EFORMAT,
                             "%zu control level(s) in the tests; the cubic polynomials in the "
                             "current need at least 4",
                             n);
    return MRS_OK;
}

/* The cubics in the control through the levels' γ, λ, c (paper sec. 2.3),
 * one ε (their mean) and the mean offset, into out->params. */
static mrs_status levels_to_cubics(mrs_damper_fit_result *out, double *scratch, mrs_error *err)
{
    const size_t nl = out->nlevels;
    double uu[64], *ul = nl <= 64 ? uu : mrs_malloc(nl * sizeof(double));
    if (!ul)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    double epsm = 0.0;
    for (size_t L = 0; L < nl; L++) {
        ul[L] = out->levels[L].u;
        epsm += out->levels[L].eps;
    }
    double *const coef[3] = {out->params.bw_gamma, out->params.bw_lambda, out->params.bw_c};
    mrs_status st = MRS_OK;
    for (int q = 0; q < 3 && st == MRS_OK; q++) {
        for (size_t L = 0; L < nl; L++)
            scratch[L] = q == 0 ? out->levels[L].gamma
                         : q == 1 ? out->levels[L].lambda
                                  : out->levels[L].c;
        st = cubic_fit(ul, scratch, nl, coef[q], err);
    }
    /* One ε for the model (eq. 8): the mean of the levels' values. */
    out->params.bw_eps = epsm / (double)nl;
    if (ul != uu)
        mrs_free(ul);
    return st;
}

/* The paper's procedure: one search per control level over its tests (log λ,
 * and ε), then the cubics. */
static mrs_status fit_levels(fit_ctx *c, size_t ntests, const mrs_params *init,
                             const mrs_damper_fit_options *o, mrs_damper_fit_result *out,
                             mrs_error *err)
{
    double *lu = mrs_calloc(ntests, sizeof(double));
    double *level = mrs_malloc(ntests * sizeof(double));
    size_t nl = 0;
    mrs_status st = MRS_OK;
    if (!lu || !level)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    if (st == MRS_OK)
        st = group_levels(c->tests, ntests, o->level_tol, lu, level, &nl, err);
    if (st == MRS_OK) {
        out->levels = mrs_calloc(nl, sizeof(mrs_damper_level));
        if (!out->levels)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    }
    if (st == MRS_OK)
        out->nlevels = nl;
    const double kmul = fabs(init->bw_eps) + fabs(1.0 - init->bw_eps);
    double lam_prev = st == MRS_OK ? log(fmax(mrs_poly3(init->bw_lambda, level[0]), 0.05)) : 0.0;
    double eps_prev = init->bw_eps, off_sum = 0.0;
    for (size_t L = 0; L < nl && st == MRS_OK; L++) {
        c->nidx = 0;
        for (size_t i = 0; i < ntests; i++)
            if (fabs(lu[i] - level[L]) <= o->level_tol)
                c->idx_buf[c->nidx++] = i;
        c->idx = c->idx_buf;
        c->sst = force_sst(c->tests, c->idx, c->nidx);
        if (!(c->sst > 0.0)) {
            st = mrs_error_set(err, MRS_ESINGULAR, "control level %g: the force is constant",
                               level[L]);
            break;
        }
        c->nevals = 0;
        c->maxeval_total = o->maxeval;
        c->progress_base = (double)L / (double)nl;
        c->progress_span = 1.0 / (double)nl;
        double x[2] = {lam_prev, eps_prev}, lb[2] = {log(0.01), 0.05},
               ub[2] = {log(5.0 * c->kcap / kmul), 50.0};
        double f;
        st = search(c, o->fit_eps ? 2u : 1u, x, lb, ub, o, &f, &out->nlopt_result);
        out->evaluations += c->nevals;
        if (st != MRS_OK) {
            mrs_error_prefix(err, "control level %g: ", level[L]);
            break;
        }
        mrs_damper_level *lv = &out->levels[L];
        lv->u = level[L];
        lv->lambda = exp(x[0]);
        lv->eps = o->fit_eps ? x[1] : init->bw_eps;
        lv->gamma = c->lin[0];
        lv->c = c->lin[1];
        lv->nrms = sqrt(f);
        off_sum += o->fit_offset ? c->lin[2] : 0.0;
        lam_prev = x[0];
        eps_prev = lv->eps;
    }
    if (st == MRS_OK) {
        st = levels_to_cubics(out, level, err); /* level[] is scratch now */
        out->offset_n = off_sum / (double)nl;
    }
    mrs_free(lu);
    mrs_free(level);
    return st;
}

/* Direct fit over all tests: λ0..λ3 (, ε, log τ) searched, γ, c (, f0) linear. */
static mrs_status fit_direct(fit_ctx *c, size_t ntests, const mrs_params *init,
                             const mrs_damper_fit_options *o, mrs_damper_fit_result *out,
                             mrs_error *err)
{
    c->nidx = ntests;
    for (size_t i = 0; i < ntests; i++)
        c->idx_buf[i] = i;
    c->idx = c->idx_buf;
    c->sst = force_sst(c->tests, NULL, ntests);
    if (!(c->sst > 0.0))
        return mrs_error_set(err, MRS_ESINGULAR,
                             "the force is constant over the evaluated samples");
    double x[6], lb[6], ub[6];
    unsigned dim = 0;
    const double um = fmax(init->i_max, 1e-3);
    for (int l = 0; l < 4; l++) {
        const double B = 1000.0 / pow(um, (double)l);
        x[dim] = init->bw_lambda[l];
        lb[dim] = l == 0 ? 1e-3 : -B;
        ub[dim] = B;
        if (x[dim] < lb[dim] || x[dim] > ub[dim])
            x[dim] = l == 0 ? 10.0 : 0.0;
        dim++;
    }
    if (o->fit_eps) {
        x[dim] = init->bw_eps;
        lb[dim] = 0.05;
        ub[dim] = 50.0;
        dim++;
    }
    if (o->fit_lag) {
        x[dim] = log(0.01);
        lb[dim] = log(1e-4);
        ub[dim] = log(0.5);
        dim++;
    }
    c->maxeval_total = o->maxeval + (o->global ? 60 * (int)(dim + 1) : 0);
    c->progress_base = 0.0;
    c->progress_span = 1.0;
    double f;
    mrs_status st = search(c, dim, x, lb, ub, o, &f, &out->nlopt_result);
    out->evaluations = c->nevals;
    if (st != MRS_OK)
        return st;
    for (int l = 0; l < 4; l++) {
        out->params.bw_lambda[l] = x[l];
        out->params.bw_gamma[l] = c->lin[l];
        out->params.bw_c[l] = c->lin[4 + l];
    }
    size_t j = 4;
    if (o->fit_eps)
        out->params.bw_eps = x[j++];
    if (o->fit_lag)
        out->lag_s = exp(x[j++]);
    out->offset_n = o->fit_offset ? c->lin[8] : 0.0;
    return MRS_OK;
}

/* NRMS of the final model per test and over all tests (c->p as scratch). */
static mrs_status final_nrms(fit_ctx *c, size_t ntests, mrs_damper_fit_result *out,
                             mrs_error *err)
{
    double se = 0.0;
    for (size_t i = 0; i < ntests; i++) {
        const mrs_damper_test *t = &c->tests[i];
        mrs_status st = mrs_damper_fit_predict(out, t, c->p[i], err);
        if (st != MRS_OK)
            return st;
        const size_t a = t->eval_from, b = eval_to(t);
        out->nrms[i] = mrs_damper_nrms(b - a, c->p[i] + a, t->F + a);
        for (size_t k = a; k < b; k++)
            se += (c->p[i][k] - t->F[k]) * (c->p[i][k] - t->F[k]);
    }
    out->nrms_all = sqrt(se / force_sst(c->tests, NULL, ntests));
    return MRS_OK;
}

mrs_status mrs_damper_fit_validate(const mrs_damper_test *tests, size_t ntests,
                                   const mrs_params *init, const mrs_damper_fit_options *opt,
                                   mrs_error *err)
{
    if (!init)
        return mrs_error_set(err, MRS_EINVAL, "NULL initial parameters");
    mrs_damper_fit_options o;
    if (opt)
        o = *opt;
    else
        mrs_damper_fit_options_default(&o);
    if (o.maxeval < 1)
        return mrs_error_set(err, MRS_EINVAL, "fit options: maxeval %d < 1", o.maxeval);
    mrs_status st = check_tests(tests, ntests, init->i_max, err);
    if (st != MRS_OK)
        return st;
    if (o.fit_lag && o.method != MRS_DAMPER_FIT_DIRECT)
        return mrs_error_set(err, MRS_EINVAL,
                             "fit options: the control lag (fit_lag) needs the direct method");
    if (o.method != MRS_DAMPER_FIT_LEVELS)
        return MRS_OK;
    double *lu = mrs_malloc(ntests * sizeof(double)), *level = mrs_malloc(ntests * sizeof(double));
    size_t nl;
    st = (lu && level) ? group_levels(tests, ntests, o.level_tol, lu, level, &nl, err)
                       : mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    mrs_free(lu);
    mrs_free(level);
    return st;
}

mrs_status mrs_damper_fit(const mrs_damper_test *tests, size_t ntests, const mrs_params *init,
                          const mrs_damper_fit_options *opt, mrs_damper_fit_result *out,
                          mrs_error *err)
{
    if (!init || !out)
        return mrs_error_set(err, MRS_EINVAL, "NULL initial parameters or result");
    memset(out, 0, sizeof *out);
    mrs_damper_fit_options o;
    if (opt)
        o = *opt;
    else
        mrs_damper_fit_options_default(&o);
    mrs_status st = mrs_damper_fit_validate(tests, ntests, init, &o, err);
    if (st != MRS_OK)
        return st;
    mrs_library_init();
    out->method = o.method;
    out->ntests = ntests;
    out->params = *init;
    out->nrms = mrs_calloc(ntests, sizeof(double));
    fit_ctx c;
    st = fit_ctx_init(&c, tests, ntests, init, &o, err);
    if (st == MRS_OK && !out->nrms)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (fit work space)");
    if (st == MRS_OK)
        st = o.method == MRS_DAMPER_FIT_LEVELS ? fit_levels(&c, ntests, init, &o, out, err)
                                               : fit_direct(&c, ntests, init, &o, out, err);
    if (st == MRS_OK)
        st = final_nrms(&c, ntests, out, err);
    fit_ctx_free(&c, ntests);
    if (st != MRS_OK)
        mrs_damper_fit_result_free(out);
    return st;
}

/* ---------------------------------------------------------------------- */

static void vc_basis(double v, double u, double *phi)
{
    const double sg = v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
    double ul = 1.0;
    for (int l = 0; l < 4; l++, ul *= u) {
        phi[l] = -ul * v;
        phi[4 + l] = -ul * sg;
    }
    phi[8] = 1.0;
}

typedef struct vc_ctx {
    const mrs_damper_test *tests;
    size_t ntests;
    int fit_offset;
    double **uf;
    double sst;
    double coef[9];
    int ok;
} vc_ctx;

/* Linear LS of the viscous + Coulomb coefficients for lag τ; returns SSE/SST. */
static double vc_objective(unsigned nx, const double *x, double *grad, void *data)
{
    vc_ctx *c = data;
    (void)nx;
    (void)grad;
    const double tau = x ? exp(x[0]) : 0.0;
    const size_t m = c->fit_offset ? 9u : 8u;
    double ATA[81], ATb[9], phi[9];
    memset(ATA, 0, sizeof ATA);
    memset(ATb, 0, sizeof ATb);
    for (size_t i = 0; i < c->ntests; i++) {
        const mrs_damper_test *t = &c->tests[i];
        control_lag(t->u, t->n, t->fs, tau, c->uf[i]);
        for (size_t k = t->eval_from; k < eval_to(t); k++) {
            vc_basis(t->v[k], c->uf[i][k], phi);
            for (size_t a = 0; a < m; a++) {
                ATb[a] += phi[a] * t->F[k];
                for (size_t b = 0; b < m; b++)
                    ATA[a * m + b] += phi[a] * phi[b];
            }
        }
    }
    double th[9] = {0};
    if (lsq_solve(m, ATA, ATb, th) != 0) {
        c->ok = 0;
        return 10.0;
    }
    double sse = 0.0;
    for (size_t i = 0; i < c->ntests; i++) {
        const mrs_damper_test *t = &c->tests[i];
        for (size_t k = t->eval_from; k < eval_to(t); k++) {
            vc_basis(t->v[k], c->uf[i][k], phi);
            double f = 0.0;
            for (size_t a = 0; a < m; a++)
                f += th[a] * phi[a];
            sse += (f - t->F[k]) * (f - t->F[k]);
        }
    }
    for (size_t j = 0; j < 9; j++)
        c->coef[j] = j < m ? th[j] : 0.0;
    c->ok = 1;
    return sse / c->sst;
}

mrs_status mrs_damper_fit_viscous_coulomb(const mrs_damper_test *tests, size_t ntests,
                                          const mrs_damper_fit_options *opt,
                                          double coef[MRS_DAMPER_VC_NCOEF], mrs_error *err)
{
    if (!tests || ntests == 0 || !coef)
        return mrs_error_set(err, MRS_EINVAL, "viscous+Coulomb fit: no test data");
    mrs_damper_fit_options o;
    if (opt)
        o = *opt;
    else
        mrs_damper_fit_options_default(&o);
    mrs_status st = check_tests(tests, ntests, HUGE_VAL, err);
    if (st != MRS_OK)
        return st;
    mrs_library_init();
    vc_ctx c;
    memset(&c, 0, sizeof c);
    c.tests = tests;
    c.ntests = ntests;
    c.fit_offset = o.fit_offset;
    c.uf = mrs_calloc(ntests, sizeof(double *));
    if (!c.uf)
        return mrs_error_set(err, MRS_ENOMEM, "viscous+Coulomb fit: out of memory");
    for (size_t i = 0; i < ntests; i++) {
        c.uf[i] = mrs_malloc((tests[i].n ? tests[i].n : 1) * sizeof(double));
        if (!c.uf[i]) {
            st = mrs_error_set(err, MRS_ENOMEM, "viscous+Coulomb fit: out of memory");
            goto done;
        }
    }
    c.sst = force_sst(tests, NULL, ntests);
    if (!(c.sst > 0.0)) {
        st = mrs_error_set(err, MRS_ESINGULAR, "viscous+Coulomb fit: the force is constant");
        goto done;
    }
    double tau = 0.0;
    if (o.fit_lag) {
        double x = log(0.01), lb = log(1e-4), ub = log(0.5), f;
        nlopt_opt l = nlopt_create(NLOPT_LN_NELDERMEAD, 1);
        if (!l) {
            st = mrs_error_set(err, MRS_ENOMEM, "viscous+Coulomb fit: NLopt create failed");
            goto done;
        }
        nlopt_set_lower_bounds(l, &lb);
        nlopt_set_upper_bounds(l, &ub);
        nlopt_set_min_objective(l, vc_objective, &c);
        nlopt_set_maxeval(l, o.maxeval);
        nlopt_set_xtol_rel(l, o.xtol_rel);
        nlopt_set_ftol_rel(l, o.ftol_rel);
        nlopt_result r = nlopt_optimize(l, &x, &f);
        nlopt_destroy(l);
        if (r < 0 || r == NLOPT_MAXEVAL_REACHED) {
            st = mrs_error_set(err, MRS_ENOCONV, "viscous+Coulomb fit did not converge (NLopt %d)",
                               (int)r);
            goto done;
        }
        tau = exp(x);
        vc_objective(1, &x, NULL, &c);
    } else {
        vc_objective(0, NULL, NULL, &c);
    }
    if (!c.ok) {
        st = mrs_error_set(err, MRS_ESINGULAR, "viscous+Coulomb fit: singular least squares");
        goto done;
    }
    for (size_t j = 0; j < 9; j++)
        coef[j] = c.coef[j];
    coef[9] = tau;
done:
    for (size_t i = 0; i < ntests; i++)
        mrs_free(c.uf[i]);
    mrs_free(c.uf);
    return st;
}

mrs_status mrs_damper_viscous_coulomb_predict(const double coef[MRS_DAMPER_VC_NCOEF],
                                              const mrs_damper_test *t, double *F, mrs_error *err)
{
    if (!coef || !t || !F)
        return mrs_error_set(err, MRS_EINVAL, "viscous+Coulomb predict: NULL argument");
    double *uf = mrs_malloc((t->n ? t->n : 1) * sizeof(double));
    if (!uf)
        return mrs_error_set(err, MRS_ENOMEM, "viscous+Coulomb predict: out of memory");
    control_lag(t->u, t->n, t->fs, coef[9], uf);
    double phi[9];
    for (size_t k = 0; k < t->n; k++) {
        vc_basis(t->v[k], uf[k], phi);
        double f = 0.0;
        for (size_t j = 0; j < 9; j++)
            f += coef[j] * phi[j];
        F[k] = f;
    }
    mrs_free(uf);
    return MRS_OK;
}
