/* MR damper time-domain simulation and sinusoidal loops (SPEC §3.6, §8;
 * paper eqs. 7–9, Fig. 4). */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <math.h>
#include <string.h>

#include "damper_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"

/* Eq. 7 with eq. 8 at one λ, through the shared element. */
static inline double pdot_lam(double lam, double eps, double nexp, double s, double v, double p)
{
    mrs_bouc_wen bw;
    bw.A = lam;
    bw.alpha = lam * eps;
    bw.beta = lam * (1.0 - eps);
    bw.n = nexp;
    bw.gamma = 0.0;
    bw.c = 0.0;
    bw.s = s;
    return mrs_bouc_wen_pdot(&bw, p, v);
}

/* n = 2: p advances by its closed form over each stretch where v keeps its
 * sign (mrs_bouc_wen_advance_n2, bouc_wen.h). */
/* Θ = s ∫ λ v dt over [ta, tb] of the sample interval: λ and v are linear in
 * time, so λ v is quadratic and Simpson's rule is exact. */
static double theta_segment(double s, double h, double v0, double v1, double l0, double l1,
                            double ta, double tb)
{
    const double va = v0 + (v1 - v0) * ta / h, vb = v0 + (v1 - v0) * tb / h;
    const double la = l0 + (l1 - l0) * ta / h, lb = l0 + (l1 - l0) * tb / h;
    const double tm = 0.5 * (ta + tb);
    const double vm = v0 + (v1 - v0) * tm / h, lm = l0 + (l1 - l0) * tm / h;
    return s * (tb - ta) / 6.0 * (la * va + 4.0 * lm * vm + lb * vb);
}

static mrs_status p_not_finite(size_t k, double h, mrs_error *err)
{
    return mrs_error_set(err, MRS_ENUMERIC,
                         "hysteretic variable p not finite at t = %.6g s (sample %zu)",
                         (double)k * h, k);
}

static mrs_status p_trajectory_n2(size_t n, double fs, const double *v, const double *lam,
                                  double eps, double s, double p0, double *p, size_t *substeps,
                                  mrs_error *err)
{
    const double h = 1.0 / fs, a = 2.0 * eps - 1.0;
    double pk = p0;
    size_t segs = 0;
    p[0] = pk;
    for (size_t k = 0; k + 1 < n; k++) {
        const double v0 = v[k], v1 = v[k + 1];
        if ((v0 > 0.0 && v1 < 0.0) || (v0 < 0.0 && v1 > 0.0)) {
            /* v changes sign inside: split at its zero. */
            const double tz = h * v0 / (v0 - v1);
            pk = mrs_bouc_wen_advance_n2(pk, theta_segment(s, h, v0, v1, lam[k], lam[k + 1], 0.0, tz), a);
            pk = mrs_bouc_wen_advance_n2(pk, theta_segment(s, h, v0, v1, lam[k], lam[k + 1], tz, h), a);
            segs += 2;
        } else {
            pk = mrs_bouc_wen_advance_n2(pk, theta_segment(s, h, v0, v1, lam[k], lam[k + 1], 0.0, h), a);
            segs++;
        }
        if (!isfinite(pk))
            return p_not_finite(k + 1, h, err);
        p[k + 1] = pk;
    }
    if (substeps)
        *substeps += segs;
    return MRS_OK;
}

mrs_status damper_p_trajectory(size_t n, double fs, const double *v, const double *lam,
                               double eps, double nexp, double s, double p0, double *p,
                               const unsigned *msub_fixed, size_t *substeps, mrs_error *err)
{
    const double h = 1.0 / fs;
    if (n == 0)
        return MRS_OK;
    if (nexp == 2.0)
        return p_trajectory_n2(n, fs, v, lam, eps, s, p0, p, substeps, err);
    const double kcoef = nexp * (fabs(eps) + fabs(1.0 - eps)) * s;
    double pk = p0;
    size_t nsub_total = 0;
    p[0] = pk;
    for (size_t k = 0; k + 1 < n; k++) {
        const double v0 = v[k], v1 = v[k + 1];
        const double l0 = lam[k], l1 = lam[k + 1];
        /* Stiffness bound |∂ṗ/∂p| <= λ s |v| n (|ε| + |1−ε|) max(|p|,1)^(n−1). */
        double ap = fabs(pk) > 1.0 ? fabs(pk) : 1.0;
        double pw = nexp == 2.0 ? ap : (nexp == 1.0 ? 1.0 : pow(ap, nexp - 1.0));
        double vm = fmax(fabs(v0), fabs(v1));
        double lm = fmax(fabs(l0), fabs(l1));
        double J = kcoef * lm * vm * pw;
        double msub = msub_fixed ? (double)msub_fixed[k] : ceil(h * J / 0.5);
        if (msub < 1.0)
            msub = 1.0;
        if (msub > 1e6)
            msub = 1e6;
        const size_t m = (size_t)msub;
        const double hs = h / (double)m;
        const double dv = (v1 - v0) / (double)m, dl = (l1 - l0) / (double)m;
        for (size_t j = 0; j < m; j++) {
            const double va = v0 + dv * (double)j, la = l0 + dl * (double)j;
            const double vmid = va + 0.5 * dv, lmid = la + 0.5 * dl;
            const double vb = va + dv, lb = la + dl;
            const double k1 = pdot_lam(la, eps, nexp, s, va, pk);
            const double k2 = pdot_lam(lmid, eps, nexp, s, vmid, pk + 0.5 * hs * k1);
            const double k3 = pdot_lam(lmid, eps, nexp, s, vmid, pk + 0.5 * hs * k2);
            const double k4 = pdot_lam(lb, eps, nexp, s, vb, pk + hs * k3);
            pk += hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        nsub_total += m;
        if (!isfinite(pk))
            return p_not_finite(k + 1, h, err);
        p[k + 1] = pk;
    }
    if (substeps)
        *substeps += nsub_total;
    return MRS_OK;
}

void damper_substeps(size_t n, double fs, const double *v, double kcap, double nexp, double s,
                     unsigned *msub)
{
    const double h = 1.0 / fs;
    for (size_t k = 0; k + 1 < n; k++) {
        const double J = nexp * kcap * s * fmax(fabs(v[k]), fabs(v[k + 1]));
        double m = ceil(h * J / 0.5);
        msub[k] = m < 1.0 ? 1u : (m > 1e6 ? 1000000u : (unsigned)m);
    }
}

mrs_status mrs_damper_simulate(const mrs_params *par, size_t n, double fs, const double *v,
                               const double *u, double p0, double *F, double *p_out,
                               mrs_damper_sim_info *info, mrs_error *err)
{
    if (!par || !v || !u || !F)
        return mrs_error_set(err, MRS_EINVAL, "NULL parameters, velocity, control or force output");
    if (!(fs > 0.0) || !isfinite(fs))
        return mrs_error_set(err, MRS_EINVAL, "sample rate %g Hz not > 0", fs);
    if (!(fabs(p0) <= 10.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "initial hysteretic variable p0 = %g outside [-10, 10]", p0);
    if (info)
        memset(info, 0, sizeof *info);
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(v[k]) || !isfinite(u[k]))
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s not finite (%g) at sample %zu "
                                 "(t = %.6g s)",
                                 !isfinite(v[k]) ? "velocity" : "control",
                                 !isfinite(v[k]) ? v[k] : u[k], k, (double)k / fs);
    }
    double *lam = mrs_malloc((n ? n : 1) * sizeof *lam);
    double *p = p_out ? p_out : mrs_malloc((n ? n : 1) * sizeof *p);
    if (!lam || !p) {
        mrs_free(lam);
        if (!p_out)
            mrs_free(p);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu samples)", n);
    }
    size_t clamped = 0;
    for (size_t k = 0; k < n; k++) {
        int c = 0;
        double ic = mrs_current_clamp(u[k], par->i_max, &c);
        clamped += (size_t)c;
        lam[k] = mrs_poly3(par->bw_lambda, ic);
    }
    size_t subs = 0;
    mrs_status st = damper_p_trajectory(n, fs, v, lam, par->bw_eps, par->bw_n, par->bw_s, p0,
                                        p, NULL, &subs, err);
    if (st == MRS_OK) {
        for (size_t k = 0; k < n; k++) {
            mrs_bouc_wen bw;
            mrs_mr_damper_at(par, u[k], &bw, NULL);
            F[k] = mrs_bouc_wen_force(&bw, p[k], v[k]);
        }
        if (info) {
            info->clamped = clamped;
            info->substeps = subs;
        }
    }
    mrs_free(lam);
    if (!p_out)
        mrs_free(p);
    return st;
}

/* ---------------------------------------------------------------------- */

size_t mrs_damper_default_cases(mrs_damper_sine_case *out, size_t cap)
{
    static const mrs_damper_sine_case CASES[] = {
        {6.0, 0.005, 0.0},  {6.0, 0.005, 0.37}, {6.0, 0.005, 0.5},  {6.0, 0.005, 0.63},
        {6.0, 0.005, 0.8},  {6.0, 0.005, 1.15}, {6.0, 0.005, 1.4},  {1.5, 0.015, 1.4},
        {6.0, 0.005, 1.4},  {20.0, 0.002, 1.4},
    };
    const size_t nc = sizeof CASES / sizeof CASES[0];
    for (size_t k = 0; k < nc && k < cap && out; k++)
        out[k] = CASES[k];
    return nc;
}

typedef struct sine_ode {
    mrs_bouc_wen bw;
    double X, w;
} sine_ode;

static int sine_rhs(double t, const double y[], double dydt[], void *params)
{
    const sine_ode *o = params;
    const double v = o->X * o->w * cos(o->w * t);
    dydt[0] = mrs_bouc_wen_pdot(&o->bw, y[0], v);
    return GSL_SUCCESS;
}

void mrs_damper_loop_free(mrs_damper_loop *l)
{
    if (!l)
        return;
    mrs_free(l->t);
    mrs_free(l->x);
    mrs_free(l->v);
    mrs_free(l->F);
    mrs_free(l->p);
    memset(l, 0, sizeof *l);
}

/* Zero crossings of a over one closed period (index k to k+1, cyclic), the
 * value of b there by linear interpolation. Returns how many were found (<= 2
 * stored). */
static int crossings(const double *a, const double *b, size_t n, double out[2])
{
    int nc = 0;
    for (size_t k = 0; k < n; k++) {
        const size_t k1 = (k + 1) % n;
        const double a0 = a[k], a1 = a[k1];
        if ((a0 < 0.0 && a1 >= 0.0) || (a0 > 0.0 && a1 <= 0.0)) {
            const double f = a0 / (a0 - a1);
            if (nc < 2)
                out[nc] = b[k] + f * (b[k1] - b[k]);
            nc++;
        }
    }
    return nc;
}

mrs_status mrs_damper_sine_loop(const mrs_params *par, const mrs_damper_sine_case *c,
                                size_t n_per_period, mrs_damper_loop *out, mrs_error *err)
{
    if (!par || !c || !out)
        return mrs_error_set(err, MRS_EINVAL, "NULL parameters, sine case or loop");
    memset(out, 0, sizeof *out);
    if (!(c->frequency_hz > 0.0 && c->frequency_hz <= 1000.0))
        return mrs_error_set(err, MRS_ERANGE, "sine case: frequency %g Hz outside (0, 1000]",
                             c->frequency_hz);
    if (!(c->amplitude_m > 0.0 && c->amplitude_m <= 1.0))
        return mrs_error_set(err, MRS_ERANGE, "sine case: amplitude %g m outside (0, 1]",
                             c->amplitude_m);
    if (!(c->current_a >= 0.0 && c->current_a <= par->i_max))
        return mrs_error_set(err, MRS_ERANGE,
                             "sine case: current %g A outside the model's range [0, %g] A",
                             c->current_a, par->i_max);
    if (n_per_period < 16 || n_per_period > 10000000)
        return mrs_error_set(err, MRS_EINVAL, "%zu samples per period not in "
                             "[16, 1e7]", n_per_period);
    mrs_library_init();

    sine_ode o;
    mrs_mr_damper_at(par, c->current_a, &o.bw, NULL);
    o.X = c->amplitude_m;
    o.w = 2.0 * MRS_PI * c->frequency_hz;
    const double T = 1.0 / c->frequency_hz;
    gsl_odeiv2_system sys = {sine_rhs, NULL, 1, &o};
    gsl_odeiv2_driver *d =
        gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rkf45, T * 1e-6, 1e-10, 1e-10);
    if (!d)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (GSL driver of the sine loop)");
    gsl_odeiv2_driver_set_hmin(d, 0.0);
    gsl_odeiv2_driver_set_nmax(d, 0);

    double t = 0.0, y[1] = {0.0};
    int periods = 0, converged = 0;
    mrs_status st = MRS_OK;
    double prev = 0.0;
    while (periods < 200) {
        int rc = gsl_odeiv2_driver_apply(d, &t, (double)(periods + 1) * T, y);
        if (rc != GSL_SUCCESS || !isfinite(y[0])) {
            st = mrs_error_set(err, MRS_ENUMERIC,
                               "sine loop integration failed at t = %.6g s (p = %g, GSL %d)",
                               t, y[0], rc);
            break;
        }
        periods++;
        if (periods >= 2 && fabs(y[0] - prev) < 1e-9) {
            converged = 1;
            break;
        }
        prev = y[0];
    }
    if (st == MRS_OK && !converged)
        st = mrs_error_set(err, MRS_ENOCONV,
                           "sine loop: no periodic steady state after %d periods "
                           "(%g Hz, %g m, %g A)",
                           periods, c->frequency_hz, c->amplitude_m, c->current_a);
    if (st != MRS_OK) {
        gsl_odeiv2_driver_free(d);
        return st;
    }

    const size_t n = n_per_period;
    out->sine = *c;
    out->n = n;
    out->periods = periods;
    out->t = mrs_malloc(n * sizeof(double));
    out->x = mrs_malloc(n * sizeof(double));
    out->v = mrs_malloc(n * sizeof(double));
    out->F = mrs_malloc(n * sizeof(double));
    out->p = mrs_malloc(n * sizeof(double));
    if (!out->t || !out->x || !out->v || !out->F || !out->p) {
        gsl_odeiv2_driver_free(d);
        mrs_damper_loop_free(out);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (sine loop of %zu samples)", n);
    }
    const double t0 = t;
    for (size_t k = 0; k < n; k++) {
        const double tk = t0 + T * (double)k / (double)n;
        if (k > 0) {
            int rc = gsl_odeiv2_driver_apply(d, &t, tk, y);
            if (rc != GSL_SUCCESS || !isfinite(y[0])) {
                gsl_odeiv2_driver_free(d);
                mrs_damper_loop_free(out);
                return mrs_error_set(err, MRS_ENUMERIC,
                                     "sine loop integration failed at t = %.6g s (GSL %d)",
                                     t, rc);
            }
        }
        const double ph = o.w * (tk - t0); /* t0 is a whole number of periods */
        out->t[k] = tk - t0;
        out->x[k] = o.X * sin(ph);
        out->v[k] = o.X * o.w * cos(ph);
        out->p[k] = y[0];
        out->F[k] = mrs_bouc_wen_force(&o.bw, y[0], out->v[k]);
    }
    gsl_odeiv2_driver_free(d);

    double peak = 0.0, pmax = 0.0, e = 0.0;
    for (size_t k = 0; k < n; k++) {
        peak = fmax(peak, fabs(out->F[k]));
        pmax = fmax(pmax, fabs(out->p[k]));
        /* −∮ F dx = −∫ F v dt (trapezoid over the closed period). */
        const size_t k1 = (k + 1) % n;
        e -= 0.5 * (out->F[k] * out->v[k] + out->F[k1] * out->v[k1]) * (T / (double)n);
    }
    out->peak_force_n = peak;
    out->p_max = pmax;
    out->energy_j = e;
    double cr[2];
    out->width_velocity = crossings(out->F, out->v, n, cr) == 2 ? fabs(cr[0] - cr[1]) : NAN;
    out->force_gap_n = crossings(out->v, out->F, n, cr) == 2 ? fabs(cr[0] - cr[1]) : NAN;
    return MRS_OK;
}
