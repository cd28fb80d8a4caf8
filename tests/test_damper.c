/* Tests of the MR damper module (issue 4): loops (Fig. 4), the Noël–Schoukens
 * benchmark, fitting, modulation (Fig. 8), bad input, and the writers of the
 * damper commands' files and figures (issue 9). Run from the project root
 * (the benchmark and Dyke data are read from ../shared/data). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"

#include "fail_alloc.h"

#define BENCH "../shared/data/boucwen-benchmark"
#define DYKE "../shared/data/mr-damper-dyke/ranran_50.csv"
#define TPI 3.14159265358979323846

/* ---------------------------------------------------------------- loops */

static void test_p_saturates_n2(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    /* eq. 7 with eq. 8: for v and p of one sign ṗ = λ s v (1 − p²), so |p| -> 1. */
    const double cur[3] = {0.0, 0.5, 1.4};
    for (int k = 0; k < 3; k++) {
        mrs_damper_sine_case c = {6.0, 0.005, cur[k]};
        mrs_damper_loop l;
        mrs_error e;
        assert_int_equal(mrs_damper_sine_loop(&p, &c, 2000, &l, &e), MRS_OK);
        assert_true(l.p_max <= 1.0 + 1e-6);
        assert_true(l.p_max >= 1.0 - 1e-4);
        mrs_damper_loop_free(&l);
    }
}

/* The RK4 simulator against the GSL rkf45 loop (two independent integrations). */
static void test_simulate_matches_gsl_loop(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_sine_case c = {20.0, 0.002, 1.4};
    mrs_damper_loop l;
    assert_int_equal(mrs_damper_sine_loop(&p, &c, 1000, &l, NULL), MRS_OK);
    const size_t np = l.n, n = 3 * np;
    const double fs = 20.0 * (double)np;
    double *v = malloc(n * sizeof(double)), *u = malloc(n * sizeof(double));
    double *F = malloc(n * sizeof(double));
    for (size_t k = 0; k < n; k++) {
        v[k] = c.amplitude_m * 2 * TPI * c.frequency_hz * cos(2 * TPI * c.frequency_hz * (double)k / fs);
        u[k] = 1.4;
    }
    mrs_damper_sim_info info;
    assert_int_equal(mrs_damper_simulate(&p, n, fs, v, u, 0.0, F, NULL, &info, NULL), MRS_OK);
    assert_int_equal(info.clamped, 0);
    /* Last period against the steady-state loop: NRMS < 0.2 %. */
    double nr = mrs_damper_nrms(np, F + 2 * np, l.F);
    print_message("simulate vs GSL loop: NRMS %.3g\n", nr);
    assert_true(nr < 2e-3);
    /* Clamping is counted. */
    u[0] = 2.0;
    assert_int_equal(mrs_damper_simulate(&p, n, fs, v, u, 0.0, F, NULL, &info, NULL), MRS_OK);
    assert_int_equal(info.clamped, 1);
    free(v);
    free(u);
    free(F);
    mrs_damper_loop_free(&l);
}

/* Against an independent reference: scipy Radau at rtol 1e-11
 * (tests/fixtures/damper/gen_loop_ref.py), 3 cases × 200 samples. */
static void test_loop_scipy_reference(void **state)
{
    (void)state;
    FILE *f = fopen("tests/fixtures/damper/loop_ref.txt", "r");
    assert_non_null(f);
    char line[512];
    mrs_params p;
    mrs_params_default(&p);
    int ncase = 0;
    assert_non_null(fgets(line, sizeof line, f)); /* comment */
    while (fgets(line, sizeof line, f)) {
        mrs_damper_sine_case c;
        assert_int_equal(sscanf(line, "# %lf %lf %lf", &c.frequency_hz, &c.amplitude_m,
                                &c.current_a),
                         3);
        mrs_damper_loop l;
        assert_int_equal(mrs_damper_sine_loop(&p, &c, 200, &l, NULL), MRS_OK);
        double emax = 0.0;
        for (int k = 0; k < 200; k++) {
            double t, v, F, pp;
            assert_non_null(fgets(line, sizeof line, f));
            assert_int_equal(sscanf(line, "%lf %lf %lf %lf", &t, &v, &F, &pp), 4);
            assert_true(fabs(l.t[k] - t) < 1e-12);
            assert_true(fabs(l.v[k] - v) < 1e-12);
            emax = fmax(emax, fabs(l.F[k] - F));
        }
        print_message("%g Hz %g m %g A: max |F - F_scipy| = %.3g N (peak %.1f N)\n",
                      c.frequency_hz, c.amplitude_m, c.current_a, emax, l.peak_force_n);
        assert_true(emax < 1e-7 * l.peak_force_n);
        mrs_damper_loop_free(&l);
        ncase++;
    }
    fclose(f);
    assert_int_equal(ncase, 3);
}

/* The closed-form n = 2 path against the RK4 path (used for other n) at
 * n = 2 + 1e-9: random-ish velocity and current, NRMS < 1e-4. */
static void test_closed_form_vs_rk4(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    const size_t n = 20000;
    const double fs = 10000.0;
    double *v = malloc(n * sizeof(double)), *u = malloc(n * sizeof(double));
    double *F2 = malloc(n * sizeof(double)), *Fr = malloc(n * sizeof(double));
    for (size_t k = 0; k < n; k++) {
        const double t = (double)k / fs;
        v[k] = 0.12 * cos(2 * TPI * 3.1 * t) + 0.05 * sin(2 * TPI * 17.3 * t);
        u[k] = 0.7 + 0.6 * sin(2 * TPI * 1.3 * t);
    }
    assert_int_equal(mrs_damper_simulate(&p, n, fs, v, u, 0.0, F2, NULL, NULL, NULL), MRS_OK);
    p.bw_n = 2.0 + 1e-9;
    mrs_damper_sim_info info;
    assert_int_equal(mrs_damper_simulate(&p, n, fs, v, u, 0.0, Fr, NULL, &info, NULL), MRS_OK);
    assert_true(info.substeps > n); /* the RK4 path took substeps */
    const double nr = mrs_damper_nrms(n, Fr, F2);
    print_message("closed form vs RK4: NRMS %.3g\n", nr);
    assert_true(nr < 1e-4);
    free(v);
    free(u);
    free(F2);
    free(Fr);
}

static void test_peak_force_monotonic(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_sine_case cs[16];
    size_t nc = mrs_damper_default_cases(cs, 16);
    assert_int_equal(nc, 10);
    double prev = 0.0, prevE = 0.0;
    for (size_t k = 0; k < 7; k++) {
        assert_true(cs[k].frequency_hz == 6.0 && cs[k].amplitude_m == 0.005);
        mrs_damper_loop l;
        assert_int_equal(mrs_damper_sine_loop(&p, &cs[k], 2000, &l, NULL), MRS_OK);
        /* Force at the peak velocity is about γ + c v_max (p ≈ 1 there): an
         * independent check of the sign convention and the polynomials. */
        mrs_bouc_wen bw;
        mrs_mr_damper_at(&p, cs[k].current_a, &bw, NULL);
        const double vmax = 0.005 * 2 * TPI * 6.0;
        assert_true(fabs(l.peak_force_n - (bw.gamma + bw.c * vmax)) < 0.01 * l.peak_force_n);
        assert_true(l.peak_force_n > prev);
        assert_true(l.energy_j > prevE);
        prev = l.peak_force_n;
        prevE = l.energy_j;
        mrs_damper_loop_free(&l);
    }
    /* Fine grid: monotonic up to 1.38 A. (Table 1's c(i) falls near 1.4 A, so
     * the peak force, ≈ γ + c v_max, tops out at ≈ 1.39 A and is 0.3 N lower
     * at 1.4 A: a property of the published polynomials, not of the code.) */
    prev = 0.0;
    for (int k = 0; k <= 23; k++) {
        mrs_damper_sine_case c = {6.0, 0.005, 0.06 * k};
        mrs_damper_loop l;
        assert_int_equal(mrs_damper_sine_loop(&p, &c, 500, &l, NULL), MRS_OK);
        assert_true(l.peak_force_n > prev);
        prev = l.peak_force_n;
        mrs_damper_loop_free(&l);
    }
}

static void test_loop_widens_with_frequency(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_sine_case cs[16];
    mrs_damper_default_cases(cs, 16);
    double w[3];
    for (int k = 0; k < 3; k++) {
        mrs_damper_loop l;
        assert_true(cs[7 + k].current_a == 1.4);
        assert_int_equal(mrs_damper_sine_loop(&p, &cs[7 + k], 4000, &l, NULL), MRS_OK);
        w[k] = l.width_velocity;
        /* The force gap at v = 0 is 2γ (p saturated): frequency-independent. */
        mrs_bouc_wen bw;
        mrs_mr_damper_at(&p, 1.4, &bw, NULL);
        assert_true(fabs(l.force_gap_n - 2.0 * bw.gamma) < 0.01 * 2.0 * bw.gamma);
        mrs_damper_loop_free(&l);
    }
    /* Fig. 4b: 1.5 Hz / 15 mm < 6 Hz / 5 mm < 20 Hz / 2 mm. */
    assert_true(w[0] > 0.0);
    assert_true(w[0] < w[1]);
    assert_true(w[1] < w[2]);
}

static void test_loop_bad_input(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_loop l;
    mrs_error e;
    mrs_damper_sine_case c = {6.0, 0.005, 1.6};
    assert_int_equal(mrs_damper_sine_loop(&p, &c, 100, &l, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "outside the model's range"));
    c.current_a = 0.5;
    c.frequency_hz = -1.0;
    assert_int_equal(mrs_damper_sine_loop(&p, &c, 100, &l, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "frequency"));
    c.frequency_hz = 6.0;
    assert_int_equal(mrs_damper_sine_loop(&p, &c, 4, &l, &e), MRS_EINVAL);
}

/* ------------------------------------------------------------ benchmark */

static double run_bench(const char *which, size_t nmax, int periodic, mrs_interp interp)
{
    mrs_bw_benchmark_result r;
    mrs_error e;
    mrs_status st = mrs_bw_benchmark_run(NULL, BENCH, which, nmax, periodic, interp, &r, &e);
    if (st != MRS_OK)
        print_message("%s\n", e.msg);
    assert_int_equal(st, MRS_OK);
    assert_true(r.fs == 750.0);
    if (nmax)
        assert_int_equal(r.n, nmax);
    if (periodic)
        assert_true(r.periods >= 3);
    /* The dB figure from its definition, independently of mrs_damper_error_db. */
    double se = 0.0, sr = 0.0;
    for (size_t k = 0; k < r.n; k++) {
        se += (r.y[k] - r.y_ref[k]) * (r.y[k] - r.y_ref[k]);
        sr += r.y_ref[k] * r.y_ref[k];
    }
    assert_true(fabs(r.err_db - 10.0 * log10(se / sr)) < 1e-9);
    assert_true(fabs(r.out_rms - sqrt(sr / (double)r.n)) < 1e-12 * r.out_rms);
    const double db = r.err_db;
    mrs_bw_benchmark_result_free(&r);
    return db;
}

static void test_benchmark_short(void **state)
{
    (void)state;
    /* Measured: multisine −68.7 dB band-limited, −39.3 dB linear; sweep first
     * 20 000 samples −59.4 dB. Targets: −60 dB (multisine), −55 dB (short sweep). */
    const double ms = run_bench("val_multisine", 0, 1, MRS_INTERP_BANDLIMITED);
    print_message("multisine error %.2f dB\n", ms);
    assert_true(ms < -60.0);
    const double ms_lin = run_bench("val_multisine", 0, 1, MRS_INTERP_LINEAR);
    assert_true(ms_lin > ms + 10.0); /* linear interpolation costs many dB */
    const double sw = run_bench("val_sinesweep", 20000, 0, MRS_INTERP_BANDLIMITED);
    print_message("sweep (20000 samples) error %.2f dB\n", sw);
    assert_true(sw < -55.0);
}

static void test_benchmark_bad_input(void **state)
{
    (void)state;
    mrs_bw_benchmark_result r;
    mrs_error e;
    /* A missing record: io's reader names the file. */
    assert_int_equal(mrs_bw_benchmark_run(NULL, "tests/fixtures/damper", "nonexistent", 0, 0,
                                          MRS_INTERP_LINEAR, &r, &e),
                     MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "tests/fixtures/damper/unonexistent.mat"));
    assert_null(r.u);
    /* Files made here with io's writer: two vectors in one file, then
     * input and output of different lengths. */
    char dir[] = "/tmp/mrs_damper_bench_XXXXXX", path[256];
    assert_non_null(mkdtemp(dir));
    mrs_recording *rec = mrs_recording_create(750.0, 16, NULL);
    assert_non_null(rec);
    assert_int_equal(mrs_recording_add_channel(rec, "a", "N", NULL, NULL, NULL), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(rec, "b", "N", NULL, NULL, NULL), MRS_OK);
    snprintf(path, sizeof path, "%s/utwo.mat", dir);
    assert_int_equal(mrs_mat_write(rec, path, NULL, NULL), MRS_OK);
    mrs_recording_remove(rec, "b");
    snprintf(path, sizeof path, "%s/ylen.mat", dir);
    assert_int_equal(mrs_mat_write(rec, path, NULL, NULL), MRS_OK);
    mrs_recording_destroy(rec);
    rec = mrs_recording_create(750.0, 20, NULL);
    assert_int_equal(mrs_recording_add_channel(rec, "a", "N", NULL, NULL, NULL), MRS_OK);
    snprintf(path, sizeof path, "%s/ulen.mat", dir);
    assert_int_equal(mrs_mat_write(rec, path, NULL, NULL), MRS_OK);
    mrs_recording_destroy(rec);
    assert_int_equal(mrs_bw_benchmark_run(NULL, dir, "two", 0, 0, MRS_INTERP_LINEAR, &r, &e),
                     MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "utwo.mat: 2 channels"));
    assert_int_equal(mrs_bw_benchmark_run(NULL, dir, "len", 0, 0, MRS_INTERP_LINEAR, &r, &e),
                     MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "ylen.mat: 16 samples, but"));
    assert_non_null(strstr(e.msg, "ulen.mat has 20"));
    const char *names[3] = {"utwo.mat", "ylen.mat", "ulen.mat"};
    for (int k = 0; k < 3; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        remove(path);
    }
    rmdir(dir);
    mrs_bw_sdof s;
    mrs_bw_sdof_benchmark(&s);
    double x[8] = {0, 1, 2, NAN, 0, 0, 0, 0}, y[8];
    assert_int_equal(mrs_bw_sdof_simulate(&s, 8, 750.0, x, 0, MRS_INTERP_LINEAR, y, NULL, &e),
                     MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "sample 3"));
    assert_non_null(strstr(e.msg, "t = 0.004 s"));
}

/* ------------------------------------------------------------------ fit */

typedef struct synth {
    size_t ntests;
    mrs_damper_test t[32];
    double *buf[32][3];
} synth;

static void synth_free(synth *s)
{
    for (size_t i = 0; i < s->ntests; i++)
        for (int j = 0; j < 3; j++)
            free(s->buf[i][j]);
}

/* Sinusoidal tests at the paper's 7 currents × 3 frequency cases, made by the
 * GSL loop integrator (Table 1), two steady-state periods (the first only warms
 * the fitted model up), plus 1 % Gaussian noise (of each test's force RMS). */
static void make_level_data(synth *s, const mrs_params *p, double noise)
{
    static const double cur[7] = {0.0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4};
    static const double fr[3] = {1.5, 6.0, 20.0}, am[3] = {0.015, 0.005, 0.002};
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 7);
    s->ntests = 0;
    for (int i = 0; i < 7; i++)
        for (int j = 0; j < 3; j++) {
            mrs_damper_sine_case c = {fr[j], am[j], cur[i]};
            const size_t np = (size_t)(8000.0 / fr[j]);
            mrs_damper_loop l;
            assert_int_equal(mrs_damper_sine_loop(p, &c, np, &l, NULL), MRS_OK);
            const size_t n = 2 * np;
            double *v = malloc(n * sizeof(double)), *u = malloc(n * sizeof(double));
            double *F = malloc(n * sizeof(double));
            double rms = 0.0;
            for (size_t k = 0; k < np; k++)
                rms += l.F[k] * l.F[k];
            rms = sqrt(rms / (double)np);
            for (size_t k = 0; k < n; k++) {
                v[k] = l.v[k % np];
                u[k] = cur[i];
                F[k] = l.F[k % np] + noise * rms * gsl_ran_gaussian(r, 1.0);
            }
            mrs_damper_test *t = &s->t[s->ntests];
            t->name = "synthetic";
            t->n = n;
            t->fs = fr[j] * (double)np;
            t->v = v;
            t->u = u;
            t->F = F;
            t->eval_from = np;
            t->eval_to = 0;
            s->buf[s->ntests][0] = v;
            s->buf[s->ntests][1] = u;
            s->buf[s->ntests][2] = F;
            s->ntests++;
            mrs_damper_loop_free(&l);
        }
    gsl_rng_free(r);
}

static void check_recovery(const mrs_params *fit, const mrs_params *ref, double tol_gc,
                           double tol_l)
{
    const double at[3] = {0.0, 0.5, 1.0};
    for (int k = 0; k < 3; k++) {
        const double g = mrs_poly3(fit->bw_gamma, at[k]), g0 = mrs_poly3(ref->bw_gamma, at[k]);
        const double c = mrs_poly3(fit->bw_c, at[k]), c0 = mrs_poly3(ref->bw_c, at[k]);
        const double l = mrs_poly3(fit->bw_lambda, at[k]), l0 = mrs_poly3(ref->bw_lambda, at[k]);
        print_message("i = %.1f A: gamma %.3f (%.3f), c %.2f (%.2f), lambda %.3f (%.3f)\n", at[k],
                      g, g0, c, c0, l, l0);
        assert_true(fabs(g - g0) <= tol_gc * fabs(g0));
        assert_true(fabs(c - c0) <= tol_gc * fabs(c0));
        assert_true(fabs(l - l0) <= tol_l * fabs(l0));
    }
}

static void test_fit_levels_synthetic(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    synth s;
    make_level_data(&s, &p, 0.01);
    /* Start away from the truth: λ polynomial flat at 5. */
    mrs_params init = p;
    const double lam0[4] = {5.0, 0.0, 0.0, 0.0};
    memcpy(init.bw_lambda, lam0, sizeof lam0);
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    mrs_damper_fit_result r;
    mrs_error e;
    mrs_status st = mrs_damper_fit(s.t, s.ntests, &init, &o, &r, &e);
    if (st != MRS_OK)
        print_message("%s\n", e.msg);
    assert_int_equal(st, MRS_OK);
    assert_int_equal(r.nlevels, 7);
    for (size_t i = 0; i < r.ntests; i++)
        assert_true(r.nrms[i] < 0.02);
    print_message("levels fit: NRMS all %.4f, %d evaluations\n", r.nrms_all, r.evaluations);
    check_recovery(&r.params, &p, 0.05, 0.20);
    mrs_damper_fit_result_free(&r);
    synth_free(&s);
}

/* Random-control record: sum-of-sines piston motion and control, made by the
 * simulator at 20 kHz and decimated ×4 (the fit integrates at 5 kHz). */
static void make_random_data(double *v, double *u, double *F, size_t n, const mrs_params *p,
                             double noise)
{
    const size_t D = 4, nf = n * D;
    const double fsf = 20000.0;
    double *vf = malloc(nf * sizeof(double)), *uf = malloc(nf * sizeof(double));
    double *Ff = malloc(nf * sizeof(double));
    static const double xa[3] = {0.004, 0.0015, 0.0006}, xf[3] = {1.7, 6.3, 14.1};
    for (size_t k = 0; k < nf; k++) {
        const double t = (double)k / fsf;
        double vv = 0.0;
        for (int j = 0; j < 3; j++)
            vv += xa[j] * 2 * TPI * xf[j] * cos(2 * TPI * xf[j] * t + j);
        vf[k] = vv;
        double uu = 0.7 + 0.45 * sin(2 * TPI * 0.9 * t) + 0.3 * sin(2 * TPI * 2.3 * t + 1.0) +
                    0.15 * sin(2 * TPI * 5.1 * t + 2.0);
        uf[k] = uu < 0.0 ? 0.0 : (uu > 1.4 ? 1.4 : uu);
    }
    assert_int_equal(mrs_damper_simulate(p, nf, fsf, vf, uf, 0.0, Ff, NULL, NULL, NULL), MRS_OK);
    double rms = 0.0;
    for (size_t k = 0; k < nf; k++)
        rms += Ff[k] * Ff[k];
    rms = sqrt(rms / (double)nf);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 11);
    for (size_t k = 0; k < n; k++) {
        v[k] = vf[k * D];
        u[k] = uf[k * D];
        F[k] = Ff[k * D] + noise * rms * gsl_ran_gaussian(r, 1.0);
    }
    gsl_rng_free(r);
    free(vf);
    free(uf);
    free(Ff);
}

static void test_fit_direct_synthetic(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    const size_t n = 30000; /* 6 s at 5 kHz */
    double *v = malloc(n * sizeof(double)), *u = malloc(n * sizeof(double));
    double *F = malloc(n * sizeof(double));
    make_random_data(v, u, F, n, &p, 0.01);
    mrs_damper_test t = {"random", n, 5000.0, v, u, F, 500, 0};
    mrs_params init = p;
    const double lam0[4] = {5.0, 0.0, 0.0, 0.0};
    memcpy(init.bw_lambda, lam0, sizeof lam0);
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    o.method = MRS_DAMPER_FIT_DIRECT;
    mrs_damper_fit_result r;
    mrs_error e;
    mrs_status st = mrs_damper_fit(&t, 1, &init, &o, &r, &e);
    if (st != MRS_OK)
        print_message("%s\n", e.msg);
    assert_int_equal(st, MRS_OK);
    print_message("direct fit: NRMS %.4f, %d evaluations\n", r.nrms[0], r.evaluations);
    assert_true(r.nrms[0] < 0.02);
    check_recovery(&r.params, &p, 0.05, 0.20);
    mrs_damper_fit_result_free(&r);
    free(v);
    free(u);
    free(F);
}

static void test_fit_bad_input(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    synth s;
    make_level_data(&s, &p, 0.01);
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    mrs_damper_fit_result r;
    mrs_error e;
    /* Control outside [0, i_max]. */
    s.buf[3][1][5] = 1.9;
    assert_int_equal(mrs_damper_fit(s.t, s.ntests, &p, &o, &r, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "outside the model's range"));
    assert_non_null(strstr(e.msg, "sample 5"));
    s.buf[3][1][5] = s.buf[3][1][0];
    /* Not converging within the evaluation budget. */
    o.maxeval = 3;
    assert_int_equal(mrs_damper_fit(s.t, s.ntests, &p, &o, &r, &e), MRS_ENOCONV);
    assert_non_null(strstr(e.msg, "did not converge"));
    /* Too few levels for the cubics: a data error, not a bad argument. */
    o.maxeval = 1000;
    assert_int_equal(mrs_damper_fit(s.t, 6, &p, &o, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "at least 4"));
    /* Random control given to the level fit: names the test, sample and time. */
    s.buf[0][1][7] = 0.2;
    assert_int_equal(mrs_damper_fit(s.t, s.ntests, &p, &o, &r, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "not constant"));
    assert_non_null(strstr(e.msg, "synthetic"));
    assert_non_null(strstr(e.msg, "sample 7"));
    assert_non_null(strstr(e.msg, "t = "));
    s.buf[0][1][7] = s.buf[0][1][0];
    /* A non-finite force sample. */
    s.buf[2][2][11] = NAN;
    assert_int_equal(mrs_damper_fit(s.t, s.ntests, &p, &o, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "force not finite at sample 11"));
    synth_free(&s);
}


/* ------------------------------------------------------- Dyke real data */

static void dyke_columns(mrs_damper_columns *c)
{
    mrs_damper_columns_default(c);
    c->velocity = "V";    /* cm/s */
    c->displacement = "D"; /* cm */
    c->control = "Y";     /* command voltage, -0.43 .. 2.69 V */
    c->force = "F";
    c->length_scale = 0.01;
    c->control_lo = -0.5;
    c->control_hi = 2.7;
}

static void test_fit_dyke(void **state)
{
    (void)state;
    mrs_recording *rec;
    mrs_error e;
    assert_int_equal(mrs_csv_read(DYKE, NULL, &rec, &e), MRS_OK);
    mrs_damper_columns cc;
    dyke_columns(&cc);
    mrs_damper_data d;
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_OK);
    assert_true(d.force_sign == -1.0); /* the file's force is positive along v */
    assert_true(fabs(d.fs - 3004.8) < 1e-6);
    const size_t n70 = (size_t)(0.7 * (double)d.n);
    mrs_damper_test tr = {"dyke train", n70, d.fs, d.v, d.u, d.F, 300, 0};
    mrs_damper_test va = {"dyke held out", d.n, d.fs, d.v, d.u, d.F, n70, 0};
    mrs_params p;
    mrs_params_default(&p);
    p.i_max = cc.control_hi - cc.control_lo;
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    o.method = MRS_DAMPER_FIT_DIRECT;
    o.fit_offset = 1;
    o.fit_lag = 1;
    mrs_damper_fit_result r;
    mrs_status st = mrs_damper_fit(&tr, 1, &p, &o, &r, &e);
    if (st != MRS_OK)
        print_message("%s\n", e.msg);
    assert_int_equal(st, MRS_OK);
    double *F = malloc(d.n * sizeof(double));
    assert_int_equal(mrs_damper_fit_predict(&r, &va, F, &e), MRS_OK);
    const double bw = mrs_damper_nrms(d.n - n70, F + n70, d.F + n70);
    double coef[MRS_DAMPER_VC_NCOEF];
    assert_int_equal(mrs_damper_fit_viscous_coulomb(&tr, 1, &o, coef, &e), MRS_OK);
    assert_int_equal(mrs_damper_viscous_coulomb_predict(coef, &va, F, &e), MRS_OK);
    const double vc = mrs_damper_nrms(d.n - n70, F + n70, d.F + n70);
    print_message("Dyke held-out 30 %%: Bouc-Wen NRMS %.4f (train %.4f, lag %.4f s), "
                  "viscous+Coulomb %.4f (lag %.4f s)\n",
                  bw, r.nrms[0], r.lag_s, vc, coef[9]);
    /* Measured 0.167 vs 0.287. */
    assert_true(bw < vc);
    assert_true(bw < 0.25);
    free(F);
    mrs_damper_fit_result_free(&r);
    mrs_damper_data_free(&d);
    mrs_recording_destroy(rec);
}

static void test_data_bad_input(void **state)
{
    (void)state;
    mrs_recording *rec;
    mrs_error e;
    assert_int_equal(mrs_csv_read(DYKE, NULL, &rec, &e), MRS_OK);
    mrs_damper_columns cc;
    dyke_columns(&cc);
    mrs_damper_data d;
    cc.control = "I";
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "'I'"));
    assert_non_null(strstr(e.msg, "ranran_50.csv"));
    dyke_columns(&cc);
    cc.control_lo = 0.0;
    cc.control_hi = 1.4; /* a current range: the voltage goes beyond it */
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "outside the model's range"));
    assert_non_null(strstr(e.msg, "ranran_50.csv"));
    assert_non_null(strstr(e.msg, "'Y'"));
    assert_non_null(strstr(e.msg, "t = "));
    dyke_columns(&cc);
    cc.velocity = NULL; /* differentiate D instead: close to V */
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_OK);
    const double *V = mrs_recording_get(rec, "V");
    double se = 0.0, sv = 0.0;
    for (size_t k = 0; k < d.n; k++) {
        se += (d.v[k] - 0.01 * V[k]) * (d.v[k] - 0.01 * V[k]);
        sv += 0.01 * V[k] * 0.01 * V[k];
    }
    assert_true(sqrt(se / sv) < 0.2);
    mrs_damper_data_free(&d);
    dyke_columns(&cc);
    cc.force = "Force";
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "Force"));
    /* A non-finite sample: file, channel, sample and time. */
    dyke_columns(&cc);
    double *Fch = mrs_recording_channel_data(rec, (size_t)mrs_recording_find(rec, "F"));
    Fch[30] = NAN;
    assert_int_equal(mrs_damper_data_from_recording(rec, &cc, &d, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "ranran_50.csv"));
    assert_non_null(strstr(e.msg, "'F'"));
    assert_non_null(strstr(e.msg, "sample 30"));
    assert_non_null(strstr(e.msg, "t = "));
    mrs_recording_destroy(rec);
}

/* ------------------------------------------------------------ modulation */

static void test_modulation(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_mod_options o;
    mrs_damper_mod_options_default(&o);
    const double bw[3] = {5.0, 11.0, 25.0};
    mrs_damper_mod_result r;
    mrs_error e;
    assert_int_equal(mrs_damper_modulation(&p, &o, bw, 3, &r, &e), MRS_OK);
    assert_int_equal(r.ncases, 4);
    assert_true(r.freq[r.nfreq - 1] <= 50.0 && r.freq[r.nfreq - 1] > 49.0);
    for (size_t c = 0; c < 4; c++) {
        const mrs_damper_mod_case *m = &r.cases[c];
        print_message("B %4.1f Hz: sidebands %.2f..%.2f Hz, PSD at 12/24/36/48/60 Hz: "
                      "%.1f %.1f %.1f %.1f %.1f dB\n",
                      m->bandwidth_hz, m->sideband_lo_hz, m->sideband_hi_hz,
                      10 * log10(m->harmonic_psd[0]), 10 * log10(m->harmonic_psd[1]),
                      10 * log10(m->harmonic_psd[2]), 10 * log10(m->harmonic_psd[3]),
                      10 * log10(m->harmonic_psd[4]));
        /* Odd harmonics dominate (odd force–velocity characteristic): >= 10 dB
         * above the even ones in every case (measured >= 15 dB, B = 25 Hz). */
        assert_true(m->harmonic_psd[2] > 10.0 * m->harmonic_psd[1]);
        assert_true(m->harmonic_psd[4] > 10.0 * m->harmonic_psd[3]);
        assert_true(m->harmonic_psd[2] > 10.0 * m->harmonic_psd[3]);
        if (c > 0) {
            /* The simulator's random current: mean and std exact after the
             * clamp, and (seed, stream c − 1) is that very realisation (its
             * clamp count, a fingerprint of the samples, is the same). */
            assert_true(fabs(m->current_mean - 0.36) < 1e-9);
            assert_true(fabs(m->current_std - 0.15) < 1e-9);
            const size_t nrec = (size_t)llround(o.duration_s * o.fs);
            double *cur = malloc(nrec * sizeof(double));
            size_t ncl = 0;
            assert_int_equal(mrs_sim_random_current(cur, nrec, o.fs, 0.36, 0.15, bw[c - 1],
                                                    p.i_max, o.seed, (unsigned)(c - 1), &ncl,
                                                    NULL),
                             MRS_OK);
            free(cur);
            assert_true(ncl > 0);
            assert_int_equal(m->clamped, ncl);
        }
    }
    /* First-order sidebands span f0 ± B (paper: 7–17 Hz for 5 Hz, 1–23 Hz for 11 Hz). */
    assert_true(isnan(r.cases[0].sideband_lo_hz));
    assert_true(fabs(r.cases[1].sideband_lo_hz - 7.0) <= 1.0);
    assert_true(fabs(r.cases[1].sideband_hi_hz - 17.0) <= 1.0);
    assert_true(fabs(r.cases[2].sideband_lo_hz - 1.0) <= 1.0);
    assert_true(fabs(r.cases[2].sideband_hi_hz - 23.0) <= 1.0);
    /* Between the carrier lines the random current lifts the force PSD far
     * above the constant-current case (at 9 Hz, inside every sideband). */
    size_t k9 = 0;
    while (r.freq[k9] < 9.0)
        k9++;
    for (size_t c = 1; c < 4; c++)
        assert_true(r.cases[c].psd_force[k9] > 1e6 * r.cases[0].psd_force[k9]);
    /* Same variance whatever the band: wider band, lower current PSD at 2 Hz. */
    size_t k2 = 0;
    while (r.freq[k2] < 2.0)
        k2++;
    assert_true(r.cases[1].psd_current[k2] > r.cases[2].psd_current[k2]);
    assert_true(r.cases[2].psd_current[k2] > r.cases[3].psd_current[k2]);
    mrs_damper_mod_result_free(&r);
    /* Bad input. */
    o.current_mean_a = 2.0;
    assert_int_equal(mrs_damper_modulation(&p, &o, bw, 3, &r, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "outside the model's range"));
    mrs_damper_mod_options_default(&o);
    const double bad = 1500.0;
    assert_int_equal(mrs_damper_modulation(&p, &o, &bad, 1, &r, &e), MRS_EINVAL);
}

/* ------------------------------------------------- allocation failures */

typedef mrs_status (*alloc_case_fn)(void *ctx);

/* Run fn with the N-th allocation failing, N = 0, 1, ... until it succeeds:
 * every failure must be MRS_ENOMEM and leave no block behind. With
 * @p tolerated, a failure the callee may survive (io's atomic commit skips
 * the folder fsync when it cannot allocate the folder's name) may also end
 * in MRS_OK; the loop then goes on until a run sees no injected failure.
 * Returns the number of allocations of the successful run. */
static long fail_each_allocation_at(const char *what, alloc_case_fn fn, void *ctx, int tolerated)
{
    long n, calls = 0, survived = 0;
    for (n = 0; n < 100000; n++) {
        /* fail exactly allocation n; the live-block count shows a leak even without ASan */
        fail_alloc_begin(n, FAIL_ONCE);
        const mrs_status st = fn(ctx); /* frees its results before returning */
        const long live = fail_alloc_live();
        calls = fail_alloc_calls();
        const int injected = fail_alloc_end();
        if (live != 0)
            print_message("%s: %ld block(s) leaked with allocation %ld failing\n", what, live, n);
        assert_int_equal(live, 0);
        if (st == MRS_OK && tolerated && injected) {
            survived++;
            continue;
        }
        if (st == MRS_OK)
            break;
        if (st != MRS_ENOMEM)
            print_message("%s: allocation %ld failing gave status %d\n", what, n, (int)st);
        assert_int_equal(st, MRS_ENOMEM);
    }
    print_message("%s: succeeded with allocation %ld failing (%ld allocations, %ld failures "
                  "survived)\n",
                  what, n, calls, survived);
    assert_true(calls > 0 && n == calls); /* the successful run allocated only n times */
    assert_true(survived < n / 2);        /* most failures are reported, not survived */
    return n;
}

static long fail_each_allocation(const char *what, alloc_case_fn fn, void *ctx)
{
    return fail_each_allocation_at(what, fn, ctx, 0);
}

static mrs_status alloc_loop(void *ctx)
{
    const mrs_params *p = ctx;
    mrs_damper_sine_case c = {20.0, 0.002, 0.8};
    mrs_damper_loop l;
    mrs_error e;
    mrs_status st = mrs_damper_sine_loop(p, &c, 64, &l, &e);
    mrs_damper_loop_free(&l);
    return st;
}

static mrs_status alloc_modulation(void *ctx)
{
    const mrs_params *p = ctx;
    mrs_damper_mod_options o;
    mrs_damper_mod_options_default(&o);
    o.fs = 400.0;
    o.duration_s = 4.0;
    o.welch_segment_s = 1.0;
    o.f_max_hz = 50.0;
    const double bw[2] = {5.0, 11.0};
    mrs_damper_mod_result r;
    mrs_error e;
    mrs_status st = mrs_damper_modulation(p, &o, bw, 2, &r, &e);
    mrs_damper_mod_result_free(&r);
    return st;
}

static mrs_status alloc_benchmark(void *ctx)
{
    (void)ctx;
    mrs_bw_benchmark_result r;
    mrs_error e;
    mrs_status st = mrs_bw_benchmark_run(NULL, BENCH, "val_sinesweep", 1500, 0,
                                         MRS_INTERP_BANDLIMITED, &r, &e);
    if (st == MRS_OK && !(r.err_db < -40.0)) /* still the benchmark, shortened */
        st = MRS_ENUMERIC;
    mrs_bw_benchmark_result_free(&r);
    return st;
}

typedef struct alloc_fit_ctx {
    const mrs_damper_test *t;
    size_t nt;
    const mrs_params *p;
    mrs_damper_fit_method method;
} alloc_fit_ctx;

static mrs_status alloc_fit(void *ctx)
{
    const alloc_fit_ctx *c = ctx;
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    o.method = c->method;
    mrs_damper_fit_result r;
    mrs_error e;
    mrs_status st = mrs_damper_fit(c->t, c->nt, c->p, &o, &r, &e);
    if (st == MRS_OK && !(r.nrms_all < 0.01)) /* noise-free data: a real fit */
        st = MRS_ENOCONV;
    mrs_damper_fit_result_free(&r);
    return st;
}

static void test_allocation_failures(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    fail_each_allocation("sine loop", alloc_loop, &p);
    fail_each_allocation("modulation", alloc_modulation, &p);
    fail_each_allocation("benchmark", alloc_benchmark, NULL);

    /* Tiny noise-free data made by the simulator: 4 current levels of one
     * 10 Hz / 3 mm test (two periods at 2 kHz, the second fitted), and one
     * record with a varying control for the direct fit. */
    enum { NP = 200, N = 2 * NP, NL = 4 };
    static const double lev[NL] = {0.0, 0.5, 0.9, 1.4};
    double v[N], u[NL + 1][N], F[NL + 1][N];
    for (size_t k = 0; k < N; k++) {
        const double t = (double)k / 2000.0;
        v[k] = 0.003 * 2 * TPI * 10.0 * cos(2 * TPI * 10.0 * t);
        for (int L = 0; L < NL; L++)
            u[L][k] = lev[L];
        u[NL][k] = 0.7 + 0.6 * sin(2 * TPI * 5.0 * t);
    }
    mrs_damper_test t[NL + 1];
    for (int L = 0; L <= NL; L++) {
        assert_int_equal(mrs_damper_simulate(&p, N, 2000.0, v, u[L], 0.0, F[L], NULL, NULL, NULL),
                         MRS_OK);
        mrs_damper_test tt = {"tiny", N, 2000.0, v, u[L], F[L], NP, 0};
        t[L] = tt;
    }
    t[NL].eval_from = 40;
    alloc_fit_ctx lc = {t, NL, &p, MRS_DAMPER_FIT_LEVELS};
    fail_each_allocation("levels fit", alloc_fit, &lc);
    alloc_fit_ctx dc = {t + NL, 1, &p, MRS_DAMPER_FIT_DIRECT};
    fail_each_allocation("direct fit", alloc_fit, &dc);
}

/* ------------------------------------------------- files and figures */

/* |a − b| <= tol in double precision (cmocka's float version rounds). */
#define assert_near(a, b, tol) assert_true(fabs((double)(a) - (double)(b)) <= (double)(tol))

static void make_tmpdir(char *buf, size_t cap)
{
    snprintf(buf, cap, "/tmp/mrs_test_damper_XXXXXX");
    assert_non_null(mkdtemp(buf));
}

static void rm_rf(const char *dir)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

/* Size of DIR/name, or -1 when it does not exist. */
static long file_size(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    struct stat st;
    return stat(p, &st) == 0 ? (long)st.st_size : -1;
}

static cJSON *read_json(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "rb");
    assert_non_null(f);
    static char buf[1 << 20];
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    cJSON *root = cJSON_Parse(buf);
    assert_non_null(root);
    return root;
}

/* DIR/name read back; @p fs for files that state no sample rate (figure data). */
static mrs_recording *read_csv(const char *dir, const char *name, double fs)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    mrs_recording *rec = NULL;
    mrs_error e;
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.fs = fs;
    const mrs_status st = mrs_csv_read(p, &io, &rec, &e);
    if (st != MRS_OK)
        print_message("%s\n", e.msg);
    assert_int_equal(st, MRS_OK);
    return rec;
}

static double json_num(const cJSON *o, const char *key)
{
    const cJSON *x = cJSON_GetObjectItem(o, key);
    assert_non_null(x);
    assert_true(cJSON_IsNumber(x));
    return x->valuedouble;
}

/* Three loops: two at 6 Hz / 5 mm (panel a), one at 20 Hz / 2 mm (panel b). */
static void three_loops(const mrs_params *p, mrs_damper_loop l[3], size_t n)
{
    static const mrs_damper_sine_case c[3] = {{6.0, 0.005, 0.0}, {6.0, 0.005, 1.4},
                                              {20.0, 0.002, 1.4}};
    for (int k = 0; k < 3; k++)
        assert_int_equal(mrs_damper_sine_loop(p, &c[k], n, &l[k], NULL), MRS_OK);
}

static void no_render(mrs_output_options *o)
{
    mrs_output_options_default(o);
    o->render = 0; /* the figure data and scripts, without gnuplot's time */
}

static void test_write_loops(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_loop l[3];
    three_loops(&p, l, 64);
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    assert_int_equal(mrs_damper_write_loops(l, 3, dir, &o, &e), MRS_OK);
    /* loops.csv: phase, then x, v, F, p per loop, the loop's own samples. */
    mrs_recording *rec = read_csv(dir, "loops.csv", 0.0);
    assert_int_equal(mrs_recording_channel_count(rec), 1 + 3 * 4);
    assert_int_equal(mrs_recording_length(rec), 64);
    const double *F3 = mrs_recording_get(rec, "F_3"), *ph = mrs_recording_get(rec, "phase");
    assert_non_null(F3);
    for (size_t k = 0; k < 64; k++) {
        assert_near(F3[k], l[2].F[k], 1e-12 * fabs(l[2].F[k]) + 1e-300);
        assert_near(ph[k], (double)k / 64.0, 1e-15);
    }
    mrs_recording_destroy(rec);
    /* summary.json: the numbers of each loop. */
    cJSON *root = read_json(dir, "summary.json");
    cJSON *cases = cJSON_GetObjectItem(root, "cases");
    assert_int_equal(cJSON_GetArraySize(cases), 3);
    cJSON *c2 = cJSON_GetArrayItem(cases, 1);
    assert_near(json_num(c2, "current_a"), 1.4, 0.0);
    assert_near(json_num(c2, "peak_force_n"), l[1].peak_force_n, 0.0);
    assert_near(json_num(c2, "loop_width_mps"), l[1].width_velocity, 0.0);
    assert_near(json_num(c2, "peak_velocity_mps"), 0.005 * 2 * TPI * 6.0, 1e-15);
    assert_int_equal((int)json_num(c2, "periods_to_steady_state"), l[1].periods);
    cJSON_Delete(root);
    /* Both figures' data and scripts ran (no images without rendering). */
    static const char *const figs[] = {"loops_fv.csv", "loops_fv.gp", "loops_fx.csv",
                                       "loops_fx.gp"};
    for (size_t i = 0; i < 4; i++)
        assert_true(file_size(dir, figs[i]) > 0);
    assert_int_equal(file_size(dir, "loops_fv.png"), -1);
    /* Panel a holds the two 6 Hz loops, each closed (65 points), panel b the other. */
    rec = read_csv(dir, "loops_fv.csv", 1.0);
    assert_int_equal(mrs_recording_channel_count(rec), 6);
    assert_int_equal(mrs_recording_length(rec), 65);
    assert_non_null(mrs_recording_get(rec, "p1:1.4 A:x"));
    assert_non_null(mrs_recording_get(rec, "p2:20 Hz, 2 mm:y"));
    mrs_recording_destroy(rec);
    /* No figures: only the data. */
    rm_rf(dir);
    make_tmpdir(dir, sizeof dir);
    o.figures = 0;
    assert_int_equal(mrs_damper_write_loops(l, 3, dir, &o, NULL), MRS_OK);
    assert_true(file_size(dir, "loops.csv") > 0);
    assert_int_equal(file_size(dir, "loops_fv.gp"), -1);
    /* The figure alone under another name (as reproduce's Fig. 4). */
    assert_int_equal(mrs_damper_plot_loops(l, 3, MRS_DAMPER_LOOP_VELOCITY, dir, "fig04_loops",
                                           &o, &e),
                     MRS_OK);
    assert_true(file_size(dir, "fig04_loops.gp") > 0);
    rm_rf(dir);
    for (int k = 0; k < 3; k++)
        mrs_damper_loop_free(&l[k]);
}

static void test_write_loops_bad_input(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_loop l[3];
    three_loops(&p, l, 32);
    mrs_error e;
    assert_int_equal(mrs_damper_write_loops(NULL, 3, "/tmp", NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_write_loops(l, 0, "/tmp", NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_write_loops(l, 3, NULL, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_plot_loops(l, 3, MRS_DAMPER_LOOP_VELOCITY, "/tmp", NULL, NULL,
                                           &e),
                     MRS_EINVAL);
    assert_int_equal(mrs_damper_plot_loops(NULL, 1, MRS_DAMPER_LOOP_VELOCITY, "/tmp", "x", NULL,
                                           NULL),
                     MRS_EINVAL);
    /* loops.csv needs one length; an empty loop is named. */
    mrs_damper_loop other;
    mrs_damper_sine_case c = {6.0, 0.005, 0.5};
    assert_int_equal(mrs_damper_sine_loop(&p, &c, 40, &other, NULL), MRS_OK);
    mrs_damper_loop two[2] = {l[0], other};
    assert_int_equal(mrs_damper_write_loops(two, 2, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "loop 2 has 40 samples"));
    mrs_damper_loop empty;
    memset(&empty, 0, sizeof empty);
    two[1] = empty;
    assert_int_equal(mrs_damper_write_loops(two, 2, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "loop 2 has no samples"));
    /* A folder that does not exist: the error names the file. */
    assert_int_not_equal(mrs_damper_write_loops(l, 3, "/nonexistent-mrs/x", NULL, &e), MRS_OK);
    assert_non_null(strstr(e.msg, "/nonexistent-mrs/x/loops.csv"));
    mrs_damper_loop_free(&other);
    for (int k = 0; k < 3; k++)
        mrs_damper_loop_free(&l[k]);
}

static void small_modulation(const mrs_params *p, mrs_damper_mod_result *r)
{
    mrs_damper_mod_options o;
    mrs_damper_mod_options_default(&o);
    o.fs = 400.0;
    o.duration_s = 4.0;
    o.welch_segment_s = 1.0;
    const double bw[2] = {5.0, 11.0};
    assert_int_equal(mrs_damper_modulation(p, &o, bw, 2, r, NULL), MRS_OK);
}

static void test_write_modulation(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_mod_result r;
    small_modulation(&p, &r);
    assert_near(r.options.fs, 400.0, 0.0); /* the result keeps its options */
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    assert_int_equal(mrs_damper_write_modulation(&r, dir, &o, &e), MRS_OK);
    mrs_recording *rec = read_csv(dir, "psd.csv", 0.0);
    assert_int_equal(mrs_recording_channel_count(rec), 1 + 2 * 3);
    assert_int_equal(mrs_recording_length(rec), r.nfreq);
    const double *S = mrs_recording_get(rec, "S_F_11Hz");
    assert_non_null(S);
    assert_non_null(mrs_recording_get(rec, "S_i_const"));
    for (size_t k = 0; k < r.nfreq; k++)
        assert_near(S[k], r.cases[2].psd_force[k], 1e-12 * r.cases[2].psd_force[k]);
    mrs_recording_destroy(rec);
    cJSON *root = read_json(dir, "summary.json");
    assert_near(json_num(cJSON_GetObjectItem(root, "options"), "fs_hz"), 400.0, 0.0);
    cJSON *cases = cJSON_GetObjectItem(root, "cases");
    assert_int_equal(cJSON_GetArraySize(cases), 3);
    cJSON *c1 = cJSON_GetArrayItem(cases, 1);
    assert_near(json_num(c1, "bandwidth_hz"), 5.0, 0.0);
    assert_near(json_num(c1, "force_rms_n"), r.cases[1].force_rms, 0.0);
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(cJSON_GetArrayItem(cases, 0), "bandwidth_hz")));
    cJSON_Delete(root);
    assert_true(file_size(dir, "modulation.gp") > 0);
    /* The figure: current and force PSDs of every case. */
    rec = read_csv(dir, "modulation.csv", 1.0);
    assert_int_equal(mrs_recording_channel_count(rec), 2 * (3 + 3));
    assert_non_null(mrs_recording_get(rec, "p1:constant 0.36 A:y"));
    assert_non_null(mrs_recording_get(rec, "p2:bandwidth 11 Hz:y"));
    mrs_recording_destroy(rec);
    rm_rf(dir);
    /* NULL and empty input. */
    assert_int_equal(mrs_damper_write_modulation(NULL, "/tmp", NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_write_modulation(&r, NULL, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_plot_modulation(&r, "/tmp", NULL, NULL, &e), MRS_EINVAL);
    mrs_damper_mod_result empty;
    memset(&empty, 0, sizeof empty);
    assert_int_equal(mrs_damper_write_modulation(&empty, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "empty modulation result"));
    mrs_damper_mod_result_free(&r);
}

/* A made-up benchmark record: y_ref a sine, y off by a known error. */
static void fake_bench(mrs_bw_benchmark_result *b, size_t n, double *u, double *yr, double *y)
{
    memset(b, 0, sizeof *b);
    for (size_t k = 0; k < n; k++) {
        u[k] = sin(0.1 * (double)k);
        yr[k] = 1e-3 * sin(0.1 * (double)k);
        y[k] = yr[k] + 1e-6 * cos(0.3 * (double)k);
    }
    b->n = n;
    b->fs = MRS_BW_BENCHMARK_FS;
    b->u = u;
    b->y_ref = yr;
    b->y = y;
    mrs_damper_error_db(n, y, yr, &b->err_rms, &b->err_db);
    b->out_rms = 1e-3 / sqrt(2.0);
    b->periods = 3;
    b->interp = MRS_INTERP_LINEAR;
}

static void test_write_benchmark(void **state)
{
    (void)state;
    enum { N = 300 };
    double u[N], yr[N], y[N];
    mrs_bw_benchmark_result ms, sw;
    fake_bench(&ms, N, u, yr, y);
    fake_bench(&sw, N / 2, u, yr, y);
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    assert_int_equal(mrs_damper_write_benchmark(&ms, &sw, dir, &o, &e), MRS_OK);
    mrs_recording *rec = read_csv(dir, "sweep.csv", 0.0);
    assert_int_equal(mrs_recording_length(rec), N / 2);
    const double *err = mrs_recording_get(rec, "error");
    for (size_t k = 0; k < N / 2; k++)
        assert_near(err[k], y[k] - yr[k], 1e-18);
    mrs_recording_destroy(rec);
    cJSON *root = read_json(dir, "summary.json");
    assert_near(json_num(root, "multisine_error_db"), ms.err_db, 0.0);
    assert_near(json_num(root, "sweep_samples"), N / 2, 0.0);
    assert_string_equal(cJSON_GetObjectItem(root, "interpolation")->valuestring, "linear");
    /* -63 dB < -60, and the sweep's -63 dB < -45: the targets are met. */
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(root, "targets_met")));
    cJSON_Delete(root);
    assert_true(file_size(dir, "benchmark.gp") > 0 && file_size(dir, "benchmark.csv") > 0);
    rm_rf(dir);
    assert_int_equal(mrs_damper_write_benchmark(NULL, &sw, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "multisine"));
    mrs_bw_benchmark_result empty;
    memset(&empty, 0, sizeof empty);
    assert_int_equal(mrs_damper_write_benchmark(&ms, &empty, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "sweep"));
    assert_int_equal(mrs_damper_write_benchmark(&ms, &sw, NULL, NULL, &e), MRS_EINVAL);
}

/* Tiny noise-free records made by the simulator: 4 current levels of one
 * 10 Hz / 3 mm test, two periods at 2 kHz; warm-up 100 samples, fitted to
 * 300, the last 100 held out. */
enum { TNP = 200, TN = 2 * TNP, TNL = 4 };

static void tiny_records(const mrs_params *p, mrs_damper_record rec[TNL])
{
    static const double lev[TNL] = {0.0, 0.5, 0.9, 1.4};
    memset(rec, 0, TNL * sizeof *rec);
    for (int L = 0; L < TNL; L++) {
        mrs_damper_data *d = &rec[L].d;
        d->n = TN;
        d->fs = 2000.0;
        d->force_sign = 1.0;
        d->v = mrs_malloc(TN * sizeof(double));
        d->u = mrs_malloc(TN * sizeof(double));
        d->F = mrs_malloc(TN * sizeof(double));
        for (size_t k = 0; k < TN; k++) {
            d->v[k] = 0.003 * 2 * TPI * 10.0 * cos(2 * TPI * 10.0 * (double)k / 2000.0);
            d->u[k] = lev[L];
        }
        assert_int_equal(mrs_damper_simulate(p, TN, 2000.0, d->v, d->u, 0.0, d->F, NULL, NULL,
                                             NULL),
                         MRS_OK);
        snprintf(rec[L].name, sizeof rec[L].name, "tiny %d", L + 1);
        rec[L].warmup = 100;
        rec[L].ntrain = 300;
    }
}

typedef struct tiny_fit {
    mrs_params p;
    mrs_damper_record rec[TNL];
    mrs_damper_fit_result res;
    double vc[MRS_DAMPER_VC_NCOEF];
} tiny_fit;

static void tiny_fit_run(tiny_fit *t)
{
    mrs_params_default(&t->p);
    tiny_records(&t->p, t->rec);
    mrs_damper_test tests[TNL];
    for (int L = 0; L < TNL; L++)
        tests[L] = mrs_damper_record_fitted(&t->rec[L]);
    assert_int_equal(tests[0].n, 300);
    assert_int_equal(tests[0].eval_from, 100);
    assert_int_equal(mrs_damper_fit_choose_method(tests, TNL, 1e-6), MRS_DAMPER_FIT_LEVELS);
    mrs_error e;
    assert_int_equal(mrs_damper_fit(tests, TNL, &t->p, NULL, &t->res, &e), MRS_OK);
    assert_int_equal(t->res.method, MRS_DAMPER_FIT_LEVELS);
    assert_int_equal(mrs_damper_fit_viscous_coulomb(tests, TNL, NULL, t->vc, &e), MRS_OK);
}

static void tiny_fit_free(tiny_fit *t)
{
    mrs_damper_fit_result_free(&t->res);
    for (int L = 0; L < TNL; L++)
        mrs_damper_data_free(&t->rec[L].d);
}

static void test_write_fit(void **state)
{
    (void)state;
    tiny_fit t;
    tiny_fit_run(&t);
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options o;
    no_render(&o);
    o.command = "mrsusp damper fit (test)";
    mrs_damper_fit_report rep = {t.rec, TNL, &t.res, t.vc, NULL, 0.75, &t.p, 0.0};
    mrs_error e;
    assert_int_equal(mrs_damper_write_fit(&rep, dir, &o, &e), MRS_OK);
    /* fitted.cfg loads back exactly. */
    char path[128];
    snprintf(path, sizeof path, "%s/fitted.cfg", dir);
    mrs_params back;
    mrs_params_default(&back);
    assert_int_equal(mrs_params_load(&back, path, &e), MRS_OK);
    for (int l = 0; l < 4; l++)
        assert_near(back.bw_gamma[l], t.res.params.bw_gamma[l], 0.0);
    /* fit_K.csv: the record, both models' forces and the held-out flag. */
    mrs_recording *rec = read_csv(dir, "fit_3.csv", 0.0);
    assert_int_equal(mrs_recording_length(rec), TN);
    const double *held = mrs_recording_get(rec, "heldout");
    const double *Fb = mrs_recording_get(rec, "F_bouc_wen");
    assert_non_null(held);
    assert_non_null(Fb);
    assert_near(held[299], 0.0, 0.0);
    assert_near(held[300], 1.0, 0.0);
    double *pred = malloc(TN * sizeof(double));
    const mrs_damper_test whole = mrs_damper_record_whole(&t.rec[2]);
    assert_int_equal(whole.eval_from, 300);
    assert_int_equal(mrs_damper_fit_predict(&t.res, &whole, pred, NULL), MRS_OK);
    for (size_t k = 0; k < TN; k++)
        assert_near(Fb[k], pred[k], 1e-12 * fabs(pred[k]) + 1e-9);
    mrs_recording_destroy(rec);
    /* summary.json: NRMS per record on both parts, the worst held-out one. */
    cJSON *root = read_json(dir, "summary.json");
    assert_string_equal(cJSON_GetObjectItem(root, "method")->valuestring, "levels");
    assert_near(json_num(root, "train_fraction"), 0.75, 0.0);
    cJSON *tests = cJSON_GetObjectItem(root, "tests");
    assert_int_equal(cJSON_GetArraySize(tests), TNL);
    double worst = 0.0;
    for (int L = 0; L < TNL; L++) {
        cJSON *x = cJSON_GetArrayItem(tests, L);
        const double h = json_num(x, "nrms_heldout");
        assert_near(h, mrs_damper_nrms(100, pred + 300, t.rec[2].d.F + 300),
                           L == 2 ? 1e-12 : 1e9);
        assert_true(h < 0.02); /* noise-free data, a real fit */
        worst = fmax(worst, h);
        assert_true(json_num(x, "vc_nrms_heldout") > h); /* the hysteresis matters */
    }
    assert_near(json_num(root, "worst_nrms_heldout"), worst, 0.0);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(root, "levels")), TNL);
    /* Synthetic data (truth given): γ and c found back at 0, 0.5, 1 A. */
    cJSON *rv = cJSON_GetObjectItem(root, "recovery");
    assert_int_equal(cJSON_GetArraySize(rv), 3);
    for (int q = 0; q < 3; q++) {
        assert_true(fabs(json_num(cJSON_GetArrayItem(rv, q), "gamma_rel_error")) < 0.02);
        assert_true(fabs(json_num(cJSON_GetArrayItem(rv, q), "c_rel_error")) < 0.02);
    }
    cJSON_Delete(root);
    free(pred);
    for (int L = 1; L <= TNL; L++) {
        char nm[32];
        snprintf(nm, sizeof nm, "fit_%d_overlay.gp", L);
        assert_true(file_size(dir, nm) > 0);
    }
    /* Measured data (no truth): no recovery table. */
    rep.truth = NULL;
    assert_int_equal(mrs_damper_write_fit(&rep, dir, &o, &e), MRS_OK);
    root = read_json(dir, "summary.json");
    assert_null(cJSON_GetObjectItem(root, "recovery"));
    cJSON_Delete(root);
    rm_rf(dir);
    /* NULL, empty and inconsistent reports. */
    assert_int_equal(mrs_damper_write_fit(NULL, "/tmp", NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_write_fit(&rep, NULL, NULL, &e), MRS_EINVAL);
    mrs_damper_fit_report bad = rep;
    bad.nrecords = 2;
    assert_int_equal(mrs_damper_write_fit(&bad, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "4 tests, but 2 records"));
    bad = rep;
    bad.vc = NULL;
    assert_int_equal(mrs_damper_write_fit(&bad, "/tmp", NULL, &e), MRS_EINVAL);
    t.rec[1].warmup = 350; /* after the fitted part */
    assert_int_equal(mrs_damper_write_fit(&rep, "/tmp", NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "tiny 2"));
    tiny_fit_free(&t);
}

static void test_fit_validate_and_method(void **state)
{
    (void)state;
    tiny_fit t;
    mrs_params_default(&t.p);
    tiny_records(&t.p, t.rec);
    mrs_damper_test tests[TNL];
    for (int L = 0; L < TNL; L++)
        tests[L] = mrs_damper_record_fitted(&t.rec[L]);
    mrs_damper_fit_options o;
    mrs_damper_fit_options_default(&o);
    mrs_error e;
    assert_int_equal(mrs_damper_fit_validate(tests, TNL, &t.p, &o, &e), MRS_OK);
    assert_int_equal(mrs_damper_fit_validate(tests, TNL, NULL, &o, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_fit_validate(NULL, TNL, &t.p, &o, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_fit_validate(tests, 0, &t.p, NULL, &e), MRS_EINVAL);
    /* Three levels are too few for the cubics; direct is fine with them. */
    assert_int_equal(mrs_damper_fit_validate(tests, 3, &t.p, &o, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "at least 4"));
    assert_int_equal(mrs_damper_fit_choose_method(tests, 3, 1e-6), MRS_DAMPER_FIT_DIRECT);
    o.method = MRS_DAMPER_FIT_DIRECT;
    assert_int_equal(mrs_damper_fit_validate(tests, 3, &t.p, &o, &e), MRS_OK);
    /* The lag needs the direct method. */
    o.method = MRS_DAMPER_FIT_LEVELS;
    o.fit_lag = 1;
    assert_int_equal(mrs_damper_fit_validate(tests, TNL, &t.p, &o, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "fit_lag"));
    o.fit_lag = 0;
    o.maxeval = 0;
    assert_int_equal(mrs_damper_fit_validate(tests, TNL, &t.p, &o, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "maxeval"));
    o.maxeval = 1000;
    /* A varying control: not the levels method, and the check names the test. */
    t.rec[2].d.u[50] = 0.95;
    assert_int_equal(mrs_damper_fit_validate(tests, TNL, &t.p, &o, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "tiny 3: control not constant"));
    assert_non_null(strstr(e.msg, "sample 50"));
    assert_int_equal(mrs_damper_fit_choose_method(tests, TNL, 1e-6), MRS_DAMPER_FIT_DIRECT);
    assert_int_equal(mrs_damper_fit_choose_method(tests, TNL, 0.1), MRS_DAMPER_FIT_LEVELS);
    /* Degenerate arguments. */
    assert_int_equal(mrs_damper_fit_choose_method(NULL, 4, 1e-6), MRS_DAMPER_FIT_DIRECT);
    assert_int_equal(mrs_damper_fit_choose_method(tests, 0, 1e-6), MRS_DAMPER_FIT_DIRECT);
    assert_int_equal(mrs_damper_fit_choose_method(tests, TNL, NAN), MRS_DAMPER_FIT_DIRECT);
    /* The fit itself refuses the same way, before any search. */
    mrs_damper_fit_result r;
    assert_int_equal(mrs_damper_fit(tests, TNL, &t.p, &o, &r, &e), MRS_ERANGE);
    for (int L = 0; L < TNL; L++)
        mrs_damper_data_free(&t.rec[L].d);
    memset(&t.res, 0, sizeof t.res);
}

static void test_records(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_record *r = NULL, *r0 = NULL;
    size_t n = 0, n0 = 0;
    mrs_error e;
    /* The paper's levels: 21 records of two periods, split into warm-up and fit. */
    assert_int_equal(mrs_damper_synthetic_records(&p, MRS_DAMPER_FIT_LEVELS, 0.0, 3, &r, &n, &e),
                     MRS_OK);
    assert_int_equal(n, 21);
    assert_string_equal(r[4].name, "synthetic 6 Hz 5 mm 0.37 A");
    const size_t np = (size_t)(8000.0 / 6.0);
    assert_int_equal(r[4].d.n, 2 * np);
    assert_int_equal(r[4].warmup, np);
    assert_int_equal(r[4].ntrain, 2 * np);
    assert_near(r[4].d.fs, 6.0 * (double)np, 1e-9);
    /* Noise-free, the force is the loop's (two identical periods). */
    mrs_damper_sine_case c = {6.0, 0.005, 0.37 * p.i_max / 1.4}; /* as the levels are scaled */
    mrs_damper_loop l;
    assert_int_equal(mrs_damper_sine_loop(&p, &c, np, &l, NULL), MRS_OK);
    for (size_t k = 0; k < 2 * np; k++) {
        assert_near(r[4].d.F[k], l.F[k % np], 0.0);
        assert_near(r[4].d.u[k], c.current_a, 0.0);
    }
    mrs_damper_loop_free(&l);
    assert_int_equal(mrs_damper_fit_choose_method(NULL, 0, 0.0), MRS_DAMPER_FIT_DIRECT);
    mrs_damper_records_free(r, n);
    /* Random control: one 8 s record at 5 kHz within [0, i_max]; the noise
     * is its stated fraction of the force RMS (1 %, within 5 % of itself). */
    assert_int_equal(mrs_damper_synthetic_records(&p, MRS_DAMPER_FIT_DIRECT, 0.0, 3, &r0, &n0,
                                                  &e),
                     MRS_OK);
    assert_int_equal(mrs_damper_synthetic_records(&p, MRS_DAMPER_FIT_DIRECT, 0.01, 3, &r, &n,
                                                  &e),
                     MRS_OK);
    assert_int_equal(n, 1);
    assert_int_equal(r[0].d.n, 40000);
    assert_near(r[0].d.fs, 5000.0, 0.0);
    assert_null(r[0].d.x);
    double se = 0.0, sf = 0.0, umin = INFINITY, umax = -INFINITY;
    for (size_t k = 0; k < r[0].d.n; k++) {
        se += (r[0].d.F[k] - r0[0].d.F[k]) * (r[0].d.F[k] - r0[0].d.F[k]);
        sf += r0[0].d.F[k] * r0[0].d.F[k];
        umin = fmin(umin, r[0].d.u[k]);
        umax = fmax(umax, r[0].d.u[k]);
    }
    assert_true(fabs(sqrt(se / sf) - 0.01) < 0.0005);
    assert_true(umin >= 0.0 && umax <= p.i_max && umax - umin > 0.5 * p.i_max);
    mrs_damper_records_free(r, n);
    mrs_damper_records_free(r0, n0);
    /* Bad arguments. */
    assert_int_equal(mrs_damper_synthetic_records(NULL, MRS_DAMPER_FIT_LEVELS, 0.0, 1, &r, &n, &e),
                     MRS_EINVAL);
    assert_int_equal(mrs_damper_synthetic_records(&p, MRS_DAMPER_FIT_LEVELS, 0.0, 1, NULL, &n, &e),
                     MRS_EINVAL);
    assert_int_equal(mrs_damper_synthetic_records(&p, MRS_DAMPER_FIT_LEVELS, -1.0, 1, &r, &n, &e),
                     MRS_EINVAL);
    assert_non_null(strstr(e.msg, "noise"));
    mrs_damper_records_free(NULL, 3);
    /* Reading a record: the file, the map, the columns; errors name the file. */
    mrs_damper_record rec;
    mrs_damper_columns cols;
    mrs_damper_columns_default(&cols);
    assert_int_equal(mrs_damper_record_read(NULL, NULL, NULL, &cols, &rec, &e), MRS_EINVAL);
    assert_int_equal(mrs_damper_record_read("tests/fixtures/nope.csv", NULL, NULL, &cols, &rec,
                                            &e),
                     MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "tests/fixtures/nope.csv"));
    assert_null(rec.d.v);
    dyke_columns(&cols);
    mrs_channel_map *map = mrs_channel_map_create(NULL);
    assert_int_equal(mrs_channel_map_parse(map, "Fd=F", NULL), MRS_OK);
    cols.force = "Fd";
    assert_int_equal(mrs_damper_record_read(DYKE, NULL, map, &cols, &rec, &e), MRS_OK);
    assert_string_equal(rec.name, DYKE);
    assert_true(rec.d.n > 1000 && rec.warmup == 0 && rec.ntrain == 0);
    mrs_damper_data_free(&rec.d);
    cols.force = "F"; /* renamed away by the map */
    assert_int_not_equal(mrs_damper_record_read(DYKE, NULL, map, &cols, &rec, &e), MRS_OK);
    assert_non_null(strstr(e.msg, "ranran_50.csv"));
    assert_non_null(strstr(e.msg, "'F'"));
    mrs_channel_map_destroy(map);
}

/* ---- allocation failures of the writers */

typedef struct alloc_write_ctx {
    const char *dir;
    const mrs_damper_loop *loops;
    const mrs_damper_mod_result *mod;
    const mrs_bw_benchmark_result *bench;
    const mrs_damper_fit_report *fit;
} alloc_write_ctx;

static mrs_status alloc_write_loops(void *ctx)
{
    const alloc_write_ctx *c = ctx;
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    return mrs_damper_write_loops(c->loops, 3, c->dir, &o, &e);
}

static mrs_status alloc_write_modulation(void *ctx)
{
    const alloc_write_ctx *c = ctx;
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    return mrs_damper_write_modulation(c->mod, c->dir, &o, &e);
}

static mrs_status alloc_write_benchmark(void *ctx)
{
    const alloc_write_ctx *c = ctx;
    mrs_output_options o;
    no_render(&o);
    return mrs_damper_write_benchmark(c->bench, c->bench, c->dir, &o, NULL);
}

static mrs_status alloc_write_fit(void *ctx)
{
    const alloc_write_ctx *c = ctx;
    mrs_output_options o;
    no_render(&o);
    mrs_error e;
    return mrs_damper_write_fit(c->fit, c->dir, &o, &e);
}

static void test_writers_allocation_failures(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_damper_loop l[3];
    three_loops(&p, l, 32);
    mrs_damper_mod_result mod;
    small_modulation(&p, &mod);
    enum { N = 200 };
    double u[N], yr[N], y[N];
    mrs_bw_benchmark_result bench;
    fake_bench(&bench, N, u, yr, y);
    tiny_fit t;
    tiny_fit_run(&t);
    mrs_damper_fit_report rep = {t.rec, TNL, &t.res, t.vc, NULL, 0.75, &t.p, 0.0};
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    alloc_write_ctx c = {dir, l, &mod, &bench, &rep};
    fail_each_allocation_at("write loops", alloc_write_loops, &c, 1);
    fail_each_allocation_at("write modulation", alloc_write_modulation, &c, 1);
    fail_each_allocation_at("write benchmark", alloc_write_benchmark, &c, 1);
    fail_each_allocation_at("write fit", alloc_write_fit, &c, 1);
    /* No temporary file is left behind by any of the failures. */
    char cmd[256];
    snprintf(cmd, sizeof cmd, "ls '%s' | grep -q '\\.tmp$'", dir);
    assert_int_not_equal(system(cmd), 0);
    rm_rf(dir);
    tiny_fit_free(&t);
    mrs_damper_mod_result_free(&mod);
    for (int k = 0; k < 3; k++)
        mrs_damper_loop_free(&l[k]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_p_saturates_n2),
        cmocka_unit_test(test_simulate_matches_gsl_loop),
        cmocka_unit_test(test_loop_scipy_reference),
        cmocka_unit_test(test_closed_form_vs_rk4),
        cmocka_unit_test(test_peak_force_monotonic),
        cmocka_unit_test(test_loop_widens_with_frequency),
        cmocka_unit_test(test_loop_bad_input),
        cmocka_unit_test(test_benchmark_short),
        cmocka_unit_test(test_benchmark_bad_input),
        cmocka_unit_test(test_fit_levels_synthetic),
        cmocka_unit_test(test_fit_direct_synthetic),
        cmocka_unit_test(test_fit_bad_input),
        cmocka_unit_test(test_fit_dyke),
        cmocka_unit_test(test_data_bad_input),
        cmocka_unit_test(test_modulation),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_write_loops),
        cmocka_unit_test(test_write_loops_bad_input),
        cmocka_unit_test(test_write_modulation),
        cmocka_unit_test(test_write_benchmark),
        cmocka_unit_test(test_write_fit),
        cmocka_unit_test(test_fit_validate_and_method),
        cmocka_unit_test(test_records),
        cmocka_unit_test(test_writers_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
