/* Tests of the sim module: integrators, protocol, currents, settling,
 * sensors, errors, the configuration in a recording's metadata and back
 * (SPEC §3.7, §3.10, §4, §11). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"
#include "mrsusp/sim.h"

#include "fail_alloc.h"
#include "sim/bw_flow.h"
#include "sim/sim_internal.h"

/* Relative RMS error of a against the reference b, relative to the RMS of
 * b's fluctuation (mean removed: the static load must not hide errors). */
static double rel_rms(const double *a, const double *b, size_t n)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m += b[i];
    m /= (double)n;
    double e = 0.0, r = 0.0;
    for (size_t i = 0; i < n; i++) {
        e += (a[i] - b[i]) * (a[i] - b[i]);
        r += (b[i] - m) * (b[i] - m);
    }
    return sqrt(e / r);
}

static void short_hold(mrs_sim_config *c, double t_hold, double settle)
{
    mrs_sim_config_default(c);
    c->protocol = MRS_PROTOCOL_HOLD;
    c->t_hold = t_hold;
    c->settle_time = settle;
}

static mrs_recording *run_ok(const mrs_params *p, const mrs_sim_config *c, mrs_sim_report *rep)
{
    mrs_error e;
    mrs_recording *r = NULL;
    mrs_status st = mrs_sim_run(p, c, NULL, &r, rep, &e);
    if (st != MRS_OK)
        fail_msg("mrs_sim_run: %s", e.msg);
    assert_non_null(r);
    return r;
}

/* The recording's channels, written together at every sample, start at
 * distinct offsets in their pages (run.c, make_recording): at one offset
 * their stores alias, 12 % of the stepping. */
static void test_channel_layout(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.1);
    c.record_truth = 1;
    mrs_recording *r = run_ok(&p, &c, NULL);
    const size_t nc = mrs_recording_channel_count(r);
    assert_true(nc >= 14);
    for (size_t a = 0; a < nc; a++)
        for (size_t b = a + 1; b < nc; b++) {
            const uintptr_t pa = (uintptr_t)mrs_recording_channel_data_const(r, a);
            const uintptr_t pb = (uintptr_t)mrs_recording_channel_data_const(r, b);
            if (pa % 4096 == pb % 4096)
                fail_msg("channels %zu and %zu start at the same page offset %zu", a, b,
                         (size_t)(pa % 4096));
        }
    mrs_recording_destroy(r);
}

static void test_fast_vs_rkf45(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 3.0, 2.0); /* random current config 2 (default) */
    c.integrator = mrs_integrator_rkf45;
    c.rtol = 1e-10;
    c.atol = 1e-10;
    mrs_recording *ref = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    mrs_recording *fast = run_ok(&p, &c, NULL);
    size_t n = mrs_recording_length(ref);
    assert_int_equal(n, mrs_recording_length(fast));
    const char *chs[] = {"a_sf", "F_sa_fr", "F_sa_fl"};
    for (int k = 0; k < 3; k++) {
        double e = rel_rms(mrs_recording_get(fast, chs[k]), mrs_recording_get(ref, chs[k]), n);
        print_message("fast vs rkf45(1e-10) %s: relative RMS %.3e\n", chs[k], e);
        assert_true(e < 1e-4);
        assert_true(e > 0.0); /* really two different integrations */
    }
    mrs_recording_destroy(ref);
    mrs_recording_destroy(fast);
}

/* The fast integrator at the paper's highest current configuration (4:
 * 0.78 / 0.32 A, the stiffest hysteresis), and the classical RK4 ("rk4", the
 * fast integrator before issue 11) against the same reference: both within
 * the target, the fast one closer. */
static void test_fast_config4_and_rk4(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 3.0, 2.0);
    mrs_error e;
    assert_int_equal(mrs_sim_config_paper_currents(&c, 4, &e), MRS_OK);
    c.integrator = mrs_integrator_rkf45;
    c.rtol = 1e-10;
    c.atol = 1e-10;
    mrs_recording *ref = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    mrs_sim_report rf, rk;
    mrs_recording *fast = run_ok(&p, &c, &rf);
    c.integrator = mrs_integrator_lookup("rk4");
    assert_non_null(c.integrator);
    assert_ptr_not_equal(c.integrator, mrs_integrator_fast);
    assert_string_equal(mrs_integrator_name(c.integrator), "rk4");
    mrs_recording *rk4 = run_ok(&p, &c, &rk);
    assert_string_equal(mrs_recording_meta(rk4, "integrator"), "rk4");
    size_t n = mrs_recording_length(ref);
    /* one evaluation per step against four (the fast one's first three steps
     * after settling are RK4 start-up steps) */
    assert_int_equal(rf.steps, n - 1);
    assert_int_equal(rf.rhs_evals, n - 1 + 3 * 3);
    assert_int_equal(rk.rhs_evals, 4 * (n - 1));
    const char *chs[] = {"a_sf", "F_sa_fr", "F_sa_fl"};
    for (int k = 0; k < 3; k++) {
        const double *r = mrs_recording_get(ref, chs[k]);
        double ef = rel_rms(mrs_recording_get(fast, chs[k]), r, n);
        double er = rel_rms(mrs_recording_get(rk4, chs[k]), r, n);
        print_message("config 4 vs rkf45(1e-10) %s: fast %.3e, rk4 %.3e\n", chs[k], ef, er);
        assert_true(ef < 1e-4);
        assert_true(er < 1e-4);
        assert_true(ef > 0.0);
    }
    mrs_recording_destroy(ref);
    mrs_recording_destroy(fast);
    mrs_recording_destroy(rk4);
}

/* Dampers three times as strong (γ × 3): the hysteretic stiffness is beyond
 * what an AB4 step takes accurately at the larger currents (ω h > 0.2), so
 * those steps are RK4 with exact hysteresis; still within the target
 * against rkf45, and closer than the classical RK4. Far stronger (γ × 3e8)
 * is refused with the component, not integrated into bounded nonsense. */
static void test_fast_stiff_dampers(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    for (int k = 0; k < 4; k++)
        p.bw_gamma[k] *= 3.0;
    mrs_sim_config c;
    short_hold(&c, 2.0, 1.0);
    mrs_error e;
    assert_int_equal(mrs_sim_config_paper_currents(&c, 4, &e), MRS_OK);
    c.integrator = mrs_integrator_rkf45;
    c.rtol = 1e-10;
    c.atol = 1e-10;
    mrs_recording *ref = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    mrs_sim_report rep;
    mrs_recording *fast = run_ok(&p, &c, &rep);
    c.integrator = mrs_integrator_lookup("rk4");
    mrs_recording *rk4 = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    size_t n = mrs_recording_length(ref);
    print_message("gamma x 3: %lu evaluations for %lu steps\n", rep.rhs_evals, rep.steps);
    assert_true(rep.rhs_evals > rep.steps + 9 + 100); /* RK4 steps beyond the start-up */
    assert_true(rep.rhs_evals < 4 * rep.steps);       /* and AB4 steps */
    const char *chs[] = {"a_sf", "F_sa_fr", "F_sa_fl"};
    for (int k = 0; k < 3; k++) {
        const double *r = mrs_recording_get(ref, chs[k]);
        double ef = rel_rms(mrs_recording_get(fast, chs[k]), r, n);
        double er = rel_rms(mrs_recording_get(rk4, chs[k]), r, n);
        print_message("gamma x 3 vs rkf45(1e-10) %s: fast %.3e, rk4 %.3e\n", chs[k], ef, er);
        assert_true(ef < 1e-4);
        assert_true(ef < er);
    }
    mrs_recording_destroy(ref);
    mrs_recording_destroy(fast);
    mrs_recording_destroy(rk4);
    for (int k = 0; k < 4; k++)
        p.bw_gamma[k] *= 1e8;
    mrs_recording *r = NULL;
    assert_int_equal(mrs_sim_run(&p, &c, NULL, &r, NULL, &e), MRS_ENUMERIC);
    assert_null(r);
    print_message("gamma x 3e8: %s\n", e.msg);
    assert_non_null(strstr(e.msg, "state component p_sa"));
    assert_non_null(strstr(e.msg, "fast_max_step"));
}

/* The bound of the hysteretic stiffness (mrs_sim_hyst_bound) with which the
 * fast integrator skips its per-step test: above |γ(i) λ(i)| kh at every
 * current in [0, i_max] (sampled finely), within 3 % of its maximum, below
 * AB4's limit (ω h)² = 0.04 at 1e-4 s with Table 1 (the test skipped) and
 * above it with γ × 3 (the test made: test_fast_stiff_dampers). */
static void test_hyst_bound(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    for (int pass = 0; pass < 2; pass++) {
        const double a = 2.0 * p.bw_eps - 1.0, bound = mrs_sim_hyst_bound(&p);
        double worst = 0.0;
        for (int k = 0; k < 4; k++) {
            const double gz = p.g_z[k < 2 ? MRS_FRONT : MRS_REAR];
            const double kh = p.bw_s * (1.0 + fmax(a, 0.0)) * gz * gz / p.m_u[k];
            for (int j = 0; j <= 100000; j++) {
                const double i = p.i_max * j / 100000.0;
                const double gl = mrs_poly3(p.bw_gamma, i) * mrs_poly3(p.bw_lambda, i);
                worst = fmax(worst, fabs(gl) * kh);
            }
        }
        print_message("hysteretic stiffness bound %s: %.6g, sampled maximum %.6g, (omega h)^2 "
                      "%.4f at 1e-4 s\n",
                      pass ? "gamma x 3" : "Table 1", bound, worst, bound * 1e-8);
        assert_true(bound >= worst);
        assert_true(bound <= 1.03 * worst);
        if (pass == 0)
            assert_true(bound * 1e-8 <= 0.04);
        else
            assert_true(bound * 1e-8 > 0.04);
        for (int k = 0; k < 4; k++)
            p.bw_gamma[k] *= 3.0;
    }
}

/* A Bouc–Wen exponent other than 2 has no closed-form flow: the fast
 * integrator is then the classical RK4, bit for bit. */
static void test_fast_other_exponent(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    p.bw_n = 1.0;
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.5);
    c.integrator = mrs_integrator_fast;
    mrs_recording *fast = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_lookup("rk4");
    mrs_recording *rk4 = run_ok(&p, &c, NULL);
    size_t n = mrs_recording_length(fast);
    for (size_t k = 0; k < mrs_recording_channel_count(fast); k++)
        assert_memory_equal(mrs_recording_channel_data_const(fast, k),
                            mrs_recording_channel_data_const(rk4, k), n * sizeof(double));
    mrs_recording_destroy(fast);
    mrs_recording_destroy(rk4);
}

/* The fast integrator's flow of the hysteretic state (bw_flow.h) against its
 * definition, mrs_bouc_wen_advance_n2, on a grid that covers saturation from
 * inside and outside |p| = 1, reversals with and without crossing zero,
 * |θ| beyond the fast path's range and both signs of a = 2ε − 1. */
static void test_bw_flow(void **state)
{
    (void)state;
    const double as[] = {8.6, 0.5, 0.0, -0.3};
    double worst = 0.0;
    size_t n = 0;
    for (size_t ia = 0; ia < sizeof as / sizeof as[0]; ia++) {
        const double a = as[ia], r = a > 0.0 ? sqrt(a) : 0.0;
        for (int ip = -60; ip <= 60; ip++) {
            const double p = ip / 40.0; /* -1.5 .. 1.5 */
            for (int it = -200; it <= 200; it++) {
                const double th = 1.5 * it / 200.0 * fabs(it / 200.0); /* denser near 0 */
                const double want = mrs_bouc_wen_advance_n2(p, th, a);
                const double got = mrs_sim_bw_flow(p, th, a, r);
                if (isnan(want)) { /* finite-time blow-up (a < 0 only) */
                    assert_true(isnan(got));
                    continue;
                }
                /* near a zero crossing both forms cancel (atan(r p) + r θ,
                 * r p + tan(r θ)): the scale of the rounding is p's */
                const double d = fabs(got - want) / fmax(fmax(fabs(want), fabs(p)), 1e-3);
                if (d > worst)
                    worst = d;
                n++;
            }
        }
    }
    print_message("bw flow vs mrs_bouc_wen_advance_n2: %zu points, max difference %.2e of "
                  "max(|p|, |p'|)\n",
                  n, worst);
    assert_true(worst < 4e-15);
    assert_true(mrs_sim_bw_flow(0.3, 0.0, 8.6, sqrt(8.6)) == 0.3);
}

/* At a low output rate the fast integrator subdivides (fast_max_step). */
static void test_fast_low_rate(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 2.0, 1.0);
    c.fs = 1000.0;
    c.integrator = mrs_integrator_rkf45;
    c.rtol = 1e-10;
    c.atol = 1e-10;
    mrs_recording *ref = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    mrs_sim_report rep;
    mrs_recording *fast = run_ok(&p, &c, &rep);
    size_t n = mrs_recording_length(ref);
    assert_int_equal(rep.steps, 10 * (n - 1)); /* 1e-3 s intervals, 1e-4 s steps */
    double e = rel_rms(mrs_recording_get(fast, "a_sf"), mrs_recording_get(ref, "a_sf"), n);
    print_message("fs = 1 kHz: fast vs rkf45(1e-10) a_sf relative RMS %.3e\n", e);
    assert_true(e < 1e-4);
    mrs_recording_destroy(ref);
    mrs_recording_destroy(fast);
}

/* The default fast settings at fs = 2 kHz (5 RK4 steps per sample, step
 * ≤ fast_max_step): no blow-up, the same accuracy against rkf45(1e-10). */
static void test_fast_2khz(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 2.0, 1.0);
    c.fs = 2000.0;
    c.integrator = mrs_integrator_rkf45;
    c.rtol = 1e-10;
    c.atol = 1e-10;
    mrs_recording *ref = run_ok(&p, &c, NULL);
    c.integrator = mrs_integrator_fast;
    mrs_sim_report rep;
    mrs_recording *fast = run_ok(&p, &c, &rep);
    size_t n = mrs_recording_length(ref);
    assert_int_equal(n, 4000);
    assert_int_equal(rep.steps, 5 * (n - 1)); /* 5e-4 s intervals, 1e-4 s steps */
    const char *chs[] = {"a_sf", "F_sa_fr", "F_sa_fl"};
    for (int k = 0; k < 3; k++) {
        double e = rel_rms(mrs_recording_get(fast, chs[k]), mrs_recording_get(ref, chs[k]), n);
        print_message("fs = 2 kHz: fast vs rkf45(1e-10) %s relative RMS %.3e\n", chs[k], e);
        assert_true(e < 1e-4);
        assert_true(e > 0.0);
    }
    mrs_recording_destroy(ref);
    mrs_recording_destroy(fast);
}

static void test_determinism(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.5);
    c.seed = 7;
    c.noise_accel = 0.01;
    mrs_recording *a = run_ok(&p, &c, NULL);
    mrs_recording *b = run_ok(&p, &c, NULL);
    c.seed = 8;
    mrs_recording *d = run_ok(&p, &c, NULL);
    size_t n = mrs_recording_length(a);
    assert_int_equal(mrs_recording_channel_count(a), mrs_recording_channel_count(b));
    for (size_t k = 0; k < mrs_recording_channel_count(a); k++) {
        assert_string_equal(mrs_recording_channel_name(a, k), mrs_recording_channel_name(b, k));
        assert_memory_equal(mrs_recording_channel_data_const(a, k),
                            mrs_recording_channel_data_const(b, k), n * sizeof(double));
    }
    assert_int_equal(mrs_recording_meta_count(a), mrs_recording_meta_count(b));
    for (size_t k = 0; k < mrs_recording_meta_count(a); k++)
        assert_string_equal(mrs_recording_meta_value(a, k), mrs_recording_meta_value(b, k));
    assert_true(memcmp(mrs_recording_get(a, "i_fr"), mrs_recording_get(d, "i_fr"),
                       n * sizeof(double)) != 0);
    assert_true(memcmp(mrs_recording_get(a, "a_sf"), mrs_recording_get(d, "a_sf"),
                       n * sizeof(double)) != 0);
    assert_string_equal(mrs_recording_meta(a, "seed"), "7");
    assert_string_equal(mrs_recording_meta(d, "seed"), "8");
    mrs_recording_destroy(a);
    mrs_recording_destroy(b);
    mrs_recording_destroy(d);
}

/* Fraction of the (mean-removed) variance at or below f_bw. */
static double fraction_below(const double *x, size_t n, double fs, double f_bw)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m += x[i];
    m /= (double)n;
    double *y = fftw_malloc(n * sizeof *y);
    fftw_complex *Y = fftw_malloc((n / 2 + 1) * sizeof *Y);
    fftw_plan pl = fftw_plan_dft_r2c_1d((int)n, y, Y, FFTW_ESTIMATE);
    for (size_t i = 0; i < n; i++)
        y[i] = x[i] - m;
    fftw_execute(pl);
    double lo = 0.0, all = 0.0;
    for (size_t k = 1; k <= n / 2; k++) {
        double pw = Y[k][0] * Y[k][0] + Y[k][1] * Y[k][1];
        all += pw;
        if ((double)k * fs / (double)n <= f_bw)
            lo += pw;
    }
    fftw_destroy_plan(pl);
    fftw_free(y);
    fftw_free(Y);
    return lo / all;
}

static void stats(const double *x, size_t n, double *mean, double *std)
{
    double s = 0.0, s2 = 0.0;
    for (size_t i = 0; i < n; i++)
        s += x[i];
    *mean = s / (double)n;
    for (size_t i = 0; i < n; i++)
        s2 += (x[i] - *mean) * (x[i] - *mean);
    *std = sqrt(s2 / (double)n);
}

static void check_current(double mean, double std, unsigned long seed)
{
    const size_t n = 200000;
    const double fs = 10000.0;
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
    size_t cl = 0;
    mrs_error e;
    assert_int_equal(mrs_sim_random_current(x, n, fs, mean, std, 25.0, 1.4, seed, 0, &cl, &e),
                     MRS_OK);
    assert_int_equal(mrs_sim_random_current(y, n, fs, mean, std, 25.0, 1.4, seed, 1, NULL, &e),
                     MRS_OK);
    double m, s;
    stats(x, n, &m, &s);
    assert_true(fabs(m - mean) <= 0.02 * mean);
    assert_true(fabs(s - std) <= 0.02 * std);
    size_t cl2 = 0;
    for (size_t i = 0; i < n; i++) {
        assert_true(x[i] >= 0.0 && x[i] <= 1.4);
        cl2 += (x[i] == 0.0 || x[i] == 1.4);
    }
    assert_int_equal(cl, cl2);
    double fb = fraction_below(x, n, fs, 25.0);
    assert_true(fb >= 0.95);
    /* right and left are independent realisations */
    double my, sy, c = 0.0;
    stats(y, n, &my, &sy);
    for (size_t i = 0; i < n; i++)
        c += (x[i] - m) * (y[i] - my);
    c /= (double)n * s * sy;
    print_message("current %.2f/%.2f: mean %.4f std %.4f, %.4f of variance <= 25 Hz, %zu clamped, "
                  "r/l correlation %.3f\n",
                  mean, std, m, s, fb, cl, c);
    assert_true(fabs(c) < 0.2);
    free(x);
    free(y);
}

static void test_current_signals(void **state)
{
    (void)state;
    check_current(0.36, 0.15, 1);
    /* mrs_sim_run's i_fr / i_fl are streams 0 / 1 of the seed; the batch
     * generator gives the same as one stream at a time */
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.1);
    c.seed = 3;
    mrs_recording *r = run_ok(&p, &c, NULL);
    size_t n = mrs_recording_length(r);
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
    double *const ab[2] = {a, b};
    mrs_error e;
    assert_int_equal(mrs_sim_random_currents(ab, 2, n, c.fs, c.current_mean, c.current_std,
                                             c.current_bandwidth, p.i_max, 3, 0, NULL, &e),
                     MRS_OK);
    assert_memory_equal(a, mrs_recording_get(r, "i_fr"), n * sizeof *a);
    assert_memory_equal(b, mrs_recording_get(r, "i_fl"), n * sizeof *b);
    assert_int_equal(mrs_sim_random_current(a, n, c.fs, c.current_mean, c.current_std,
                                            c.current_bandwidth, p.i_max, 3, 1, NULL, &e),
                     MRS_OK);
    assert_memory_equal(a, b, n * sizeof *a);
    free(a);
    free(b);
    mrs_recording_destroy(r);
}

static void test_paper_configs(void **state)
{
    (void)state;
    static const double tab[4][2] = {{0.12, 0.08}, {0.36, 0.15}, {0.59, 0.24}, {0.78, 0.32}};
    mrs_sim_config c;
    mrs_error e;
    for (int i = 1; i <= 4; i++) {
        mrs_sim_config_default(&c);
        assert_int_equal(mrs_sim_config_paper_currents(&c, i, &e), MRS_OK);
        assert_true(c.current_mean == tab[i - 1][0] && c.current_std == tab[i - 1][1]);
        check_current(c.current_mean, c.current_std, (unsigned long)i);
    }
    assert_int_equal(mrs_sim_config_paper_currents(&c, 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_sim_config_paper_currents(&c, 5, &e), MRS_EINVAL);
}

static void test_constant_current(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.2, 0.5);
    c.current_mean = 0.5;
    c.current_std = 0.0;
    mrs_sim_report rep;
    mrs_recording *r = run_ok(&p, &c, &rep);
    const double *i_fr = mrs_recording_get(r, "i_fr"), *i_fl = mrs_recording_get(r, "i_fl");
    const double *i_rr = mrs_recording_get(r, "i_rr");
    for (size_t n = 0; n < mrs_recording_length(r); n++) {
        assert_true(i_fr[n] == 0.5 && i_fl[n] == 0.5);
        assert_true(i_rr[n] == 0.0);
    }
    assert_int_equal(rep.current_clamped[0], 0);
    mrs_recording_destroy(r);
}

static void test_tire_liftoff(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    p.A_rf = 0.02; /* 20 mm eccentric at 15 Hz: the front wheels jump */
    mrs_sim_config c;
    short_hold(&c, 1.0, 2.0);
    c.f_hold = 15.0;
    c.t_hold_ramp = 0.5;
    c.record_tires = 1;
    mrs_sim_report rep;
    mrs_recording *r = run_ok(&p, &c, &rep);
    size_t n = mrs_recording_length(r);
    const char *names[2] = {"F_t_fr", "F_t_fl"};
    for (int k = 0; k < 2; k++) {
        const double *F = mrs_recording_get(r, names[k]);
        assert_non_null(F);
        size_t zeros = 0;
        for (size_t i = 0; i < n; i++) {
            zeros += (F[i] == 0.0);
        }
        print_message("%s: lifted in %zu of %zu samples\n", names[k], rep.lifted[k], n);
        assert_true(rep.lifted[k] > 0);
        assert_int_equal(zeros, rep.lifted[k]); /* exactly 0 N exactly when lifted */
    }
    /* LVDTs clip at ±30 mm and the clips are counted */
    const double *z = mrs_recording_get(r, "z_sa_fr");
    size_t cl = 0;
    for (size_t i = 0; i < n; i++) {
        assert_true(fabs(z[i]) <= 0.030);
        cl += (fabs(z[i]) == 0.030);
    }
    assert_int_equal(cl, rep.clipped[MRS_SENS_Z_SA_FR]);
    mrs_recording_destroy(r);
}

static void test_failing_step(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    for (int k = 0; k < 4; k++)
        p.m_u[k] = 1e-5; /* wheel modes far beyond any stable fixed step */
    mrs_sim_config c;
    short_hold(&c, 0.2, 0.2);
    mrs_error e;
    mrs_recording *r = (mrs_recording *)&e;
    assert_int_equal(mrs_sim_run(&p, &c, NULL, &r, NULL, &e), MRS_ENUMERIC);
    assert_null(r);
    print_message("fast: %s\n", e.msg);
    assert_non_null(strstr(e.msg, "t = "));
    assert_non_null(strstr(e.msg, "component"));
    /* rkf45: the step control gives up (max_steps per output interval) */
    c.integrator = mrs_integrator_rkf45;
    c.max_steps = 20;
    assert_int_equal(mrs_sim_run(&p, &c, NULL, &r, NULL, &e), MRS_ENUMERIC);
    print_message("rkf45: %s\n", e.msg);
    assert_non_null(strstr(e.msg, "t = "));
    assert_non_null(strstr(e.msg, "max_steps"));
    assert_non_null(strstr(e.msg, "component"));
    /* rkf45: step size collapse below h_min */
    c.max_steps = 100000;
    c.h_min = 1e-6;
    assert_int_equal(mrs_sim_run(&p, &c, NULL, &r, NULL, &e), MRS_ENUMERIC);
    print_message("rkf45: %s\n", e.msg);
    assert_non_null(strstr(e.msg, "h_min"));
    assert_non_null(strstr(e.msg, "component"));

    /* NaN injected through the input of the object API */
    mrs_params_default(&p);
    mrs_sim_config_default(&c);
    for (int it = 0; it < 2; it++) {
        c.integrator = it ? mrs_integrator_rkf45 : mrs_integrator_fast;
        mrs_sim *s = mrs_sim_create(&p, &c, &e);
        assert_non_null(s);
        const double ok[4] = {0.3, 0.3, 0, 0};
        for (int k = 0; k < 10; k++)
            assert_int_equal(mrs_sim_step(s, ok, NULL, &e), MRS_OK);
        const double bad[4] = {NAN, 0.3, 0, 0};
        assert_int_equal(mrs_sim_step(s, bad, NULL, &e), MRS_ENUMERIC);
        print_message("%s NaN: %s\n", mrs_integrator_name(c.integrator), e.msg);
        assert_non_null(strstr(e.msg, "t = 0.001"));
        assert_non_null(strstr(e.msg, "component"));
        mrs_sim_destroy(s);
    }
}

static int stop_third(const mrs_progress_info *info, void *user)
{
    assert_string_equal(info->stage, "simulate");
    int *calls = user;
    return ++*calls >= 3;
}

static void test_interrupt(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.1);
    int calls = 0;
    mrs_progress cb = {stop_third, &calls};
    mrs_error e;
    mrs_recording *r = (mrs_recording *)&e;
    assert_int_equal(mrs_sim_run(&p, &c, &cb, &r, NULL, &e), MRS_EINTERRUPTED);
    assert_null(r);
    assert_int_equal(calls, 3);
}

static void expect_bad(const mrs_sim_config *c, const char *option)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_error e;
    mrs_recording *r = NULL;
    assert_int_equal(mrs_sim_run(&p, c, NULL, &r, NULL, &e), MRS_EINVAL);
    assert_null(r);
    if (!strstr(e.msg, option))
        fail_msg("message '%s' does not name '%s'", e.msg, option);
}

static void test_bad_config(void **state)
{
    (void)state;
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.fs = -10000.0;
    expect_bad(&c, "fs");
    mrs_sim_config_default(&c);
    c.current_mean = 1.5;
    expect_bad(&c, "current_mean");
    c.current_mean = -0.1;
    expect_bad(&c, "current_mean");
    mrs_sim_config_default(&c);
    c.current_std = -0.01;
    expect_bad(&c, "current_std");
    mrs_sim_config_default(&c);
    c.current_bandwidth = 5001.0;
    expect_bad(&c, "current_bandwidth");
    mrs_sim_config_default(&c);
    static const int not_an_integrator = 0;
    c.integrator = (const mrs_integrator_type *)(const void *)&not_an_integrator;
    expect_bad(&c, "integrator");
    mrs_sim_config_default(&c);
    c.rtol = 0.0;
    expect_bad(&c, "rtol");
    mrs_sim_config_default(&c);
    c.substeps = 0;
    expect_bad(&c, "substeps");
    mrs_sim_config_default(&c);
    c.fast_max_step = 0.0;
    expect_bad(&c, "fast_max_step");
    mrs_sim_config_default(&c);
    c.sync_dip = 20.0;
    expect_bad(&c, "sync_dip");
    /* too long, also beyond what mrs_sim_config_samples counts (4e9): "too
     * long", never "0 samples ... at least 2" */
    const double holds[3] = {3e5, 1e6, 1e300};
    for (int k = 0; k < 3; k++) {
        mrs_sim_config_default(&c);
        c.protocol = MRS_PROTOCOL_HOLD;
        c.t_hold = holds[k];
        expect_bad(&c, "run too long");
    }
    mrs_sim_config_default(&c);
    c.protocol = MRS_PROTOCOL_HOLD;
    c.t_hold_ramp = 0.0;
    c.t_hold = 1e-4; /* one sample */
    expect_bad(&c, "at least 2 samples");
    mrs_sim_config_default(&c);
    double f[4] = {1, 2, 3, 4};
    c.ext_f_exc[0] = f;
    c.ext_n = 4;
    expect_bad(&c, "ext_f_exc");
    assert_null(mrs_integrator_lookup("euler"));
    assert_ptr_equal(mrs_integrator_lookup("rkf45"), mrs_integrator_rkf45);
    assert_ptr_equal(mrs_integrator_lookup("fast"), mrs_integrator_fast);
    assert_string_equal(mrs_integrator_name(mrs_integrator_rkf45), "rkf45");
    mrs_protocol pr;
    mrs_error e;
    assert_int_equal(mrs_protocol_parse("paper", &pr, &e), MRS_OK);
    assert_int_equal(pr, MRS_PROTOCOL_PAPER);
    assert_int_equal(mrs_protocol_parse("walk", &pr, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "walk"));
}

static void test_settled_state(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.1, 10.0);
    mrs_sim_report rep;
    mrs_recording *r = run_ok(&p, &c, &rep);
    print_message("settled: z_s %.4f m, residual velocity %.2e, z_sa_static fr %.4f rr %.4f m, "
                  "F_sa_static fr %.1f N\n",
                  rep.X_settled[MRS_X_ZS], rep.settle_residual, rep.z_sa_static[0],
                  rep.z_sa_static[2], rep.F_sa_static[0]);
    assert_true(rep.settle_residual < 1e-3);
    assert_true(fabs(rep.X_settled[MRS_X_ZS + MRS_X_VEL]) < 1e-3);
    assert_true(fabs(-rep.X_settled[MRS_X_ZS] - 0.13) < 0.015); /* SPEC §3.7: sag about 0.13 m */
    /* LVDT zero: the first sample reads ~0; static values in the metadata */
    assert_true(fabs(mrs_recording_get(r, "z_sa_fr")[0]) < 1e-6);
    assert_non_null(mrs_recording_meta(r, "z_sa_static_fr"));
    assert_true(fabs(atof(mrs_recording_meta(r, "z_sa_static_fr")) - rep.z_sa_static[0]) < 1e-15);
    assert_true(rep.F_sa_static[0] > 1000.0 && rep.F_sa_static[0] < 2000.0);
    assert_non_null(mrs_recording_meta(r, "mrsusp_version"));
    mrs_recording_destroy(r);
}

static void test_paper_protocol(void **state)
{
    (void)state;
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.fs = 1000.0;
    size_t n = mrs_sim_config_samples(&c);
    assert_int_equal(n, 90000);
    double *fr = malloc(n * sizeof *fr), *fl = malloc(n * sizeof *fl);
    size_t h0, h1;
    mrs_error e;
    assert_int_equal(mrs_sim_protocol_frequencies(&c, fr, fl, &h0, &h1, &e), MRS_OK);
    assert_true(fr[0] == 0.0 && fl[n - 1] == 0.0);
    double fmax = 0.0, m[2] = {0, 0};
    for (size_t k = 0; k < n; k++)
        fmax = fmax > fr[k] ? fmax : fr[k];
    assert_true(fabs(fmax - 15.0) < 1e-12);
    assert_int_equal(h1 - h0, 60000);
    for (size_t k = h0; k < h1; k++) {
        m[0] += fr[k];
        m[1] += fl[k];
        assert_true(fr[k] <= 12.0 && fr[k] >= 12.0 - c.sync_dip - 1e-12);
    }
    for (int b = 0; b < 2; b++) {
        m[b] /= (double)(h1 - h0);
        print_message("hold mean %c: %.4f Hz\n", b ? 'l' : 'r', m[b]);
        assert_true(fabs(m[b] - 11.9) < 0.01); /* SPEC §4: measured average 11.9 Hz */
        assert_true(fabs(m[b] - mrs_sim_config_hold_mean(&c)) < 0.01);
    }
    free(fr);
    free(fl);
}

/* External inputs: a recording's own currents and exciter frequencies drive
 * the model to the same result. */
static void test_external_inputs(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.5, 0.5);
    c.t_hold_ramp = 0.2;
    c.phase_offset = 0.7;
    mrs_recording *a = run_ok(&p, &c, NULL);
    mrs_sim_config x = c;
    x.ext_n = mrs_recording_length(a);
    x.ext_current[0] = mrs_recording_get(a, "i_fr");
    x.ext_current[1] = mrs_recording_get(a, "i_fl");
    x.ext_f_exc[0] = mrs_recording_get(a, "f_exc_r");
    x.ext_f_exc[1] = mrs_recording_get(a, "f_exc_l");
    x.current_std = 0.0; /* must not matter */
    mrs_recording *b = run_ok(&p, &x, NULL);
    assert_int_equal(mrs_recording_length(a), mrs_recording_length(b));
    /* inputs reproduced exactly */
    const char *chs[] = {"z_r_fl", "z_r_fr", "i_fl", "i_fr", "f_exc_l"};
    for (int k = 0; k < 5; k++)
        assert_memory_equal(mrs_recording_get(a, chs[k]), mrs_recording_get(b, chs[k]),
                            mrs_recording_length(a) * sizeof(double));
    /* outputs up to the settling current (mean of the array vs the requested
     * mean: equal to ~1e-15 A) */
    const char *outs[] = {"a_sf", "F_sa_fr", "F_sa_fl", "z_sa_fl"};
    for (int k = 0; k < 4; k++) {
        double e = rel_rms(mrs_recording_get(b, outs[k]), mrs_recording_get(a, outs[k]),
                           mrs_recording_length(a));
        assert_true(e < 1e-9);
    }
    mrs_recording_destroy(a);
    mrs_recording_destroy(b);
}

/* The object API stepped by hand equals mrs_sim_run with a constant current. */
static void test_object_api(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.3, 0.5);
    c.current_std = 0.0;
    c.current_mean = 0.4;
    c.sync_dip = 0.0;
    mrs_sim_report rep;
    mrs_recording *r = run_ok(&p, &c, &rep);
    mrs_error e;
    mrs_sim *s = mrs_sim_create(&p, &c, &e);
    assert_non_null(s);
    const double i[4] = {0.4, 0.4, 0.0, 0.0}, f0[2] = {0, 0}, f[2] = {12.0, 12.0};
    assert_int_equal(mrs_sim_reset(s, NULL, i, f0, &e), MRS_OK);
    assert_int_equal(mrs_sim_settle(s, 0.5, &e), MRS_OK);
    assert_memory_equal(mrs_sim_state(s), rep.X_settled, sizeof rep.X_settled);
    double X[MRS_NX];
    memcpy(X, mrs_sim_state(s), sizeof X);
    assert_int_equal(mrs_sim_reset(s, X, i, f, &e), MRS_OK);
    const double *a = mrs_recording_get(r, "a_sf");
    for (size_t n = 0; n < mrs_recording_length(r); n++) {
        mrs_vehicle_outputs o;
        mrs_sim_outputs(s, &o);
        assert_true(o.a_sf_hat == a[n]);
        assert_true(fabs(mrs_sim_time(s) - (double)n / c.fs) < 1e-12);
        assert_int_equal(mrs_sim_step(s, i, f, &e), MRS_OK);
    }
    mrs_sim_destroy(s);
    mrs_recording_destroy(r);
}

/* ---- configuration <-> recording metadata ----------------------------------- */

typedef enum { TK_DOUBLE, TK_ULONG, TK_UNSIGNED, TK_INT, TK_INTEGRATOR, TK_PROTOCOL } tk_kind;

/* Every key sim.h documents, with its group and field (this table is the
 * test's own reading of sim.h, not the library's). */
static const struct {
    const char *key;
    unsigned group;
    size_t offset;
    tk_kind kind;
} META_KEYS[] = {
#define K(name, group, field, kind)                                                         \
    {name, MRS_SIM_META_##group, offsetof(mrs_sim_config, field), kind}
    K("integrator", NUMERICS, integrator, TK_INTEGRATOR),
    K("rtol", NUMERICS, rtol, TK_DOUBLE),
    K("atol", NUMERICS, atol, TK_DOUBLE),
    K("h_min", NUMERICS, h_min, TK_DOUBLE),
    K("max_steps", NUMERICS, max_steps, TK_ULONG),
    K("substeps", NUMERICS, substeps, TK_UNSIGNED),
    K("fast_max_step", NUMERICS, fast_max_step, TK_DOUBLE),
    K("settle_time", NUMERICS, settle_time, TK_DOUBLE),
    K("sensor_clip", NUMERICS, sensor_clip, TK_INT),
    K("protocol", PROTOCOL, protocol, TK_PROTOCOL),
    K("f_high", PROTOCOL, f_high, TK_DOUBLE),
    K("t_ramp_up", PROTOCOL, t_ramp_up, TK_DOUBLE),
    K("t_high", PROTOCOL, t_high, TK_DOUBLE),
    K("t_ramp_down", PROTOCOL, t_ramp_down, TK_DOUBLE),
    K("f_hold", PROTOCOL, f_hold, TK_DOUBLE),
    K("t_hold", PROTOCOL, t_hold, TK_DOUBLE),
    K("t_stop", PROTOCOL, t_stop, TK_DOUBLE),
    K("t_idle", PROTOCOL, t_idle, TK_DOUBLE),
    K("t_hold_ramp", PROTOCOL, t_hold_ramp, TK_DOUBLE),
    K("phase_offset", PROTOCOL, phase_offset, TK_DOUBLE),
    K("sync_dip", PROTOCOL, sync_dip, TK_DOUBLE),
    K("sync_duration", PROTOCOL, sync_duration, TK_DOUBLE),
    K("sync_period", PROTOCOL, sync_period, TK_DOUBLE),
    K("seed", CURRENTS, seed, TK_ULONG),
    K("current_mean", CURRENTS, current_mean, TK_DOUBLE),
    K("current_std", CURRENTS, current_std, TK_DOUBLE),
    K("current_bandwidth", CURRENTS, current_bandwidth, TK_DOUBLE),
    K("i_rear_rr", CURRENTS, i_rear[0], TK_DOUBLE),
    K("i_rear_rl", CURRENTS, i_rear[1], TK_DOUBLE),
    K("noise_current", SENSORS, noise_current, TK_DOUBLE),
    K("noise_force", SENSORS, noise_force, TK_DOUBLE),
    K("noise_lvdt", SENSORS, noise_lvdt, TK_DOUBLE),
    K("noise_accel", SENSORS, noise_accel, TK_DOUBLE),
    K("quant_bits", SENSORS, quant_bits, TK_UNSIGNED),
    K("record_truth", SENSORS, record_truth, TK_INT),
    K("record_tires", SENSORS, record_tires, TK_INT),
#undef K
};
#define N_META_KEYS (sizeof META_KEYS / sizeof META_KEYS[0])

static void *cfg_field(mrs_sim_config *c, size_t i) { return (char *)c + META_KEYS[i].offset; }

/* Every key changed from its default, doubles by k/3 (17-digit values
 * that %.15g would not give back). */
static void altered_config(mrs_sim_config *c)
{
    mrs_sim_config_default(c);
    for (size_t i = 0; i < N_META_KEYS; i++) {
        void *f = cfg_field(c, i);
        switch (META_KEYS[i].kind) {
        case TK_DOUBLE: *(double *)f = *(double *)f + (double)(i + 1) / 3.0; break;
        case TK_ULONG: *(unsigned long *)f = 4000000007ul + i; break;
        case TK_UNSIGNED: *(unsigned *)f = 7u + (unsigned)i; break;
        case TK_INT: *(int *)f = !*(int *)f; break;
        case TK_INTEGRATOR: *(const mrs_integrator_type **)f = mrs_integrator_rkf45; break;
        case TK_PROTOCOL: *(mrs_protocol *)f = MRS_PROTOCOL_HOLD; break;
        }
    }
    c->h_min = 3.0000000000000004e-13; /* the keys the fit used to lose */
    c->fast_max_step = 5.0000000000000002e-05;
}

static int field_equal(mrs_sim_config *a, mrs_sim_config *b, size_t i)
{
    const void *x = cfg_field(a, i), *y = cfg_field(b, i);
    switch (META_KEYS[i].kind) {
    case TK_DOUBLE: return memcmp(x, y, sizeof(double)) == 0;
    case TK_ULONG: return *(const unsigned long *)x == *(const unsigned long *)y;
    case TK_UNSIGNED: return *(const unsigned *)x == *(const unsigned *)y;
    case TK_INT: return *(const int *)x == *(const int *)y;
    case TK_INTEGRATOR:
        return *(const mrs_integrator_type *const *)x == *(const mrs_integrator_type *const *)y;
    case TK_PROTOCOL: return *(const mrs_protocol *)x == *(const mrs_protocol *)y;
    }
    return 0;
}

/* The library's table has exactly the documented keys. */
static void test_meta_keys(void **state)
{
    (void)state;
    assert_int_equal(mrs_sim_meta_key_count(), N_META_KEYS);
    for (size_t i = 0; i < N_META_KEYS; i++) {
        int found = 0;
        for (size_t j = 0; j < mrs_sim_meta_key_count(); j++)
            found |= strcmp(mrs_sim_meta_key_name(j), META_KEYS[i].key) == 0;
        if (!found)
            fail_msg("key '%s' is not in the library's table", META_KEYS[i].key);
    }
}

/* Every key of every group comes back equal, to the bit; the fields
 * outside the table (fs, the external inputs) are left alone. */
static void test_meta_round_trip(void **state)
{
    (void)state;
    mrs_sim_config a, b;
    altered_config(&a);
    mrs_sim_config_default(&b);
    for (size_t i = 0; i < N_META_KEYS; i++)
        if (field_equal(&a, &b, i))
            fail_msg("test fixture: '%s' equals its default", META_KEYS[i].key);
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(100.0, 1, &e);
    assert_non_null(rec);
    assert_int_equal(mrs_sim_config_to_meta(&a, rec, &e), MRS_OK);
    for (size_t i = 0; i < N_META_KEYS; i++)
        assert_non_null(mrs_recording_meta(rec, META_KEYS[i].key));
    b.fs = 1234.0;
    assert_int_equal(mrs_sim_config_from_meta(&b, rec, MRS_SIM_META_ALL, &e), MRS_OK);
    for (size_t i = 0; i < N_META_KEYS; i++)
        if (!field_equal(&a, &b, i))
            fail_msg("'%s' = '%s' did not come back", META_KEYS[i].key,
                     mrs_recording_meta(rec, META_KEYS[i].key));
    assert_true(b.fs == 1234.0 && b.ext_n == 0 && !b.ext_current[0] && !b.ext_f_exc[0]);
    assert_true(b.h_min == 3.0000000000000004e-13 && b.fast_max_step == 5.0000000000000002e-05);
    mrs_recording_destroy(rec);
}

/* One group at a time: its keys change, the others keep their values. */
static void test_meta_groups(void **state)
{
    (void)state;
    mrs_sim_config a, def;
    altered_config(&a);
    mrs_sim_config_default(&def);
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(100.0, 1, &e);
    assert_int_equal(mrs_sim_config_to_meta(&a, rec, &e), MRS_OK);
    static const unsigned G[4] = {MRS_SIM_META_NUMERICS, MRS_SIM_META_PROTOCOL,
                                  MRS_SIM_META_CURRENTS, MRS_SIM_META_SENSORS};
    for (size_t g = 0; g < 4; g++) {
        mrs_sim_config b;
        mrs_sim_config_default(&b);
        assert_int_equal(mrs_sim_config_from_meta(&b, rec, G[g], &e), MRS_OK);
        for (size_t i = 0; i < N_META_KEYS; i++) {
            int in = META_KEYS[i].group == G[g];
            if (!field_equal(in ? &a : &def, &b, i))
                fail_msg("group %u: '%s' %s", G[g], META_KEYS[i].key,
                         in ? "did not come back" : "changed");
        }
    }
    /* No group: nothing changes; an absent key leaves its field. */
    mrs_sim_config b;
    mrs_sim_config_default(&b);
    assert_int_equal(mrs_sim_config_from_meta(&b, rec, 0u, &e), MRS_OK);
    for (size_t i = 0; i < N_META_KEYS; i++)
        assert_true(field_equal(&def, &b, i));
    mrs_recording_destroy(rec);
    rec = mrs_recording_create(100.0, 1, &e);
    assert_int_equal(mrs_recording_set_meta(rec, "h_min", "2e-13", &e), MRS_OK);
    assert_int_equal(mrs_sim_config_from_meta(&b, rec, MRS_SIM_META_ALL, &e), MRS_OK);
    assert_true(b.h_min == 2e-13 && b.fast_max_step == def.fast_max_step);
    /* An unreadable value: named, and the config unchanged. */
    assert_int_equal(mrs_recording_set_meta(rec, "fast_max_step", "fast", &e), MRS_OK);
    mrs_sim_config c = b;
    assert_int_equal(mrs_sim_config_from_meta(&c, rec, MRS_SIM_META_ALL, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "fast_max_step"));
    assert_int_equal(mrs_sim_config_from_meta(&c, rec, MRS_SIM_META_ALL, NULL), MRS_EFORMAT);
    for (size_t i = 0; i < N_META_KEYS; i++)
        assert_true(field_equal(&b, &c, i));
    mrs_recording_destroy(rec);
}

/* A simulated recording carries its configuration: read back, it repeats
 * the run. */
static void test_meta_of_simulation(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.2, 0.2);
    c.seed = 31;
    c.h_min = 1e-13;
    c.fast_max_step = 5e-5;
    c.noise_force = 0.5;
    mrs_recording *a = run_ok(&p, &c, NULL);
    mrs_sim_config back;
    mrs_sim_config_default(&back);
    back.fs = c.fs;
    mrs_error e;
    assert_int_equal(mrs_sim_config_from_meta(&back, a, MRS_SIM_META_ALL, &e), MRS_OK);
    for (size_t i = 0; i < N_META_KEYS; i++)
        if (!field_equal(&c, &back, i))
            fail_msg("'%s' not repeated", META_KEYS[i].key);
    mrs_recording *b = run_ok(&p, &back, NULL);
    size_t n = mrs_recording_length(a);
    assert_int_equal(n, mrs_recording_length(b));
    assert_memory_equal(mrs_recording_get(a, "a_sf"), mrs_recording_get(b, "a_sf"),
                        n * sizeof(double));
    mrs_recording_destroy(a);
    mrs_recording_destroy(b);
}

static void test_allocation_failure(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    short_hold(&c, 0.01, 0.01);
    c.fs = 1000.0;
    c.current_bandwidth = 25.0;
    c.record_tires = 1;
    long succeeded_at = -1;
    for (long n = 0; n < 2000; n++) {
        fail_alloc_begin(n, FAIL_FROM);
        mrs_error e;
        mrs_recording *r = NULL;
        mrs_status st = mrs_sim_run(&p, &c, NULL, &r, NULL, &e);
        fail_alloc_end();
        if (st == MRS_OK) {
            assert_non_null(r);
            mrs_recording_destroy(r);
            succeeded_at = n;
            break;
        }
        assert_int_equal(st, MRS_ENOMEM);
        assert_null(r);
    }
    print_message("mrs_sim_run succeeded after %ld injected failures\n", succeeded_at);
    assert_true(succeeded_at > 20);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fast_vs_rkf45),   cmocka_unit_test(test_fast_low_rate),
        cmocka_unit_test(test_fast_2khz),       cmocka_unit_test(test_fast_config4_and_rk4),
        cmocka_unit_test(test_fast_other_exponent), cmocka_unit_test(test_bw_flow),
        cmocka_unit_test(test_fast_stiff_dampers), cmocka_unit_test(test_hyst_bound),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_current_signals), cmocka_unit_test(test_paper_configs),
        cmocka_unit_test(test_constant_current), cmocka_unit_test(test_tire_liftoff),
        cmocka_unit_test(test_failing_step),    cmocka_unit_test(test_interrupt),
        cmocka_unit_test(test_bad_config),      cmocka_unit_test(test_settled_state),
        cmocka_unit_test(test_paper_protocol),  cmocka_unit_test(test_external_inputs),
        cmocka_unit_test(test_object_api),      cmocka_unit_test(test_allocation_failure),
        cmocka_unit_test(test_channel_layout),
        cmocka_unit_test(test_meta_keys),       cmocka_unit_test(test_meta_round_trip),
        cmocka_unit_test(test_meta_groups),     cmocka_unit_test(test_meta_of_simulation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
