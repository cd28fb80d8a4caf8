/* The control module (SPEC §10): Wk against its formula, the semi-active
 * mapping's constraint, FxLMS on known linear plants (the analytic optimum,
 * the 90° condition), the classical laws' sign conventions, the closed loop
 * against the open-loop simulator, the study from an FRF to controllers and
 * its files, and bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <stdatomic.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "mrsusp/core.h"

#include "mrsusp/control.h"
#include "mrsusp/control_study.h"
#include "mrsusp/linearize.h"
#include "mrsusp/sim.h"

#include "fail_alloc.h"

/* ---- Wk ----------------------------------------------------------------------- */

static void test_wk_formula(void **state)
{
    (void)state;
    /* SPEC §10: values of the formula (ISO 2631-1 Table 3 agrees to 3 digits) */
    const double f[5] = {1.0, 2.0, 4.0, 6.3, 16.0}, w[5] = {0.482, 0.531, 0.967, 1.054, 0.768};
    for (int k = 0; k < 5; k++)
        assert_true(fabs(mrs_wk_magnitude(f[k]) - w[k]) < 1e-3); /* SPEC's 3 digits */
    mrs_error e;
    mrs_wk_filter *wk = mrs_wk_filter_create(10000.0, &e);
    assert_non_null(wk);
    /* the digital filter follows the formula to 0.3 % from 0.5 to 80 Hz at
     * 10 kHz (bilinear warping of the 100 Hz section stays below that) */
    for (double fr = 0.5; fr <= 80.0; fr *= 1.1) {
        double d = cabs(mrs_wk_filter_response(wk, fr)), a = mrs_wk_magnitude(fr);
        if (!(fabs(d / a - 1.0) < 3e-3))
            fail_msg("Wk at %g Hz: digital %.6g, formula %.6g", fr, d, a);
    }
    /* the weighted RMS of a 4 Hz sine of amplitude 1 is |Wk(4)|/√2 */
    enum { N = 100000 };
    static double x[N];
    for (int i = 0; i < N; i++)
        x[i] = sin(2.0 * MRS_PI * 4.0 * i / 10000.0);
    double r;
    assert_int_equal(mrs_wk_rms(x, N, 10000.0, 20000, &r, &e), MRS_OK);
    assert_true(fabs(r - mrs_wk_magnitude(4.0) / sqrt(2.0)) < 2e-3);
    assert_int_equal(mrs_wk_rms(x, N, 10000.0, N, &r, &e), MRS_ESHORT);
    assert_int_equal(mrs_wk_rms(x, N, 100.0, 0, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "outside [400, 1e6]"));
    mrs_wk_filter_destroy(wk);
    mrs_wk_filter_destroy(NULL);
}

/* ---- semi-active mapping --------------------------------------------------------- */

static void test_semiactive_constraint(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error e;
    mrs_semiactive *m = mrs_semiactive_create(&p, 500.0, 0.1, 1.2, &e);
    assert_non_null(m);
    unsigned long x = 12345;
    size_t requests = 0;
    for (int k = 0; k < 20000; k++) {
        x = x * 6364136223846793005ul + 1442695040888963407ul;
        const double v = ((double)(x >> 11) / 9007199254740992.0 - 0.5) * 0.4; /* ±0.2 m/s */
        x = x * 6364136223846793005ul + 1442695040888963407ul;
        const double F = ((double)(x >> 11) / 9007199254740992.0 - 0.5) * 4000.0;
        const size_t side = (size_t)(k & 1);
        const double i = mrs_semiactive_current(m, side, F, v);
        /* never outside the range, never more than the minimum for F·v > 0 */
        assert_true(i >= 0.1 && i <= 1.2);
        if (F * v > 0.0) {
            assert_true(i == 0.1);
            requests++;
        }
        assert_true(fabs(mrs_semiactive_state(m, side)) <= 1.0 + 1e-12); /* |p| <= 1 */
    }
    assert_true(requests > 9000);
    /* a force the damper can make is made: at v = 0 the state holds still and
     * F(i) = −γ(i) p̂ is monotone (γ rises on [0, 1.4]) */
    for (size_t side = 0; side < 2; side++) {
        assert_true(fabs(mrs_semiactive_state(m, side)) > 0.1);
        for (double is = 0.1; is <= 1.2; is += 0.0731) {
            const double Fs = mrs_semiactive_force(m, side, is, 0.0);
            const double i = mrs_semiactive_current(m, side, Fs, 0.0);
            if (!(fabs(mrs_semiactive_force(m, side, i, 0.0) - Fs) < 0.05))
                fail_msg("side %zu: asked %.6g N (i = %.4f A), got %.6g N at %.6f A", side, Fs,
                         is, mrs_semiactive_force(m, side, i, 0.0), i);
        }
    }
    /* NaN asks for nothing */
    assert_true(mrs_semiactive_current(m, 0, NAN, 0.1) == 0.1);
    mrs_semiactive_destroy(m);
    /* bad ranges are refused */
    assert_null(mrs_semiactive_create(&p, 500.0, 1.0, 0.5, &e));
    assert_non_null(strstr(e.msg, "i_min < i_max"));
    assert_null(mrs_semiactive_create(&p, 500.0, 0.0, 2.0, &e));
    assert_null(mrs_semiactive_create(&p, 1.0, 0.0, 1.0, &e));
    mrs_semiactive_destroy(NULL);
}

/* ---- FxLMS on known linear plants ---------------------------------------------- */

/* Path b of the test plant: S_b(z) = (b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²). */
static const double PB[2][3] = {{0, 0.5, 0.2}, {0, -0.3, 0.4}};
static const double PA[2][3] = {{1, -1.2, 0.5}, {1, -0.9, 0.3}};

static double plant_step(int b, double *z, double x)
{
    const double y = PB[b][0] * x + z[0];
    z[0] = PB[b][1] * x - PA[b][1] * y + z[1];
    z[1] = PB[b][2] * x - PA[b][2] * y;
    return y;
}

static double complex plant_response(int b, double w)
{
    const double complex z1 = cexp(-I * w), z2 = z1 * z1;
    return (PB[b][0] + PB[b][1] * z1 + PB[b][2] * z2) / (PA[b][0] + PA[b][1] * z1 + PA[b][2] * z2);
}

static void model_config(mrs_controller_config *cc, unsigned extra_delay, double leak)
{
    mrs_controller_config_default(cc);
    cc->active = 1;
    cc->mu = 0.02;
    cc->leakage = leak;
    cc->n_harmonics = 1;
    cc->F_max = 1e9;
    for (int b = 0; b < 2; b++) {
        mrs_spath_model *m = &cc->path[b];
        memset(m, 0, sizeof *m);
        m->kind = MRS_SPATH_IIR;
        m->fs = cc->fs;
        m->nb = m->na = 2;
        m->delay = extra_delay;
        for (int j = 0; j < 3; j++) {
            m->b[j] = PB[b][j];
            m->a[j] = PA[b][j];
        }
    }
}

/* Run the FxLMS on the test plant against d = D cos(ωn + φ) for @p n samples;
 * the force asked at step n acts from n + 1 (zero-order hold), as in the
 * loop. Returns the final |e| envelope (max over the last 1000 samples) and
 * the complex amplitudes of the forces in U. */
static double run_active(mrs_controller *c, double f, size_t n, double complex U[2])
{
    const double fs = 500.0, w = 2.0 * MRS_PI * f / fs;
    double zs[2][2] = {{0}}, Fprev[2] = {0, 0}, emax = 0.0;
    double complex acc[2] = {0, 0};
    for (size_t i = 0; i < n; i++) {
        const double d = 2.0 * cos(w * (double)i + 0.3);
        double e = d;
        for (int b = 0; b < 2; b++)
            e += plant_step(b, zs[b], Fprev[b]);
        mrs_control_input in;
        memset(&in, 0, sizeof in);
        in.t = (double)i / fs;
        in.a_sf = e;
        in.f_exc[0] = in.f_exc[1] = f;
        mrs_control_output out;
        assert_int_equal(mrs_controller_step(c, &in, &out), MRS_OK);
        for (int b = 0; b < 2; b++) {
            Fprev[b] = out.F_des[b];
            if (i + 1000 >= n)
                acc[b] += out.F_des[b] * cexp(-I * w * (double)(i + 1)) / 500.0;
        }
        if (i + 1000 >= n && fabs(e) > emax)
            emax = fabs(e);
        if (!isfinite(e) || fabs(e) > 1e6)
            return INFINITY;
    }
    U[0] = acc[0];
    U[1] = acc[1];
    return emax;
}

static void test_fxlms_active_optimum(void **state)
{
    (void)state;
    mrs_controller_config cc;
    model_config(&cc, 0, 1e-6);
    mrs_error e;
    mrs_controller *c = mrs_controller_create(mrs_controller_fxlms, &cc, &e);
    assert_non_null(c);
    double complex U[2];
    const double emax = run_active(c, 12.0, 20000, U);
    /* e → 0 (1e-4 of the disturbance, the leakage's bias) */
    assert_true(emax < 2e-3 * 2.0);
    /* the forces solve S1 U1 + S2 U2 = −D (D = 2 e^{0.3j}); U is the complex
     * amplitude of the plant's input (F asked at n acts at n + 1) */
    const double w = 2.0 * MRS_PI * 12.0 / 500.0;
    const double complex S1 = plant_response(0, w), S2 = plant_response(1, w);
    const double complex D = 2.0 * cexp(0.3 * I);
    assert_true(cabs(S1 * U[0] + S2 * U[1] + D) < 1e-2);
    /* the weights are what it reports: two sides × 4 references (r, l × cos, sin) */
    double wts[16];
    assert_int_equal(mrs_controller_weights(c, wts, 16), 8);
    /* reset forgets them */
    mrs_controller_reset(c);
    assert_int_equal(mrs_controller_weights(c, wts, 16), 8);
    for (int k = 0; k < 8; k++)
        assert_true(wts[k] == 0.0);
    mrs_controller_destroy(c);
}

static void test_fxlms_single_actuator_optimum(void **state)
{
    (void)state;
    /* path l made negligible (plant and model alike, 1e-4): the optimum is unique,
     * U_r = −D/S_r (real sin/cos references: the weights carry a small 2ω ripple,
     * hence 0.5 %) */
    mrs_controller_config cc;
    model_config(&cc, 0, 0.0);
    cc.path[1].b[1] *= 1e-4;
    cc.path[1].b[2] *= 1e-4;
    mrs_error e;
    mrs_controller *c = mrs_controller_create(mrs_controller_fxlms, &cc, &e);
    assert_non_null(c);
    const double fs = 500.0, w = 2.0 * MRS_PI * 12.0 / fs;
    const double complex D = 2.0 * cexp(0.3 * I), S1 = plant_response(0, w);
    double z0[2] = {0, 0}, z1[2] = {0, 0}, Fp[2] = {0, 0};
    double complex U = 0.0;
    const size_t n = 20000;
    for (size_t i = 0; i < n; i++) {
        double err = 2.0 * cos(w * (double)i + 0.3) + plant_step(0, z0, Fp[0]) +
                     1e-4 * plant_step(1, z1, Fp[1]);
        mrs_control_input in;
        memset(&in, 0, sizeof in);
        in.t = (double)i / fs;
        in.a_sf = err;
        in.f_exc[0] = in.f_exc[1] = 12.0;
        mrs_control_output out;
        assert_int_equal(mrs_controller_step(c, &in, &out), MRS_OK);
        Fp[0] = out.F_des[0];
        Fp[1] = out.F_des[1];
        if (i + 1000 >= n)
            U += out.F_des[0] * cexp(-I * w * (double)(i + 1)) / 500.0;
    }
    const double complex Uopt = -D / S1;
    if (!(cabs(U - Uopt) < 5e-3 * cabs(Uopt)))
        fail_msg("FxLMS force %g%+gj, optimum −D/S %g%+gj", creal(U), cimag(U), creal(Uopt),
                 cimag(Uopt));
    mrs_controller_destroy(c);
}

static void test_fxlms_90_degree_condition(void **state)
{
    (void)state;
    /* a model delayed by d samples errs by ω d T in phase: 7 samples = 60.5°
     * at 12 Hz and 500 Hz, 14 samples = 121° */
    const unsigned d[2] = {7, 14};
    double emax[2];
    for (int k = 0; k < 2; k++) {
        mrs_controller_config cc;
        model_config(&cc, d[k], 1e-6);
        mrs_error e;
        mrs_controller *c = mrs_controller_create(mrs_controller_fxlms, &cc, &e);
        assert_non_null(c);
        double complex U[2];
        emax[k] = run_active(c, 12.0, 20000, U);
        mrs_controller_destroy(c);
    }
    assert_true(emax[0] < 0.01);              /* 60°: converges */
    assert_true(!(emax[1] < 2.0));            /* 120°: diverges (or does not reduce) */
}

static void test_fxlms_broadband_active(void **state)
{
    (void)state;
    /* the road displacement as the reference: d = P * z_r with P a delay and a
     * gain; the adaptive FIR learns −S⁻¹P within its taps */
    mrs_controller_config cc;
    model_config(&cc, 0, 0.0);
    cc.taps = 32;
    cc.mu = 0.05;
    mrs_error e;
    mrs_controller *c = mrs_controller_create(mrs_controller_fxlms_broadband, &cc, &e);
    assert_non_null(c);
    const double fs = 500.0;
    double zs[2][2] = {{0}}, Fprev[2] = {0, 0}, hist[8] = {0}, e_first = 0, e_last = 0;
    unsigned long x = 7;
    for (int i = 0; i < 60000; i++) {
        x = x * 6364136223846793005ul + 1442695040888963407ul;
        const double zr = 1e-3 * ((double)(x >> 11) / 9007199254740992.0 - 0.5);
        memmove(hist + 1, hist, 7 * sizeof *hist);
        hist[0] = zr;
        const double d = 800.0 * hist[3]; /* 3 samples of delay */
        double err = d;
        for (int b = 0; b < 2; b++)
            err += plant_step(b, zs[b], Fprev[b]);
        mrs_control_input in;
        memset(&in, 0, sizeof in);
        in.t = i / fs;
        in.a_sf = err;
        in.z_r[0] = in.z_r[1] = zr;
        mrs_control_output out;
        assert_int_equal(mrs_controller_step(c, &in, &out), MRS_OK);
        Fprev[0] = out.F_des[0];
        Fprev[1] = out.F_des[1];
        if (i < 2000)
            e_first += err * err;
        if (i >= 58000)
            e_last += err * err;
    }
    /* the error power drops by more than 30 dB */
    assert_true(e_last < 1e-3 * e_first);
    mrs_controller_destroy(c);
}

/* ---- the classical laws' signs ---------------------------------------------------- */

static mrs_control_output step_ideal(const mrs_controller_type *t, double a, double vb, double vw,
                                     double vsa)
{
    mrs_controller_config cc;
    mrs_controller_config_default(&cc);
    cc.ideal_states = 1;
    mrs_error e;
    mrs_controller *c = mrs_controller_create(t, &cc, &e);
    assert_non_null(c);
    mrs_control_input in;
    memset(&in, 0, sizeof in);
    in.a_sf = a;
    for (int b = 0; b < 2; b++) {
        in.v_body[b] = vb;
        in.v_wheel[b] = vw;
        in.v_sa[b] = vsa;
    }
    mrs_control_output out;
    assert_int_equal(mrs_controller_step(c, &in, &out), MRS_OK);
    mrs_controller_destroy(c);
    return out;
}

static void test_classical_signs(void **state)
{
    (void)state;
    /* Skyhook: hard iff the body and the deflection move the same way */
    assert_true(step_ideal(mrs_controller_skyhook_onoff, 0, 0.1, 0, 0.05).i_cmd[0] == 1.4);
    assert_true(step_ideal(mrs_controller_skyhook_onoff, 0, 0.1, 0, -0.05).i_cmd[0] == 0.0);
    /* continuous Skyhook asks F = −c_sky v_body and never pays energy */
    mrs_control_output o = step_ideal(mrs_controller_skyhook, 0, 0.1, 0, 0.05);
    assert_true(o.F_des[0] == -400.0 && o.i_cmd[0] > 0.0);
    o = step_ideal(mrs_controller_skyhook, 0, 0.1, 0, -0.05);
    assert_true(o.i_cmd[0] == 0.0);
    /* groundhook: hard iff the wheel and the deflection move oppositely */
    assert_true(step_ideal(mrs_controller_groundhook, 0, 0, 0.1, -0.05).i_cmd[1] == 1.4);
    assert_true(step_ideal(mrs_controller_groundhook, 0, 0, 0.1, 0.05).i_cmd[1] == 0.0);
    /* ADD: hard iff the body accelerates along the deflection */
    assert_true(step_ideal(mrs_controller_add, 2.0, 0, 0, 0.05).i_cmd[0] == 1.4);
    assert_true(step_ideal(mrs_controller_add, -2.0, 0, 0, 0.05).i_cmd[0] == 0.0);
    assert_true(step_ideal(mrs_controller_passive, 5, 1, 1, 1).i_cmd[0] == 0.36);
}

/* ---- closed loop ------------------------------------------------------------------ */

static void short_hold(mrs_control_scenario *sc, double T)
{
    mrs_control_scenario_default(sc);
    sc->duration = T;
    sc->sim.settle_time = 2.0;
}

static void test_loop_passive_equals_open_loop(void **state)
{
    (void)state;
    /* a constant current through the loop is the simulator's own run */
    mrs_params p;
    mrs_params_default(&p);
    mrs_control_scenario sc;
    short_hold(&sc, 4.0);
    mrs_controller_config cc;
    mrs_controller_config_default(&cc);
    cc.i_passive = 0.5;
    mrs_control_loop_options lo;
    mrs_control_loop_options_default(&lo);
    lo.running_window = 1.0;
    mrs_control_run_result r;
    mrs_error e;
    assert_int_equal(mrs_control_run(&p, &sc, mrs_controller_passive, &cc, &lo, &r, &e), MRS_OK);
    mrs_sim_config c = sc.sim;
    c.t_hold = sc.duration - c.t_hold_ramp;
    c.current_mean = 0.5;
    c.current_std = 0.0;
    c.record_truth = 1;
    mrs_recording *ref = NULL;
    assert_int_equal(mrs_sim_run(&p, &c, NULL, &ref, NULL, &e), MRS_OK);
    const size_t n = mrs_recording_length(ref);
    assert_int_equal(mrs_recording_length(r.rec), n);
    const char *names[4] = {"a_sf", "z_sa_fr", "F_sa_fl", "z_r_fl"};
    for (int k = 0; k < 4; k++) {
        const double *a = mrs_recording_get(r.rec, names[k]), *b = mrs_recording_get(ref, names[k]);
        assert_non_null(a);
        assert_non_null(b);
        double emax = 0.0, bmax = 0.0;
        for (size_t i = 0; i < n; i++) {
            emax = fmax(emax, fabs(a[i] - b[i]));
            bmax = fmax(bmax, fabs(b[i]));
        }
        if (!(emax <= 1e-9 * bmax))
            fail_msg("%s: loop vs open loop differ by %g (of %g)", names[k], emax, bmax);
    }
    /* metrics: the commanded current, the 12 Hz component present, no requests */
    assert_true(r.metrics.i_min == 0.5 && r.metrics.i_max == 0.5);
    assert_true(r.metrics.harmonic_a_sf > 0.1);
    assert_int_equal(r.metrics.energy_requests, 0);
    mrs_recording_destroy(ref);
    mrs_control_run_result_free(&r);
}

static void test_loop_semiactive_never_violated(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_control_scenario sc;
    short_hold(&sc, 6.0);
    sc.kind = MRS_SCENARIO_RANDOM;
    mrs_controller_config cc;
    mrs_controller_config_default(&cc);
    cc.i_min = 0.05;
    mrs_control_loop_options lo;
    mrs_control_loop_options_default(&lo);
    lo.running_window = 1.0;
    mrs_control_run_result r;
    mrs_error e;
    assert_int_equal(mrs_control_run(&p, &sc, mrs_controller_skyhook, &cc, &lo, &r, &e), MRS_OK);
    assert_true(r.metrics.energy_requests > 100); /* it did ask for impossible forces ... */
    assert_int_equal(r.metrics.energy_violations, 0); /* ... and got the minimum */
    const double *ic = mrs_recording_get(r.rec, "i_cmd_fr"), *ia = mrs_recording_get(r.rec, "i_fr");
    for (size_t i = 0; i < mrs_recording_length(r.rec); i++) {
        assert_true(ic[i] >= 0.05 && ic[i] <= 1.4);
        assert_true(ia[i] >= 0.0 && ia[i] <= 1.4);
    }
    assert_true(isnan(r.metrics.harmonic_a_sf)); /* no fundamental on a random road */
    mrs_control_run_result_free(&r);
}

/* ---- bad input --------------------------------------------------------------------- */

static void test_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    mrs_controller_config cc;
    mrs_controller_config_default(&cc);
    assert_null(mrs_controller_lookup("lqr"));
    assert_string_equal(mrs_controller_type_name(mrs_controller_lookup("add")), "add");
    /* FxLMS without models, or with models at another rate */
    assert_null(mrs_controller_create(mrs_controller_fxlms, &cc, &e));
    assert_non_null(strstr(e.msg, "empty"));
    model_config(&cc, 0, 0.0);
    cc.path[1].fs = 1000.0;
    assert_null(mrs_controller_create(mrs_controller_fxlms_broadband, &cc, &e));
    assert_non_null(strstr(e.msg, "path l is at 1000 Hz"));
    /* fields out of range name themselves */
    mrs_controller_config_default(&cc);
    cc.mu = 2.0;
    assert_null(mrs_controller_create(mrs_controller_passive, &cc, &e));
    assert_non_null(strstr(e.msg, "mu"));
    mrs_controller_config_default(&cc);
    cc.i_max = 3.0;
    assert_null(mrs_controller_create(mrs_controller_passive, &cc, &e));
    assert_non_null(strstr(e.msg, "i_max"));
    /* a non-finite input: MRS_ENUMERIC, the minimum current */
    mrs_controller_config_default(&cc);
    mrs_controller *c = mrs_controller_create(mrs_controller_skyhook_onoff, &cc, &e);
    assert_non_null(c);
    mrs_control_input in;
    memset(&in, 0, sizeof in);
    in.a_sf = NAN;
    mrs_control_output out;
    assert_int_equal(mrs_controller_step(c, &in, &out), MRS_ENUMERIC);
    assert_true(out.i_cmd[0] == 0.0 && out.i_cmd[1] == 0.0);
    mrs_controller_destroy(c);
    mrs_controller_destroy(NULL);
    /* loop: a plant rate that is no multiple of the controller's */
    mrs_params p;
    mrs_params_default(&p);
    mrs_control_scenario sc;
    short_hold(&sc, 5.0);
    cc.fs = 300.0;
    mrs_control_run_result r;
    assert_int_equal(mrs_control_run(&p, &sc, mrs_controller_passive, &cc, NULL, &r, &e),
                     MRS_EINVAL);
    assert_non_null(strstr(e.msg, "whole multiple"));
    cc.fs = 500.0;
    sc.duration = 0.5;
    assert_int_equal(mrs_control_run(&p, &sc, mrs_controller_passive, &cc, NULL, &r, &e),
                     MRS_EINVAL);
    assert_int_equal(mrs_control_run(NULL, &sc, mrs_controller_passive, &cc, NULL, &r, &e),
                     MRS_EINVAL);
    mrs_scenario_kind k;
    assert_int_equal(mrs_scenario_parse("random", &k, &e), MRS_OK);
    assert_int_equal(k, MRS_SCENARIO_RANDOM);
    assert_int_equal(mrs_scenario_parse("bumpy", &k, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "'bumpy'"));
}


/* Real-time safe: after create, a step (and a reset) allocates nothing — every
 * type runs 2000 steps with every allocation failing, and gives the same
 * commands as with a working allocator. */
static void test_step_allocates_nothing(void **state)
{
    (void)state;
    mrs_controller_config cc;
    model_config(&cc, 0, 1e-4);
    cc.active = 0;
    mrs_params_default(&cc.params);
    cc.F_max = 3000.0;
    for (size_t t = 0; t < mrs_controller_type_count(); t++) {
        const mrs_controller_type *type = mrs_controller_type_at(t);
        mrs_error e;
        mrs_controller *c[2] = {mrs_controller_create(type, &cc, &e),
                                mrs_controller_create(type, &cc, &e)};
        if (!c[0] || !c[1])
            fail_msg("%s: %s", mrs_controller_type_name(type), e.msg);
        static double cmd[2000][2];
        int differ = 0, moved = 0;
        for (int pass = 0; pass < 2; pass++) {
            if (pass == 1)
                fail_alloc_begin(0, FAIL_FROM);
            mrs_controller_reset(c[pass]);
            for (int i = 0; i < 2000; i++) {
                const double tt = i / 500.0, w = 2.0 * MRS_PI * 12.0;
                mrs_control_input in;
                memset(&in, 0, sizeof in);
                in.t = tt;
                in.a_sf = 2.0 * sin(w * tt);
                in.z_sa[0] = 0.01 * sin(w * tt + 0.4);
                in.z_sa[1] = 0.01 * sin(w * tt + 0.5);
                in.z_r[0] = in.z_r[1] = 0.003 * sin(w * tt);
                in.f_exc[0] = in.f_exc[1] = 12.0;
                mrs_control_output out;
                assert_int_equal(mrs_controller_step(c[pass], &in, &out), MRS_OK);
                for (int b = 0; b < 2; b++) {
                    if (pass)
                        differ |= cmd[i][b] != out.i_cmd[b];
                    else
                        cmd[i][b] = out.i_cmd[b];
                    moved |= out.i_cmd[b] != cmd[0][b];
                }
            }
            if (pass == 1)
                assert_int_equal(fail_alloc_calls(), 0);
            fail_alloc_end();
        }
        if (differ)
            fail_msg("%s: the commands differ without an allocator", mrs_controller_type_name(type));
        /* every law but the constant current did command something */
        assert_true(moved == (type != mrs_controller_passive));
        mrs_controller_destroy(c[0]);
        mrs_controller_destroy(c[1]);
    }
}

static void test_allocation_failures(void **state)
{
    (void)state;
    mrs_controller_config cc;
    model_config(&cc, 0, 0.0);
    /* every allocation of the FxLMS create fails in turn: MRS_ENOMEM, nothing
     * leaked, whether or not an error record is passed */
    for (long n = 0;; n++) {
        mrs_error e;
        fail_alloc_begin(n, FAIL_ONCE);
        mrs_controller *c =
            mrs_controller_create(mrs_controller_fxlms_broadband, &cc, n % 2 ? &e : NULL);
        const int injected = fail_alloc_end();
        if (!injected) {
            assert_non_null(c);
            mrs_controller_destroy(c);
            break;
        }
        assert_null(c);
        if (n % 2)
            assert_int_equal(e.code, MRS_ENOMEM);
        assert_int_equal(fail_alloc_live(), 0);
    }
}


/* ---- the study (control_study.h) ----------------------------------------------- */

/* The linearised car's paths as a measured frf.csv would carry them: 0.25 Hz
 * bins over 0.5-50 Hz, coherence 1. */
static void write_linear_frf(const char *path)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_linear_model lm;
    mrs_error e;
    assert_int_equal(mrs_linearize_force_paths(&p, NULL, &lm, &e), MRS_OK);
    enum { NF = 199 };
    mrs_frf *t = NULL;
    assert_int_equal(mrs_frf_alloc(2, 1, NF, &t, &e), MRS_OK);
    double f[NF], hr[2 * NF], hi[2 * NF];
    for (size_t k = 0; k < NF; k++)
        f[k] = 0.5 + 0.25 * (double)k;
    assert_int_equal(mrs_linear_model_frf(&lm, f, NF, hr, hi, &e), MRS_OK);
    for (size_t k = 0; k < NF; k++) {
        t->f[k] = f[k];
        t->coherence[k] = 1.0;
        for (size_t b = 0; b < 2; b++)
            t->H[mrs_frf_index(t, 0, b, k)] = hr[2 * k + b] + I * hi[2 * k + b];
    }
    assert_int_equal(mrs_frf_set_input(t, 0, "F_mr_fr", "N", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_input(t, 1, "F_mr_fl", "N", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_output(t, 0, "a_sf", "m/s^2", &e), MRS_OK);
    assert_int_equal(mrs_frf_write(t, path, &e), MRS_OK);
    mrs_frf_free(t);
}

static const mrs_control_entry *entry(const mrs_control_study_result *r, const char *name)
{
    for (size_t k = 0; k < r->n_entries; k++)
        if (!strcmp(r->entries[k].name, name))
            return &r->entries[k];
    fail_msg("no entry %s", name);
    return NULL;
}

static void rm_rf(const char *dir)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void study_options(mrs_control_study_options *o, const char *frf)
{
    mrs_control_study_options_default(o);
    o->frf_path = frf;
    o->controllers = "passive,skyhook,fxlms";
    o->scenario.duration = 8.0;
    o->scenario.sim.settle_time = 2.0;
    o->passive_step = 0.7;
    o->linear_duration = 20.0;
}

/* A study's set-up: a fresh folder dir (64 bytes, "/tmp/...XXXXXX") with
 * the linearised car's FRF in frf (128 bytes), the default parameters and
 * the short options above. */
static void study_setup(char *dir, char *frf, mrs_params *p, mrs_control_study_options *o)
{
    assert_non_null(mkdtemp(dir));
    snprintf(frf, 128, "%.63s/frf.csv", dir);
    write_linear_frf(frf);
    mrs_params_default(p);
    study_options(o, frf);
}

static void test_study_from_frf(void **state)
{
    (void)state;
    char dir[64] = "/tmp/mrs_test_control_XXXXXX", frf[128], path[160];
    mrs_params p;
    mrs_control_study_options o;
    study_setup(dir, frf, &p, &o);
    mrs_control_study_result *r = NULL;
    mrs_error e;
    if (mrs_control_study_run(&p, &o, dir, &r, &e) != MRS_OK)
        fail_msg("%s", e.msg);
    /* the models of an exact FRF match the linearised car they came from
     * (within the order criterion's 20 deg / 2 dB; the fit itself is spath's test) */
    for (int b = 0; b < 2; b++) {
        assert_true(r->models[b].kind == MRS_SPATH_IIR && r->models[b].fs == 500.0);
        assert_true(fabs(r->vs_linear[b].max_phase_error_deg) < 20.0);
    }
    assert_true(fabs(r->f0_hz - 11.9) < 0.2);
    /* the passive sweep: 0, 0.7, 1.4 A and its best is its minimum */
    assert_int_equal(r->n_passive, 3);
    for (size_t k = 0; k < r->n_passive; k++) {
        assert_true(fabs(r->passive_current[k] - 0.7 * (double)k) < 1e-12);
        assert_true(r->passive_rms_wk[r->passive_best] <= r->passive_rms_wk[k]);
        /* Wk attenuates everything above 8 Hz: the weighted RMS is the smaller */
        assert_true(r->passive_rms_wk[k] < r->passive_rms[k]);
    }
    const mrs_control_entry *best = entry(r, "passive_best");
    assert_true(best->metrics.rms_a_sf_wk == r->passive_rms_wk[r->passive_best]);
    assert_true(best->wk_vs_passive_db <= 0.0);
    /* the semi-active laws never ask the damper for energy it cannot give */
    const char *laws[] = {"skyhook", "fxlms", "fxlms_loaded", "fxlms_delayed"};
    for (int k = 0; k < 4; k++) {
        const mrs_control_entry *x = entry(r, laws[k]);
        assert_int_equal(x->metrics.energy_violations, 0);
        assert_true(isfinite(x->metrics.rms_a_sf_wk) && x->metrics.rms_a_sf_wk > 0.0);
        assert_true(x->metrics.i_min >= 0.0 && x->metrics.i_max <= 1.4);
    }
    assert_true(entry(r, "fxlms_loaded")->plant_m_s == 460.0);
    assert_true(entry(r, "passive_loaded")->plant_m_s == 460.0);
    assert_true(entry(r, "fxlms_loaded")->n_weights > 0);
    /* the 90 deg claim on the active linearised car: the exact model converges
     * by more than 20 dB; the model delayed past 120 deg does not */
    assert_int_equal(r->n_linear, 3);
    assert_string_equal(r->linear[0].name, "unloaded");
    assert_string_equal(r->linear[2].name, "delayed");
    assert_true(r->linear[0].converged && r->linear[0].attenuation_db < -20.0);
    assert_true(r->linear[1].converged && fabs(r->linear[1].model_phase_error_deg) < 90.0);
    assert_true(!r->linear[2].converged && fabs(r->linear[2].model_phase_error_deg) > 120.0);
    /* the written files: each run's recording is a SPEC §11 recording at 2 kHz */
    snprintf(path, sizeof path, "%s/fxlms/recording.mat", dir);
    mrs_recording *rec = NULL;
    assert_int_equal(mrs_recording_read(path, NULL, &rec, &e), MRS_OK);
    assert_true(mrs_recording_fs(rec) == 2000.0);
    assert_int_equal(mrs_recording_length(rec), 16000);
    assert_non_null(mrs_recording_get(rec, "a_sf"));
    assert_non_null(mrs_recording_get(rec, "F_des_fr"));
    assert_non_null(mrs_recording_get(rec, "i_cmd_fl"));
    mrs_recording_destroy(rec);
    snprintf(path, sizeof path, "%s/passive_best/recording.mat", dir);
    assert_int_equal(mrs_recording_read(path, NULL, &rec, &e), MRS_OK);
    assert_null(mrs_recording_get(rec, "F_des_fr")); /* no force asked: left out */
    mrs_recording_destroy(rec);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.figures = 0;
    assert_int_equal(mrs_control_study_write(r, dir, &oo, &e), MRS_OK);
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    static char buf[1 << 20];
    const size_t nread = fread(buf, 1, sizeof buf - 1, fp);
    fclose(fp);
    buf[nread] = 0;
    cJSON *j = cJSON_Parse(buf);
    assert_non_null(j);
    const cJSON *c = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "controllers"), "fxlms");
    assert_non_null(c);
    assert_true(cJSON_GetObjectItem(c, "rms_a_sf_wk")->valuedouble ==
                entry(r, "fxlms")->metrics.rms_a_sf_wk);
    assert_non_null(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "linear_car"), "delayed"));
    assert_true(cJSON_IsArray(cJSON_GetObjectItem(j, "verdict")));
    cJSON_Delete(j);
    snprintf(path, sizeof path, "%s/spath/spath.json", dir);
    assert_int_equal(access(path, R_OK), 0);
    mrs_control_study_result_free(r);
    mrs_control_study_result_free(NULL);
    rm_rf(dir);
}

/* The study's runs on both cores give what one core gives, to the bit,
 * in the same order. */
static void test_study_parallel_equal(void **state)
{
    (void)state;
    char dir[2][64] = {"/tmp/mrs_test_control_XXXXXX", "/tmp/mrs_test_control_XXXXXX"};
    char frf[2][128];
    mrs_control_study_result *r[2] = {NULL, NULL};
    for (int k = 0; k < 2; k++) {
        mrs_params p;
        mrs_control_study_options o;
        study_setup(dir[k], frf[k], &p, &o);
        o.controllers = "passive,skyhook,groundhook,fxlms";
        mrs_set_single_thread(k == 0);
        mrs_error e;
        if (mrs_control_study_run(&p, &o, dir[k], &r[k], &e) != MRS_OK)
            fail_msg("%s", e.msg);
    }
    mrs_set_single_thread(0);
    assert_int_equal(r[0]->n_passive, r[1]->n_passive);
    assert_int_equal(r[0]->passive_best, r[1]->passive_best);
    assert_memory_equal(r[0]->passive_rms_wk, r[1]->passive_rms_wk,
                        r[0]->n_passive * sizeof(double));
    assert_memory_equal(r[0]->passive_harmonic, r[1]->passive_harmonic,
                        r[0]->n_passive * sizeof(double));
    assert_int_equal(r[0]->n_entries, r[1]->n_entries);
    assert_true(r[0]->n_entries >= 6); /* passive_best, 3 laws, 3 robustness runs */
    for (size_t k = 0; k < r[0]->n_entries; k++) {
        const mrs_control_entry *a = &r[0]->entries[k], *b = &r[1]->entries[k];
        assert_string_equal(a->name, b->name);
        assert_memory_equal(&a->metrics, &b->metrics, sizeof a->metrics);
        assert_memory_equal(&a->wk_vs_passive_db, &b->wk_vs_passive_db, sizeof(double));
        assert_int_equal(a->n_psd, b->n_psd);
        assert_memory_equal(a->psd, b->psd, a->n_psd * sizeof(double));
    }
    assert_true(entry(r[1], "fxlms_loaded")->wk_vs_passive_db ==
                20.0 * log10(entry(r[1], "fxlms_loaded")->metrics.rms_a_sf_wk /
                             entry(r[1], "passive_loaded")->metrics.rms_a_sf_wk));
    for (int k = 0; k < 2; k++) {
        mrs_control_study_result_free(r[k]);
        rm_rf(dir[k]);
    }
}

/* Progress from the runs on both cores: never two callbacks at once, the
 * fraction never falling, and a stop asked for during the laws ends the
 * study with MRS_EINTERRUPTED and nothing leaked (ASan build); a stop asked
 * for in the first sweep run ends that run where it is. */
typedef struct stop_probe {
    atomic_int inside, overlaps, calls;
    double last;
    int falls;
    const char *stop_stage;
} stop_probe;

static int stop_at(const mrs_progress_info *info, void *user)
{
    stop_probe *sp = user;
    if (atomic_fetch_add(&sp->inside, 1) != 0)
        atomic_fetch_add(&sp->overlaps, 1);
    atomic_fetch_add(&sp->calls, 1);
    const int grew = info->fraction > sp->last;
    if (info->fraction < sp->last)
        sp->falls++;
    sp->last = info->fraction;
    /* a long stay where a sweep run has just ended (a run takes about as
     * long), so that the other core's report would come in meanwhile */
    if (grew && strstr(info->stage, "passive sweep"))
        nanosleep(&(struct timespec){0, 100000000}, NULL);
    const int stop = strstr(info->stage, sp->stop_stage) != NULL;
    atomic_fetch_sub(&sp->inside, 1);
    return stop;
}

static void test_study_progress_stop(void **state)
{
    (void)state;
    char dir[64] = "/tmp/mrs_test_control_XXXXXX", frf[128];
    mrs_params p;
    mrs_control_study_options o;
    study_setup(dir, frf, &p, &o);
    o.controllers = "passive,skyhook,groundhook,add,fxlms";
    o.passive_step = 0.2; /* 8 passive runs: both cores report */
    stop_probe sp;
    memset(&sp, 0, sizeof sp);
    sp.stop_stage = "laws";
    o.progress.fn = stop_at;
    o.progress.user = &sp;
    mrs_control_study_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINTERRUPTED);
    assert_null(r);
    assert_non_null(strstr(e.msg, "interrupted"));
    assert_true(atomic_load(&sp.calls) > 8);
    assert_int_equal(atomic_load(&sp.overlaps), 0);
    assert_int_equal(sp.falls, 0);
    memset(&sp, 0, sizeof sp);
    sp.stop_stage = "passive sweep";
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINTERRUPTED);
    assert_null(r);
    if (!strstr(e.msg, "interrupted at t ="))
        fail_msg("the stop was not seen inside the run: '%s'", e.msg);
    rm_rf(dir);
}

static void test_study_bad_input(void **state)
{
    (void)state;
    char dir[64] = "/tmp/mrs_test_control_XXXXXX", frf[128];
    assert_non_null(mkdtemp(dir));
    mrs_params p;
    mrs_params_default(&p);
    mrs_control_study_options o;
    mrs_control_study_result *r = NULL;
    mrs_error e;
    study_options(&o, "/nonexistent/frf.csv");
    assert_int_not_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_OK);
    assert_null(r);
    assert_non_null(strstr(e.msg, "/nonexistent/frf.csv"));
    snprintf(frf, sizeof frf, "%s/frf.csv", dir);
    write_linear_frf(frf);
    study_options(&o, frf);
    o.controllers = "passive,lqr";
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "'lqr'"));
    study_options(&o, frf);
    o.record_fs = 3000.0;
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "record_fs"));
    study_options(&o, frf);
    o.passive_step = 0.0;
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINVAL);
    study_options(&o, frf);
    o.loaded_mass = NAN;
    assert_int_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_control_study_run(NULL, &o, dir, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_control_study_run(&p, &o, dir, NULL, &e), MRS_EINVAL);
    /* an FRF whose bins are all invalid: refused, naming the models' step */
    mrs_frf *t = NULL;
    assert_int_equal(mrs_frf_read(frf, &t, &e), MRS_OK);
    memset(t->valid, 0, t->nf);
    assert_int_equal(mrs_frf_write(t, frf, &e), MRS_OK);
    mrs_frf_free(t);
    study_options(&o, frf);
    assert_int_not_equal(mrs_control_study_run(&p, &o, dir, &r, &e), MRS_OK);
    assert_null(r);
    if (!strstr(e.msg, "path models"))
        fail_msg("%s", e.msg);
    rm_rf(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_wk_formula),
        cmocka_unit_test(test_semiactive_constraint),
        cmocka_unit_test(test_fxlms_active_optimum),
        cmocka_unit_test(test_fxlms_single_actuator_optimum),
        cmocka_unit_test(test_fxlms_90_degree_condition),
        cmocka_unit_test(test_fxlms_broadband_active),
        cmocka_unit_test(test_classical_signs),
        cmocka_unit_test(test_loop_passive_equals_open_loop),
        cmocka_unit_test(test_loop_semiactive_never_violated),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_step_allocates_nothing),
        cmocka_unit_test(test_study_from_frf),
        cmocka_unit_test(test_study_parallel_equal),
        cmocka_unit_test(test_study_progress_stop),
        cmocka_unit_test(test_study_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
