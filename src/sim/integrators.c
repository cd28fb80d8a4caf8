/* The integrators of SPEC §3.10: GSL's adaptive RKF45 (the paper's method,
 * the reference) and a fixed-step classical RK4 ("rk4"; the fast
 * integrator's fallback, fast.c). Each advances the state over one output
 * interval, see mrs_sim_interval. */
#include <math.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

#include "mrsusp/alloc.h"
#include "sim_internal.h"

int mrs_sim_first_nonfinite(const double *X, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (!isfinite(X[k]))
            return (int)k;
    return -1;
}

mrs_status mrs_sim_nonfinite_error(mrs_error *err, double t, int k)
{
    return mrs_error_set(err, MRS_ENUMERIC,
                         "integration failed at t = %.6f s: state component %s (X[%d]) is "
                         "not finite",
                         t, mrs_vehicle_state_name((size_t)k), k);
}

/* ------------------------------------------------------------------------ */
/* RKF45 via gsl_odeiv2 (step + standard control + evolve).                 */

typedef struct rkf45_state {
    gsl_odeiv2_step *step;
    gsl_odeiv2_control *control;
    gsl_odeiv2_evolve *evolve;
    double h;          /* step size carried between intervals; 0 = choose */
    double h_min, rtol, atol;
    unsigned long max_steps;
} rkf45_state;

static int rkf45_rhs(double t, const double y[], double dydt[], void *params)
{
    mrs_sim_interval *iv = params;
    double U[MRS_NU];
    mrs_sim_interval_input(iv, t, U);
    mrs_vehicle_rhs(iv->veh, y, U, dydt);
    iv->rhs_evals++;
    int k = mrs_sim_first_nonfinite(dydt, MRS_NX);
    if (k >= 0) {
        if (iv->bad_rhs < 0) {
            iv->bad_rhs = k;
            iv->bad_t = iv->t0 + t;
        }
        return GSL_EBADFUNC;
    }
    return GSL_SUCCESS;
}

static void rkf45_free(void *state)
{
    rkf45_state *s = state;
    if (!s)
        return;
    if (s->evolve)
        gsl_odeiv2_evolve_free(s->evolve);
    if (s->control)
        gsl_odeiv2_control_free(s->control);
    if (s->step)
        gsl_odeiv2_step_free(s->step);
    mrs_free(s);
}

static mrs_status rkf45_alloc(const mrs_sim_config *cfg, void **state, mrs_error *err)
{
    rkf45_state *s = mrs_calloc(1, sizeof *s);
    if (!s)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory allocating the rkf45 integrator");
    s->step = gsl_odeiv2_step_alloc(gsl_odeiv2_step_rkf45, MRS_NX);
    /* D_i = atol + rtol |y_i| (a_y = 1, a_dydt = 0) */
    s->control = gsl_odeiv2_control_standard_new(cfg->atol, cfg->rtol, 1.0, 0.0);
    s->evolve = gsl_odeiv2_evolve_alloc(MRS_NX);
    if (!s->step || !s->control || !s->evolve) {
        rkf45_free(s);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory allocating the rkf45 integrator");
    }
    s->h_min = cfg->h_min;
    s->rtol = cfg->rtol;
    s->atol = cfg->atol;
    s->max_steps = cfg->max_steps;
    *state = s;
    return MRS_OK;
}

static void rkf45_reset(void *state)
{
    rkf45_state *s = state;
    s->h = 0.0;
    gsl_odeiv2_evolve_reset(s->evolve);
    gsl_odeiv2_step_reset(s->step);
}

/* The component whose local error estimate dominates the last step: the one
 * to name when the step control gives up. */
static int rkf45_worst(const rkf45_state *s, const double X[MRS_NX], double rtol, double atol)
{
    int worst = 0;
    double wmax = -1.0;
    for (int k = 0; k < MRS_NX; k++) {
        double r = fabs(s->evolve->yerr[k]) / (atol + rtol * fabs(X[k]));
        if (r > wmax) {
            wmax = r;
            worst = k;
        }
    }
    return worst;
}

static mrs_status rkf45_apply(void *state, mrs_sim_interval *iv, double X[MRS_NX], mrs_error *err)
{
    rkf45_state *s = state;
    gsl_odeiv2_system sys = {rkf45_rhs, NULL, MRS_NX, iv};
    double t = 0.0; /* local time: keeps the interval arithmetic exact */
    const double t1 = iv->h;
    double h = s->h > 0.0 ? s->h : 0.1 * iv->h;
    if (h > t1)
        h = t1;
    unsigned long n = 0;
    iv->bad_rhs = -1;
    gsl_odeiv2_evolve_reset(s->evolve);
    while (t < t1) {
        if (n >= s->max_steps) {
            int w = rkf45_worst(s, X, s->rtol, s->atol);
            return mrs_error_set(err, MRS_ENUMERIC,
                                 "integration failed at t = %.6f s: more than max_steps = %lu "
                                 "steps in one output interval (largest error estimate in state "
                                 "component %s, X[%d])",
                                 iv->t0 + t, s->max_steps, mrs_vehicle_state_name((size_t)w), w);
        }
        int st = gsl_odeiv2_evolve_apply(s->evolve, s->control, s->step, &sys, &t, t1, &h, X);
        n++;
        iv->steps++;
        if (st != GSL_SUCCESS) {
            if (iv->bad_rhs >= 0)
                return mrs_sim_nonfinite_error(err, iv->bad_t, iv->bad_rhs);
            int w = rkf45_worst(s, X, s->rtol, s->atol);
            return mrs_error_set(err, MRS_ENUMERIC,
                                 "integration failed at t = %.6f s: step size collapsed (%s; "
                                 "largest error estimate in state component %s, X[%d])",
                                 iv->t0 + t, gsl_strerror(st), mrs_vehicle_state_name((size_t)w),
                                 w);
        }
        int k = mrs_sim_first_nonfinite(X, MRS_NX);
        if (k >= 0)
            return mrs_sim_nonfinite_error(err, iv->t0 + t, k);
        if (t < t1 && h < s->h_min) {
            int w = rkf45_worst(s, X, s->rtol, s->atol);
            return mrs_error_set(err, MRS_ENUMERIC,
                                 "integration failed at t = %.9f s: step size %.3g s below h_min = "
                                 "%.3g s (largest error estimate in state component %s, X[%d])",
                                 iv->t0 + t, h, s->h_min, mrs_vehicle_state_name((size_t)w), w);
        }
    }
    s->h = h;
    return MRS_OK;
}

static const mrs_integrator_type rkf45_type = {"rkf45", rkf45_alloc, rkf45_free, rkf45_reset,
                                               rkf45_apply, NULL};

/* ------------------------------------------------------------------------ */
/* Classical RK4, `substeps` equal steps per output interval. Inputs at the
 * stage times are computed once per distinct time (start, middle, end). */

typedef struct rk4_state {
    unsigned m;
} rk4_state;

unsigned mrs_sim_fixed_substeps(const mrs_sim_config *cfg)
{
    double need = ceil(1.0 / (cfg->fs * cfg->fast_max_step) - 1e-9);
    unsigned m = cfg->substeps ? cfg->substeps : 1;
    if (need > (double)m)
        m = need > 1e6 ? 1000000u : (unsigned)need;
    return m;
}

static mrs_status rk4_alloc(const mrs_sim_config *cfg, void **state, mrs_error *err)
{
    rk4_state *s = mrs_malloc(sizeof *s);
    if (!s)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory allocating the rk4 integrator");
    s->m = mrs_sim_fixed_substeps(cfg);
    *state = s;
    return MRS_OK;
}

static void rk4_free(void *state)
{
    mrs_free(state);
}

static void rk4_reset(void *state)
{
    (void)state;
}

/* Only on failure: redo the interval from X0 stage by stage and name the
 * first derivative component that turns non-finite (the culprit, not the
 * state components the NaN spread to afterwards). */
static mrs_status rk4_diagnose(unsigned m, mrs_sim_interval *iv, const double X0[MRS_NX],
                               mrs_error *err)
{
    const double hs = iv->h / (double)m;
    double X[MRS_NX], Y[MRS_NX], k[4][MRS_NX], U[MRS_NU];
    static const double cs[4] = {0.0, 0.5, 0.5, 1.0};
    memcpy(X, X0, sizeof X);
    for (unsigned j = 0; j < m; j++) {
        const double tau = hs * (double)j;
        for (int st = 0; st < 4; st++) {
            for (int q = 0; q < MRS_NX; q++)
                Y[q] = st ? X[q] + cs[st] * hs * k[st - 1][q] : X[q];
            mrs_sim_interval_input(iv, tau + cs[st] * hs, U);
            mrs_vehicle_rhs(iv->veh, Y, U, k[st]);
            int bad = mrs_sim_first_nonfinite(k[st], MRS_NX);
            if (bad >= 0)
                return mrs_error_set(err, MRS_ENUMERIC,
                                     "integration failed at t = %.6f s: the derivative of state "
                                     "component %s (X[%d]) is not finite",
                                     iv->t0 + tau + cs[st] * hs,
                                     mrs_vehicle_state_name((size_t)bad), bad);
        }
        for (int q = 0; q < MRS_NX; q++)
            X[q] += hs / 6.0 * (k[0][q] + 2.0 * (k[1][q] + k[2][q]) + k[3][q]);
        int bad = mrs_sim_first_nonfinite(X, MRS_NX);
        if (bad >= 0)
            return mrs_sim_nonfinite_error(err, iv->t0 + tau + hs, bad);
    }
    return mrs_sim_nonfinite_error(err, iv->t0 + iv->h, 0);
}

/*
 * Classical RK4. Per step 4 evaluations of F_X, with the damper polynomials
 * (eq. 9) computed once per distinct stage time (middle and end; the start is
 * the previous end) and, when the caller has evaluated F_X at the interval's
 * start for the outputs anyway (iv->k1), that evaluation reused as the first
 * stage. The road at the start is mrs_sim_road0 (the formula of
 * mrs_sim_input), so the first stage equals the caller's evaluation bit for bit.
 */
static mrs_status rk4_apply(void *state, mrs_sim_interval *iv, double X[MRS_NX], mrs_error *err)
{
    const rk4_state *s = state;
    const unsigned m = s->m;
    const double hs = iv->h / (double)m;
    const mrs_vehicle *veh = iv->veh;
    const int const_i = iv->di[0] == 0.0 && iv->di[1] == 0.0 && iv->di[2] == 0.0 &&
                        iv->di[3] == 0.0;
    /* dampers by pointer (no struct copies): start dA, middle dM, end dB;
     * the last end is written straight into *iv->d1 */
    mrs_vehicle_dampers dbuf[3];
    const mrs_vehicle_dampers *dA;
    double rA[4], rM[4], rB[4];
    double k1[MRS_NX], k2[MRS_NX], k3[MRS_NX], k4[MRS_NX], Y[MRS_NX], X0[MRS_NX];
    memcpy(X0, X, sizeof X0);
    if (iv->d0) {
        dA = iv->d0;
    } else {
        mrs_sim_interval_dampers(iv, 0.0, 0, &dbuf[0]);
        dA = &dbuf[0];
    }
    if (iv->road_given) /* exactly the given sample, as mrs_sim_input reports it */
        memcpy(rA, (const double[4]){iv->rz0[0], iv->rz0[1], iv->rv0[0], iv->rv0[1]}, sizeof rA);
    else
        mrs_sim_road0(iv->A, iv->cs0, iv->w0, rA);
    for (unsigned j = 0; j < m; j++) {
        const double tau = hs * (double)j;
        const int last = j + 1 == m;
        const mrs_vehicle_dampers *dM, *dB;
        if (const_i && iv->d0) {
            dM = dA; /* settling and constant currents: the polynomials once */
            dB = dA;
        } else {
            mrs_vehicle_dampers *nb = last ? iv->d1 : (dA == &dbuf[0] ? &dbuf[2] : &dbuf[0]);
            mrs_sim_interval_dampers(iv, tau + 0.5 * hs, 0, &dbuf[1]);
            mrs_sim_interval_dampers(iv, last ? iv->h : tau + hs, last, nb);
            dM = &dbuf[1];
            dB = nb;
        }
        mrs_sim_interval_road(iv, tau + 0.5 * hs, rM);
        mrs_sim_interval_road(iv, last ? iv->h : tau + hs, rB);
        const double *K1 = k1;
        if (j == 0 && iv->k1)
            K1 = iv->k1;
        else
            mrs_vehicle_rhs_dampers(veh, X, dA, rA, k1, NULL);
        for (int k = 0; k < MRS_NX; k++)
            Y[k] = X[k] + 0.5 * hs * K1[k];
        mrs_vehicle_rhs_dampers(veh, Y, dM, rM, k2, NULL);
        for (int k = 0; k < MRS_NX; k++)
            Y[k] = X[k] + 0.5 * hs * k2[k];
        mrs_vehicle_rhs_dampers(veh, Y, dM, rM, k3, NULL);
        for (int k = 0; k < MRS_NX; k++)
            Y[k] = X[k] + hs * k3[k];
        mrs_vehicle_rhs_dampers(veh, Y, dB, rB, k4, NULL);
        const double c = hs / 6.0;
        for (int k = 0; k < MRS_NX; k++)
            X[k] += c * (K1[k] + 2.0 * (k2[k] + k3[k]) + k4[k]);
        dA = dB;
        memcpy(rA, rB, sizeof rA);
    }
    if (dA != iv->d1)
        *iv->d1 = *dA; /* constant currents: the start's dampers */
    iv->have_d1 = 1;
    iv->steps += m;
    iv->rhs_evals += 4ul * m; /* the first stage counted even when the caller evaluated it */
    if (mrs_sim_state_nonfinite(X))
        return rk4_diagnose(m, iv, X0, err);
    return MRS_OK;
}

static const mrs_integrator_type rk4_type = {"rk4", rk4_alloc, rk4_free, rk4_reset, rk4_apply,
                                             NULL};

const mrs_integrator_type *mrs_integrator_rkf45 = &rkf45_type;
const mrs_integrator_type *mrs_integrator_fast = &mrs_sim_fast_type;
const mrs_integrator_type *mrs_integrator_rk4 = &rk4_type;

const mrs_integrator_type *mrs_integrator_lookup(const char *name)
{
    if (!name)
        return NULL;
    if (strcmp(name, "rkf45") == 0)
        return mrs_integrator_rkf45;
    if (strcmp(name, "fast") == 0)
        return mrs_integrator_fast;
    if (strcmp(name, "rk4") == 0)
        return mrs_integrator_rk4;
    return NULL;
}

const char *mrs_integrator_name(const mrs_integrator_type *t)
{
    return t ? t->name : "?";
}
